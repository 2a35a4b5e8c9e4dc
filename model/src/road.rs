//! Road load and road surface.
//!
//! Why two road-load forms: a rig either knows the vehicle's physical parameters (drag area,
//! rolling coefficient) or only a published coastdown (SAE J2263 / WLTP f0, f1, f2). Supporting
//! the A/B/C form directly lets a rig reproduce a published coastdown exactly.
//!
//! Both forms are *smooth* through zero speed: the speed-independent parts (rolling resistance,
//! coastdown A) use the smooth sign `tanh(v / v_ε)`, [`SMOOTH_SIGN_SPEED_MPS`] = 0.1 m/s, so a
//! parked vehicle sees no discontinuous force and the integrator does not chatter. The price is
//! that road load alone cannot hold a vehicle on a grade (the brakes do that, see
//! [`crate::vehicle`]).

/// Speed scale v_ε of the smooth sign `tanh(v/v_ε)` applied to speed-independent road-load
/// terms, m/s. 0.1 m/s: small enough that at walking pace the full force acts (tanh(10) ≈ 1),
/// large enough that the viscous slope near zero (A/v_ε) stays non-stiff at kHz rates.
pub const SMOOTH_SIGN_SPEED_MPS: f64 = 0.1;

/// Road load on the body (aero + rolling resistance), positive = resisting forward motion.
#[derive(Clone, Debug, PartialEq)]
pub enum RoadLoad {
    /// Aero + rolling from physical parameters:
    /// F_aero = ½ρ·CdA·(v−v_wind)|v−v_wind|, F_roll = f_r·ΣFz·tanh(v/v_ε).
    Physical {
        /// drag coefficient times frontal area, m²
        cd_a_m2: f64,
        /// air density, kg/m³ (1.2 at 20 °C sea level)
        air_density_kgpm3: f64,
        /// rolling resistance coefficient f_r, dimensionless (≈0.008–0.015 on asphalt)
        rolling_coeff: f64,
        /// wind velocity over ground along the vehicle's forward axis, m/s
        /// (positive = tail wind; a head wind is negative and increases drag)
        wind_mps: f64,
    },
    /// Coastdown coefficients F = a + b·v + c·v² (v in m/s), replacing aero + rolling.
    /// Applied as `a·tanh(v/v_ε) + b·v + c·v·|v|` so the force is odd in v and the vehicle can
    /// stand still; for |v| ≫ v_ε this is exactly the published polynomial.
    Coastdown {
        /// constant term A, N
        a_n: f64,
        /// linear term B, N/(m/s)
        b_n_per_mps: f64,
        /// quadratic term C, N/(m/s)²
        c_n_per_mps2: f64,
    },
}

/// 1 lbf in N (exact: 0.45359237 kg · 9.80665 m/s²).
pub const N_PER_LBF: f64 = 4.448_221_615_260_5;
/// 1 mph in m/s (exact: 1609.344 m / 3600 s).
pub const MPS_PER_MPH: f64 = 0.447_04;
/// km/h per m/s (exact).
pub const KMH_PER_MPS: f64 = 3.6;

impl RoadLoad {
    /// Coastdown coefficients as EPA publishes them (target coefficients A, B, C for
    /// F = A + B·v + C·v² with F in lbf and v in mph), converted exactly to SI:
    /// `a_n = A·N_PER_LBF`, `b = B·N_PER_LBF/MPS_PER_MPH` (N per m/s),
    /// `c = C·N_PER_LBF/MPS_PER_MPH²` (N per (m/s)²): the same force at the same speed.
    pub fn from_epa(a_lbf: f64, b_lbf_per_mph: f64, c_lbf_per_mph2: f64) -> RoadLoad {
        RoadLoad::Coastdown {
            a_n: a_lbf * N_PER_LBF,
            b_n_per_mps: b_lbf_per_mph * N_PER_LBF / MPS_PER_MPH,
            c_n_per_mps2: c_lbf_per_mph2 * N_PER_LBF / (MPS_PER_MPH * MPS_PER_MPH),
        }
    }

