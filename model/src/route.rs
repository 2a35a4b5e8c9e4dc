//! The route: grade as a function of distance and zones of changed road friction.
//!
//! Why a route and not just a per-step [`Road`]: a test-bed engineer describes a test track
//! ("flat for 200 m, then 18 % for 100 m, an ice patch from 350 to 380 m") by *distance*, not by
//! time; how fast the vehicle gets there is the result of the test. A [`Route`] is built once
//! (allocating), then queried every sub-step without allocation: O(log n) binary search in the
//! grade table and in the (sorted, non-overlapping) friction zones.
//!
//! ## Coordinates
//! Route distance is measured along the road, forward positive, in metres. The vehicle's CG is
//! at route distance [`crate::VehicleState::distance_m`] (0 at the start), so axle i is at
//! `distance_m + x_m[i]`: the front axle enters a zone first, the rear axle `x_front − x_rear`
//! metres later. The body's grade is taken at the CG.
//!
//! ## Grade: which source wins
//! With a grade profile, the profile's grade *replaces* the cycle's grade column
//! ([`Route::road_at`] ignores `cycle_grade`); without one, the cycle's grade is used. A config
//! that gives both a profile and a cycle with a non-zero grade column is refused (hilrig-config),
//! so there is never a silent choice.
//!
//! ## Friction zones
//! A zone `[from_m, to_m)` multiplies the μ of every tyre that is inside it, either by a fixed
//! [`ZoneFriction::Scale`] or by [`ZoneFriction::Surface`], which stands for "this surface":
//! the scale for a tyre with peak μ `μ_axle` is `μ_surface/μ_axle` (the axle's own curve shape,
//! scaled so its peak is the surface's). Scales are capped at [`MAX_FRICTION_SCALE`] (the
//! vehicle's automatic sub-step is sized for it). Outside every zone the scale is 1. The change
//! at a zone edge is a step, as on a real ice patch; the tyre's relaxation smooths the force.

use crate::cycle::{clean_field, split_unit};
use crate::error::check;
use crate::{CycleError, ModelError, Parameter, Road, TyreCurve};

/// Largest friction scale a zone may give, dimensionless. [`crate::Vehicle::new`] sizes its
/// sub-step for a tyre mode stiffened by up to this factor.
pub const MAX_FRICTION_SCALE: f64 = 2.0;

/// How a zone changes the friction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ZoneFriction {
    /// Multiply every tyre's μ by this factor (0..=[`MAX_FRICTION_SCALE`]; 0.1 ≈ ice on a dry
    /// tyre curve).
    Scale(f64),
    /// A surface with this peak adhesion coefficient μ (dimensionless, > 0): each tyre's μ is
    /// scaled by `mu_peak / (its own peak μ)`.
    Surface {
        /// peak μ of the surface, e.g. that of the `ice` preset (0.05)
        mu_peak: f64,
    },
}

impl ZoneFriction {
    /// The surface of a tyre preset ([`TyreCurve::PRESET_NAMES`]), `None` for an unknown name:
    /// `surface("ice")` is a zone where every tyre has the ice curve's peak μ.
    pub fn surface(preset: &str) -> Option<ZoneFriction> {
        TyreCurve::preset(preset).map(|c| ZoneFriction::Surface {
            mu_peak: c.peak().1,
        })
    }

    /// The μ scale for a tyre whose own peak μ is `tyre_peak_mu`, capped at
    /// [`MAX_FRICTION_SCALE`].
    pub fn scale_for(&self, tyre_peak_mu: f64) -> f64 {
        match *self {
            ZoneFriction::Scale(s) => s,
            ZoneFriction::Surface { mu_peak } => {
                if tyre_peak_mu > 0.0 {
                    (mu_peak / tyre_peak_mu).min(MAX_FRICTION_SCALE)
                } else {
                    1.0
                }
            }
        }
    }
}

/// A stretch of road `[from_m, to_m)` (route distance, m) with changed friction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionZone {
    /// start of the zone, route distance, m (inclusive)
    pub from_m: f64,
    /// end of the zone, route distance, m (exclusive, > `from_m`)
    pub to_m: f64,
    /// what the zone does to the tyres' μ
    pub friction: ZoneFriction,
}

