//! A plan run tick by tick: which step is on, what it has the driver do, what its measures
//! have seen, and each step's results once it ends.
//!
//! Every table is sized when the sequencer is made, before the rig runs: a tick only reads the
//! plan and updates numbers in place, so the hard-timed path allocates nothing and a lockstep
//! run gives the same results every time. The plant calls, each tick:
//! 1. [`Sequencer::target`] before the vehicle step: the driver's target and the grade;
//! 2. [`Sequencer::observe`] after it, with the tick's channel values: the measures take them,
//!    and a step whose end has come ends (its checks are decided) and the next begins.

use crate::compliance::TraceCompliance;
use crate::fit::RoadLoadFit;
use crate::program::{CoastdownSpec, End, Plan, Severity, Stat, Step, StepKind, Target};
use crate::response::StepResponse;
use hilrig_config::{Channel, VehicleChannel};
use hilrig_ipc_schema::MAX_UNITS;
use hilrig_model::{Conditions, Cycle};

/// What the driver does this tick, with the road grade.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Directive {
    /// The step it comes from (index into [`Plan::steps`]).
    pub step: usize,
    /// Track a speed, or hold pedals.
    pub drive: Drive,
    /// Road grade, rise/run, positive uphill.
    pub grade: f64,
    /// The run-time parameters in force ([`crate::Parameter`]).
    pub conditions: Conditions,
    /// A `dyno_step`: the shaft speed setpoint the stands get instead of their wheel's.
    pub dyno: Option<DynoSetpoint>,
    /// A recovery (`on_fault`): the controlled stop to brake along instead of driving.
    pub stop: Option<StopSpec>,
    /// A hold of one unit's torque: (unit index, torque N·m); every other unit asked for none.
    pub unit_torque: Option<(usize, f64)>,
}

/// A controlled stop's speed ramp, as the plant's own: from `from_speed_mps` at
/// `started_time_s`, down at `decel_mps2`, no torque asked of any unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopSpec {
    /// Simulated time it began, s.
    pub started_time_s: f64,
    /// Vehicle speed then, m/s (≥ 0).
    pub from_speed_mps: f64,
    /// Deceleration, m/s² (> 0).
    pub decel_mps2: f64,
}

/// The shaft speed a `dyno_step` commands to some stands, in place of the speed their virtual
/// wheel would have.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DynoSetpoint {
    /// Setpoint, rad/s at the shaft.
    pub speed_radps: f64,
    /// The axles whose stands take it: bit `i` for axle `i`. Their units' answers do not
    /// drive the virtual wheels meanwhile.
    pub axles: u32,
    /// Those units' pedal, 0..1 (their regeneration 0).
    pub pedal: f64,
}

/// The driver's part of a [`Directive`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// Track this speed, m/s, changing at this rate, m/s².
    Speed {
        /// Target speed, m/s (≥ 0).
        speed_mps: f64,
        /// Its rate of change, m/s².
        accel_mps2: f64,
    },
    /// Hold these pedals, 0..1.
    Pedals {
        /// Accelerator.
        accel: f64,
        /// Brake.
        brake: f64,
    },
}

/// How a step ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepOutcome {
    /// Not begun yet.
    Pending,
    /// Running now.
    Running,
    /// Its duration passed, or its condition was met.
    Completed,
    /// Its condition was not met within its timeout.
    TimedOut,
    /// A limit tripped during it and its `on_fault` took the plan to another step.
    Faulted,
}

impl StepOutcome {
    /// Its word in a report (`summary.json` `test.steps[].outcome`).
    pub fn name(self) -> &'static str {
        match self {
            StepOutcome::Pending => "pending",
            StepOutcome::Running => "running",
            StepOutcome::Completed => "completed",
            StepOutcome::TimedOut => "timed_out",
            StepOutcome::Faulted => "faulted",
        }
    }
}

