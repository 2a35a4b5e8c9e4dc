//! The results a step's kind computes itself, by name, written into the step's result table
//! when it ends (after its measures): what a `drive` step's trace compliance found, what a
//! `coastdown` step's fit gives beside the configured road load.

use crate::compliance::TraceCompliance;
use crate::fit::{RoadLoad, RoadLoadFit};
use crate::program::{CoastdownSpec, EfficiencyMapSpec};
use crate::response::StepResponse;

/// A `dyno_step`'s results: the slowest stand's first, then each stand's as `UNIT.NAME`.
pub const DYNO_STEP_RESULTS: &[&str] = &["rise_time_s", "settling_time_s", "overshoot_pct"];

/// The names of a `dyno_step`'s results for stands `units`.
pub(crate) fn dyno_step_names(units: &[(usize, usize, String)]) -> Vec<String> {
    let mut names: Vec<String> = DYNO_STEP_RESULTS.iter().map(|n| n.to_string()).collect();
    for (_, _, id) in units {
        names.extend(DYNO_STEP_RESULTS.iter().map(|n| format!("{id}.{n}")));
    }
    names
}

/// Writes a dyno step's results into `out` ([`dyno_step_names`] order): the worst of the
/// stands (a stand that never settled makes it NaN, which fails a check), then each stand's.
pub(crate) fn dyno_step(responses: &[StepResponse], out: &mut [f64]) {
    let per = |r: &StepResponse| [r.rise_time_s(), r.settling_time_s(), r.overshoot_pct()];
    let mut worst = [f64::NEG_INFINITY; 3];
    for r in responses {
        for (w, v) in worst.iter_mut().zip(per(r)) {
            *w = if v.is_nan() || w.is_nan() {
                f64::NAN
            } else {
                w.max(v)
            };
        }
    }
    let values = worst.into_iter().chain(responses.iter().flat_map(per));
    for (o, v) in out.iter_mut().zip(values) {
        *o = v;
    }
}

/// A `drive` step's results, in this order.
pub const DRIVE_RESULTS: &[&str] = &[
    "excursions",
    "violations",
    "time_outside_s",
    "longest_excursion_s",
    "compliant",
];

/// A `coastdown` step's results, in this order: the fit (SI and EPA units), its residual, the
/// configured road load beside it as `target_…` (A with the stands' driveline drag, which a
/// coastdown measures; `target_driveline_drag_n` says how much), and each coefficient's error
/// in percent.
/// `from_kmh` is the speed the coasts were measured from: the step's, or just below the
/// vehicle's top speed when it cannot reach it.
/// `b_error_pct` is B's error as a force at the coast's middle speed, in percent of the
/// configured road load there: a configured B is often 0, so its own percentage has no
/// meaning.
pub const COASTDOWN_RESULTS: &[&str] = &[
    "a_n",
    "b_n_per_mps",
    "c_n_per_mps2",
    "a_lbf",
    "b_lbf_per_mph",
    "c_lbf_per_mph2",
    "residual_n",
    "samples",
    "from_kmh",
    "target_a_n",
    "target_b_n_per_mps",
    "target_c_n_per_mps2",
    "target_a_lbf",
    "target_b_lbf_per_mph",
    "target_c_lbf_per_mph2",
    "target_driveline_drag_n",
    "a_error_pct",
    "b_error_pct",
    "c_error_pct",
];

/// Writes a drive's results into `out` (in [`DRIVE_RESULTS`] order).
pub(crate) fn drive(c: &TraceCompliance, out: &mut [f64]) {
    let values = [
        c.excursion_count() as f64,
        c.violation_count() as f64,
        c.time_outside_s(),
        c.longest_excursion_s(),
        if c.passed() { 1.0 } else { 0.0 },
    ];
    for (o, v) in out.iter_mut().zip(values) {
        *o = v;
    }
}

