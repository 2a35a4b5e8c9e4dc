//! The energy equipment (diesel-generator, DC link, storage, brake resistor, power-flow
//! controller) against closed forms, invariants and bounds; and the plant's chain — units'
//! demand → plan → units limited → actual power → step — with the stand crate's virtual units.

use hilrig_model::energy::{
    BatteryParams, DIESEL_LOWER_HEATING_VALUE_J_PER_KG, DcLink, DcLinkParams, DispatchMode,
    EnergyParams, EnergySystem, Genset, GensetParams, Storage, StorageParams, SupercapParams,
};
use hilrig_stand::{PowerUnitParams, VirtualPowerUnit, VirtualUnitCommand, VirtualUnitParams};

const TICK_S: f64 = 1e-3;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn capacitor_voltage_under_constant_current_follows_i_t_over_c() {
    // A constant current I into C: U(t) = U₀ + I·t/C. The link integrates held powers; the mean
    // power of a constant current over a step is I·(U_k + I·h/(2C)), with which the result is
    // exact. Holding P = I·U_k instead (the voltage of the step's start) errs by ΔU²/(2U) per
    // step, ΔU = I·h/C: the bound below.
    let p = DcLinkParams {
        capacitance_f: 6e-3,
        nominal_voltage_v: 750.0,
        min_voltage_v: 600.0,
        max_voltage_v: 900.0,
    };
    let (h, n) = (1e-4, 1000);
    for current_a in [20.0, -20.0] {
        let u0_v = 750.0;
        let mut exact = DcLink::new(p.clone(), u0_v).unwrap();
        let mut naive = DcLink::new(p.clone(), u0_v).unwrap();
        let mut worst_v = 0.0f64;
        for k in 1..=n {
            let u_v = exact.voltage_v();
            exact.step(
                h,
                current_a * (u_v + current_a * h / (2.0 * p.capacitance_f)),
            );
            naive.step(h, current_a * naive.voltage_v());
            let expected_v = u0_v + current_a * (k as f64 * h) / p.capacitance_f;
            worst_v = worst_v.max((exact.voltage_v() - expected_v).abs());
        }
        let expected_v = u0_v + current_a * (n as f64 * h) / p.capacitance_f;
        let du_v = current_a.abs() * h / p.capacitance_f;
        let bound_v = n as f64 * du_v * du_v / (2.0 * expected_v.min(u0_v));
        let naive_err_v = (naive.voltage_v() - expected_v).abs();
        println!(
            "I = {current_a} A: U {:.3} V after 0.1 s (I·t/C: {:+.3} V); \
             exact-mean error {worst_v:.1e} V, \
             held-voltage error {naive_err_v:.4} V (bound {bound_v:.4} V)",
            exact.voltage_v(),
            current_a * 0.1 / p.capacitance_f
        );
        assert!(worst_v < 1e-9 * u0_v, "{worst_v}");
        assert!(naive_err_v <= bound_v, "{naive_err_v} > {bound_v}");
        // Energy ½·C·U².
        let e = exact.energy_j();
        assert!(rel(e, 0.5 * p.capacitance_f * exact.voltage_v().powi(2)) < 1e-12);
    }
}

fn genset_params() -> GensetParams {
    EnergyParams::truck_6x6().genset
}