/// A step's results, in place from the start and filled in as the step runs.
#[derive(Clone, Debug, PartialEq)]
pub struct StepResult {
    /// How it ended (or that it has not).
    pub outcome: StepOutcome,
    /// Simulated time it began and ended, s (NaN while not).
    pub start_s: f64,
    /// See `start_s`.
    pub end_s: f64,
    /// Each result's value: the measures in the step's order, then the kind's derived
    /// results (NaN: not known, e.g. a window that saw no tick).
    pub values: Vec<f64>,
    /// Each check's verdict, in the step's order (`None` until the step ends).
    pub passed: Vec<Option<bool>>,
    /// Each check's bounds as decided when the step ended (NaN before).
    pub limits: Vec<(f64, f64)>,
}

/// The plan's verdict so far.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Every step completed and every `fail` check passed.
    Passed,
    /// A `fail` check failed, or a step timed out.
    Failed,
}

/// One statistic being gathered.
#[derive(Clone, Copy, Debug, Default)]
struct Accumulator {
    count: u64,
    sum: f64,
    sum_sq: f64,
    min: f64,
    max: f64,
    integral: f64,
    last: f64,
    last_time_s: f64,
}

impl Accumulator {
    fn new() -> Accumulator {
        Accumulator {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            last: f64::NAN,
            last_time_s: f64::NAN,
            ..Accumulator::default()
        }
    }

    /// Takes `value` at `time_s`; the integral grows by the trapezoid since the previous tick.
    fn add(&mut self, time_s: f64, value: f64) {
        if self.count > 0 {
            self.integral += 0.5 * (self.last + value) * (time_s - self.last_time_s);
        }
        self.count += 1;
        self.sum += value;
        self.sum_sq += value * value;
        self.min = self.min.min(value);
        self.max = self.max.max(value);
        self.last = value;
        self.last_time_s = time_s;
    }

    fn value(&self, stat: Stat) -> f64 {
        if self.count == 0 {
            return f64::NAN;
        }
        let n = self.count as f64;
        match stat {
            Stat::Mean => self.sum / n,
            Stat::Min => self.min,
            Stat::Max => self.max,
            Stat::Rms => (self.sum_sq / n).sqrt(),
            Stat::Integral => self.integral,
            Stat::Final => self.last,
            // Kept from the samples, not the sums (see `percentile`).
            Stat::Percentile(_) => f64::NAN,
        }
    }
}

/// A coastdown in progress: which direction, which phase, the fit of each direction.
#[derive(Clone, Copy, Debug, Default)]
struct Coast {
    /// 0: uphill, 1: downhill, 2: both done.
    direction: usize,
    /// Pedals released (else accelerating past the start speed).
    coasting: bool,
    fits: [RoadLoadFit; 2],
    /// While accelerating: the highest speed so far, m/s, and the step time it was reached
    /// (last grew by [`TOP_SPEED_GAIN_MPS`]), s.
    best_mps: f64,
    best_s: f64,
    /// The speed each direction's coast is measured from, m/s: the step's, or below the
    /// vehicle's top speed when it cannot reach it.
    from_mps: [f64; 2],
}

/// A coastdown's acceleration counts as at the vehicle's top speed when the speed has not grown
/// by this much, m/s, in [`TOP_SPEED_WAIT_S`].
const TOP_SPEED_GAIN_MPS: f64 = 0.5 / 3.6;
/// See [`TOP_SPEED_GAIN_MPS`], s.
const TOP_SPEED_WAIT_S: f64 = 10.0;

/// How far past its start speed a coastdown accelerates before it releases the pedals, m/s.
const COAST_LEAD_MPS: f64 = 1.0 / 3.6;

