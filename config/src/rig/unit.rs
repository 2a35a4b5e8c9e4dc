//! A unit — one power unit on a stand, or stepped inside the plant — resolved: its backend,
//! how its dyno process runs, and the limits the plant checks its answers against.

use crate::rig::{ParseWordError, Realtime};
use hilrig_model::AxleCoupling;
use hilrig_stand::{DynoMode, PowerUnitParams, StandParams};
use std::fmt;
use std::str::FromStr;

/// How a unit's stand is realised.
// Resolved once per process for a handful of units: the variants' size difference is of no
// consequence, and unboxed variants keep `match` on them plain.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum Backend {
    /// A simulated stand inside the dyno process.
    Sim(StandParams),
    /// A stand reached over CAN (`backend = "can"`, `[unit.can]`).
    Can(CanUnit),
    /// No stand: the plant runs the power unit's model inside its own tick
    /// (`backend = "virtual"`), the same model a simulated stand holds, at the speed the
    /// virtual wheel imposes. No dyno process runs for it.
    Virtual(hilrig_stand::VirtualUnitParams),
}

impl Backend {
    /// The power unit's characteristic and rotor, whatever the backend.
    pub fn power_unit(&self) -> &PowerUnitParams {
        match self {
            Backend::Sim(stand) => &stand.power_unit,
            Backend::Can(can) => &can.power_unit,
            Backend::Virtual(v) => &v.power_unit,
        }
    }
}

/// A `backend = "can"` unit: how its dyno process reaches the stand and what the frames mean.
#[derive(Clone, Debug, PartialEq)]
pub struct CanUnit {
    /// The power unit as the dyno process needs it: the speed characteristic that maps the
    /// plant's pedal and regen to the torque request it sends
    /// ([`PowerUnitParams::torque_request_nm`]), and the rotor inertia ahead of the shaft
    /// sensor (the plant's inertia compensation). With `interface = "sim"` it is also the
    /// simulated stand's power unit.
    pub power_unit: PowerUnitParams,
    /// Where the frames go.
    pub interface: CanInterface,
    /// Readings older than this fault the unit (safe state), s.
    pub reading_timeout_s: f64,
    /// Which DBC signal carries which command and reading. `mapping.dbc` is the resolved
    /// path, or `builtin:NAME`; the text itself is in [`Self::dbc`].
    pub mapping: hilrig_can::CanMapping,
    /// The DBC as it was validated at config time, so every process parses the same text.
    pub dbc: DbcSource,
}

/// The text of a DBC and where it came from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DbcSource {
    /// The resolved path, or `builtin:NAME`.
    pub label: String,
    /// The file's text.
    pub text: String,
}

/// The CAN interface of a unit.
// Resolved once per process: the variants' size difference is of no consequence (as for
// `Backend`).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum CanInterface {
    /// `interface = "sim"`: a simulated stand inside the dyno process, behind an in-memory
    /// loopback, decoding the same command frames and sending the same reading frames as a
    /// real stand would. Stepped inside the dyno's tick, so lockstep runs stay repeatable.
    Sim {
        /// The simulated stand, from the unit's stand keys (as for `backend = "sim"`).
        stand: StandParams,
        /// Send a malformed frame every this many stand steps (fault-injection tests).
        inject_bad_frames_every: Option<u64>,
    },
    /// A SocketCAN interface, e.g. `can0` or `vcan0`: a physical stand, in real time.
    SocketCan {
        /// Interface name.
        name: String,
    },
}

impl CanUnit {
    /// The interface name as configured (`"sim"` for the simulated stand).
    pub fn interface_name(&self) -> &str {
        match &self.interface {
            CanInterface::Sim { .. } => "sim",
            CanInterface::SocketCan { name } => name,
        }
    }

    /// The stand interface (DBC parsed from [`Self::dbc`], mapping resolved). Parses and
    /// allocates: call at start-up. Cannot fail for a unit from [`crate::load`], which made
    /// the same call; the error is kept for units built by hand.
    pub fn stand_interface(&self) -> Result<hilrig_can::StandInterface, hilrig_can::SetupError> {
        let db = hilrig_can::Database::from_dbc_text(&self.dbc.text, &self.mapping.dbc)?;
        hilrig_can::StandInterface::new(&self.mapping, db)
    }
}

/// How a unit waits for the plant's commands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UnitWake {
    /// Block on the tick event.
    #[default]
    Event,
    /// Spin on the command subscriber (for isolated cores).
    BusyPoll,
}

impl UnitWake {
    /// The config word: `event` or `busy_poll`.
    pub const fn as_str(self) -> &'static str {
        match self {
            UnitWake::Event => "event",
            UnitWake::BusyPoll => "busy_poll",
        }
    }

    /// Parses the config word (`[[unit]] wake`).
    pub fn parse(word: &str) -> Option<UnitWake> {
        match word {
            "event" => Some(UnitWake::Event),
            "busy_poll" => Some(UnitWake::BusyPoll),
            _ => None,
        }
    }
}

