//! Drive-trace compliance: whether a driven speed trace stayed inside the tolerance band around
//! the cycle's schedule.
//!
//! Why it exists: a chassis-dyno test (emissions, energy, range) counts only if the vehicle
//! followed the cycle closely enough. EPA (40 CFR 86.115) and WLTP (UN GTR 15) both define a
//! band around the schedule — the highest schedule speed within t ± τ plus a speed tolerance
//! above, the lowest within t ± τ minus it below — and tolerate short excursions outside it.
//! A [`TraceCompliance`] checks the trace sample by sample while the rig runs, with nothing
//! allocated after it is made, and keeps the excursions for the report.
//!
//! Timing of an excursion: it starts at the first sample outside the band and ends at the first
//! sample back inside (or at [`TraceCompliance::finish`]), so at 1 kHz its duration is exact to
//! one sample period.

use hilrig_model::road::{KMH_PER_MPS, MPS_PER_MPH};

/// Most excursions kept with their times (later ones are counted, not kept).
pub const MAX_KEPT_EXCURSIONS: usize = 64;

/// Slack on the duration limit, s: an excursion is a violation only if it is longer than
/// `max_excursion_s` by more than this, so that the rounding of sample times (e.g. 1000 samples
/// at 1 kHz lasting 1.000 000 000 000 1 s) does not turn an excursion of exactly the limit into
/// a violation.
const DURATION_SLACK_S: f64 = 1e-9;

/// A trace-compliance rule: the band's half-widths and how far outside it a drive may go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceRule {
    /// Half-width of the band in speed, m/s (> 0): added above the highest and taken off below
    /// the lowest schedule speed in the time window.
    pub speed_tolerance_mps: f64,
    /// Half-width of the band's time window, s (≥ 0): the band at t spans the schedule over
    /// [t − τ, t + τ].
    pub time_tolerance_s: f64,
    /// Longest excursion allowed, s (≥ 0): a longer one is a violation.
    pub max_excursion_s: f64,
    /// Most excursions allowed in a drive (of any length); more is a failure. `None`: no limit.
    pub max_excursions: Option<u32>,
}

impl TraceRule {
    /// EPA, 40 CFR 86.115: ±2 mph (0.894 08 m/s) and ±1 s; no excursion longer than 2 s, any
    /// number of them.
    pub const EPA: TraceRule = TraceRule {
        speed_tolerance_mps: 2.0 * MPS_PER_MPH,
        time_tolerance_s: 1.0,
        max_excursion_s: 2.0,
        max_excursions: None,
    };

    /// WLTP, UN GTR 15: ±2 km/h (0.5556 m/s) and ±1 s; no excursion longer than 1 s, at most
    /// 10 excursions in a test.
    pub const WLTP: TraceRule = TraceRule {
        speed_tolerance_mps: 2.0 / KMH_PER_MPS,
        time_tolerance_s: 1.0,
        max_excursion_s: 1.0,
        max_excursions: Some(10),
    };

    /// The rule called `name`: `"epa"` → [`TraceRule::EPA`], `"wltp"` → [`TraceRule::WLTP`]
    /// (lower case, as written); `None` for any other name.
    pub fn named(name: &str) -> Option<TraceRule> {
        match name {
            "epa" => Some(TraceRule::EPA),
            "wltp" => Some(TraceRule::WLTP),
            _ => None,
        }
    }

    /// The rule with each tolerance made usable: a negative or NaN tolerance or limit is taken
    /// as 0, an infinite time tolerance as `f64::MAX` (so t ± τ stays a number).
    fn sanitised(self) -> TraceRule {
        let non_negative = |x: f64| if x >= 0.0 { x } else { 0.0 };
        TraceRule {
            speed_tolerance_mps: non_negative(self.speed_tolerance_mps),
            time_tolerance_s: non_negative(self.time_tolerance_s).min(f64::MAX),
            max_excursion_s: non_negative(self.max_excursion_s),
            max_excursions: self.max_excursions,
        }
    }
}

/// One time outside the band.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Excursion {
    /// Time of the first sample outside the band, schedule time in s.
    pub start_s: f64,
    /// Time of the first sample back inside the band (or of [`TraceCompliance::finish`]),
    /// schedule time in s (≥ `start_s`).
    pub end_s: f64,
    /// Largest distance outside the band, m/s (> 0).
    pub worst_mps: f64,
    /// `true`: above the band (too fast); `false`: below it (too slow).
    pub above: bool,
}

impl Excursion {
    /// How long the excursion lasted, s (`end_s − start_s`, ≥ 0).
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }
}

/// Minimum and maximum of a fixed list of values over any index range in O(log n), from an
/// iterative segment tree of 2n entries (entry 0 unused, leaves at n..2n).
#[derive(Clone, Debug)]
struct RangeMinMax {
    min: Vec<f64>,
    max: Vec<f64>,
}