/// A plan being run.
#[derive(Debug)]
pub struct Sequencer {
    plan: Plan,
    /// The step on now; `plan.steps.len()` once the plan is done.
    current: usize,
    /// The current step's accumulators, one per measure (sized for the longest step).
    accumulators: Vec<Accumulator>,
    /// The current step's percentile samples, one store per measure slot, each reserved for
    /// the largest window that slot has in any step (so pushing never allocates).
    samples: Vec<Vec<f64>>,
    results: Vec<StepResult>,
    /// The run-time parameters in force.
    conditions: Conditions,
    /// A sampling copy of each `drive` step's cycle.
    cycles: Vec<Option<Cycle>>,
    /// Each `drive` step's trace compliance.
    compliance: Vec<Option<TraceCompliance>>,
    coast: Coast,
    /// The last directive's drive and grade (what a `set` step keeps).
    last: (Drive, f64),
    /// A `dyno_step`'s responses, by position in its spec's units.
    responses: [StepResponse; MAX_UNITS],
    /// An `efficiency_map`'s sums per point: Σ T_unit·ω, Σ P_dc (sized for the largest).
    map_sums: Vec<[f64; 2]>,
    /// A recovery under way: its stop, and the step the plan goes on at.
    recovery: Option<(StopSpec, usize)>,
    /// Recoveries each step has made.
    recoveries: Vec<u32>,
}

impl Sequencer {
    /// Runs `plan` from its first step, which begins at the first [`Sequencer::target`].
    pub fn new(plan: Plan) -> Sequencer {
        let widest = plan
            .steps
            .iter()
            .map(|s| s.measures.len())
            .max()
            .unwrap_or(0);
        let results = plan
            .steps
            .iter()
            .map(|s| StepResult {
                outcome: StepOutcome::Pending,
                start_s: f64::NAN,
                end_s: f64::NAN,
                values: vec![f64::NAN; s.result_count()],
                passed: vec![None; s.checks.len()],
                limits: vec![(f64::NAN, f64::NAN); s.checks.len()],
            })
            .collect();
        let cycles = plan
            .steps
            .iter()
            .map(|s| s.drive.as_ref().map(|d| d.cycle.clone()))
            .collect();
        let compliance = plan
            .steps
            .iter()
            .map(|s| {
                let d = s.drive.as_ref()?;
                let (rule, _) = d.rule?;
                Some(TraceCompliance::new(
                    rule,
                    d.cycle.points().map(|(t, v, _)| (t, v)),
                ))
            })
            .collect();
        Sequencer {
            conditions: plan.initial_conditions,
            accumulators: vec![Accumulator::new(); widest],
            samples: (0..widest)
                .map(|i| {
                    let most = plan
                        .steps
                        .iter()
                        .filter_map(|s| s.measures.get(i).map(|m| m.capacity))
                        .max()
                        .unwrap_or(0);
                    Vec::with_capacity(most)
                })
                .collect(),
            results,
            cycles,
            compliance,
            current: 0,
            coast: Coast::default(),
            responses: [StepResponse::new(0.0, 1.0, 0.0); MAX_UNITS],
            recovery: None,
            recoveries: vec![0; plan.steps.len()],
            map_sums: vec![
                [0.0; 2];
                plan.steps
                    .iter()
                    .filter_map(|s| s.map.as_ref().map(|m| m.points.len()))
                    .max()
                    .unwrap_or(0)
            ],
            last: (
                Drive::Pedals {
                    accel: 0.0,
                    brake: 0.0,
                },
                0.0,
            ),
            plan,
        }
    }

    /// Changes the run-time parameters from the next directive on (`hilrig set` from outside
    /// the plan); a later `set` step changes them again.
    pub fn set_conditions(&mut self, conditions: Conditions) {
        self.conditions = conditions;
    }