    /// WLTP road-load coefficients f0 (N), f1 (N per km/h), f2 (N per (km/h)²) converted to SI:
    /// `b = f1·3.6`, `c = f2·3.6²` (v in km/h = 3.6·v in m/s).
    pub fn from_wltp(f0_n: f64, f1_n_per_kmh: f64, f2_n_per_kmh2: f64) -> RoadLoad {
        RoadLoad::Coastdown {
            a_n: f0_n,
            b_n_per_mps: f1_n_per_kmh * KMH_PER_MPS,
            c_n_per_mps2: f2_n_per_kmh2 * KMH_PER_MPS * KMH_PER_MPS,
        }
    }

    /// Total road-load force, N, positive = resisting forward motion (it has the sign of
    /// `speed_mps`, up to wind). `normal_load_sum_n` (ΣFz, N) scales the rolling resistance of
    /// [`RoadLoad::Physical`] and is ignored by [`RoadLoad::Coastdown`].
    pub fn force_n(&self, speed_mps: f64, normal_load_sum_n: f64) -> f64 {
        match *self {
            RoadLoad::Physical { rolling_coeff, .. } => {
                let smooth_sign = (speed_mps / SMOOTH_SIGN_SPEED_MPS).tanh();
                self.aero_force_n(speed_mps) + rolling_coeff * normal_load_sum_n * smooth_sign
            }
            RoadLoad::Coastdown {
                a_n, b_n_per_mps, ..
            } => {
                let smooth_sign = (speed_mps / SMOOTH_SIGN_SPEED_MPS).tanh();
                a_n * smooth_sign + b_n_per_mps * speed_mps + self.aero_force_n(speed_mps)
            }
        }
    }

    /// The part of the road load that acts at body height (aerodynamic drag), N; used for the
    /// pitch moment in the normal-load solve. For [`RoadLoad::Coastdown`] the quadratic term
    /// c·v|v| is taken as the aero part (A and B are tyre/driveline losses acting at the ground).
    pub fn aero_force_n(&self, speed_mps: f64) -> f64 {
        match *self {
            RoadLoad::Physical {
                cd_a_m2,
                air_density_kgpm3,
                wind_mps,
                ..
            } => {
                let airspeed_mps = speed_mps - wind_mps;
                0.5 * air_density_kgpm3 * cd_a_m2 * airspeed_mps * airspeed_mps.abs()
            }
            RoadLoad::Coastdown { c_n_per_mps2, .. } => c_n_per_mps2 * speed_mps * speed_mps.abs(),
        }
    }

    pub(crate) fn validate(&self, prefix: &str) -> Result<(), crate::ModelError> {
        use crate::error::check;
        let name = |field: &str| crate::Parameter::top(format!("{prefix}.{field}"));
        match *self {
            RoadLoad::Physical {
                cd_a_m2,
                air_density_kgpm3,
                rolling_coeff,
                wind_mps,
            } => {
                check(
                    &|| name("cd_a_m2"),
                    cd_a_m2,
                    "m²",
                    cd_a_m2 >= 0.0,
                    "must be ≥ 0",
                )?;
                check(
                    &|| name("air_density_kgpm3"),
                    air_density_kgpm3,
                    "kg/m³",
                    (0.0..=5.0).contains(&air_density_kgpm3),
                    "must be in 0..=5",
                )?;
                check(
                    &|| name("rolling_coeff"),
                    rolling_coeff,
                    "-",
                    (0.0..=0.5).contains(&rolling_coeff),
                    "must be in 0..=0.5",
                )?;
                check(&|| name("wind_mps"), wind_mps, "m/s", true, "")?;
            }
            RoadLoad::Coastdown {
                a_n,
                b_n_per_mps,
                c_n_per_mps2,
            } => {
                // Negative coefficients would make the road *push* the vehicle at some speed,
                // a perpetual-motion road; published coastdowns are all ≥ 0.
                check(&|| name("a_n"), a_n, "N", a_n >= 0.0, "must be ≥ 0")?;
                check(
                    &|| name("b_n_per_mps"),
                    b_n_per_mps,
                    "N/(m/s)",
                    b_n_per_mps >= 0.0,
                    "must be ≥ 0",
                )?;
                check(
                    &|| name("c_n_per_mps2"),
                    c_n_per_mps2,
                    "N/(m/s)²",
                    c_n_per_mps2 >= 0.0,
                    "must be ≥ 0",
                )?;
            }
        }
        Ok(())
    }
}

