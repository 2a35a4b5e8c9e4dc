//! Direct dynamics with tracking controllers (the thesis's "fully virtual" mode), and inverse
//! dynamics for comparison.
//!
//! # Direct dynamics
//!
//! A [`hilrig_model::Vehicle`] with the rig's parameters — the virtual duplicate — is stepped
//! over the record with step Δ (`1/rate_hz`), on the rig's route. Its axles are coupled as on a
//! rig in speed mode (unit torque in, [`hilrig_model::AxleCoupling::ShaftTorque`]). When the
//! record has the brake pedal ([`crate::Record::brake`]) the duplicate brakes as the record
//! braked: each axle's friction brake at the pedal's share after the rig's `regen_share` (that
//! share is a torque request the units answered, so it stays in their torque, as in the
//! plant), through the model's own brake (sliding at its capacity, holding at a standstill),
//! and each unit's feed-forward adds its own wheel's brake torque. Without the pedal no friction
//! brake is applied, so braking is done by the shaft torques: **the identified torque is then
//! the total driveline torque demand, braking included** (the negative part is what units *and*
//! brakes together did, referred to the shaft).
//! Each step the unit torques come from controllers that make the duplicate follow the record;
//! what the duplicate then computes — shaft torque and power, slip, normal loads — is the
//! identification.
//!
//! **Feed-forward** (both modes). The wheel-force demand of the record over step k (from t_k to
//! t_k + Δ), `F_w = m_eff·a + F_road(v) + m·g·sin θ`, `m_eff = m + Σ J_eff,i/r_i²` (wheels and
//! rotors accelerate with the body), θ from the rig's route profile at the record's distance,
//! else the record's grade. `v` and `a` are the record's speed and acceleration at mid-step
//! from a least-squares quadratic through the samples of a centred window of
//! [`IdentifyOptions::accel_window_s`]: no phase shift, exact for a constant acceleration, and
//! a noise filter (a raw difference quotient turns 1 mm/s of speed noise into 1.4 m/s² at
//! 1 kHz). Its price is a low-pass on the acceleration, `H = 3·(sin x − x·cos x)/x³` with
//! `x = π·f·W` (W the window): at the default 0.1 s, −0.3 % at 1 Hz, −3.4 % at 2 Hz, −22 % at
//! 5 Hz. Axle i takes the share s_i of F_w ([`IdentifyOptions::torque_split`]; default:
//! proportional to each axle's unit peak torque): wheel torque `s_i·F_w·r_i`, unit torque
//! `s_i·F_w·r_i/(G_i·η_i)` with η = η_drive while the wheel torque drives (T·ω ≥ 0) and
//! 1/η_overrun in overrun, as the model's gear does. The feed-forward looks half a step ahead
//! (the mid-step acceleration): offline that is free, and it removes the one-step delay a
//! causal controller would have to correct.
//!
//! **Speed only** ([`Tracking::Speed`]). One PI on the speed error e = v_record − v_model at the
//! start of the step adds `m_eff·(kp·e + ki·∫e dt)` to F_w before the split. Normalised by
//! m_eff, `kp` (1/s) is the bandwidth the loop would have on a rigid vehicle and `ki` (1/s²)
//! how fast a persistent force error (a wrong road load or mass) is integrated away
//! (`ki = kp²` puts the two poles at damping 0.5). Because the feed-forward already supplies the
//! force the record needs, the PI only corrects what the feed-forward cannot know: the
//! wheel–tyre lag between a torque and the body's response, the sub-step integration, the η
//! switch at zero torque. It corrects only below its bandwidth: at frequency f a feed-forward
//! error δT is reduced to about (2π·f/kp)·δT. The split stays the assumed one: speed alone
//! cannot tell which axle pushed.
//!
//! **Speed and every driven axle's shaft speed** ([`Tracking::ShaftSpeeds`]). No vehicle speed
//! PI; instead one PI per driven axle on its shaft-speed error e_i = ω_record,i − ω_model,i
//! (start of the step) adds `J_i·(kp·e_i + ki·∫e_i dt)` to that axle's feed-forward unit torque,
//! `J_i = m_eff·r_i²/(G_i²·n)` the vehicle's inertia seen at the shaft, shared among the n
//! tracked axles (so the common mode — all axles together moving the vehicle — has bandwidth
//! kp). Each axle's torque then follows its own shaft speed: the feed-forward split is only a
//! starting point, the vehicle speed follows through the tyres, and the model's slip comes out
//! of the difference between wheel and body speed. The *differential* mode — one axle's torque
//! up, another's down — only changes the slips: a torque change ΔT moves the shaft speed by
//! `K_d·ΔT`, `K_d = G²·η·v/(r²·F_z·C_κ)` (C_κ the tyre's slip stiffness), a gain that grows with
//! speed (car front axle at 8 m/s: 0.019 rad/s per N·m). There the PI acts as an integrator of rate
//! `λ = J_i·ki·K_d/(1 + J_i·kp·K_d)` (car at 8 m/s, default gains: ≈ 6–7 /s), which is what finds
//! a wrong split. Above the tyre mode the plant is the wheel alone (J_wheel = J_eff/G² at the
//! shaft), so the loop's crossover there is kp·J_i/J_wheel: 330 rad/s for the car, 630 rad/s for
//! the 6×6 truck at the default kp = 20 /s, which must stay well below the Nyquist rate π/Δ.
//!
//! **Gains: the trade-off.** A low gain leaves the duplicate undistorted — its torques are the
//! feed-forward, smooth, and measurement noise hardly enters — but the model drifts from the
//! record where the feed-forward is wrong (a wrong split, a lag). A high gain tracks tighter,
//! but turns noise on the record into torque (kp·m_eff·σ_v on the wheel force; kp·J_i·σ_ω on an
//! axle), and loses stability: the speed loop closes through the lightly damped wheel–tyre mode
//! (ω_n ≈ 130 rad/s on the car, damping ratio down to ≈ 0.06 near 4 m/s), the shaft loops
//! through the one-step delay at their wheel-level crossover. The defaults
//! ([`IdentifyOptions::default`]) come from the gain sweeps of `tests/closed_loop.rs` on a
//! clean and on a noisy record (σ_v = 0.01 m/s, σ_ω = 0.05 rad/s at 1 kHz); the figures are in
//! the field docs.
//!
//! # Inverse dynamics ([`inverse_dynamics`])
//!
//! The feed-forward alone: each axle's torque straight from the speed trace, no model state, no
//! slip, no tyre dynamics. It needs no simulation and cannot drift, but it says nothing about
//! slip or normal loads and knows the split only by assumption.