/// Writes a coastdown's results into `out` (in [`COASTDOWN_RESULTS`] order): the mean of the
/// two directions' fits (SAE J2263 averages a pair; the grade's force, equal and opposite,
/// cancels in A). NaN where a direction gave no fit.
pub(crate) fn coastdown(
    spec: &CoastdownSpec,
    fits: &[RoadLoadFit; 2],
    from_mps: [f64; 2],
    out: &mut [f64],
) {
    let from_mps = from_mps[0].min(from_mps[1]);
    let samples = (fits[0].samples() + fits[1].samples()) as f64;
    let fit = match (fits[0].solve(), fits[1].solve()) {
        (Some(up), Some(down)) => up.mean(&down),
        _ => RoadLoad {
            a_n: f64::NAN,
            b_n_per_mps: f64::NAN,
            c_n_per_mps2: f64::NAN,
            residual_rms_n: f64::NAN,
        },
    };
    let t = &spec.target;
    let mid_mps = 0.5 * (from_mps + spec.to_mps);
    let pct = |x: f64, of: f64| 100.0 * x / of.abs();
    let values = [
        fit.a_n,
        fit.b_n_per_mps,
        fit.c_n_per_mps2,
        fit.a_lbf(),
        fit.b_lbf_per_mph(),
        fit.c_lbf_per_mph2(),
        fit.residual_rms_n,
        samples,
        from_mps * 3.6,
        t.a_n,
        t.b_n_per_mps,
        t.c_n_per_mps2,
        t.a_lbf(),
        t.b_lbf_per_mph(),
        t.c_lbf_per_mph2(),
        spec.driveline_drag_n,
        pct(fit.a_n - t.a_n, t.a_n),
        pct(
            (fit.b_n_per_mps - t.b_n_per_mps) * mid_mps,
            t.force_n(mid_mps),
        ),
        pct(fit.c_n_per_mps2 - t.c_n_per_mps2, t.c_n_per_mps2),
    ];
    for (o, v) in out.iter_mut().zip(values) {
        *o = v;
    }
}

/// The name of an efficiency map's cell result: `UNIT.eta_SPEEDrpm_TORQUEnm`.
pub fn map_cell_name(unit: &str, speed_rpm: f64, torque_nm: f64) -> String {
    format!("{unit}.eta_{speed_rpm}rpm_{torque_nm}nm")
}

/// An `efficiency_map`'s results: `max_error_pct` and `points` over every unit, then per unit
/// every cell's efficiency (NaN beyond the unit's envelope), `UNIT.max_error_pct` (the largest
/// distance from the configured efficiency over the cells run, % of it) and `UNIT.points`
/// (cells run).
pub(crate) fn efficiency_map_names(spec: &EfficiencyMapSpec) -> Vec<String> {
    let mut names = vec!["max_error_pct".to_string(), "points".to_string()];
    for s in &spec.sweeps {
        for rpm in &s.speeds_rpm {
            names.extend(s.torques_nm.iter().map(|t| map_cell_name(&s.id, *rpm, *t)));
        }
        names.push(format!("{}.max_error_pct", s.id));
        names.push(format!("{}.points", s.id));
    }
    names
}

/// Writes an efficiency map's results ([`efficiency_map_names`] order) from each point's
/// sums `[Σ T·ω, Σ P_dc]`.
pub(crate) fn efficiency_map(spec: &EfficiencyMapSpec, sums: &[[f64; 2]], out: &mut [f64]) {
    out.iter_mut().for_each(|o| *o = f64::NAN);
    let mut base = 2;
    let (mut all_worst, mut all_run) = (0.0_f64, 0.0);
    for (k, s) in spec.sweeps.iter().enumerate() {
        let cells = s.speeds_rpm.len() * s.torques_nm.len();
        let (mut worst_pct, mut run) = (0.0_f64, 0u32);
        for (p, sum) in spec.points.iter().zip(sums).filter(|(p, _)| p.sweep == k) {
            let eta = sum[0] / sum[1];
            let index = base + p.cell.0 * s.torques_nm.len() + p.cell.1;
            if let Some(o) = out.get_mut(index) {
                *o = eta;
            }
            let error_pct = 100.0 * (eta - p.configured).abs() / p.configured;
            worst_pct = if error_pct.is_nan() {
                f64::NAN
            } else {
                worst_pct.max(error_pct)
            };
            run += 1;
        }
        if let Some(o) = out.get_mut(base + cells) {
            *o = worst_pct;
        }
        if let Some(o) = out.get_mut(base + cells + 1) {
            *o = f64::from(run);
        }
        all_worst = if worst_pct.is_nan() {
            f64::NAN
        } else {
            all_worst.max(worst_pct)
        };
        all_run += f64::from(run);
        base += cells + 2;
    }
    if let [worst, run, ..] = out {
        (*worst, *run) = (all_worst, all_run);
    }
}