/// The road under the vehicle at this instant; the plant gets it from the cycle (grade) and
/// from the test definition (friction). Both may change every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Road {
    /// rise/run (0.18 = 18 %), positive uphill; the slope angle is θ = atan(grade)
    pub grade: f64,
    /// multiplies every tyre's μ (1 = the tyre's own curve, 0.5 = half the adhesion)
    pub friction_scale: f64,
}

/// Flat road with the tyres' own friction (`friction_scale = 1`): a derived default of 0 would
/// silently remove all adhesion.
impl Default for Road {
    fn default() -> Road {
        Road {
            grade: 0.0,
            friction_scale: 1.0,
        }
    }
}

impl Road {
    /// A road of the given grade (rise/run) with the tyres' own friction.
    pub fn with_grade(grade: f64) -> Road {
        Road {
            grade,
            friction_scale: 1.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coastdown_is_the_polynomial_above_walking_pace_and_smooth_at_zero() {
        let rl = RoadLoad::Coastdown {
            a_n: 150.0,
            b_n_per_mps: 2.0,
            c_n_per_mps2: 0.4,
        };
        let v = 20.0;
        assert!((rl.force_n(v, 0.0) - (150.0 + 2.0 * v + 0.4 * v * v)).abs() < 1e-9);
        assert_eq!(rl.force_n(0.0, 0.0), 0.0);
        assert_eq!(rl.force_n(-v, 0.0), -rl.force_n(v, 0.0));
        assert!(rl.force_n(0.01, 0.0) < 20.0);
    }

    #[test]
    fn physical_aero_and_rolling() {
        let rl = RoadLoad::Physical {
            cd_a_m2: 0.6,
            air_density_kgpm3: 1.2,
            rolling_coeff: 0.01,
            wind_mps: -5.0, // head wind
        };
        let f = rl.force_n(20.0, 15_000.0);
        let expected = 0.5 * 1.2 * 0.6 * 25.0 * 25.0 + 0.01 * 15_000.0;
        assert!((f - expected).abs() < 1e-6);
        // Standing in a head wind, the wind pushes the car backwards.
        assert!(rl.aero_force_n(0.0) > 0.0);
    }

    #[test]
    fn epa_and_wltp_convert_to_the_same_force() {
        // 30 lbf + 0.5 lbf/mph·v + 0.02 lbf/mph²·v² at 50 mph, in N, against the SI form.
        let si = RoadLoad::from_epa(30.0, 0.5, 0.02);
        let v_mph = 50.0;
        let f_lbf = 30.0 + 0.5 * v_mph + 0.02 * v_mph * v_mph;
        let f_n = si.force_n(v_mph * 0.44704, 0.0);
        assert!((f_n - f_lbf * 4.4482216152605).abs() < 1e-9 * f_n);
        let w = RoadLoad::from_wltp(150.0, 1.2, 0.035);
        let v_kmh = 100.0;
        let f = w.force_n(v_kmh / 3.6, 0.0);
        assert!((f - (150.0 + 1.2 * v_kmh + 0.035 * v_kmh * v_kmh)).abs() < 1e-9 * f);
    }

    #[test]
    fn default_road_keeps_the_tyres_friction() {
        assert_eq!(Road::default().friction_scale, 1.0);
        assert_eq!(Road::with_grade(0.18).grade, 0.18);
    }
}
