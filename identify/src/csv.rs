//! A record from a CSV file, as spreadsheets and data loggers write them.
//!
//! Why our own reader rather than the model's cycle parser ([`hilrig_model::Cycle::from_csv_str`],
//! whose column conventions this one follows): a record also carries per-axle shaft speeds and
//! torques, must refuse a *gap* (a drive cycle may jump from point to point; a measurement may
//! not), and must refuse a speed column with a unit it does not know rather than overlook it.
//!
//! Format: one header row (blank lines and lines starting with `#` are skipped anywhere; a
//! UTF-8 BOM and CRLF line ends are accepted; the delimiter is `,`, `;` or tab, whichever the
//! header uses; cells may be quoted). Names are matched case-insensitively, spaces count as
//! `_`, a unit may follow in brackets (`speed [km/h]`, `time (s)`):
//!
//! | signal | names | units |
//! |---|---|---|
//! | time (required) | `time`, `t`, `time_s`, `cycSecs`, `seconds`, `secs`, `time_ms` | `[s]`, `[ms]` |
//! | vehicle speed (required) | `speed_kmh`, `speed_kph`, `kmh`, `kph`, `km/h`; `speed_mps`, `mps`, `m/s`, `cycMps`; `speed_mph`, `mph`; or `speed`, `velocity`, `v`, `vehicle_speed` with a unit | `[km/h]`, `[kph]`, `[m/s]`, `[mps]`, `[mph]` |
//! | grade (optional) | `grade`, `slope`, `cycGrade` (rise/run, `[%]` for percent); `grade_pct` | `[-]`, `[%]` |
//! | brake pedal (optional) | `brake`, `brake_pedal` (0..1, `[%]` for percent): the duplicate brakes as the record did | `[-]`, `[%]` |
//! | shaft speed of axle A (optional) | `shaft_speed_A` with a unit, or `shaft_speed_A_radps`, `shaft_speed_A_rpm` | `[rad/s]`, `[rpm]`, `[1/min]` |
//! | shaft torque of axle A (optional, comparison only) | `shaft_torque_A` with a unit, or `shaft_torque_A_nm` | `[N·m]`, `[Nm]`, `[N*m]`, `[kN·m]` |
//!
//! Other columns are ignored. Time steps may be irregular; a gap (a step over
//! [`crate::GAP_FACTOR`] × the median step, or over [`crate::GAP_MAX_S`]) is refused, as are
//! non-increasing times, cells that are not finite numbers, a missing time or speed column,
//! negative speeds and units not listed above — each error names the file and the line (and
//! for the header the column).

use crate::error::IdentifyError;
use crate::record::{AxleRecord, Record, check_gaps, short};
use std::path::Path;

const KMH_TO_MPS: f64 = 1.0 / 3.6;
const MPH_TO_MPS: f64 = 0.447_04;
const RPM_TO_RADPS: f64 = std::f64::consts::PI / 30.0;

/// What a header cell is.
#[derive(Clone, Debug, PartialEq)]
enum Role {
    Time,
    Speed,
    Grade,
    Brake,
    ShaftSpeed(String),
    ShaftTorque(String),
}

/// A used column: its index, role and the factor to SI (s, m/s, rise/run, rad/s, N·m).
#[derive(Clone, Debug)]
struct Column {
    index: usize,
    role: Role,
    to_si: f64,
    /// The header cell as written (for messages).
    header: String,
}

impl Record {
    /// Reads a record from the CSV file at `path` (format: the module doc of [`crate::csv`]).
    /// Errors name the path and the line.
    pub fn from_csv_file(path: &Path) -> Result<Record, IdentifyError> {
        let text = std::fs::read_to_string(path).map_err(|error| IdentifyError::Read {
            path: path.to_path_buf(),
            error,
        })?;
        Record::from_csv_str(&text, &path.display().to_string())
    }

