//! Vehicle and axle parameters.
//!
//! Why validation lives here: the plant loads these from a user's file and must refuse a vehicle
//! that cannot be simulated *before* the stands start turning. [`VehicleParams::validate`] names
//! the offending parameter, its value and unit.

use crate::error::check;
use crate::{GRAVITY_MPS2, MAX_AXLES, ModelError, Parameter, RoadLoad, TyreCurve, TyreParams};

/// Default largest internal integration step, s.
///
/// Why 0.25 ms: the stiffest physical mode is the wheel–tyre torsional mode,
/// ω_n = r·√(Fz·Cκ/(J·σ)) ≈ 150–250 rad/s for a car axle (25–40 Hz). The semi-implicit
/// (symplectic) scheme is stable for ω_n·h < 2 and keeps the mode's frequency/damping accurate
/// to a few % for ω_n·h ≲ 0.1, i.e. h ≲ 0.4–0.6 ms; 0.25 ms leaves margin for light virtual
/// inertias and stiff tyres and divides the common plant periods (1 ms → 4 sub-steps,
/// 0.1 ms → 1). [`crate::Vehicle::new`] additionally shortens the sub-step when a vehicle's own
/// parameters need it (see [`crate::Vehicle::sub_step_s`]).
pub const DEFAULT_SUB_STEP_MAX_S: f64 = 2.5e-4;

/// One axle, both wheels lumped.
#[derive(Clone, Debug, PartialEq)]
pub struct AxleParams {
    /// longitudinal position of the axle centre from the CG, m, forward positive
    pub x_m: f64,
    /// rolling radius, m
    pub wheel_radius_m: f64,
    /// virtual rotating inertia of the whole axle (both wheels + driveline downstream of the
    /// shaft sensor), reduced to the wheel, kg·m²
    pub inertia_kgm2: f64,
    /// shaft speed = gear_ratio · wheel speed (dimensionless, > 0)
    pub gear_ratio: f64,
    /// efficiency when the shaft drives the wheel (shaft power > 0), 0..1
    pub gear_efficiency_drive: f64,
    /// efficiency in overrun (the wheel drives the shaft), 0..1
    pub gear_efficiency_overrun: f64,
    /// friction brake torque at the wheel for brake = 1, whole axle, N·m
    pub brake_torque_max_nm: f64,
    /// Inertia of the physical power unit ahead of the shaft sensor (shaft side), kg·m².
    /// 0 = no compensation. See the module doc of [`crate::vehicle`] for why and how it is
    /// compensated.
    pub unit_inertia_kgm2: f64,
    /// the axle's tyres
    pub tyre: TyreParams,
    /// relative vertical stiffness of this axle's suspension, used for 3+ axles (1.0 = default)
    pub stiffness_rel: f64,
}

impl AxleParams {
    /// A typical passenger-car axle at `x_m` from the CG: r = 0.32 m, J = 2.4 kg·m² (two wheels
    /// with brake discs and half-shafts), G = 9, η = 0.96 both ways, 3 kN·m brake, dry-asphalt
    /// Burckhardt tyre with σ = 0.25 m. Handy for tests and examples.
    pub fn example_car_axle(x_m: f64) -> AxleParams {
        AxleParams {
            x_m,
            wheel_radius_m: 0.32,
            inertia_kgm2: 2.4,
            gear_ratio: 9.0,
            gear_efficiency_drive: 0.96,
            gear_efficiency_overrun: 0.96,
            brake_torque_max_nm: 3000.0,
            unit_inertia_kgm2: 0.0,
            tyre: TyreParams {
                curve: TyreCurve::preset("dry_asphalt").expect("preset exists"),
                relaxation_length_m: 0.25,
            },
            stiffness_rel: 1.0,
        }
    }

    /// The axle's rotating inertia seen at the wheel including the power unit's rotor,
    /// J + G²·J_unit, kg·m².
    pub fn effective_inertia_kgm2(&self) -> f64 {
        self.inertia_kgm2 + self.gear_ratio * self.gear_ratio * self.unit_inertia_kgm2
    }