use crate::Record;
use crate::error::IdentifyError;
use crate::output::{
    AxleIdentification, Identification, Phase, STANDSTILL_MPS, ShaftSpeedTracking, SpeedTracking,
    torque_error, tracking,
};
use hilrig_config::Rig;
use hilrig_model::{AxleInput, GRAVITY_MPS2, MAX_AXLES, Vehicle};
use serde::Serialize;

/// The duplicate counts as having lost the record ([`IdentifyError::Diverged`]) when its speed
/// is further from the record's than this, m/s, plus [`DIVERGED_SPEED_ERROR_FRACTION`] of the
/// record's speed. Tracking errors are normally millimetres per second; this is far outside.
pub const DIVERGED_SPEED_ERROR_MPS: f64 = 2.0;
/// See [`DIVERGED_SPEED_ERROR_MPS`].
pub const DIVERGED_SPEED_ERROR_FRACTION: f64 = 0.2;

/// The feed-forward's fit window spans at least this many of the record's own (median) time
/// steps ([`IdentifyOptions::accel_window_s`]).
pub const RECORD_STEPS_PER_WINDOW: f64 = 3.0;

/// Which controllers make the duplicate track the record (module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Tracking {
    /// [`Tracking::ShaftSpeeds`] when the record has the shaft speed of every driven axle,
    /// else [`Tracking::Speed`].
    #[default]
    Auto,
    /// One PI on vehicle speed; the torque split is the assumed one.
    Speed,
    /// One PI per driven axle on its shaft speed (every driven axle must be recorded).
    ShaftSpeeds,
}

impl Tracking {
    /// `auto`, `speed` or `shaft_speeds`.
    pub fn name(self) -> &'static str {
        match self {
            Tracking::Auto => "auto",
            Tracking::Speed => "speed",
            Tracking::ShaftSpeeds => "shaft_speeds",
        }
    }
}

