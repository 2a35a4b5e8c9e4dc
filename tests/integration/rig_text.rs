//! Edits of rig TOML text that both the integration tests and the benches make (the benches
//! include this file with `#[path]`).

/// `config` with every simulated-stand unit virtual: `backend = "virtual"` and no
/// `[unit.dyno]` tables (a virtual unit has no stand, and the config refuses them).
pub fn all_virtual(config: &str) -> String {
    let mut out = Vec::new();
    let mut in_dyno = false;
    let config = config.replace("backend = \"sim\"", "backend = \"virtual\"");
    for line in config.lines() {
        if line.starts_with("[unit.dyno]") {
            in_dyno = true;
            continue;
        }
        if in_dyno && (line.trim().is_empty() || line.starts_with('[')) {
            in_dyno = false;
        }
        if !in_dyno {
            out.push(line);
        }
    }
    out.join("\n") + "\n"
}
