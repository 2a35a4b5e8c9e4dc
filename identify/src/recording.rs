//! A record from a hilrig recording (the logger's MCAP file), read with
//! [`hilrig_report::recording::Recording`].
//!
//! What is taken, and at which times (the logger's timing, `processes/logger/src/writer.rs`):
//! * vehicle speed: `/plant/state` `speed_mps` at each row's log time — the plant's state at
//!   the end of its step (tick k is logged at (k+1)·Δ); `grade` likewise;
//! * per driven axle, from `/axle/<id>/feedback` (logged at `consumed_tick`·Δ):
//!   * `shaft_speed_radps` at (`tick_echo` + 1)·Δ — the stand measured it while tracking the
//!     command of tick `tick_echo`, i.e. at the model's instant (tick_echo + 1)·Δ; on time this
//!     is `consumed_tick`·Δ, and for an answer reused late it is the older instant it belongs
//!     to (without `tick_echo`, `consumed_tick`·Δ);
//!   * `shaft_torque_nm` at (`consumed_tick` + ½)·Δ — the plant held it over the step from
//!     `consumed_tick`·Δ to (`consumed_tick` + 1)·Δ, so it is a step mean, placed mid-step.
//!
//! Both are interpolated linearly onto the state's times (held at the ends). Rows that repeat
//! the previous time (a terminal state) are dropped; a gap in the state's times is refused as
//! for a CSV ([`crate::GAP_FACTOR`]).
//!
//! **Which shaft speed** ([`ShaftSpeedSource`]). On a rig the recorded vehicle speed is the
//! plant model's own, while the feedback's shaft speed is the stand's measurement: the model's
//! shaft speed plus the dyno's speed-tracking error. A duplicate that tracks both reconstructs
//! the slip between them, and so also that tracking error: on the recordings of the
//! integration tests (the built-in car launching, 4 s) the shaft speeds differ from the
//! model's by ≈ 0.19 rad/s RMS, and the identified torque errs by 1.4 % of peak with the
//! measured shaft speeds, 0.6 % from the speed alone, 0.3 % with the model's shaft speeds
//! ([`ShaftSpeedSource::PlantModel`]: `/axle/<id>/command` `shaft_speed_setpoint_radps`, the
//! speed the plant commanded, logged with the state). Over the built-in rigs' default 190 s
//! cycles the stands' tracking error is small, 0.025–0.031 rad/s RMS on every axle, but what
//! the duplicate makes of it grows with the vehicle's inertia at each shaft,
//! J_i = m_eff·r²/(G²·n) (its shaft-speed loop adds J_i·kp·e): 1.3 kg·m² on the car, 87 kg·m²
//! on the 6×6 truck (24 t, G = 5, three axles), so tracking the measured speeds costs the car
//! 0.16 % of peak and the truck 2 %, the commanded ones 0.09 % and 0.2 %. The commanded speed
//! is the virtual wheel's, exactly what the duplicate models, so [`Record::from_recording`]
//! takes it by default; the measured one stays available (`--shaft-speeds measured`) for the
//! stand's own view.

use crate::error::IdentifyError;
use crate::record::{AxleRecord, Record, interpolate};
use hilrig_config::Rig;
use hilrig_ipc_schema::recording::{fields, meta, topic};
use hilrig_report::recording::{Recording, Table};
use std::path::Path;

impl Record {
    /// Reads the MCAP recording at `path` and takes its record ([`Record::from_recording`]).
    pub fn from_mcap_file(path: &Path) -> Result<Record, IdentifyError> {
        let rec = Recording::open(path)?;
        Record::from_recording(&rec)
    }

    /// The record of a hilrig recording (module doc: which fields, at which times), with the
    /// plant's commanded shaft speeds ([`ShaftSpeedSource::PlantModel`]). Axles without a unit
    /// (no feedback topic) have no signals. Errors name the file, topic and field.
    pub fn from_recording(rec: &Recording) -> Result<Record, IdentifyError> {
        Record::from_recording_with(rec, ShaftSpeedSource::PlantModel)
    }