/// Settings of [`identify`]. The gains are normalised by the inertia they act on (module doc),
/// so the same values are a sound start for a car and for a truck (its heavier shaft loops turn
/// the same shaft-speed noise into more torque: lower them for a noisy truck record).
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyOptions {
    /// Which controllers ([`Tracking::Auto`] by default).
    pub tracking: Tracking,
    /// Vehicle speed PI, proportional: the loop bandwidth on a rigid vehicle, 1/s (rad/s).
    /// Default 5: on the car's test profile (30 s, 0.1 + 0.45 Hz) it gives 0.054 % of peak
    /// torque RMS error on a clean record and 0.47 % on a noisy one, against 0.16 % / 0.43 % at
    /// kp = 2 and 0.014 % / 0.65 % at kp = 10 (lowest sum of the two at 5); the duplicate loses
    /// the record at kp = 40 (the loop closes through the wheel–tyre mode).
    pub speed_kp_per_s: f64,
    /// Vehicle speed PI, integral, 1/s². Default 25 (= kp²: damping 0.5).
    pub speed_ki_per_s2: f64,
    /// Shaft-speed PIs, proportional: the common-mode bandwidth, 1/s (rad/s). Default 20: on the
    /// car with a wandering split it gives 0.29 % of peak torque RMS error on a clean record and
    /// 0.37 % on a noisy one (the lowest noisy figure of 10, 20, 40: 1.0 % at 10, 0.44 % at 40);
    /// the 6×6 truck's wheel-level loop oscillates from kp = 60 and diverges at 80.
    pub shaft_speed_kp_per_s: f64,
    /// Shaft-speed PIs, integral, 1/s². Default 400 (= kp²: damping 0.5 in the common mode;
    /// the differential mode's split-finding rate λ grows with it, see the module doc).
    pub shaft_speed_ki_per_s2: f64,
    /// Share of the wheel-force demand per axle, in the rig's axle order (any scale, ≥ 0, not
    /// all 0; normalised to sum 1). `None`: proportional to each axle's unit peak torque
    /// (undriven axles 0).
    pub torque_split: Option<Vec<f64>>,
    /// Width of the centred window of the least-squares fit that gives the feed-forward its
    /// speed and acceleration, s (module doc; 0 = the plain difference quotient). Default 0.1 s:
    /// on the car's test profile with 0.01 m/s of white speed noise at 1 kHz, the
    /// inverse-dynamics torque error is 0.38 % of peak torque (1.1 % at 0.05 s, 150 % without a
    /// window, 0.17 % at 0.2 s); on the clean record the window costs nothing up to 0.1 s and
    /// 0.01–0.02 % of peak at 0.2 s, but a wider window also flattens faster torque changes
    /// (module doc). The window is widened to at least [`RECORD_STEPS_PER_WINDOW`] of the
    /// record's own (median) steps: a 10 Hz record resampled to 1 kHz is piecewise linear, and
    /// its acceleration needs several of its own samples (car, speed only, 10 Hz record: 0.24 %
    /// of peak torque RMS at a 0.1 s window, 0.11 % at 0.3 s). Only the feed-forward and the
    /// inverse dynamics use the fit; the controllers track the record as it is.
    pub accel_window_s: f64,
    /// Model step, s; `None` = the rig's plant period `1/rate_hz`.
    pub step_s: Option<f64>,
}

impl Default for IdentifyOptions {
    fn default() -> IdentifyOptions {
        IdentifyOptions {
            tracking: Tracking::Auto,
            speed_kp_per_s: 5.0,
            speed_ki_per_s2: 25.0,
            shaft_speed_kp_per_s: 20.0,
            shaft_speed_ki_per_s2: 400.0,
            torque_split: None,
            accel_window_s: 0.1,
            step_s: None,
        }
    }
}

impl IdentifyOptions {
    fn validate(&self) -> Result<(), IdentifyError> {
        let fail = |field: &str, reason: String| IdentifyError::Option {
            field: field.to_string(),
            reason,
        };
        for (field, x) in [
            ("speed_kp_per_s", self.speed_kp_per_s),
            ("speed_ki_per_s2", self.speed_ki_per_s2),
            ("shaft_speed_kp_per_s", self.shaft_speed_kp_per_s),
            ("shaft_speed_ki_per_s2", self.shaft_speed_ki_per_s2),
            ("accel_window_s", self.accel_window_s),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(fail(field, format!("{x} must be finite and ≥ 0")));
            }
        }
        if let Some(s) = self.step_s
            && !(s.is_finite() && s > 0.0 && s <= 1.0)
        {
            return Err(fail("step_s", format!("{s} s must be in (0, 1]")));
        }
        Ok(())
    }
}

/// Per-axle constants of the duplicate.
#[derive(Clone, Copy, Debug)]
struct AxleK {
    radius_m: f64,
    gear_ratio: f64,
    eta_drive: f64,
    eta_overrun: f64,
    unit_inertia_kgm2: f64,
    share: f64,
    /// Friction brake torque at the wheel for brake = 1, N·m.
    brake_max_nm: f64,
    /// The axle's rotating inertia at the wheel, wheel and rotor, J + G²·J_unit, kg·m².
    wheel_inertia_kgm2: f64,
}

impl AxleK {
    /// The wheel torque this axle's unit must add against its friction brake `brake` (0..1)
    /// with the wheel turning at `omega_radps` (the record's): the brake's full torque against
    /// the motion (the model's brake slides at its capacity), none while the brake can hold the
    /// wheel — while stopping it within one step `step_s` takes no more than its capacity,
    /// |ω| ≤ T_b·Δ/J_eff, the model's implicit brake's own rule: it then holds what it must,
    /// the units add nothing.
    fn brake_nm(&self, brake: f64, omega_radps: f64, step_s: f64) -> f64 {
        if self.holds(brake, omega_radps, step_s) {
            return 0.0;
        }
        brake * self.brake_max_nm * omega_radps.signum()
    }

