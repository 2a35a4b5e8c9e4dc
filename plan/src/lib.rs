//! Test plans: the sequence of steps a rig is taken through, what is measured in each step and
//! what each result is checked against, ending in a verdict.
//!
//! A test-bed engineer's day is steps — bring the rig to a condition, hold it, let it settle,
//! measure, check against a tolerance, go on — and a verdict at the end. A plan says that in a
//! TOML file:
//!
//! ```toml
//! [plan]
//! name = "steady-50"
//! rig = "builtin:awd-car"
//!
//! [[step]]
//! name = "accelerate"
//! kind = "ramp"
//! speed_kmh = [0.0, 50.0]
//! duration_s = 10.0
//!
//! [[step]]
//! name = "hold 50 km/h on 4 %"
//! kind = "hold"
//! speed_kmh = 50.0
//! grade = 0.04
//! duration_s = 20.0
//!   [[step.measure]]
//!   name = "speed"
//!   channel = "plant.speed_mps"
//!   stat = "mean"
//!   from_s = 5.0            # let it settle first
//!   [[step.check]]
//!   result = "speed"
//!   target = 13.889
//!   tolerance_pct = 1.0
//! ```
//!
//! [`compile`] checks a plan against its rig (channels are named as in `[[limit]]`) and refuses
//! it with every problem named (file, line of the step, key, reason). A [`Sequencer`] then runs
//! it tick by tick from tables fixed before the rig starts: nothing is parsed or allocated on
//! the hard-timed path, so lockstep runs of a plan are repeatable bit for bit.

#![warn(missing_docs)]

mod builtin;
mod compile;
pub mod compliance;
mod derived;
pub mod fit;
mod map_file;
mod program;
mod raw;
pub mod response;
mod sequencer;

pub use builtin::{BUILTIN_NAMES, builtin, read};
pub use compile::{compile, rig_of, why_fixed};
pub use derived::{COASTDOWN_RESULTS, DRIVE_RESULTS, DYNO_STEP_RESULTS, map_cell_name};
pub use map_file::map_file;
pub use program::{
    Bounds, Check, CoastdownSpec, Condition, DriveSpec, DynoStepSpec, EfficiencyMapSpec, End,
    MAX_PER_STEP, MAX_STEPS, MapPoint, Measure, OnFault, Parameter, Plan, Profile, Setting,
    Severity, Stat, Step, StepKind, Target, UnitSweep,
};
pub use sequencer::{Directive, Drive, DynoSetpoint, Sequencer, StepOutcome, StepResult, Verdict};
