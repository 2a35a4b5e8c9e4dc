//! The plant's contract: `step` allocates nothing (the vehicle's, and the energy equipment's
//! `plan` + `step`), is deterministic (bit-identical), tolerates wrong input lengths, and
//! parameter errors name the parameter, value and unit.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use hilrig_model::{AxleInput, Cycle, ModelError, Parameter, Road, Vehicle, VehicleParams};

/// Counts allocations made by this thread's test while `COUNTING` is set.
struct CountingAllocator;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn program(k: usize) -> (AxleInput, Road) {
    let t = k as f64 * 1e-3;
    let torque = 150.0 * (0.7 * t).sin();
    let brake = if torque < -100.0 { 0.5 } else { 0.0 };
    (
        AxleInput {
            shaft_torque_nm: torque,
            brake,
            ..Default::default()
        },
        Road {
            grade: 0.1 * (0.2 * t).sin(),
            friction_scale: 0.6 + 0.4 * (0.3 * t).cos(),
        },
    )
}

#[test]
fn step_and_sample_do_not_allocate() {
    let mut params = VehicleParams::example_car();
    params
        .axles
        .push(hilrig_model::AxleParams::example_car_axle(-0.5)); // 3 axles: nalgebra path
    for a in &mut params.axles {
        a.unit_inertia_kgm2 = 0.02;
    }
    let mut v = Vehicle::new(params, 5.0).unwrap();
    // One axle in ShaftSpeed coupling (the dyno in torque mode).
    v.set_coupling(
        2,
        hilrig_model::AxleCoupling::ShaftSpeed {
            dyno_inertia_kgm2: 0.2,
        },
    )
    .unwrap();
    let mut cycle = Cycle::builtin("hilrig-default").unwrap();
    let mut loads = [0.0; 3];
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    for k in 0..5000 {
        let (mut input, road) = program(k);
        input.shaft_speed_radps = 9.0 * (5.0 + 1e-3 * k as f64) / 0.32;
        v.step(1e-3, road, &[input; 3]);
        let _ = cycle.sample(k as f64 * 0.04);
        v.normal_loads(1.0, 10.0, 0.05, &mut loads);
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), 0);
}

#[test]
fn route_steps_and_pedal_profiles_do_not_allocate() {
    use hilrig_model::{FrictionZone, PedalProfile, Route, TandemBogie, ZoneFriction};
    let mut params = VehicleParams::example_car();
    params
        .axles
        .push(hilrig_model::AxleParams::example_car_axle(-0.5));
    params.bogies = vec![TandemBogie { axles: [1, 2] }];
    let mut v = Vehicle::new(params, 5.0).unwrap();
    let route = Route::new(
        (0..50)
            .map(|k| (k as f64 * 10.0, 0.002 * k as f64))
            .collect(),
        (0..20)
            .map(|k| FrictionZone {
                from_m: 5.0 + 20.0 * k as f64,
                to_m: 15.0 + 20.0 * k as f64,
                friction: if k % 2 == 0 {
                    ZoneFriction::Scale(0.3)
                } else {
                    ZoneFriction::surface("ice").unwrap()
                },
            })
            .collect(),
    )
    .unwrap();
    let mut pedals =
        PedalProfile::from_points(vec![(0.0, 0.0, 0.0), (2.0, 1.0, 0.0), (4.0, 0.0, 0.5)]).unwrap();
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    for k in 0..5000 {
        let p = pedals.sample(k as f64 * 1e-3);
        let input = AxleInput {
            shaft_torque_nm: 200.0 * p.accel,
            brake: p.brake,
            ..Default::default()
        };
        v.step_on_route(1e-3, &route, 0.01, &[input; 3]);
        v.step_with_axle_friction(1e-3, 0.02, &[1.0, 0.5, 0.5], &[input; 3]);
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), 0);
    assert!(v.state().speed_mps.is_finite());
}