    /// Whether a friction brake `brake` (> 0) holds the wheel turning at `omega_radps`.
    fn holds(&self, brake: f64, omega_radps: f64, step_s: f64) -> bool {
        brake > 0.0
            && omega_radps.abs() * self.wheel_inertia_kgm2 <= brake * self.brake_max_nm * step_s
    }

    /// Unit torque for wheel torque `t_wheel_nm` with the wheel turning at `omega_radps`, N·m:
    /// through the gear as the model's gear takes it (η by the direction of power).
    fn unit_torque_nm(&self, t_wheel_nm: f64, omega_radps: f64) -> f64 {
        if t_wheel_nm * omega_radps >= 0.0 {
            t_wheel_nm / (self.gear_ratio * self.eta_drive)
        } else {
            t_wheel_nm * self.eta_overrun / self.gear_ratio
        }
    }
}

/// Everything both methods derive from the rig and the record, on the model's grid.
struct Setup {
    step_s: f64,
    grid: Record,
    axles: Vec<AxleK>,
    /// Index into `grid.axles` of each rig axle's record, if any.
    recorded: Vec<Option<usize>>,
    peak_nm: Vec<Option<f64>>,
    /// Per step k (k = 0..K−1): wheel-force demand, N; acceleration, m/s²; mid-step speed, m/s.
    demand_n: Vec<f64>,
    accel_mps2: Vec<f64>,
    mid_speed_mps: Vec<f64>,
    /// Grade at each grid point (record, or 0), for the model's step.
    grade: Vec<f64>,
    /// Per step: the friction brake (0..1) the record's brake pedal gave, after the rig's
    /// `regen_share` went to the units (all 0 when the record has no brake).
    friction_brake: Vec<f64>,
}

fn setup(rig: &Rig, record: &Record, options: &IdentifyOptions) -> Result<Setup, IdentifyError> {
    options.validate()?;
    let step_s = options.step_s.unwrap_or(1.0 / rig.rate_hz);
    let grid = record.resample(step_s)?;
    let n = rig.vehicle.axles.len();
    let n_grid = grid.len();

    // Record axles must be rig axles.
    for a in &grid.axles {
        if !rig.axles.iter().any(|r| r.id == a.id) {
            let ids: Vec<&str> = rig.axles.iter().map(|r| r.id.as_str()).collect();
            return Err(IdentifyError::Signal {
                file: record.origin.clone(),
                signal: format!("axle {}", a.id),
                reason: format!(
                    "the rig '{}' has no axle '{}' (its axles: {})",
                    rig.name,
                    a.id,
                    ids.join(", ")
                ),
            });
        }
    }
    let recorded: Vec<Option<usize>> = rig
        .axles
        .iter()
        .map(|r| grid.axles.iter().position(|a| a.id == r.id))
        .collect();
    let peak_nm: Vec<Option<f64>> = rig
        .axles
        .iter()
        .map(|a| a.unit.map(|u| rig.units[u].peak_torque_nm()))
        .collect();

    // The split.
    let weights: Vec<f64> = match &options.torque_split {
        Some(w) => {
            if w.len() != n {
                return Err(IdentifyError::Option {
                    field: "torque_split".into(),
                    reason: format!("has {} entries, the rig has {n} axles", w.len()),
                });
            }
            if let Some((i, x)) = w
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
            {
                return Err(IdentifyError::Option {
                    field: format!("torque_split[{i}] (axle {})", rig.axles[i].id),
                    reason: format!("{x} must be finite and ≥ 0"),
                });
            }
            w.clone()
        }
        None => peak_nm.iter().map(|p| p.unwrap_or(0.0)).collect(),
    };
    let total: f64 = weights.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return Err(IdentifyError::Option {
            field: "torque_split".into(),
            reason: format!(
                "no axle takes any torque (the rig '{}' has no unit, give a split)",
                rig.name
            ),
        });
    }
    let axles: Vec<AxleK> = rig
        .vehicle
        .axles
        .iter()
        .zip(&weights)
        .map(|(a, w)| AxleK {
            radius_m: a.wheel_radius_m,
            gear_ratio: a.gear_ratio,
            eta_drive: a.gear_efficiency_drive,
            eta_overrun: a.gear_efficiency_overrun,
            unit_inertia_kgm2: a.unit_inertia_kgm2,
            share: w / total,
            brake_max_nm: a.brake_torque_max_nm,
            wheel_inertia_kgm2: a.effective_inertia_kgm2(),
        })
        .collect();

    // Feed-forward demand from the smoothed record.
    let p = &rig.vehicle;
    let m = p.mass_kg;
    let m_eff = effective_mass_kg(rig);
    let window_s = if options.accel_window_s > 0.0 {
        options
            .accel_window_s
            .max(RECORD_STEPS_PER_WINDOW * median_step_s(&record.time_s))
    } else {
        0.0
    };
    let half = ((window_s / step_s / 2.0).round() as usize).max(1);
    let (fit_speed, fit_accel) = local_fit(&grid.speed_mps, step_s, half);
    let grade: Vec<f64> = grid.grade.clone().unwrap_or_else(|| vec![0.0; n_grid]);
    let mut distance_m = vec![0.0; n_grid];
    for k in 1..n_grid {
        distance_m[k] =
            distance_m[k - 1] + 0.5 * (grid.speed_mps[k - 1] + grid.speed_mps[k]) * step_s;
    }
    let steps = n_grid - 1;
    let mut demand_n = Vec::with_capacity(steps);
    let mut accel_mps2 = Vec::with_capacity(steps);
    let mut mid_speed_mps = Vec::with_capacity(steps);
    for k in 0..steps {
        let (a, v) = (fit_accel[k], fit_speed[k]);
        let theta_grade = rig
            .route
            .grade_at(0.5 * (distance_m[k] + distance_m[k + 1]))
            .unwrap_or(0.5 * (grade[k] + grade[k + 1]));
        let cos_theta = 1.0 / (1.0 + theta_grade * theta_grade).sqrt();
        let sin_theta = theta_grade * cos_theta;
        let road_n = p.road_load.force_n(v, m * GRAVITY_MPS2 * cos_theta);
        demand_n.push(m_eff * a + road_n + m * GRAVITY_MPS2 * sin_theta);
        accel_mps2.push(a);
        mid_speed_mps.push(v);
    }
    // The pedal over step k is the one logged at its end (sample k + 1).
    let friction_share = 1.0 - rig.driver.regen_share;
    let friction_brake: Vec<f64> = match &grid.brake {
        Some(b) => b[1..].iter().map(|x| x * friction_share).collect(),
        None => vec![0.0; steps],
    };
    Ok(Setup {
        friction_brake,
        step_s,
        grid,
        axles,
        recorded,
        peak_nm,
        demand_n,
        accel_mps2,
        mid_speed_mps,
        grade,
    })
}

