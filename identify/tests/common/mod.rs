//! A "recording" made without any process: the rig's own vehicle model driven by a known
//! torque profile, sampled as a rig would record it.

#![allow(dead_code)]

use hilrig_config::Rig;
use hilrig_identify::{AxleRecord, Record};
use hilrig_model::{AxleInput, MAX_AXLES, Vehicle};

/// The built-in 2-axle AWD car (front unit 300 N·m peak, rear 350 N·m).
pub fn awd_car() -> Rig {
    hilrig_identify::load_rig("builtin:awd-car").expect("built-in rig loads")
}

/// Total unit torque of the test profile, N·m: after a smooth fade-in, a mean push plus two slow sines (0.1 Hz and
/// 0.45 Hz, the fastest component at 2.8 rad/s) — drive and regeneration, up to ≈ 52 % of the
/// combined peak torque (650 N·m), so the tyres stay well below adhesion.
pub fn total_torque_nm(t_s: f64) -> f64 {
    use std::f64::consts::TAU;
    let x = (t_s / RAMP_IN_S).clamp(0.0, 1.0);
    let ramp = x * x * (3.0 - 2.0 * x);
    ramp * (60.0 + 200.0 * (TAU * 0.1 * t_s).sin() + 80.0 * (TAU * 0.45 * t_s + 1.0).sin())
}

/// The profile fades in over this long (smoothstep from 0): the simulated vehicle starts in a
/// steady roll with zero slip, and a torque step at t = 0 would ring the wheel–tyre mode.
pub const RAMP_IN_S: f64 = 1.0;

/// The known split 300:350 (proportional to the units' peak torques).
pub fn peak_split(t_s: f64) -> Vec<f64> {
    let t = total_torque_nm(t_s);
    vec![t * 300.0 / 650.0, t * 350.0 / 650.0]
}

/// A split that wanders: the front share 0.46 ± 0.2 at 0.07 Hz.
pub fn wandering_split(t_s: f64) -> Vec<f64> {
    let t = total_torque_nm(t_s);
    vec![t * front_share(t_s), t * (1.0 - front_share(t_s))]
}

/// The front share of [`wandering_split`]: 0.46 ± 0.2 at 0.07 Hz.
pub fn front_share(t_s: f64) -> f64 {
    0.46 + 0.2 * (std::f64::consts::TAU * 0.07 * t_s).sin()
}

/// The built-in 6×6 truck (three 1900 N·m units).
pub fn truck() -> Rig {
    hilrig_identify::load_rig("builtin:truck-6x6").expect("built-in rig loads")
}

/// The car's profile ×15 for the truck, split front 0.25 ± 0.1 (0.07 Hz), middle 0.4, rear
/// the rest.
pub fn truck_split(t_s: f64) -> Vec<f64> {
    let t = 15.0 * total_torque_nm(t_s);
    let front = 0.25 + 0.1 * (std::f64::consts::TAU * 0.07 * t_s).sin();
    vec![t * front, t * 0.4, t * (0.6 - front)]
}

