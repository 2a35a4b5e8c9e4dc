//! The plans that come with hilrig (`builtin:NAME`), each a real procedure: their files are in
//! `plan/plans/`, compiled into the binary so a user's install has them.

use std::path::Path;

/// Every built-in plan's name.
pub const BUILTIN_NAMES: &[&str] = &[
    "road-load-derivation",
    "grade-modes",
    "dyno-response",
    "efficiency-map",
];

/// The text of built-in plan `name`.
pub fn builtin(name: &str) -> Option<&'static str> {
    Some(match name {
        "road-load-derivation" => include_str!("../plans/road-load-derivation.toml"),
        "grade-modes" => include_str!("../plans/grade-modes.toml"),
        "dyno-response" => include_str!("../plans/dyno-response.toml"),
        "efficiency-map" => include_str!("../plans/efficiency-map.toml"),
        _ => return None,
    })
}

/// The text of the plan `spec` names: `builtin:NAME`, or a file.
pub fn read(spec: &Path) -> std::io::Result<String> {
    match spec.to_str().and_then(|s| s.strip_prefix("builtin:")) {
        Some(name) => builtin(name).map(str::to_string).ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "no built-in plan of that name (there are: {})",
                    BUILTIN_NAMES.join(", ")
                ),
            )
        }),
        None => std::fs::read_to_string(spec),
    }
}