/// The median time step of strictly increasing `time_s`, s (0 for fewer than 2 samples).
fn median_step_s(time_s: &[f64]) -> f64 {
    let mut steps: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return 0.0;
    }
    steps.sort_by(f64::total_cmp);
    steps[steps.len() / 2]
}

/// m + Σ J_eff,i/r_i², kg: the mass the wheel force accelerates, wheels and rotors included.
fn effective_mass_kg(rig: &Rig) -> f64 {
    rig.vehicle.mass_kg
        + rig
            .vehicle
            .axles
            .iter()
            .map(|a| a.effective_inertia_kgm2() / (a.wheel_radius_m * a.wheel_radius_m))
            .sum::<f64>()
}

/// Speed and acceleration at the middle of each step k (from sample k to k + 1) of `x`
/// (samples `dt_s` apart): a least-squares quadratic through the 2·half samples centred on the
/// mid-step (`half` ≥ 1; the window slides inward near the ends and takes what there is when
/// the record is shorter), evaluated at the mid-step. A centred window is symmetric, so nothing
/// is shifted in time, and a quadratic is fitted exactly (a constant acceleration comes out
/// exact); with `half` = 1 it is the plain difference quotient. White noise of σ on the
/// speed gives an acceleration noise of about σ·√12/((2·half)^1.5·Δ).
fn local_fit(x: &[f64], dt_s: f64, half: usize) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    let width = (2 * half.max(1)).min(n);
    let mut speed = Vec::with_capacity(n.saturating_sub(1));
    let mut accel = Vec::with_capacity(n.saturating_sub(1));
    for k in 0..n.saturating_sub(1) {
        let lo = (k + 1).saturating_sub(width / 2).min(n - width);
        let centre = k as f64 + 0.5;
        let scale = width as f64 / 2.0;
        // Normal equations of v ≈ c0 + c1·u + c2·u², u = (j − centre)/scale.
        let (mut s, mut t) = ([0.0f64; 5], [0.0f64; 3]);
        for (j, v) in x.iter().enumerate().skip(lo).take(width) {
            let u = (j as f64 - centre) / scale;
            let mut p = 1.0;
            for (m, sm) in s.iter_mut().enumerate() {
                *sm += p;
                if m < 3 {
                    t[m] += p * v;
                }
                p *= u;
            }
        }
        let (c0, c1) = if width >= 3 {
            let m = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
            let det3 = |a: [[f64; 3]; 3]| {
                a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
                    - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
                    + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
            };
            let d = det3(m);
            let with = |col: usize| {
                let mut a = m;
                for (row, tr) in a.iter_mut().zip(t) {
                    row[col] = tr;
                }
                det3(a) / d
            };
            (with(0), with(1))
        } else {
            // Two samples: the line through them.
            let d = s[0] * s[2] - s[1] * s[1];
            (
                (t[0] * s[2] - t[1] * s[1]) / d,
                (s[0] * t[1] - s[1] * t[0]) / d,
            )
        };
        speed.push(c0);
        accel.push(c1 / (scale * dt_s));
    }
    (speed, accel)
}