    /// As [`Record::from_recording`], with the shaft speeds from `source`.
    pub fn from_recording_with(
        rec: &Recording,
        source: ShaftSpeedSource,
    ) -> Result<Record, IdentifyError> {
        let file = rec.path.display().to_string();
        let missing = |signal: String, reason: &str| IdentifyError::Signal {
            file: file.clone(),
            signal,
            reason: reason.to_string(),
        };
        let (state_topic, f) = (topic::PLANT_STATE, fields::PLANT_STATE);
        let state = rec.table(state_topic).ok_or_else(|| {
            missing(
                state_topic.to_string(),
                &format!("the recording has no vehicle state (no {state_topic} topic)"),
            )
        })?;
        let speed_name = f.speed_mps.name;
        let speed = state.numbers(speed_name).ok_or_else(|| {
            missing(
                format!("{state_topic} {speed_name}"),
                &format!("the vehicle state has no numeric {speed_name} field"),
            )
        })?;
        let grade = state.numbers(f.grade.name);
        let brake = state.numbers(f.brake.name);
        let times = state.times_s();
        let mut time_s = Vec::with_capacity(times.len());
        let mut speed_mps = Vec::with_capacity(times.len());
        let mut grade_v = Vec::with_capacity(times.len());
        let mut brake_v = Vec::with_capacity(times.len());
        for (i, &t) in times.iter().enumerate() {
            if let Some(&prev) = time_s.last() {
                if t == prev {
                    continue; // a repeated (terminal) state
                }
                if t < prev {
                    return Err(missing(
                        format!("{state_topic} log time"),
                        &format!("row {i}: log time {t} s goes back from {prev} s"),
                    ));
                }
            }
            if !speed[i].is_finite() {
                return Err(missing(
                    format!("{state_topic} {speed_name}"),
                    &format!("row {i} (t = {t} s) has no finite speed (null in the file)"),
                ));
            }
            time_s.push(t);
            speed_mps.push(speed[i]);
            grade_v.push(grade.map_or(0.0, |g| if g[i].is_finite() { g[i] } else { 0.0 }));
            brake_v.push(brake.map_or(0.0, |b| if b[i].is_finite() { b[i] } else { 0.0 }));
        }
        let period_s = rec.period_s().ok_or_else(|| {
            missing(
                meta::RATE_HZ.to_string(),
                &format!(
                    "the recording says neither its rate (metadata {}) nor ticks to derive it",
                    meta::RATE_HZ
                ),
            )
        })?;
        let mut axles = Vec::new();
        for axle in &rec.info.axles {
            let feedback = topic::axle_feedback(&axle.id);
            let Some(fb) = rec.table(&feedback) else {
                continue; // undriven, or no feedback recorded
            };
            let (mut speed_at, torque_at) = feedback_series(fb, period_s, &file, &feedback)?;
            if source == ShaftSpeedSource::PlantModel {
                speed_at = command_series(rec, &axle.id, &file)?;
            }
            let series = |points: Vec<(f64, f64)>| -> Option<Vec<f64>> {
                if points.is_empty() {
                    return None;
                }
                let (t, v): (Vec<f64>, Vec<f64>) = points.into_iter().unzip();
                Some(interpolate(&t, &v, &time_s))
            };
            axles.push(AxleRecord {
                id: axle.id.clone(),
                shaft_speed_radps: series(speed_at),
                shaft_torque_nm: series(torque_at),
            });
        }
        let record = Record {
            origin: file.clone(),
            time_s,
            speed_mps,
            grade: grade.map(|_| grade_v),
            brake: brake.map(|_| brake_v),
            axles,
        };
        record.validate()?;
        Ok(record)
    }
}

/// Where [`Record::from_recording_with`] takes the shaft speeds from (module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShaftSpeedSource {
    /// The stands' measurement: `/axle/<id>/feedback` `shaft_speed_radps`.
    Measured,
    /// The plant model's shaft speed, the stands' setpoint: `/axle/<id>/command`
    /// `shaft_speed_setpoint_radps` at its log time (consistent with the recorded vehicle
    /// speed, which is the model's too). The default (module doc: why).
    #[default]
    PlantModel,
}

