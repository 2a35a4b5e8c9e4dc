//! The power unit's efficiency as a map over torque and speed.
//!
//! # Why
//!
//! A traction drive's efficiency is far from constant: a motor and its inverter reach 95 % near
//! their rated point and fall to 60–80 % at low torque or low speed, where a drive cycle spends
//! much of its time. The energy a unit draws from the DC link is its mechanical power over that
//! efficiency, so a constant η misplaces the energy of a cycle by as much as the map varies.
//! A measured map (the usual test-bed product: η on a grid of speeds and torques) gives the
//! plant the energy a physical unit really drew, from its measured torque and speed.
//!
//! # The map
//!
//! `η(|T|, |ω|)` on a rectangular grid, bilinear between grid points and held at the nearest
//! edge outside it. Symmetric in the signs of torque and speed: motoring and generating at the
//! same operating point share one efficiency (a map per quadrant would be the refinement).
//! Motoring draws `P_el = P_m/η`, generating returns `P_el = P_m·η`.

use crate::error::StandError;

/// η over a grid of shaft speeds (rows) and torques (columns). Create with
/// [`EfficiencyMap::new`], which checks the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct EfficiencyMap {
    speeds_radps: Vec<f64>,
    torques_nm: Vec<f64>,
    /// Row-major: `efficiency[i·n_torques + j]` at `speeds_radps[i]`, `torques_nm[j]`.
    efficiency: Vec<f64>,
}

impl EfficiencyMap {
    /// A map from speed magnitudes (rad/s, ≥ 0, strictly increasing, at least 2), torque
    /// magnitudes (N·m, the same rules) and one row of efficiencies per speed, one value per
    /// torque (each in (0, 1]). The error names the offending part (`power_unit.efficiency_map.…`).
    pub fn new(
        speeds_radps: Vec<f64>,
        torques_nm: Vec<f64>,
        rows: Vec<Vec<f64>>,
    ) -> Result<EfficiencyMap, StandError> {
        axis(
            "power_unit.efficiency_map.speeds_radps",
            &speeds_radps,
            "rad/s",
        )?;
        axis("power_unit.efficiency_map.torques_nm", &torques_nm, "N·m")?;
        if rows.len() != speeds_radps.len() {
            return Err(StandError::invalid(
                "power_unit.efficiency_map.efficiency",
                rows.len() as f64,
                "rows",
                format!("must have one row per speed ({})", speeds_radps.len()),
            ));
        }
        let mut efficiency = Vec::with_capacity(rows.len() * torques_nm.len());
        for row in rows {
            if row.len() != torques_nm.len() {
                return Err(StandError::invalid(
                    "power_unit.efficiency_map.efficiency",
                    row.len() as f64,
                    "values",
                    format!(
                        "every row must have one value per torque ({})",
                        torques_nm.len()
                    ),
                ));
            }
            for eta in row {
                if !(eta > 0.0 && eta <= 1.0) {
                    return Err(StandError::invalid(
                        "power_unit.efficiency_map.efficiency",
                        eta,
                        "-",
                        "every efficiency must be in (0, 1]",
                    ));
                }
                efficiency.push(eta);
            }
        }
        Ok(EfficiencyMap {
            speeds_radps,
            torques_nm,
            efficiency,
        })
    }

    /// η at `torque_nm` and `speed_radps` (either sign): bilinear on the grid, held at its
    /// edges. A non-finite input reads as the grid's first point on that axis. No allocation.
    pub fn at(&self, torque_nm: f64, speed_radps: f64) -> f64 {
        let (i, u) = locate(&self.speeds_radps, speed_radps.abs());
        let (j, v) = locate(&self.torques_nm, torque_nm.abs());
        let n = self.torques_nm.len();
        let e = |a: usize, b: usize| self.efficiency[a * n + b];
        let low = e(i, j) + v * (e(i, j + 1) - e(i, j));
        let high = e(i + 1, j) + v * (e(i + 1, j + 1) - e(i + 1, j));
        low + u * (high - low)
    }

