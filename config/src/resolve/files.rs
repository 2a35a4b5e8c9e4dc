//! Files and tables a rig file names: paths relative to the config's folder, texts read with
//! the key that named them in the error, and inline tables of numbers.

use crate::resolve::check::Check;
use std::path::{Path, PathBuf};

/// A path from the config: relative paths resolve from the config file's folder.
pub(crate) fn config_path(word: &str, dir: Option<&Path>) -> PathBuf {
    match dir {
        Some(d) if Path::new(word).is_relative() => d.join(word),
        _ => Path::new(word).to_path_buf(),
    }
}

/// A TOML number (integer or float) as f64.
fn toml_number(value: &toml::Value) -> Option<f64> {
    match value {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}

/// An inline table of rows of `width` numbers, e.g. `[[0, 0], [100, 0.05]]`; errors name
/// `key[row]` and say what a row must hold (`row_doc`).
pub(crate) fn inline_rows(
    c: &mut Check,
    key: &str,
    rows: &[toml::Value],
    width: usize,
    row_doc: &str,
) -> Option<Vec<Vec<f64>>> {
    let mut out = Vec::with_capacity(rows.len());
    for (i, row) in rows.iter().enumerate() {
        let numbers: Option<Vec<f64>> = match row {
            toml::Value::Array(items) if items.len() == width => {
                items.iter().map(toml_number).collect()
            }
            _ => None,
        };
        match numbers {
            Some(n) => out.push(n),
            None => {
                c.fail(
                    &format!("{key}[{i}]"),
                    format!("each row must be {row_doc}, got {row}"),
                );
                return None;
            }
        }
    }
    Some(out)
}

/// Reads a text file named by config key `key`; the error names the key and the resolved path.
pub(crate) fn read_config_file(
    c: &mut Check,
    key: &str,
    word: &str,
    dir: Option<&Path>,
) -> Option<(String, String)> {
    let path = config_path(word, dir);
    match std::fs::read_to_string(&path) {
        Ok(text) => Some((path.display().to_string(), text)),
        Err(e) => {
            c.fail(
                key,
                format!(
                    "cannot read '{}': {e} (relative paths resolve from the config file's folder)",
                    path.display()
                ),
            );
            None
        }
    }
}
