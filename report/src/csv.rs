//! `hilrig export`: one CSV file per topic, for spreadsheets, pandas, MATLAB and plain scripts.
//!
//! The header convention (also in the README): the first column is `time [s]`, the message's
//! log time (simulated time, exact to 1 ns). Every other column is one JSON field; a field
//! whose name ends in a unit suffix is written as its stem and the unit in brackets —
//! `speed_mps` → `speed [m/s]`, `shaft_torque_nm` → `shaft_torque [N·m]`, `fz_n` → `fz [N]` —
//! and a field without one (`pedal`, `slip`, `tick`, counts and codes) keeps its name. The
//! messages' own `time_s` field is the log time (the logger logs each message at it) and is not
//! repeated. Element `i` of an array field `late_feedback` is column `late_feedback_i`, with the
//! array's unit if its name declares one: element `i` of `unit_power_w` (W) is
//! `unit_power_i [W]`.
//!
//! Cells: numbers in Rust's shortest round-trip form (`0.1`, `6000`; −0 as `0`), an empty cell for a
//! missing or non-finite value (JSON `null`); text quoted as RFC 4180 says (in double quotes
//! when it holds a comma, quote, CR or LF, or starts or ends with a space, inner quotes
//! doubled). Files are UTF-8 (units such as `m/s²`), lines end in `\n`. File names are the topic
//! with `/` as `_` (`/axle/front/command` → `axle_front_command.csv`).

use crate::recording::{Column, Recording, Table, Values, column_unit};
use std::borrow::Cow;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// One written file.
#[derive(Clone, Debug, PartialEq)]
pub struct Exported {
    /// The topic.
    pub topic: String,
    /// The CSV file.
    pub path: PathBuf,
    /// Data rows (one per message).
    pub rows: usize,
    /// Columns, time included.
    pub columns: usize,
}

/// Why an export failed: the file and the reason.
#[derive(Debug, thiserror::Error)]
#[error("cannot write '{path}': {source}")]
pub struct ExportError {
    /// The file or folder.
    pub path: PathBuf,
    /// What the OS said.
    pub source: std::io::Error,
}

/// Header of the log-time column.
pub const TIME_HEADER: &str = "time [s]";

/// The header cell of a field: `speed_mps` → `speed [m/s]`, `pedal` → `pedal`, an array's
/// element `unit_power_w_2` → `unit_power_2 [W]`.
pub fn header(field: &str) -> String {
    match column_unit(field) {
        Some((stem, unit)) => format!("{stem} [{unit}]"),
        None => field.to_string(),
    }
}

/// A cell as RFC 4180 wants it: quoted (inner quotes doubled) when it must be.
pub fn quote(cell: &str) -> Cow<'_, str> {
    let needs =
        cell.contains([',', '"', '\n', '\r']) || cell.starts_with(' ') || cell.ends_with(' ');
    if needs {
        Cow::Owned(format!("\"{}\"", cell.replace('"', "\"\"")))
    } else {
        Cow::Borrowed(cell)
    }
}

/// The file name of a topic: `/axle/front/command` → `axle_front_command.csv`; characters
/// other than letters, digits, `-`, `_` and `.` become `_`.
pub fn file_name(topic: &str) -> String {
    let stem: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let stem = if stem.is_empty() || stem.starts_with('.') {
        format!("topic{stem}")
    } else {
        stem
    };
    format!("{stem}.csv")
}

/// The columns a table exports, with their headers, in order (time first, not included).
fn exported_columns(table: &Table) -> Vec<(String, &Column)> {
    let mut out: Vec<(String, &Column)> = Vec::new();
    for c in &table.columns {
        let h = header(&c.name);
        if h == TIME_HEADER {
            continue; // the messages' own time_s: the log time, already the first column
        }
        let h = if out.iter().any(|(seen, _)| *seen == h) {
            format!("{h} ({})", c.name)
        } else {
            h
        };
        out.push((h, c));
    }
    out
}