    fn validate(&self, i: usize) -> Result<(), ModelError> {
        let p = |field: &str| Parameter::at("axles", i, field);
        check(
            &|| p("x_m"),
            self.x_m,
            "m",
            self.x_m.abs() <= 50.0,
            "must be within ±50",
        )?;
        let r = self.wheel_radius_m;
        check(
            &|| p("wheel_radius_m"),
            r,
            "m",
            (0.05..=3.0).contains(&r),
            "must be in [0.05, 3]",
        )?;
        let j = self.inertia_kgm2;
        check(
            &|| p("inertia_kgm2"),
            j,
            "kg·m²",
            j > 0.0,
            "must be > 0 (a massless wheel is infinitely stiff)",
        )?;
        let g = self.gear_ratio;
        check(
            &|| p("gear_ratio"),
            g,
            "-",
            g > 0.0 && g <= 1000.0,
            "must be in (0, 1000]",
        )?;
        let ed = self.gear_efficiency_drive;
        check(
            &|| p("gear_efficiency_drive"),
            ed,
            "-",
            ed > 0.0 && ed <= 1.0,
            "must be in (0, 1]",
        )?;
        let eo = self.gear_efficiency_overrun;
        check(
            &|| p("gear_efficiency_overrun"),
            eo,
            "-",
            eo > 0.0 && eo <= 1.0,
            "must be in (0, 1]",
        )?;
        let tb = self.brake_torque_max_nm;
        check(
            &|| p("brake_torque_max_nm"),
            tb,
            "N·m",
            tb >= 0.0,
            "must be ≥ 0",
        )?;
        let ju = self.unit_inertia_kgm2;
        check(
            &|| p("unit_inertia_kgm2"),
            ju,
            "kg·m²",
            ju >= 0.0,
            "must be ≥ 0",
        )?;
        self.tyre.validate(&p("tyre"))?;
        let k = self.stiffness_rel;
        check(
            &|| p("stiffness_rel"),
            k,
            "-",
            k > 0.0 && k <= 1e3,
            "must be in (0, 1000]",
        )
    }
}

/// A load-equalising tandem bogie joining two adjacent axles (3+ axles only).
///
/// Why: the two rear axles of a truck usually hang on one walking beam or leaf-spring pair that
/// pivots at the bogie centre, so they share their load equally whatever the body's pitch. In
/// the stiffness solve (see [`crate::Vehicle::normal_loads`]) the bogie is *one* support at the
/// mid-point of its axles, with stiffness k_a + k_b (their `stiffness_rel` summed), and its load
/// is split 50/50. A 3-axle vehicle with one bogie is thus statically determinate (two
/// supports) and its loads are the 2-axle formula with the bogie centre as the rear axle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TandemBogie {
    /// indices into [`VehicleParams::axles`] of the two axles (any order); they must be
    /// neighbours by position (no other axle between them)
    pub axles: [usize; 2],
}

/// The whole virtual vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleParams {
    /// total mass (body + wheels), kg
    pub mass_kg: f64,
    /// height of the centre of gravity above the road, m (also used as the aero force height)
    pub cg_height_m: f64,
    /// road load on the body
    pub road_load: RoadLoad,
    /// 1..=[`MAX_AXLES`] axles
    pub axles: Vec<AxleParams>,
    /// Largest internal integration step, s; `step(dt)` uses ceil(dt/max) equal sub-steps.
    /// [`DEFAULT_SUB_STEP_MAX_S`] = 2.5e-4 s explains the choice.
    pub sub_step_max_s: f64,
    /// Load-equalising tandem bogies (empty: every axle is its own support).
    pub bogies: Vec<TandemBogie>,
}

impl VehicleParams {
    /// A 1800 kg all-wheel-drive passenger car: two [`AxleParams::example_car_axle`] at
    /// +1.3 m / −1.5 m, CG 0.55 m high, CdA 0.65 m², f_r = 0.011.
    pub fn example_car() -> VehicleParams {
        VehicleParams {
            mass_kg: 1800.0,
            cg_height_m: 0.55,
            road_load: RoadLoad::Physical {
                cd_a_m2: 0.65,
                air_density_kgpm3: 1.2,
                rolling_coeff: 0.011,
                wind_mps: 0.0,
            },
            axles: vec![
                AxleParams::example_car_axle(1.3),
                AxleParams::example_car_axle(-1.5),
            ],
            sub_step_max_s: DEFAULT_SUB_STEP_MAX_S,
            bogies: Vec::new(),
        }
    }

    /// Checks every parameter; the error names the parameter, its value, unit and the reason.
    pub fn validate(&self) -> Result<(), ModelError> {
        let n = self.axles.len();
        if n == 0 || n > MAX_AXLES {
            return Err(ModelError::AxleCount {
                count: n,
                max: MAX_AXLES,
            });
        }
        let m = self.mass_kg;
        check(
            &|| Parameter::top("mass_kg"),
            m,
            "kg",
            m > 0.0 && m <= 1e6,
            "must be in (0, 1e6]",
        )?;
        let h = self.cg_height_m;
        check(
            &|| Parameter::top("cg_height_m"),
            h,
            "m",
            (0.0..=10.0).contains(&h),
            "must be in [0, 10]",
        )?;
        self.road_load.validate("road_load")?;
        let dt = self.sub_step_max_s;
        check(
            &|| Parameter::top("sub_step_max_s"),
            dt,
            "s",
            (1e-7..=0.01).contains(&dt),
            "must be in [1e-7, 0.01]",
        )?;
        for (i, axle) in self.axles.iter().enumerate() {
            axle.validate(i)?;
        }
        if n >= 2 {
            let x_min = self
                .axles
                .iter()
                .map(|a| a.x_m)
                .fold(f64::INFINITY, f64::min);
            let x_max = self
                .axles
                .iter()
                .map(|a| a.x_m)
                .fold(f64::NEG_INFINITY, f64::max);
            if x_max - x_min < 0.1 {
                return Err(ModelError::invalid(
                    Parameter::every("axles", "x_m"),
                    x_max - x_min,
                    "m",
                    "axle spread (max x − min x) must be ≥ 0.1 so the pitch balance has a solution",
                ));
            }
            // The CG must lie within the wheelbase, or the vehicle tips over when parked.
            if x_min > 0.0 || x_max < 0.0 {
                let value = if x_min > 0.0 { x_min } else { x_max };
                return Err(ModelError::invalid(
                    Parameter::every("axles", "x_m"),
                    value,
                    "m",
                    "the CG (x = 0) must lie between the rearmost and the foremost axle",
                ));
            }
        }
        self.validate_bogies()
    }