type Series = Vec<(f64, f64)>;

/// (time, commanded shaft speed) of axle `id`, sorted, one per time (the first: a terminal
/// command repeats the last tick), non-finite values left out.
fn command_series(rec: &Recording, id: &str, file: &str) -> Result<Series, IdentifyError> {
    let command = topic::axle_command(id);
    let setpoint = fields::AXLE_COMMAND.shaft_speed_setpoint_radps.name;
    let missing = |reason: &str| IdentifyError::Signal {
        file: file.to_string(),
        signal: format!("{command} {setpoint}"),
        reason: reason.to_string(),
    };
    let table = rec
        .table(&command)
        .ok_or_else(|| missing("the recording has no command topic for this axle"))?;
    let w = table
        .numbers(setpoint)
        .ok_or_else(|| missing(&format!("the commands have no numeric {setpoint}")))?;
    let mut points: Series = table
        .times_s()
        .into_iter()
        .zip(w.iter().copied())
        .filter(|(_, w)| w.is_finite())
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points.dedup_by(|b, a| a.0 == b.0);
    Ok(points)
}

/// (time, shaft speed) and (time, shaft torque) points of one feedback table, sorted by time,
/// one per time, non-finite values left out.
fn feedback_series(
    fb: &Table,
    period_s: f64,
    file: &str,
    topic: &str,
) -> Result<(Series, Series), IdentifyError> {
    let f = fields::AXLE_FEEDBACK;
    let consumed_name = f.consumed_tick.name;
    let consumed = fb
        .numbers(consumed_name)
        .ok_or_else(|| IdentifyError::Signal {
            file: file.to_string(),
            signal: format!("{topic} {consumed_name}"),
            reason: format!(
                "the feedback has no {consumed_name}: its samples cannot be placed in time"
            ),
        })?;
    let echo = fb.numbers(f.tick_echo.name);
    let mut speed_at = Vec::new();
    let mut torque_at = Vec::new();
    for i in 0..fb.len() {
        let c = consumed[i];
        if !c.is_finite() {
            continue;
        }
        let measured_tick = echo
            .map(|e| e[i] + 1.0)
            .filter(|t| t.is_finite() && *t <= c)
            .unwrap_or(c);
        if let Some(w) = fb.numbers(f.shaft_speed_radps.name).map(|v| v[i])
            && w.is_finite()
        {
            speed_at.push((measured_tick * period_s, w));
        }
        if let Some(t) = fb.numbers(f.shaft_torque_nm.name).map(|v| v[i])
            && t.is_finite()
        {
            torque_at.push(((c + 0.5) * period_s, t));
        }
    }
    for points in [&mut speed_at, &mut torque_at] {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        points.dedup_by(|b, a| a.0 == b.0);
    }
    Ok((speed_at, torque_at))
}

/// The rig a recording was made with: its recorded config text (`rec.info.config_text`),
/// parsed and validated as the plant did; relative paths in it (a cycle CSV) resolve from the
/// recording's folder.
pub fn rig_from_recording(rec: &Recording) -> Result<Rig, IdentifyError> {
    let label = format!(
        "{} (recorded in {})",
        rec.info.config.as_deref().unwrap_or("config"),
        rec.path.display()
    );
    let text = rec
        .info
        .config_text
        .as_deref()
        .ok_or_else(|| IdentifyError::Config {
            label: label.clone(),
            message: "the recording holds no config text: give the rig config yourself".into(),
        })?;
    hilrig_config::parse(text, &label, rec.path.parent()).map_err(|e| IdentifyError::Config {
        label,
        message: e.to_string(),
    })
}

/// Loads a rig config (`builtin:NAME` or a path) with [`hilrig_config::load`].
pub fn load_rig(spec: &str) -> Result<Rig, IdentifyError> {
    hilrig_config::load(spec).map_err(|e| IdentifyError::Config {
        label: spec.to_string(),
        message: e.to_string(),
    })
}