impl RangeMinMax {
    fn new(values: &[f64]) -> RangeMinMax {
        let n = values.len();
        let mut min = vec![0.0; 2 * n];
        let mut max = vec![0.0; 2 * n];
        min[n..].copy_from_slice(values);
        max[n..].copy_from_slice(values);
        for i in (1..n).rev() {
            min[i] = min[2 * i].min(min[2 * i + 1]);
            max[i] = max[2 * i].max(max[2 * i + 1]);
        }
        RangeMinMax { min, max }
    }

    /// (min, max) of the values at indices `from..to`; `None` for an empty range.
    fn query(&self, from: usize, to: usize) -> Option<(f64, f64)> {
        let n = self.min.len() / 2;
        let (mut l, mut r) = (from.min(n) + n, to.min(n) + n);
        let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
        while l < r {
            if l & 1 == 1 {
                (low, high) = (low.min(self.min[l]), high.max(self.max[l]));
                l += 1;
            }
            if r & 1 == 1 {
                r -= 1;
                (low, high) = (low.min(self.min[r]), high.max(self.max[r]));
            }
            (l, r) = (l / 2, r / 2);
        }
        (low <= high).then_some((low, high))
    }
}

/// Checks a driven speed trace against a schedule's band under a [`TraceRule`], sample by
/// sample. Everything is allocated in [`TraceCompliance::new`]; [`TraceCompliance::band`],
/// [`TraceCompliance::observe`] and [`TraceCompliance::finish`] allocate nothing.
#[derive(Clone, Debug)]
pub struct TraceCompliance {
    rule: TraceRule,
    /// Knot times of the schedule, s, strictly increasing.
    times_s: Vec<f64>,
    /// Knot speeds of the schedule, m/s.
    speeds_mps: Vec<f64>,
    /// Min/max of the knot speeds over knot index ranges.
    range: RangeMinMax,
    /// The excursion under way, if the last sample was outside the band.
    open: Option<Excursion>,
    /// Time of the last sample taken, s (−∞ before the first).
    last_time_s: f64,
    /// The first [`MAX_KEPT_EXCURSIONS`] excursions (capacity reserved in `new`).
    kept: Vec<Excursion>,
    count: u64,
    time_outside_s: f64,
    longest_s: f64,
    violations: u64,
}

impl TraceCompliance {
    /// A check of a drive against `schedule` under `rule`.
    ///
    /// `schedule`: the cycle as (time s, speed m/s) knots, time strictly increasing, linear
    /// between knots and held constant before the first and after the last knot. A knot with a
    /// non-finite value, or whose time is not later than the previous knot kept, is skipped.
    /// With no knot at all the band is the whole line (nothing is ever outside). A negative or
    /// NaN tolerance in `rule` is taken as 0. Allocates here only.
    pub fn new(rule: TraceRule, schedule: impl IntoIterator<Item = (f64, f64)>) -> TraceCompliance {
        let mut times_s = Vec::new();
        let mut speeds_mps = Vec::new();
        for (t_s, v_mps) in schedule {
            let later = times_s.last().is_none_or(|&last| t_s > last);
            if t_s.is_finite() && v_mps.is_finite() && later {
                times_s.push(t_s);
                speeds_mps.push(v_mps);
            }
        }
        TraceCompliance {
            rule: rule.sanitised(),
            range: RangeMinMax::new(&speeds_mps),
            times_s,
            speeds_mps,
            open: None,
            last_time_s: f64::NEG_INFINITY,
            kept: Vec::with_capacity(MAX_KEPT_EXCURSIONS),
            count: 0,
            time_outside_s: 0.0,
            longest_s: 0.0,
            violations: 0,
        }
    }

    /// The rule in force (with any negative or NaN tolerance taken as 0).
    pub fn rule(&self) -> TraceRule {
        self.rule
    }

    /// The schedule speed at `time_s`, m/s: linear between knots, held outside them.
    /// The schedule must not be empty.
    fn speed_at(&self, time_s: f64) -> f64 {
        let n = self.times_s.len();
        let i = self.times_s.partition_point(|&t| t <= time_s);
        if i == 0 {
            return self.speeds_mps[0];
        }
        if i == n {
            return self.speeds_mps[n - 1];
        }
        let (t0, t1) = (self.times_s[i - 1], self.times_s[i]);
        let (v0, v1) = (self.speeds_mps[i - 1], self.speeds_mps[i]);
        v0 + (v1 - v0) * ((time_s - t0) / (t1 - t0))
    }