/// Grade profile and friction zones along the route. Build once with [`Route::new`]; queries
/// never allocate. Equality compares the tables.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Route {
    /// grade-profile distances, m, strictly increasing (empty: no profile)
    distance_m: Vec<f64>,
    /// grade at each distance, rise/run
    grade: Vec<f64>,
    /// zones sorted by `from_m`, non-overlapping
    zones: Vec<FrictionZone>,
}

impl Route {
    /// A route with no grade profile (the cycle's grade is used) and no friction zone.
    pub fn flat() -> Route {
        Route::default()
    }

    /// A route from a grade profile `(distance_m, grade)` (may be empty; distances finite and
    /// strictly increasing; |grade| ≤ 1, i.e. 45°) and friction zones (any order; finite,
    /// `from_m < to_m`, not overlapping — touching is fine; scale in 0..=2, surface μ in
    /// (0, 3]). Errors name `grade_profile[i]` or `friction[i]` (in the order given).
    pub fn new(
        grade_profile: Vec<(f64, f64)>,
        zones: Vec<FrictionZone>,
    ) -> Result<Route, ModelError> {
        for (i, &(x, g)) in grade_profile.iter().enumerate() {
            check(
                &|| Parameter::at("grade_profile", i, "distance_m"),
                x,
                "m",
                true,
                "",
            )?;
            if i > 0 && x <= grade_profile[i - 1].0 {
                return Err(ModelError::invalid(
                    Parameter::at("grade_profile", i, "distance_m"),
                    x,
                    "m",
                    "distances must be strictly increasing",
                ));
            }
            check(
                &|| Parameter::at("grade_profile", i, "grade"),
                g,
                "-",
                g.abs() <= 1.0,
                "must be within ±1 (rise/run; 1 = 45°)",
            )?;
        }
        for (i, z) in zones.iter().enumerate() {
            check(
                &|| Parameter::at("friction", i, "from_m"),
                z.from_m,
                "m",
                true,
                "",
            )?;
            check(
                &|| Parameter::at("friction", i, "to_m"),
                z.to_m,
                "m",
                z.to_m > z.from_m,
                "must be greater than from_m",
            )?;
            match z.friction {
                ZoneFriction::Scale(s) => check(
                    &|| Parameter::at("friction", i, "scale"),
                    s,
                    "-",
                    (0.0..=MAX_FRICTION_SCALE).contains(&s),
                    "must be in [0, 2]",
                )?,
                ZoneFriction::Surface { mu_peak } => check(
                    &|| Parameter::at("friction", i, "surface"),
                    mu_peak,
                    "-",
                    mu_peak > 0.0 && mu_peak <= 3.0,
                    "peak μ must be in (0, 3]",
                )?,
            }
        }
        // Sort by start (stable: equal starts keep the given order), then reject overlaps.
        let mut order: Vec<usize> = (0..zones.len()).collect();
        order.sort_by(|&a, &b| zones[a].from_m.total_cmp(&zones[b].from_m));
        for w in order.windows(2) {
            let (a, b) = (&zones[w[0]], &zones[w[1]]);
            if b.from_m < a.to_m {
                return Err(ModelError::invalid(
                    Parameter::at("friction", w[1], "from_m"),
                    b.from_m,
                    "m",
                    "zones must not overlap (this one starts inside another)",
                ));
            }
        }
        Ok(Route {
            distance_m: grade_profile.iter().map(|p| p.0).collect(),
            grade: grade_profile.iter().map(|p| p.1).collect(),
            zones: order.iter().map(|&i| zones[i]).collect(),
        })
    }

    /// Whether a grade profile was given (then it replaces the cycle's grade).
    pub fn has_grade_profile(&self) -> bool {
        !self.distance_m.is_empty()
    }

    /// The grade profile as `(distance_m, grade)` points.
    pub fn grade_profile(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.distance_m
            .iter()
            .copied()
            .zip(self.grade.iter().copied())
    }

    /// The friction zones, sorted by `from_m`.
    pub fn zones(&self) -> &[FrictionZone] {
        &self.zones
    }

