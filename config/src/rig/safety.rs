//! What the plant supervises and how it reacts: `[safety]` and `[[limit]]`.
//!
//! Test-bed practice (every channel has warn and shutdown levels, a delay and a reaction) in
//! hilrig's words. A *channel* is one recorded signal, named as in the recording:
//! `plant.speed_mps`, `axle.<axle id>.slip`, `unit.<unit id>.shaft_torque_nm`, … A *reaction*
//! is what the plant does when a shutdown level has been exceeded for the limit's delay.
//!
//! The plausibility checks of every unit's answer (finite, within the unit's torque and speed
//! limits, the tick it answers) are not limits: they are always on, and what the plant does
//! with an answer that fails them is [`Safety::invalid_feedback`].

use crate::defaults;

/// What the plant does when a fault or a shutdown level asks it to stop the rig.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reaction {
    /// Record a warning event; the run goes on.
    Warn,
    /// Controlled stop: every unit's torque request 0, the virtual vehicle braked at
    /// [`Safety::stop_decel_mps2`] so the dyno speed setpoints ramp down; then the rig stops
    /// (state `fault`). Config word `"controlled_stop"`.
    ControlledStop,
    /// Immediate torque-off (e-stop): the rig goes to `fault` at once and every unit brings its
    /// stand to its safe state by itself. Config word `"torque_off"`.
    TorqueOff,
}

impl Reaction {
    /// The config word.
    pub const fn name(self) -> &'static str {
        match self {
            Reaction::Warn => "warn",
            Reaction::ControlledStop => "controlled_stop",
            Reaction::TorqueOff => "torque_off",
        }
    }

    /// Parses a config word.
    pub fn parse(word: &str) -> Option<Reaction> {
        match word {
            "warn" => Some(Reaction::Warn),
            "controlled_stop" => Some(Reaction::ControlledStop),
            "torque_off" => Some(Reaction::TorqueOff),
            _ => None,
        }
    }
}

/// What happens to a unit answer that fails the plausibility checks (non-finite, beyond the
/// unit's torque or speed limit, or answering a tick from the past or the future). Such an
/// answer is never integrated: the plant keeps the last valid one, counts the rejection, and …
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InvalidFeedback {
    /// … faults the rig with a controlled stop at the first one (default). Config `"fault"`.
    Fault,
    /// … goes on; the staleness budget still faults a unit that never answers validly.
    /// Config `"reject"`.
    Reject,
}

/// `[safety]`: reactions of the plant.
#[derive(Clone, Debug, PartialEq)]
pub struct Safety {
    /// Deceleration of the virtual vehicle in a controlled stop, m/s² (> 0; default 3).
    pub stop_decel_mps2: f64,
    /// Longest controlled stop; then torque-off, s (default 10).
    pub stop_timeout_s: f64,
    /// What an implausible unit answer does (default [`InvalidFeedback::Fault`]).
    pub invalid_feedback: InvalidFeedback,
    /// Reaction to a unit whose answers stay missing beyond the staleness budget (realtime) or
    /// the lockstep timeout (default [`Reaction::ControlledStop`]; `Warn` is refused: a unit
    /// that does not answer cannot be ignored).
    pub on_unit_lost: Reaction,
}

impl Default for Safety {
    fn default() -> Self {
        Self {
            stop_decel_mps2: defaults::STOP_DECEL_MPS2,
            stop_timeout_s: defaults::STOP_TIMEOUT_S,
            invalid_feedback: InvalidFeedback::Fault,
            on_unit_lost: Reaction::ControlledStop,
        }
    }
}

/// A vehicle-level channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VehicleChannel {
    /// `plant.speed_mps`
    SpeedMps,
    /// `plant.accel_mps2`
    AccelMps2,
}

/// A channel of one axle's virtual wheel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AxleChannel {
    /// `axle.<id>.slip`, dimensionless
    Slip,
    /// `axle.<id>.fz_n`, normal load, N
    FzN,
    /// `axle.<id>.omega_radps`, wheel speed, rad/s
    OmegaRadps,
    /// `axle.<id>.shaft_speed_setpoint_radps`
    ShaftSpeedSetpointRadps,
}

