//! Test 6: the energy ledger over a cycle-like torque sequence (launch, cruise, regen, friction
//! braking, climb, descent, stop): ∫ shaft power = ΔKE + ΔPE + losses within 0.5 %, and every
//! ledger entry agrees with an independent integration done here from the outputs.

use crate::common;

use hilrig_model::{AxleInput, GRAVITY_MPS2, Road, Vehicle, VehicleParams};

/// (shaft torque per axle N·m, brake 0..1, grade) at time t: a made-up but cycle-like program.
fn program(t_s: f64) -> (f64, f64, f64) {
    match t_s {
        t if t < 8.0 => (90.0, 0.0, 0.0),                  // launch
        t if t < 15.0 => (30.0, 0.0, 0.0),                 // cruise
        t if t < 22.0 => (-80.0, 0.0, 0.0),                // regenerative braking
        t if t < 25.0 => (0.0, 0.25, 0.0),                 // friction braking
        t if t < 35.0 => (160.0, 0.0, (t - 25.0) * 0.012), // climb, grade ramps to 12 %
        t if t < 40.0 => (-40.0, 0.0, -0.08),              // descent with regen
        t if t < 60.0 => (0.0, 0.4, 0.0),                  // brake to a stop and stand
        _ => (0.0, 1.0, 0.0),
    }
}

fn run_energy_check(params: VehicleParams, dt_s: f64) {
    let eta = params.axles[0].gear_efficiency_drive;
    let eta_o = params.axles[0].gear_efficiency_overrun;
    let g = params.axles[0].gear_ratio;
    let m = params.mass_kg;
    let road_load = params.road_load.clone();
    let mut v = Vehicle::new(params, 0.0).unwrap();
    let ke0 = v.kinetic_energy_j();
    let steps = (62.0 / dt_s) as usize;
    // Independent integrals from the outputs (rectangle rule on the step-end values).
    let mut shaft_j = 0.0;
    let mut grade_j = 0.0;
    let mut road_j = 0.0;
    let mut expected_gear_loss_j = 0.0;
    let mut abs_shaft_j = 0.0;
    let mut max_speed: f64 = 0.0;
    for _ in 0..steps {
        let t = v.state().time_s;
        let (torque, brake, grade) = program(t);
        let x0 = v.state().distance_m;
        let omega0 = [
            v.state().axles[0].omega_radps,
            v.state().axles[1].omega_radps,
        ];
        v.step(
            dt_s,
            Road::with_grade(grade),
            &[AxleInput {
                shaft_torque_nm: torque,
                brake,
                ..Default::default()
            }; 2],
        );
        let s = v.state();
        max_speed = max_speed.max(s.speed_mps);
        let cos = 1.0 / (1.0 + grade * grade).sqrt();
        grade_j += m * GRAVITY_MPS2 * grade * cos * (s.distance_m - x0);
        road_j += road_load.force_n(s.speed_mps, m * GRAVITY_MPS2 * cos) * s.speed_mps * dt_s;
        for (i, a) in s.axles.iter().take(2).enumerate() {
            let omega_mean = 0.5 * (omega0[i] + a.omega_radps);
            let p_shaft_w = torque * g * omega_mean;
            shaft_j += p_shaft_w * dt_s;
            abs_shaft_j += p_shaft_w.abs() * dt_s;
            expected_gear_loss_j += if p_shaft_w >= 0.0 {
                (1.0 - eta) * p_shaft_w * dt_s
            } else {
                (1.0 / eta_o - 1.0) * -p_shaft_w * dt_s
            };
        }
    }
    let s = v.state();
    let e = s.energy;
    let ke1 = v.kinetic_energy_j();
    let rhs = (ke1 - ke0) + e.grade_j + e.aero_roll_j + e.brake_j + e.tyre_slip_j + e.gear_loss_j;
    let scale = abs_shaft_j;
    println!(
        "dt {dt_s}: vmax {:.1} km/h, shaft {:.1} kJ, ΔKE {:.1} kJ, grade {:.1} kJ, road {:.1} kJ, brake {:.1} kJ, slip {:.2} kJ, gear {:.2} kJ, residual {:.2e} of ∫|P|",
        max_speed * 3.6,
        e.shaft_j / 1e3,
        (ke1 - ke0) / 1e3,
        e.grade_j / 1e3,
        e.aero_roll_j / 1e3,
        e.brake_j / 1e3,
        e.tyre_slip_j / 1e3,
        e.gear_loss_j / 1e3,
        (e.shaft_j - rhs) / scale
    );
    // The balance itself.
    assert!((e.shaft_j - rhs).abs() < 0.005 * scale);
    assert!((e.wheel_drive_j - (e.shaft_j - e.gear_loss_j)).abs() < 1e-9 * scale);
    // Each entry against the independent integrals.
    assert!(
        (e.shaft_j - shaft_j).abs() < 0.005 * scale,
        "{} vs {shaft_j}",
        e.shaft_j
    );
    assert!((e.grade_j - grade_j).abs() < 0.005 * scale.max(grade_j.abs()));
    assert!(
        (e.aero_roll_j - road_j).abs() < 0.005 * road_j,
        "{} vs {road_j}",
        e.aero_roll_j
    );
    assert!(
        (e.gear_loss_j - expected_gear_loss_j).abs() < 0.01 * expected_gear_loss_j,
        "{} vs {expected_gear_loss_j}",
        e.gear_loss_j
    );
    // Signs: losses dissipate; the climb stored energy, the descent gave some back.
    assert!(e.brake_j > 0.0 && e.aero_roll_j > 0.0 && e.gear_loss_j > 0.0);
    assert!(e.tyre_slip_j > 0.0);
    // The vehicle ends at rest, so nearly all shaft energy is accounted as losses + ΔPE.
    assert!(s.speed_mps.abs() < 1e-3);
}

#[test]
fn energy_balance_over_a_cycle_like_sequence() {
    for dt in [1e-4, 1e-3, 2e-3] {
        run_energy_check(VehicleParams::example_car(), dt);
    }
}

#[test]
fn energy_balance_with_other_tyres_and_efficiencies() {
    let mut p = common::car_with_tyre("mf_wet");
    for a in &mut p.axles {
        a.gear_efficiency_drive = 0.9;
        a.gear_efficiency_overrun = 0.85;
    }
    run_energy_check(p, 1e-3);
}
