//! A test plan as the plant runs it: every step, measure and check resolved and checked, in
//! tables fixed at start-up. Nothing here is parsed or allocated while the rig runs.

use hilrig_config::Channel;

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
    /// What the measures are checked against when the step ends.
    pub checks: Vec<Check>,
}

/// The kinds of step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// A condition held (a speed or pedals, a grade).
    Hold,
    /// A speed or grade from → to over the step's duration.
    Ramp,
}

impl StepKind {
    /// Its name in a plan.
    pub fn name(self) -> &'static str {
        match self {
            StepKind::Hold => "hold",
            StepKind::Ramp => "ramp",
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
}

/// One statistic of a channel over a window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
}

impl Stat {
    /// Every statistic with its name in a plan.
    pub const ALL: [(Stat, &'static str); 6] = [
        (Stat::Mean, "mean"),
        (Stat::Min, "min"),
        (Stat::Max, "max"),
        (Stat::Rms, "rms"),
        (Stat::Integral, "integral"),
        (Stat::Final, "final"),
    ];

    /// Its name in a plan.
    pub fn name(self) -> &'static str {
        Stat::ALL
            .iter()
            .find(|(s, _)| *s == self)
            .map_or("?", |(_, n)| n)
    }
}

/// A result against bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// The check's name (the result's when the file gives none).
    pub name: String,
    /// Index of the measure it checks, in its step's [`Step::measures`].
    pub measure: usize,
    /// Lowest value that passes (inclusive); `-inf` when unbounded.
    pub low: f64,
    /// Highest value that passes (inclusive); `+inf` when unbounded.
    pub high: f64,
    /// What a failure means.
    pub severity: Severity,
}

impl Check {
    /// Whether `value` passes (a value that is not a number never does).
    pub fn passes(&self, value: f64) -> bool {
        value >= self.low && value <= self.high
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