/// Inverse-dynamics shaft torque at the sensor per axle (rig order), N·m, one per model step
/// of the resampled record (step k from t_k to t_{k+1}): the feed-forward of the module doc,
/// split, through the gear, minus the rotor's inertia torque `J_unit·G·a/r` (a sensor does not
/// see it). No slip, no model state.
pub fn inverse_dynamics(
    rig: &Rig,
    record: &Record,
    options: &IdentifyOptions,
) -> Result<Vec<Vec<f64>>, IdentifyError> {
    let s = setup(rig, record, options)?;
    Ok(inverse_from(&s))
}

fn inverse_from(s: &Setup) -> Vec<Vec<f64>> {
    s.axles
        .iter()
        .map(|a| {
            s.demand_n
                .iter()
                .zip(&s.accel_mps2)
                .zip(&s.mid_speed_mps)
                .zip(&s.friction_brake)
                .map(|(((f, acc), v), brake)| {
                    let omega = v / a.radius_m;
                    let wheel_nm = a.share * f * a.radius_m + a.brake_nm(*brake, omega, s.step_s);
                    let unit = a.unit_torque_nm(wheel_nm, omega);
                    unit - a.unit_inertia_kgm2 * a.gear_ratio * acc / a.radius_m
                })
                .collect()
        })
        .collect()
}