/// A channel of one unit's answer (as the plant accepted it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnitChannel {
    /// `unit.<id>.shaft_torque_nm`
    ShaftTorqueNm,
    /// `unit.<id>.shaft_speed_radps`
    ShaftSpeedRadps,
    /// `unit.<id>.shaft_accel_radps2`
    ShaftAccelRadps2,
    /// `unit.<id>.dyno_torque_nm`
    DynoTorqueNm,
    /// `unit.<id>.pu_torque_nm`
    PuTorqueNm,
    /// `unit.<id>.speed_error_radps`: measured shaft speed − the setpoint it tracked
    SpeedErrorRadps,
    /// `unit.<id>.electrical_power_w`: the unit's DC power, W, positive drawn (NaN when the
    /// unit does not measure it)
    ElectricalPowerW,
    /// `unit.<id>.shaft_power_w`: measured shaft torque × shaft speed, W, positive driving
    ShaftPowerW,
    /// `unit.<id>.efficiency`: the unit's own torque (`pu_torque_nm`) × shaft speed over its
    /// DC power when motoring, DC power over it when generating; dimensionless, NaN below
    /// 1 W either way or without a DC power. The unit's torque, not the sensor's: the bearing
    /// friction on the sensor's unit side is the stand's, not the unit's.
    Efficiency,
}

/// Which signal a [`Limit`] watches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// A vehicle signal.
    Vehicle(VehicleChannel),
    /// A signal of axle `axle` (index into `Rig::axles`).
    Axle {
        /// Index into `Rig::axles`.
        axle: usize,
        /// Which signal.
        field: AxleChannel,
    },
    /// A signal of unit `unit` (index into `Rig::units`).
    Unit {
        /// Index into `Rig::units`.
        unit: usize,
        /// Which signal.
        field: UnitChannel,
    },
}

/// `[[limit]]`: warn and shutdown levels on one channel.
///
/// Each level is optional; `low` levels trip below, `high` levels above. A warn level records
/// an event when crossed; a shutdown level that stays crossed for `delay_s` runs `reaction`.
#[derive(Clone, Debug, PartialEq)]
pub struct Limit {
    /// The channel name as written (for messages and events).
    pub name: String,
    /// The channel, resolved.
    pub channel: Channel,
    /// Warn below, in the channel's unit.
    pub warn_low: Option<f64>,
    /// Warn above.
    pub warn_high: Option<f64>,
    /// Shutdown below.
    pub shutdown_low: Option<f64>,
    /// Shutdown above.
    pub shutdown_high: Option<f64>,
    /// How long a shutdown level must stay crossed before the reaction, s (default 0: the
    /// first sample).
    pub delay_s: f64,
    /// What a shutdown does (default [`Reaction::ControlledStop`]).
    pub reaction: Reaction,
}

impl InvalidFeedback {
    /// The config word.
    pub const fn name(self) -> &'static str {
        match self {
            InvalidFeedback::Fault => "fault",
            InvalidFeedback::Reject => "reject",
        }
    }

    /// Parses a config word.
    pub fn parse(word: &str) -> Option<InvalidFeedback> {
        match word {
            "fault" => Some(InvalidFeedback::Fault),
            "reject" => Some(InvalidFeedback::Reject),
            _ => None,
        }
    }
}

impl VehicleChannel {
    /// Every vehicle channel.
    pub const ALL: [VehicleChannel; 2] = [VehicleChannel::SpeedMps, VehicleChannel::AccelMps2];

    /// The field name (after `plant.`).
    pub const fn name(self) -> &'static str {
        match self {
            VehicleChannel::SpeedMps => "speed_mps",
            VehicleChannel::AccelMps2 => "accel_mps2",
        }
    }

    /// Parses a field name.
    pub fn parse(field: &str) -> Option<VehicleChannel> {
        Self::ALL.into_iter().find(|c| c.name() == field)
    }
}

impl AxleChannel {
    /// Every axle channel.
    pub const ALL: [AxleChannel; 4] = [
        AxleChannel::Slip,
        AxleChannel::FzN,
        AxleChannel::OmegaRadps,
        AxleChannel::ShaftSpeedSetpointRadps,
    ];

    /// The field name (after `axle.<id>.`).
    pub const fn name(self) -> &'static str {
        match self {
            AxleChannel::Slip => "slip",
            AxleChannel::FzN => "fz_n",
            AxleChannel::OmegaRadps => "omega_radps",
            AxleChannel::ShaftSpeedSetpointRadps => "shaft_speed_setpoint_radps",
        }
    }

    /// Parses a field name.
    pub fn parse(field: &str) -> Option<AxleChannel> {
        Self::ALL.into_iter().find(|c| c.name() == field)
    }
}

impl UnitChannel {
    /// Every unit channel.
    pub const ALL: [UnitChannel; 9] = [
        UnitChannel::ShaftTorqueNm,
        UnitChannel::ShaftSpeedRadps,
        UnitChannel::ShaftAccelRadps2,
        UnitChannel::DynoTorqueNm,
        UnitChannel::PuTorqueNm,
        UnitChannel::SpeedErrorRadps,
        UnitChannel::ElectricalPowerW,
        UnitChannel::ShaftPowerW,
        UnitChannel::Efficiency,
    ];