#[test]
fn genset_follows_a_first_order_response() {
    // Step command 0 → P_max: P(t) = P_max·(1 − e^(−t/τ)); delivered energy
    // E(t) = P_max·(t − τ·(1 − e^(−t/τ))). The lag is integrated exactly, so any step length
    // gives the same values at the same instants.
    let gp = genset_params();
    let (p_max, tau) = (gp.max_power_w, gp.time_constant_s);
    for dt_s in [1e-3, 0.05f64] {
        let mut g = Genset::new(gp.clone(), 0.0).unwrap();
        let steps = (3.0 / dt_s).round() as usize;
        let mut worst = 0.0f64;
        for k in 1..=steps {
            let s = g.step(dt_s, p_max);
            let t = k as f64 * dt_s;
            let expected_w = p_max * -(-t / tau).exp_m1();
            worst = worst.max((s.power_w - expected_w).abs() / p_max);
            assert!(
                s.mean_power_w <= s.power_w,
                "rising: the mean lies below the end value"
            );
        }
        let t = steps as f64 * dt_s;
        let expected_j = p_max * (t + tau * (-t / tau).exp_m1());
        let energy_err = rel(g.output_energy_j(), expected_j);
        println!(
            "dt {dt_s} s: worst |P − P_max(1 − e^(−t/τ))|/P_max = {worst:.1e}, \
             energy error {energy_err:.1e}"
        );
        assert!(worst < 1e-12, "{worst}");
        assert!(energy_err < 1e-9, "{energy_err}");
    }
    // Commands are clamped to [0, P_max]: the set cannot absorb power.
    let mut g = Genset::new(gp.clone(), 0.0).unwrap();
    assert_eq!(g.step(1e-3, -1e6).command_w, 0.0);
    assert_eq!(g.step(1e-3, 1e9).command_w, p_max);
    assert_eq!(g.step(1e-3, f64::NAN).command_w, 0.0);
}

#[test]
fn fuel_energy_is_generator_output_over_efficiency() {
    // 200 g/kWh at 42.6 MJ/kg: η_engine = 3.6e9/(200·42.6e6) = 0.42254; × η_generator 0.95.
    let gp = genset_params();
    let eta = 3.6e9 / (200.0 * 42.6e6) * 0.95;
    assert!(rel(gp.efficiency(), eta) < 1e-15);
    let mut g = Genset::new(gp.clone(), 0.0).unwrap();
    for k in 0..20_000 {
        let t = k as f64 * TICK_S;
        g.step(TICK_S, gp.max_power_w * (0.5 + 0.5 * (0.7 * t).sin()));
    }
    let output_j = g.output_energy_j();
    println!(
        "fuel {:.1} MJ = {:.3} kg for {:.1} MJ out: η = {:.4}",
        g.fuel_energy_j() / 1e6,
        g.fuel_mass_kg(),
        output_j / 1e6,
        output_j / g.fuel_energy_j()
    );
    assert!(rel(g.fuel_energy_j(), output_j / eta) < 1e-12);
    assert!(
        rel(
            g.fuel_mass_kg(),
            g.fuel_energy_j() / DIESEL_LOWER_HEATING_VALUE_J_PER_KG
        ) < 1e-12
    );
}

fn battery() -> StorageParams {
    // A 650 V class traction battery: 40 A·h (26 kWh), OCV 600–700 V, 0.15 Ω, SOC 0.2–0.9.
    StorageParams::Battery(BatteryParams {
        capacity_ah: 40.0,
        ocv_empty_v: 600.0,
        ocv_full_v: 700.0,
        internal_resistance_ohm: 0.15,
        soc_min: 0.2,
        soc_max: 0.9,
        initial_soc: 0.6,
        target_soc: 0.6,
        max_current_a: 300.0,
        max_discharge_power_w: 150e3,
        max_charge_power_w: 100e3,
    })
}

fn supercap() -> StorageParams {
    EnergyParams::truck_6x6_hybrid().storage.unwrap()
}

