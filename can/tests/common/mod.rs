//! Shared test fixtures: the example DBC and a mapping for it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use hilrig_can::{CanMapping, Database, StandInterface};

pub fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data")
}

/// The example DBC, parsed once per test binary.
pub fn stand_db() -> Database {
    static DB: std::sync::OnceLock<Database> = std::sync::OnceLock::new();
    DB.get_or_init(|| Database::load(&data_dir().join("stand.dbc")).expect("example DBC loads"))
        .clone()
}

/// The example unit mapping, as a config would write it.
pub const MAPPING_TOML: &str = r#"
dbc = "stand.dbc"
dyno_speed_setpoint = { message = "DYNO_CMD", signal = "DynoSpeedSetpoint" }
dyno_torque_setpoint = { message = "DYNO_CMD", signal = "DynoTorqueSetpoint" }
dyno_mode = { message = "DYNO_CMD", signal = "DynoMode" }
dyno_mode_speed_value = 1
dyno_mode_torque_value = 2
dyno_mode_standby_value = 0
pu_torque_request = { message = "INV_CMD", signal = "InvTorqueRequest" }
alive_counters = [
    { message = "DYNO_CMD", signal = "DynoCmdCounter" },
    { message = "INV_CMD", signal = "InvCmdCounter" },
]
command_constants = [{ message = "INV_CMD", signal = "InvEnable", value = 1 }]
torque_sensor = { message = "FLANGE_DATA", signal = "FlangeTorque" }
shaft_speed = { message = "FLANGE_DATA", signal = "FlangeSpeed" }
dyno_torque = { message = "DYNO_STATUS", signal = "DynoTorque" }
dyno_status = { message = "DYNO_STATUS", signal = "DynoStatusBits" }
dyno_fault = { message = "DYNO_STATUS", signal = "DynoFaultBits" }
pu_fault = { message = "INV_STATUS", signal = "InvFaultBits" }
"#;

pub fn mapping() -> CanMapping {
    toml::from_str(MAPPING_TOML).expect("mapping parses")
}

/// A fresh stand interface for the example mapping (resolved once per test binary).
pub fn stand() -> StandInterface {
    static STAND: std::sync::OnceLock<StandInterface> = std::sync::OnceLock::new();
    STAND
        .get_or_init(|| StandInterface::load(&mapping(), &data_dir()).expect("mapping resolves"))
        .clone()
}

/// In-range value nearest 0 for every signal of message `index`.
pub fn neutral_values(db: &Database, index: usize) -> Vec<f64> {
    db.messages()[index]
        .signals()
        .iter()
        .map(|s| 0f64.clamp(s.min(), s.max()))
        .collect()
}
