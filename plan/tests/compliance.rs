//! Drive-trace compliance against closed forms: the band of constant, ramp and peaked
//! schedules, excursions of known offset and length at 1 kHz, the EPA and WLTP limits on both
//! sides, and the bookkeeping (kept, counted, NaN ignored, nothing allocated per sample).

use hilrig_plan::compliance::{Excursion, MAX_KEPT_EXCURSIONS, TraceCompliance, TraceRule};

mod common;

const KMH: f64 = 1.0 / 3.6;
/// Sample period, s (1 kHz).
const DT_S: f64 = 1e-3;

/// Sample time of sample `i` at 1 kHz, s.
fn t_s(i: u64) -> f64 {
    i as f64 / 1000.0
}

/// A constant schedule at `v_mps` from 0 to 100 s.
fn constant(v_mps: f64) -> Vec<(f64, f64)> {
    vec![(0.0, v_mps), (100.0, v_mps)]
}

/// Drives 0..`end_s` at 1 kHz on a constant 50 km/h schedule, `offset_mps` above it while the
/// sample time is in one of `windows` ([from, to) in s), and finishes.
fn drive_offset(
    rule: TraceRule,
    offset_mps: f64,
    windows: &[(f64, f64)],
    end_s: f64,
) -> TraceCompliance {
    let v_mps = 50.0 * KMH;
    let mut check = TraceCompliance::new(rule, constant(v_mps));
    let samples = (end_s * 1000.0).round() as u64;
    for i in 0..=samples {
        let t = t_s(i);
        let inside = windows.iter().any(|&(from, to)| t >= from && t < to);
        check.observe(t, v_mps + if inside { offset_mps } else { 0.0 });
    }
    check.finish(end_s);
    check
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn rules_are_the_regulations() {
    assert!(close(TraceRule::EPA.speed_tolerance_mps, 0.89408, 1e-15));
    assert_eq!(TraceRule::EPA.time_tolerance_s, 1.0);
    assert_eq!(TraceRule::EPA.max_excursion_s, 2.0);
    assert_eq!(TraceRule::EPA.max_excursions, None);
    assert!(close(TraceRule::WLTP.speed_tolerance_mps, 2.0 / 3.6, 1e-15));
    assert_eq!(TraceRule::WLTP.time_tolerance_s, 1.0);
    assert_eq!(TraceRule::WLTP.max_excursion_s, 1.0);
    assert_eq!(TraceRule::WLTP.max_excursions, Some(10));
    assert_eq!(TraceRule::named("epa"), Some(TraceRule::EPA));
    assert_eq!(TraceRule::named("wltp"), Some(TraceRule::WLTP));
    assert_eq!(TraceRule::named("nedc"), None);
    assert_eq!(TraceRule::named(""), None);
}

#[test]
fn band_of_a_constant_schedule_is_plus_minus_the_tolerance() {
    let check = TraceCompliance::new(TraceRule::WLTP, constant(10.0));
    let tol = 2.0 / 3.6;
    for t in [-5.0, 0.0, 0.5, 50.0, 99.5, 100.0, 1e6] {
        let (low, high) = check.band(t);
        assert!(
            close(low, 10.0 - tol, 1e-12) && close(high, 10.0 + tol, 1e-12),
            "t {t}"
        );
    }
}

#[test]
fn band_of_a_ramp_spans_the_schedule_one_second_either_side() {
    // v(t) = 0.2·t m/s over 0..100 s, held at 0 before and 20 after.
    let check = TraceCompliance::new(TraceRule::EPA, [(0.0, 0.0), (100.0, 20.0)]);
    let tol = TraceRule::EPA.speed_tolerance_mps;
    let v = |t: f64| (0.2 * t).clamp(0.0, 20.0);
    for t in [1.0, 3.7, 50.0, 98.25, 99.0] {
        let (low, high) = check.band(t);
        assert!(close(low, v(t - 1.0) - tol, 1e-12), "low at {t}: {low}");
        assert!(close(high, v(t + 1.0) + tol, 1e-12), "high at {t}: {high}");
    }
    // Across the ends the held values take over.
    let (low, high) = check.band(0.5);
    assert!(close(low, -tol, 1e-12) && close(high, 0.3 + tol, 1e-12));
    let (low, high) = check.band(99.5);
    assert!(close(low, v(98.5) - tol, 1e-12) && close(high, 20.0 + tol, 1e-12));
}

#[test]
fn band_at_a_peak_includes_the_knot() {
    // Up 1 m/s² to 10 m/s at t = 10 s, down again to 0 at 20 s.
    let check = TraceCompliance::new(TraceRule::WLTP, [(0.0, 0.0), (10.0, 10.0), (20.0, 0.0)]);
    let tol = 2.0 / 3.6;
    // Window [9.5, 11.5]: ends at 9.5 and 8.5, the knot at 10 is the highest.
    let (low, high) = check.band(10.5);
    assert!(close(high, 10.0 + tol, 1e-12), "{high}");
    assert!(close(low, 8.5 - tol, 1e-12), "{low}");
    // A valley the same way.
    let valley = TraceCompliance::new(TraceRule::WLTP, [(0.0, 10.0), (10.0, 0.0), (20.0, 10.0)]);
    let (low, high) = valley.band(9.2);
    assert!(close(low, -tol, 1e-12) && close(high, 1.8 + tol, 1e-12));
}

/// The schedule's speed at `t`, m/s, by a linear scan: the closed form of linear
/// interpolation, held outside the knots.
fn interpolate(knots: &[(f64, f64)], t: f64) -> f64 {
    let (first, last) = (knots[0], knots[knots.len() - 1]);
    if t <= first.0 {
        return first.1;
    }
    if t >= last.0 {
        return last.1;
    }
    let k = knots
        .windows(2)
        .find(|w| w[0].0 <= t && t < w[1].0)
        .unwrap();
    k[0].1 + (k[1].1 - k[0].1) * (t - k[0].0) / (k[1].0 - k[0].0)
}

#[test]
fn band_is_exact_with_many_knots_in_the_window() {
    // 10 Hz knots of a zig-zag: some 20 knots in each ±1 s window.
    let knots: Vec<(f64, f64)> = (0..1000)
        .map(|i| (i as f64 / 10.0, ((i * 37) % 17) as f64))
        .collect();
    let check = TraceCompliance::new(TraceRule::WLTP, knots.clone());
    let tol = 2.0 / 3.6;
    for t in [-0.5, 0.0, 3.05, 27.0, 50.33, 77.77, 98.9, 99.4, 120.0] {
        let ends = [interpolate(&knots, t - 1.0), interpolate(&knots, t + 1.0)];
        let inside = knots.iter().filter(|k| (k.0 - t).abs() <= 1.0).map(|k| k.1);
        let values: Vec<f64> = inside.chain(ends).collect();
        let max = values.iter().copied().fold(f64::MIN, f64::max);
        let min = values.iter().copied().fold(f64::MAX, f64::min);
        let (low, high) = check.band(t);
        assert!(
            close(high, max + tol, 1e-12) && close(low, min - tol, 1e-12),
            "t {t}"
        );
    }
}

#[test]
fn band_is_the_same_for_a_repeated_or_earlier_time() {
    let check = TraceCompliance::new(TraceRule::WLTP, [(0.0, 0.0), (10.0, 10.0), (20.0, 0.0)]);
    let first = check.band(12.0);
    let _ = check.band(15.0);
    assert_eq!(check.band(12.0), first);
    assert_eq!(check.band(12.0), first);
    let (low, high) = check.band(f64::NAN);
    assert!(low.is_nan() && high.is_nan());
}

#[test]
fn invalid_knots_are_skipped() {
    let clean = TraceCompliance::new(TraceRule::WLTP, [(0.0, 0.0), (10.0, 10.0), (20.0, 0.0)]);
    let dirty = TraceCompliance::new(
        TraceRule::WLTP,
        [
            (0.0, 0.0),
            (f64::NAN, 50.0),
            (10.0, 10.0),
            (5.0, 99.0),   // goes back in time
            (10.0, -99.0), // repeats a time
            (15.0, f64::INFINITY),
            (20.0, 0.0),
        ],
    );
    for t in [0.0, 4.0, 9.5, 10.0, 14.9, 19.0, 30.0] {
        assert_eq!(dirty.band(t), clean.band(t), "t {t}");
    }
}

#[test]
fn an_empty_schedule_has_nothing_outside() {
    let mut check = TraceCompliance::new(TraceRule::WLTP, std::iter::empty());
    assert_eq!(check.band(3.0), (f64::NEG_INFINITY, f64::INFINITY));
    for i in 0..100 {
        check.observe(t_s(i), 1e9);
    }
    check.finish(1.0);
    assert_eq!(check.excursion_count(), 0);
    assert!(check.passed());
}

/// On a schedule rising at 1 m/s² from 0 (10 s) to 20 m/s (30 s), held after, a trace
/// delayed by `delay_s`.
fn delayed(delay_s: f64) -> TraceCompliance {
    let schedule = [(0.0, 0.0), (10.0, 0.0), (30.0, 20.0), (60.0, 20.0)];
    let v = |t: f64| (t - 10.0).clamp(0.0, 20.0);
    let mut check = TraceCompliance::new(TraceRule::WLTP, schedule);
    for i in 0..=60_000 {
        check.observe(t_s(i), v(t_s(i) - delay_s));
    }
    check.finish(60.0);
    check
}

#[test]
fn a_trace_delayed_under_the_time_tolerance_stays_inside() {
    let check = delayed(0.9);
    assert_eq!(check.excursion_count(), 0);
    assert_eq!(check.time_outside_s(), 0.0);
    assert_eq!(check.longest_excursion_s(), 0.0);
    assert!(check.passed());
}

#[test]
fn a_trace_delayed_two_seconds_falls_below_for_the_ramp() {
    // Below when v(t − 2) < v(t − 1) − tol: from t = 11 + tol to t = 32 − tol, by up to
    // 1 m/s − tol (while both t − 2 and t − 1 are on the ramp).
    let tol = 2.0 / 3.6;
    let check = delayed(2.0);
    assert_eq!(check.excursion_count(), 1);
    let e = check.excursions()[0];
    assert!(!e.above);
    assert!(
        e.start_s >= 11.0 + tol && e.start_s <= 11.0 + tol + DT_S,
        "{e:?}"
    );
    assert!(
        e.end_s >= 32.0 - tol && e.end_s <= 32.0 - tol + DT_S,
        "{e:?}"
    );
    assert!(close(e.worst_mps, 1.0 - tol, 1e-9), "{e:?}");
    assert!(close(check.longest_excursion_s(), 21.0 - 2.0 * tol, DT_S));
    assert_eq!(check.violation_count(), 1);
    assert!(!check.passed());
}

#[test]
fn half_a_second_three_kmh_fast_is_one_excursion_wltp_passes() {
    let check = drive_offset(TraceRule::WLTP, 3.0 * KMH, &[(10.0, 10.5)], 20.0);
    assert_eq!(check.excursion_count(), 1);
    assert_eq!(check.excursions().len(), 1);
    let e: Excursion = check.excursions()[0];
    assert!(e.above);
    assert!(
        close(e.start_s, 10.0, 1e-12) && close(e.end_s, 10.5, 1e-12),
        "{e:?}"
    );
    assert!(close(e.duration_s(), 0.5, DT_S));
    assert!(close(e.worst_mps, 1.0 * KMH, 1e-12), "{e:?}");
    assert!(close(check.time_outside_s(), 0.5, DT_S));
    assert_eq!(check.violation_count(), 0);
    assert!(check.passed());
    // 3 km/h is inside EPA's 2 mph (3.219 km/h).
    let epa = drive_offset(TraceRule::EPA, 3.0 * KMH, &[(10.0, 10.5)], 20.0);
    assert_eq!(epa.excursion_count(), 0);
}

#[test]
fn the_same_below_is_an_excursion_below() {
    let check = drive_offset(TraceRule::WLTP, -3.0 * KMH, &[(10.0, 10.5)], 20.0);
    assert_eq!(check.excursion_count(), 1);
    let e = check.excursions()[0];
    assert!(!e.above);
    assert!(close(e.worst_mps, 1.0 * KMH, 1e-12));
    assert!(check.passed());
}

#[test]
fn one_and_a_half_seconds_fails_wltp_and_passes_epa() {
    let wltp = drive_offset(TraceRule::WLTP, 3.0 * KMH, &[(10.0, 11.5)], 20.0);
    assert_eq!(wltp.excursion_count(), 1);
    assert!(close(wltp.longest_excursion_s(), 1.5, DT_S));
    assert_eq!(wltp.violation_count(), 1);
    assert!(!wltp.passed());
    let epa = drive_offset(TraceRule::EPA, 3.0 * KMH, &[(10.0, 11.5)], 20.0);
    assert_eq!(epa.excursion_count(), 0);
    assert!(epa.passed());
}

#[test]
fn four_kmh_fast_is_an_epa_excursion_allowed_up_to_two_seconds() {
    let short = drive_offset(TraceRule::EPA, 4.0 * KMH, &[(10.0, 11.5)], 20.0);
    assert_eq!(short.excursion_count(), 1);
    let worst = 4.0 * KMH - TraceRule::EPA.speed_tolerance_mps;
    assert!(close(short.excursions()[0].worst_mps, worst, 1e-12));
    assert!(short.passed());
    let long = drive_offset(TraceRule::EPA, 4.0 * KMH, &[(10.0, 12.5)], 20.0);
    assert_eq!(long.violation_count(), 1);
    assert!(!long.passed());
}

#[test]
fn an_excursion_of_exactly_the_limit_passes_one_sample_more_fails() {
    let exact = drive_offset(TraceRule::WLTP, 3.0 * KMH, &[(10.0, 11.0)], 20.0);
    assert!(close(exact.longest_excursion_s(), 1.0, 1e-12));
    assert!(exact.passed());
    let over = drive_offset(TraceRule::WLTP, 3.0 * KMH, &[(10.0, 11.0005)], 20.0);
    assert!(close(over.longest_excursion_s(), 1.001, 1e-9));
    assert!(!over.passed());
}

#[test]
fn eleven_short_excursions_fail_wltp_by_count_ten_pass() {
    let windows: Vec<(f64, f64)> = (0..11).map(|k| (5.0 + k as f64, 5.2 + k as f64)).collect();
    let eleven = drive_offset(TraceRule::WLTP, 3.0 * KMH, &windows, 20.0);
    assert_eq!(eleven.excursion_count(), 11);
    assert_eq!(eleven.violation_count(), 0);
    assert!(close(eleven.time_outside_s(), 11.0 * 0.2, 11.0 * DT_S));
    assert!(!eleven.passed());
    let ten = drive_offset(TraceRule::WLTP, 3.0 * KMH, &windows[..10], 20.0);
    assert_eq!(ten.excursion_count(), 10);
    assert!(ten.passed());
    // EPA sets no count limit.
    let epa = drive_offset(TraceRule::EPA, 4.0 * KMH, &windows, 20.0);
    assert_eq!(epa.excursion_count(), 11);
    assert!(epa.passed());
}

#[test]
fn more_excursions_than_kept_are_all_counted() {
    // 100 excursions of 10 ms, one every 0.5 s.
    let windows: Vec<(f64, f64)> = (0..100)
        .map(|k| (1.0 + 0.5 * k as f64, 1.01 + 0.5 * k as f64))
        .collect();
    let check = drive_offset(TraceRule::EPA, 4.0 * KMH, &windows, 60.0);
    assert_eq!(check.excursion_count(), 100);
    assert_eq!(check.excursions().len(), MAX_KEPT_EXCURSIONS);
    for (k, e) in check.excursions().iter().enumerate() {
        assert!(close(e.start_s, windows[k].0, DT_S), "{k}: {e:?}");
        assert!(close(e.duration_s(), 0.01, 1.5 * DT_S), "{k}: {e:?}");
    }
    assert!(
        check
            .excursions()
            .windows(2)
            .all(|w| w[0].end_s < w[1].start_s)
    );
    assert!(close(check.time_outside_s(), 1.0, 100.0 * DT_S));
    assert!(check.passed());
}

#[test]
fn nan_samples_are_ignored() {
    let v_mps = 50.0 * KMH;
    let fast = |t: f64| {
        if (10.0..10.5).contains(&t) {
            v_mps + 3.0 * KMH
        } else {
            v_mps
        }
    };
    let mut with_nan = TraceCompliance::new(TraceRule::WLTP, constant(v_mps));
    let mut without = TraceCompliance::new(TraceRule::WLTP, constant(v_mps));
    for i in 0..20_000 {
        let t = t_s(i);
        // Every 7th sample is lost (inside and outside the band), and so are the first one
        // outside (10.000 s) and the first one back inside (10.500 s).
        if i % 7 == 0 || i == 10_000 || i == 10_500 {
            with_nan.observe(t, f64::NAN);
            with_nan.observe(f64::NAN, v_mps + 10.0);
        } else {
            with_nan.observe(t, fast(t));
            without.observe(t, fast(t));
        }
    }
    with_nan.finish(20.0);
    without.finish(20.0);
    assert_eq!(with_nan.excursion_count(), 1);
    assert_eq!(with_nan.excursions(), without.excursions());
    let e = with_nan.excursions()[0];
    assert_eq!((e.start_s, e.end_s), (10.001, 10.501));
    // All lost: nothing at all.
    let mut lost = TraceCompliance::new(TraceRule::WLTP, constant(v_mps));
    for i in 0..1000 {
        lost.observe(t_s(i), f64::NAN);
    }
    lost.finish(1.0);
    assert_eq!(lost.excursion_count(), 0);
    assert!(lost.passed());
}

#[test]
fn an_excursion_open_at_the_end_is_counted_at_finish() {
    let v_mps = 10.0;
    let mut check = TraceCompliance::new(TraceRule::WLTP, constant(v_mps));
    for i in 0..=5000 {
        let t = t_s(i);
        check.observe(t, if t >= 3.0 { v_mps + 1.0 } else { v_mps });
    }
    assert_eq!(check.excursion_count(), 0, "not counted until it ends");
    check.finish(5.0);
    assert_eq!(check.excursion_count(), 1);
    assert!(close(check.excursions()[0].duration_s(), 2.0, 1e-9));
    assert!(!check.passed());
    check.finish(9.0); // nothing open: nothing changes
    assert_eq!(check.excursion_count(), 1);
}

#[test]
fn an_earlier_time_is_ignored() {
    let mut check = TraceCompliance::new(TraceRule::WLTP, constant(10.0));
    check.observe(5.0, 12.0);
    check.observe(4.0, 10.0); // back in time: would end it
    check.observe(5.5, 12.0);
    check.observe(6.0, 10.0);
    assert_eq!(check.excursion_count(), 1);
    assert!(close(check.excursions()[0].duration_s(), 1.0, 1e-12));
}

#[test]
fn jumping_across_the_band_ends_one_excursion_and_starts_another() {
    let mut check = TraceCompliance::new(TraceRule::WLTP, constant(10.0));
    check.observe(1.0, 12.0);
    check.observe(1.5, 8.0);
    check.observe(2.0, 10.0);
    let kept = check.excursions();
    assert_eq!(kept.len(), 2);
    assert!(kept[0].above && !kept[1].above);
    assert_eq!((kept[0].start_s, kept[0].end_s), (1.0, 1.5));
    assert_eq!((kept[1].start_s, kept[1].end_s), (1.5, 2.0));
}

#[test]
fn observing_allocates_nothing() {
    let windows: Vec<(f64, f64)> = (0..100)
        .map(|k| (0.1 * k as f64, 0.1 * k as f64 + 0.05))
        .collect();
    let mut check = TraceCompliance::new(TraceRule::WLTP, constant(10.0));
    let before = common::allocations();
    for i in 0..12_000 {
        let t = t_s(i);
        let inside = windows.iter().any(|&(from, to)| t >= from && t < to);
        check.observe(t, if inside { 12.0 } else { 10.0 });
        let _ = check.band(t);
    }
    check.finish(12.0);
    assert_eq!(common::allocations(), before);
    // The drive really did keep and drop excursions.
    assert_eq!(check.excursion_count(), 100);
    assert_eq!(check.excursions().len(), MAX_KEPT_EXCURSIONS);
}
