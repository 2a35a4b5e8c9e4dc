//! # hilrig-identify: what a recorded test did not measure
//!
//! Why this crate exists: a test record — on a road, on a chassis dyno, or on a hilrig rig —
//! often has only the vehicle speed over time, sometimes each axle's shaft (motor) speed. The
//! doctoral thesis behind hilrig runs, in its "fully virtual" mode, a *virtual duplicate* of
//! the tested vehicle ([`hilrig_model::Vehicle`] with the rig's parameters) synchronised with
//! the record through tracking controllers; what the duplicate then computes is what was not
//! measured: each axle's shaft torque and power, wheel slip and normal load.
//!
//! * [`Record`] — the measured signals on a common time base: from a CSV
//!   ([`Record::from_csv_file`], format in [`csv`]) or a hilrig MCAP recording
//!   ([`Record::from_mcap_file`], timing in [`recording`]); resampled to the model step by
//!   linear interpolation ([`Record::resample`]).
//! * [`identify`] — direct dynamics with tracking controllers ([`method`]): speed only (one PI
//!   on vehicle speed and an assumed torque split), or speed and shaft speeds (one PI per axle).
//!   Options and gains: [`IdentifyOptions`].
//! * [`inverse_dynamics`] — the torque straight from the speed trace, for comparison.
//! * [`Identification`] — per step and axle: torque, power, slip, normal load, the inverse-
//!   dynamics torque; RMS tracking errors; torque errors against the record's true torques when
//!   it has them. [`Identification::write_csv`], [`Identification::summary_json`].
//!
//! ```no_run
//! use hilrig_identify::{IdentifyOptions, Record, identify, load_rig};
//! let rig = load_rig("builtin:awd-car").unwrap();
//! let record = Record::from_csv_file("test.csv".as_ref()).unwrap();
//! let id = identify(&rig, &record, &IdentifyOptions::default()).unwrap();
//! println!("{}", id.summary_json());
//! id.write_csv("out".as_ref()).unwrap();
//! ```
//!
//! ## Sign conventions and units
//! As in [`hilrig_model`]: forward is positive; torques that drive the wheel forward are
//! positive; grade is rise/run, positive uphill; SI units everywhere, every quantity carrying
//! its unit in its name.

#![warn(missing_docs)]

pub mod csv;
pub mod error;
pub mod method;
pub mod output;
pub mod record;
pub mod recording;

pub use error::IdentifyError;
pub use method::{
    DIVERGED_SPEED_ERROR_FRACTION, DIVERGED_SPEED_ERROR_MPS, IdentifyOptions,
    RECORD_STEPS_PER_WINDOW, Tracking, identify, inverse_dynamics,
};
pub use output::{
    AxleIdentification, AxleSummary, BRAKES_FROM_RECORD, BRAKES_UNKNOWN, EnergySummary,
    Identification, Phase, STANDSTILL_MPS, ShaftSpeedTracking, SpeedTracking, Summary, TorqueError,
};
pub use record::{AxleRecord, GAP_FACTOR, GAP_MAX_S, Record};
pub use recording::{ShaftSpeedSource, load_rig, rig_from_recording};
