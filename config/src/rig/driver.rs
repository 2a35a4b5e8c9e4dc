//! The driver model, what it follows, and when a run ends: `[driver]` and `[run]`, resolved.

use hilrig_model::{Cycle, DriverParams, PedalProfile};

/// What the driver follows.
#[derive(Clone, Debug, PartialEq)]
pub enum CycleSpec {
    /// A speed-time table (built-in or CSV).
    Table {
        /// `builtin:NAME` or the CSV path as resolved.
        label: String,
        /// The table.
        cycle: Cycle,
    },
    /// No pedal, no brake: the vehicle coasts from its initial speed.
    Coast,
}

/// An open-loop pedal profile (`[driver] pedal_profile`): the plant applies these pedals
/// instead of the driver model's.
#[derive(Clone, Debug, PartialEq)]
pub struct PedalSpec {
    /// The CSV path as resolved, or `inline`.
    pub label: String,
    /// The profile (sample it with the plant's time).
    pub profile: PedalProfile,
}

/// The driver model and its cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Driver {
    /// The cycle to follow. [`CycleSpec::Coast`] when `pedal_profile` is given.
    pub cycle: CycleSpec,
    /// Open-loop pedals that replace the driver model (then `cycle` is `Coast`: no speed
    /// target). A separate field rather than a `CycleSpec` variant so that code matching on
    /// `CycleSpec` keeps compiling; a plant that does not know it would coast.
    pub pedal_profile: Option<PedalSpec>,
    /// Initial speed of vehicle and wheels, m/s.
    pub initial_speed_mps: f64,
    /// Driver PI and feed-forward parameters.
    pub params: DriverParams,
    /// Share of the brake pedal given to the units as regeneration, 0..1.
    pub regen_share: f64,
}

/// When a run ends.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLimits {
    /// Simulated time limit, s.
    pub duration_s: f64,
    /// After the cycle's end (coasting: at any time), end once slower than this, m/s.
    pub stop_below_mps: f64,
}
