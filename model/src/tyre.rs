//! Tyre adhesion curves μ(κ).
//!
//! Why curves and not a constant μ: slip tests (launch on ice, ABS-like lock-up, split friction
//! between axles) are what a multi-axle rig is for, and they depend on the shape of μ(κ) — its
//! initial slope (slip stiffness), its peak and the sliding value beyond the peak.
//!
//! Slip κ = (ω·r − v)/|v| is positive when the wheel drives (spins faster than the road) and
//! negative when it brakes; μ(κ) is odd, so braking mirrors driving. The *transient* slip state
//! that feeds these curves is integrated in [`crate::vehicle`].

use crate::error::check;
use crate::{ModelError, Parameter};

/// An adhesion curve μ(κ): longitudinal force / normal load as a function of slip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TyreCurve {
    /// Pacejka's Magic Formula μ(κ) = D·sin(C·atan(Bκ − E(Bκ − atan Bκ))); D is the peak μ,
    /// B·C·D the slip stiffness (per unit load).
    MagicFormula {
        /// stiffness factor B, dimensionless
        b: f64,
        /// shape factor C (1 < C ≤ 2 for a curve with a peak)
        c: f64,
        /// peak factor D = μ_peak
        d: f64,
        /// curvature factor E (≤ 1)
        e: f64,
    },
    /// Burckhardt μ(s) = c1·(1 − e^(−c2·s)) − c3·s for 0 ≤ s ≤ 1, mirrored for s < 0. The model
    /// is fitted on 0..1 (1 = locked wheel); beyond |s| = 1 the value at 1 is held.
    Burckhardt {
        /// c1, dimensionless
        c1: f64,
        /// c2, dimensionless
        c2: f64,
        /// c3, dimensionless
        c3: f64,
    },
}

/// Shape factor C used by [`TyreCurve::from_peak`] (that of the dry preset).
const FROM_PEAK_C: f64 = 1.9;
/// Curvature factor E used by [`TyreCurve::from_peak`] (that of the dry preset).
const FROM_PEAK_E: f64 = 0.97;

