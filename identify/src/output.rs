//! What an identification yields, and its writers: `identified.csv` and a JSON summary.

use crate::Tracking;
use crate::error::IdentifyError;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// RMS tracking error of the vehicle speed: model against record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SpeedTracking {
    /// RMS of (record − model) speed over all steps, m/s.
    pub rms_error_mps: f64,
    /// RMS of the record's speed, m/s (the reference of `rms_error_pct`).
    pub rms_signal_mps: f64,
    /// `rms_error_mps / rms_signal_mps`, % (the thesis reports 0.05–0.94 % for its tests).
    pub rms_error_pct: f64,
    /// Largest |record − model| speed, m/s.
    pub max_abs_error_mps: f64,
}

/// RMS tracking error of one axle's shaft speed: model against record.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ShaftSpeedTracking {
    /// RMS of (record − model) shaft speed, rad/s.
    pub rms_error_radps: f64,
    /// RMS of the record's shaft speed, rad/s.
    pub rms_signal_radps: f64,
    /// `rms_error_radps / rms_signal_radps`, %.
    pub rms_error_pct: f64,
    /// Largest |record − model| shaft speed, rad/s.
    pub max_abs_error_radps: f64,
}

/// Error of a torque estimate against the record's measured ("true") shaft torque.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TorqueError {
    /// RMS of (estimate − true) over all steps, N·m.
    pub rms_error_nm: f64,
    /// `rms_error_nm` as % of the axle unit's peak torque (`None` without a unit).
    pub rms_error_pct_of_peak: Option<f64>,
    /// Mean of (estimate − true), N·m: the bias part of the error.
    pub mean_error_nm: f64,
    /// Largest |estimate − true|, N·m.
    pub max_abs_error_nm: f64,
}

/// One axle's identified signals, one value per step (see [`Identification`] for the timing).
#[derive(Clone, Debug, PartialEq)]
pub struct AxleIdentification {
    /// Axle id (`[[axle]] id`).
    pub id: String,
    /// Peak torque of the axle's unit, N·m (`None` for an undriven axle).
    pub peak_torque_nm: Option<f64>,
    /// Share of the vehicle's wheel-force demand this axle's feed-forward takes, 0..1.
    pub torque_share: f64,
    /// Identified shaft torque at the stand's sensor, N·m, positive = driving; the mean over
    /// the step. This is the *total* driveline torque demand including any braking (the
    /// duplicate applies no friction brake: a deceleration the units could not deliver shows
    /// as negative shaft torque), and it excludes the unit's rotor inertia torque as a shaft
    /// sensor does: `unit_torque_nm − J_unit·α_shaft`.
    pub shaft_torque_nm: Vec<f64>,
    /// Identified torque of the power unit itself (air gap), N·m: what the model integrates,
    /// `shaft_torque_nm + J_unit·α_shaft`.
    pub unit_torque_nm: Vec<f64>,
    /// Shaft power at the sensor, W: `shaft_torque_nm` × the step's mean shaft speed; positive =
    /// the unit drives.
    pub shaft_power_w: Vec<f64>,
    /// The model's transient longitudinal slip κ' at the end of the step, dimensionless.
    pub slip: Vec<f64>,
    /// The model's normal load on the axle at the end of the step, N.
    pub fz_n: Vec<f64>,
    /// The model's shaft speed at the end of the step, rad/s.
    pub model_shaft_speed_radps: Vec<f64>,
    /// The record's shaft speed at the end of the step, rad/s (if recorded).
    pub record_shaft_speed_radps: Option<Vec<f64>>,
    /// Inverse-dynamics shaft torque at the sensor, N·m ([`crate::inverse_dynamics`]): from
    /// the speed trace alone, no slip, no model state.
    pub inverse_shaft_torque_nm: Vec<f64>,
    /// The record's measured shaft torque at mid-step, N·m (if recorded): the comparison.
    pub true_shaft_torque_nm: Option<Vec<f64>>,
    /// Shaft-speed tracking error (if the record has this axle's shaft speed).
    pub shaft_speed_tracking: Option<ShaftSpeedTracking>,
    /// Identified vs true torque (if the record has the true torque).
    pub torque_error: Option<TorqueError>,
    /// Inverse-dynamics vs true torque (if the record has the true torque).
    pub inverse_torque_error: Option<TorqueError>,
}