    /// Parses a record from CSV `text`; `origin` names it in errors (a path or a label).
    pub fn from_csv_str(text: &str, origin: &str) -> Result<Record, IdentifyError> {
        let mut lines = hilrig_model::table_text::table_lines(text);
        let Some((header_line, header)) = lines.next() else {
            return Err(IdentifyError::Line {
                file: origin.to_string(),
                line: 1,
                reason: "the file has no header row (it is empty or only comments)".into(),
            });
        };
        let delimiter = [',', ';', '\t']
            .into_iter()
            .find(|d| header.contains(*d))
            .unwrap_or(',');
        let columns = parse_header(header, delimiter, header_line, origin)?;

        let find = |role: &Role| columns.iter().find(|c| &c.role == role);
        let time_col = find(&Role::Time).cloned();
        let speed_col = find(&Role::Speed).cloned();
        let (Some(time_col), Some(speed_col)) = (time_col, speed_col) else {
            let missing = if find(&Role::Time).is_none() {
                "time column (name it time [s], time_s or t)"
            } else {
                "speed column (name it speed [km/h], speed [m/s], speed [mph], speed_kmh, \
                 speed_mps or mph)"
            };
            return Err(IdentifyError::Line {
                file: origin.to_string(),
                line: header_line,
                reason: format!("the header {header:?} has no {missing}"),
            });
        };

        let t_idx = columns
            .iter()
            .position(|c| c.role == Role::Time)
            .unwrap_or(0);
        let mut values: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
        let mut line_of: Vec<usize> = Vec::new();
        for (line, text) in lines {
            let fields: Vec<&str> = text.split(delimiter).map(clean_cell).collect();
            let fail = |reason: String| IdentifyError::Line {
                file: origin.to_string(),
                line,
                reason,
            };
            for (k, c) in columns.iter().enumerate() {
                let Some(cell) = fields.get(c.index) else {
                    return Err(fail(format!(
                        "has {} fields, but column {} ({:?}) is field {}",
                        fields.len(),
                        c.index + 1,
                        c.header,
                        c.index + 1
                    )));
                };
                let x: f64 = cell.parse().map_err(|_| {
                    fail(format!(
                        "{:?} (column {:?}) is not a number",
                        cell, c.header
                    ))
                })?;
                if !x.is_finite() {
                    return Err(fail(format!(
                        "{:?} (column {:?}) is not finite",
                        cell, c.header
                    )));
                }
                if c.role == Role::Speed && x < 0.0 {
                    return Err(fail(format!(
                        "speed {cell} (column {:?}) is negative: a record is of forward \
                         driving (speed ≥ 0)",
                        c.header
                    )));
                }
                values[k].push(x * c.to_si);
            }
            let t = values[t_idx][values[t_idx].len() - 1];
            if let Some(&prev) = values[t_idx].iter().rev().nth(1)
                && t <= prev
            {
                return Err(fail(format!(
                    "time {} s is not after the previous line's {} s (times must increase)",
                    short(t),
                    short(prev)
                )));
            }
            line_of.push(line);
        }
        if line_of.len() < 2 {
            return Err(IdentifyError::Line {
                file: origin.to_string(),
                line: header_line,
                reason: format!(
                    "a record needs at least 2 data lines after the header, found {}",
                    line_of.len()
                ),
            });
        }
        let take = |role: &Role| -> Option<Vec<f64>> {
            columns
                .iter()
                .position(|c| &c.role == role)
                .map(|k| values[k].clone())
        };
        let time_s = take(&time_col.role).unwrap_or_default();
        if let Err(g) = check_gaps(&time_s) {
            return Err(IdentifyError::Line {
                file: origin.to_string(),
                line: line_of[g.index],
                reason: format!(
                    "after the data line {}, {}: the record has a hole here",
                    line_of[g.index - 1],
                    g.describe()
                ),
            });
        }
        let mut axles: Vec<AxleRecord> = Vec::new();
        for c in &columns {
            let id = match &c.role {
                Role::ShaftSpeed(id) | Role::ShaftTorque(id) => id,
                _ => continue,
            };
            if !axles.iter().any(|a| &a.id == id) {
                axles.push(AxleRecord {
                    id: id.clone(),
                    shaft_speed_radps: take(&Role::ShaftSpeed(id.clone())),
                    shaft_torque_nm: take(&Role::ShaftTorque(id.clone())),
                });
            }
        }
        let record = Record {
            origin: origin.to_string(),
            time_s,
            speed_mps: take(&speed_col.role).unwrap_or_default(),
            grade: take(&Role::Grade),
            brake: take(&Role::Brake),
            axles,
        };
        record.validate()?;
        Ok(record)
    }
}

fn clean_cell(cell: &str) -> &str {
    cell.trim().trim_matches('"').trim()
}

/// "speed [km/h]" → ("speed", "km/h"); "time (s)" → ("time", "s"); "t" → ("t", "").
fn split_unit(cell: &str) -> (&str, &str) {
    match cell.find(['[', '(']) {
        Some(open) => {
            let close = cell[open..]
                .find([']', ')'])
                .map_or(cell.len(), |c| open + c);
            (cell[..open].trim(), cell[open + 1..close].trim())
        }
        None => (cell.trim(), ""),
    }
}