impl TyreCurve {
    /// Names accepted by [`TyreCurve::preset`].
    pub const PRESET_NAMES: &'static [&'static str] = &[
        "dry_asphalt",
        "wet_asphalt",
        "dry_concrete",
        "cobblestone_dry",
        "cobblestone_wet",
        "snow",
        "ice",
        "mf_dry",
        "mf_wet",
        "mf_snow",
        "mf_ice",
    ];

    /// μ(κ), odd in κ. `slip` is dimensionless (0.1 = 10 % drive slip, −1 = locked wheel).
    pub fn mu(&self, slip: f64) -> f64 {
        match *self {
            TyreCurve::MagicFormula { b, c, d, e } => {
                let bk = b * slip;
                d * (c * (bk - e * (bk - bk.atan())).atan()).sin()
            }
            TyreCurve::Burckhardt { c1, c2, c3 } => {
                let s = slip.abs().min(1.0);
                let mu_abs = c1 * (1.0 - (-c2 * s).exp()) - c3 * s;
                if slip < 0.0 { -mu_abs } else { mu_abs }
            }
        }
    }

    /// Presets by name (see [`TyreCurve::PRESET_NAMES`]): Burckhardt's published surfaces
    /// ("dry_asphalt" … "ice") and typical Magic Formula sets ("mf_dry" … "mf_ice").
    /// `None` for an unknown name.
    pub fn preset(name: &str) -> Option<TyreCurve> {
        let burckhardt = |c1, c2, c3| Some(TyreCurve::Burckhardt { c1, c2, c3 });
        let mf = |b, c, d, e| Some(TyreCurve::MagicFormula { b, c, d, e });
        match name {
            // Burckhardt (c1, c2, c3) with μ_max / s* in the comment.
            "dry_asphalt" => burckhardt(1.2801, 23.99, 0.52), // 1.17 / 0.17
            "wet_asphalt" => burckhardt(0.857, 33.822, 0.347), // 0.80 / 0.13
            "dry_concrete" => burckhardt(1.1973, 25.168, 0.5373), // 1.09 / 0.16
            "cobblestone_dry" => burckhardt(1.3713, 6.4565, 0.6691), // 1.00 / 0.40
            "cobblestone_wet" => burckhardt(0.4004, 33.708, 0.1204), // 0.38 / 0.14
            "snow" => burckhardt(0.1946, 94.129, 0.0646),     // 0.19 / 0.06
            "ice" => burckhardt(0.05, 306.39, 0.0),           // 0.05, no peak
            // Magic Formula (B, C, D, E) with the slip at the peak.
            "mf_dry" => mf(10.0, 1.9, 1.0, 0.97), // κ* ≈ 0.18
            "mf_wet" => mf(12.0, 2.3, 0.82, 1.0), // κ* ≈ 0.09
            "mf_snow" => mf(5.0, 2.0, 0.3, 1.0),  // κ* ≈ 0.31
            "mf_ice" => mf(4.0, 2.0, 0.1, 1.0),   // κ* ≈ 0.39
            _ => None,
        }
    }

    /// A Magic Formula curve with peak μ `mu_max` at slip `slip_at_peak` — the two tyre numbers
    /// the source thesis works with.
    ///
    /// C = 1.9 and E = 0.97 are fixed (the shape of the dry preset), D = `mu_max`. The peak of
    /// the MF is where C·atan(φ) = π/2, φ = Bκ − E(Bκ − atan Bκ), i.e. with x = Bκ*:
    /// `x(1−E) + E·atan(x) = tan(π/(2C))`. The left side is strictly increasing in x
    /// (derivative (1−E) + E/(1+x²) > 0), so x is found by bisection once and B = x/κ*.
    /// For κ* = 0.18 this gives B ≈ 10.1, the dry preset.
    pub fn from_peak(mu_max: f64, slip_at_peak: f64) -> Result<TyreCurve, ModelError> {
        check(
            &|| Parameter::top("mu_max"),
            mu_max,
            "-",
            mu_max > 0.0 && mu_max <= 3.0,
            "must be in (0, 3]",
        )?;
        check(
            &|| Parameter::top("slip_at_peak"),
            slip_at_peak,
            "-",
            (0.005..=1.0).contains(&slip_at_peak),
            "must be in [0.005, 1]",
        )?;
        let target = (std::f64::consts::PI / (2.0 * FROM_PEAK_C)).tan();
        let f = |x: f64| x * (1.0 - FROM_PEAK_E) + FROM_PEAK_E * x.atan() - target;
        let (mut lo, mut hi) = (0.0_f64, 100.0_f64);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Ok(TyreCurve::MagicFormula {
            b: 0.5 * (lo + hi) / slip_at_peak,
            c: FROM_PEAK_C,
            d: mu_max,
            e: FROM_PEAK_E,
        })
    }

    /// Slope dμ/dκ at κ = 0 (longitudinal slip stiffness per unit normal load, dimensionless):
    /// B·C·D for the Magic Formula, c1·c2 − c3 for Burckhardt.
    pub fn slip_stiffness(&self) -> f64 {
        match *self {
            TyreCurve::MagicFormula { b, c, d, .. } => b * c * d,
            TyreCurve::Burckhardt { c1, c2, c3 } => c1 * c2 - c3,
        }
    }

    /// The peak of the curve on 0 < κ ≤ 1: `(slip_at_peak, mu_peak)`. A curve that rises all the
    /// way (Burckhardt ice) peaks at κ = 1. Found numerically (scan + golden section), so it is
    /// meant for set-up code, not for the hard-timed step.
    pub fn peak(&self) -> (f64, f64) {
        const SCAN_POINTS: usize = 1000;
        let mut best_k = 0;
        let mut best_mu = f64::NEG_INFINITY;
        for k in 1..=SCAN_POINTS {
            let mu = self.mu(k as f64 / SCAN_POINTS as f64);
            if mu > best_mu {
                best_mu = mu;
                best_k = k;
            }
        }
        // Golden-section refinement within the neighbouring scan cells.
        let step = 1.0 / SCAN_POINTS as f64;
        let mut lo = ((best_k as f64 - 1.0) * step).max(0.0);
        let mut hi = ((best_k as f64 + 1.0) * step).min(1.0);
        let inv_phi = (5.0_f64.sqrt() - 1.0) / 2.0;
        for _ in 0..80 {
            let a = hi - inv_phi * (hi - lo);
            let b = lo + inv_phi * (hi - lo);
            if self.mu(a) < self.mu(b) {
                lo = a;
            } else {
                hi = b;
            }
        }
        let k = 0.5 * (lo + hi);
        let mu = self.mu(k);
        if mu >= best_mu {
            (k, mu)
        } else {
            (best_k as f64 * step, best_mu)
        }
    }

    /// Inverse of the rising branch: the slip κ ≥ 0 at which μ(κ) = `mu` (for `mu ≥ 0`; mirrored
    /// for negative). `None` when |mu| exceeds the peak. Set-up/test helper (bisection).
    pub fn slip_for_mu(&self, mu: f64) -> Option<f64> {
        let (k_peak, mu_peak) = self.peak();
        let target = mu.abs();
        if !target.is_finite() || target > mu_peak {
            return None;
        }
        let (mut lo, mut hi) = (0.0_f64, k_peak);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.mu(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let k = 0.5 * (lo + hi);
        Some(if mu < 0.0 { -k } else { k })
    }

    pub(crate) fn validate(&self, prefix: &Parameter) -> Result<(), ModelError> {
        let name = |field: &str| prefix.join(field);
        match *self {
            TyreCurve::MagicFormula { b, c, d, e } => {
                check(&|| name("b"), b, "-", b > 0.0, "must be > 0")?;
                check(
                    &|| name("c"),
                    c,
                    "-",
                    c > 0.0 && c < 3.0,
                    "must be in (0, 3)",
                )?;
                check(
                    &|| name("d"),
                    d,
                    "-",
                    d > 0.0 && d <= 3.0,
                    "must be in (0, 3]",
                )?;
                check(&|| name("e"), e, "-", e <= 1.0, "must be ≤ 1")?;
            }
            TyreCurve::Burckhardt { c1, c2, c3 } => {
                check(
                    &|| name("c1"),
                    c1,
                    "-",
                    c1 > 0.0 && c1 <= 3.0,
                    "must be in (0, 3]",
                )?;
                check(&|| name("c2"), c2, "-", c2 > 0.0, "must be > 0")?;
                check(&|| name("c3"), c3, "-", c3 >= 0.0, "must be ≥ 0")?;
                // μ must stay ≥ 0 on the fitted range 0..1, or a locked wheel would be pushed.
                check(
                    &|| name("c3"),
                    c3,
                    "-",
                    c1 * (1.0 - (-c2).exp()) >= c3,
                    "too large: μ(1) = c1(1−e^(−c2)) − c3 would be negative",
                )?;
                check(
                    &|| name("c3"),
                    c3,
                    "-",
                    c1 * c2 > c3,
                    "too large: slip stiffness c1·c2 − c3 must be > 0",
                )?;
            }
        }
        // μ must stay ≥ 0 for driving slip on the simulated range 0..1 (C > 2 with E < 1 can
        // turn the Magic Formula negative, which would push a sliding tyre).
        for k in 1..=200 {
            let slip = k as f64 / 200.0;
            let mu = self.mu(slip);
            if mu.is_nan() || mu < 0.0 {
                return Err(ModelError::invalid(
                    prefix.clone(),
                    slip,
                    "-",
                    "μ(κ) is negative at this slip (check C and E)",
                ));
            }
        }
        Ok(())
    }
}