    /// The band (low, high), m/s, at schedule time `time_s`, s: the minimum and maximum of the
    /// piecewise-linear schedule over [t − τ, t + τ] (exactly: the window's end values and the
    /// knots inside it), minus and plus the speed tolerance. (NaN, NaN) for a NaN time;
    /// (−∞, +∞) for an empty schedule. O(log n), no allocation, no state: a repeated or
    /// out-of-order time gives the same band.
    pub fn band(&self, time_s: f64) -> (f64, f64) {
        if time_s.is_nan() {
            return (f64::NAN, f64::NAN);
        }
        if self.times_s.is_empty() {
            return (f64::NEG_INFINITY, f64::INFINITY);
        }
        let tau_s = self.rule.time_tolerance_s;
        let (from_s, to_s) = (time_s - tau_s, time_s + tau_s);
        let (v_from, v_to) = (self.speed_at(from_s), self.speed_at(to_s));
        let (mut low, mut high) = (v_from.min(v_to), v_from.max(v_to));
        let first = self.times_s.partition_point(|&t| t < from_s);
        let end = self.times_s.partition_point(|&t| t <= to_s);
        if let Some((knot_low, knot_high)) = self.range.query(first, end) {
            (low, high) = (low.min(knot_low), high.max(knot_high));
        }
        let tol = self.rule.speed_tolerance_mps;
        (low - tol, high + tol)
    }

    /// Takes the driven speed `speed_mps`, m/s, at schedule time `time_s`, s (not decreasing
    /// from call to call). A sample with a non-finite time or speed, or a time earlier than the
    /// last sample's, is ignored: it neither starts nor ends an excursion. A sample that jumps
    /// from above the band straight to below it (or back) ends one excursion and starts the
    /// next at its time. No allocation.
    pub fn observe(&mut self, time_s: f64, speed_mps: f64) {
        if !time_s.is_finite() || !speed_mps.is_finite() || time_s < self.last_time_s {
            return;
        }
        self.last_time_s = time_s;
        let (low, high) = self.band(time_s);
        let outside = if speed_mps > high {
            Some((speed_mps - high, true))
        } else if speed_mps < low {
            Some((low - speed_mps, false))
        } else {
            None
        };
        match (self.open.as_mut(), outside) {
            (None, None) => {}
            (Some(_), None) => self.close(time_s),
            (Some(open), Some((by_mps, above))) if open.above == above => {
                open.worst_mps = open.worst_mps.max(by_mps);
            }
            (open, Some((by_mps, above))) => {
                if open.is_some() {
                    self.close(time_s);
                }
                self.open = Some(Excursion {
                    start_s: time_s,
                    end_s: time_s,
                    worst_mps: by_mps,
                    above,
                });
            }
        }
    }

    /// Ends an excursion still open at `time_s`, s (call once at the end of the drive; an
    /// excursion is counted only once it has ended). A time that is not finite or is earlier
    /// than the last sample's is taken as the last sample's time. Does nothing if no excursion
    /// is open. No allocation.
    pub fn finish(&mut self, time_s: f64) {
        if self.open.is_none() {
            return;
        }
        if time_s.is_finite() && time_s >= self.last_time_s {
            self.last_time_s = time_s;
        }
        self.close(self.last_time_s);
    }

    /// Ends the open excursion at `end_s` and counts it.
    fn close(&mut self, end_s: f64) {
        let Some(mut excursion) = self.open.take() else {
            return;
        };
        excursion.end_s = end_s;
        let duration_s = excursion.duration_s();
        self.count += 1;
        self.time_outside_s += duration_s;
        self.longest_s = self.longest_s.max(duration_s);
        if duration_s > self.rule.max_excursion_s + DURATION_SLACK_S {
            self.violations += 1;
        }
        if self.kept.len() < MAX_KEPT_EXCURSIONS {
            self.kept.push(excursion); // within the capacity reserved in `new`
        }
    }

    /// The excursions kept: the first [`MAX_KEPT_EXCURSIONS`] that ended, in time order.
    pub fn excursions(&self) -> &[Excursion] {
        &self.kept
    }

    /// How many excursions ended in all (kept or not).
    pub fn excursion_count(&self) -> u64 {
        self.count
    }

    /// Total time outside the band over the excursions that ended, s.
    pub fn time_outside_s(&self) -> f64 {
        self.time_outside_s
    }

    /// The longest excursion that ended, s (0 without any).
    pub fn longest_excursion_s(&self) -> f64 {
        self.longest_s
    }

    /// How many excursions were longer than the rule's `max_excursion_s` (by more than 1 ns,
    /// the rounding of sample times).
    pub fn violation_count(&self) -> u64 {
        self.violations
    }

    /// Whether the drive met the rule: no excursion longer than `max_excursion_s` and, if the
    /// rule limits them, no more excursions than `max_excursions`. Call
    /// [`TraceCompliance::finish`] first: an excursion still open is not yet counted.
    pub fn passed(&self) -> bool {
        let count_ok = self
            .rule
            .max_excursions
            .is_none_or(|most| self.count <= u64::from(most));
        self.violations == 0 && count_ok
    }
}
