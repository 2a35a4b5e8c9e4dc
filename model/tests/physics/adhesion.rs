//! Acceleration never exceeds the adhesion bound, and approaches it when the wheels spin.
//!
//! Flat road, no road load, 2-axle car with CG height h, lf = 1.3 m, lr = 1.5 m, L = 2.8 m.
//! With μ the highest adhesion the tyre can give (docs/physics.md, "Normal loads and load
//! transfer"; massless wheels):
//! * AWD: ΣFx ≤ μ·ΣFz = μ·m·g ⇒ a ≤ μ·g;
//! * RWD: m·a = μ·Fz,r = μ·m·(g·lf + a·h)/L ⇒ a ≤ μ·g·lf/(L − μ·h);
//! * FWD: m·a = μ·Fz,f = μ·m·(g·lr − a·h)/L ⇒ a ≤ μ·g·lr/(L + μ·h).
//!
//! The undriven axle's wheel inertia only takes force away, so the bounds hold for the model.
//! A Burckhardt curve with c3 = 0 rises monotonically to c1 (μ(1) = c1·(1 − e^(−c2)) ≈ c1), so
//! once the driven wheels spin (slip state at its limit 1) the tyre gives exactly its known
//! sliding value μ(1) and the acceleration must come within 5 % of the bound.

use hilrig_model::{AxleInput, GRAVITY_MPS2, Road, RoadLoad, TyreCurve, Vehicle, VehicleParams};

#[derive(Clone, Copy, Debug)]
enum Drive {
    Awd,
    Rwd,
    Fwd,
}

const LF_M: f64 = 1.3;
const LR_M: f64 = 1.5;

fn bound_mps2(drive: Drive, mu: f64, h_m: f64) -> f64 {
    let l = LF_M + LR_M;
    match drive {
        Drive::Awd => mu * GRAVITY_MPS2,
        Drive::Rwd => mu * GRAVITY_MPS2 * LF_M / (l - mu * h_m),
        Drive::Fwd => mu * GRAVITY_MPS2 * LR_M / (l + mu * h_m),
    }
}

fn car(curve: TyreCurve, h_m: f64) -> VehicleParams {
    let mut p = VehicleParams::example_car();
    p.cg_height_m = h_m;
    p.road_load = RoadLoad::Coastdown {
        a_n: 0.0,
        b_n_per_mps: 0.0,
        c_n_per_mps2: 0.0,
    };
    for a in &mut p.axles {
        a.tyre.curve = curve;
    }
    assert_eq!((p.axles[0].x_m, p.axles[1].x_m), (LF_M, -LR_M));
    p
}

/// Runs 2 s with `torque_nm` on the driven axles at 1 kHz; returns (max accel after 20 ms,
/// mean accel over 0.5–2 s), m/s².
fn launch(p: VehicleParams, drive: Drive, torque_nm: f64, dt_s: f64) -> (f64, f64) {
    let (front, rear) = match drive {
        Drive::Awd => (torque_nm, torque_nm),
        Drive::Rwd => (0.0, torque_nm),
        Drive::Fwd => (torque_nm, 0.0),
    };
    let inputs = [front, rear].map(|t| AxleInput {
        shaft_torque_nm: t,
        brake: 0.0,
        ..Default::default()
    });
    let mut v = Vehicle::new(p, 0.0).unwrap();
    let mut a_max = f64::NEG_INFINITY;
    let mut v_at_half = 0.0;
    let steps = (2.0 / dt_s).round() as usize;
    for k in 1..=steps {
        v.step(dt_s, Road::default(), &inputs);
        let s = v.state();
        assert!(s.speed_mps.is_finite());
        if k as f64 * dt_s > 0.02 {
            a_max = a_max.max(s.accel_mps2);
        }
        if k == steps / 4 {
            v_at_half = s.speed_mps;
        }
    }
    let a_mean = (v.state().speed_mps - v_at_half) / 1.5;
    (a_max, a_mean)
}

#[test]
fn spinning_wheels_reach_the_adhesion_bound_and_never_exceed_it() {
    let mu = 0.8;
    let curve = TyreCurve::Burckhardt {
        c1: mu,
        c2: 30.0,
        c3: 0.0,
    };
    let mu_sliding = curve.mu(1.0);
    assert!((mu_sliding - mu).abs() < 1e-9);
    for h_m in [0.55, 0.9] {
        for drive in [Drive::Awd, Drive::Rwd, Drive::Fwd] {
            // 1.5× the torque that the whole weight on one axle could transmit: always spins.
            let p = car(curve, h_m);
            let a = &p.axles[0];
            let torque_nm = 1.5 * mu * p.mass_kg * GRAVITY_MPS2 * a.wheel_radius_m
                / (a.gear_ratio * a.gear_efficiency_drive);
            for dt in [1e-3, 1e-4] {
                let (a_max, a_mean) = launch(p.clone(), drive, torque_nm, dt);
                let bound = bound_mps2(drive, mu, h_m);
                println!(
                    "{drive:?} h {h_m} dt {dt}: bound {bound:.4}, max {a_max:.4}, mean {a_mean:.4} m/s² ({:.2} %)",
                    100.0 * (a_mean / bound - 1.0)
                );
                assert!(
                    a_max <= bound * (1.0 + 1e-6),
                    "{drive:?}: {a_max} > {bound}"
                );
                assert!(a_mean >= 0.95 * bound, "{drive:?}: {a_mean} vs {bound}");
            }
        }
    }
}

#[test]
fn no_preset_accelerates_beyond_its_peak_bound() {
    for name in TyreCurve::PRESET_NAMES {
        let curve = TyreCurve::preset(name).unwrap();
        let (_, mu_peak) = curve.peak();
        let p = car(curve, 0.55);
        let a = &p.axles[0];
        let torque_nm = 1.5 * mu_peak * p.mass_kg * GRAVITY_MPS2 * a.wheel_radius_m
            / (a.gear_ratio * a.gear_efficiency_drive);
        for drive in [Drive::Awd, Drive::Rwd, Drive::Fwd] {
            let bound = bound_mps2(drive, mu_peak, 0.55);
            let (a_max, _) = launch(p.clone(), drive, torque_nm, 1e-3);
            assert!(
                a_max <= bound * (1.0 + 1e-6),
                "{name} {drive:?}: {a_max} > {bound}"
            );
        }
    }
}
