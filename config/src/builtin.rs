//! What ships inside the crate: the built-in rigs (`builtin:NAME`), the built-in DBC files
//! (`dbc = "builtin:NAME"`) and the energy presets (`[energy] preset`), each by name.

use hilrig_model::energy::EnergyParams;

/// Built-in rigs, by name: what `builtin:NAME` loads. The files are also under `config/rigs/`.
pub const BUILTIN_RIGS: &[(&str, &str)] = &[
    ("awd-car", include_str!("../rigs/awd-car.toml")),
    ("truck-6x6", include_str!("../rigs/truck-6x6.toml")),
    (
        "awd-car-induction",
        include_str!("../rigs/awd-car-induction.toml"),
    ),
    ("awd-car-can", include_str!("../rigs/awd-car-can.toml")),
    (
        "truck-6x6-energy",
        include_str!("../rigs/truck-6x6-energy.toml"),
    ),
    (
        "mining-dump-truck",
        include_str!("../rigs/mining-dump-truck.toml"),
    ),
];

/// DBC files shipped with hilrig, by name: what `dbc = "builtin:NAME"` loads. The files are
/// under `config/dbc/`.
pub const BUILTIN_DBCS: &[(&str, &str)] =
    &[("hilrig-stand", include_str!("../dbc/hilrig-stand.dbc"))];

/// Builds a preset's parameters.
pub type EnergyPreset = fn() -> EnergyParams;

/// The presets `[energy] preset` names, by name, as in [`hilrig_model::energy::presets`].
pub const ENERGY_PRESETS: &[(&str, EnergyPreset)] = &[
    ("truck_6x6", EnergyParams::truck_6x6),
    ("truck_6x6_hybrid", EnergyParams::truck_6x6_hybrid),
    ("mining_dump_truck", EnergyParams::mining_dump_truck),
];