#[test]
fn storage_books_balance_its_stored_energy_and_respect_its_limits() {
    // ΔW(q) = −(E_discharged − E_charged) − E_loss, with W(q) read from the state; the charge
    // window, the current and the power limits hold at every step; a power within the limits is
    // delivered exactly (the quadratic P = e·I − R'·I² solved right).
    for params in [battery(), supercap()] {
        let mut s = Storage::new(params.clone()).unwrap();
        let (q_min, q_max, i_max) = match &params {
            StorageParams::Battery(b) => (
                b.soc_min * b.capacity_ah * 3600.0,
                b.soc_max * b.capacity_ah * 3600.0,
                b.max_current_a,
            ),
            StorageParams::Supercap(c) => (
                c.capacitance_f * c.min_voltage_v,
                c.capacitance_f * c.max_voltage_v,
                c.max_current_a,
            ),
        };
        let mut worst_exact = 0.0f64;
        for k in 0..200_000 {
            let t = k as f64 * TICK_S;
            // Beyond the limits on purpose, and long enough one way to reach the window's ends.
            let request_w = 250e3 * (0.05 * t).sin() + 60e3 * (3.0 * t).sin();
            let (lo, hi) = (
                s.max_charge_power_w(TICK_S),
                s.max_discharge_power_w(TICK_S),
            );
            let step = s.step(TICK_S, request_w);
            assert!(step.current_a.abs() <= i_max * (1.0 + 1e-12));
            assert!(step.power_w <= hi * (1.0 + 1e-12) && step.power_w >= -lo * (1.0 + 1e-12));
            let q = s.charge_c();
            assert!(
                q >= q_min * (1.0 - 1e-12) && q <= q_max * (1.0 + 1e-12),
                "q {q}"
            );
            if request_w < hi && request_w > -lo {
                worst_exact = worst_exact.max((step.power_w - request_w).abs() / request_w.abs());
            }
        }
        let throughput_j = s.discharged_energy_j() + s.charged_energy_j();
        let residual = (s.stored_energy_j() - s.initial_energy_j())
            + (s.discharged_energy_j() - s.charged_energy_j())
            + s.loss_energy_j();
        println!(
            "{}: throughput {:.1} MJ, losses {:.2} MJ, balance residual {:.1e} of throughput, \
             within-limit requests delivered to {worst_exact:.1e}",
            if matches!(params, StorageParams::Battery(_)) {
                "battery"
            } else {
                "supercap"
            },
            throughput_j / 1e6,
            s.loss_energy_j() / 1e6,
            residual / throughput_j
        );
        assert!((residual / throughput_j).abs() < 1e-9);
        assert!(worst_exact < 1e-9, "{worst_exact}");
    }
}

/// The 3-axle truck's traction unit as an envelope (`config/rigs/truck-6x6.toml`): 1900 N·m,
/// 170 kW (base speed 89.5 rad/s), 2600 rpm, 10 ms, regen 1500 N·m; η 0.93.
fn truck_unit() -> VirtualPowerUnit {
    let pu = PowerUnitParams {
        peak_torque_nm: 1900.0,
        max_power_w: 170e3,
        max_speed_radps: 2600.0 * std::f64::consts::PI / 30.0,
        torque_time_constant_s: 0.01,
        efficiency: 0.93,
        efficiency_map: None,
        inertia_kgm2: 1.5,
        regen_torque_max_nm: 1500.0,
    };
    let params = VirtualUnitParams {
        power_unit: pu,
        power_unit_model: Default::default(),
        sub_step_s: 1e-4,
    };
    VirtualPowerUnit::new(params, 0.0).unwrap()
}

/// What a run of the plant's chain recorded.
#[derive(Debug, Default)]
struct Run {
    min_voltage_v: f64,
    max_voltage_v: f64,
    min_motoring_scale: f64,
    min_generating_scale: f64,
    /// Largest ratio of a unit's actual electrical power to its demand while motoring.
    delivered_over_demand_max: f64,
    demand_j: f64,
}

