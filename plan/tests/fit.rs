//! Road-load fit against closed forms: exact recovery of known coefficients, a known noise
//! level in the residual, the residual against its direct sum, EPA units, the grade cancelling
//! in a pair's mean, the singular cases, and nothing allocated per sample.

use hilrig_plan::fit::{RoadLoad, RoadLoadFit};

mod common;

/// 1 lbf in N and 1 mph in m/s, exact, written out here (not taken from the crate under test).
const N_PER_LBF: f64 = 4.448_221_615_260_5;
const MPS_PER_MPH: f64 = 0.447_04;

/// A typical mid-size car's coastdown: A 150 N, B 3.5 N/(m/s), C 0.42 N/(m/s)².
const CAR: (f64, f64, f64) = (150.0, 3.5, 0.42);

/// `n` speeds evenly from 32 m/s down to 4 m/s (a coastdown sampled at a fixed rate).
fn speeds(n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| 32.0 - 28.0 * i as f64 / (n - 1) as f64)
}

fn force((a, b, c): (f64, f64, f64), v: f64) -> f64 {
    a + b * v + c * v * v
}

/// A deterministic uniform noise in [−half_width, +half_width) from a 64-bit LCG (Knuth's
/// MMIX constants), top 53 bits.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self, half_width: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let unit = (self.0 >> 11) as f64 / (1u64 << 53) as f64;
        half_width * (2.0 * unit - 1.0)
    }
}

fn relative(got: f64, want: f64) -> f64 {
    ((got - want) / want).abs()
}

#[test]
fn noise_free_samples_give_the_coefficients_back() {
    let mut fit = RoadLoadFit::new();
    for v in speeds(200_001) {
        fit.add(v, force(CAR, v));
    }
    assert_eq!(fit.samples(), 200_001);
    let load = fit.solve().unwrap();
    assert!(relative(load.a_n, CAR.0) < 1e-9, "{load:?}");
    assert!(relative(load.b_n_per_mps, CAR.1) < 1e-9, "{load:?}");
    assert!(relative(load.c_n_per_mps2, CAR.2) < 1e-9, "{load:?}");
    assert!(load.residual_rms_n < 1e-9, "{load:?}");
}

#[test]
fn a_heavy_vehicle_at_a_million_samples_is_recovered_too() {
    // A truck: forces up to ~10 kN.
    let truck = (2500.0, 40.0, 6.5);
    let mut fit = RoadLoadFit::new();
    for v in speeds(1_000_000) {
        fit.add(v, force(truck, v));
    }
    let load = fit.solve().unwrap();
    assert!(relative(load.a_n, truck.0) < 1e-9, "{load:?}");
    assert!(relative(load.b_n_per_mps, truck.1) < 1e-9, "{load:?}");
    assert!(relative(load.c_n_per_mps2, truck.2) < 1e-9, "{load:?}");
    assert!(load.residual_rms_n < 1e-8, "{load:?}");
}

#[test]
fn a_zero_linear_term_comes_out_zero() {
    let mut fit = RoadLoadFit::new();
    for v in speeds(100_001) {
        fit.add(v, force((200.0, 0.0, 0.4), v));
    }
    let load = fit.solve().unwrap();
    // Tiny against the term's share of the force: B·32 m/s ≪ 1e-9 · 600 N.
    assert!(load.b_n_per_mps.abs() < 1e-10, "{load:?}");
    assert!(relative(load.a_n, 200.0) < 1e-9 && relative(load.c_n_per_mps2, 0.4) < 1e-9);
}

#[test]
fn uniform_noise_shows_as_its_rms_in_the_residual() {
    // Uniform noise of ±5 N has an RMS of 5/√3 N; the coefficients' errors shrink as 1/√n.
    let mut noise = Lcg(0x2263);
    let mut fit = RoadLoadFit::new();
    for v in speeds(100_000) {
        fit.add(v, force(CAR, v) + noise.next(5.0));
    }
    let load = fit.solve().unwrap();
    let rms = 5.0 / 3f64.sqrt();
    assert!(relative(load.residual_rms_n, rms) < 0.02, "{load:?}");
    assert!((load.a_n - CAR.0).abs() < 0.5, "{load:?}");
    assert!((load.b_n_per_mps - CAR.1).abs() < 0.05, "{load:?}");
    assert!((load.c_n_per_mps2 - CAR.2).abs() < 2e-3, "{load:?}");
    // Over the whole range the fitted curve stays within a fraction of the noise.
    for v in [4.0, 10.0, 20.0, 32.0] {
        assert!((load.force_n(v) - force(CAR, v)).abs() < 0.2, "at {v} m/s");
    }
}