impl AxleIdentification {
    /// Energy delivered at the shaft sensor over the run, J: Σ `shaft_power_w`·Δ.
    pub fn shaft_energy_j(&self, step_s: f64) -> f64 {
        self.shaft_power_w.iter().sum::<f64>() * step_s
    }
}

/// The result of [`crate::identify`]. Row j describes model step j, from `time_s[j] − step_s`
/// to `time_s[j]`: torques and powers are the values held over the step (compare them with
/// signals at mid-step, as the `true_shaft_torque_nm` already are), speeds, slip and normal
/// loads are at the step's end, `time_s[j]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Identification {
    /// Where the record came from.
    pub origin: String,
    /// Which controllers tracked the record.
    pub tracking: Tracking,
    /// The model step Δ, s.
    pub step_s: f64,
    /// End time of each step (record time base), s.
    pub time_s: Vec<f64>,
    /// The record's vehicle speed at `time_s`, m/s.
    pub record_speed_mps: Vec<f64>,
    /// The model's vehicle speed at `time_s`, m/s.
    pub model_speed_mps: Vec<f64>,
    /// Per axle, in the rig's order.
    pub axles: Vec<AxleIdentification>,
    /// Vehicle speed tracking error.
    pub speed_tracking: SpeedTracking,
    /// The model's energy ledger over the run ([`hilrig_model::Energy`]).
    pub model_energy: hilrig_model::Energy,
    /// The model's kinetic energy at the end minus at the start, J (rotor inertias included).
    pub model_kinetic_energy_change_j: f64,
    /// Whether the record had the brake pedal, so the duplicate braked as the record did.
    pub brakes_from_record: bool,
    /// What the vehicle was doing over each step (for the errors by phase).
    pub phase: Vec<Phase>,
}

/// What the vehicle was doing over a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Moving, off the brake (or, without the pedal in the record, with the units driving).
    Driving,
    /// Moving with the brake pedal pressed (or, without it, with the units' torque negative).
    Braking,
    /// Below [`STANDSTILL_MPS`].
    Standstill,
}

impl Phase {
    /// Every phase with its name in `identify.json`.
    pub const ALL: [(Phase, &'static str); 3] = [
        (Phase::Driving, "driving"),
        (Phase::Braking, "braking"),
        (Phase::Standstill, "standstill"),
    ];
}

/// Below this record speed, m/s, a step is a standstill.
pub const STANDSTILL_MPS: f64 = 0.1;

/// `identify.json` `brakes` when the record had the brake pedal.
pub const BRAKES_FROM_RECORD: &str = "from record";
/// `identify.json` `brakes` when it had not.
pub const BRAKES_UNKNOWN: &str = "unknown: identified torque includes friction braking";

/// The JSON summary ([`Identification::summary`]): the figures, no time series.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Where the record came from.
    pub origin: String,
    /// `speed` or `shaft_speeds`.
    pub tracking: &'static str,
    /// Model step, s.
    pub step_s: f64,
    /// Steps identified.
    pub steps: usize,
    /// Record time span identified, s.
    pub duration_s: f64,
    /// Vehicle speed tracking.
    pub speed_tracking: SpeedTracking,
    /// [`BRAKES_FROM_RECORD`] or [`BRAKES_UNKNOWN`].
    pub brakes: &'static str,
    /// Per axle.
    pub axles: Vec<AxleSummary>,
    /// Model energy ledger, J.
    pub model_energy_j: EnergySummary,
}

/// One axle in the [`Summary`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AxleSummary {
    /// Axle id.
    pub id: String,
    /// Unit peak torque, N·m.
    pub peak_torque_nm: Option<f64>,
    /// Feed-forward share of the wheel-force demand.
    pub torque_share: f64,
    /// Largest |identified shaft torque|, N·m.
    pub max_abs_shaft_torque_nm: f64,
    /// Σ shaft power·Δ, J.
    pub shaft_energy_j: f64,
    /// Shaft-speed tracking, if recorded.
    pub shaft_speed_tracking: Option<ShaftSpeedTracking>,
    /// Identified vs true torque, if the record has it.
    pub torque_error: Option<TorqueError>,
    /// The same by phase (`driving`, `braking`, `standstill`; a phase with no step is absent),
    /// so the next limitation shows itself.
    pub torque_error_by_phase: Option<std::collections::BTreeMap<&'static str, TorqueError>>,
    /// Inverse dynamics vs true torque, if the record has it.
    pub inverse_torque_error: Option<TorqueError>,
}