/// The plant's tick for `ticks` ticks: every unit's demand at its pedal/regen and imposed speed,
/// plan, units stepped with their torque limits, then the equipment stepped with their actual
/// mean electrical power. `profile(t) → (speed rad/s, accel rad/s², pedal, regen)` for all units.
fn run_chain(
    energy: &mut EnergySystem,
    units: &mut [VirtualPowerUnit],
    ticks: usize,
    profile: impl Fn(f64) -> (f64, f64, f64, f64),
) -> Run {
    let mut run = Run {
        min_voltage_v: f64::INFINITY,
        min_motoring_scale: 1.0,
        min_generating_scale: 1.0,
        ..Default::default()
    };
    let n = units.len();
    let mut demand = [0.0; 8];
    let mut power = [0.0; 8];
    for k in 0..ticks {
        let t = energy.time_s();
        let (w, a, pedal, regen) = profile(t);
        for (i, u) in units.iter().enumerate() {
            demand[i] = u.electrical_demand_w(pedal, regen, w);
        }
        let limits = energy.plan(TICK_S, &demand[..n]);
        run.min_motoring_scale = run.min_motoring_scale.min(limits.motoring_scale);
        run.min_generating_scale = run.min_generating_scale.min(limits.generating_scale);
        for (i, u) in units.iter_mut().enumerate() {
            let request_nm = u.params().power_unit.torque_request_nm(pedal, regen, w);
            let out = u.step(
                TICK_S,
                &VirtualUnitCommand {
                    shaft_speed_radps: w,
                    shaft_accel_radps2: a,
                    pedal,
                    regen,
                    torque_limit_nm: limits.torque_limit_nm(demand[i], request_nm),
                },
            );
            power[i] = out.electrical_power_w;
            if demand[i] > 1e3 && k > 100 {
                run.delivered_over_demand_max =
                    run.delivered_over_demand_max.max(power[i] / demand[i]);
            }
            run.demand_j += demand[i].max(0.0) * TICK_S;
        }
        let s = energy.step(TICK_S, &power[..n]);
        run.min_voltage_v = run.min_voltage_v.min(s.dc_link_voltage_v);
        run.max_voltage_v = run.max_voltage_v.max(s.dc_link_voltage_v);
    }
    run
}

/// Shaft speed of a truck axle for a drive: 0 → 220 rad/s (≈ 84 km/h at G = 5, r = 0.53 m) in
/// 20 s at full pedal, 10 s cruise at part pedal, 20 s regenerative braking to 20 rad/s.
fn drive(t: f64) -> (f64, f64, f64, f64) {
    if t < 20.0 {
        (11.0 * t, 11.0, 1.0, 0.0)
    } else if t < 30.0 {
        (220.0, 0.0, 0.25, 0.0)
    } else if t < 50.0 {
        (220.0 - 10.0 * (t - 30.0), -10.0, 0.0, 0.9)
    } else {
        (20.0, 0.0, 0.0, 0.0)
    }
}

#[test]
fn energy_balance_closes_over_a_drive_with_motoring_and_regeneration() {
    // The target is 0.5 % of the energy delivered; every term is booked from the same
    // powers over the same tick and the stored terms come from the devices' states, so the
    // measured residual is round-off.
    for (name, params) in [
        ("truck, no storage", EnergyParams::truck_6x6()),
        ("truck + supercap", EnergyParams::truck_6x6_hybrid()),
        (
            "truck + battery",
            EnergyParams {
                storage: Some(battery()),
                ..EnergyParams::truck_6x6()
            },
        ),
    ] {
        let mut energy = EnergySystem::new(params.clone()).unwrap();
        let mut units = [truck_unit(), truck_unit(), truck_unit()];
        let run = run_chain(&mut energy, &mut units, 55_000, drive);
        let l = *energy.ledger();
        println!(
            "{name}: fuel {:.1} MJ ({:.2} kg), genset {:.1} MJ, delivered {:.1} MJ, recuperated \
             {:.1} MJ, stored {:+.2} MJ, brake R {:.2} MJ, storage loss {:.3} MJ; U {:.0}–{:.0} V; \
             residual {:.1e} of delivered",
            l.fuel_j / 1e6,
            l.fuel_kg,
            l.genset_output_j / 1e6,
            l.delivered_j() / 1e6,
            l.recuperated_j() / 1e6,
            l.stored_j() / 1e6,
            l.brake_resistor_j / 1e6,
            l.storage_loss_j / 1e6,
            run.min_voltage_v,
            run.max_voltage_v,
            l.relative_residual()
        );
        assert!(
            l.relative_residual().abs() < 1e-9,
            "{name}: {}",
            l.relative_residual()
        );
        assert!(
            l.recuperated_j() > 0.1 * l.delivered_j(),
            "the drive regenerates"
        );
        assert_eq!(l.unserved_j, 0.0);
        // Each unit's books in the ledger are what the unit itself booked.
        for (i, u) in units.iter().enumerate() {
            let out = u.last_output();
            let unit_net_j = out.electrical_energy_drawn_j - out.electrical_energy_returned_j;
            let ledger_net_j = l.unit_delivered_j[i] - l.unit_recuperated_j[i];
            assert!((unit_net_j - ledger_net_j).abs() < 1e-9 * l.delivered_j());
        }
        let stats = energy.link_stats();
        assert_eq!(
            stats.time_below_min_s + stats.time_above_max_s,
            0.0,
            "{name}"
        );
    }
}