#[test]
fn deterministic_bit_identical() {
    let run = || {
        let mut v = Vehicle::new(VehicleParams::example_car(), 0.0).unwrap();
        for k in 0..20_000 {
            let (input, road) = program(k);
            v.step(1e-3, road, &[input; 2]);
        }
        *v.state()
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    assert_eq!(a.speed_mps.to_bits(), b.speed_mps.to_bits());
    assert_eq!(a.energy.shaft_j.to_bits(), b.energy.shaft_j.to_bits());
}

#[test]
fn input_length_mismatch_is_tolerated() {
    let mut v = Vehicle::new(VehicleParams::example_car(), 10.0).unwrap();
    let drive = AxleInput {
        shaft_torque_nm: 100.0,
        brake: 0.0,
        ..Default::default()
    };
    v.step(1e-3, Road::default(), &[]);
    v.step(1e-3, Road::default(), &[drive]);
    v.step(1e-3, Road::default(), &[drive; 5]);
    assert!(v.state().speed_mps.is_finite());
    // Entries beyond the axle count stay zero.
    assert_eq!(v.state().axles[2], hilrig_model::AxleState::default());
    assert_eq!(v.state().axle_count, 2);
    // Non-positive dt: nothing happens.
    let before = *v.state();
    v.step(0.0, Road::default(), &[drive; 2]);
    v.step(-1.0, Road::default(), &[drive; 2]);
    assert_eq!(before, *v.state());
}

#[test]
fn state_after_construction_and_setpoints() {
    let v = Vehicle::new(VehicleParams::example_car(), 10.0).unwrap();
    let s = v.state();
    assert_eq!(s.speed_mps, 10.0);
    assert!((s.axles[0].omega_radps - 10.0 / 0.32).abs() < 1e-12);
    assert!((s.axles[0].shaft_speed_radps - 9.0 * 10.0 / 0.32).abs() < 1e-9);
    assert!(s.axles[0].fz_n > 0.0 && s.axles[1].fz_n > 0.0);
    assert!(v.sub_step_s() <= 2.5e-4);
}

#[test]
fn validation_names_parameter_value_and_unit() {
    let mut p = VehicleParams::example_car();
    p.axles[1].wheel_radius_m = -0.3;
    let e = Vehicle::new(p, 0.0).unwrap_err();
    assert_eq!(
        e,
        ModelError::InvalidParameter {
            parameter: Parameter::at("axles", 1, "wheel_radius_m"),
            value: -0.3,
            unit: "m",
            reason: "must be in [0.05, 3]",
        }
    );
    assert!(
        e.to_string().contains("axles[1].wheel_radius_m = -0.3 m"),
        "{e}"
    );

    let mut p = VehicleParams::example_car();
    p.axles.clear();
    assert!(matches!(
        p.validate(),
        Err(ModelError::AxleCount { count: 0, .. })
    ));
    let mut p = VehicleParams::example_car();
    p.axles = (0..9)
        .map(|i| hilrig_model::AxleParams::example_car_axle(1.0 - i as f64 * 0.3))
        .collect();
    assert!(matches!(
        p.validate(),
        Err(ModelError::AxleCount { count: 9, .. })
    ));
    let mut p = VehicleParams::example_car();
    p.mass_kg = f64::NAN;
    assert!(p.validate().unwrap_err().to_string().contains("mass_kg"));
    let mut p = VehicleParams::example_car();
    p.axles[0].x_m = -2.0; // both axles behind the CG
    assert!(p.validate().is_err());
    let mut p = VehicleParams::example_car();
    p.axles[0].tyre.relaxation_length_m = 0.0;
    assert!(
        p.validate()
            .unwrap_err()
            .to_string()
            .contains("axles[0].tyre.relaxation_length_m")
    );
    assert!(Vehicle::new(VehicleParams::example_car(), f64::INFINITY).is_err());
}

#[test]
fn energy_equipment_plan_and_step_do_not_allocate() {
    use hilrig_model::energy::{BatteryParams, StorageParams};
    use hilrig_model::{EnergyParams, EnergySystem};
    let battery = StorageParams::Battery(BatteryParams {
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
    });
    let mut systems = [
        EnergySystem::new(EnergyParams::truck_6x6()).unwrap(),
        EnergySystem::new(EnergyParams::truck_6x6_hybrid()).unwrap(),
        EnergySystem::new(EnergyParams {
            storage: Some(battery),
            ..EnergyParams::truck_6x6()
        })
        .unwrap(),
    ];
    let mut sum = 0.0;
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.with(|c| c.set(true));
    for k in 0..5000 {
        let p = 200e3 * (k as f64 * 2e-3).sin();
        let demand = [p, 0.8 * p, -0.3 * p];
        for s in &mut systems {
            let limits = s.plan(1e-3, &demand);
            let actual = [
                p * limits.scale_for(p),
                0.8 * p * limits.scale_for(0.8 * p),
                -0.3 * p * limits.scale_for(-0.3 * p),
            ];
            sum += s.step(1e-3, &actual).dc_link_voltage_v;
            sum += s.ledger().residual_j();
        }
    }
    COUNTING.with(|c| c.set(false));
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), 0);
    assert!(sum.is_finite());
}
