//! The measured signals of one test on a common time base, and their resampling to the model's
//! step.
//!
//! Why one time base: the tracking controllers compare the record with the model step by step,
//! so every signal must be known at every model instant. The readers
//! ([`crate::csv`], [`crate::recording`]) bring their files onto the time base of the record's
//! own speed samples; [`Record::resample`] then interpolates linearly onto the model's grid
//! `t_k = t_0 + k·Δ`. Every signal is treated as a continuous quantity sampled at its time
//! (linear between samples): a torque that was held constant over a plant step is therefore
//! best recorded at the middle of that step (the recording reader does so).

use crate::error::IdentifyError;

/// A time step this many times the median step (or more than [`GAP_MAX_S`]) is a gap the
/// reader refuses: linear interpolation across it would invent the missing part of the test.
pub const GAP_FACTOR: f64 = 5.0;
/// Longest time step a record may have, s (see [`GAP_FACTOR`]).
pub const GAP_MAX_S: f64 = 2.0;

/// One axle's measured signals. `id` is the rig's axle id (`[[axle]] id`).
#[derive(Clone, Debug, PartialEq)]
pub struct AxleRecord {
    /// Axle id, as in the rig config.
    pub id: String,
    /// Measured shaft (motor) speed, rad/s, positive = forward; one per record sample. With it
    /// the axle's torque follows its own shaft speed ([`crate::Tracking::ShaftSpeeds`]).
    pub shaft_speed_radps: Option<Vec<f64>>,
    /// Measured shaft torque at the stand's sensor, N·m, positive = driving; one per record
    /// sample. Not used by the identification: kept only to compare the identified torque with
    /// (on a rig: the torque the plant's model was driven with — the "true" torque).
    pub shaft_torque_nm: Option<Vec<f64>>,
}

/// A recorded test: vehicle speed over time (required) and, per axle, optional shaft speed and
/// shaft torque. All vectors have the length of `time_s`.
#[derive(Clone, Debug, PartialEq)]
pub struct Record {
    /// Where it came from (a path, a label): named in every error message.
    pub origin: String,
    /// Sample times, s, finite and strictly increasing (need not start at 0 or be regular).
    pub time_s: Vec<f64>,
    /// Vehicle speed over ground, m/s, positive = forward.
    pub speed_mps: Vec<f64>,
    /// Road grade under the vehicle, rise/run, positive uphill; `None` = flat (or the rig's
    /// route profile, which replaces it when the route has one).
    pub grade: Option<Vec<f64>>,
    /// The brake pedal, 0..1, over the interval that ends at each sample (a hilrig recording's
    /// `/plant/state` `brake`; a CSV's `brake` column): the duplicate brakes as the record
    /// braked, through the rig's brake model, with the rig's `regen_share` of it on the units.
    /// `None`: not known — the identified torque then includes the friction braking.
    pub brake: Option<Vec<f64>>,
    /// Per-axle signals, any order, matched to the rig's axles by id; axles not listed have
    /// no measurement.
    pub axles: Vec<AxleRecord>,
}

impl Record {
    /// A record of vehicle speed only.
    pub fn from_speed(origin: &str, time_s: Vec<f64>, speed_mps: Vec<f64>) -> Record {
        Record {
            origin: origin.to_string(),
            time_s,
            speed_mps,
            grade: None,
            brake: None,
            axles: Vec::new(),
        }
    }

