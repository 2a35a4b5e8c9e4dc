//! Road-load least-squares fit: the coefficients F = A + B·v + C·v² of a coastdown.
//!
//! Why it exists: a coastdown (SAE J2263) measures the road load as the deceleration of a
//! freely rolling vehicle, F = −m_eff·dv/dt at each speed; the dyno then needs A, B and C to
//! reproduce it. A run gives 10⁵–10⁶ samples, so the fit is streamed: [`RoadLoadFit::add`]
//! takes one (speed, force) sample at a time in constant memory, [`RoadLoadFit::solve`] gives
//! the coefficients at any point.
//!
//! Numerics: the speed is scaled by a fixed reference (10 m/s) so the three columns 1, v, v²
//! have comparable sizes, and the fit is kept not as normal-equation sums but as the
//! triangular factor R of a QR factorisation, updated by three Givens rotations per sample
//! (recursive least squares in square-root form). Its accuracy depends on the condition of the
//! samples themselves, not its square as the normal equations would, and the residual sum of
//! squares accumulates as a sum of non-negative terms, with no cancellation between ΣF² and
//! the fitted part.

use hilrig_model::road::{MPS_PER_MPH, N_PER_LBF};

/// Reference speed the speeds are scaled by before they enter the fit, m/s.
const SPEED_SCALE_MPS: f64 = 10.0;

/// Smallest ratio of a diagonal element of R to its column's norm for the system to count as
/// not singular: far above rounding (≈ 1e-15 for a column that depends exactly on the others,
/// e.g. every sample at one or two speeds), far below any usable spread of speeds.
const RANK_TOLERANCE: f64 = 1e-10;

/// Road-load coefficients F = A + B·v + C·v² (F in N, positive resisting forward motion;
/// v in m/s, forward).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadLoad {
    /// Constant term A, N.
    pub a_n: f64,
    /// Linear term B, N per m/s.
    pub b_n_per_mps: f64,
    /// Quadratic term C, N per (m/s)².
    pub c_n_per_mps2: f64,
    /// RMS of the samples' distance from the fitted curve, N (≥ 0; 0 for a perfect fit):
    /// √(Σ residual² / samples).
    pub residual_rms_n: f64,
}

impl RoadLoad {
    /// The fitted force at `speed_mps`, m/s: A + B·v + C·v², N (the polynomial as fitted, for
    /// the forward speeds of the coastdown).
    pub fn force_n(&self, speed_mps: f64) -> f64 {
        self.a_n + speed_mps * (self.b_n_per_mps + speed_mps * self.c_n_per_mps2)
    }

    /// A in EPA units (F in lbf, v in mph), lbf.
    pub fn a_lbf(&self) -> f64 {
        self.a_n / N_PER_LBF
    }

    /// B in EPA units (F in lbf, v in mph), lbf per mph.
    pub fn b_lbf_per_mph(&self) -> f64 {
        self.b_n_per_mps * MPS_PER_MPH / N_PER_LBF
    }

    /// C in EPA units (F in lbf, v in mph), lbf per mph².
    pub fn c_lbf_per_mph2(&self) -> f64 {
        self.c_n_per_mps2 * MPS_PER_MPH * MPS_PER_MPH / N_PER_LBF
    }

    /// The mean of two fits' coefficients (J2263 averages the two directions of a pair; a
    /// grade's force m·g·sinθ, equal and opposite in the two directions, cancels in A).
    /// Residual: the root of the mean of the two squared residuals, N.
    pub fn mean(&self, other: &RoadLoad) -> RoadLoad {
        let squares_n2 = self.residual_rms_n.powi(2) + other.residual_rms_n.powi(2);
        RoadLoad {
            a_n: 0.5 * (self.a_n + other.a_n),
            b_n_per_mps: 0.5 * (self.b_n_per_mps + other.b_n_per_mps),
            c_n_per_mps2: 0.5 * (self.c_n_per_mps2 + other.c_n_per_mps2),
            residual_rms_n: (0.5 * squares_n2).sqrt(),
        }
    }
}

/// The accumulated state of a least-squares fit of F = A + B·v + C·v² (v in m/s, F in N): the
/// upper-triangular factor of the samples' QR factorisation and the residual sum of squares.
/// Constant size; nothing is allocated.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RoadLoadFit {
    /// Rows of R (3×3 upper triangle, in the scaled speed x = v / 10 m/s) with Qᵀ·F as their
    /// fourth column, N.
    r: [[f64; 4]; 3],
    /// Residual sum of squares, N².
    ssr_n2: f64,
    /// Samples taken.
    samples: u64,
}

impl RoadLoadFit {
    /// An empty fit.
    pub fn new() -> RoadLoadFit {
        RoadLoadFit::default()
    }

    /// Takes one sample: the force `force_n`, N (positive resisting forward motion), at the
    /// speed `speed_mps`, m/s. A sample with a non-finite value (or a speed so large that its
    /// square overflows) is ignored. No allocation.
    pub fn add(&mut self, speed_mps: f64, force_n: f64) {
        let x = speed_mps / SPEED_SCALE_MPS;
        let mut row = [1.0, x, x * x, force_n];
        if !row.iter().all(|value| value.is_finite()) {
            return;
        }
        for k in 0..3 {
            self.rotate_in(k, &mut row);
        }
        self.ssr_n2 += row[3] * row[3];
        self.samples += 1;
    }

    /// Rotates `row` into row `k` of R with a Givens rotation so that `row[k]` becomes 0.
    fn rotate_in(&mut self, k: usize, row: &mut [f64; 4]) {
        let (diagonal, lead) = (self.r[k][k], row[k]);
        if lead == 0.0 {
            return;
        }
        let h = diagonal.hypot(lead);
        let (cos, sin) = (diagonal / h, lead / h);
        for (r_kj, w_j) in self.r[k].iter_mut().zip(row.iter_mut()).skip(k) {
            (*r_kj, *w_j) = (cos * *r_kj + sin * *w_j, cos * *w_j - sin * *r_kj);
        }
        row[k] = 0.0;
    }

    /// Samples taken (those ignored as non-finite not counted).
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The least-squares coefficients and the fit's residual. `None` with fewer than 3 samples,
    /// a singular system (all samples at one or two speeds) or a non-finite result.
    pub fn solve(&self) -> Option<RoadLoad> {
        if self.samples < 3 || !self.full_rank() {
            return None;
        }
        let r = &self.r;
        let c_scaled = r[2][3] / r[2][2];
        let b_scaled = (r[1][3] - r[1][2] * c_scaled) / r[1][1];
        let a_n = (r[0][3] - r[0][1] * b_scaled - r[0][2] * c_scaled) / r[0][0];
        let load = RoadLoad {
            a_n,
            b_n_per_mps: b_scaled / SPEED_SCALE_MPS,
            c_n_per_mps2: c_scaled / (SPEED_SCALE_MPS * SPEED_SCALE_MPS),
            residual_rms_n: (self.ssr_n2 / self.samples as f64).sqrt(),
        };
        let finite = [
            load.a_n,
            load.b_n_per_mps,
            load.c_n_per_mps2,
            load.residual_rms_n,
        ]
        .iter()
        .all(|value| value.is_finite());
        finite.then_some(load)
    }

    /// Whether each diagonal element of R stands clear of rounding against its column's norm
    /// (the norm of the samples' column 1, x or x²: R keeps it).
    fn full_rank(&self) -> bool {
        (0..3).all(|k| {
            let norm = (0..=k).map(|i| self.r[i][k].powi(2)).sum::<f64>().sqrt();
            self.r[k][k].abs() > RANK_TOLERANCE * norm
        })
    }
}
