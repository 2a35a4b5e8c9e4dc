//! The in-line torque sensor: delay line, noise, quantisation.
//!
//! Why our own generator: the simulation must be bit-identical for the same inputs on every run,
//! and must not allocate or depend on a crate whose stream might change between versions.
//! xorshift64* (Vigna 2014) is a few integer operations per draw; the Gaussian approximation is
//! the Irwin–Hall sum of 12 uniforms minus 6 (variance exactly 1, tails cut at ±6σ), which uses
//! only additions — no `ln`/`cos` whose last bit may differ between math libraries.

use crate::params::{MAX_SENSOR_DELAY_STEPS, SensorParams};

/// Length of the delay ring: the current sample plus up to `MAX_SENSOR_DELAY_STEPS` old ones.
const RING_LEN: usize = MAX_SENSOR_DELAY_STEPS + 1;

/// xorshift64* pseudo-random generator; never in the all-zero state.
#[derive(Clone, Debug)]
pub(crate) struct XorShift64Star {
    state: u64,
}

impl XorShift64Star {
    /// Seeds through one SplitMix64 round so that small or similar seeds give unrelated streams
    /// and seed 0 is allowed (SplitMix64 of 0 is non-zero; the `| 1` is a belt-and-braces guard).
    pub(crate) fn new(seed: u64) -> XorShift64Star {
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        XorShift64Star { state: z | 1 }
    }

    fn next_u64(&mut self) -> u64 {
        let mut x = self.state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.state = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform on [0, 1) with 53 random bits.
    fn next_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Approximately standard normal: Σ₁¹² U(0,1) − 6 has mean 0 and variance 12·(1/12) = 1.
    pub(crate) fn next_gaussian(&mut self) -> f64 {
        let mut sum = 0.0;
        for _ in 0..12 {
            sum += self.next_unit();
        }
        sum - 6.0
    }
}

/// Sensor state: a fixed ring of past true torques and the noise generator.
#[derive(Clone, Debug)]
pub(crate) struct TorqueSensor {
    ring_nm: [f64; RING_LEN],
    head: usize,
    delay_steps: usize,
    noise_std_nm: f64,
    quantum_nm: f64,
    rng: XorShift64Star,
}

impl TorqueSensor {
    /// A sensor whose delay line is pre-filled with `initial_nm` (the torque before t = 0).
    pub(crate) fn new(params: &SensorParams, initial_nm: f64) -> TorqueSensor {
        TorqueSensor {
            ring_nm: [initial_nm; RING_LEN],
            head: 0,
            delay_steps: params.delay_steps.min(MAX_SENSOR_DELAY_STEPS),
            noise_std_nm: params.noise_std_nm,
            quantum_nm: params.quantum_nm,
            rng: XorShift64Star::new(params.seed),
        }
    }

    /// Feed one sub-step's true shaft torque, get the reading: the value `delay_steps` sub-steps
    /// old, plus noise, quantised. The generator is drawn only when noise is enabled, so a
    /// noise-free sensor is exactly the delayed, quantised truth.
    pub(crate) fn sample(&mut self, true_nm: f64) -> f64 {
        self.ring_nm[self.head] = true_nm;
        let read_index = (self.head + RING_LEN - self.delay_steps) % RING_LEN;
        self.head = (self.head + 1) % RING_LEN;
        let mut reading_nm = self.ring_nm[read_index];
        if self.noise_std_nm > 0.0 {
            reading_nm += self.noise_std_nm * self.rng.next_gaussian();
        }
        quantise(reading_nm, self.quantum_nm)
    }
}

/// Round to the nearest multiple of `quantum` (ties away from zero); `quantum == 0` passes
/// through.
pub(crate) fn quantise(value: f64, quantum: f64) -> f64 {
    if quantum > 0.0 {
        (value / quantum).round() * quantum
    } else {
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(delay_steps: usize) -> SensorParams {
        SensorParams {
            noise_std_nm: 0.0,
            quantum_nm: 0.0,
            delay_steps,
            seed: 1,
        }
    }

    #[test]
    fn delay_line_delays_by_exactly_n_samples() {
        for delay in [0usize, 1, 7, MAX_SENSOR_DELAY_STEPS] {
            let mut s = TorqueSensor::new(&params(delay), -1.0);
            for k in 0..200 {
                let out = s.sample(k as f64);
                let expected = if k >= delay { (k - delay) as f64 } else { -1.0 };
                assert_eq!(out, expected, "delay {delay}, sample {k}");
            }
        }
    }

    #[test]
    fn quantise_rounds_to_nearest_step() {
        assert_eq!(quantise(1.234, 0.0), 1.234);
        assert!((quantise(1.234, 0.01) - 1.23).abs() < 1e-12);
        assert!((quantise(-1.236, 0.01) + 1.24).abs() < 1e-12);
        assert!((quantise(7.4, 0.5) - 7.5).abs() < 1e-12);
    }

    #[test]
    fn gaussian_has_unit_variance_and_is_reproducible() {
        let mut a = XorShift64Star::new(42);
        let mut b = XorShift64Star::new(42);
        let n = 200_000;
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        for _ in 0..n {
            let x = a.next_gaussian();
            assert_eq!(x.to_bits(), b.next_gaussian().to_bits());
            assert!(x.abs() <= 6.0);
            sum += x;
            sum_sq += x * x;
        }
        let mean = sum / n as f64;
        let var = sum_sq / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
    }

    #[test]
    fn seed_zero_is_usable_and_seeds_differ() {
        let mut z = XorShift64Star::new(0);
        let mut o = XorShift64Star::new(1);
        let first_zero = z.next_u64();
        assert_ne!(first_zero, 0);
        assert_ne!(first_zero, o.next_u64());
    }
}