    /// The field name (after `unit.<id>.`).
    pub const fn name(self) -> &'static str {
        match self {
            UnitChannel::ShaftTorqueNm => "shaft_torque_nm",
            UnitChannel::ShaftSpeedRadps => "shaft_speed_radps",
            UnitChannel::ShaftAccelRadps2 => "shaft_accel_radps2",
            UnitChannel::DynoTorqueNm => "dyno_torque_nm",
            UnitChannel::PuTorqueNm => "pu_torque_nm",
            UnitChannel::SpeedErrorRadps => "speed_error_radps",
            UnitChannel::ElectricalPowerW => "electrical_power_w",
            UnitChannel::ShaftPowerW => "shaft_power_w",
            UnitChannel::Efficiency => "efficiency",
        }
    }

    /// Parses a field name.
    pub fn parse(field: &str) -> Option<UnitChannel> {
        Self::ALL.into_iter().find(|c| c.name() == field)
    }
}

/// Resolves a channel name (`plant.speed_mps`, `axle.rear.slip`, `unit.front.shaft_torque_nm`)
/// against the rig's axle and unit ids, in config order: the indices are those of
/// `Rig::axles` and `Rig::units`. The error says what is wrong and what exists.
pub fn parse_channel(name: &str, axle_ids: &[&str], unit_ids: &[&str]) -> Result<Channel, String> {
    let plant: Vec<&str> = VehicleChannel::ALL.map(VehicleChannel::name).to_vec();
    let axle: Vec<&str> = AxleChannel::ALL.map(AxleChannel::name).to_vec();
    let unit: Vec<&str> = UnitChannel::ALL.map(UnitChannel::name).to_vec();
    // Ids are letters, digits, '-' and '_': a '.' only separates.
    let parts: Vec<&str> = name.split('.').collect();
    // "; did you mean 'NAME'?" with part `at` of the name replaced by the known word nearest it.
    let hint = |at: usize, known: &[&str]| {
        parts
            .get(at)
            .and_then(|word| crate::error::closest(word, known))
            .map_or(String::new(), |near| {
                let mut fixed = parts.clone();
                fixed[at] = near;
                format!("; did you mean '{}'?", fixed.join("."))
            })
    };
    // Index and field of an `axle.<id>.<field>` or `unit.<id>.<field>` name.
    let member = |group: &str, ids: &[&str], known: &[&str]| -> Result<(usize, String), String> {
        let [_, id, field] = parts[..] else {
            return Err(format!(
                "'{name}' is not a channel: {group} channels are {group}.<{group} id>.<field>, \
                 field one of {}",
                known.join(", ")
            ));
        };
        let Some(index) = ids.iter().position(|i| *i == id) else {
            return Err(format!(
                "'{name}' names {group} '{id}', but no [[{group}]] has that id ({group}s: {}){}",
                if ids.is_empty() {
                    "none".to_string()
                } else {
                    ids.join(", ")
                },
                hint(1, ids)
            ));
        };
        if !known.contains(&field) {
            return Err(format!(
                "'{name}': {group} '{id}' has no channel '{field}' ({group} channels: {}){}",
                known.join(", "),
                hint(2, known)
            ));
        }
        Ok((index, field.to_string()))
    };
    match parts[0] {
        "plant" => match parts[..] {
            [_, field] if VehicleChannel::parse(field).is_some() => Ok(Channel::Vehicle(
                VehicleChannel::parse(field).expect("checked"),
            )),
            _ => Err(format!(
                "'{name}' is not a plant channel: use {}{}",
                plant
                    .iter()
                    .map(|f| format!("plant.{f}"))
                    .collect::<Vec<_>>()
                    .join(" or "),
                if parts.len() == 2 {
                    hint(1, &plant)
                } else {
                    String::new()
                }
            )),
        },
        "axle" => {
            let (axle_index, field) = member("axle", axle_ids, &axle)?;
            Ok(Channel::Axle {
                axle: axle_index,
                field: AxleChannel::parse(&field).expect("checked"),
            })
        }
        "unit" => {
            let (unit_index, field) = member("unit", unit_ids, &unit)?;
            Ok(Channel::Unit {
                unit: unit_index,
                field: UnitChannel::parse(&field).expect("checked"),
            })
        }
        _ => Err(format!(
            "'{name}' is not a channel: use plant.<field> ({}), axle.<axle id>.<field> ({}) or \
             unit.<unit id>.<field> ({}){}",
            plant.join(", "),
            axle.join(", "),
            unit.join(", "),
            hint(0, &["plant", "axle", "unit"])
        )),
    }
}