/// Spaces → `_` (ids keep their case; matching lowercases separately).
fn normalise(name: &str) -> String {
    name.split_whitespace().collect::<Vec<_>>().join("_")
}

fn parse_header(
    header: &str,
    delimiter: char,
    line: usize,
    origin: &str,
) -> Result<Vec<Column>, IdentifyError> {
    let mut columns: Vec<Column> = Vec::new();
    for (index, raw) in header.split(delimiter).enumerate() {
        let cell = clean_cell(raw);
        let fail = |reason: String| IdentifyError::Header {
            file: origin.to_string(),
            line,
            column: index + 1,
            header: cell.to_string(),
            reason,
        };
        let (name, unit) = split_unit(cell);
        let name = normalise(name);
        let lower = name.to_lowercase();
        let unit_key: String = unit
            .to_lowercase()
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect();
        let Some((role, to_si)) = classify(&name, &lower, &unit_key).map_err(fail)? else {
            continue; // a column this reader does not use
        };
        if let Some(other) = columns.iter().find(|c| c.role == role) {
            return Err(fail(format!(
                "gives the same signal as column {} ({:?}); keep one",
                other.index + 1,
                other.header
            )));
        }
        columns.push(Column {
            index,
            role,
            to_si,
            header: cell.to_string(),
        });
    }
    Ok(columns)
}