/// Writes `table` as CSV.
pub fn write_table(table: &Table, out: &mut impl Write) -> std::io::Result<()> {
    let columns = exported_columns(table);
    out.write_all(TIME_HEADER.as_bytes())?;
    for (h, _) in &columns {
        out.write_all(b",")?;
        out.write_all(quote(h).as_bytes())?;
    }
    out.write_all(b"\n")?;
    let mut line = String::with_capacity(512);
    for row in 0..table.len() {
        line.clear();
        write_time(&mut line, table.log_time_ns[row]);
        for (_, c) in &columns {
            line.push(',');
            match &c.values {
                Values::Number(v) => {
                    let x = v[row];
                    use std::fmt::Write as _;
                    if x == 0.0 {
                        line.push('0'); // also -0
                    } else if x.fract() == 0.0 && x.abs() < 1e15 {
                        // ticks, counts, codes: the same text, without float formatting
                        let _ = write!(line, "{}", x as i64);
                    } else if x.is_finite() {
                        let _ = write!(line, "{x}");
                    }
                }
                Values::Text(v) => line.push_str(&quote(&v[row])),
            }
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}

/// ns → s as exact decimal text: `1500000` → `0.0015`, `6000000000` → `6`.
fn write_time(out: &mut String, ns: u64) {
    use std::fmt::Write as _;
    let (s, frac) = (ns / 1_000_000_000, ns % 1_000_000_000);
    if frac == 0 {
        let _ = write!(out, "{s}");
    } else {
        let digits = format!("{frac:09}");
        let _ = write!(out, "{s}.{}", digits.trim_end_matches('0'));
    }
}

/// Writes one CSV per table of `rec` into `dir` (created if needed), and `metadata.json` with
/// the recording's metadata records (config text, dropped samples). Returns the CSV files in
/// topic order.
pub fn export(rec: &Recording, dir: &Path) -> Result<Vec<Exported>, ExportError> {
    std::fs::create_dir_all(dir).map_err(|source| ExportError {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written: Vec<Exported> = Vec::new();
    for table in &rec.tables {
        let mut name = file_name(&table.topic);
        // Two topics that map to one name (`/a_b` and `/a/b`) get a number.
        let mut n = 2;
        while written
            .iter()
            .any(|e| e.path.file_name() == Some(std::ffi::OsStr::new(&name)))
        {
            name = format!(
                "{}_{n}.csv",
                file_name(&table.topic).trim_end_matches(".csv")
            );
            n += 1;
        }
        let path = dir.join(&name);
        let fail = |source| ExportError {
            path: path.clone(),
            source,
        };
        let file = std::fs::File::create(&path).map_err(fail)?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        write_table(table, &mut out).map_err(fail)?;
        out.flush().map_err(fail)?;
        written.push(Exported {
            topic: table.topic.clone(),
            path: path.clone(),
            rows: table.len(),
            columns: 1 + exported_columns(table).len(),
        });
    }
    let meta_path = dir.join("metadata.json");
    let meta = serde_json::json!({
        "recording": rec.path.display().to_string(),
        "complete": !rec.truncated(),
        "end": match &rec.end {
            crate::recording::FileEnd::Complete => "complete".to_string(),
            crate::recording::FileEnd::Truncated { at_byte, reason } => {
                format!("truncated at byte {at_byte}: {reason}")
            }
            crate::recording::FileEnd::Corrupt(d) => format!(
                "corrupt from byte {}: {}; salvaged, {} damaged region(s) of {} bytes skipped",
                d.at_byte, d.reason, rec.skipped.regions, rec.skipped.bytes
            ),
        },
        "metadata": rec.metadata,
        "topics": written.iter().map(|e| serde_json::json!({
            "topic": e.topic,
            "file": e.path.file_name().map(|f| f.to_string_lossy().into_owned()),
            "rows": e.rows,
        })).collect::<Vec<_>>(),
    });
    let text = serde_json::to_string_pretty(&meta).unwrap_or_default() + "\n";
    std::fs::write(&meta_path, text).map_err(|source| ExportError {
        path: meta_path.clone(),
        source,
    })?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headers_carry_units_from_the_field_names() {
        assert_eq!(header("speed_mps"), "speed [m/s]");
        assert_eq!(header("shaft_torque_nm"), "shaft_torque [N·m]");
        assert_eq!(header("shaft_accel_radps2"), "shaft_accel [rad/s²]");
        assert_eq!(header("fz_n"), "fz [N]");
        assert_eq!(header("wake_lateness_max_ns"), "wake_lateness_max [ns]");
        assert_eq!(header("pedal"), "pedal");
        assert_eq!(header("late_feedback_3"), "late_feedback_3");
        assert_eq!(header("dc_link_voltage_v"), "dc_link_voltage [V]");
        assert_eq!(header("unit_power_w_3"), "unit_power_3 [W]");
        assert_eq!(header("storage_soc"), "storage_soc");
    }

    #[test]
    fn cells_are_quoted_only_when_needed() {
        assert_eq!(quote("plain"), "plain");
        assert_eq!(quote(""), "");
        assert_eq!(quote("a,b"), "\"a,b\"");
        assert_eq!(quote("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(quote("two\nlines"), "\"two\nlines\"");
        assert_eq!(quote("cr\r"), "\"cr\r\"");
        assert_eq!(quote(" lead"), "\" lead\"");
        assert_eq!(quote("N·m"), "N·m");
    }

    #[test]
    fn file_names_are_safe() {
        use hilrig_ipc_schema::recording::topic;
        assert_eq!(file_name(topic::PLANT_STATE), "plant_state.csv");
        assert_eq!(
            file_name(&topic::axle_command("front")),
            "axle_front_command.csv"
        );
        assert_eq!(file_name("/we ird/..\\x"), "we_ird_.._x.csv");
        assert_eq!(file_name("/"), "topic.csv");
        assert_eq!(file_name("/.hidden"), "topic.hidden.csv");
    }

    #[test]
    fn numbers_print_as_they_parse_back() {
        let mut table = crate::recording::Table::for_tests("/t", &["x"]);
        let values = [
            0.0,
            -0.0,
            6000.0,
            -3.0,
            0.1 + 0.2,
            1e-20,
            -123456.789,
            f64::NAN,
            9.87654321e14,
            1.5e15,
        ];
        table.push_numbers_for_tests(&values);
        let mut out = Vec::new();
        write_table(&table, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        let cells: Vec<&str> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap())
            .collect();
        assert_eq!(cells[0], "0");
        assert_eq!(cells[1], "0");
        assert_eq!(cells[2], "6000");
        assert_eq!(cells[3], "-3");
        assert_eq!(cells[7], "");
        for (cell, v) in cells.iter().zip(values) {
            if v.is_finite() {
                assert_eq!(cell.parse::<f64>().unwrap(), v, "{cell}");
            }
        }
    }

    #[test]
    fn time_is_exact_decimal_seconds() {
        for (ns, text) in [
            (0u64, "0"),
            (1_000_000, "0.001"),
            (1_500_000, "0.0015"),
            (6_000_000_000, "6"),
            (190_123_456_789, "190.123456789"),
        ] {
            let mut s = String::new();
            write_time(&mut s, ns);
            assert_eq!(s, text);
        }
    }
}
