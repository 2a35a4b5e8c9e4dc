//! Shared helpers for the integration tests.
#![allow(dead_code)]

use hilrig_model::{TyreCurve, VehicleParams};

/// The example car with the given tyre preset on every axle.
pub fn car_with_tyre(preset: &str) -> VehicleParams {
    let mut p = VehicleParams::example_car();
    for a in &mut p.axles {
        a.tyre.curve = TyreCurve::preset(preset).expect("known preset");
    }
    p
}

/// Largest |x_k − x_{k−1}| over a window of samples (step-to-step jitter).
pub fn max_jump(samples: &[f64]) -> f64 {
    samples
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(0.0, f64::max)
}

/// Peak-to-peak amplitude of a signal after removing its linear trend (oscillation measure).
pub fn detrended_peak_to_peak(samples: &[f64]) -> f64 {
    let n = samples.len() as f64;
    let mean_x = (n - 1.0) / 2.0;
    let mean_y = samples.iter().sum::<f64>() / n;
    let mut sxy = 0.0;
    let mut sxx = 0.0;
    for (i, y) in samples.iter().enumerate() {
        let dx = i as f64 - mean_x;
        sxy += dx * (y - mean_y);
        sxx += dx * dx;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let residuals = samples
        .iter()
        .enumerate()
        .map(|(i, y)| y - mean_y - slope * (i as f64 - mean_x));
    let (lo, hi) = residuals.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
        (lo.min(r), hi.max(r))
    });
    hi - lo
}