/// The config word ([`UnitWake::as_str`]).
impl fmt::Display for UnitWake {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Reads the config word, or `busy-poll` as command-line flags write it.
impl FromStr for UnitWake {
    type Err = ParseWordError;

    fn from_str(word: &str) -> Result<Self, Self::Err> {
        match word {
            "busy-poll" => Ok(UnitWake::BusyPoll),
            _ => UnitWake::parse(word).ok_or_else(|| {
                ParseWordError::new(format!(
                    "'{word}' is not a wake mode: use event or busy_poll"
                ))
            }),
        }
    }
}

/// One unit: a power unit on its own stand, run by its own dyno process — or, with
/// `backend = "virtual"`, stepped by the plant inside its tick, without stand or process (then
/// the process and link fields below hold their defaults and mean nothing: the config refuses
/// their keys).
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    /// Unit id (`hilrig dyno --unit ID`).
    pub id: String,
    /// Index into [`Rig::axles`](crate::Rig::axles) of the axle it drives.
    pub axle: usize,
    /// The stand.
    pub backend: Backend,
    /// How the dyno is run (`[unit.dyno] mode`); torque mode only for `backend = "sim"`.
    pub dyno_mode: DynoMode,
    /// No fresh command for this long → safe state, s.
    pub watchdog_s: f64,
    /// Dyno setpoint deceleration in the safe state, rad/s².
    pub safe_ramp_radps2: f64,
    /// Efficiency of the dyno's drive between shaft and supply (`[unit.dyno]
    /// drive_efficiency`, 0..1): the mutual-load accounting's share of absorbed energy that
    /// returns to the supply. Meaningless for a virtual unit.
    pub dyno_drive_efficiency: f64,
    /// How the unit waits for commands.
    pub wake: UnitWake,
    /// The unit's real-time requests.
    pub realtime: Realtime,
    /// Largest plausible |measured shaft torque|, N·m: an answer beyond it is rejected
    /// (`[[unit]] torque_limit_nm`, default 1.5 × the power unit's peak torque).
    pub torque_limit_nm: f64,
    /// Largest plausible |measured shaft speed|, rad/s: an answer beyond it is rejected
    /// (`[[unit]] speed_limit_rpm`, default 1.2 × the power unit's maximum speed).
    pub speed_limit_radps: f64,
    /// The host this unit's process runs on; `None` (or the plant's host): the plant's machine,
    /// zero-copy shared memory. Another host: through the bridges.
    pub host: Option<String>,
    /// Realtime: an answer this many ticks older than the newest it could be still counts as
    /// on time (0 locally; a remote unit's round trip may need 1–2).
    pub latency_budget_ticks: u64,
    /// Realtime: ticks without an on-time answer before the unit is lost (default
    /// `[rig] stale_feedback_ticks`).
    pub stale_feedback_ticks: u64,
}

impl Unit {
    /// Peak shaft torque of the power unit, N·m.
    pub fn peak_torque_nm(&self) -> f64 {
        self.power_unit().peak_torque_nm
    }

    /// Rotor inertia ahead of the shaft sensor, kg·m².
    pub fn rotor_inertia_kgm2(&self) -> f64 {
        self.power_unit().inertia_kgm2
    }

    /// How the plant couples this unit's axle: speed-mode dynos drive the virtual wheel with
    /// their measured torque; torque-mode dynos impose their measured speed on it and get the
    /// road's load torque, which needs the dyno's own inertia.
    pub fn coupling(&self) -> AxleCoupling {
        match (&self.backend, self.dyno_mode) {
            (Backend::Sim(stand), DynoMode::Torque) => AxleCoupling::ShaftSpeed {
                dyno_inertia_kgm2: stand.dyno.inertia_kgm2,
            },
            _ => AxleCoupling::ShaftTorque,
        }
    }

    /// The power unit's characteristic and rotor, whatever the backend.
    pub fn power_unit(&self) -> &PowerUnitParams {
        self.backend.power_unit()
    }

    /// Whether the plant runs this unit itself (`backend = "virtual"`): no process, no IPC.
    pub fn is_virtual(&self) -> bool {
        matches!(self.backend, Backend::Virtual(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wake_reads_and_writes_its_words() {
        for wake in [UnitWake::Event, UnitWake::BusyPoll] {
            assert_eq!(wake.as_str().parse(), Ok(wake));
            assert_eq!(UnitWake::parse(&wake.to_string()), Some(wake));
        }
        assert_eq!("busy-poll".parse(), Ok(UnitWake::BusyPoll));
        assert_eq!(UnitWake::parse("busy-poll"), None, "not a config word");
        assert_eq!(
            "spin".parse::<UnitWake>().unwrap_err().to_string(),
            "'spin' is not a wake mode: use event or busy_poll"
        );
    }
}
