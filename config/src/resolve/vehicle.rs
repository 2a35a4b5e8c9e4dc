//! `[vehicle]`: the body's mass, centre of gravity and road load; and the whole vehicle — body,
//! axles and bogies — checked by the model's own rules.

use crate::defaults;
use crate::raw::{RawRoadLoad, RawRoadLoadEpa, RawRoadLoadWltp, RawVehicle};
use crate::resolve::check::Check;
use crate::resolve::plausible;
use hilrig_model::{
    AxleParams, ModelError, Parameter, ParameterItem, RoadLoad, TandemBogie, VehicleParams,
};

/// `[vehicle]`, resolved: what the vehicle has besides its axles.
pub(crate) struct Body {
    pub(crate) mass_kg: f64,
    pub(crate) cg_height_m: f64,
    pub(crate) road_load: RoadLoad,
}

/// `[vehicle]`.
pub(crate) fn resolve_body(c: &mut Check, v: &RawVehicle) -> Body {
    let mass_kg = c.required_within("vehicle.mass_kg", v.mass_kg, &plausible::VEHICLE_MASS_KG);
    let cg_height_m = c.within(
        "vehicle.cg_height_m",
        v.cg_height_m,
        defaults::CG_HEIGHT_M,
        &plausible::CG_HEIGHT_M,
    );
    check_road_load_forms(c, v);
    let epa = v.road_load_epa.map(|rl| from_epa(c, rl));
    let wltp = v.road_load_wltp.map(|rl| from_wltp(c, rl));
    let road_load = match (v.road_load, epa.or(wltp)) {
        (None, Some(converted)) => converted,
        (Some(rl), _) => coastdown(c, rl),
        (None, None) => physical(c, v),
    };
    Body {
        mass_kg,
        cg_height_m,
        road_load,
    }
}

/// Coastdown forms: at most one of road_load (SI), road_load_epa, road_load_wltp, and none
/// with the physical keys.
fn check_road_load_forms(c: &mut Check, v: &RawVehicle) {
    let forms: Vec<&str> = [
        ("road_load", v.road_load.is_some()),
        ("road_load_epa", v.road_load_epa.is_some()),
        ("road_load_wltp", v.road_load_wltp.is_some()),
    ]
    .into_iter()
    .filter_map(|(k, given)| given.then_some(k))
    .collect();
    for extra in forms.iter().skip(1) {
        c.fail(
            &format!("vehicle.{extra}"),
            format!(
                "give the coastdown coefficients once: {} are all given; keep one of \
                 road_load (SI), road_load_epa (lbf, mph) or road_load_wltp (N, km/h)",
                forms.join(", ")
            ),
        );
    }
    if let Some(form) = forms.first()
        && (v.cd_a_m2.is_some()
            || v.rolling_coeff.is_some()
            || v.air_density_kgpm3.is_some()
            || v.wind_mps.is_some())
    {
        c.fail(
            &format!("vehicle.{form}"),
            format!(
                "coastdown coefficients replace the aero and rolling terms: remove cd_a_m2, \
                 air_density_kgpm3, rolling_coeff and wind_mps, or remove {form}"
            ),
        );
    }
}

/// A coastdown coefficient under `vehicle.TABLE`: ≥ 0.
fn coefficient(c: &mut Check, table: &str, key: &str, value: f64, unit: &str, rule: &str) -> f64 {
    c.required(&format!("vehicle.{table}.{key}"), value, unit, rule, |x| {
        x >= 0.0
    })
}

/// `[vehicle.road_load_epa]`: A (lbf), B (lbf/mph), C (lbf/mph²).
fn from_epa(c: &mut Check, rl: RawRoadLoadEpa) -> RoadLoad {
    let mut coef = |key: &str, value: f64, unit: &str| {
        coefficient(c, "road_load_epa", key, value, unit, "≥ 0")
    };
    RoadLoad::from_epa(
        coef("a_lbf", rl.a_lbf, "lbf"),
        coef("b_lbf_per_mph", rl.b_lbf_per_mph, "lbf/mph"),
        coef("c_lbf_per_mph2", rl.c_lbf_per_mph2, "lbf/mph²"),
    )
}

