//! A test plan as the plant runs it: every step, measure and check resolved and checked, in
//! tables fixed at start-up. Nothing here is parsed or allocated while the rig runs.

use crate::compliance::TraceRule;
use hilrig_config::Channel;
use hilrig_model::{Conditions, Cycle};

/// Most steps a plan may have (a documented size: a longer plan is refused).
pub const MAX_STEPS: usize = 256;
/// Most measures (and most checks) one step may have.
pub const MAX_PER_STEP: usize = 32;

/// A checked plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// `[plan] name`.
    pub name: String,
    /// `[plan] rig` as written (a config path relative to the plan's folder, or
    /// `builtin:NAME`); `None`: the command line names the rig.
    pub rig: Option<String>,
    /// `[plan] description`: what the plan is for, for reports.
    pub description: Option<String>,
    /// The steps, in order.
    pub steps: Vec<Step>,
    /// The run-time parameters when the plan starts: the rig's configuration.
    pub initial_conditions: Conditions,
    /// A recovery's controlled stop: its deceleration, m/s² (`[safety] stop_decel_mps2`), and
    /// the speed it counts as stopped below, m/s (`[run] stop_below_kmh`).
    pub stop: (f64, f64),
}

/// One step: what the vehicle is brought to, when the step ends, what is measured and checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// Its name (`step N` when the file gives none).
    pub name: String,
    /// Its kind, as the file says.
    pub kind: StepKind,
    /// What the driver does during the step.
    pub target: Target,
    /// The road grade during the step, rise/run, positive uphill.
    pub grade: Profile,
    /// When the step ends.
    pub end: End,
    /// What is measured over the step.
    pub measures: Vec<Measure>,
    /// The results the step's kind computes itself (after the measures in the step's
    /// results): a drive's trace compliance, a coastdown's fit.
    pub derived: Vec<String>,
    /// What the results are checked against when the step ends.
    pub checks: Vec<Check>,
    /// What a `set` step changes, in order (empty for other kinds).
    pub settings: Vec<Setting>,
    /// A `drive` step's cycle and rule.
    pub drive: Option<DriveSpec>,
    /// A `coastdown` step's speeds and what its fit is compared with.
    pub coastdown: Option<CoastdownSpec>,
    /// A `dyno_step` step's setpoints and stands.
    pub dyno: Option<DynoStepSpec>,
    /// An `efficiency_map` step's grids and points.
    pub map: Option<EfficiencyMapSpec>,
    /// The point of the sweep (or the repeat) it runs at, as `key = value` (empty outside).
    pub point: Vec<(String, f64)>,
    /// What a `[[limit]]` with reaction `controlled_stop` tripping during the step does:
    /// `None` ends the plan (`abort`, the default).
    pub on_fault: Option<OnFault>,
}

/// A step's recovery: the step is marked faulted, the rig brought to a standstill as a
/// controlled stop does (no torque asked of any unit, the brakes along the stop ramp), the
/// limit re-armed, and the plan goes on at step `goto`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OnFault {
    /// The step it goes on at (index into [`Plan::steps`]).
    pub goto: usize,
    /// How many times this step may recover in one run; one more fault ends the plan.
    pub retries: u32,
}

/// An `efficiency_map` step: each unit in turn on its stand, off the virtual vehicle, its
/// dyno holding each grid speed while the unit is asked for each grid torque (the pedal that
/// gives it, by the unit's characteristic); after `settle_s` its efficiency is measured for
/// `measure_s` as Σ T_unit·ω / Σ P_dc. Points beyond the unit's envelope are not run.
#[derive(Clone, Debug, PartialEq)]
pub struct EfficiencyMapSpec {
    /// Time at each point before it is measured, s.
    pub settle_s: f64,
    /// Time it is measured, s.
    pub measure_s: f64,
    /// One sweep per unit.
    pub sweeps: Vec<UnitSweep>,
    /// The points run, in order (every sweep's reachable cells).
    pub points: Vec<MapPoint>,
}

