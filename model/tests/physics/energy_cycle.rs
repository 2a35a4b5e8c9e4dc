//! Energy balance over a full built-in cycle (`hilrig-default`: launch to 90 km/h, 18 % up and
//! down, stop) driven by the driver model, with an ideal torque source standing in for the
//! stands (shaft torque = pedal × 300 N·m, plus regeneration on 30 % of the brake pedal):
//!
//! ∫ wheel power dt = ΔKE + ΔPE + ∫ (road load + brake + tyre slip) losses, within 0.5 %.
//!
//! At 10 kHz (one model sub-step per step) every term is integrated here, independently of the
//! model's ledger, from the published state: wheel power G·η·T·ω̄, KE = ½mv² + Σ½Jω²,
//! PE from m·g·sin θ·Δx, road load F(v)·Δx, brake |T_b|·|ω̄|, slip Fx·(ω̄r − v̄). At 1 kHz
//! (4 sub-steps per step, states only seen at step ends) the model's own ledger is checked
//! against the same balance.

use hilrig_model::{
    AxleInput, Cycle, Driver, DriverParams, GRAVITY_MPS2, Road, Vehicle, VehicleParams,
};

const PEAK_TORQUE_NM: f64 = 300.0;
const REGEN_TORQUE_NM: f64 = 250.0;
const REGEN_SHARE: f64 = 0.3;

struct Totals {
    wheel_j: f64,
    ke_j: f64,
    pe_j: f64,
    road_j: f64,
    brake_j: f64,
    slip_j: f64,
    abs_wheel_j: f64,
    ledger_residual_j: f64,
    max_speed_error_mps: f64,
}

fn drive_cycle(dt_s: f64) -> Totals {
    let p = VehicleParams::example_car();
    let (m, g_ratio) = (p.mass_kg, p.axles[0].gear_ratio);
    let (eta_d, eta_o) = (
        p.axles[0].gear_efficiency_drive,
        p.axles[0].gear_efficiency_overrun,
    );
    let radius = p.axles[0].wheel_radius_m;
    let inertia = p.axles[0].effective_inertia_kgm2();
    let road_load = p.road_load.clone();
    let mut driver = Driver::new(DriverParams {
        kp_per_mps: 0.5,
        ki_per_m: 0.05,
        max_drive_force_n: 2.0 * PEAK_TORQUE_NM * g_ratio * eta_d / radius,
        max_brake_force_n: 2.0 * p.axles[0].brake_torque_max_nm / radius,
        mass_eff_kg: p.effective_mass_kg(),
        road_load: road_load.clone(),
        mass_kg: m,
    });
    let mut cycle = Cycle::builtin("hilrig-default").unwrap();
    let mut v = Vehicle::new(p, 0.0).unwrap();
    let ke = |v: &Vehicle| {
        let s = v.state();
        0.5 * m * s.speed_mps * s.speed_mps
            + s.axles
                .iter()
                .take(2)
                .map(|a| 0.5 * inertia * a.omega_radps * a.omega_radps)
                .sum::<f64>()
    };
    let ke0 = ke(&v);
    let ledger_ke0 = v.kinetic_energy_j();
    let mut t = Totals {
        wheel_j: 0.0,
        ke_j: 0.0,
        pe_j: 0.0,
        road_j: 0.0,
        brake_j: 0.0,
        slip_j: 0.0,
        abs_wheel_j: 0.0,
        ledger_residual_j: 0.0,
        max_speed_error_mps: 0.0,
    };
    let steps = (cycle.duration_s() / dt_s).round() as usize;
    for _ in 0..steps {
        let before = *v.state();
        let target = cycle.sample(before.time_s);
        t.max_speed_error_mps = t
            .max_speed_error_mps
            .max((target.speed_mps - before.speed_mps).abs());
        let pedals = driver.update(dt_s, target, before.speed_mps);
        let torque_nm =
            pedals.accel * PEAK_TORQUE_NM - pedals.brake * REGEN_SHARE * REGEN_TORQUE_NM;
        let input = AxleInput {
            shaft_torque_nm: torque_nm,
            brake: pedals.brake * (1.0 - REGEN_SHARE),
            ..Default::default()
        };
        v.step(dt_s, Road::with_grade(target.grade), &[input; 2]);
        let s = v.state();
        let dx = s.distance_m - before.distance_m;
        let v_mean = 0.5 * (before.speed_mps + s.speed_mps);
        let cos = 1.0 / (1.0 + target.grade * target.grade).sqrt();
        t.pe_j += m * GRAVITY_MPS2 * target.grade * cos * dx;
        t.road_j += road_load.force_n(before.speed_mps, m * GRAVITY_MPS2 * cos) * dx;
        for (a0, a1) in before.axles.iter().zip(s.axles.iter()).take(2) {
            let omega_mean = 0.5 * (a0.omega_radps + a1.omega_radps);
            // η by the direction of shaft power: drive η_d, overrun 1/η_o (the wheel must
            // supply T·G/η_o for the shaft to receive T·G).
            let eta = if torque_nm * a0.omega_radps >= 0.0 {
                eta_d
            } else {
                1.0 / eta_o
            };
            let p_wheel_j = g_ratio * eta * torque_nm * omega_mean * dt_s;
            t.wheel_j += p_wheel_j;
            t.abs_wheel_j += p_wheel_j.abs();
            t.brake_j += a1.brake_torque_nm * omega_mean.abs() * dt_s;
            t.slip_j += a1.fx_n * (omega_mean * radius - v_mean) * dt_s;
        }
    }
    t.ke_j = ke(&v) - ke0;
    let e = v.state().energy;
    t.ledger_residual_j = e.wheel_drive_j
        - (v.kinetic_energy_j() - ledger_ke0
            + e.grade_j
            + e.aero_roll_j
            + e.brake_j
            + e.tyre_slip_j);
    t
}

#[test]
fn wheel_energy_balances_over_the_default_cycle() {
    // 10 kHz: every term integrated independently.
    let t = drive_cycle(1e-4);
    let rhs = t.ke_j + t.pe_j + t.road_j + t.brake_j + t.slip_j;
    let err = (t.wheel_j - rhs) / t.wheel_j;
    println!(
        "10 kHz: ∫P_wheel {:.2} kJ (∫|P| {:.2} kJ) = ΔKE {:.3} + ΔPE {:.3} + road {:.2} + brake {:.2} + slip {:.3} kJ; residual {:.4} %; max speed error {:.2} km/h",
        t.wheel_j / 1e3,
        t.abs_wheel_j / 1e3,
        t.ke_j / 1e3,
        t.pe_j / 1e3,
        t.road_j / 1e3,
        t.brake_j / 1e3,
        t.slip_j / 1e3,
        err * 100.0,
        t.max_speed_error_mps * 3.6
    );
    assert!(err.abs() < 0.005, "residual {err}");
    // The cycle was actually driven: climbed and braked, and followed within 5 km/h.
    assert!(t.brake_j > 0.0 && t.slip_j > 0.0 && t.road_j > 0.0);
    assert!(t.max_speed_error_mps * 3.6 < 5.0);
    let ledger = t.ledger_residual_j / t.wheel_j;
    assert!(ledger.abs() < 0.005, "ledger residual {ledger}");

    // 1 kHz: the model's ledger closes too.
    let t = drive_cycle(1e-3);
    let ledger = t.ledger_residual_j / t.wheel_j;
    println!(
        "1 kHz: ledger residual {:.2e} of ∫P_wheel {:.2} kJ",
        ledger,
        t.wheel_j / 1e3
    );
    assert!(ledger.abs() < 0.005, "ledger residual {ledger}");
}