/// The truck's equipment with a genset far too small for three units at full power.
fn weak_source(mode: DispatchMode) -> EnergyParams {
    let mut p = EnergyParams::truck_6x6();
    p.genset.max_power_w = 100e3;
    p.power_flow.mode = mode;
    p
}

#[test]
fn a_weak_source_limits_the_units_and_holds_the_link_voltage() {
    // Three truck units at 150 rad/s (constant power region), full pedal: 3 × 170 kW / 0.93 =
    // 548 kW demanded from a 100 kW genset, for 4 s. With the power-flow controller the units
    // are limited to what the genset delivers as it takes up load and the link stays at its
    // voltage; without it (open-loop dispatch, the same equipment) the link collapses.
    let hold = |_t: f64| (150.0, 0.0, 1.0, 0.0);
    let mut controlled = EnergySystem::new(weak_source(DispatchMode::PowerFlow)).unwrap();
    let mut units = [truck_unit(), truck_unit(), truck_unit()];
    let run = run_chain(&mut controlled, &mut units, 4000, hold);
    let stats = controlled.link_stats();
    let l = *controlled.ledger();
    println!(
        "power flow: U {:.2}–{:.2} V, motoring scale ≥ {:.4}, units got {:.1} % of their demand \
         ({:.2} MJ of {:.2} MJ), genset {:.2} MJ, residual {:.1e}",
        stats.min_voltage_v,
        stats.max_voltage_v,
        run.min_motoring_scale,
        100.0 * l.delivered_j() / run.demand_j,
        l.delivered_j() / 1e6,
        run.demand_j / 1e6,
        l.genset_output_j / 1e6,
        l.relative_residual()
    );
    let p = weak_source(DispatchMode::PowerFlow).dc_link;
    assert!(stats.min_voltage_v >= p.min_voltage_v && stats.max_voltage_v <= p.max_voltage_v);
    assert_eq!(stats.time_below_min_s + stats.time_above_max_s, 0.0);
    assert!(
        run.min_motoring_scale < 0.2,
        "the limit drops below the demand"
    );
    assert!(
        run.delivered_over_demand_max < 0.2,
        "and the units drew less than they asked"
    );
    assert!(l.delivered_j() < 0.2 * run.demand_j);
    assert!(l.relative_residual().abs() < 1e-9);

    let mut open = EnergySystem::new(weak_source(DispatchMode::OpenLoop)).unwrap();
    let mut units = [truck_unit(), truck_unit(), truck_unit()];
    let run = run_chain(&mut open, &mut units, 4000, hold);
    let stats = open.link_stats();
    println!(
        "open loop: U down to {:.1} V, {:.3} s below {} V, unserved {:.2} MJ, motoring scale {}",
        stats.min_voltage_v,
        stats.time_below_min_s,
        p.min_voltage_v,
        open.ledger().unserved_j / 1e6,
        run.min_motoring_scale
    );
    assert!(
        stats.min_voltage_v < p.min_voltage_v,
        "without the controller the link collapses"
    );
    assert!(stats.time_below_min_s > 1.0);
    assert_eq!(run.min_motoring_scale, 1.0);
    assert!(open.ledger().relative_residual().abs() < 1e-9);
}