/// The role and SI factor of a header cell (`name` normalised, `lower` lowercased, `unit`
/// lowercased without spaces); `Ok(None)` for a column not used; `Err` for a known signal
/// with a unit that is missing or unknown.
fn classify(name: &str, lower: &str, unit: &str) -> Result<Option<(Role, f64)>, String> {
    let lower_dashed = lower.replace('-', "_");
    // Time.
    let time_by_name = match lower_dashed.as_str() {
        "time" | "t" | "seconds" | "secs" | "cycsecs" | "timestamp" => Some(None),
        "time_s" => Some(Some(1.0)),
        "time_ms" => Some(Some(1e-3)),
        _ => None,
    };
    if let Some(fixed) = time_by_name {
        let by_unit = match unit {
            "" => None,
            "s" | "sec" | "secs" | "seconds" => Some(1.0),
            "ms" => Some(1e-3),
            other => {
                return Err(format!(
                    "unknown time unit {other:?}: write the time in [s] or [ms]"
                ));
            }
        };
        return Ok(Some((Role::Time, by_unit.or(fixed).unwrap_or(1.0))));
    }
    // Vehicle speed.
    let speed_by_name = match lower_dashed.as_str() {
        "speed_kmh" | "speed_kph" | "kmh" | "kph" | "km/h" | "speed_km/h" => Some(Some(KMH_TO_MPS)),
        "speed_mps" | "mps" | "m/s" | "speed_m/s" | "cycmps" => Some(Some(1.0)),
        "speed_mph" | "mph" => Some(Some(MPH_TO_MPS)),
        // Chassis-dyno exports name the roll speed (`Dyno_Spd[mph]` in ANL's D3 data).
        "speed" | "velocity" | "v" | "vehicle_speed" | "speed_vehicle" | "spd" | "dyno_spd"
        | "dyno_speed" | "roll_speed" => Some(None),
        _ => None,
    };
    if let Some(fixed) = speed_by_name {
        let by_unit = match unit {
            "" => None,
            "km/h" | "kph" | "kmh" => Some(KMH_TO_MPS),
            "m/s" | "mps" => Some(1.0),
            "mph" => Some(MPH_TO_MPS),
            other => {
                return Err(format!(
                    "unknown speed unit {other:?}: use [km/h], [kph], [m/s], [mps] or [mph]"
                ));
            }
        };
        return match (by_unit, fixed) {
            (Some(u), Some(f)) if (u - f).abs() > 1e-12 => Err(format!(
                "the name says one speed unit and the brackets another ({unit:?}): keep one"
            )),
            (Some(u), _) | (None, Some(u)) => Ok(Some((Role::Speed, u))),
            (None, None) => Err(
                "a speed column needs a unit: write speed [km/h], speed [m/s] or speed [mph]"
                    .to_string(),
            ),
        };
    }
    // Grade.
    match lower_dashed.as_str() {
        "grade" | "slope" | "cycgrade" => {
            return match unit {
                "" | "-" | "rise/run" | "m/m" => Ok(Some((Role::Grade, 1.0))),
                "%" => Ok(Some((Role::Grade, 0.01))),
                other => Err(format!(
                    "unknown grade unit {other:?}: use [-] (rise/run) or [%]"
                )),
            };
        }
        "grade_pct" | "grade_percent" => return Ok(Some((Role::Grade, 0.01))),
        _ => {}
    }
    // Brake pedal.
    if matches!(lower_dashed.as_str(), "brake" | "brake_pedal") {
        return match unit {
            "" | "-" | "0..1" => Ok(Some((Role::Brake, 1.0))),
            "%" => Ok(Some((Role::Brake, 0.01))),
            other => Err(format!(
                "unknown brake unit {other:?}: use [-] (0..1) or [%]"
            )),
        };
    }
    // Per-axle shaft speed and torque: the prefix is ASCII, so byte offsets in `lower` and
    // `name` agree and the id keeps its case.
    for (prefix, is_speed) in [("shaft_speed_", true), ("shaft_torque_", false)] {
        if !lower.starts_with(prefix) || lower.len() == prefix.len() {
            continue;
        }
        let rest = &name[prefix.len()..];
        let rest_lower = &lower[prefix.len()..];
        let suffixes: &[(&str, f64)] = if is_speed {
            &[("_radps", 1.0), ("_rpm", RPM_TO_RADPS)]
        } else {
            &[("_knm", 1000.0), ("_nm", 1.0)]
        };
        let mut id = rest;
        let mut by_name = None;
        for &(suffix, factor) in suffixes {
            if rest_lower.ends_with(suffix) && rest_lower.len() > suffix.len() {
                id = &rest[..rest.len() - suffix.len()];
                by_name = Some(factor);
                break;
            }
        }
        let by_unit = if unit.is_empty() {
            None
        } else if is_speed {
            Some(match unit {
                "rad/s" | "radps" | "rad/sec" => 1.0,
                "rpm" | "1/min" | "r/min" | "min^-1" | "min-1" => RPM_TO_RADPS,
                other => {
                    return Err(format!(
                        "unknown shaft speed unit {other:?}: use [rad/s] or [rpm]"
                    ));
                }
            })
        } else {
            Some(match unit {
                "n·m" | "nm" | "n*m" | "n.m" | "n-m" | "n⋅m" => 1.0,
                "kn·m" | "knm" | "kn*m" | "kn.m" | "kn⋅m" => 1000.0,
                other => {
                    return Err(format!(
                        "unknown shaft torque unit {other:?}: use [N·m], [Nm] or [kN·m]"
                    ));
                }
            })
        };
        let to_si = match (by_unit, by_name) {
            (Some(u), Some(n)) if (u - n).abs() > 1e-12 => {
                return Err(format!(
                    "the name says one unit and the brackets another ({unit:?}): keep one"
                ));
            }
            (Some(u), _) | (None, Some(u)) => u,
            (None, None) => {
                return Err(if is_speed {
                    format!("a shaft speed needs a unit: write shaft_speed_{id} [rad/s] or [rpm]")
                } else {
                    format!("a shaft torque needs a unit: write shaft_torque_{id} [N·m]")
                });
            }
        };
        let id = id.to_string();
        return Ok(Some((
            if is_speed {
                Role::ShaftSpeed(id)
            } else {
                Role::ShaftTorque(id)
            },
            to_si,
        )));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_split_and_classification() {
        assert_eq!(split_unit("speed [km/h]"), ("speed", "km/h"));
        assert_eq!(split_unit("time (s)"), ("time", "s"));
        assert_eq!(
            classify("shaft_speed_Front", "shaft_speed_front", "rpm").unwrap(),
            Some((Role::ShaftSpeed("Front".into()), RPM_TO_RADPS))
        );
        assert_eq!(
            classify("shaft_torque_rear_nm", "shaft_torque_rear_nm", "").unwrap(),
            Some((Role::ShaftTorque("rear".into()), 1.0))
        );
        assert_eq!(classify("comment", "comment", "").unwrap(), None);
        assert!(classify("speed", "speed", "").is_err());
        assert!(classify("speed", "speed", "knots").is_err());
        assert!(matches!(
            classify("Dyno_Spd", "dyno_spd", "mph"),
            Ok(Some((Role::Speed, u))) if (u - MPH_TO_MPS).abs() < 1e-15
        ));
        assert!(classify("speed_kmh", "speed_kmh", "m/s").is_err());
    }
}