#[test]
fn the_residual_is_the_direct_rms_of_the_distances() {
    // A force the quadratic cannot follow (a cubic term plus noise): the residual must equal
    // the RMS of the distances from the fitted curve, summed directly.
    let mut noise = Lcg(7);
    let samples: Vec<(f64, f64)> = speeds(50_000)
        .map(|v| (v, force(CAR, v) + 0.01 * v * v * v + noise.next(20.0)))
        .collect();
    let mut fit = RoadLoadFit::new();
    for &(v, f) in &samples {
        fit.add(v, f);
    }
    let load = fit.solve().unwrap();
    let squares: f64 = samples
        .iter()
        .map(|&(v, f)| (f - load.force_n(v)).powi(2))
        .sum();
    let direct = (squares / samples.len() as f64).sqrt();
    assert!(
        relative(load.residual_rms_n, direct) < 1e-9,
        "{} vs {direct}",
        load.residual_rms_n
    );
    assert!(direct > 1.0, "the case does leave a residual: {direct}");
    // And it is the least: moving any coefficient a little makes the direct sum larger.
    for (da, db, dc) in [(0.01, 0.0, 0.0), (0.0, 1e-3, 0.0), (0.0, 0.0, -1e-5)] {
        let moved = RoadLoad {
            a_n: load.a_n + da,
            b_n_per_mps: load.b_n_per_mps + db,
            c_n_per_mps2: load.c_n_per_mps2 + dc,
            ..load
        };
        let worse: f64 = samples
            .iter()
            .map(|&(v, f)| (f - moved.force_n(v)).powi(2))
            .sum();
        assert!(worse > squares, "{da} {db} {dc}");
    }
}

#[test]
fn three_samples_at_three_speeds_are_interpolated_exactly() {
    let mut fit = RoadLoadFit::new();
    for v in [5.0, 15.0, 30.0] {
        fit.add(v, force(CAR, v));
    }
    let load = fit.solve().unwrap();
    assert!(relative(load.a_n, CAR.0) < 1e-12 && relative(load.b_n_per_mps, CAR.1) < 1e-12);
    assert!(relative(load.c_n_per_mps2, CAR.2) < 1e-12);
    assert!(load.residual_rms_n < 1e-9);
}

#[test]
fn epa_units_are_the_exact_conversions() {
    // A 100 lbf, B 1 lbf/mph, C 1 lbf/mph² written in SI by hand:
    // 1 lbf/mph = 4.4482216152605 / 0.44704 = 9.950388366277066 N/(m/s),
    // 1 lbf/mph² = 4.4482216152605 / 0.44704² = 22.258384856561083 N/(m/s)².
    let load = RoadLoad {
        a_n: 444.822_161_526_05,
        b_n_per_mps: 9.950_388_366_277_066,
        c_n_per_mps2: 22.258_384_856_561_083,
        residual_rms_n: 0.0,
    };
    assert!(relative(load.a_lbf(), 100.0) < 1e-14);
    assert!(relative(load.b_lbf_per_mph(), 1.0) < 1e-14);
    assert!(relative(load.c_lbf_per_mph2(), 1.0) < 1e-14);
    // The same force at the same speed in either units: 60 mph.
    let car = RoadLoad {
        a_n: 150.0,
        b_n_per_mps: 3.5,
        c_n_per_mps2: 0.42,
        residual_rms_n: 0.0,
    };
    let mph = 60.0;
    let lbf = car.a_lbf() + car.b_lbf_per_mph() * mph + car.c_lbf_per_mph2() * mph * mph;
    assert!(relative(lbf * N_PER_LBF, car.force_n(mph * MPS_PER_MPH)) < 1e-14);
}

#[test]
fn a_pair_on_a_grade_averages_to_the_level_road() {
    // 1500 kg on 2 %: m·g·sinθ, resisting one way, helping the other.
    let grade_n = 1500.0 * 9.806_65 * (0.02f64).atan().sin();
    let (mut up, mut down) = (RoadLoadFit::new(), RoadLoadFit::new());
    for v in speeds(100_001) {
        up.add(v, force(CAR, v) + grade_n);
        down.add(v, force(CAR, v) - grade_n);
    }
    let (up, down) = (up.solve().unwrap(), down.solve().unwrap());
    assert!(relative(up.a_n, CAR.0 + grade_n) < 1e-9, "{up:?}");
    let level = up.mean(&down);
    assert!(relative(level.a_n, CAR.0) < 1e-9, "{level:?}");
    assert!(relative(level.b_n_per_mps, CAR.1) < 1e-9, "{level:?}");
    assert!(relative(level.c_n_per_mps2, CAR.2) < 1e-9, "{level:?}");
    assert!(level.residual_rms_n < 1e-9);
}

