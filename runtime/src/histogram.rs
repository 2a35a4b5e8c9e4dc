//! Latency histograms that record without allocating (hdrhistogram, fixed bounds).

use hdrhistogram::Histogram;
/// The result files' form of a distribution (`hilrig-results`), which a histogram reports.
pub use hilrig_results::Percentiles;

/// Nanosecond latencies from 1 ns to 100 s at 3 significant digits; values outside are clamped.
/// All memory is allocated in [`LatencyHistogram::new`]; [`LatencyHistogram::record_ns`] never
/// allocates.
pub struct LatencyHistogram {
    histogram: Histogram<u64>,
}

const HIGHEST_NS: u64 = 100_000_000_000;

impl LatencyHistogram {
    /// An empty histogram (allocates its buckets now).
    pub fn new() -> Self {
        let mut histogram =
            Histogram::new_with_bounds(1, HIGHEST_NS, 3).expect("valid histogram bounds");
        histogram.auto(false);
        Self { histogram }
    }

    /// Records one latency, ns (clamped into range; no allocation).
    pub fn record_ns(&mut self, value_ns: u64) {
        let _ = self.histogram.record(value_ns.clamp(1, HIGHEST_NS));
    }

    /// Largest value recorded, ns.
    pub fn max_ns(&self) -> u64 {
        if self.histogram.is_empty() {
            0
        } else {
            self.histogram.max()
        }
    }

    /// p50, p99, p99.9 and max, in µs (not for the hard-timed path: it walks the buckets).
    pub fn percentiles_us(&self) -> Percentiles {
        if self.histogram.is_empty() {
            return Percentiles::default();
        }
        let us = |ns: u64| ns as f64 / 1000.0;
        Percentiles {
            count: self.histogram.len(),
            p50: us(self.histogram.value_at_quantile(0.5)),
            p99: us(self.histogram.value_at_quantile(0.99)),
            p999: us(self.histogram.value_at_quantile(0.999)),
            max: us(self.histogram.max()),
        }
    }
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = LatencyHistogram::new();
        for v in 1..=1000u64 {
            h.record_ns(v * 1000);
        }
        let p = h.percentiles_us();
        assert_eq!(p.count, 1000);
        assert!((p.p50 - 500.0).abs() < 1.0, "{p:?}");
        assert!((p.p99 - 990.0).abs() < 1.0, "{p:?}");
        assert!((p.max - 1000.0).abs() < 1.0, "{p:?}");
        h.record_ns(u64::MAX);
        assert!(h.max_ns() <= HIGHEST_NS + HIGHEST_NS / 500);
    }
}
