//! A plan run tick by tick: which step is on, what it has the driver do, what its measures
//! have seen, and each step's results once it ends.
//!
//! Every table is sized when the sequencer is made, before the rig runs: a tick only reads the
//! plan and updates numbers in place, so the hard-timed path allocates nothing and a lockstep
//! run gives the same results every time. The plant calls, each tick:
//! 1. [`Sequencer::target`] before the vehicle step: the driver's target and the grade;
//! 2. [`Sequencer::observe`] after it, with the tick's channel values: the measures take them,
//!    and a step whose end has come ends (its checks are decided) and the next begins.

use crate::program::{End, Plan, Severity, Stat, Step, Target};
use hilrig_config::Channel;

/// What the driver does this tick, with the road grade.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Directive {
    /// The step it comes from (index into [`Plan::steps`]).
    pub step: usize,
    /// Track a speed, or hold pedals.
    pub drive: Drive,
    /// Road grade, rise/run, positive uphill.
    pub grade: f64,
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
}

impl StepOutcome {
    /// Its word in a report (`summary.json` `test.steps[].outcome`).
    pub fn name(self) -> &'static str {
        match self {
            StepOutcome::Pending => "pending",
            StepOutcome::Running => "running",
            StepOutcome::Completed => "completed",
            StepOutcome::TimedOut => "timed_out",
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
    /// Each measure's value, in the step's order (NaN: its window saw no tick).
    pub values: Vec<f64>,
    /// Each check's verdict, in the step's order (`None` until the step ends).
    pub passed: Vec<Option<bool>>,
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
        }
    }
}

/// A plan being run.
#[derive(Debug)]
pub struct Sequencer {
    plan: Plan,
    /// The step on now; `plan.steps.len()` once the plan is done.
    current: usize,
    /// The current step's accumulators, one per measure (sized for the longest step).
    accumulators: Vec<Accumulator>,
    results: Vec<StepResult>,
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
                values: vec![f64::NAN; s.measures.len()],
                passed: vec![None; s.checks.len()],
            })
            .collect();
        Sequencer {
            plan,
            current: 0,
            accumulators: vec![Accumulator::new(); widest],
            results,
        }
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
    /// first call of a step begins it at `time_s`.
    pub fn target(&mut self, time_s: f64) -> Option<Directive> {
        let step = self.plan.steps.get(self.current)?;
        let result = &mut self.results[self.current];
        if result.outcome == StepOutcome::Pending {
            result.outcome = StepOutcome::Running;
            result.start_s = time_s;
        }
        let elapsed_s = time_s - result.start_s;
        let drive = match step.target {
            Target::Speed(profile) => {
                let (speed_mps, accel_mps2) = profile.at(elapsed_s);
                Drive::Speed {
                    speed_mps: speed_mps.max(0.0),
                    accel_mps2,
                }
            }
            Target::Pedals { accel, brake } => Drive::Pedals { accel, brake },
        };
        Some(Directive {
            step: self.current,
            drive,
            grade: step.grade.at(elapsed_s).0,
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
        let index = self.current;
        let step = self.plan.steps.get(index)?;
        let result = &mut self.results[index];
        if result.outcome != StepOutcome::Running {
            return None;
        }
        let elapsed_s = time_s - result.start_s;
        for (m, acc) in step.measures.iter().zip(&mut self.accumulators) {
            if elapsed_s >= m.from_s
                && let Some(v) = value(m.channel)
                && v.is_finite()
            {
                acc.add(time_s, v);
            }
        }
        let outcome = match step.end {
            End::After(d) if elapsed_s >= d - 1e-9 => Some(StepOutcome::Completed),
            End::Until { condition, .. }
                if value(condition.channel).is_some_and(|v| condition.holds(v)) =>
            {
                Some(StepOutcome::Completed)
            }
            End::Until { timeout_s, .. } if elapsed_s >= timeout_s - 1e-9 => {
                Some(StepOutcome::TimedOut)
            }
            _ => None,
        }?;
        end_step(step, result, &mut self.accumulators, time_s, outcome);
        self.current += 1;
        Some(index)
    }

    /// The verdict over the steps that ended (a plan whose every step has ended has its final
    /// verdict).
    pub fn verdict(&self) -> Verdict {
        let failed = self.plan.steps.iter().zip(&self.results).any(|(step, r)| {
            r.outcome == StepOutcome::TimedOut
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

/// Ends `step` at `time_s`: its values from the accumulators (reset for the next step), its
/// checks decided.
fn end_step(
    step: &Step,
    result: &mut StepResult,
    accumulators: &mut [Accumulator],
    time_s: f64,
    outcome: StepOutcome,
) {
    result.outcome = outcome;
    result.end_s = time_s;
    for ((m, acc), v) in step
        .measures
        .iter()
        .zip(accumulators.iter_mut())
        .zip(&mut result.values)
    {
        *v = acc.value(m.stat);
        *acc = Accumulator::new();
    }
    for (c, p) in step.checks.iter().zip(&mut result.passed) {
        *p = Some(result.values.get(c.measure).is_some_and(|v| c.passes(*v)));
    }
}