/// One unit's grid in an [`EfficiencyMapSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct UnitSweep {
    /// The unit's index in the rig.
    pub unit: usize,
    /// Its axle's index.
    pub axle: usize,
    /// Its id.
    pub id: String,
    /// Grid speeds, rpm (rows of the map).
    pub speeds_rpm: Vec<f64>,
    /// Grid torques, N·m (columns).
    pub torques_nm: Vec<f64>,
}

/// One point of an efficiency map that is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapPoint {
    /// Index of its sweep.
    pub sweep: usize,
    /// Its cell: (speed index, torque index).
    pub cell: (usize, usize),
    /// The dyno's speed setpoint, rad/s.
    pub speed_radps: f64,
    /// The unit's pedal, 0..1.
    pub pedal: f64,
    /// The configured efficiency there (what the measurement is compared with).
    pub configured: f64,
}

impl EfficiencyMapSpec {
    /// The point on `elapsed_s` after the step began, and whether it is being measured.
    pub fn point_at(&self, elapsed_s: f64) -> Option<(usize, bool)> {
        let period_s = self.settle_s + self.measure_s;
        let index = (elapsed_s / period_s).floor();
        if !(0.0..self.points.len() as f64).contains(&index) {
            return None;
        }
        let within_s = elapsed_s - index * period_s;
        Some((index as usize, within_s >= self.settle_s))
    }
}

/// A `dyno_step` step: the stepped stands taken off the virtual vehicle (which its brakes
/// hold), their shaft speed setpoint at `from_radps` for `settle_s`, then stepped to
/// `to_radps` for `hold_s` with their units' pedal stepped to `pedal`; each stand's response
/// measured ([`crate::response::StepResponse`]).
#[derive(Clone, Debug, PartialEq)]
pub struct DynoStepSpec {
    /// Setpoint before the step, rad/s at the shaft.
    pub from_radps: f64,
    /// Setpoint after it, rad/s.
    pub to_radps: f64,
    /// Time at `from_radps` before the step, s.
    pub settle_s: f64,
    /// Time after the step, s.
    pub hold_s: f64,
    /// The stepped units' pedal from the step on, 0..1 (before it: 0): a torque step at the
    /// setpoint step, which the dyno's speed loop must hold its speed against.
    pub pedal: f64,
    /// The stands stepped: (unit index, axle index, unit id), at most one per axle.
    pub units: Vec<(usize, usize, String)>,
}

impl Step {
    /// The name of result `index` (measures first, then [`Step::derived`]).
    pub fn result_name(&self, index: usize) -> &str {
        match self.measures.get(index) {
            Some(m) => &m.name,
            None => self
                .derived
                .get(index - self.measures.len())
                .map_or("?", String::as_str),
        }
    }

    /// How many results the step has (measures and derived).
    pub fn result_count(&self) -> usize {
        self.measures.len() + self.derived.len()
    }
}

/// A run-time parameter a `set` step (or `hilrig set`) changes, and its new value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setting {
    /// Which.
    pub parameter: Parameter,
    /// The new value, in the parameter's unit.
    pub value: f64,
}

/// The parameters that can change while the rig runs ([`hilrig_model::Conditions`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Parameter {
    /// Tyre adhesion multiplier, 0..=1.
    FrictionScale,
    /// Road-load multiplier, 0..=2.
    RoadLoadScale,
    /// Wind over ground, m/s, positive a tail wind.
    WindMps,
}

impl Parameter {
    /// Every parameter with its key in a plan (and in `hilrig set`).
    pub const ALL: [(Parameter, &'static str); 3] = [
        (Parameter::FrictionScale, "friction_scale"),
        (Parameter::RoadLoadScale, "road_load_scale"),
        (Parameter::WindMps, "wind_mps"),
    ];

    /// Its key.
    pub fn name(self) -> &'static str {
        Parameter::ALL
            .iter()
            .find(|(p, _)| *p == self)
            .map_or("?", |(_, n)| n)
    }