/// [`hilrig_model::Energy`] as JSON, J.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EnergySummary {
    /// Into the driveline at the shaft (unit torque), J.
    pub shaft_j: f64,
    /// Kinetic energy change, J.
    pub kinetic_change_j: f64,
    /// Aero + rolling, J.
    pub aero_roll_j: f64,
    /// Potential energy gained, J.
    pub grade_j: f64,
    /// Tyre slip, J.
    pub tyre_slip_j: f64,
    /// Gear losses, J.
    pub gear_loss_j: f64,
    /// Friction brakes, J (0 for a record without the brake pedal: the duplicate then brakes
    /// with its units).
    pub brake_j: f64,
}

impl Identification {
    /// The figures as a serialisable struct.
    pub fn summary(&self) -> Summary {
        Summary {
            origin: self.origin.clone(),
            tracking: self.tracking.name(),
            step_s: self.step_s,
            steps: self.time_s.len(),
            duration_s: self.time_s.len() as f64 * self.step_s,
            speed_tracking: self.speed_tracking,
            axles: self
                .axles
                .iter()
                .map(|a| AxleSummary {
                    id: a.id.clone(),
                    peak_torque_nm: a.peak_torque_nm,
                    torque_share: a.torque_share,
                    max_abs_shaft_torque_nm: a
                        .shaft_torque_nm
                        .iter()
                        .fold(0.0, |m: f64, t| m.max(t.abs())),
                    shaft_energy_j: a.shaft_energy_j(self.step_s),
                    shaft_speed_tracking: a.shaft_speed_tracking,
                    torque_error: a.torque_error,
                    torque_error_by_phase: a
                        .true_shaft_torque_nm
                        .as_ref()
                        .map(|t| by_phase(&a.shaft_torque_nm, t, &self.phase, a.peak_torque_nm)),
                    inverse_torque_error: a.inverse_torque_error,
                })
                .collect(),
            brakes: if self.brakes_from_record {
                BRAKES_FROM_RECORD
            } else {
                BRAKES_UNKNOWN
            },
            model_energy_j: EnergySummary {
                shaft_j: self.model_energy.shaft_j,
                kinetic_change_j: self.model_kinetic_energy_change_j,
                aero_roll_j: self.model_energy.aero_roll_j,
                grade_j: self.model_energy.grade_j,
                tyre_slip_j: self.model_energy.tyre_slip_j,
                gear_loss_j: self.model_energy.gear_loss_j,
                brake_j: self.model_energy.brake_j,
            },
        }
    }

    /// The summary as JSON (non-finite numbers, which JSON cannot carry, become `null`).
    pub fn summary_json(&self) -> serde_json::Value {
        serde_json::to_value(self.summary()).unwrap_or(serde_json::Value::Null)
    }

    /// Writes `identified.csv` into `dir` (created if missing) and returns its path: one row
    /// per step, a header with units (`time [s]`, `front shaft_torque [N·m]`, …); optional
    /// columns (record shaft speed, true torque) only where the record had them.
    pub fn write_csv(&self, dir: &Path) -> Result<PathBuf, IdentifyError> {
        std::fs::create_dir_all(dir).map_err(|error| IdentifyError::Write {
            path: dir.to_path_buf(),
            error,
        })?;
        let path = dir.join("identified.csv");
        let text = self.csv_text();
        std::fs::write(&path, text).map_err(|error| IdentifyError::Write {
            path: path.clone(),
            error,
        })?;
        Ok(path)
    }

