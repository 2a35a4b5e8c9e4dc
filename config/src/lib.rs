//! The rig description: one TOML file that every process of a rig loads.
//!
//! Why one file for all: the plant, each dyno and each logger are separate processes, maybe on
//! different cores or started by different people. They only work together when they agree on the
//! rig, so each loads the same file, and the plant refuses units whose [`Source::hash`] differs.
//!
//! Two stages, as ripgrep does with its flags: [`raw`] mirrors the TOML exactly (serde, unknown
//! keys rejected); [`load`] validates it once and resolves it into a [`Rig`] whose parts are the
//! model's and the stand's own parameter types. Validation collects every problem it finds, each
//! naming the file, the key and the reason ([`ConfigError`]), so a user fixes a file in one pass.
//!
//! ```
//! let rig = hilrig_config::load("builtin:awd-car").unwrap();
//! assert_eq!(rig.axles.len(), 2);
//! assert_eq!(rig.units.len(), 2);
//! ```
//!
//! Where things are: the resolved types live in `rig/` (all re-exported here), the checks in
//! `resolve/` (one file per section), every value a file may leave out in [`defaults`], the
//! file as written in [`raw`], and what ships inside the crate (rigs, DBCs, energy presets) in
//! `builtin.rs`.

#![warn(missing_docs)]

mod builtin;
pub mod defaults;
mod error;
pub mod quote;
pub mod raw;
mod resolve;
mod rig;

pub use builtin::{BUILTIN_DBCS, BUILTIN_RIGS, ENERGY_PRESETS, EnergyPreset};
// The names other crates know these defaults by.
pub use defaults::{
    LOCKSTEP_YIELD_US as DEFAULT_LOCKSTEP_YIELD_US, READING_TIMEOUT_S as DEFAULT_READING_TIMEOUT_S,
    RIG as DEFAULT_RIG,
};
pub use error::{ConfigError, ConfigErrors, line_col};
pub use resolve::{HostAddresses, check_credential_files, listen_addresses};
pub use rig::*;

use std::path::Path;

/// 64-bit FNV-1a of the config text: equal text, equal hash, on every machine and build.
pub fn config_hash(text: &str) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in text.as_bytes() {
        hash ^= u64::from(*byte);
        hash = hash.wrapping_mul(0x0100_0000_01b3);
    }
    hash
}

/// Loads and validates a rig: `spec` is a file path or `builtin:NAME`.
pub fn load(spec: &str) -> Result<Rig, ConfigErrors> {
    if let Some(name) = spec.strip_prefix("builtin:") {
        let Some((_, text)) = BUILTIN_RIGS.iter().find(|(n, _)| *n == name) else {
            let names: Vec<&str> = BUILTIN_RIGS.iter().map(|(n, _)| *n).collect();
            return Err(ConfigError::new(
                spec,
                "",
                format!(
                    "no built-in rig named '{name}' (built-in: {})",
                    names.join(", ")
                ),
            )
            .into());
        };
        return parse(text, spec, None);
    }
    let path = Path::new(spec);
    let text = std::fs::read_to_string(path)
        .map_err(|e| ConfigError::new(spec, "", format!("cannot read the file: {e}")))?;
    let dir = path.parent().map(|p| {
        if p.as_os_str().is_empty() {
            Path::new(".").to_path_buf()
        } else {
            p.to_path_buf()
        }
    });
    parse(&text, spec, dir.as_deref())
}

/// Parses and validates config `text`; `label` names it in errors; relative paths in it resolve
/// from `dir` (None: only built-in cycles may be used).
pub fn parse(text: &str, label: &str, dir: Option<&Path>) -> Result<Rig, ConfigErrors> {
    let raw: raw::RawRig =
        toml::from_str(text).map_err(|e| ConfigError::from_toml(label, text, &e))?;
    resolve::resolve(raw, text, label, dir)
}
