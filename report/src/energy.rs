//! The DC circuit of a rig with `[energy]` equipment, from its `/plant/energy` topic: the energy
//! balance the report's "Energy: DC circuit" section tabulates and the plots it draws.
//!
//! Why: on such a rig every unit draws from (and regenerates into) a virtual DC link fed by a
//! diesel genset, with an optional storage and a brake resistor, and the plant's power-flow
//! controller limits the units when the source cannot follow. Whether the link voltage stayed
//! within its limits, how much fuel the cycle took and whether the energy books close are the
//! first questions after such a run; the recording answers them without the plant's summary.
//!
//! The plant publishes the run's books with every tick (cumulative energies), so the **last
//! sample** is the balance of everything recorded up to it — also when the logger lost samples
//! in between, or the file is truncated (then the balance is the one of the last tick read).
//! The balance residual is the model's (`hilrig_model::energy::EnergyLedger::residual_j`):
//!
//! `residual = fuel + recuperated + unserved − (delivered + stored + dissipated)`
//!
//! 0 to round-off when the plant's integration is consistent; it is also given relative to the
//! energy delivered to the units, in %.
//!
//! Signs, as recorded: unit power positive drawn from the link (motoring), negative returned
//! (regenerating); storage power positive discharging into the link; genset and brake-resistor
//! powers ≥ 0. The DC link's voltage limits (and the chopper's threshold) come from the config
//! the recording carries; without a config that loads here the voltage is plotted alone.

use crate::recording::{Recording, Table, element_column};
use crate::svg::{Plot, Series};
use hilrig_ipc_schema::recording::{fields, topic};
use hilrig_model::energy::DIESEL_LOWER_HEATING_VALUE_J_PER_KG;

/// J per kWh.
const J_PER_KWH: f64 = 3.6e6;

/// The DC link's voltages from the recorded config (`[energy]`), V.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DcLinkLimits {
    /// What the power-flow controller holds, V.
    pub nominal_voltage_v: f64,
    /// Undervoltage limit, V.
    pub min_voltage_v: f64,
    /// Overvoltage limit, V.
    pub max_voltage_v: f64,
    /// Link voltage above which the brake chopper conducts, V; `None` without a brake resistor.
    pub chopper_threshold_v: Option<f64>,
}

/// What the recorded config says about the energy equipment.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergyConfig {
    /// The DC link's voltages.
    pub limits: DcLinkLimits,
    /// Whether the equipment has a storage (battery or supercapacitor bank).
    pub has_storage: bool,
    /// Label of each unit by unit index (the index of `unit_power_w`): its id, and its axle's
    /// when that differs (`fu (axle front)`).
    pub unit_labels: Vec<String>,
}

/// The energy equipment of the recorded config; `None` without a config text, when it does
/// not load here (it refers to files that are not here, or comes from another version), or
/// when it has no `[energy]`.
pub fn recorded_config(rec: &Recording) -> Option<EnergyConfig> {
    let text = rec.info.config_text.as_deref()?;
    let rig = hilrig_config::parse(text, "recorded config", None).ok()?;
    let energy = rig.energy.as_ref()?;
    let link = &energy.dc_link;
    Some(EnergyConfig {
        limits: DcLinkLimits {
            nominal_voltage_v: link.nominal_voltage_v,
            min_voltage_v: link.min_voltage_v,
            max_voltage_v: link.max_voltage_v,
            chopper_threshold_v: energy
                .brake_resistor
                .as_ref()
                .map(|b| b.threshold_voltage_v),
        },
        has_storage: energy.storage.is_some(),
        unit_labels: rig
            .units
            .iter()
            .map(|u| match rig.axles.get(u.axle) {
                Some(a) if a.id != u.id => format!("{} (axle {})", u.id, a.id),
                _ => u.id.clone(),
            })
            .collect(),
    })
}

/// The `/plant/energy` table when it has samples (a rig without `[energy]` records the topic
/// without messages, which counts as absent).
pub fn table(rec: &Recording) -> Option<&Table> {
    rec.table(topic::PLANT_ENERGY).filter(|t| !t.is_empty())
}