    /// Grade (rise/run) of the profile at route distance `distance_m` (m): linear between
    /// points, the first/last point's grade before/after the table. `None` without a profile
    /// or for a NaN distance. O(log n), no allocation.
    pub fn grade_at(&self, distance_m: f64) -> Option<f64> {
        let n = self.distance_m.len();
        if n == 0 || distance_m.is_nan() {
            return None;
        }
        // k = number of points at or before the distance: the segment is [k−1, k].
        let k = self.distance_m.partition_point(|&x| x <= distance_m);
        if k == 0 {
            return Some(self.grade[0]);
        }
        if k == n {
            return Some(self.grade[n - 1]);
        }
        let (x0, x1) = (self.distance_m[k - 1], self.distance_m[k]);
        let (g0, g1) = (self.grade[k - 1], self.grade[k]);
        Some(g0 + (g1 - g0) * (distance_m - x0) / (x1 - x0))
    }

    /// The friction scale at route position `position_m` (m) for a tyre of peak μ
    /// `tyre_peak_mu`: the zone's (see [`ZoneFriction::scale_for`]), 1 outside every zone (and
    /// for a NaN position). O(log zones), no allocation.
    pub fn friction_scale_at(&self, position_m: f64, tyre_peak_mu: f64) -> f64 {
        // k = zones starting at or before the position; only zone k−1 can contain it.
        let k = self.zones.partition_point(|z| z.from_m <= position_m);
        match k.checked_sub(1).map(|i| &self.zones[i]) {
            Some(z) if position_m < z.to_m => z.friction.scale_for(tyre_peak_mu),
            _ => 1.0,
        }
    }

    /// The road at route distance `distance_m` (m) for one point of contact: the profile's grade
    /// if there is a profile, else `cycle_grade` (rise/run); the friction scale there for a tyre
    /// of peak μ `tyre_peak_mu` (use [`TyreCurve::peak`]; irrelevant for pure-scale zones).
    /// [`crate::Vehicle::step_on_route`] does this per axle, at each axle's own position.
    pub fn road_at(&self, distance_m: f64, cycle_grade: f64, tyre_peak_mu: f64) -> Road {
        Road {
            grade: self.grade_at(distance_m).unwrap_or(cycle_grade),
            friction_scale: self.friction_scale_at(distance_m, tyre_peak_mu),
        }
    }
}

