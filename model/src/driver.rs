//! Driver model: PI on the speed error plus feed-forward from the cycle (thesis §2.2, Fig. 2.6).
//!
//! Why feed-forward: a pure PI driver lags a cycle's accelerations by its integral time; the
//! cycle already tells us the acceleration and the road load tells us the force, so the pedal
//! that *should* produce the target is known up to model error. The PI only trims that error.
//!
//! Pedal mapping (signed demand u ∈ [−1, 1]): u > 0 is accelerator, u < 0 is brake.
//! `u = u_ff + kp·e + ki·∫e dt`, e = v_target − v (m/s), with
//! `u_ff = F_ff/F_drive,max` if F_ff ≥ 0 else `F_ff/F_brake,max`, and
//! `F_ff = m_eff·a_target + F_road(v_target) + m·g·sin(atan(grade))`.
//! Anti-windup by conditional integration: the integral is frozen while u is saturated and the
//! error would push it further into saturation.
//! At standstill (target ≈ 0, not accelerating, |v| small) the driver holds the brake
//! (≥ [`HOLD_BRAKE`]) so the car stands still on a grade, and clears the integral.

use crate::{CycleSample, GRAVITY_MPS2, RoadLoad};

/// Brake pedal the driver holds at standstill (0..1).
pub const HOLD_BRAKE: f64 = 0.3;
/// Target speed below which the cycle counts as "stopped", m/s.
const STOP_TARGET_MPS: f64 = 0.05;
/// Vehicle speed below which the driver treats the car as stopped, m/s.
const STOP_SPEED_MPS: f64 = 0.5;

/// Driver tuning and the vehicle knowledge its feed-forward needs.
#[derive(Clone, Debug, PartialEq)]
pub struct DriverParams {
    /// proportional gain, pedal fraction per m/s of speed error
    pub kp_per_mps: f64,
    /// integral gain, pedal fraction per metre of integrated speed error
    pub ki_per_m: f64,
    /// force at the road at full accelerator, N (> 0), e.g. Σ G·η·T_max/r
    pub max_drive_force_n: f64,
    /// force at the road at full brake, N (> 0), e.g. Σ T_brake,max/r
    pub max_brake_force_n: f64,
    /// effective mass for the feed-forward, kg ([`crate::VehicleParams::effective_mass_kg`])
    pub mass_eff_kg: f64,
    /// road load for the feed-forward
    pub road_load: RoadLoad,
    /// vehicle mass for the grade and rolling-resistance terms, kg
    pub mass_kg: f64,
}

/// Pedal positions, both 0..1, never both > 0.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pedals {
    /// accelerator pedal 0..1
    pub accel: f64,
    /// brake pedal 0..1
    pub brake: f64,
}

/// The PI + feed-forward driver. Deterministic, allocation-free.
#[derive(Clone, Debug)]
pub struct Driver {
    p: DriverParams,
    /// ∫e dt, m
    integral_m: f64,
}

impl Driver {
    /// A driver with a cleared integral.
    pub fn new(p: DriverParams) -> Driver {
        Driver { p, integral_m: 0.0 }
    }

    /// The parameters.
    pub fn params(&self) -> &DriverParams {
        &self.p
    }

    /// Clears the integral (e.g. when a cycle restarts).
    pub fn reset(&mut self) {
        self.integral_m = 0.0;
    }

    /// One driver update over `dt_s` (s): `target` is the cycle sample at the current time,
    /// `speed_mps` the vehicle speed; returns the pedals. Non-finite inputs give released
    /// pedals with the brake held (safe).
    pub fn update(&mut self, dt_s: f64, target: CycleSample, speed_mps: f64) -> Pedals {
        if !(target.speed_mps.is_finite()
            && target.accel_mps2.is_finite()
            && target.grade.is_finite()
            && speed_mps.is_finite())
        {
            return Pedals {
                accel: 0.0,
                brake: HOLD_BRAKE,
            };
        }
        let p = &self.p;
        // θ = atan(grade): sin θ = g/√(1+g²), cos θ = 1/√(1+g²).
        let cos_theta = 1.0 / (1.0 + target.grade * target.grade).sqrt();
        let sin_theta = target.grade * cos_theta;
        let force_ff_n = p.mass_eff_kg * target.accel_mps2
            + p.road_load
                .force_n(target.speed_mps, p.mass_kg * GRAVITY_MPS2 * cos_theta)
            + p.mass_kg * GRAVITY_MPS2 * sin_theta;

        let stopped = target.speed_mps < STOP_TARGET_MPS
            && target.accel_mps2 <= 0.0
            && speed_mps.abs() < STOP_SPEED_MPS;
        if stopped {
            self.integral_m = 0.0;
            // Brake enough for the grade too (feed-forward as a brake force), at least HOLD.
            let brake_ff = if p.max_brake_force_n > 0.0 {
                (p.mass_kg * GRAVITY_MPS2 * sin_theta).abs() / p.max_brake_force_n
            } else {
                0.0
            };
            return Pedals {
                accel: 0.0,
                brake: brake_ff.clamp(HOLD_BRAKE, 1.0),
            };
        }

        let u_ff = if force_ff_n >= 0.0 {
            force_ff_n / p.max_drive_force_n.max(f64::MIN_POSITIVE)
        } else {
            force_ff_n / p.max_brake_force_n.max(f64::MIN_POSITIVE)
        };
        let error_mps = target.speed_mps - speed_mps;
        let u_unclamped = u_ff + p.kp_per_mps * error_mps + p.ki_per_m * self.integral_m;
        // Conditional integration: integrate unless saturated and the error pushes further.
        let saturated_high = u_unclamped >= 1.0 && error_mps > 0.0;
        let saturated_low = u_unclamped <= -1.0 && error_mps < 0.0;
        if !(saturated_high || saturated_low) && dt_s.is_finite() && dt_s > 0.0 {
            self.integral_m += error_mps * dt_s;
        }
        let u = (u_ff + p.kp_per_mps * error_mps + p.ki_per_m * self.integral_m).clamp(-1.0, 1.0);
        if u >= 0.0 {
            Pedals {
                accel: u,
                brake: 0.0,
            }
        } else {
            Pedals {
                accel: 0.0,
                brake: -u,
            }
        }
    }
}