/// The figures of the "Energy: DC circuit" table. Energies are the books of the last sample,
/// kWh; `None` where that sample had no number (`null`) or the field is missing.
#[derive(Clone, Debug, PartialEq)]
pub struct EnergyMetrics {
    /// `/plant/energy` samples recorded.
    pub samples: usize,
    /// Plant tick of the last sample (whose books these are).
    pub last_tick: Option<u64>,
    /// Its simulated time, s.
    pub last_time_s: f64,
    /// Fuel energy burnt (lower heating value), kWh.
    pub fuel_kwh: Option<f64>,
    /// Fuel burnt, kg: fuel energy / the lower heating value of diesel
    /// ([`DIESEL_LOWER_HEATING_VALUE_J_PER_KG`], the genset model's).
    pub fuel_kg: Option<f64>,
    /// Electrical energy delivered to the units, kWh (≥ 0).
    pub delivered_kwh: Option<f64>,
    /// Electrical energy the units returned to the link, kWh (≥ 0).
    pub recuperated_kwh: Option<f64>,
    /// Change of the stored energy (DC link and storage), kWh (negative: drawn down).
    pub stored_kwh: Option<f64>,
    /// Energy dissipated (genset, storage and brake-resistor losses), kWh (≥ 0).
    pub dissipated_kwh: Option<f64>,
    /// Energy the units drew from an empty link, kWh (0 unless it collapsed).
    pub unserved_kwh: Option<f64>,
    /// Balance residual, J: fuel + recuperated + unserved − (delivered + stored + dissipated).
    pub residual_j: Option<f64>,
    /// The residual relative to the energy delivered, %; `None` before anything was delivered.
    pub residual_percent_of_delivered: Option<f64>,
    /// Lowest DC link voltage over the samples, V.
    pub voltage_min_v: Option<f64>,
    /// Highest DC link voltage over the samples, V.
    pub voltage_max_v: Option<f64>,
    /// Samples whose motoring scale was below 1: the controller limited the motoring units.
    pub motoring_limited_samples: usize,
    /// Samples whose generating scale was below 1: it limited the regenerating units.
    pub generating_limited_samples: usize,
    /// The DC link's limits from the recorded config, when it loads here.
    pub limits: Option<DcLinkLimits>,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The energy metrics of `rec`; `None` without `/plant/energy` samples.
pub fn compute(rec: &Recording) -> Option<EnergyMetrics> {
    let t = table(rec)?;
    let f = fields::PLANT_ENERGY;
    let last = t.len() - 1;
    let at_end = |name: &str| t.numbers(name).and_then(|v| finite(v[last]));
    let kwh = |name: &str| at_end(name).map(|j| j / J_PER_KWH);
    let fuel_j = at_end(f.fuel_j.name);
    let delivered_j = at_end(f.delivered_j.name);
    let residual_j = match (
        fuel_j,
        at_end(f.recuperated_j.name),
        at_end(f.unserved_j.name),
        delivered_j,
        at_end(f.stored_j.name),
        at_end(f.dissipated_j.name),
    ) {
        (Some(fuel), Some(rec), Some(unserved), Some(delivered), Some(stored), Some(lost)) => {
            Some((fuel + rec + unserved) - (delivered + stored + lost))
        }
        _ => None,
    };
    let voltages: Vec<f64> = t
        .numbers(f.dc_link_voltage_v.name)
        .map(|v| v.iter().copied().filter(|x| x.is_finite()).collect())
        .unwrap_or_default();
    let limited = |name: &str| {
        t.numbers(name).map_or(0, |v| {
            v.iter().filter(|s| s.is_finite() && **s < 1.0).count()
        })
    };
    Some(EnergyMetrics {
        samples: t.len(),
        last_tick: at_end(f.tick.name).map(|k| k as u64),
        last_time_s: t.log_time_ns[last] as f64 * 1e-9,
        fuel_kwh: fuel_j.map(|j| j / J_PER_KWH),
        fuel_kg: fuel_j.map(|j| j / DIESEL_LOWER_HEATING_VALUE_J_PER_KG),
        delivered_kwh: delivered_j.map(|j| j / J_PER_KWH),
        recuperated_kwh: kwh(f.recuperated_j.name),
        stored_kwh: kwh(f.stored_j.name),
        dissipated_kwh: kwh(f.dissipated_j.name),
        unserved_kwh: kwh(f.unserved_j.name),
        residual_j,
        residual_percent_of_delivered: match (residual_j, delivered_j) {
            (Some(r), Some(d)) if d > 0.0 => Some(100.0 * r / d),
            _ => None,
        },
        voltage_min_v: voltages.iter().copied().reduce(f64::min),
        voltage_max_v: voltages.iter().copied().reduce(f64::max),
        motoring_limited_samples: limited(f.motoring_scale.name),
        generating_limited_samples: limited(f.generating_scale.name),
        limits: recorded_config(rec).map(|c| c.limits),
    })
}

/// Whether a column has any number.
fn has_numbers(v: &[f64]) -> bool {
    v.iter().any(|x| x.is_finite())
}

/// The numbers of column `name` times `k`, empty when missing.
fn scaled(t: &Table, name: &str, k: f64) -> Vec<f64> {
    t.numbers(name)
        .map(|v| v.iter().map(|x| x * k).collect())
        .unwrap_or_default()
}

/// A horizontal reference line over `[t0, t1]` (a limit, a nominal value), dashed.
fn level(label: String, t0: f64, t1: f64, y: f64) -> Series {
    Series {
        label,
        x: vec![t0, t1],
        y: vec![y, y],
        dashed: true,
    }
}

/// The plots of the DC circuit, in page order; empty without `/plant/energy` samples. Each plot
/// is there only when it has data to draw (the storage's charge only with a storage).
///
/// - `dc-link-voltage`: the link voltage, V, with the nominal voltage, the under- and
///   overvoltage limits and the chopper threshold from the recorded config (dashed);
/// - `dc-power`: genset (delivered, and its command dashed), storage (positive discharging),
///   brake resistor and the units' net power (positive drawn), kW;
/// - `storage-soc`: the storage's state of charge, %;
/// - `unit-electrical-power`: each unit's electrical power, kW (positive drawn);
/// - `power-flow-scale`: the share of their demand the motoring and the regenerating units
///   may draw or return (1 = not limited).
pub fn plots(rec: &Recording) -> Vec<Plot> {
    let Some(t) = table(rec) else {
        return Vec::new();
    };
    let f = fields::PLANT_ENERGY;
    let config = recorded_config(rec);
    let time = t.times_s();
    let (t0, t1) = (time[0], time[time.len() - 1]);
    let x_label = "time [s]".to_string();
    let series = |label: &str, name: &str, k: f64, dashed: bool| Series {
        label: label.to_string(),
        x: time.clone(),
        y: scaled(t, name, k),
        dashed,
    };
    let drawable = |s: &Series| has_numbers(&s.y);
    let mut out = Vec::new();

    let mut voltage = vec![series("DC link", f.dc_link_voltage_v.name, 1.0, false)];
    if let Some(c) = &config {
        let l = c.limits;
        voltage.push(level("nominal".into(), t0, t1, l.nominal_voltage_v));
        voltage.push(level("min".into(), t0, t1, l.min_voltage_v));
        voltage.push(level("max".into(), t0, t1, l.max_voltage_v));
        if let Some(v) = l.chopper_threshold_v {
            voltage.push(level("chopper threshold".into(), t0, t1, v));
        }
    }
    out.push(Plot {
        bands: Vec::new(),
        id: "dc-link-voltage".into(),
        title: "DC link voltage and its limits".into(),
        x_label: x_label.clone(),
        y_label: "voltage [V]".into(),
        series: voltage,
    });

    // The storage line only when there is one: from the config, else from its data.
    let storage = config.as_ref().map_or_else(
        || {
            t.numbers(f.storage_soc.name).is_some_and(has_numbers)
                || t.numbers(f.storage_power_w.name)
                    .is_some_and(|v| v.iter().any(|x| x.is_finite() && *x != 0.0))
        },
        |c| c.has_storage,
    );
    let mut power = vec![
        series("genset", f.genset_power_w.name, 1e-3, false),
        series("genset command", f.genset_command_w.name, 1e-3, true),
    ];
    if storage {
        power.push(series(
            "storage (+ discharging)",
            f.storage_power_w.name,
            1e-3,
            false,
        ));
    }
    power.push(series(
        "brake resistor",
        f.brake_resistor_power_w.name,
        1e-3,
        false,
    ));
    power.push(series(
        "units, net (+ drawn)",
        f.units_power_w.name,
        1e-3,
        false,
    ));
    out.push(Plot {
        bands: Vec::new(),
        id: "dc-power".into(),
        title: "DC circuit powers: genset, storage, brake resistor and the units".into(),
        x_label: x_label.clone(),
        y_label: "power [kW]".into(),
        series: power,
    });

    if storage {
        out.push(Plot {
            bands: Vec::new(),
            id: "storage-soc".into(),
            title: "Storage state of charge".into(),
            x_label: x_label.clone(),
            y_label: "state of charge [%]".into(),
            series: vec![series("storage", f.storage_soc.name, 100.0, false)],
        });
    }

    // Units by unit index: as many as the config has, else as the metadata's axles with a unit.
    let units = config.as_ref().map_or_else(
        || rec.info.axles.iter().filter(|a| a.unit.is_some()).count(),
        |c| c.unit_labels.len(),
    );
    let per_unit: Vec<Series> = (0..units)
        .map(|i| {
            let label = config
                .as_ref()
                .and_then(|c| c.unit_labels.get(i).cloned())
                .unwrap_or_else(|| format!("unit {i}"));
            series(&label, &element_column(f.unit_power_w.name, i), 1e-3, false)
        })
        .collect();
    out.push(Plot {
        bands: Vec::new(),
        id: "unit-electrical-power".into(),
        title: "Electrical power of each unit (positive drawn from the DC link)".into(),
        x_label: x_label.clone(),
        y_label: "power [kW]".into(),
        series: per_unit,
    });

    out.push(Plot {
        bands: Vec::new(),
        id: "power-flow-scale".into(),
        title: "Power-flow controller: share of their demand the units may draw or return".into(),
        x_label,
        y_label: "scale [0..1]".into(),
        series: vec![
            series("motoring", f.motoring_scale.name, 1.0, false),
            series("generating", f.generating_scale.name, 1.0, true),
        ],
    });

    // Only what can be drawn: a series without a number is left out, a plot without one too.
    for plot in &mut out {
        plot.series.retain(drawable);
    }
    out.retain(|p| !p.series.is_empty());
    out
}
