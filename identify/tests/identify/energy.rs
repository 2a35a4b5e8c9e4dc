//! Energy consistency of an identification, against the record alone.
//!
//! The identified shaft power (at the sensor, `T_s·ω̄_shaft`) summed over the run must equal the
//! energy the record's speed trace demands at the shafts:
//! * per step, the wheel-side work `ΔKE + F_road(v)·v·Δ`, KE = ½·(m + Σ J_eff,i/r_i²)·v² (body,
//!   wheels and the units' rotors, which the model carries on the wheel side of its gear:
//!   `J_eff = J + G²·J_unit`), taken through the gear (÷η_drive while driving, ×η_overrun while
//!   recovering), as the model's gear takes it;
//! * minus the rotors' own kinetic energy change ½·J_unit·(ω_end² − ω_0²): the rotors sit ahead
//!   of the shaft sensor, so the sensor does not deliver it;
//! * plus the tyres' slip losses `∫ Fx·(ω·r − v) dt` through the gear (÷η_drive), which a speed
//!   trace cannot show (the model's ledger does; ≈ 1 % of the gross energy here).
//!
//! Bound: 0.05 % of the gross shaft energy ∫|P| dt — what is left is the slip's effect on the
//! wheels' kinetic energy (ω = v·(1 + κ)/r, not v/r) and the record's step-mean speeds.

use crate::common;

use common::*;
use hilrig_identify::{IdentifyOptions, identify};
use hilrig_model::GRAVITY_MPS2;

#[test]
fn identified_shaft_energy_matches_the_records_demand() {
    let rig = awd_car();
    let dt = 1.0 / rig.rate_hz;
    let truth = simulate(&rig, 30.0, 8.0, peak_split);
    let p = &rig.vehicle;
    let eta_d = p.axles[0].gear_efficiency_drive;
    let eta_o = p.axles[0].gear_efficiency_overrun;
    assert!(
        p.axles
            .iter()
            .all(|a| a.gear_efficiency_drive == eta_d && a.gear_efficiency_overrun == eta_o)
    );
    let m_eff = effective_mass_kg(&rig);
    let v = &truth.speed_mps;
    let (v0, v_end) = (v[0], v[v.len() - 1]);
    let mut demand_j = 0.0;
    for k in 0..v.len() - 1 {
        let v_mid = 0.5 * (v[k] + v[k + 1]);
        let wheel_j = 0.5 * m_eff * (v[k + 1] * v[k + 1] - v[k] * v[k])
            + p.road_load.force_n(v_mid, p.mass_kg * GRAVITY_MPS2) * v_mid * dt;
        demand_j += if wheel_j >= 0.0 {
            wheel_j / eta_d
        } else {
            wheel_j * eta_o
        };
    }
    let rotors_j: f64 = p
        .axles
        .iter()
        .map(|a| {
            let w = |v: f64| a.gear_ratio * v / a.wheel_radius_m;
            0.5 * a.unit_inertia_kgm2 * (w(v_end).powi(2) - w(v0).powi(2))
        })
        .sum();
    demand_j -= rotors_j;

    for record in [speed_only(&truth), truth.clone()] {
        let id = identify(&rig, &record, &IdentifyOptions::default()).unwrap();
        let identified_j: f64 = id.axles.iter().map(|a| a.shaft_energy_j(dt)).sum();
        let gross_j: f64 = id
            .axles
            .iter()
            .map(|a| a.shaft_power_w.iter().map(|p| p.abs()).sum::<f64>() * dt)
            .sum();
        let slip_j = id.model_energy.tyre_slip_j / eta_d;
        let residual_j = identified_j - demand_j - slip_j;
        println!(
            "{:?}: identified {:.2} kJ, record demand {:.2} kJ, tyre slip {:.2} kJ, residual \
             {:.3} kJ = {:.4} % of the gross {:.1} kJ",
            id.tracking,
            identified_j / 1e3,
            demand_j / 1e3,
            slip_j / 1e3,
            residual_j / 1e3,
            100.0 * residual_j.abs() / gross_j,
            gross_j / 1e3
        );
        assert!(residual_j.abs() <= 5e-4 * gross_j);
        assert!(slip_j > 0.0 && slip_j < 0.02 * gross_j);

        // The unit power (air-gap torque × the step's mean shaft speed) is what the model's
        // ledger integrated at the shaft.
        let unit_j: f64 = id
            .axles
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let axle = &p.axles[i];
                let mut w0 = axle.gear_ratio * v0 / axle.wheel_radius_m;
                let mut e = 0.0;
                for (t, w1) in a.unit_torque_nm.iter().zip(&a.model_shaft_speed_radps) {
                    e += t * 0.5 * (w0 + w1) * dt;
                    w0 = *w1;
                }
                e
            })
            .sum();
        println!(
            "  unit energy {:.3} kJ, model ledger {:.3} kJ",
            unit_j / 1e3,
            id.model_energy.shaft_j / 1e3
        );
        assert!((unit_j - id.model_energy.shaft_j).abs() <= 1e-4 * gross_j);
    }
}
