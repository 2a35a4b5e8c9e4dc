//! `hilrig report`: one self-contained HTML page about a run — the metrics table and SVG plots
//! of what a test engineer checks after a cycle, and for a rig with `[energy]` equipment an
//! "Energy: DC circuit" section (the energy balance and the circuit's plots, [`crate::energy`]).
//!
//! Self-contained means the page loads nothing: styles are inline, plots are inline SVG
//! ([`crate::svg`]), and the only script is the small inline check at the end. That check
//! runs in the browser after layout and measures each plot's data paths (`getTotalLength`,
//! `getBBox`); it writes the results into the page (`data-rendered` on each plot and a JSON
//! line in `#render-check`), so a headless browser's DOM dump proves the plots were drawn.

use crate::energy::{self, EnergyMetrics};
use crate::metrics::Metrics;
use crate::recording::{FileEnd, Recording, Table};
use crate::steps::step_spans;
use crate::svg::{self, Band, Plot, Series, escape};
use hilrig_ipc_schema::recording::{fields, topic};
use std::fmt::Write;

/// Ids of the plots a page of `rec` holds, in page order (what a check should find rendered):
/// the [`plots`], then the DC circuit's ([`energy::plots`], rigs with `[energy]` only).
pub fn plot_ids(rec: &Recording) -> Vec<String> {
    plots(rec)
        .into_iter()
        .chain(energy::plots(rec))
        .map(|p| p.id)
        .collect()
}

fn column(table: Option<&Table>, name: &str) -> Vec<f64> {
    table
        .and_then(|t| t.numbers(name))
        .map(<[f64]>::to_vec)
        .unwrap_or_default()
}

fn times(table: Option<&Table>) -> Vec<f64> {
    table.map(Table::times_s).unwrap_or_default()
}

fn scaled(v: Vec<f64>, k: f64) -> Vec<f64> {
    v.into_iter().map(|x| x * k).collect()
}

/// The plots of a recording, a test plan's steps shaded on every time axis. Per-axle plots
/// appear for the axles that have the data.
pub fn plots(rec: &Recording) -> Vec<Plot> {
    let bands: Vec<Band> = step_spans(rec)
        .into_iter()
        .map(|s| Band {
            from_x: s.start_s,
            to_x: s.end_s,
            label: (s.index + 1).to_string(),
            title: s.text,
        })
        .collect();
    let mut out = plain_plots(rec);
    for p in out.iter_mut().filter(|p| p.x_label.starts_with("time")) {
        p.bands = bands.clone();
    }
    out
}