/// Identifies the record with the rig's vehicle (module doc): runs the duplicate over the
/// record resampled to the model step and returns its torques, powers, slips and normal loads
/// with the tracking errors, the inverse-dynamics torques, and — where the record has true
/// torques — both methods' torque errors.
pub fn identify(
    rig: &Rig,
    record: &Record,
    options: &IdentifyOptions,
) -> Result<Identification, IdentifyError> {
    let s = setup(rig, record, options)?;
    let n = s.axles.len();
    let dt = s.step_s;
    let grid = &s.grid;
    let steps = grid.len() - 1;

    let driven: Vec<usize> = (0..n).filter(|&i| s.axles[i].share > 0.0).collect();
    let shaft_record = |i: usize| -> Option<&Vec<f64>> {
        s.recorded[i].and_then(|r| grid.axles[r].shaft_speed_radps.as_ref())
    };
    let all_recorded = driven.iter().all(|&i| shaft_record(i).is_some());
    let mode = match options.tracking {
        Tracking::Auto if all_recorded => Tracking::ShaftSpeeds,
        Tracking::Auto => Tracking::Speed,
        Tracking::ShaftSpeeds => {
            if let Some(&i) = driven.iter().find(|&&i| shaft_record(i).is_none()) {
                return Err(IdentifyError::Signal {
                    file: record.origin.clone(),
                    signal: format!("shaft_speed_{}", rig.axles[i].id),
                    reason: "shaft-speed tracking needs the shaft speed of every driven axle; \
                             this one is not in the record"
                        .into(),
                });
            }
            Tracking::ShaftSpeeds
        }
        Tracking::Speed => Tracking::Speed,
    };

    let m_eff = effective_mass_kg(rig);
    let tracked: Vec<bool> = (0..n)
        .map(|i| mode == Tracking::ShaftSpeeds && s.axles[i].share > 0.0)
        .collect();
    let n_tracked = tracked.iter().filter(|t| **t).count().max(1) as f64;
    // The vehicle's inertia at each tracked axle's shaft, shared among them (module doc).
    let shaft_inertia_kgm2: Vec<f64> = s
        .axles
        .iter()
        .map(|a| m_eff * a.radius_m * a.radius_m / (a.gear_ratio * a.gear_ratio * n_tracked))
        .collect();

    let mut vehicle = Vehicle::new(rig.vehicle.clone(), grid.speed_mps[0])?;
    let ke_start_j = vehicle.kinetic_energy_j();
    let mut speed_integral_m = 0.0;
    let mut shaft_integral_rad = vec![0.0; n];
    let mut inputs = [AxleInput::default(); MAX_AXLES];

    let mut time_s = Vec::with_capacity(steps);
    let mut model_speed = Vec::with_capacity(steps);
    let mut out: Vec<AxleIdentification> = (0..n)
        .map(|i| AxleIdentification {
            id: rig.axles[i].id.clone(),
            peak_torque_nm: s.peak_nm[i],
            torque_share: s.axles[i].share,
            shaft_torque_nm: Vec::with_capacity(steps),
            unit_torque_nm: Vec::with_capacity(steps),
            shaft_power_w: Vec::with_capacity(steps),
            slip: Vec::with_capacity(steps),
            fz_n: Vec::with_capacity(steps),
            model_shaft_speed_radps: Vec::with_capacity(steps),
            record_shaft_speed_radps: shaft_record(i).map(|w| w[1..].to_vec()),
            inverse_shaft_torque_nm: Vec::new(),
            true_shaft_torque_nm: s.recorded[i]
                .and_then(|r| grid.axles[r].shaft_torque_nm.as_ref())
                .map(|t| t.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect()),
            shaft_speed_tracking: None,
            torque_error: None,
            inverse_torque_error: None,
        })
        .collect();

    let mut unit_nm = [0.0; MAX_AXLES];
    for k in 0..steps {
        let before = *vehicle.state();
        let mut force_n = s.demand_n[k];
        if mode == Tracking::Speed {
            let e = grid.speed_mps[k] - before.speed_mps;
            speed_integral_m += e * dt;
            force_n +=
                m_eff * (options.speed_kp_per_s * e + options.speed_ki_per_s2 * speed_integral_m);
        }
        for i in 0..n {
            let a = &s.axles[i];
            let omega = before.axles[i].omega_radps;
            let brake = s.friction_brake[k];
            // The wheel's motion as the record has it: its shaft speed, else the body's.
            let record_omega = shaft_record(i).map_or(s.mid_speed_mps[k] / a.radius_m, |w| {
                0.5 * (w[k] + w[k + 1]) / a.gear_ratio
            });
            let wheel_nm = a.share * force_n * a.radius_m + a.brake_nm(brake, record_omega, dt);
            let mut t = a.unit_torque_nm(wheel_nm, omega);
            // A wheel the record's brake holds: the driver is on the brake, not the pedal, and
            // regeneration fades out at a standstill, so the unit gives nothing; what its
            // torque would be is not observable (the brake takes it). The tracking starts
            // afresh when the wheel turns again.
            let held = a.holds(brake, record_omega, dt);
            if held {
                t = 0.0;
                shaft_integral_rad[i] = 0.0;
            } else if tracked[i]
                && let Some(w) = shaft_record(i)
            {
                let e = w[k] - before.axles[i].shaft_speed_radps;
                shaft_integral_rad[i] += e * dt;
                t += shaft_inertia_kgm2[i]
                    * (options.shaft_speed_kp_per_s * e
                        + options.shaft_speed_ki_per_s2 * shaft_integral_rad[i]);
            }
            unit_nm[i] = t;
            inputs[i] = AxleInput {
                shaft_torque_nm: t,
                shaft_accel_radps2: 0.0,
                shaft_speed_radps: f64::NAN,
                brake,
            };
        }
        vehicle.step_on_route(dt, &rig.route, s.grade[k], &inputs[..n]);
        let after = vehicle.state();
        let record_mps = grid.speed_mps[k + 1];
        if !(after.speed_mps.is_finite()
            && (after.speed_mps - record_mps).abs()
                <= DIVERGED_SPEED_ERROR_MPS + DIVERGED_SPEED_ERROR_FRACTION * record_mps.abs())
        {
            return Err(IdentifyError::Diverged {
                time_s: grid.time_s[k + 1],
                reason: format!(
                    "model speed {} m/s, record {} m/s: the duplicate lost the record (gains too \
                     high, or a record the rig's vehicle cannot drive — beyond its adhesion, \
                     another vehicle)",
                    after.speed_mps, record_mps
                ),
            });
        }
        time_s.push(grid.time_s[k + 1]);
        model_speed.push(after.speed_mps);
        for (i, o) in out.iter_mut().enumerate() {
            let a = &s.axles[i];
            let st = &after.axles[i];
            let sensor_nm = unit_nm[i] - a.unit_inertia_kgm2 * st.shaft_accel_radps2;
            let mean_shaft_radps = 0.5 * (before.axles[i].shaft_speed_radps + st.shaft_speed_radps);
            o.unit_torque_nm.push(unit_nm[i]);
            o.shaft_torque_nm.push(sensor_nm);
            o.shaft_power_w.push(sensor_nm * mean_shaft_radps);
            o.slip.push(st.slip);
            o.fz_n.push(st.fz_n);
            o.model_shaft_speed_radps.push(st.shaft_speed_radps);
        }
    }

    let inverse = inverse_from(&s);
    for (i, o) in out.iter_mut().enumerate() {
        o.inverse_shaft_torque_nm = inverse[i].clone();
        if let Some(w) = &o.record_shaft_speed_radps {
            let (e, sig, max) = tracking(w, &o.model_shaft_speed_radps);
            o.shaft_speed_tracking = Some(ShaftSpeedTracking {
                rms_error_radps: e,
                rms_signal_radps: sig,
                rms_error_pct: pct(e, sig),
                max_abs_error_radps: max,
            });
        }
        if let Some(t) = &o.true_shaft_torque_nm {
            o.torque_error = Some(torque_error(&o.shaft_torque_nm, t, o.peak_torque_nm));
            o.inverse_torque_error = Some(torque_error(
                &o.inverse_shaft_torque_nm,
                t,
                o.peak_torque_nm,
            ));
        }
    }
    let record_speed = grid.speed_mps[1..].to_vec();
    let (e, sig, max) = tracking(&record_speed, &model_speed);
    let phase = phases(&s, &out);
    Ok(Identification {
        origin: record.origin.clone(),
        tracking: mode,
        step_s: dt,
        time_s,
        record_speed_mps: record_speed,
        model_speed_mps: model_speed,
        axles: out,
        speed_tracking: SpeedTracking {
            rms_error_mps: e,
            rms_signal_mps: sig,
            rms_error_pct: pct(e, sig),
            max_abs_error_mps: max,
        },
        model_energy: vehicle.state().energy,
        model_kinetic_energy_change_j: vehicle.kinetic_energy_j() - ke_start_j,
        brakes_from_record: grid.brake.is_some(),
        phase,
    })
}