/// A tyre: its adhesion curve and its relaxation length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TyreParams {
    /// μ(κ) of this tyre on its reference surface
    pub curve: TyreCurve,
    /// relaxation length σ of the transient slip, m (0.1–0.5 m for car tyres): the rolling
    /// distance over which the tyre's slip (and force) follows a step in wheel slip
    pub relaxation_length_m: f64,
}

impl TyreParams {
    pub(crate) fn validate(&self, prefix: &Parameter) -> Result<(), ModelError> {
        self.curve.validate(&prefix.join("curve"))?;
        check(
            &|| prefix.join("relaxation_length_m"),
            self.relaxation_length_m,
            "m",
            self.relaxation_length_m >= 0.01 && self.relaxation_length_m <= 5.0,
            "must be in [0.01, 5]",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_have_the_published_peaks() {
        // (name, μ_max, slip at peak) from the Burckhardt table and the MF notes.
        for (name, mu_max, slip) in [
            ("dry_asphalt", 1.17, 0.17),
            ("wet_asphalt", 0.80, 0.13),
            ("dry_concrete", 1.09, 0.16),
            ("cobblestone_dry", 1.00, 0.40),
            ("cobblestone_wet", 0.38, 0.14),
            ("snow", 0.19, 0.06),
            ("mf_dry", 1.0, 0.18),
            ("mf_wet", 0.82, 0.09),
            ("mf_snow", 0.3, 0.31),
            ("mf_ice", 0.1, 0.39),
        ] {
            let curve = TyreCurve::preset(name).unwrap();
            let (k, mu) = curve.peak();
            assert!((mu - mu_max).abs() < 0.015, "{name}: μ {mu}");
            assert!((k - slip).abs() < 0.015, "{name}: κ {k}");
            curve.validate(&Parameter::top(name)).unwrap();
        }
        let ice = TyreCurve::preset("ice").unwrap();
        assert!((ice.mu(1.0) - 0.05).abs() < 1e-9);
        assert_eq!(TyreCurve::preset("gravel"), None);
        for name in TyreCurve::PRESET_NAMES {
            assert!(TyreCurve::preset(name).is_some());
        }
    }

    #[test]
    fn mu_is_odd_and_slope_is_slip_stiffness() {
        for name in TyreCurve::PRESET_NAMES {
            let c = TyreCurve::preset(name).unwrap();
            for k in [0.001, 0.05, 0.2, 0.7, 1.0, 3.0] {
                assert_eq!(c.mu(-k), -c.mu(k), "{name}");
            }
            assert_eq!(c.mu(0.0), 0.0);
            let h = 1e-7;
            let slope = (c.mu(h) - c.mu(-h)) / (2.0 * h);
            let cs = c.slip_stiffness();
            assert!((slope - cs).abs() < 1e-3 * cs, "{name}: {slope} vs {cs}");
        }
    }

    #[test]
    fn from_peak_hits_the_requested_peak() {
        for (mu, k) in [(1.0, 0.18), (0.8, 0.1), (0.3, 0.3), (0.1, 0.4), (1.2, 0.05)] {
            let c = TyreCurve::from_peak(mu, k).unwrap();
            let (kp, mup) = c.peak();
            assert!((mup - mu).abs() < 1e-6, "{mup} vs {mu}");
            assert!((kp - k).abs() < 1e-4, "{kp} vs {k}");
        }
        // The dry preset's B is recovered from its own peak.
        if let TyreCurve::MagicFormula { b, .. } = TyreCurve::from_peak(1.0, 0.18).unwrap() {
            assert!((b - 10.1).abs() < 0.2, "B = {b}");
        }
        assert!(TyreCurve::from_peak(0.0, 0.1).is_err());
        assert!(TyreCurve::from_peak(1.0, 2.0).is_err());
        assert!(TyreCurve::from_peak(f64::NAN, 0.1).is_err());
    }

    #[test]
    fn slip_for_mu_inverts_the_rising_branch() {
        let c = TyreCurve::preset("mf_wet").unwrap();
        for mu in [0.0, 0.1, 0.4, 0.8, -0.5] {
            let k = c.slip_for_mu(mu).unwrap();
            assert!((c.mu(k) - mu).abs() < 1e-9);
        }
        assert!(c.slip_for_mu(0.9).is_none());
    }

    #[test]
    fn invalid_curves_are_rejected_with_the_parameter_name() {
        let bad = TyreCurve::Burckhardt {
            c1: 0.5,
            c2: 10.0,
            c3: 2.0,
        };
        match bad.validate(&Parameter::at("axles", 0, "tyre.curve")) {
            Err(ModelError::InvalidParameter { parameter, .. }) => {
                assert_eq!(parameter.to_string(), "axles[0].tyre.curve.c3")
            }
            other => panic!("{other:?}"),
        }
        let negative_mf = TyreCurve::MagicFormula {
            b: 10.0,
            c: 2.8,
            d: 1.0,
            e: -2.0,
        };
        assert!(negative_mf.validate(&Parameter::top("t")).is_err());
    }
}