/// `[vehicle.road_load_wltp]`: f0 (N), f1 (N/(km/h)), f2 (N/(km/h)²).
fn from_wltp(c: &mut Check, rl: RawRoadLoadWltp) -> RoadLoad {
    let mut coef = |key: &str, value: f64, unit: &str| {
        coefficient(c, "road_load_wltp", key, value, unit, "≥ 0")
    };
    RoadLoad::from_wltp(
        coef("f0_n", rl.f0_n, "N"),
        coef("f1_n_per_kmh", rl.f1_n_per_kmh, "N/(km/h)"),
        coef("f2_n_per_kmh2", rl.f2_n_per_kmh2, "N/(km/h)²"),
    )
}

/// `[vehicle.road_load]`: A (N), B (N/(m/s)), C (N/(m/s)²).
fn coastdown(c: &mut Check, rl: RawRoadLoad) -> RoadLoad {
    let a_n = coefficient(c, "road_load", "a_n", rl.a_n, "N", "≥ 0 N");
    let b_n_per_mps = coefficient(
        c,
        "road_load",
        "b_n_per_mps",
        rl.b_n_per_mps,
        "N/(m/s)",
        "≥ 0",
    );
    let c_n_per_mps2 = coefficient(
        c,
        "road_load",
        "c_n_per_mps2",
        rl.c_n_per_mps2,
        "N/(m/s)²",
        "≥ 0",
    );
    RoadLoad::Coastdown {
        a_n,
        b_n_per_mps,
        c_n_per_mps2,
    }
}

/// The physical road load: aerodynamic drag, rolling resistance and wind.
fn physical(c: &mut Check, v: &RawVehicle) -> RoadLoad {
    RoadLoad::Physical {
        cd_a_m2: c.within(
            "vehicle.cd_a_m2",
            v.cd_a_m2,
            defaults::CD_A_M2,
            &plausible::CD_A_M2,
        ),
        air_density_kgpm3: c.num(
            "vehicle.air_density_kgpm3",
            v.air_density_kgpm3,
            defaults::AIR_DENSITY_KGPM3,
            "kg/m³",
            "between 0 and 2 kg/m³",
            |x| (0.0..=2.0).contains(&x),
        ),
        rolling_coeff: c.num(
            "vehicle.rolling_coeff",
            v.rolling_coeff,
            defaults::ROLLING_COEFF,
            "",
            "between 0 and 0.1",
            |x| (0.0..=0.1).contains(&x),
        ),
        wind_mps: c.num(
            "vehicle.wind_mps",
            v.wind_mps,
            defaults::WIND_MPS,
            "m/s",
            "between -50 and 50 m/s",
            |x| x.abs() <= 50.0,
        ),
    }
}

/// The vehicle from its body, axles and bogies; checked by the model when the file had no
/// problem so far (the model stops at its first, which may follow from an earlier one).
pub(crate) fn vehicle(
    c: &mut Check,
    body: &Body,
    axles: Vec<AxleParams>,
    bogies: Vec<TandemBogie>,
) -> VehicleParams {
    let vehicle = VehicleParams {
        mass_kg: body.mass_kg,
        cg_height_m: body.cg_height_m,
        road_load: body.road_load.clone(),
        axles,
        sub_step_max_s: defaults::SUB_STEP_MAX_S,
        bogies,
    };
    if c.clean()
        && let Err(e) = vehicle.validate()
    {
        c.fail(&model_key(&e), e.to_string());
    }
    vehicle
}

/// The key a model error about the vehicle is reported at: a bogie's at its `[[bogie]]` table
/// (the model's `bogies[i].axles` is `bogie[i].axles`, the bogies together `bogie`); the rest,
/// which the file's own checks let through, at `vehicle`.
fn model_key(e: &ModelError) -> String {
    let ModelError::InvalidParameter { parameter, .. } = e else {
        return "vehicle".to_string();
    };
    match parameter {
        Parameter {
            item: Some(("bogies", ParameterItem::At(i))),
            field,
        } if field.is_empty() => format!("bogie[{i}]"),
        Parameter {
            item: Some(("bogies", ParameterItem::At(i))),
            field,
        } => format!("bogie[{i}].{field}"),
        Parameter { item: None, field } if field == "bogies" => "bogie".to_string(),
        _ => "vehicle".to_string(),
    }
}