    /// The parameter of `key`.
    pub fn named(key: &str) -> Option<Parameter> {
        Parameter::ALL
            .iter()
            .find(|(_, n)| *n == key)
            .map(|(p, _)| *p)
    }

    /// Its number on the control service (`hilrig_ipc_schema::parameter`).
    pub fn wire(self) -> u32 {
        use hilrig_ipc_schema::parameter;
        match self {
            Parameter::FrictionScale => parameter::FRICTION_SCALE,
            Parameter::RoadLoadScale => parameter::ROAD_LOAD_SCALE,
            Parameter::WindMps => parameter::WIND_MPS,
        }
    }

    /// The parameter of a control-service number.
    pub fn from_wire(value: u32) -> Option<Parameter> {
        Parameter::ALL
            .iter()
            .map(|(p, _)| *p)
            .find(|p| p.wire() == value)
    }

    /// Its value in `c`.
    pub fn get(self, c: &Conditions) -> f64 {
        match self {
            Parameter::FrictionScale => c.friction_scale,
            Parameter::RoadLoadScale => c.road_load_scale,
            Parameter::WindMps => c.wind_mps,
        }
    }

    /// `c` with this parameter at `value`.
    pub fn with(self, mut c: Conditions, value: f64) -> Conditions {
        match self {
            Parameter::FrictionScale => c.friction_scale = value,
            Parameter::RoadLoadScale => c.road_load_scale = value,
            Parameter::WindMps => c.wind_mps = value,
        }
        c
    }
}

/// A `drive` step: a cycle followed by the driver, its trace checked against a rule.
#[derive(Clone, Debug)]
pub struct DriveSpec {
    /// The cycle, from the step's start.
    pub cycle: Cycle,
    /// Its name as written (`builtin:NAME`, or `rig` for the rig's own cycle).
    pub cycle_name: String,
    /// The trace rule and its name (`epa`, `wltp`, `custom`); `None`: no compliance check.
    pub rule: Option<(TraceRule, &'static str)>,
}

impl PartialEq for DriveSpec {
    fn eq(&self, other: &DriveSpec) -> bool {
        self.cycle_name == other.cycle_name
            && self.rule == other.rule
            && self.cycle.points().eq(other.cycle.points())
    }
}

/// A `coastdown` step (SAE J2263): in each direction (the grade's sign), accelerate past
/// `from_mps`, release the pedals, and fit F = −m_eff·dv/dt between `from_mps` and `to_mps`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoastdownSpec {
    /// Speed the coast is measured from, m/s.
    pub from_mps: f64,
    /// Speed it is measured down to, m/s (< `from_mps`).
    pub to_mps: f64,
    /// Grade magnitude, rise/run: the first direction runs uphill on it, the second downhill.
    pub grade: f64,
    /// The vehicle's effective mass, kg: its mass and its rotating parts' inertia at the
    /// wheels, what a coast's deceleration is multiplied by to give the force.
    pub effective_mass_kg: f64,
    /// The configured road load on level ground (A N, B N/(m/s), C N/(m/s)²) with the
    /// stands' driveline drag in A: what the fit is compared with.
    pub target: crate::fit::RoadLoad,
    /// The stands' drag at the wheels while the units coast, N (part of `target.a_n`).
    pub driveline_drag_n: f64,
}

/// The kinds of step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// A condition held (a speed or pedals, a grade).
    Hold,
    /// A speed or grade from → to over the step's duration.
    Ramp,
    /// A drive cycle, its trace optionally checked against a rule.
    Drive,
    /// Run-time parameters changed; lasts one tick.
    Set,
    /// Coastdowns in both directions and a road-load fit.
    Coastdown,
    /// A speed-setpoint step on the stands, the vehicle held.
    DynoStep,
    /// Each unit's efficiency over a speed × torque grid, on its stand.
    EfficiencyMap,
}