#[test]
fn storage_covers_the_diesels_response() {
    // A full-pedal start at 150 rad/s (548 kW demanded, the genset 370 kW): in the first second
    // the diesel has taken up only 1 − e^(−1/0.8) = 71 % of its power, and what the units get
    // is the genset's output alone without storage, the genset's plus up to 182–200 kW of
    // supercapacitor with it. With the storage the link stays within 0.5 % of nominal; without,
    // within 5 % (measured +2.7 %: while the limit rises with the genset, the units' 10 ms torque
    // lag leaves part of its output unused, which the link takes up until the regulation hands it
    // to the units: ≈ (dP_g/dt)·τ_unit·τ_v/(C·U) ≈ 20 V).
    let hold = |_t: f64| (150.0, 0.0, 1.0, 0.0);
    let mut delivered = [0.0; 2];
    for (k, params) in [EnergyParams::truck_6x6(), EnergyParams::truck_6x6_hybrid()]
        .into_iter()
        .enumerate()
    {
        let mut energy = EnergySystem::new(params).unwrap();
        let mut units = [truck_unit(), truck_unit(), truck_unit()];
        let run = run_chain(&mut energy, &mut units, 1000, hold);
        delivered[k] = energy.ledger().delivered_j();
        let genset_j = energy.ledger().genset_output_j;
        // Genset output with its command at P_max from t = 0: P_max·(t − τ(1 − e^(−t/τ))).
        let (p_max, tau) = (370e3, 0.8);
        let expected_j = p_max * (1.0 + tau * (-1.0f64 / tau).exp_m1());
        println!(
            "{}: units got {:.1} kJ in 1 s, genset {:.1} kJ (first-order: {:.1} kJ), \
             U {:.2}–{:.2} V",
            if k == 0 { "no storage" } else { "supercap" },
            delivered[k] / 1e3,
            genset_j / 1e3,
            expected_j / 1e3,
            run.min_voltage_v,
            run.max_voltage_v
        );
        assert!(
            rel(genset_j, expected_j) < 1e-3,
            "the genset runs flat out from the start"
        );
        let band = if k == 0 { 0.05 } else { 0.005 };
        assert!(
            run.min_voltage_v > (1.0 - band) * 750.0 && run.max_voltage_v < (1.0 + band) * 750.0
        );
    }
    assert!(delivered[1] > delivered[0] + 150e3, "{delivered:?}");
}

#[test]
fn regeneration_beyond_the_storage_goes_to_the_brake_resistor() {
    // Three units regenerating at 150 rad/s: 3 × 170 kW × 0.93 = 474 kW into the link.
    let brake = |_t: f64| (150.0, 0.0, 0.0, 1.0);
    let full_supercap = |p: &mut EnergyParams| {
        if let Some(StorageParams::Supercap(c)) = &mut p.storage {
            c.initial_voltage_v = c.max_voltage_v;
            c.target_voltage_v = c.max_voltage_v;
        }
    };
    // (a) Storage full: the chopper takes it all and holds the link at its 820 V threshold.
    let mut p = EnergyParams::truck_6x6_hybrid();
    full_supercap(&mut p);
    let mut energy = EnergySystem::new(p.clone()).unwrap();
    let mut units = [truck_unit(), truck_unit(), truck_unit()];
    let run = run_chain(&mut energy, &mut units, 5000, brake);
    let l = *energy.ledger();
    println!(
        "full storage: recuperated {:.2} MJ, brake R {:.2} MJ, stored {:+.4} MJ, U ≤ {:.3} V, \
         generating scale ≥ {}",
        l.recuperated_j() / 1e6,
        l.brake_resistor_j / 1e6,
        l.stored_j() / 1e6,
        run.max_voltage_v,
        run.min_generating_scale
    );
    assert!(l.brake_resistor_j > 0.99 * (l.recuperated_j() - l.stored_j()));
    assert!(
        l.storage_charged_j < 1e-6 * l.recuperated_j(),
        "a full storage takes nothing"
    );
    assert!(run.max_voltage_v <= 820.0 * (1.0 + 1e-9) && run.max_voltage_v > 819.0);
    assert_eq!(run.min_generating_scale, 1.0);
    assert!(l.relative_residual().abs() < 1e-9);

    // (b) Storage with room (at 400 V: 0.71 MJ below its top): for the first second it charges
    // at its 200 kW limit, the chopper burns the rest.
    let mut energy = EnergySystem::new(EnergyParams::truck_6x6_hybrid()).unwrap();
    let mut units = [truck_unit(), truck_unit(), truck_unit()];
    let run = run_chain(&mut energy, &mut units, 1000, brake);
    let l = *energy.ledger();
    let last = *energy.last_step();
    println!(
        "storage with room: charging {:.1} kW, brake R {:.1} kW, U ≤ {:.2} V",
        -last.storage_power_w / 1e3,
        last.brake_resistor_power_w / 1e3,
        run.max_voltage_v
    );
    assert!(
        -last.storage_power_w > 190e3,
        "the supercap charges at its 200 kW limit"
    );
    assert!(last.brake_resistor_power_w > 250e3);
    assert!(run.max_voltage_v <= 820.0 * (1.0 + 1e-9));
    assert!(l.relative_residual().abs() < 1e-9);

    // (c) Storage full and a chopper too small (200 kW): the units' regeneration is limited
    // instead, and the link stays below its maximum.
    let mut p = EnergyParams::truck_6x6_hybrid();
    full_supercap(&mut p);
    p.brake_resistor.as_mut().unwrap().max_power_w = 200e3;
    let mut energy = EnergySystem::new(p.clone()).unwrap();
    let mut units = [truck_unit(), truck_unit(), truck_unit()];
    let run = run_chain(&mut energy, &mut units, 5000, brake);
    let stats = energy.link_stats();
    println!(
        "small chopper: generating scale ≥ {:.3}, U ≤ {:.2} V, brake R {:.1} kW",
        run.min_generating_scale,
        stats.max_voltage_v,
        energy.last_step().brake_resistor_power_w / 1e3
    );
    assert!(run.min_generating_scale < 0.5);
    assert!(stats.max_voltage_v < p.dc_link.max_voltage_v);
    assert_eq!(stats.time_above_max_s, 0.0);
    assert!(energy.ledger().relative_residual().abs() < 1e-9);
}