/// What the vehicle was doing over each step: at a standstill by the record's speed; braking
/// by the record's brake pedal, or without it by the identified torques' sum.
fn phases(s: &Setup, axles: &[AxleIdentification]) -> Vec<Phase> {
    (0..s.demand_n.len())
        .map(|k| {
            let brake = s.grid.brake.as_ref().map(|b| b[k + 1]);
            let torque_nm: f64 = axles.iter().map(|a| a.shaft_torque_nm[k]).sum();
            if s.grid.speed_mps[k + 1].abs() < STANDSTILL_MPS {
                Phase::Standstill
            } else if brake.map_or(torque_nm < 0.0, |b| b > 0.0) {
                Phase::Braking
            } else {
                Phase::Driving
            }
        })
        .collect()
}

fn pct(error: f64, signal: f64) -> f64 {
    if signal > 0.0 {
        100.0 * error / signal
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_fit_is_exact_for_a_constant_acceleration_even_at_the_ends() {
        let dt = 0.01;
        let v: Vec<f64> = (0..60)
            .map(|k| 3.0 + 0.5 * (k as f64 * dt) + 0.7 * (k as f64 * dt).powi(2))
            .collect();
        for half in [1, 2, 5, 40] {
            let (speed, accel) = local_fit(&v, dt, half);
            for k in 0..59 {
                let t = (k as f64 + 0.5) * dt;
                let v_mid = 3.0 + 0.5 * t + 0.7 * t * t;
                let a_mid = 0.5 + 1.4 * t;
                let tol_v = if half == 1 { 1e-4 } else { 1e-9 };
                assert!(
                    (speed[k] - v_mid).abs() < tol_v,
                    "half {half} k {k}: {} vs {v_mid}",
                    speed[k]
                );
                assert!(
                    (accel[k] - a_mid).abs() < 1e-7,
                    "half {half} k {k}: {} vs {a_mid}",
                    accel[k]
                );
            }
        }
    }

    #[test]
    fn a_brake_slides_at_its_capacity_and_holds_a_wheel_it_can_stop_within_a_step() {
        let a = AxleK {
            radius_m: 0.3,
            gear_ratio: 10.0,
            eta_drive: 0.9,
            eta_overrun: 0.8,
            unit_inertia_kgm2: 0.0,
            share: 1.0,
            brake_max_nm: 2000.0,
            wheel_inertia_kgm2: 2.0,
        };
        // Half the pedal: 1000 N·m; in 1 ms it stops 2 kg·m² turning at up to 0.5 rad/s.
        assert_eq!(a.brake_nm(0.5, 10.0, 1e-3), 1000.0);
        assert_eq!(a.brake_nm(0.5, -10.0, 1e-3), -1000.0);
        assert_eq!(a.brake_nm(0.5, 0.5, 1e-3), 0.0);
        assert_eq!(a.brake_nm(0.5, 0.51, 1e-3), 1000.0);
        assert_eq!(a.brake_nm(0.0, 10.0, 1e-3), 0.0);
        assert!(!a.holds(0.0, 0.0, 1e-3), "no pedal, nothing held");
    }

    #[test]
    fn gear_direction_follows_the_power() {
        let a = AxleK {
            radius_m: 0.3,
            gear_ratio: 10.0,
            eta_drive: 0.9,
            eta_overrun: 0.8,
            unit_inertia_kgm2: 0.0,
            share: 1.0,
            brake_max_nm: 2000.0,
            wheel_inertia_kgm2: 2.0,
        };
        assert!((a.unit_torque_nm(900.0, 10.0) - 100.0).abs() < 1e-12);
        assert!((a.unit_torque_nm(-1000.0, 10.0) + 80.0).abs() < 1e-12);
    }
}