impl StepKind {
    /// Its name in a plan.
    pub fn name(self) -> &'static str {
        match self {
            StepKind::Hold => "hold",
            StepKind::Ramp => "ramp",
            StepKind::Drive => "drive",
            StepKind::Set => "set",
            StepKind::Coastdown => "coastdown",
            StepKind::DynoStep => "dyno_step",
            StepKind::EfficiencyMap => "efficiency_map",
        }
    }
}

/// What a step has the driver do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// Track this vehicle speed, m/s (`hold` with `speed_kmh`, or `ramp`).
    Speed(Profile),
    /// Hold these pedal positions, 0..1, open loop.
    Pedals {
        /// Accelerator, 0..1.
        accel: f64,
        /// Brake, 0..1.
        brake: f64,
    },
    /// Follow the step's cycle ([`Step::drive`]).
    Cycle,
    /// Accelerate, then coast, in each direction ([`Step::coastdown`]).
    Coastdown,
    /// Whatever the previous step had the driver do at its end (a `set` step).
    Previous,
    /// The brakes held while the stands step ([`Step::dyno`]).
    DynoStep,
    /// One unit asked for a torque (the pedal its characteristic needs for it at its speed),
    /// every other unit for none; the vehicle rolls as that torque and the road make it.
    UnitTorque {
        /// The unit's index in the rig.
        unit: usize,
        /// The torque asked, N·m at its shaft (≥ 0, at most its peak).
        torque_nm: f64,
    },
}

/// A value over a step: constant, or linear from → to over the step's duration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    /// The same value throughout.
    Hold(f64),
    /// From `from` at the step's start to `to` at its end (`over_s` later), then `to`.
    Ramp {
        /// Value at the step's start.
        from: f64,
        /// Value from `over_s` on.
        to: f64,
        /// Duration of the ramp, s (> 0).
        over_s: f64,
    },
}

impl Profile {
    /// The value `elapsed_s` after the step began, and its rate of change (unit per s).
    pub fn at(&self, elapsed_s: f64) -> (f64, f64) {
        match *self {
            Profile::Hold(v) => (v, 0.0),
            Profile::Ramp { from, to, over_s } => {
                if elapsed_s >= over_s {
                    (to, 0.0)
                } else {
                    let x = (elapsed_s / over_s).max(0.0);
                    (from + (to - from) * x, (to - from) / over_s)
                }
            }
        }
    }
}

/// When a step ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum End {
    /// After this long, s.
    After(f64),
    /// At the first tick where the condition holds; a step still running `timeout_s` after it
    /// began ends as timed out.
    Until {
        /// The condition.
        condition: Condition,
        /// The longest the step may run, s.
        timeout_s: f64,
    },
    /// When the step's procedure is done (a coastdown's two coasts); a step still running
    /// `timeout_s` after it began ends as timed out.
    Done {
        /// The longest the step may run, s.
        timeout_s: f64,
    },
}

/// A channel against a level.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Condition {
    /// The channel, as in `[[limit]]`.
    pub channel: Channel,
    /// The level, in the channel's unit.
    pub level: f64,
    /// `true`: the channel above the level; `false`: below it.
    pub above: bool,
}

impl Condition {
    /// Whether `value` meets the condition.
    pub fn holds(&self, value: f64) -> bool {
        if self.above {
            value > self.level
        } else {
            value < self.level
        }
    }
}

/// A named result of a step: one statistic of one channel over a window of the step.
#[derive(Clone, Debug, PartialEq)]
pub struct Measure {
    /// The result's name (unique in its step).
    pub name: String,
    /// The channel measured, as in `[[limit]]`.
    pub channel: Channel,
    /// The channel's name as written.
    pub channel_name: String,
    /// Which statistic.
    pub stat: Stat,
    /// The window starts this long after the step began, s (time to settle).
    pub from_s: f64,
    /// A percentile's sample store, values: the most ticks its window can hold (0 for the
    /// other statistics, which keep sums).
    pub capacity: usize,
}