/// Parses a grade profile CSV into `(distance_m, grade)` points for [`Route::new`]. A header
/// row is required (BOM, CRLF, `#` comments, `,`/`;`/tab as for [`crate::Cycle::from_csv_str`]).
/// Columns, case-insensitive, unit in brackets allowed:
/// * distance: `distance_m`, `distance`, `x_m`, `x`, `s_m`, `s` — in m, or km with `[km]`;
/// * grade: `grade`, `slope` (rise/run, or percent with `[%]`), `grade_pct`, `grade_percent`.
///
/// Errors name the line (1-based); the points themselves are checked by [`Route::new`].
pub fn grade_profile_from_csv_str(text: &str) -> Result<Vec<(f64, f64)>, CycleError> {
    let mut lines = crate::table_text::table_lines(text);
    let (header_line, header) = lines.next().ok_or(CycleError::Empty)?;
    let delimiter = [',', ';', '\t']
        .into_iter()
        .find(|d| header.contains(*d))
        .unwrap_or(',');
    let mut distance = None;
    let mut grade = None;
    for (idx, raw) in header.split(delimiter).enumerate() {
        let (name, unit) = split_unit(&clean_field(raw).to_lowercase());
        let name = name.replace([' ', '-'], "_");
        let unit = unit.replace(' ', "");
        match name.as_str() {
            "distance_m" | "distance" | "x_m" | "x" | "s_m" | "s" if distance.is_none() => {
                distance = Some((idx, if unit == "km" { 1000.0 } else { 1.0 }))
            }
            "grade" | "slope" if grade.is_none() => {
                grade = Some((idx, if unit == "%" { 0.01 } else { 1.0 }))
            }
            "grade_pct" | "grade_percent" if grade.is_none() => grade = Some((idx, 0.01)),
            _ => {}
        }
    }
    let missing = |column: &'static str, hint: &'static str| CycleError::MissingColumn {
        line: header_line,
        column,
        header: header.to_string(),
        hint,
    };
    let distance = distance.ok_or_else(|| missing("distance", "name it distance_m"))?;
    let grade = grade.ok_or_else(|| missing("grade", "name it grade (rise/run) or grade_pct"))?;
    let mut points = Vec::new();
    for (line, text) in lines {
        let fields: Vec<&str> = text.split(delimiter).map(clean_field).collect();
        let get = |(idx, scale): (usize, f64), name: &str| -> Result<f64, CycleError> {
            let field = fields.get(idx).ok_or_else(|| CycleError::Line {
                line,
                reason: format!(
                    "has {} fields, the {name} column is field {}",
                    fields.len(),
                    idx + 1
                ),
            })?;
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v * scale),
                _ => Err(CycleError::Line {
                    line,
                    reason: format!("{name} {field:?} is not a finite number"),
                }),
            }
        };
        points.push((get(distance, "distance")?, get(grade, "grade")?));
    }
    if points.is_empty() {
        return Err(CycleError::TooFewPoints { count: 0 });
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zones_are_found_by_binary_search() {
        let r = Route::new(
            vec![],
            vec![
                FrictionZone {
                    from_m: 50.0,
                    to_m: 60.0,
                    friction: ZoneFriction::Scale(0.5),
                },
                FrictionZone {
                    from_m: 10.0,
                    to_m: 20.0,
                    friction: ZoneFriction::Scale(0.1),
                },
                FrictionZone {
                    from_m: 20.0,
                    to_m: 30.0,
                    friction: ZoneFriction::Surface { mu_peak: 0.4 },
                },
            ],
        )
        .unwrap();
        for (x, s) in [
            (-5.0, 1.0),
            (9.999, 1.0),
            (10.0, 0.1),
            (19.9, 0.1),
            (20.0, 0.5), // 0.4 / 0.8
            (29.9, 0.5),
            (30.0, 1.0),
            (55.0, 0.5),
            (60.0, 1.0),
            (1e9, 1.0),
            (f64::NAN, 1.0),
        ] {
            assert_eq!(r.friction_scale_at(x, 0.8), s, "at {x}");
        }
        assert!(!r.has_grade_profile());
        assert_eq!(r.road_at(15.0, 0.07, 0.8).grade, 0.07);
    }

    #[test]
    fn overlapping_or_bad_zones_are_rejected_by_index() {
        let z = |a, b, s| FrictionZone {
            from_m: a,
            to_m: b,
            friction: ZoneFriction::Scale(s),
        };
        let e = Route::new(vec![], vec![z(0.0, 10.0, 0.5), z(5.0, 20.0, 0.5)]).unwrap_err();
        assert!(e.to_string().contains("friction[1].from_m"), "{e}");
        let e = Route::new(vec![], vec![z(10.0, 10.0, 0.5)]).unwrap_err();
        assert!(e.to_string().contains("friction[0].to_m"), "{e}");
        let e = Route::new(vec![], vec![z(0.0, 10.0, 3.0)]).unwrap_err();
        assert!(e.to_string().contains("friction[0].scale"), "{e}");
        let e = Route::new(vec![(0.0, 0.0), (0.0, 0.1)], vec![]).unwrap_err();
        assert!(e.to_string().contains("grade_profile[1].distance_m"), "{e}");
        let e = Route::new(vec![(0.0, 2.0)], vec![]).unwrap_err();
        assert!(e.to_string().contains("grade_profile[0].grade"), "{e}");
    }

    #[test]
    fn grade_csv_in_percent_and_km() {
        let pts = grade_profile_from_csv_str("distance [km],grade [%]\n0,0\n0.5,18\n").unwrap();
        assert_eq!(pts, vec![(0.0, 0.0), (500.0, 0.18)]);
        let e = grade_profile_from_csv_str("distance_m,grade\n0,0\n10,x\n").unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        assert!(grade_profile_from_csv_str("d,grade\n").is_err());
    }

    #[test]
    fn surface_preset_scales_to_its_peak() {
        let ice = ZoneFriction::surface("ice").unwrap();
        let dry = TyreCurve::preset("dry_asphalt").unwrap().peak().1;
        assert!((ice.scale_for(dry) * dry - 0.05).abs() < 1e-3);
        assert_eq!(ZoneFriction::surface("gravel"), None);
        // A grippy surface under a slippery tyre is capped.
        let dry_surface = ZoneFriction::surface("dry_asphalt").unwrap();
        assert_eq!(dry_surface.scale_for(0.05), MAX_FRICTION_SCALE);
    }
}
