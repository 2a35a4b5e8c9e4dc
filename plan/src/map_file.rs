//! An `efficiency_map` step's measured maps written as a rig's `[[unit]] efficiency_map`, so a
//! measured map can be put back into a rig unchanged: every number in Rust's shortest form that
//! reads back to the same `f64`.

use crate::derived::map_cell_name;
use crate::program::{Step, UnitSweep};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The map file of `step` (an `efficiency_map` step, `index` in plan `plan_name` on rig
/// `rig_name`) from its results by name: one `[[unit]]` table per unit with its `id` and its
/// `efficiency_map`. A cell beyond the unit's envelope (not measured) holds the nearest
/// measured cell of its row (or of the nearest row), and the file's comments name it. `None`
/// for another kind of step, or a unit with no cell measured.
pub fn map_file(
    plan_name: &str,
    rig_name: &str,
    index: usize,
    step: &Step,
    results: &BTreeMap<String, Option<f64>>,
) -> Option<String> {
    let spec = step.map.as_ref()?;
    let mut text = format!(
        "# Efficiency maps measured by `hilrig test`: plan '{plan_name}', step {} '{}', rig \
         '{rig_name}'.\n# η = Σ T_unit·ω / Σ P_dc over {} s at each point, after {} s to \
         settle.\n# Put a unit's efficiency_map line into its [[unit]] table.\n",
        index + 1,
        step.name,
        spec.measure_s,
        spec.settle_s
    );
    for sweep in &spec.sweeps {
        let cells = measured(sweep, results);
        let (rows, filled) = filled_rows(sweep, &cells)?;
        let _ = writeln!(text, "\n[[unit]]\nid = \"{}\"", sweep.id);
        if !filled.is_empty() {
            let _ = writeln!(
                text,
                "# not measured (beyond the envelope), the nearest measured cell's value: {}",
                filled.join(", ")
            );
        }
        let _ = writeln!(
            text,
            "efficiency_map = {{ speeds_rpm = {}, torques_nm = {}, efficiency = [{}] }}",
            list(&sweep.speeds_rpm),
            list(&sweep.torques_nm),
            rows.iter().map(|r| list(r)).collect::<Vec<_>>().join(", ")
        );
    }
    Some(text)
}

/// Each cell's measured efficiency (row-major), `None` where not measured.
fn measured(sweep: &UnitSweep, results: &BTreeMap<String, Option<f64>>) -> Vec<Vec<Option<f64>>> {
    sweep
        .speeds_rpm
        .iter()
        .map(|rpm| {
            sweep
                .torques_nm
                .iter()
                .map(|t| {
                    let v = results.get(&map_cell_name(&sweep.id, *rpm, *t))?;
                    v.filter(|x| x.is_finite() && *x > 0.0 && *x <= 1.0)
                })
                .collect()
        })
        .collect()
}

/// The full grid, unmeasured cells from their nearest measured one; and which were filled.
fn filled_rows(
    sweep: &UnitSweep,
    cells: &[Vec<Option<f64>>],
) -> Option<(Vec<Vec<f64>>, Vec<String>)> {
    let mut filled = Vec::new();
    let mut rows = Vec::with_capacity(cells.len());
    for (i, row) in cells.iter().enumerate() {
        let mut out = Vec::with_capacity(row.len());
        for (j, cell) in row.iter().enumerate() {
            match cell {
                Some(v) => out.push(*v),
                None => {
                    out.push(nearest(cells, i, j)?);
                    filled.push(format!(
                        "{} rpm × {} N·m",
                        sweep.speeds_rpm[i], sweep.torques_nm[j]
                    ));
                }
            }
        }
        rows.push(out);
    }
    Some((rows, filled))
}

/// The measured cell nearest to (i, j): the same row first, then the nearest rows.
fn nearest(cells: &[Vec<Option<f64>>], i: usize, j: usize) -> Option<f64> {
    let mut best: Option<((usize, usize), f64)> = None;
    for (a, row) in cells.iter().enumerate() {
        for (b, cell) in row.iter().enumerate() {
            if let Some(v) = cell {
                let d = (a.abs_diff(i), b.abs_diff(j));
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, *v));
                }
            }
        }
    }
    best.map(|(_, v)| v)
}

/// `[a, b, c]` with every number as `{:?}` prints it (the shortest form that reads back the
/// same, always with a decimal point).
fn list(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|v| format!("{v:?}")).collect();
    format!("[{}]", items.join(", "))
}