    /// The trace compliance of step `index` (a `drive` step with a rule).
    pub fn compliance(&self, index: usize) -> Option<&TraceCompliance> {
        self.compliance.get(index)?.as_ref()
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Whether every step has ended.
    pub fn finished(&self) -> bool {
        self.current >= self.plan.steps.len()
    }

    /// Each step's results so far.
    pub fn results(&self) -> &[StepResult] {
        &self.results
    }

    /// What the driver does at `time_s` (simulated, s); `None` once the plan is done. The
    /// first call of a step begins it at `time_s` (a `set` step's changes take effect then).
    pub fn target(&mut self, time_s: f64) -> Option<Directive> {
        if let Some((stop, _)) = self.recovery {
            return Some(Directive {
                step: self.current,
                drive: Drive::Pedals {
                    accel: 0.0,
                    brake: 0.0,
                },
                grade: self.last.1,
                conditions: self.conditions,
                dyno: None,
                stop: Some(stop),
                unit_torque: None,
            });
        }
        let index = self.current;
        let step = self.plan.steps.get(index)?;
        let result = &mut self.results[index];
        if result.outcome == StepOutcome::Pending {
            result.outcome = StepOutcome::Running;
            result.start_s = time_s;
            self.coast = Coast {
                best_s: f64::NAN,
                from_mps: [f64::NAN; 2],
                ..Coast::default()
            };
            self.map_sums.iter_mut().for_each(|s| *s = [0.0; 2]);
            if let Some(d) = &step.dyno {
                for r in &mut self.responses {
                    *r = StepResponse::new(d.from_radps, d.to_radps, time_s + d.settle_s);
                }
            }
            for s in &step.settings {
                self.conditions = s.parameter.with(self.conditions, s.value);
            }
        }
        let elapsed_s = time_s - result.start_s;
        let (drive, grade) = match step.target {
            Target::Speed(profile) => {
                let (speed_mps, accel_mps2) = profile.at(elapsed_s);
                let drive = Drive::Speed {
                    speed_mps: speed_mps.max(0.0),
                    accel_mps2,
                };
                (drive, step.grade.at(elapsed_s).0)
            }
            Target::Pedals { accel, brake } => {
                (Drive::Pedals { accel, brake }, step.grade.at(elapsed_s).0)
            }
            Target::Cycle => match self.cycles[index].as_mut() {
                Some(cycle) => {
                    let s = cycle.sample(elapsed_s);
                    let drive = Drive::Speed {
                        speed_mps: s.speed_mps,
                        accel_mps2: s.accel_mps2,
                    };
                    (drive, s.grade)
                }
                None => self.last,
            },
            Target::Coastdown => match step.coastdown {
                Some(spec) => coast_target(&spec, &self.coast),
                None => self.last,
            },
            Target::Previous => held(self.last),
            Target::DynoStep => (
                Drive::Pedals {
                    accel: 0.0,
                    brake: 1.0,
                },
                0.0,
            ),
            Target::UnitTorque { .. } => (
                Drive::Pedals {
                    accel: 0.0,
                    brake: 0.0,
                },
                step.grade.at(elapsed_s).0,
            ),
        };
        let mapped = step.map.as_ref().and_then(|m| {
            let (i, _) = m.point_at(elapsed_s)?;
            let p = m.points[i];
            Some(DynoSetpoint {
                speed_radps: p.speed_radps,
                axles: 1 << m.sweeps[p.sweep].axle,
                pedal: p.pedal,
            })
        });
        let dyno = step.dyno.as_ref().map(|d| {
            let stepped = elapsed_s >= d.settle_s;
            DynoSetpoint {
                speed_radps: if stepped { d.to_radps } else { d.from_radps },
                axles: d.units.iter().fold(0, |m, (_, axle, _)| m | (1 << axle)),
                pedal: if stepped { d.pedal } else { 0.0 },
            }
        });
        self.last = (drive, grade);
        Some(Directive {
            step: index,
            drive,
            grade,
            conditions: self.conditions,
            dyno: dyno.or(mapped),
            stop: None,
            unit_torque: match step.target {
                Target::UnitTorque { unit, torque_nm } => Some((unit, torque_nm)),
                _ => None,
            },
        })
    }

    /// Takes the tick at `time_s` (simulated, s, after the step): each measure of the current
    /// step whose window is open takes its channel's `value` (`None`: not known this tick, e.g.
    /// a unit that has not answered yet; skipped); then the step ends if its end has come, and
    /// the index of a step that ended is returned.
    pub fn observe(
        &mut self,
        time_s: f64,
        value: impl Fn(Channel) -> Option<f64>,
    ) -> Option<usize> {
        if self.recovery.is_some() {
            self.follow_recovery(value(Channel::Vehicle(VehicleChannel::SpeedMps)));
            return None;
        }
        let index = self.current;
        let step = self.plan.steps.get(index)?;
        let result = &mut self.results[index];
        if result.outcome != StepOutcome::Running {
            return None;
        }
        let elapsed_s = time_s - result.start_s;
        for ((m, acc), kept) in step
            .measures
            .iter()
            .zip(&mut self.accumulators)
            .zip(&mut self.samples)
        {
            if elapsed_s >= m.from_s
                && let Some(v) = value(m.channel)
                && v.is_finite()
            {
                acc.add(time_s, v);
                if kept.len() < m.capacity {
                    kept.push(v);
                }
            }
        }
        let speed = value(Channel::Vehicle(VehicleChannel::SpeedMps));
        match step.kind {
            StepKind::Drive => {
                if let (Some(c), Some(v)) = (self.compliance[index].as_mut(), speed) {
                    c.observe(elapsed_s, v);
                }
            }
            StepKind::EfficiencyMap => {
                if let Some(m) = &step.map {
                    measure_map_point(m, &mut self.map_sums, elapsed_s, &value);
                }
            }
            StepKind::DynoStep => {
                for ((unit, _, _), r) in step
                    .dyno
                    .iter()
                    .flat_map(|d| &d.units)
                    .zip(&mut self.responses)
                {
                    let field = hilrig_config::UnitChannel::ShaftSpeedRadps;
                    if let Some(v) = value(Channel::Unit { unit: *unit, field }) {
                        r.observe(time_s, v);
                    }
                }
            }
            StepKind::Coastdown => {
                if let Some(spec) = &step.coastdown {
                    let accel = value(Channel::Vehicle(VehicleChannel::AccelMps2));
                    follow_coast(spec, &mut self.coast, elapsed_s, speed, accel);
                }
            }
            _ => {}
        }
        let coast_done = step.kind == StepKind::Coastdown && self.coast.direction >= 2;
        let outcome = match step.end {
            _ if coast_done => Some(StepOutcome::Completed),
            End::After(d) if elapsed_s >= d - 1e-9 => Some(StepOutcome::Completed),
            End::Until { condition, .. }
                if value(condition.channel).is_some_and(|v| condition.holds(v)) =>
            {
                Some(StepOutcome::Completed)
            }
            End::Until { timeout_s, .. } | End::Done { timeout_s }
                if elapsed_s >= timeout_s - 1e-9 =>
            {
                Some(StepOutcome::TimedOut)
            }
            _ => None,
        }?;
        if let Some(c) = self.compliance[index].as_mut() {
            c.finish(elapsed_s);
        }
        let derived = Derived {
            compliance: self.compliance[index].as_ref(),
            coast: (step.kind == StepKind::Coastdown).then_some(&self.coast),
            coastdown: step.coastdown.as_ref(),
            responses: step.dyno.as_ref().map(|d| &self.responses[..d.units.len()]),
            map: step
                .map
                .as_ref()
                .map(|m| (m, &self.map_sums[..m.points.len()])),
        };
        end_step(
            step,
            result,
            (&mut self.accumulators, &mut self.samples),
            &derived,
            time_s,
            outcome,
        );
        self.current += 1;
        Some(index)
    }

    /// A `[[limit]]` with reaction `controlled_stop` tripped at `time_s` (simulated, s, after
    /// the tick's step) with the vehicle at `speed_mps`: when the current step has an
    /// `on_fault` with a retry left, it ends as [`StepOutcome::Faulted`] and a recovery begins
    /// (a controlled stop, then its `goto`); true then. False: the plan has no answer (the
    /// plant's own reaction runs).
    pub fn fault(&mut self, time_s: f64, speed_mps: f64) -> bool {
        let index = self.current;
        let Some(step) = self.plan.steps.get(index) else {
            return false;
        };
        let Some(on_fault) = step.on_fault else {
            return false;
        };
        if self.recovery.is_some()
            || self.results[index].outcome != StepOutcome::Running
            || self.recoveries[index] >= on_fault.retries
        {
            return false;
        }
        self.recoveries[index] += 1;
        let derived = Derived {
            compliance: None,
            coast: None,
            coastdown: None,
            responses: None,
            map: None,
        };
        let result = &mut self.results[index];
        end_step(
            step,
            result,
            (&mut self.accumulators, &mut self.samples),
            &derived,
            time_s,
            StepOutcome::Faulted,
        );
        let (decel_mps2, _) = self.plan.stop;
        let stop = StopSpec {
            started_time_s: time_s,
            from_speed_mps: speed_mps.max(0.0),
            decel_mps2,
        };
        self.recovery = Some((stop, on_fault.goto));
        true
    }

    /// Whether a recovery's controlled stop is under way.
    pub fn recovering(&self) -> bool {
        self.recovery.is_some()
    }

    /// A recovery's tick: once the vehicle is slower than the stop speed, the plan goes on at
    /// the recovery's step, which (and every step after it) runs afresh.
    fn follow_recovery(&mut self, speed: Option<f64>) {
        let (Some((_, goto)), Some(v)) = (self.recovery, speed) else {
            return;
        };
        if v.abs() >= self.plan.stop.1 {
            return;
        }
        self.recovery = None;
        self.current = goto;
        for r in &mut self.results[goto..] {
            r.outcome = StepOutcome::Pending;
            r.start_s = f64::NAN;
            r.end_s = f64::NAN;
            r.values.iter_mut().for_each(|v| *v = f64::NAN);
            r.passed.iter_mut().for_each(|p| *p = None);
            r.limits.iter_mut().for_each(|l| *l = (f64::NAN, f64::NAN));
        }
    }

    /// The verdict over the steps that ended (a plan whose every step has ended has its final
    /// verdict).
    pub fn verdict(&self) -> Verdict {
        let failed = self.plan.steps.iter().zip(&self.results).any(|(step, r)| {
            matches!(r.outcome, StepOutcome::TimedOut | StepOutcome::Faulted)
                || step
                    .checks
                    .iter()
                    .zip(&r.passed)
                    .any(|(c, p)| c.severity == Severity::Fail && *p == Some(false))
        });
        if failed {
            Verdict::Failed
        } else {
            Verdict::Passed
        }
    }
}

/// What a step's kind computed itself, for its derived results.
struct Derived<'a> {
    compliance: Option<&'a TraceCompliance>,
    coast: Option<&'a Coast>,
    coastdown: Option<&'a CoastdownSpec>,
    responses: Option<&'a [StepResponse]>,
    map: Option<(&'a crate::program::EfficiencyMapSpec, &'a [[f64; 2]])>,
}

