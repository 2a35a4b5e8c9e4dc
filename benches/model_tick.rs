//! One plant tick of the virtual vehicle: `Cycle::sample` + `Driver::update` +
//! `Vehicle::step` (with its sub-steps), for 2, 4 and 8 axles at 1 kHz and 10 kHz.
//!
//! Why: the plant must finish a tick well inside its period on the rig's PC, and the issue's
//! goal is a 4-axle 1 kHz tick under 2 µs. Run with `cargo bench --bench model_tick`; the
//! real-time factor is period / time per tick.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hilrig_model::{
    AxleInput, AxleParams, Cycle, Driver, DriverParams, FrictionZone, MAX_AXLES, Road, Route,
    Vehicle, VehicleParams, ZoneFriction,
};

/// Shaft torque at full accelerator, per driven axle, N·m.
const PEAK_TORQUE_NM: f64 = 300.0;

/// A vehicle with `n` example car axles spread over 2.8 m (n = 2: the example car), 900 kg per
/// axle so the axle loads stay car-like.
fn vehicle_params(n: usize) -> VehicleParams {
    let mut p = VehicleParams::example_car();
    if n != 2 {
        p.axles = (0..n)
            .map(|i| AxleParams::example_car_axle(1.4 - 2.8 * i as f64 / (n - 1) as f64))
            .collect();
        p.mass_kg = 900.0 * n as f64;
    }
    p
}

fn driver_params(p: &VehicleParams) -> DriverParams {
    let drive_n: f64 = p
        .axles
        .iter()
        .map(|a| PEAK_TORQUE_NM * a.gear_ratio * a.gear_efficiency_drive / a.wheel_radius_m)
        .sum();
    let brake_n: f64 = p
        .axles
        .iter()
        .map(|a| a.brake_torque_max_nm / a.wheel_radius_m)
        .sum();
    DriverParams {
        kp_per_mps: 0.5,
        ki_per_m: 0.05,
        max_drive_force_n: drive_n,
        max_brake_force_n: brake_n,
        mass_eff_kg: p.effective_mass_kg(),
        road_load: p.road_load.clone(),
        mass_kg: p.mass_kg,
    }
}

/// The plant's per-tick model work, with an ideal torque source standing in for the stands.
struct Plant {
    vehicle: Vehicle,
    driver: Driver,
    cycle: Cycle,
    inputs: [AxleInput; MAX_AXLES],
    n: usize,
    time_s: f64,
    duration_s: f64,
    /// `Some`: step on this route (grade profile + friction zones looked up every sub-step)
    route: Option<Route>,
}

/// A 5 km route with a grade point every 25 m and a wet/half-friction zone every 100 m: a
/// worst case for the per-sub-step look-ups (binary searches over 200 points and 50 zones).
fn busy_route() -> Route {
    Route::new(
        (0..200)
            .map(|k| (25.0 * k as f64, 0.05 * (0.1 * k as f64).sin()))
            .collect(),
        (0..50)
            .map(|k| FrictionZone {
                from_m: 100.0 * k as f64,
                to_m: 100.0 * k as f64 + 30.0,
                friction: if k % 2 == 0 {
                    ZoneFriction::surface("wet_asphalt").unwrap()
                } else {
                    ZoneFriction::Scale(0.5)
                },
            })
            .collect(),
    )
    .unwrap()
}

impl Plant {
    fn new(n: usize) -> Plant {
        let p = vehicle_params(n);
        let driver = Driver::new(driver_params(&p));
        let cycle = Cycle::builtin("hilrig-default").unwrap();
        let duration_s = cycle.duration_s();
        Plant {
            vehicle: Vehicle::new(p, 0.0).unwrap(),
            driver,
            cycle,
            inputs: [AxleInput::default(); MAX_AXLES],
            n,
            time_s: 0.0,
            duration_s,
            route: None,
        }
    }

    #[inline(never)]
    fn tick(&mut self, dt_s: f64) {
        // The cycle repeats so every phase (launch, cruise, hill, stop) is in the average.
        self.time_s += dt_s;
        if self.time_s > self.duration_s {
            self.time_s = 0.0;
        }
        let target = self.cycle.sample(self.time_s);
        let pedals = self
            .driver
            .update(dt_s, target, self.vehicle.state().speed_mps);
        for input in self.inputs.iter_mut().take(self.n) {
            input.shaft_torque_nm = pedals.accel * PEAK_TORQUE_NM;
            input.brake = pedals.brake;
        }
        let inputs = &self.inputs[..self.n];
        match &self.route {
            None => self
                .vehicle
                .step(dt_s, Road::with_grade(target.grade), inputs),
            Some(route) => self
                .vehicle
                .step_on_route(dt_s, route, target.grade, inputs),
        }
    }
}

fn bench_tick(c: &mut Criterion) {
    for (label, dt_s) in [("tick_1khz", 1e-3), ("tick_10khz", 1e-4)] {
        let mut group = c.benchmark_group(label);
        for n in [2usize, 4, 8] {
            let mut plant = Plant::new(n);
            // Warm the state up into the cycle (rolling, not parked).
            for _ in 0..(40.0 / dt_s) as usize {
                plant.tick(dt_s);
            }
            group.bench_with_input(BenchmarkId::new("axles", n), &n, |b, _| {
                b.iter(|| plant.tick(black_box(dt_s)))
            });
        }
        group.finish();
    }
    // The 4-axle 1 kHz tick on a route: grade from the route's profile, friction per axle.
    let mut group = c.benchmark_group("tick_1khz_route");
    let mut plant = Plant::new(4);
    plant.route = Some(busy_route());
    for _ in 0..40_000 {
        plant.tick(1e-3);
    }
    group.bench_function(BenchmarkId::new("axles", 4), |b| {
        b.iter(|| plant.tick(black_box(1e-3)))
    });
    group.finish();
}

criterion_group!(benches, bench_tick);
criterion_main!(benches);