/// The plots without the plan's bands.
fn plain_plots(rec: &Recording) -> Vec<Plot> {
    let (state_f, cmd_f, fb_f) = (
        fields::PLANT_STATE,
        fields::AXLE_COMMAND,
        fields::AXLE_FEEDBACK,
    );
    let state = rec.table(topic::PLANT_STATE);
    let t_state = times(state);
    let period = rec.period_s().unwrap_or(0.0);
    let x_label = "time [s]".to_string();
    let mut out = Vec::new();

    // The target is the cycle's value at the start of each tick: plot it there.
    out.push(Plot {
        bands: Vec::new(),
        id: "speed".into(),
        title: "Vehicle speed and the cycle's target".into(),
        x_label: x_label.clone(),
        y_label: "speed [km/h]".into(),
        series: vec![
            Series {
                label: "vehicle".into(),
                x: t_state.clone(),
                y: scaled(column(state, state_f.speed_mps.name), 3.6),
                dashed: false,
            },
            Series {
                label: "cycle target".into(),
                x: t_state.iter().map(|t| t - period).collect(),
                y: scaled(column(state, state_f.target_speed_mps.name), 3.6),
                dashed: true,
            },
        ],
    });

    // Speed error as the metrics count it: speed at the start of a tick minus that tick's target.
    let speed = column(state, state_f.speed_mps.name);
    let target = column(state, state_f.target_speed_mps.name);
    let ticks = column(state, state_f.tick.name);
    let mut error_t = Vec::new();
    let mut error = Vec::new();
    for k in 1..speed.len().min(target.len()).min(ticks.len()) {
        if ticks[k - 1] == ticks[k] - 1.0 {
            error_t.push(t_state[k - 1]);
            error.push((speed[k - 1] - target[k]) * 3.6);
        }
    }
    out.push(Plot {
        bands: Vec::new(),
        id: "speed-error".into(),
        title: "Speed error: vehicle − cycle target".into(),
        x_label: x_label.clone(),
        y_label: "speed error [km/h]".into(),
        series: vec![Series {
            label: "error".into(),
            x: error_t,
            y: error,
            dashed: false,
        }],
    });

    let driven: Vec<&str> = rec
        .info
        .axles
        .iter()
        .map(|a| a.id.as_str())
        .filter(|id| {
            rec.table(&topic::axle_feedback(id))
                .is_some_and(|t| !t.is_empty())
        })
        .collect();
    for axle in &driven {
        let fb = rec.table(&topic::axle_feedback(axle));
        let cmd = rec.table(&topic::axle_command(axle));
        out.push(Plot {
            bands: Vec::new(),
            id: format!("shaft-speed-{axle}"),
            title: format!("Axle {axle}: shaft speed and its setpoint"),
            x_label: x_label.clone(),
            y_label: "shaft speed [rad/s]".into(),
            series: vec![
                Series {
                    label: "measured".into(),
                    x: times(fb),
                    y: column(fb, fb_f.shaft_speed_radps.name),
                    dashed: false,
                },
                Series {
                    label: "setpoint".into(),
                    x: times(cmd),
                    y: column(cmd, cmd_f.shaft_speed_setpoint_radps.name),
                    dashed: true,
                },
            ],
        });
    }
    if !driven.is_empty() {
        out.push(Plot {
            bands: Vec::new(),
            id: "shaft-torque".into(),
            title: "Shaft torque (measured at the sensor, positive driving)".into(),
            x_label: x_label.clone(),
            y_label: "torque [N·m]".into(),
            series: driven
                .iter()
                .map(|axle| {
                    let fb = rec.table(&topic::axle_feedback(axle));
                    Series {
                        label: axle.to_string(),
                        x: times(fb),
                        y: column(fb, fb_f.shaft_torque_nm.name),
                        dashed: false,
                    }
                })
                .collect(),
        });
    }
    let axles: Vec<&str> = rec
        .info
        .axles
        .iter()
        .map(|a| a.id.as_str())
        .filter(|id| {
            rec.table(&topic::axle_command(id))
                .is_some_and(|t| !t.is_empty())
        })
        .collect();
    let per_axle = |field: &str, k: f64| -> Vec<Series> {
        axles
            .iter()
            .map(|axle| {
                let cmd = rec.table(&topic::axle_command(axle));
                Series {
                    label: axle.to_string(),
                    x: times(cmd),
                    y: scaled(column(cmd, field), k),
                    dashed: false,
                }
            })
            .collect()
    };
    if !axles.is_empty() {
        out.push(Plot {
            bands: Vec::new(),
            id: "wheel-slip".into(),
            title: "Wheel slip (longitudinal)".into(),
            x_label: x_label.clone(),
            y_label: "slip [1]".into(),
            series: per_axle(cmd_f.slip.name, 1.0),
        });
        out.push(Plot {
            bands: Vec::new(),
            id: "normal-load".into(),
            title: "Normal load per axle (both wheels)".into(),
            x_label: x_label.clone(),
            y_label: "normal load [kN]".into(),
            series: per_axle(cmd_f.fz_n.name, 1e-3),
        });
    }
    out.push(Plot {
        bands: Vec::new(),
        id: "pedals".into(),
        title: "Driver: accelerator pedal and brake".into(),
        x_label: x_label.clone(),
        y_label: "pedal [0..1]".into(),
        series: vec![
            Series {
                label: "accelerator".into(),
                x: t_state.clone(),
                y: column(state, state_f.pedal.name),
                dashed: false,
            },
            Series {
                label: "brake".into(),
                x: t_state.clone(),
                y: column(state, state_f.brake.name),
                dashed: false,
            },
        ],
    });
    out.push(Plot {
        bands: Vec::new(),
        id: "loop-timing".into(),
        title: "Loop timing: missed periods and late unit answers (running totals)".into(),
        x_label: x_label.clone(),
        y_label: "count [1]".into(),
        series: vec![
            Series {
                label: "missed periods".into(),
                x: t_state.clone(),
                y: column(state, state_f.deadline_misses.name),
                dashed: false,
            },
            Series {
                label: "late answers".into(),
                x: t_state.clone(),
                y: column(state, state_f.late_feedback.name),
                dashed: true,
            },
        ],
    });
    let timing = rec.table(topic::PLANT_TIMING).filter(|t| !t.is_empty());
    if timing.is_some() {
        let timing_f = fields::PLANT_TIMING;
        let t = times(timing);
        out.push(Plot {
            bands: Vec::new(),
            id: "loop-timing-maxima".into(),
            title: "Loop timing: largest wake lateness, compute time and round trip so far".into(),
            x_label,
            y_label: "time [µs]".into(),
            series: [
                ("wake lateness", timing_f.wake_lateness_max_ns.name),
                ("compute", timing_f.compute_max_ns.name),
                ("round trip", timing_f.round_trip_max_ns.name),
            ]
            .iter()
            .map(|(label, field)| Series {
                label: label.to_string(),
                x: t.clone(),
                y: scaled(column(timing, field), 1e-3),
                dashed: false,
            })
            .collect(),
        });
    }
    out
}