    /// The text of `identified.csv` ([`Identification::write_csv`]).
    pub fn csv_text(&self) -> String {
        let mut header: Vec<String> = vec![
            "time [s]".into(),
            "record speed [m/s]".into(),
            "model speed [m/s]".into(),
        ];
        for a in &self.axles {
            let id = &a.id;
            header.push(format!("{id} shaft_torque [N·m]"));
            header.push(format!("{id} unit_torque [N·m]"));
            header.push(format!("{id} shaft_power [W]"));
            header.push(format!("{id} slip [-]"));
            header.push(format!("{id} fz [N]"));
            header.push(format!("{id} model shaft_speed [rad/s]"));
            if a.record_shaft_speed_radps.is_some() {
                header.push(format!("{id} record shaft_speed [rad/s]"));
            }
            header.push(format!("{id} inverse shaft_torque [N·m]"));
            if a.true_shaft_torque_nm.is_some() {
                header.push(format!("{id} true shaft_torque [N·m]"));
            }
        }
        let mut out = String::with_capacity(64 * header.len() * (self.time_s.len() + 1));
        out.push_str(&header.join(","));
        out.push('\n');
        let cell = |out: &mut String, x: f64, first: bool| {
            if !first {
                out.push(',');
            }
            if x.is_finite() {
                let _ = write!(out, "{x}");
            }
        };
        for j in 0..self.time_s.len() {
            cell(&mut out, self.time_s[j], true);
            cell(&mut out, self.record_speed_mps[j], false);
            cell(&mut out, self.model_speed_mps[j], false);
            for a in &self.axles {
                cell(&mut out, a.shaft_torque_nm[j], false);
                cell(&mut out, a.unit_torque_nm[j], false);
                cell(&mut out, a.shaft_power_w[j], false);
                cell(&mut out, a.slip[j], false);
                cell(&mut out, a.fz_n[j], false);
                cell(&mut out, a.model_shaft_speed_radps[j], false);
                if let Some(w) = &a.record_shaft_speed_radps {
                    cell(&mut out, w[j], false);
                }
                cell(&mut out, a.inverse_shaft_torque_nm[j], false);
                if let Some(t) = &a.true_shaft_torque_nm {
                    cell(&mut out, t[j], false);
                }
            }
            out.push('\n');
        }
        out
    }
}

/// RMS, mean and max |·| of `estimate − truth`.
pub(crate) fn torque_error(estimate: &[f64], truth: &[f64], peak_nm: Option<f64>) -> TorqueError {
    let n = estimate.len().min(truth.len()).max(1) as f64;
    let (mut sum2, mut sum, mut max) = (0.0, 0.0, 0.0f64);
    for (e, t) in estimate.iter().zip(truth) {
        let d = e - t;
        sum2 += d * d;
        sum += d;
        max = max.max(d.abs());
    }
    let rms = (sum2 / n).sqrt();
    TorqueError {
        rms_error_nm: rms,
        rms_error_pct_of_peak: peak_nm.filter(|p| *p > 0.0).map(|p| 100.0 * rms / p),
        mean_error_nm: sum / n,
        max_abs_error_nm: max,
    }
}

/// The torque error over each phase's steps.
fn by_phase(
    estimate: &[f64],
    truth: &[f64],
    phase: &[Phase],
    peak_nm: Option<f64>,
) -> std::collections::BTreeMap<&'static str, TorqueError> {
    Phase::ALL
        .iter()
        .filter_map(|(p, name)| {
            let (e, t): (Vec<f64>, Vec<f64>) = estimate
                .iter()
                .zip(truth)
                .zip(phase)
                .filter(|(_, q)| *q == p)
                .map(|((e, t), _)| (*e, *t))
                .unzip();
            (!e.is_empty()).then(|| (*name, torque_error(&e, &t, peak_nm)))
        })
        .collect()
}

/// (RMS of record − model, RMS of record, max |record − model|).
pub(crate) fn tracking(record: &[f64], model: &[f64]) -> (f64, f64, f64) {
    let n = record.len().min(model.len()).max(1) as f64;
    let (mut e2, mut s2, mut max) = (0.0, 0.0, 0.0f64);
    for (r, m) in record.iter().zip(model) {
        e2 += (r - m) * (r - m);
        s2 += r * r;
        max = max.max((r - m).abs());
    }
    ((e2 / n).sqrt(), (s2 / n).sqrt(), max)
}