    /// The signals of axle `id`, if the record has any.
    pub fn axle(&self, id: &str) -> Option<&AxleRecord> {
        self.axles.iter().find(|a| a.id == id)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True without samples.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Time from the first to the last sample, s (0 for fewer than 2 samples).
    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    fn signal_error(&self, signal: &str, reason: String) -> IdentifyError {
        IdentifyError::Signal {
            file: self.origin.clone(),
            signal: signal.to_string(),
            reason,
        }
    }

    /// Checks what every use relies on: at least 2 samples; finite, strictly increasing times;
    /// every signal as long as `time_s` and finite; no gap ([`GAP_FACTOR`], [`GAP_MAX_S`]);
    /// axle ids unique. Errors name the signal and the sample (index and time).
    pub fn validate(&self) -> Result<(), IdentifyError> {
        let n = self.time_s.len();
        if n < 2 {
            return Err(self.signal_error(
                "time_s",
                format!("a record needs at least 2 samples, it has {n}"),
            ));
        }
        for (i, w) in self.time_s.windows(2).enumerate() {
            if !(w[0].is_finite() && w[1].is_finite()) || w[1] <= w[0] {
                return Err(self.signal_error(
                    "time_s",
                    format!(
                        "sample {}: time {} s is not finite or not after the previous {} s",
                        i + 1,
                        w[1],
                        w[0]
                    ),
                ));
            }
        }
        check_gaps(&self.time_s).map_err(|g| {
            self.signal_error(
                "time_s",
                format!(
                    "sample {}: {} (resampling across it would invent the missing test)",
                    g.index,
                    g.describe()
                ),
            )
        })?;
        let mut signals: Vec<(String, &[f64])> = vec![("speed_mps".into(), &self.speed_mps)];
        if let Some(g) = &self.grade {
            signals.push(("grade".into(), g));
        }
        if let Some(b) = &self.brake {
            if let Some(i) = b.iter().position(|v| !(0.0..=1.0).contains(v)) {
                return Err(self.signal_error(
                    "brake",
                    format!(
                        "sample {i} (t = {} s) is {}: a brake pedal is 0..1",
                        self.time_s[i], b[i]
                    ),
                ));
            }
            signals.push(("brake".into(), b));
        }
        for (k, a) in self.axles.iter().enumerate() {
            if self.axles[..k].iter().any(|b| b.id == a.id) {
                return Err(
                    self.signal_error(&format!("axle {}", a.id), "is given twice".to_string())
                );
            }
            if let Some(w) = &a.shaft_speed_radps {
                signals.push((format!("shaft_speed_{}_radps", a.id), w));
            }
            if let Some(t) = &a.shaft_torque_nm {
                signals.push((format!("shaft_torque_{}_nm", a.id), t));
            }
        }
        for (name, values) in signals {
            if values.len() != n {
                return Err(self.signal_error(
                    &name,
                    format!("has {} samples, the time base {n}", values.len()),
                ));
            }
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return Err(self.signal_error(
                    &name,
                    format!(
                        "sample {i} (t = {} s) is {} (not a finite number)",
                        self.time_s[i], values[i]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The record on the grid `t_k = t_0 + k·step_s`, k = 0..=K with t_K ≤ the last sample
    /// time (plus a 1e-9 relative tolerance), every signal interpolated linearly. Validates
    /// first ([`Record::validate`]); refuses a step that leaves fewer than 2 grid points.
    pub fn resample(&self, step_s: f64) -> Result<Record, IdentifyError> {
        self.validate()?;
        if !(step_s.is_finite() && step_s > 0.0) {
            return Err(
                self.signal_error("time_s", format!("resampling step {step_s} s is not > 0"))
            );
        }
        let t0 = self.time_s[0];
        let span_s = self.duration_s();
        let last = (span_s / step_s * (1.0 + 1e-9)).floor() as usize;
        if last < 1 {
            return Err(self.signal_error(
                "time_s",
                format!("the record lasts {span_s} s, shorter than one model step of {step_s} s"),
            ));
        }
        let grid: Vec<f64> = (0..=last).map(|k| t0 + k as f64 * step_s).collect();
        let at = |values: &[f64]| interpolate(&self.time_s, values, &grid);
        Ok(Record {
            origin: self.origin.clone(),
            speed_mps: at(&self.speed_mps),
            grade: self.grade.as_deref().map(at),
            brake: self.brake.as_deref().map(at),
            axles: self
                .axles
                .iter()
                .map(|a| AxleRecord {
                    id: a.id.clone(),
                    shaft_speed_radps: a.shaft_speed_radps.as_deref().map(at),
                    shaft_torque_nm: a.shaft_torque_nm.as_deref().map(at),
                })
                .collect(),
            time_s: grid,
        })
    }
}

/// A time step the reader refuses: between samples `index − 1` and `index`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Gap {
    /// Index of the sample after the gap.
    pub index: usize,
    /// The step, s.
    pub step_s: f64,
    /// The record's median step, s.
    pub median_s: f64,
}

impl Gap {
    pub(crate) fn describe(&self) -> String {
        format!(
            "a gap of {} s in time (the median step is {} s; steps over {GAP_FACTOR}× the median \
             or over {GAP_MAX_S} s are refused)",
            short(self.step_s),
            short(self.median_s)
        )
    }
}

/// `x` with at most 9 significant decimals and no trailing zeros (0.6000000000000001 → "0.6").
pub(crate) fn short(x: f64) -> String {
    let text = format!("{x:.9}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text.is_empty() || text == "-" {
        "0".to_string()
    } else {
        text.to_string()
    }
}

/// The first gap of strictly increasing `time_s`, if any (see [`GAP_FACTOR`]).
pub(crate) fn check_gaps(time_s: &[f64]) -> Result<(), Gap> {
    if time_s.len() < 2 {
        return Ok(());
    }
    let mut steps: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    let median_s = {
        let mut sorted = steps.clone();
        sorted.sort_by(f64::total_cmp);
        let m = sorted.len();
        if m % 2 == 1 {
            sorted[m / 2]
        } else {
            0.5 * (sorted[m / 2 - 1] + sorted[m / 2])
        }
    };
    for (i, step_s) in steps.drain(..).enumerate() {
        if step_s > GAP_FACTOR * median_s || step_s > GAP_MAX_S {
            return Err(Gap {
                index: i + 1,
                step_s,
                median_s,
            });
        }
    }
    Ok(())
}

/// `values` (at strictly increasing `times`) at each of the increasing `at` times, linearly;
/// the end values hold outside.
pub(crate) fn interpolate(times: &[f64], values: &[f64], at: &[f64]) -> Vec<f64> {
    let n = times.len();
    let mut out = Vec::with_capacity(at.len());
    let mut k = 0usize;
    for &t in at {
        if n == 0 {
            out.push(f64::NAN);
            continue;
        }
        if t <= times[0] {
            out.push(values[0]);
            continue;
        }
        if t >= times[n - 1] {
            out.push(values[n - 1]);
            continue;
        }
        while k + 1 < n && times[k + 1] <= t {
            k += 1;
        }
        while k > 0 && times[k] > t {
            k -= 1;
        }
        let (t0, t1) = (times[k], times[k + 1]);
        let f = (t - t0) / (t1 - t0);
        out.push(values[k] + (values[k + 1] - values[k]) * f);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_is_linear_and_holds_the_ends() {
        let t = [0.0, 1.0, 3.0];
        let v = [0.0, 10.0, 30.0];
        let out = interpolate(&t, &v, &[-1.0, 0.0, 0.5, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(out, vec![0.0, 0.0, 5.0, 10.0, 20.0, 30.0, 30.0]);
    }

    #[test]
    fn resampling_keeps_a_regular_record_and_refuses_a_gap() {
        let t: Vec<f64> = (0..11).map(|k| k as f64 * 0.1).collect();
        let v: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        let r = Record::from_speed("test", t.clone(), v.clone());
        let g = r.resample(0.05).unwrap();
        assert_eq!(g.len(), 21);
        for (t, v) in g.time_s.iter().zip(&g.speed_mps) {
            assert!((v - 2.0 * t).abs() < 1e-12);
        }
        let mut t2 = t;
        for x in t2.iter_mut().skip(6) {
            *x += 1.0;
        }
        let err = Record::from_speed("gappy", t2, v).validate().unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("gappy") && text.contains("sample 6") && text.contains("gap"),
            "{text}"
        );
    }

    #[test]
    fn a_non_finite_sample_is_named() {
        let mut r = Record::from_speed("x", vec![0.0, 1.0, 2.0], vec![0.0, 1.0, 2.0]);
        r.axles.push(AxleRecord {
            id: "front".into(),
            shaft_speed_radps: Some(vec![0.0, f64::NAN, 1.0]),
            shaft_torque_nm: None,
        });
        let text = r.validate().unwrap_err().to_string();
        assert!(
            text.contains("shaft_speed_front_radps") && text.contains("sample 1"),
            "{text}"
        );
    }
}