    /// The grid's speeds, rad/s.
    pub fn speeds_radps(&self) -> &[f64] {
        &self.speeds_radps
    }

    /// The grid's torques, N·m.
    pub fn torques_nm(&self) -> &[f64] {
        &self.torques_nm
    }
}

/// `values` is an axis: at least 2 finite values, the first ≥ 0, strictly increasing.
fn axis(name: &'static str, values: &[f64], unit: &'static str) -> Result<(), StandError> {
    if values.len() < 2 {
        return Err(StandError::invalid(
            name,
            values.len() as f64,
            "points",
            "needs at least 2 points",
        ));
    }
    if let Some(&bad) = values.iter().find(|x| !x.is_finite() || **x < 0.0) {
        return Err(StandError::invalid(
            name,
            bad,
            unit,
            "every point must be finite and ≥ 0 (the map is read at |T|, |ω|)",
        ));
    }
    if let Some(w) = values.windows(2).find(|w| w[1] <= w[0]) {
        return Err(StandError::invalid(
            name,
            w[1],
            unit,
            "must increase strictly: this point is not above the one before it",
        ));
    }
    Ok(())
}

/// The cell of `axis` holding `x` and the fraction across it: `(k, f)` with
/// `x ≈ axis[k] + f·(axis[k+1] − axis[k])`, `f` clamped to [0, 1].
fn locate(axis: &[f64], x: f64) -> (usize, f64) {
    let last = axis.len() - 2;
    let k = if x.is_finite() {
        axis[1..=last].partition_point(|&a| a <= x)
    } else {
        0
    };
    let f = if x.is_finite() {
        ((x - axis[k]) / (axis[k + 1] - axis[k])).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (k, f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A map whose η is linear in both axes is reproduced exactly between its points.
    #[test]
    fn bilinear_reproduces_a_bilinear_function_and_holds_its_edges() {
        let eta = |t: f64, w: f64| 0.6 + 0.001 * t + 0.0005 * w + 1e-7 * t * w;
        let speeds = vec![0.0, 100.0, 250.0, 400.0];
        let torques = vec![0.0, 50.0, 150.0];
        let rows = speeds
            .iter()
            .map(|&w| torques.iter().map(|&t| eta(t, w)).collect())
            .collect();
        let map = EfficiencyMap::new(speeds, torques, rows).unwrap();
        for (t, w) in [(0.0, 0.0), (25.0, 30.0), (149.0, 399.0), (75.0, 180.0)] {
            assert!((map.at(t, w) - eta(t, w)).abs() < 1e-12, "{t} {w}");
            assert_eq!(map.at(-t, -w), map.at(t, w));
        }
        // Beyond the grid: held at the edge.
        assert_eq!(map.at(1e6, 1e6), eta(150.0, 400.0));
        assert_eq!(map.at(f64::NAN, f64::NAN), eta(0.0, 0.0));
    }

    #[test]
    fn a_bad_grid_is_refused_by_name() {
        let bad = [
            (
                vec![0.0],
                vec![0.0, 1.0],
                vec![vec![0.9, 0.9]],
                "speeds_radps",
            ),
            (
                vec![0.0, 0.0],
                vec![0.0, 1.0],
                vec![vec![0.9; 2]; 2],
                "speeds_radps",
            ),
            (
                vec![0.0, 1.0],
                vec![-1.0, 1.0],
                vec![vec![0.9; 2]; 2],
                "torques_nm",
            ),
            (
                vec![0.0, 1.0],
                vec![0.0, 1.0],
                vec![vec![0.9; 2]],
                "efficiency",
            ),
            (
                vec![0.0, 1.0],
                vec![0.0, 1.0],
                vec![vec![0.9; 2], vec![0.9]],
                "efficiency",
            ),
            (
                vec![0.0, 1.0],
                vec![0.0, 1.0],
                vec![vec![0.9, 1.1]; 2],
                "efficiency",
            ),
        ];
        for (s, t, e, name) in bad {
            let err = EfficiencyMap::new(s, t, e).unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        }
    }
}