/// A number with `sig` significant digits, plain (no exponent) for everyday magnitudes and in
/// exponent form below 10⁻⁶ (a rounding residue such as a final speed of −4e−16 km/h).
pub fn fmt_sig(v: f64, sig: usize) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    if v.abs() < 1e-6 {
        return format!("{v:.1e}");
    }
    let magnitude = v.abs().log10().floor() as i64;
    let decimals = (sig as i64 - 1 - magnitude).clamp(0, 12) as usize;
    format!("{v:.decimals$}")
}

/// A count (tick, faults) as an integer; "—" when unknown.
fn count(v: f64) -> String {
    if v.is_finite() {
        format!("{}", v.round() as i64)
    } else {
        "—".into()
    }
}

/// A time in s with ms resolution.
fn secs(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3}")
    } else {
        "—".into()
    }
}

fn opt(v: Option<f64>, sig: usize) -> String {
    v.map_or("—".to_string(), |v| fmt_sig(v, sig))
}

/// Unix seconds → `YYYY-MM-DD hh:mm:ss UTC` (proleptic Gregorian calendar).
pub fn utc_text(unix_s: f64) -> String {
    if !unix_s.is_finite() || unix_s < 0.0 {
        return "—".into();
    }
    let secs = unix_s.floor() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Days since 1970-01-01 to a civil date, counting in 400-year eras from 0000-03-01.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let day_of_era = z.rem_euclid(146_097);
    let year_of_era =
        (day_of_era - day_of_era / 1460 + day_of_era / 36_524 - day_of_era / 146_096) / 365;
    let day_of_year = day_of_era - (365 * year_of_era + year_of_era / 4 - year_of_era / 100);
    let mp = (5 * day_of_year + 2) / 153;
    let day = day_of_year - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = year_of_era + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

const STYLE: &str = "
rect.band{fill:#e8eef8}rect.band.odd{fill:#f3f6fb}text.band-label{font-size:10px;fill:#5a6478}
table.steps tr.bad td{color:#a4262c}
body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;margin:0;
 padding:1.5rem 2rem;color:#1d2330;background:#fafbfc;max-width:1100px}
h1{font-size:1.5rem;margin:0 0 .3rem}h2{font-size:1.15rem;margin:1.8rem 0 .6rem;
 border-bottom:1px solid #d8dde6;padding-bottom:.2rem}
p.meta{color:#566074;margin:.2rem 0;font-size:.9rem}
.banner{padding:.6rem .9rem;border-radius:4px;margin:.8rem 0;font-size:.95rem}
.warn{background:#fff4d6;border:1px solid #e7c35a}.bad{background:#fde2e1;border:1px solid #e08a86}
.good{background:#e5f5e8;border:1px solid #8cc79a}
table{border-collapse:collapse;font-size:.9rem;margin:.3rem 0 .8rem;background:#fff}
th,td{border:1px solid #d8dde6;padding:.25rem .6rem;text-align:left;vertical-align:top}
td.n{text-align:right;font-variant-numeric:tabular-nums}th{background:#eef1f5}
figure{margin:0 0 1.2rem;background:#fff;border:1px solid #d8dde6;border-radius:4px;
 padding:.5rem .6rem}figcaption{font-weight:600;font-size:.95rem;margin:0 0 .2rem}
svg.plot{width:100%;height:auto;display:block}
svg.plot text{font-size:12px;fill:#39414f;font-family:inherit}
svg.plot .frame{fill:#fff;stroke:#9aa3b2}svg.plot .grid{stroke:#e6e9ef}
svg.plot .zero{stroke:#9aa3b2;stroke-dasharray:2 2}
svg.plot .series{fill:none;stroke-width:1.4;stroke-linejoin:round}
svg.plot .key{stroke-width:2.5}
pre.config{background:#fff;border:1px solid #d8dde6;padding:.6rem;overflow:auto;font-size:.8rem}
";

/// The check the page runs on itself once drawn (see the module docs).
const CHECK_SCRIPT: &str = r#"
(function () {
  var plots = [], ok = true;
  var svgs = document.querySelectorAll('svg[data-plot]');
  for (var i = 0; i < svgs.length; i++) {
    var svg = svgs[i], paths = svg.querySelectorAll('path.series');
    var length = 0, width = 0, height = 0;
    for (var j = 0; j < paths.length; j++) {
      var p = paths[j];
      length += p.getTotalLength();
      var b = p.getBBox();
      width = Math.max(width, b.width);
      height = Math.max(height, b.height);
    }
    var box = svg.getBoundingClientRect();
    var drawn = paths.length > 0 && length > 0 && width > 0 && box.width > 0 && box.height > 0;
    ok = ok && drawn;
    svg.setAttribute('data-rendered', drawn ? 'yes' : 'no');
    plots.push({plot: svg.getAttribute('data-plot'), series: paths.length,
      length: Math.round(length), width: Math.round(width), height: Math.round(height),
      screen_width: Math.round(box.width), screen_height: Math.round(box.height)});
  }
  var out = document.getElementById('render-check');
  out.textContent = JSON.stringify({ok: ok && plots.length > 0, plots: plots});
  out.setAttribute('data-state', ok && plots.length > 0 ? 'rendered' : 'failed');
})();
"#;

fn row(html: &mut String, name: &str, value: &str) {
    let _ = write!(
        html,
        "<tr><th>{}</th><td class=\"n\">{}</td></tr>",
        escape(name),
        value
    );
}

/// The "Energy: DC circuit" section of a rig with `[energy]` equipment: the balance of the
/// last `/plant/energy` sample, then the circuit's plots.
/// The `[plan] name` of a plan's text.
fn plan_name(text: &str) -> Option<String> {
    let plan: toml::Table = toml::from_str(text).ok()?;
    Some(plan.get("plan")?.get("name")?.as_str()?.to_string())
}

/// A test plan's steps, numbered as the plots' bands: when each ran and how it ended.
fn plan_section(h: &mut String, rec: &Recording) {
    let spans = step_spans(rec);
    if spans.is_empty() {
        return;
    }
    let failed: u32 = spans.iter().map(|s| s.failed_checks).sum();
    let plan = rec
        .info
        .plan_text
        .as_deref()
        .and_then(plan_name)
        .unwrap_or_else(|| "test plan".to_string());
    let _ = write!(
        h,
        "<h2 id=\"plan\">Test plan</h2><p>{} — {} steps ended, {} failed <code>fail</code> \
         check(s). The plots shade each step; the verdict and every check's value and bounds are \
         in <code>summary.json</code> beside the recording.</p><table class=\"steps\"><tr>\
         <th>step</th><th>from [s]</th><th>to [s]</th><th>how it ended</th></tr>",
        escape(&plan),
        spans.len(),
        failed
    );
    for s in &spans {
        let _ = write!(
            h,
            "<tr{}><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td>{}</td></tr>",
            if s.failed_checks > 0 {
                " class=\"bad\""
            } else {
                ""
            },
            s.index + 1,
            secs(s.start_s),
            secs(s.end_s),
            escape(&s.text)
        );
    }
    h.push_str("</table>");
    checks_table(h, rec);
}

/// Every check of the plan with its value and bounds, from the run's `summary.json` beside the
/// recording (where `hilrig test` writes both); nothing when it is not there, or is of another
/// rig or plan.
fn checks_table(h: &mut String, rec: &Recording) {
    use hilrig_results::{ResultFile, Summary};
    let Some(dir) = rec.path.parent() else { return };
    let Ok(summary) = Summary::read(&dir.join(Summary::FILE_NAME)) else {
        return;
    };
    let same_rig = rec.info.rig.as_deref() == Some(summary.rig.as_str());
    let plan = rec.info.plan_text.as_deref().and_then(plan_name);
    let Some(test) = summary
        .test
        .filter(|t| same_rig && plan.as_deref() == Some(t.plan.as_str()))
    else {
        return;
    };
    let _ = write!(
        h,
        "<h3 id=\"checks\">Checks — verdict <b>{}</b></h3><table class=\"steps\"><tr>\
         <th>step</th><th>check</th><th>value</th><th>low</th><th>high</th><th>severity</th>\
         <th>passed</th></tr>",
        escape(&test.verdict)
    );
    let num = |v: Option<f64>| v.map_or("—".to_string(), |x| fmt_sig(x, 6));
    for step in &test.steps {
        for c in &step.checks {
            let passed = match c.passed {
                Some(true) => "yes",
                Some(false) => "no",
                None => "—",
            };
            let _ = write!(
                h,
                "<tr{}><td class=\"n\">{}</td><td>{}</td><td class=\"n\">{}</td>\
                 <td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td><td>{passed}</td></tr>",
                if c.passed == Some(false) {
                    " class=\"bad\""
                } else {
                    ""
                },
                step.index + 1,
                escape(&c.name),
                num(c.value),
                num(c.low),
                num(c.high),
                escape(&c.severity),
            );
        }
    }
    h.push_str("</table>");
}

fn energy_section(h: &mut String, e: &EnergyMetrics, plots: Vec<Plot>) {
    h.push_str("<h2 id=\"dc-energy\">Energy: DC circuit</h2><table class=\"dc-energy\">");
    row(
        h,
        "books of",
        &escape(&format!(
            "tick {}, {} s (the last of {} {} samples)",
            e.last_tick.map_or("—".to_string(), |k| k.to_string()),
            secs(e.last_time_s),
            e.samples,
            topic::PLANT_ENERGY
        )),
    );
    row(h, "fuel [kWh]", &opt(e.fuel_kwh, 4));
    row(h, "fuel [kg]", &opt(e.fuel_kg, 4));
    row(h, "delivered to the units [kWh]", &opt(e.delivered_kwh, 4));
    row(
        h,
        "recuperated from the units [kWh]",
        &opt(e.recuperated_kwh, 4),
    );
    row(
        h,
        "stored, change (DC link and storage) [kWh]",
        &opt(e.stored_kwh, 4),
    );
    row(
        h,
        "dissipated (genset, storage, brake resistor) [kWh]",
        &opt(e.dissipated_kwh, 4),
    );
    row(
        h,
        "unserved (drawn from an empty link) [kWh]",
        &opt(e.unserved_kwh, 4),
    );
    row(h, "balance residual [J]", &opt(e.residual_j, 4));
    row(
        h,
        "balance residual [% of delivered]",
        &opt(e.residual_percent_of_delivered, 3),
    );
    let range = format!("{} … {}", opt(e.voltage_min_v, 4), opt(e.voltage_max_v, 4));
    let range = match e.limits {
        Some(l) => format!(
            "{range} (limits {} … {}, nominal {})",
            fmt_sig(l.min_voltage_v, 4),
            fmt_sig(l.max_voltage_v, 4),
            fmt_sig(l.nominal_voltage_v, 4)
        ),
        None => range,
    };
    row(h, "DC link voltage, lowest … highest [V]", &escape(&range));
    row(
        h,
        "samples with the units limited: motoring / regenerating",
        &format!(
            "{} / {}",
            e.motoring_limited_samples, e.generating_limited_samples
        ),
    );
    h.push_str(
        "</table><p class=\"meta\">Energies are the plant's books up to the last sample. \
         Balance residual = fuel + recuperated + unserved − (delivered + stored + dissipated): \
         0 to round-off when the books are consistent. Fuel mass at the lower heating value of \
         diesel the genset model uses. Signs: unit power positive drawn from the link, storage \
         power positive discharging into it.</p>",
    );
    for plot in plots {
        figure(h, &plot);
    }
}

/// One plot as a captioned figure.
fn figure(h: &mut String, plot: &Plot) {
    let _ = write!(
        h,
        "<figure id=\"plot-{}\"><figcaption>{}</figcaption>{}</figure>",
        escape(&plot.id),
        escape(&plot.title),
        svg::render(plot)
    );
}

/// The whole page.
pub fn render(rec: &Recording, m: &Metrics) -> String {
    let info = &rec.info;
    let rig = info.rig.clone().unwrap_or_else(|| "(unnamed rig)".into());
    let mut h = String::with_capacity(512 * 1024);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>hilrig report: {}</title><style>{STYLE}</style></head><body>",
        escape(&rig)
    );
    let _ = write!(
        h,
        "<h1>hilrig run report: rig '{}'</h1><p class=\"meta\">{} mode at {} Hz · axles {} · \
         {} ticks, {} s simulated</p>",
        escape(&rig),
        escape(info.mode.as_deref().unwrap_or("unknown")),
        info.rate_hz.map_or("?".into(), |r| r.to_string()),
        escape(
            &info
                .axles
                .iter()
                .map(|a| format!(
                    "{} ({})",
                    a.id,
                    a.unit
                        .as_deref()
                        .map_or("undriven".to_string(), |u| format!("unit {u}"))
                ))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        m.ticks,
        secs(m.sim_time_s),
    );
    let _ = write!(
        h,
        "<p class=\"meta\">recording {} ({:.1} MB) · {} · config {} (hash {}) · host {} · \
         started {}</p>",
        escape(&rec.path.display().to_string()),
        rec.file_bytes as f64 / 1e6,
        escape(info.software_version.as_deref().unwrap_or("hilrig")),
        escape(info.config.as_deref().unwrap_or("—")),
        escape(info.config_hash.as_deref().unwrap_or("—")),
        escape(info.host.as_deref().unwrap_or("—")),
        info.start_time_unix_s.map_or("—".into(), utc_text),
    );

    // banners: outcome, truncation, lost samples
    let last = m.status.last();
    match last {
        Some(s) if s.state == "fault" => {
            let _ = write!(
                h,
                "<div class=\"banner bad\">The rig ended in <b>fault</b> at {} s: {}</div>",
                secs(s.time_s),
                escape(&s.reason)
            );
        }
        Some(s) => {
            let _ = write!(
                h,
                "<div class=\"banner good\">The rig ended <b>{}</b> at {} s: {}</div>",
                escape(&s.state),
                secs(s.time_s),
                escape(&s.reason)
            );
        }
        None => {}
    }
    match &rec.end {
        FileEnd::Complete => {}
        FileEnd::Truncated { at_byte, reason } => {
            let _ = write!(
                h,
                "<div class=\"banner warn\"><b>Truncated recording.</b> It ends at byte \
                 {at_byte}: {}. Everything below uses the {} messages read before that \
                 point.</div>",
                escape(reason),
                rec.message_count()
            );
        }
        FileEnd::Corrupt(d) => {
            let _ = write!(
                h,
                "<div class=\"banner bad\"><b>Salvaged from a corrupt recording.</b> Damaged \
                 from byte {}: {}. {} damaged region(s) of {} bytes were skipped; everything \
                 below uses the {} messages read around them.</div>",
                d.at_byte,
                escape(&d.reason),
                rec.skipped.regions,
                rec.skipped.bytes,
                rec.message_count()
            );
        }
    }
    let lost: u64 = rec.dropped.iter().flat_map(|d| d.values()).sum();
    if lost > 0 {
        let _ = write!(
            h,
            "<div class=\"banner warn\">The logger lost {lost} samples (see Recording below): \
             energies and errors are computed over the samples it kept.</div>"
        );
    }

    // metrics
    h.push_str("<h2 id=\"metrics\">Metrics</h2><table class=\"metrics\">");
    match &m.speed_error {
        Some(e) => {
            row(
                &mut h,
                "speed error mean |e| [km/h]",
                &fmt_sig(e.mean_abs_kmh, 4),
            );
            row(&mut h, "speed error rms [km/h]", &fmt_sig(e.rms_kmh, 4));
            row(
                &mut h,
                "speed error max |e| [km/h]",
                &format!("{} at {} s", fmt_sig(e.max_abs_kmh, 4), secs(e.max_at_s)),
            );
            row(
                &mut h,
                "speed error over",
                &escape(&format!("{} ticks: {}", e.samples, e.window)),
            );
        }
        None => row(
            &mut h,
            "speed error",
            &escape(m.speed_error_missing.as_deref().unwrap_or("—")),
        ),
    }
    let t = &m.timing;
    row(
        &mut h,
        "missed periods",
        &t.missed_periods.map_or("—".into(), |v| v.to_string()),
    );
    row(
        &mut h,
        "late unit answers",
        &t.late_answers.map_or("—".into(), |v| v.to_string()),
    );
    if t.wake_lateness_max_us.is_some() {
        row(
            &mut h,
            "largest wake lateness / compute / round trip [µs]",
            &format!(
                "{} / {} / {}",
                opt(t.wake_lateness_max_us, 4),
                opt(t.compute_max_us, 4),
                opt(t.round_trip_max_us, 4)
            ),
        );
    }
    row(
        &mut h,
        "distance [km]",
        &opt(m.distance_m.map(|d| d / 1000.0), 4),
    );
    row(&mut h, "final speed [km/h]", &opt(m.final_speed_kmh, 4));
    row(&mut h, "faults", &m.faults.len().to_string());
    h.push_str("</table>");

    h.push_str(
        "<h2 id=\"energy\">Energy per axle</h2><table class=\"axles\"><tr><th>axle</th>\
         <th>unit</th><th>shaft, driving [kWh]</th><th>shaft, braking [kWh]</th>\
         <th>friction brake [kWh]</th><th>peak |shaft torque| [N·m]</th><th>peak |slip|</th>\
         <th>feedback samples</th></tr>",
    );
    for a in &m.axles {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td>\
             <td class=\"n\">{}</td></tr>",
            escape(&a.axle),
            escape(a.unit.as_deref().unwrap_or("undriven")),
            opt(a.driving_kwh, 4),
            opt(a.braking_kwh, 4),
            opt(a.friction_brake_kwh, 4),
            opt(a.peak_torque_nm, 4),
            opt(a.peak_slip, 3),
            a.feedback_samples
        );
    }
    h.push_str(
        "</table><p class=\"meta\">Shaft energy is ∫T·ω dt at the torque sensor over the \
         feedback the plant used (driving: T·ω &gt; 0; braking, i.e. regeneration: T·ω &lt; 0); \
         friction-brake energy is ∫T_brake·|ω_wheel| dt.</p>",
    );

    h.push_str("<h2 id=\"faults\">Faults</h2>");
    if m.faults.is_empty() {
        h.push_str("<p>None: the rig status reported no fault.</p>");
    } else {
        h.push_str("<table class=\"faults\"><tr><th>time [s]</th><th>tick</th><th>faults</th><th>reason</th></tr>");
        for f in &m.faults {
            let _ = write!(
                h,
                "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
                secs(f.time_s),
                count(f.tick),
                count(f.fault_count),
                escape(&f.reason)
            );
        }
        h.push_str("</table>");
    }

    plan_section(&mut h, rec);

    // plots
    h.push_str("<h2 id=\"plots\">Plots</h2>");
    for plot in plots(rec) {
        figure(&mut h, &plot);
    }

    if let Some(e) = &m.energy {
        energy_section(&mut h, e, energy::plots(rec));
    }

    // status timeline and the recording itself
    h.push_str("<h2 id=\"status\">Rig status</h2><table class=\"status\"><tr><th>time [s]</th><th>tick</th><th>state</th><th>faults</th><th>reason</th></tr>");
    for s in &m.status {
        let _ = write!(
            h,
            "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
            secs(s.time_s),
            count(s.tick),
            escape(&s.state),
            count(s.fault_count),
            escape(&s.reason)
        );
    }
    h.push_str("</table>");
    h.push_str("<h2 id=\"recording\">Recording</h2><table class=\"topics\"><tr><th>topic</th><th>schema</th><th>messages</th><th>lost by the logger</th></tr>");
    for table in &rec.tables {
        let lost = rec.dropped.as_ref().map_or("unknown".to_string(), |d| {
            d.get(&table.topic).copied().unwrap_or(0).to_string()
        });
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
            escape(&table.topic),
            escape(&table.schema_name),
            table.len(),
            lost
        );
    }
    h.push_str("</table>");
    for note in &rec.notes {
        let _ = write!(h, "<p class=\"meta\">{}</p>", escape(note));
    }
    if let Some(text) = &info.config_text {
        let _ = write!(
            h,
            "<details><summary>Rig config as recorded</summary><pre class=\"config\">{}</pre></details>",
            escape(text)
        );
    }
    h.push_str("<pre id=\"render-check\" hidden data-state=\"pending\"></pre>");
    let _ = writeln!(h, "<script>{CHECK_SCRIPT}</script></body></html>");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_dates() {
        assert_eq!(utc_text(0.0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc_text(951_782_400.0), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc_text(1_700_000_000.5), "2023-11-14 22:13:20 UTC");
        assert_eq!(utc_text(f64::NAN), "—");
    }

    #[test]
    fn significant_digits() {
        assert_eq!(fmt_sig(0.012345, 3), "0.0123");
        assert_eq!(fmt_sig(1234.4, 4), "1234");
        assert_eq!(fmt_sig(12.0, 4), "12.00");
        assert_eq!(fmt_sig(0.0, 4), "0");
        assert_eq!(fmt_sig(f64::NAN, 4), "—");
        assert_eq!(fmt_sig(-4.4e-16, 4), "-4.4e-16");
    }
}