    /// Bogies: 3+ axles, valid distinct indices, each axle in at most one bogie, the two axles
    /// neighbours by position, and the supports (bogie centres and free axles) still spread
    /// ≥ 0.1 m around the CG so the pitch balance has a solution.
    fn validate_bogies(&self) -> Result<(), ModelError> {
        let n = self.axles.len();
        let mut used = [false; MAX_AXLES];
        for (b, bogie) in self.bogies.iter().enumerate() {
            let name = || Parameter::at("bogies", b, "axles");
            if n < 3 {
                return Err(ModelError::invalid(
                    name(),
                    n as f64,
                    "axles",
                    "a tandem bogie needs a vehicle with 3 or more axles",
                ));
            }
            let [i, j] = bogie.axles;
            for k in [i, j] {
                if k >= n {
                    return Err(ModelError::invalid(
                        name(),
                        k as f64,
                        "index",
                        "names an axle that does not exist",
                    ));
                }
                if used[k] {
                    return Err(ModelError::invalid(
                        name(),
                        k as f64,
                        "index",
                        "this axle is already in another bogie (or named twice)",
                    ));
                }
                used[k] = true;
            }
            let (lo, hi) = {
                let (a, c) = (self.axles[i].x_m, self.axles[j].x_m);
                (a.min(c), a.max(c))
            };
            if self
                .axles
                .iter()
                .enumerate()
                .any(|(k, a)| k != i && k != j && a.x_m >= lo && a.x_m <= hi)
            {
                return Err(ModelError::invalid(
                    name(),
                    hi - lo,
                    "m",
                    "the two axles of a bogie must be neighbours: another axle lies between them",
                ));
            }
        }
        if self.bogies.is_empty() {
            return Ok(());
        }
        let supports = self.supports();
        let x_min = supports.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
        let x_max = supports
            .iter()
            .map(|s| s.0)
            .fold(f64::NEG_INFINITY, f64::max);
        if x_max - x_min < 0.1 || x_min > 0.0 || x_max < 0.0 {
            return Err(ModelError::invalid(
                Parameter::top("bogies"),
                x_max - x_min,
                "m",
                "with the bogies joined, the supports must spread ≥ 0.1 m and the CG (x = 0) \
                 must lie between the rearmost and the foremost",
            ));
        }
        Ok(())
    }

    /// The vertical supports of the body: `(x_m, stiffness_rel, first axle, second axle)`; a
    /// free axle is its own support (second = None), a bogie one support at the mid-point of
    /// its axles with their stiffnesses summed. Call on validated parameters.
    pub(crate) fn supports(&self) -> Vec<(f64, f64, usize, Option<usize>)> {
        let mut out = Vec::with_capacity(self.axles.len());
        for (i, a) in self.axles.iter().enumerate() {
            match self.bogies.iter().find(|b| b.axles.contains(&i)) {
                None => out.push((a.x_m, a.stiffness_rel, i, None)),
                Some(b) if b.axles[0].min(b.axles[1]) == i => {
                    let other = if b.axles[0] == i {
                        b.axles[1]
                    } else {
                        b.axles[0]
                    };
                    let o = &self.axles[other];
                    out.push((
                        0.5 * (a.x_m + o.x_m),
                        a.stiffness_rel + o.stiffness_rel,
                        i,
                        Some(other),
                    ));
                }
                Some(_) => {} // the bogie is listed at its lower index
            }
        }
        out
    }

    /// Effective translational mass, kg: m_eff = m + Σ(J_i + G_i²·J_unit_i)/r_i² — the body
    /// plus every rotating inertia (virtual driveline and the stands' power-unit rotors) seen at
    /// the road.
    pub fn effective_mass_kg(&self) -> f64 {
        self.mass_kg
            + self
                .axles
                .iter()
                .map(|a| a.effective_inertia_kgm2() / (a.wheel_radius_m * a.wheel_radius_m))
                .sum::<f64>()
    }

    /// Weight, N: m·g.
    pub fn weight_n(&self) -> f64 {
        self.mass_kg * GRAVITY_MPS2
    }
}