/// One statistic of a channel over a window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stat {
    /// Arithmetic mean of the ticks' values (the ticks are equally spaced: the time mean).
    Mean,
    /// Smallest value.
    Min,
    /// Largest value.
    Max,
    /// Root mean square.
    Rms,
    /// ∫ value dt over the window, in the channel's unit times s.
    Integral,
    /// The last tick's value.
    Final,
    /// The p-th percentile of the ticks' values, p in 0..=100 (`p95`, `median` = `p50`):
    /// exact, linear between the two nearest order statistics (h = (n − 1)·p/100).
    Percentile(f64),
}

impl Stat {
    /// The statistics with a fixed name (besides `pNN` and `median`).
    pub const ALL: [(Stat, &'static str); 6] = [
        (Stat::Mean, "mean"),
        (Stat::Min, "min"),
        (Stat::Max, "max"),
        (Stat::Rms, "rms"),
        (Stat::Integral, "integral"),
        (Stat::Final, "final"),
    ];

    /// The statistic a plan's word names: one of [`Stat::ALL`], `median`, or `pNN` (0..=100,
    /// decimals allowed: `p99.9`).
    pub fn parse(word: &str) -> Option<Stat> {
        if let Some((s, _)) = Stat::ALL.iter().find(|(_, n)| *n == word) {
            return Some(*s);
        }
        if word == "median" {
            return Some(Stat::Percentile(50.0));
        }
        let p: f64 = word.strip_prefix('p')?.parse().ok()?;
        (0.0..=100.0).contains(&p).then_some(Stat::Percentile(p))
    }
}

/// A result against bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// The check's name (the result's when the file gives none).
    pub name: String,
    /// Index of the result it checks ([`Step::result_name`]).
    pub result: usize,
    /// What the result must be within.
    pub bounds: Bounds,
    /// What a failure means.
    pub severity: Severity,
}

/// A check's bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bounds {
    /// Fixed: `low..=high` (either may be infinite).
    Fixed {
        /// Lowest value that passes.
        low: f64,
        /// Highest value that passes.
        high: f64,
    },
    /// Around another result of the step (e.g. the configured value beside a measured one):
    /// within `tolerance` (in the result's unit) or `tolerance`% of its magnitude.
    Around {
        /// Index of the result that is the target.
        target: usize,
        /// The half-width, in the unit or in percent.
        tolerance: f64,
        /// Whether `tolerance` is in percent of the target's magnitude.
        percent: bool,
    },
}

impl Check {
    /// The bounds as numbers, given the step's result `values` (NaN when the target result
    /// has no value).
    pub fn limits(&self, values: &[f64]) -> (f64, f64) {
        match self.bounds {
            Bounds::Fixed { low, high } => (low, high),
            Bounds::Around {
                target,
                tolerance,
                percent,
            } => {
                let t = values.get(target).copied().unwrap_or(f64::NAN);
                let half = if percent {
                    tolerance / 100.0 * t.abs()
                } else {
                    tolerance
                };
                (t - half, t + half)
            }
        }
    }

    /// Whether result `values` pass (a value that is not a number never does).
    pub fn passes(&self, values: &[f64]) -> bool {
        let (low, high) = self.limits(values);
        let v = values.get(self.result).copied().unwrap_or(f64::NAN);
        v >= low && v <= high
    }
}

/// What a failed check does to the plan's verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// The plan fails.
    Fail,
    /// Reported; the verdict stands.
    Warn,
}

impl Severity {
    /// Its name in a plan and a report.
    pub fn name(self) -> &'static str {
        match self {
            Severity::Fail => "fail",
            Severity::Warn => "warn",
        }
    }
}
