//! A stand's response to a speed-setpoint step measured against closed forms: a first-order
//! lag reaches 90 % of the step at τ·ln 10 and settles into ±10 % at the same moment; an
//! underdamped one overshoots by exp(−ζπ/√(1−ζ²)) and settles when its envelope enters the band.

use hilrig_plan::response::StepResponse;

const DT_S: f64 = 1e-4;

fn respond(r: &mut StepResponse, t_end_s: f64, speed: impl Fn(f64) -> f64) {
    let mut k = 0u64;
    while (k as f64) * DT_S <= t_end_s {
        let t = k as f64 * DT_S;
        r.observe(t, speed(t));
        k += 1;
    }
}

#[test]
fn a_first_order_lag_rises_and_settles_at_tau_ln10() {
    let (from, to, step_s, tau_s) = (100.0, 150.0, 0.5, 0.02);
    let mut r = StepResponse::new(from, to, step_s);
    respond(&mut r, 1.0, |t| {
        if t < step_s {
            from
        } else {
            to - (to - from) * (-(t - step_s) / tau_s).exp()
        }
    });
    let expected = tau_s * 10f64.ln();
    assert!(
        (r.rise_time_s() - expected).abs() <= DT_S,
        "{}",
        r.rise_time_s()
    );
    assert!((r.settling_time_s() - expected).abs() <= DT_S);
    assert_eq!(r.overshoot_pct(), 0.0);
    assert!(r.final_error_radps().abs() < 1e-6);
}

#[test]
fn an_underdamped_response_overshoots_as_its_damping_says_and_a_step_down_is_mirrored() {
    let (zeta, wn) = (0.3_f64, 100.0_f64);
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    let unit_step =
        |t: f64| 1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin());
    let overshoot = 100.0 * (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    for (from, to) in [(0.0, 10.0), (10.0, 0.0)] {
        let mut r = StepResponse::new(from, to, 0.0);
        respond(&mut r, 1.0, |t| from + (to - from) * unit_step(t));
        assert!(
            (r.overshoot_pct() - overshoot).abs() < 0.05,
            "{}",
            r.overshoot_pct()
        );
        // It settles after the last excursion beyond ±10 %, no later than the envelope
        // exp(−ζ·ωn·t)/√(1−ζ²) enters the band.
        let envelope_s = -(0.1 * (1.0 - zeta * zeta).sqrt()).ln() / (zeta * wn);
        let settled = r.settling_time_s();
        assert!(
            settled > r.rise_time_s() && settled <= envelope_s,
            "{settled} {envelope_s}"
        );
    }
}

#[test]
fn a_response_outside_the_band_at_the_end_has_not_settled() {
    let mut r = StepResponse::new(0.0, 10.0, 0.0);
    respond(&mut r, 0.5, |t| 5.0 * t);
    assert!(r.settling_time_s().is_nan());
    assert!(r.rise_time_s().is_nan());
    let mut r = StepResponse::new(0.0, 10.0, 0.0);
    respond(&mut r, 0.5, |_| f64::NAN);
    assert!(r.settling_time_s().is_nan(), "no sample, no settling");
}