/// A mining truck's rear-wheel traction motor as an envelope (two per truck): 700 kW, 7000 N·m
/// (base speed 100 rad/s), 300 rad/s, 20 ms, η 0.94, regeneration up to 7000 N·m.
fn mining_unit() -> VirtualPowerUnit {
    let pu = PowerUnitParams {
        peak_torque_nm: 7000.0,
        max_power_w: 700e3,
        max_speed_radps: 300.0,
        torque_time_constant_s: 0.02,
        efficiency: 0.94,
        efficiency_map: None,
        inertia_kgm2: 20.0,
        regen_torque_max_nm: 7000.0,
    };
    VirtualPowerUnit::new(
        VirtualUnitParams {
            power_unit: pu,
            power_unit_model: Default::default(),
            sub_step_s: 1e-4,
        },
        0.0,
    )
    .unwrap()
}

#[test]
fn mining_truck_climbs_on_its_diesel_and_descends_on_its_brake_resistors() {
    // The thesis's heavy case. Climb: both motors at full power (2 × 745 kW electrical) against
    // a 1133 kW genset: limited, link within its limits. Descent: both regenerating
    // 2 × 700 kW × 0.94 = 1.32 MW for 60 s with no storage: the grids take it at the chopper's
    // 1650 V, below the 1800 V trip.
    let mut energy = EnergySystem::new(EnergyParams::mining_dump_truck()).unwrap();
    let mut units = [mining_unit(), mining_unit()];
    let climb = run_chain(&mut energy, &mut units, 10_000, |_| (150.0, 0.0, 1.0, 0.0));
    let climb_stats = energy.link_stats();
    let after_climb = *energy.ledger();
    let descent = run_chain(&mut energy, &mut units, 60_000, |_| (150.0, 0.0, 0.0, 1.0));
    let l = *energy.ledger();
    let p = EnergyParams::mining_dump_truck().dc_link;
    println!(
        "mining climb: scale ≥ {:.3}, U {:.1}–{:.1} V, fuel {:.1} kg in 10 s; descent: brake R \
         {:.1} MJ of {:.1} MJ recuperated, U ≤ {:.1} V; residual {:.1e}",
        climb.min_motoring_scale,
        climb_stats.min_voltage_v,
        climb_stats.max_voltage_v,
        after_climb.fuel_kg,
        l.brake_resistor_j / 1e6,
        l.recuperated_j() / 1e6,
        descent.max_voltage_v,
        l.relative_residual()
    );
    assert!(climb.min_motoring_scale < 0.8);
    assert!(climb_stats.min_voltage_v >= p.min_voltage_v);
    assert!(descent.max_voltage_v <= 1650.0 * (1.0 + 1e-9));
    assert_eq!(energy.link_stats().time_above_max_s, 0.0);
    let recuperated_j = l.recuperated_j() - after_climb.recuperated_j();
    assert!(rel(recuperated_j, 2.0 * 700e3 * 0.94 * 60.0) < 0.01);
    assert!(l.brake_resistor_j > 0.99 * recuperated_j);
    assert!(l.relative_residual().abs() < 1e-9);
}

