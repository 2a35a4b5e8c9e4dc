//! # hilrig-model: the virtual vehicle of a hardware-in-the-loop powertrain rig
//!
//! Why this crate exists: the hard-timed plant process (1–10 kHz) must step a virtual vehicle
//! whose axles are driven by *real* power units on test stands. Each stand's dynamometer tracks
//! the shaft speed this model computes; the torque the stand measures at its shaft sensor comes
//! back as this model's input. Everything here is therefore
//!
//! * **pure** – no I/O, no global state, no clocks: the caller owns time;
//! * **allocation-free in [`Vehicle::step`]** – buffers are fixed arrays sized by [`MAX_AXLES`];
//! * **deterministic** – the same inputs give bit-identical outputs (no threads, no hashing,
//!   only IEEE-754 arithmetic in a fixed order);
//! * **f64 everywhere**, every quantity carrying its unit in its name.
//!
//! ## Modules
//! * [`road`] – road load (aero + rolling or coastdown A/B/C) and the road under the tyres;
//! * [`tyre`] – adhesion curves μ(κ) (Magic Formula, Burckhardt, presets, fit from the peak);
//! * [`params`] – vehicle/axle parameters and their validation;
//! * [`vehicle`] – the body, wheels, transient tyre slip, brakes with a stick phase, normal loads,
//!   inertia compensation of the stands' power units, the per-axle coupling to the stands
//!   (shaft torque in, the dyno speed-controlled — the default; or shaft speed in, the dyno
//!   torque-controlled with the load torque computed here) and the energy ledger;
//! * [`driver`] – a PI + feed-forward driver that turns a cycle into pedals;
//! * [`cycle`] – drive cycles (CSV, built-in segment tables, O(1) sampling);
//! * [`pedal`] – open-loop pedal profiles (accelerator/brake over time, no driver);
//! * [`route`] – grade as a function of distance and friction zones (e.g. an ice patch);
//! * [`energy`] – the energy equipment that feeds the units: diesel-generator set, DC link,
//!   battery or supercapacitor, brake resistor, the DC circuit's power-flow controller (which
//!   limits the units when the source cannot supply them) and the energy ledger.
//!
//! ## Sign conventions (all modules)
//! Forward is positive: speeds, accelerations, longitudinal forces on the body and torques that
//! drive the wheel forward are positive. Grade is rise/run, positive uphill. Brake torques and
//! normal loads are reported as non-negative magnitudes.
//!
//! The model's equations, sources and sign conventions are collected in `docs/physics.md`; the
//! equations used are restated beside the code so this crate stands on its own.

#![warn(missing_docs)]

pub mod cycle;
pub mod driver;
pub mod energy;
pub mod error;
pub mod params;
pub mod pedal;
pub mod road;
pub mod route;
pub mod table_text;
pub mod tyre;
pub mod vehicle;

pub use cycle::{Cycle, CycleError, CycleSample};
pub use driver::{Driver, DriverParams, Pedals};
pub use energy::{EnergyLedger, EnergyParams, EnergyStep, EnergySystem, UnitLimits};
pub use error::{ModelError, Parameter, ParameterItem};
pub use params::{AxleParams, DEFAULT_SUB_STEP_MAX_S, TandemBogie, VehicleParams};
pub use pedal::PedalProfile;
pub use road::{Road, RoadLoad, SMOOTH_SIGN_SPEED_MPS};
pub use route::{
    FrictionZone, MAX_FRICTION_SCALE, Route, ZoneFriction, grade_profile_from_csv_str,
};
pub use tyre::{TyreCurve, TyreParams};
pub use vehicle::{
    AxleCoupling, AxleInput, AxleState, Conditions, ConditionsError, Energy,
    MEASURED_SURFACE_SPEED_LIMIT_MPS, Vehicle, VehicleState,
};

/// Largest number of axles a [`Vehicle`] supports; fixes the size of every per-axle buffer so
/// that [`Vehicle::step`] never allocates.
pub const MAX_AXLES: usize = 8;

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f64 = 9.80665;