/// Simulates `duration_s` of the rig's vehicle from `initial_speed_mps` on its route, each
/// step k applying the unit torques `torque(t_k + Δ/2)` (ShaftTorque coupling, no brake), and
/// records at every grid time t_k: speed, each axle's shaft speed, and its true *sensor*
/// torque `T_unit − J_unit·α` (the step means of the two steps around t_k, averaged — a
/// continuous signal sampled at t_k, as the record's convention wants).
pub fn simulate(
    rig: &Rig,
    duration_s: f64,
    initial_speed_mps: f64,
    torque: impl Fn(f64) -> Vec<f64>,
) -> Record {
    let dt = 1.0 / rig.rate_hz;
    let steps = (duration_s / dt).round() as usize;
    let n = rig.vehicle.axles.len();
    let mut v = Vehicle::new(rig.vehicle.clone(), initial_speed_mps).unwrap();
    let mut time_s = vec![0.0];
    let mut speed = vec![initial_speed_mps];
    let mut shaft: Vec<Vec<f64>> = (0..n)
        .map(|i| vec![v.state().axles[i].shaft_speed_radps])
        .collect();
    let mut sensor: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut inputs = [AxleInput::default(); MAX_AXLES];
    for k in 0..steps {
        let t = torque((k as f64 + 0.5) * dt);
        for i in 0..n {
            inputs[i] = AxleInput {
                shaft_torque_nm: t[i],
                shaft_accel_radps2: 0.0,
                shaft_speed_radps: f64::NAN,
                brake: 0.0,
            };
        }
        v.step_on_route(dt, &rig.route, 0.0, &inputs[..n]);
        let s = v.state();
        time_s.push((k + 1) as f64 * dt);
        speed.push(s.speed_mps);
        for i in 0..n {
            shaft[i].push(s.axles[i].shaft_speed_radps);
            let ju = rig.vehicle.axles[i].unit_inertia_kgm2;
            sensor[i].push(t[i] - ju * s.axles[i].shaft_accel_radps2);
        }
    }
    let at_grid = |steps: &[f64]| -> Vec<f64> {
        let m = steps.len();
        (0..=m)
            .map(|k| match k {
                0 => steps[0],
                k if k == m => steps[m - 1],
                k => 0.5 * (steps[k - 1] + steps[k]),
            })
            .collect()
    };
    Record {
        origin: "simulated".into(),
        time_s,
        speed_mps: speed,
        grade: None,
        brake: None,
        axles: (0..n)
            .map(|i| AxleRecord {
                id: rig.axles[i].id.clone(),
                shaft_speed_radps: Some(shaft[i].clone()),
                shaft_torque_nm: Some(at_grid(&sensor[i])),
            })
            .collect(),
    }
}

/// The record without shaft speeds (speed only; true torques kept for comparison).
pub fn speed_only(record: &Record) -> Record {
    let mut r = record.clone();
    for a in &mut r.axles {
        a.shaft_speed_radps = None;
    }
    r
}

/// A deterministic pseudo-random normal sequence (xorshift64* + Box–Muller), σ = 1.
pub struct Noise(u64);

impl Noise {
    pub fn new(seed: u64) -> Noise {
        Noise(seed.max(1))
    }
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// `record` with white noise of σ `speed_sigma_mps` on the speed and `shaft_sigma_radps` on
/// the shaft speeds (a measurement's, not the truth's: true torques untouched).
pub fn noisy(record: &Record, speed_sigma_mps: f64, shaft_sigma_radps: f64, seed: u64) -> Record {
    let mut noise = Noise::new(seed);
    let mut r = record.clone();
    for v in &mut r.speed_mps {
        *v = (*v + speed_sigma_mps * noise.normal()).max(0.0);
    }
    for a in &mut r.axles {
        if let Some(w) = &mut a.shaft_speed_radps {
            for x in w.iter_mut() {
                *x += shaft_sigma_radps * noise.normal();
            }
        }
    }
    r
}

/// RMS of a series.
pub fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// RMS of the time derivative of `x` (samples `dt_s` apart), by differences.
pub fn rms_rate(x: &[f64], dt_s: f64) -> f64 {
    let d: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]) / dt_s).collect();
    rms(&d)
}

/// Lowest wheel–tyre mode frequency of axle `i` over the normal loads `fz_n`, rad/s:
/// ω_n = r·√(F_z·C_κ/(J_eff·σ)) (hilrig_model::vehicle, "Integration").
pub fn wheel_tyre_mode_radps(rig: &Rig, i: usize, fz_min_n: f64) -> f64 {
    let a = &rig.vehicle.axles[i];
    a.wheel_radius_m
        * (fz_min_n * a.tyre.curve.slip_stiffness()
            / (a.effective_inertia_kgm2() * a.tyre.relaxation_length_m))
            .sqrt()
}

/// m + Σ J_eff,i/r_i², kg.
pub fn effective_mass_kg(rig: &Rig) -> f64 {
    rig.vehicle.mass_kg
        + rig
            .vehicle
            .axles
            .iter()
            .map(|a| a.effective_inertia_kgm2() / (a.wheel_radius_m * a.wheel_radius_m))
            .sum::<f64>()
}

/// Minimum and maximum of a series.
pub fn min_max(x: &[f64]) -> (f64, f64) {
    x.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        })
}