#[test]
fn identical_inputs_give_identical_books() {
    let run = || {
        let mut energy = EnergySystem::new(EnergyParams::truck_6x6_hybrid()).unwrap();
        let mut units = [truck_unit(), truck_unit()];
        run_chain(&mut energy, &mut units, 8000, |t| drive(6.0 * t));
        let l = *energy.ledger();
        [
            l.fuel_j.to_bits(),
            l.brake_resistor_j.to_bits(),
            l.storage_stored_j.to_bits(),
            energy.dc_link_voltage_v().to_bits(),
        ]
    };
    assert_eq!(run(), run());
}

#[test]
fn parameter_errors_name_the_parameter() {
    let mut p = EnergyParams::truck_6x6();
    p.genset.bsfc_g_per_kwh = 50.0;
    let e = EnergySystem::new(p).unwrap_err().to_string();
    assert!(e.contains("genset.bsfc_g_per_kwh = 50 g/kWh"), "{e}");
    let mut p = EnergyParams::truck_6x6();
    p.brake_resistor.as_mut().unwrap().threshold_voltage_v = 950.0;
    let e = EnergySystem::new(p).unwrap_err().to_string();
    assert!(e.contains("brake_resistor.threshold_voltage_v"), "{e}");
    let mut p = EnergyParams::truck_6x6();
    p.dc_link.min_voltage_v = 800.0;
    let e = EnergySystem::new(p).unwrap_err().to_string();
    assert!(e.contains("dc_link.nominal_voltage_v"), "{e}");
    let mut p = EnergyParams::truck_6x6();
    p.storage = Some(battery());
    if let Some(StorageParams::Battery(b)) = &mut p.storage {
        b.initial_soc = 0.95;
    }
    let e = EnergySystem::new(p).unwrap_err().to_string();
    assert!(e.contains("storage.initial_soc"), "{e}");
    let mut p = EnergyParams::truck_6x6();
    p.storage = Some(StorageParams::Supercap(SupercapParams {
        esr_ohm: f64::NAN,
        ..match supercap() {
            StorageParams::Supercap(c) => c,
            _ => unreachable!(),
        }
    }));
    let e = EnergySystem::new(p).unwrap_err().to_string();
    assert!(e.contains("storage.esr_ohm") && e.contains("finite"), "{e}");
    for p in [
        EnergyParams::truck_6x6(),
        EnergyParams::truck_6x6_hybrid(),
        EnergyParams::mining_dump_truck(),
    ] {
        p.validate().unwrap();
    }
    // Bad tick lengths and inputs change nothing or count as zero.
    let mut energy = EnergySystem::new(EnergyParams::truck_6x6()).unwrap();
    let before = *energy.last_step();
    assert_eq!(energy.step(0.0, &[1e5]), before);
    assert_eq!(energy.step(f64::NAN, &[1e5]), before);
    energy.plan(TICK_S, &[f64::NAN, f64::INFINITY]);
    let s = energy.step(TICK_S, &[f64::NAN; 12]);
    assert_eq!(s.units_power_w, 0.0);
    assert!(energy.ledger().relative_residual().abs() < 1e-12);
}