/// Ends `step` at `time_s`: its values from the accumulators (reset for the next step) and
/// its kind's derived results, its checks decided.
fn end_step(
    step: &Step,
    result: &mut StepResult,
    (accumulators, samples): (&mut [Accumulator], &mut [Vec<f64>]),
    derived: &Derived,
    time_s: f64,
    outcome: StepOutcome,
) {
    result.outcome = outcome;
    result.end_s = time_s;
    for (((m, acc), kept), v) in step
        .measures
        .iter()
        .zip(accumulators.iter_mut())
        .zip(samples.iter_mut())
        .zip(&mut result.values)
    {
        *v = match m.stat {
            Stat::Percentile(p) => percentile(kept, p),
            stat => acc.value(stat),
        };
        *acc = Accumulator::new();
        kept.clear();
    }
    let out = &mut result.values[step.measures.len()..];
    if let Some(c) = derived.compliance {
        crate::derived::drive(c, out);
    }
    if let (Some(coast), Some(spec)) = (derived.coast, derived.coastdown) {
        crate::derived::coastdown(spec, &coast.fits, coast.from_mps, out);
    }
    if let Some(r) = derived.responses {
        crate::derived::dyno_step(r, out);
    }
    if let Some((spec, sums)) = derived.map {
        crate::derived::efficiency_map(spec, sums, out);
    }
    for ((c, p), l) in step
        .checks
        .iter()
        .zip(&mut result.passed)
        .zip(&mut result.limits)
    {
        *l = c.limits(&result.values);
        *p = Some(c.passes(&result.values));
    }
}

