//! The resolved rig: the types every process reads, in the model's and the stand's own
//! parameter types. They hold no validation — `resolve` builds them from the file and is the
//! only place that checks it — so a reader of a [`Rig`] sees what a rig *is*, a writer of the
//! checks sees what they must produce.

mod driver;
mod host;
mod safety;
mod timing;
mod unit;

pub use driver::{CycleSpec, Driver, PedalSpec, RunLimits};
pub use host::{Credentials, Host};
pub use safety::{
    AxleChannel, Channel, InvalidFeedback, Limit, Reaction, Safety, UnitChannel, VehicleChannel,
    parse_channel,
};
pub use timing::{MAX_LOCKSTEP_YIELD_US, Mode, OverrunPolicy, Realtime, Timing};
pub use unit::{Backend, CanInterface, CanUnit, DbcSource, Unit, UnitWake};

use hilrig_model::{Route, VehicleParams};
use std::fmt;

/// Where the config came from, and its identity.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    /// The path as given, or `builtin:NAME`.
    pub label: String,
    /// The file's text (recorded with the run).
    pub text: String,
    /// [`crate::config_hash`] of the text.
    pub hash: u64,
}

/// One axle's identity and its unit.
#[derive(Clone, Debug, PartialEq)]
pub struct Axle {
    /// Axle id (service names use it).
    pub id: String,
    /// Index into [`Rig::units`] of the unit driving it.
    pub unit: Option<usize>,
}

/// A validated rig: everything every process needs, in the model's and stand's own types.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    /// Rig name.
    pub name: String,
    /// Pacing.
    pub mode: Mode,
    /// Plant tick rate, Hz.
    pub rate_hz: f64,
    /// Realtime: ticks of missing answers before a fault.
    pub stale_feedback_ticks: u64,
    /// Lockstep: longest wait for an answer before a fault, s.
    pub lockstep_timeout_s: f64,
    /// The virtual vehicle; `vehicle.axles[i]` belongs to `axles[i]`.
    pub vehicle: VehicleParams,
    /// Grade profile and friction zones (`[road]`); step the vehicle with
    /// `Vehicle::step_on_route(dt, &rig.route, cycle_grade, inputs)`. Without a `[road]`
    /// section it is [`Route::flat`] and the cycle's grade applies.
    pub route: Route,
    /// Axle ids and their units, in config order.
    pub axles: Vec<Axle>,
    /// Units, in config order.
    pub units: Vec<Unit>,
    /// Driver and cycle.
    pub driver: Driver,
    /// End of run.
    pub run: RunLimits,
    /// Overrun policy and the plant's real-time requests.
    pub timing: Timing,
    /// Reactions of the plant (`[safety]`).
    pub safety: Safety,
    /// Warn and shutdown levels per channel (`[[limit]]`), in config order.
    pub limits: Vec<Limit>,
    /// The rig's computers (`[[host]]`); empty when everything runs on one machine.
    pub hosts: Vec<Host>,
    /// The host the plant runs on (`[rig] plant_host`); `None` on a one-machine rig.
    pub plant_host: Option<String>,
    /// `[rig] insecure_link = true`: the bridges speak plain TCP, unauthenticated and
    /// unencrypted; every process says so at start ([`Rig::link_is_insecure`]).
    pub insecure_link: bool,
    /// The energy equipment every unit draws from and returns to (`[energy]`): genset, DC link,
    /// storage, brake resistor and the power-flow controller. `None`: the units are fed by an
    /// ideal supply and never limited.
    pub energy: Option<hilrig_model::energy::EnergyParams>,
    /// The file this came from.
    pub source: Source,
}

impl Rig {
    /// Tick period, s.
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The unit with id `id`.
    pub fn unit(&self, id: &str) -> Option<(usize, &Unit)> {
        self.units.iter().enumerate().find(|(_, u)| u.id == id)
    }

    /// Whether unit `unit` runs on another host than the plant (reached through the bridges).
    pub fn is_remote(&self, unit: &Unit) -> bool {
        unit.host
            .as_ref()
            .is_some_and(|h| Some(h) != self.plant_host.as_ref())
    }

    /// Whether units on other hosts reach the plant over a link nobody authenticates: what
    /// every process of the rig warns about at start.
    pub fn link_is_insecure(&self) -> bool {
        self.insecure_link && self.units.iter().any(|u| self.is_remote(u))
    }

    /// The host named `name`.
    pub fn host(&self, name: &str) -> Option<&Host> {
        self.hosts.iter().find(|h| h.name == name)
    }

    /// Why fault injection (`--inject`) is refused on this rig, if it is: a unit on a real CAN
    /// interface (anything but a `vcan`) drives a machine, and a unit on another host may be
    /// one, so a deliberately broken answer could move it. `None`: every unit is simulated on
    /// this host (sim, virtual, CAN on `sim` or a `vcan`).
    pub fn injection_refusal(&self) -> Option<String> {
        self.units.iter().find_map(|u| {
            if let Backend::Can(can) = &u.backend
                && let CanInterface::SocketCan { name } = &can.interface
                && !name.starts_with("vcan")
            {
                return Some(format!(
                    "unit '{}' is on the CAN interface '{name}', a real stand: fault injection \
                     is for simulated rigs (sim, virtual, or CAN on \"sim\" or a vcan)",
                    u.id
                ));
            }
            self.is_remote(u).then(|| {
                format!(
                    "unit '{}' runs on host '{}', another host than the plant's: fault \
                     injection is for rigs on one host",
                    u.id,
                    u.host.as_deref().unwrap_or_default()
                )
            })
        })
    }
}

/// A word that names no value of one of the rig's enums ([`OverrunPolicy`], [`UnitWake`] read
/// with `FromStr`): says what was given and what is accepted, e.g.
/// `'sometimes': use count, consecutive:N or budget:N`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseWordError(String);

impl ParseWordError {
    pub(crate) fn new(message: String) -> Self {
        Self(message)
    }
}

impl fmt::Display for ParseWordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ParseWordError {}