#[test]
fn the_mean_residual_is_the_root_mean_square() {
    let a = RoadLoad {
        a_n: 100.0,
        b_n_per_mps: 2.0,
        c_n_per_mps2: 0.3,
        residual_rms_n: 3.0,
    };
    let b = RoadLoad {
        a_n: 140.0,
        b_n_per_mps: 4.0,
        c_n_per_mps2: 0.5,
        residual_rms_n: 4.0,
    };
    let mean = a.mean(&b);
    assert_eq!(
        (mean.a_n, mean.b_n_per_mps, mean.c_n_per_mps2),
        (120.0, 3.0, 0.4)
    );
    assert!((mean.residual_rms_n - 12.5f64.sqrt()).abs() < 1e-15);
    assert_eq!(a.mean(&b), b.mean(&a));
}

#[test]
fn too_few_samples_or_speeds_give_none() {
    let mut fit = RoadLoadFit::new();
    assert_eq!(fit.solve(), None);
    fit.add(10.0, 300.0);
    fit.add(20.0, 500.0);
    assert_eq!(fit.solve(), None, "two samples");
    // Many samples at one speed.
    let mut one = RoadLoadFit::new();
    for i in 0..10_000 {
        one.add(20.0, 400.0 + (i % 3) as f64);
    }
    assert_eq!(one.solve(), None, "one speed");
    // Many at two speeds: a line fits, a parabola is not determined.
    let mut two = RoadLoadFit::new();
    for i in 0..10_000 {
        let v = if i % 2 == 0 { 10.0 } else { 25.0 };
        two.add(v, force(CAR, v));
    }
    assert_eq!(two.solve(), None, "two speeds");
    // Zero speed included, all at it.
    let mut parked = RoadLoadFit::new();
    for _ in 0..100 {
        parked.add(0.0, 0.0);
    }
    assert_eq!(parked.solve(), None, "standing");
}

#[test]
fn non_finite_samples_are_ignored() {
    let (mut clean, mut dirty) = (RoadLoadFit::new(), RoadLoadFit::new());
    for (i, v) in speeds(10_001).enumerate() {
        if i % 100 == 0 {
            dirty.add(f64::NAN, 300.0);
            dirty.add(v, f64::NAN);
            dirty.add(f64::INFINITY, 300.0);
            dirty.add(v, f64::NEG_INFINITY);
            dirty.add(1e300, 300.0); // its square overflows
        }
        clean.add(v, force(CAR, v));
        dirty.add(v, force(CAR, v));
    }
    assert_eq!(dirty.samples(), 10_001);
    assert_eq!(dirty, clean);
    assert_eq!(dirty.solve(), clean.solve());
    assert!(clean.solve().is_some());
}

#[test]
fn the_order_of_the_samples_does_not_matter() {
    let mut noise = Lcg(99);
    let samples: Vec<(f64, f64)> = speeds(20_001)
        .map(|v| (v, force(CAR, v) + noise.next(5.0)))
        .collect();
    let (mut down, mut up) = (RoadLoadFit::new(), RoadLoadFit::new());
    samples.iter().for_each(|&(v, f)| down.add(v, f));
    samples.iter().rev().for_each(|&(v, f)| up.add(v, f));
    let (down, up) = (down.solve().unwrap(), up.solve().unwrap());
    assert!((down.a_n - up.a_n).abs() < 1e-9);
    assert!((down.b_n_per_mps - up.b_n_per_mps).abs() < 1e-10);
    assert!((down.c_n_per_mps2 - up.c_n_per_mps2).abs() < 1e-12);
    assert!(relative(down.residual_rms_n, up.residual_rms_n) < 1e-9);
}

#[test]
fn adding_and_solving_allocate_nothing() {
    let mut fit = RoadLoadFit::new();
    let before = common::allocations();
    for v in speeds(10_000) {
        fit.add(v, force(CAR, v));
    }
    fit.add(f64::NAN, 1.0);
    let load = fit.solve();
    assert_eq!(common::allocations(), before);
    assert!(load.is_some());
}