/// The drive a `set` step holds: the previous step's end, with no acceleration.
fn held((drive, grade): (Drive, f64)) -> (Drive, f64) {
    match drive {
        Drive::Speed { speed_mps, .. } => (
            Drive::Speed {
                speed_mps,
                accel_mps2: 0.0,
            },
            grade,
        ),
        pedals => (pedals, grade),
    }
}

/// A coastdown's directive: past the start speed at full demand, then pedals released; the
/// grade's sign is the direction's.
fn coast_target(spec: &CoastdownSpec, coast: &Coast) -> (Drive, f64) {
    let grade = if coast.direction == 0 {
        spec.grade
    } else {
        -spec.grade
    };
    let drive = if coast.coasting {
        Drive::Pedals {
            accel: 0.0,
            brake: 0.0,
        }
    } else {
        Drive::Speed {
            speed_mps: spec.from_mps + 2.0 * COAST_LEAD_MPS,
            accel_mps2: 0.0,
        }
    };
    (drive, grade)
}

/// A coastdown's tick: past the start speed (or at the vehicle's top speed, below it) the
/// pedals are released; while coasting between the two speeds each tick is a sample
/// F = −m_eff·a; below the end speed the direction is done.
fn follow_coast(
    spec: &CoastdownSpec,
    coast: &mut Coast,
    elapsed_s: f64,
    speed: Option<f64>,
    accel: Option<f64>,
) {
    let (Some(v), Some(a)) = (speed, accel) else {
        return;
    };
    let d = coast.direction;
    if d >= 2 {
        return;
    }
    if !coast.coasting {
        if v > coast.best_mps + TOP_SPEED_GAIN_MPS || coast.best_s.is_nan() {
            coast.best_mps = v;
            coast.best_s = elapsed_s;
        }
        let at_top = elapsed_s - coast.best_s > TOP_SPEED_WAIT_S;
        if v >= spec.from_mps + COAST_LEAD_MPS || at_top {
            coast.coasting = true;
            coast.from_mps[d] = spec.from_mps.min(v - COAST_LEAD_MPS);
        }
        return;
    }
    if v < spec.to_mps {
        coast.direction += 1;
        coast.coasting = false;
        coast.best_mps = 0.0;
        coast.best_s = f64::NAN;
    } else if v <= coast.from_mps[d] {
        coast.fits[d].add(v, -spec.effective_mass_kg * a);
    }
}

/// An efficiency map's tick: inside a point's measuring window, its unit's mechanical power
/// (its own torque × shaft speed) and DC power are summed.
fn measure_map_point(
    m: &crate::program::EfficiencyMapSpec,
    sums: &mut [[f64; 2]],
    elapsed_s: f64,
    value: &impl Fn(Channel) -> Option<f64>,
) {
    let Some((i, true)) = m.point_at(elapsed_s) else {
        return;
    };
    let unit = m.sweeps[m.points[i].sweep].unit;
    let read = |field| value(Channel::Unit { unit, field });
    use hilrig_config::UnitChannel as U;
    if let (Some(t), Some(w), Some(p)) = (
        read(U::PuTorqueNm),
        read(U::ShaftSpeedRadps),
        read(U::ElectricalPowerW),
    ) && (t * w).is_finite()
        && p.is_finite()
    {
        sums[i][0] += t * w;
        sums[i][1] += p;
    }
}

/// The `p`-th percentile of `values` (reordered in place, no allocation): linear between the
/// order statistics at ⌊h⌋ and ⌊h⌋ + 1, h = (n − 1)·p/100; NaN for no values.
fn percentile(values: &mut [f64], p: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let h = (values.len() - 1) as f64 * p / 100.0;
    let lo = h.floor() as usize;
    let (_, x_lo, above) = values.select_nth_unstable_by(lo, f64::total_cmp);
    let x_lo = *x_lo;
    match above.iter().copied().min_by(f64::total_cmp) {
        Some(x_hi) => x_lo + (h - lo as f64) * (x_hi - x_lo),
        None => x_lo,
    }
}
