//! Validation of a [`RawRig`] and its resolution into a [`Rig`].

use crate::error::{ConfigError, ConfigErrors};
use crate::raw::{RawAxle, RawFrictionZone, RawRig, RawTyre, RawUnit};
use hilrig_model::{
    AxleCoupling, AxleParams, Cycle, DriverParams, FrictionZone, MAX_AXLES, ModelError,
    PedalProfile, RoadLoad, Route, TandemBogie, TyreCurve, TyreParams, VehicleParams, ZoneFriction,
};
use hilrig_stand::{DynoMode, EfficiencyMap, PowerUnitParams, StandError, StandParams};
use std::path::Path;

/// How the plant paces its ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Wait for every unit's answer before the next tick; as fast as the processes allow;
    /// bit-for-bit repeatable.
    Lockstep,
    /// Keep an absolute-time period and never wait; late answers are counted.
    Realtime,
}

impl Mode {
    /// The config word.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }

    /// Parses the config word.
    pub fn parse(word: &str) -> Option<Mode> {
        match word {
            "lockstep" => Some(Mode::Lockstep),
            "realtime" => Some(Mode::Realtime),
            _ => None,
        }
    }
}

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

/// Real-time scheduling a process asks for (granted or refused at start-up, and reported).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Realtime {
    /// Pin the loop thread to this CPU.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority 1..=99.
    pub fifo_priority: Option<i32>,
    /// mlockall.
    pub lock_memory: bool,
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

/// When missed periods fault the rig.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OverrunPolicy {
    /// Count and report only.
    #[default]
    Count,
    /// Fault after this many consecutive ticks with a miss.
    FaultAfterConsecutive(u64),
    /// Fault when the total of missed periods exceeds this.
    FaultAfterBudget(u64),
}

/// `[timing] lockstep_yield_us` when not given, µs: a lockstep hand-off takes 10–40 µs, so a
/// waiter still waiting after a millisecond waits for something slow.
pub const DEFAULT_LOCKSTEP_YIELD_US: u64 = 1000;
/// The largest `[timing] lockstep_yield_us`, µs.
pub const MAX_LOCKSTEP_YIELD_US: u64 = 100_000;

/// `[timing]`, resolved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Timing {
    /// Overrun policy.
    pub overrun_policy: OverrunPolicy,
    /// Deadline spin, µs.
    pub spin_us: u64,
    /// Lockstep: how long the plant (waiting for the units' answers) and each unit (waiting
    /// for the next command) poll, yielding the CPU between polls, before they sleep on their
    /// event, µs. 0: always sleep.
    pub lockstep_yield_us: u64,
    /// The plant's real-time requests.
    pub plant: Realtime,
}

/// One unit: a power unit on its own stand, run by its own dyno process — or, with
/// `backend = "virtual"`, stepped by the plant inside its tick, without stand or process (then
/// the process and link fields below hold their defaults and mean nothing: the config refuses
/// their keys).
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    /// Unit id (`hilrig dyno --unit ID`).
    pub id: String,
    /// Index into [`Rig::axles`] of the axle it drives.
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
        match &self.backend {
            Backend::Sim(stand) => &stand.power_unit,
            Backend::Can(can) => &can.power_unit,
            Backend::Virtual(v) => &v.power_unit,
        }
    }

    /// Whether the plant runs this unit itself (`backend = "virtual"`): no process, no IPC.
    pub fn is_virtual(&self) -> bool {
        matches!(self.backend, Backend::Virtual(_))
    }
}

/// What the driver follows.
#[derive(Clone, Debug, PartialEq)]
pub enum CycleSpec {
    /// A speed-time table (built-in or CSV).
    Table {
        /// `builtin:NAME` or the CSV path as resolved.
        label: String,
        /// The table.
        cycle: Cycle,
    },
    /// No pedal, no brake: the vehicle coasts from its initial speed.
    Coast,
}

/// An open-loop pedal profile (`[driver] pedal_profile`): the plant applies these pedals
/// instead of the driver model's.
#[derive(Clone, Debug, PartialEq)]
pub struct PedalSpec {
    /// The CSV path as resolved, or `inline`.
    pub label: String,
    /// The profile (sample it with the plant's time).
    pub profile: PedalProfile,
}

/// The driver model and its cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Driver {
    /// The cycle to follow. [`CycleSpec::Coast`] when `pedal_profile` is given.
    pub cycle: CycleSpec,
    /// Open-loop pedals that replace the driver model (then `cycle` is `Coast`: no speed
    /// target). A separate field rather than a `CycleSpec` variant so that code matching on
    /// `CycleSpec` keeps compiling; a plant that does not know it would coast.
    pub pedal_profile: Option<PedalSpec>,
    /// Initial speed of vehicle and wheels, m/s.
    pub initial_speed_mps: f64,
    /// Driver PI and feed-forward parameters.
    pub params: DriverParams,
    /// Share of the brake pedal given to the units as regeneration, 0..1.
    pub regen_share: f64,
}

/// When a run ends.
#[derive(Clone, Debug, PartialEq)]
pub struct RunLimits {
    /// Simulated time limit, s.
    pub duration_s: f64,
    /// After the cycle's end (coasting: at any time), end once slower than this, m/s.
    pub stop_below_mps: f64,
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
    pub safety: crate::Safety,
    /// Warn and shutdown levels per channel (`[[limit]]`), in config order.
    pub limits: Vec<crate::Limit>,
    /// The rig's computers (`[[host]]`); empty when everything runs on one machine.
    pub hosts: Vec<crate::Host>,
    /// The host the plant runs on (`[rig] plant_host`); `None` on a one-machine rig.
    pub plant_host: Option<String>,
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

    /// The host named `name`.
    pub fn host(&self, name: &str) -> Option<&crate::Host> {
        self.hosts.iter().find(|h| h.name == name)
    }
}

/// Collects problems instead of stopping at the first.
pub(crate) struct Check<'a> {
    file: &'a str,
    pub(crate) errors: Vec<ConfigError>,
}

impl Check<'_> {
    pub(crate) fn fail(&mut self, key: &str, reason: impl Into<String>) {
        self.errors.push(ConfigError::new(self.file, key, reason));
    }

    /// `value` (default `default`) must be finite and satisfy `ok`; `rule` says what is expected.
    pub(crate) fn num(
        &mut self,
        key: &str,
        value: Option<f64>,
        default: f64,
        unit: &str,
        rule: &str,
        ok: impl Fn(f64) -> bool,
    ) -> f64 {
        let v = value.unwrap_or(default);
        if !v.is_finite() || !ok(v) {
            self.fail(
                key,
                format!("must be {rule}, got {v} {unit}")
                    .trim_end()
                    .to_string(),
            );
            return default;
        }
        v
    }

    pub(crate) fn id(&mut self, key: &str, value: &str) {
        let ok = !value.is_empty()
            && value.len() <= 32
            && value
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok {
            self.fail(
                key,
                format!(
                    "'{value}' is not a valid id: use 1 to 32 letters, digits, '-' or '_' \
                     (it names shared-memory services)"
                ),
            );
        }
    }
}

const KMH_PER_MPS: f64 = 3.6;

pub(crate) fn resolve(
    raw: RawRig,
    text: &str,
    file: &str,
    dir: Option<&Path>,
) -> Result<Rig, ConfigErrors> {
    let mut c = Check {
        file,
        errors: Vec::new(),
    };

    // [rig]
    let name = raw.rig.name.clone();
    c.id("rig.name", &name);
    let mode = match raw.rig.mode.as_deref() {
        None => Mode::Lockstep,
        Some(word) => Mode::parse(word).unwrap_or_else(|| {
            c.fail(
                "rig.mode",
                format!("'{word}' is not a mode: use \"lockstep\" or \"realtime\""),
            );
            Mode::Lockstep
        }),
    };
    let rate_hz = c.num(
        "rig.rate_hz",
        raw.rig.rate_hz,
        1000.0,
        "Hz",
        "between 100 and 10000 Hz",
        |v| (100.0..=10_000.0).contains(&v),
    );
    // Default staleness budget: 50 ms of ticks (at least 50), so it means the same time at 1 kHz
    // and at 10 kHz.
    let stale_feedback_ticks = raw
        .rig
        .stale_feedback_ticks
        .unwrap_or_else(|| ((0.05 * raw.rig.rate_hz.unwrap_or(1000.0)).round() as u64).max(50));
    if stale_feedback_ticks == 0 {
        c.fail("rig.stale_feedback_ticks", "must be at least 1 tick, got 0");
    }
    let lockstep_timeout_s = c.num(
        "rig.lockstep_timeout_s",
        raw.rig.lockstep_timeout_s,
        2.0,
        "s",
        "between 0.01 and 600 s",
        |v| (0.01..=600.0).contains(&v),
    );

    // [vehicle]
    let v = &raw.vehicle;
    let mass_kg = c.num(
        "vehicle.mass_kg",
        Some(v.mass_kg),
        1000.0,
        "kg",
        "a mass > 0 kg",
        |m| m > 0.0,
    );
    let cg_height_m = c.num(
        "vehicle.cg_height_m",
        v.cg_height_m,
        0.55,
        "m",
        "≥ 0 m",
        |h| h >= 0.0,
    );
    // Coastdown forms: at most one of road_load (SI), road_load_epa, road_load_wltp, and none
    // with the physical keys.
    let coastdown_forms: Vec<&str> = [
        ("road_load", v.road_load.is_some()),
        ("road_load_epa", v.road_load_epa.is_some()),
        ("road_load_wltp", v.road_load_wltp.is_some()),
    ]
    .into_iter()
    .filter_map(|(k, given)| given.then_some(k))
    .collect();
    for extra in coastdown_forms.iter().skip(1) {
        c.fail(
            &format!("vehicle.{extra}"),
            format!(
                "give the coastdown coefficients once: {} are all given; keep one of \
                 road_load (SI), road_load_epa (lbf, mph) or road_load_wltp (N, km/h)",
                coastdown_forms.join(", ")
            ),
        );
    }
    if let Some(form) = coastdown_forms.first()
        && (v.cd_a_m2.is_some()
            || v.rolling_coeff.is_some()
            || v.air_density_kgpm3.is_some()
            || v.wind_mps.is_some())
    {
        c.fail(
            &format!("vehicle.{form}"),
            format!(
                "coastdown coefficients replace the aero and rolling terms: remove cd_a_m2, \
                 air_density_kgpm3, rolling_coeff and wind_mps, or remove {form}"
            ),
        );
    }
    let epa = v.road_load_epa.map(|rl| {
        let mut coef = |key: &str, value: f64, unit: &str| {
            c.num(
                &format!("vehicle.road_load_epa.{key}"),
                Some(value),
                0.0,
                unit,
                "≥ 0",
                |x| x >= 0.0,
            )
        };
        RoadLoad::from_epa(
            coef("a_lbf", rl.a_lbf, "lbf"),
            coef("b_lbf_per_mph", rl.b_lbf_per_mph, "lbf/mph"),
            coef("c_lbf_per_mph2", rl.c_lbf_per_mph2, "lbf/mph²"),
        )
    });
    let wltp = v.road_load_wltp.map(|rl| {
        let mut coef = |key: &str, value: f64, unit: &str| {
            c.num(
                &format!("vehicle.road_load_wltp.{key}"),
                Some(value),
                0.0,
                unit,
                "≥ 0",
                |x| x >= 0.0,
            )
        };
        RoadLoad::from_wltp(
            coef("f0_n", rl.f0_n, "N"),
            coef("f1_n_per_kmh", rl.f1_n_per_kmh, "N/(km/h)"),
            coef("f2_n_per_kmh2", rl.f2_n_per_kmh2, "N/(km/h)²"),
        )
    });
    let road_load = match (v.road_load, epa.or(wltp)) {
        (None, Some(converted)) => converted,
        (Some(rl), _) => {
            let a_n = c.num(
                "vehicle.road_load.a_n",
                Some(rl.a_n),
                0.0,
                "N",
                "≥ 0 N",
                |x| x >= 0.0,
            );
            let b = c.num(
                "vehicle.road_load.b_n_per_mps",
                Some(rl.b_n_per_mps),
                0.0,
                "N/(m/s)",
                "≥ 0",
                |x| x >= 0.0,
            );
            let cc = c.num(
                "vehicle.road_load.c_n_per_mps2",
                Some(rl.c_n_per_mps2),
                0.0,
                "N/(m/s)²",
                "≥ 0",
                |x| x >= 0.0,
            );
            RoadLoad::Coastdown {
                a_n,
                b_n_per_mps: b,
                c_n_per_mps2: cc,
            }
        }
        (None, None) => RoadLoad::Physical {
            cd_a_m2: c.num(
                "vehicle.cd_a_m2",
                v.cd_a_m2,
                0.65,
                "m²",
                "≥ 0 m²",
                |x| x >= 0.0,
            ),
            air_density_kgpm3: c.num(
                "vehicle.air_density_kgpm3",
                v.air_density_kgpm3,
                1.2,
                "kg/m³",
                "between 0 and 2 kg/m³",
                |x| (0.0..=2.0).contains(&x),
            ),
            rolling_coeff: c.num(
                "vehicle.rolling_coeff",
                v.rolling_coeff,
                0.010,
                "",
                "between 0 and 0.1",
                |x| (0.0..=0.1).contains(&x),
            ),
            wind_mps: c.num(
                "vehicle.wind_mps",
                v.wind_mps,
                0.0,
                "m/s",
                "between -50 and 50 m/s",
                |x| x.abs() <= 50.0,
            ),
        },
    };

    // [[unit]]: ids first, so axles can refer to them.
    let mut units: Vec<Unit> = Vec::new();
    for (i, u) in raw.unit.iter().enumerate() {
        let key = format!("unit[{i}]");
        c.id(&format!("{key}.id"), &u.id);
        if raw.unit[..i].iter().any(|o| o.id == u.id) {
            c.fail(
                &format!("{key}.id"),
                format!("unit id '{}' is used twice", u.id),
            );
        }
        let context = UnitContext {
            lock_memory: raw.timing.lock_memory.unwrap_or(false),
            mode,
            period_s: 1.0 / rate_hz,
            dir,
            stale_feedback_ticks,
        };
        if let Some(unit) = resolve_unit(&mut c, &key, u, &context) {
            units.push(unit);
        }
    }

    // [[axle]]
    if raw.axle.is_empty() || raw.axle.len() > MAX_AXLES {
        c.fail(
            "axle",
            format!(
                "a rig needs 1 to {MAX_AXLES} [[axle]] tables, got {}",
                raw.axle.len()
            ),
        );
    }
    let default_x = default_axle_positions(raw.axle.len());
    let mut axles = Vec::new();
    let mut axle_params = Vec::new();
    for (i, a) in raw.axle.iter().enumerate() {
        let key = format!("axle[{i}]");
        c.id(&format!("{key}.id"), &a.id);
        if raw.axle[..i].iter().any(|o| o.id == a.id) {
            c.fail(
                &format!("{key}.id"),
                format!("axle id '{}' is used twice", a.id),
            );
        }
        let unit = match &a.unit {
            None => None,
            Some(uid) => match raw.unit.iter().position(|u| &u.id == uid) {
                Some(ui) => {
                    if raw.axle[..i].iter().any(|o| o.unit.as_deref() == Some(uid)) {
                        c.fail(
                            &format!("{key}.unit"),
                            format!("unit '{uid}' already drives another axle: one unit per axle"),
                        );
                    }
                    Some(ui)
                }
                None => {
                    let known: Vec<&str> = raw.unit.iter().map(|u| u.id.as_str()).collect();
                    c.fail(
                        &format!("{key}.unit"),
                        format!(
                            "names unit '{uid}', but no [[unit]] has that id (units: {})",
                            if known.is_empty() {
                                "none".to_string()
                            } else {
                                known.join(", ")
                            }
                        ),
                    );
                    None
                }
            },
        };
        let rotor_inertia = unit
            .and_then(|ui| units.get(ui))
            .map_or(0.0, Unit::rotor_inertia_kgm2);
        axle_params.push(resolve_axle(
            &mut c,
            &key,
            a,
            default_x.get(i).copied().unwrap_or(0.0),
            rotor_inertia,
        ));
        axles.push(Axle {
            id: a.id.clone(),
            unit,
        });
    }
    for (ui, u) in raw.unit.iter().enumerate() {
        match axles.iter().position(|a| a.unit == Some(ui)) {
            Some(ai) => {
                if let Some(unit) = units.get_mut(ui) {
                    unit.axle = ai;
                }
            }
            None => c.fail(
                &format!("unit[{ui}].id"),
                format!(
                    "unit '{}' drives no axle: name it in an [[axle]]'s `unit` key, or remove it",
                    u.id
                ),
            ),
        }
    }

    // [[bogie]]
    let mut bogies = Vec::new();
    for (b, raw_bogie) in raw.bogie.iter().enumerate() {
        let key = format!("bogie[{b}].axles");
        let ids = &raw_bogie.axles;
        if ids.len() != 2 {
            c.fail(
                &key,
                format!(
                    "a tandem bogie joins exactly 2 axles, got {} (e.g. axles = [\"middle\", \"rear\"])",
                    ids.len()
                ),
            );
            continue;
        }
        let mut idx = [0usize; 2];
        let mut ok = true;
        for (slot, id) in idx.iter_mut().zip(ids) {
            match raw.axle.iter().position(|a| &a.id == id) {
                Some(i) => *slot = i,
                None => {
                    let known: Vec<&str> = raw.axle.iter().map(|a| a.id.as_str()).collect();
                    c.fail(
                        &key,
                        format!(
                            "names axle '{id}', but no [[axle]] has that id (axles: {})",
                            known.join(", ")
                        ),
                    );
                    ok = false;
                }
            }
        }
        if ok && idx[0] == idx[1] {
            c.fail(&key, format!("names axle '{}' twice", ids[0]));
            ok = false;
        }
        if ok {
            bogies.push(TandemBogie { axles: idx });
        }
    }

    let vehicle = VehicleParams {
        mass_kg,
        cg_height_m,
        road_load: road_load.clone(),
        axles: axle_params,
        sub_step_max_s: 2.5e-4,
        bogies,
    };
    if c.errors.is_empty()
        && let Err(e) = vehicle.validate()
    {
        // Bogie problems are reported at the [[bogie]] key (the model says `bogies[i]`).
        let key = match &e {
            ModelError::InvalidParameter { parameter, .. } if parameter.starts_with("bogies") => {
                let bogie_key = parameter.replacen("bogies", "bogie", 1);
                if bogie_key == "bogie" {
                    "bogie".to_string()
                } else {
                    bogie_key
                }
            }
            _ => "vehicle".to_string(),
        };
        c.fail(&key, e.to_string());
    }

    // [driver]
    let d = &raw.driver;
    let pedal_profile = d
        .pedal_profile
        .as_ref()
        .and_then(|value| resolve_pedal_profile(&mut c, value, dir));
    if d.pedal_profile.is_some() && d.cycle.is_some() {
        c.fail(
            "driver.pedal_profile",
            "give either driver.cycle (a speed target for the driver model) or \
             driver.pedal_profile (open-loop pedals), not both",
        );
    }
    let cycle_word = if d.pedal_profile.is_some() {
        "coast"
    } else {
        d.cycle.as_deref().unwrap_or("builtin:hilrig-default")
    };
    let cycle = match cycle_word {
        "coast" => CycleSpec::Coast,
        word => match word.strip_prefix("builtin:") {
            Some(cname) => match Cycle::builtin(cname) {
                Some(cycle) => CycleSpec::Table {
                    label: word.to_string(),
                    cycle,
                },
                None => {
                    c.fail(
                        "driver.cycle",
                        format!(
                            "no built-in cycle '{cname}' (built-in: {})",
                            Cycle::BUILTIN_NAMES.join(", ")
                        ),
                    );
                    CycleSpec::Coast
                }
            },
            None => load_csv_cycle(&mut c, word, dir),
        },
    };
    let initial_speed_mps = c.num(
        "driver.initial_speed_kmh",
        d.initial_speed_kmh,
        0.0,
        "km/h",
        "between 0 and 250 km/h",
        |x| (0.0..=250.0).contains(&x),
    ) / KMH_PER_MPS;
    let kp = c.num(
        "driver.kp_per_mps",
        d.kp_per_mps,
        0.5,
        "1/(m/s)",
        "≥ 0",
        |x| x >= 0.0,
    );
    let ki = c.num("driver.ki_per_m", d.ki_per_m, 0.05, "1/m", "≥ 0", |x| {
        x >= 0.0
    });
    let regen_share = c.num(
        "driver.regen_share",
        d.regen_share,
        0.0,
        "",
        "between 0 and 1",
        |x| (0.0..=1.0).contains(&x),
    );

    let mut max_drive_force_n = 0.0;
    let mut max_brake_force_n = 0.0;
    for (a, p) in axles.iter().zip(&vehicle.axles) {
        if let Some(unit) = a.unit.and_then(|ui| units.get(ui)) {
            max_drive_force_n +=
                unit.peak_torque_nm() * p.gear_ratio * p.gear_efficiency_drive / p.wheel_radius_m;
        }
        max_brake_force_n += p.brake_torque_max_nm / p.wheel_radius_m;
    }
    if max_brake_force_n <= 0.0 && c.errors.is_empty() {
        c.fail(
            "axle",
            "no axle has a brake: set brake_torque_max_nm > 0 on at least one axle",
        );
    }
    // [road]: needs the cycle, to refuse two grade sources.
    let route = resolve_route(&mut c, &raw.road, &cycle, dir);

    let driver = Driver {
        cycle,
        pedal_profile,
        initial_speed_mps,
        params: DriverParams {
            kp_per_mps: kp,
            ki_per_m: ki,
            max_drive_force_n,
            max_brake_force_n,
            mass_eff_kg: if c.errors.is_empty() {
                vehicle.effective_mass_kg()
            } else {
                mass_kg
            },
            road_load,
            mass_kg,
        },
        regen_share,
    };

    // [run]
    let cycle_len_s = match (&driver.cycle, &driver.pedal_profile) {
        (_, Some(pedals)) => Some(pedals.profile.duration_s()),
        (CycleSpec::Table { cycle, .. }, None) => Some(cycle.duration_s()),
        (CycleSpec::Coast, None) => None,
    };
    let duration_s = match (raw.run.duration_s, cycle_len_s) {
        (Some(t), _) => c.num(
            "run.duration_s",
            Some(t),
            1.0,
            "s",
            "between 0 and 86400 s",
            |x| x > 0.0 && x <= 86_400.0,
        ),
        (None, Some(t)) => t,
        (None, None) => 600.0,
    };
    let stop_below_mps = c.num(
        "run.stop_below_kmh",
        raw.run.stop_below_kmh,
        if cycle_len_s.is_some() { 0.5 } else { 1.0 },
        "km/h",
        "between 0 and 250 km/h",
        |x| (0.0..=250.0).contains(&x),
    ) / KMH_PER_MPS;

    let timing = resolve_timing(&mut c, &raw.timing);

    // [safety], [[limit]]: channels name axles and units by id, indices in config order.
    let safety = crate::safety::resolve_safety(&mut c, &raw.safety);
    let axle_ids: Vec<&str> = raw.axle.iter().map(|a| a.id.as_str()).collect();
    let unit_ids: Vec<&str> = raw.unit.iter().map(|u| u.id.as_str()).collect();
    let limits = crate::safety::resolve_limits(&mut c, &raw.limit, &axle_ids, &unit_ids);

    // [[host]], [rig] plant_host, [[unit]] host
    let hosts = crate::hosts::resolve_hosts(&mut c, &raw.host);
    // A virtual unit has no process to place (its `host` is refused with the unit).
    let unit_hosts: Vec<Option<&str>> = raw
        .unit
        .iter()
        .map(|u| u.host.as_deref().filter(|_| u.backend != "virtual"))
        .collect();
    let plant_host = crate::hosts::resolve_plant_host(
        &mut c,
        raw.rig.plant_host.as_deref(),
        &hosts,
        &unit_hosts,
    );
    let energy = crate::energy::resolve_energy(&mut c, raw.energy.as_ref());
    if !c.errors.is_empty() {
        return Err(ConfigErrors(c.errors));
    }
    Ok(Rig {
        name,
        mode,
        rate_hz,
        stale_feedback_ticks,
        lockstep_timeout_s,
        vehicle,
        route,
        axles,
        units,
        driver,
        run: RunLimits {
            duration_s,
            stop_below_mps,
        },
        timing,
        safety,
        limits,
        hosts,
        plant_host,
        energy,
        source: Source {
            label: file.to_string(),
            text: text.to_string(),
            hash: crate::config_hash(text),
        },
    })
}

/// Axles spread evenly over a 2.8 m wheelbase... for the default only: positions are a vehicle's
/// geometry and real configs give `x_m`. One axle sits at the CG.
fn default_axle_positions(n: usize) -> Vec<f64> {
    match n {
        0 => vec![],
        1 => vec![0.0],
        _ => (0..n)
            .map(|i| 1.4 - 2.8 * i as f64 / (n - 1) as f64)
            .collect(),
    }
}

fn resolve_tyre(c: &mut Check, key: &str, tyre: Option<&RawTyre>) -> TyreCurve {
    let fallback = TyreCurve::preset("dry_asphalt").expect("built-in preset");
    match tyre {
        None => fallback,
        Some(RawTyre::Preset(name)) => TyreCurve::preset(name).unwrap_or_else(|| {
            c.fail(
                key,
                format!(
                    "no tyre preset '{name}' (presets: {})",
                    TyreCurve::PRESET_NAMES.join(", ")
                ),
            );
            fallback
        }),
        Some(RawTyre::Table(t)) => match (t.mu_max, t.slip_at_peak, t.b, t.c1) {
            (Some(mu), Some(s), None, None) => TyreCurve::from_peak(mu, s).unwrap_or_else(|e| {
                c.fail(key, e.to_string());
                fallback
            }),
            (None, None, Some(b), None) => match (t.c, t.d, t.e) {
                (Some(cc), Some(d), Some(e)) => TyreCurve::MagicFormula { b, c: cc, d, e },
                _ => {
                    c.fail(key, "a Magic Formula tyre needs all of b, c, d, e");
                    fallback
                }
            },
            (None, None, None, Some(c1)) => match (t.c2, t.c3) {
                (Some(c2), Some(c3)) => TyreCurve::Burckhardt { c1, c2, c3 },
                _ => {
                    c.fail(key, "a Burckhardt tyre needs all of c1, c2, c3");
                    fallback
                }
            },
            _ => {
                c.fail(
                    key,
                    "give a preset name, or { mu_max, slip_at_peak }, or Magic Formula \
                     { b, c, d, e }, or Burckhardt { c1, c2, c3 }",
                );
                fallback
            }
        },
    }
}

fn resolve_axle(
    c: &mut Check,
    key: &str,
    a: &RawAxle,
    default_x_m: f64,
    rotor_inertia_kgm2: f64,
) -> AxleParams {
    let k = |f: &str| format!("{key}.{f}");
    let eff = c.num(
        &k("gear_efficiency"),
        a.gear_efficiency,
        0.97,
        "",
        "in (0, 1]",
        |x| x > 0.0 && x <= 1.0,
    );
    AxleParams {
        x_m: c.num(
            &k("x_m"),
            a.x_m,
            default_x_m,
            "m",
            "between -20 and 20 m",
            |x| x.abs() <= 20.0,
        ),
        wheel_radius_m: c.num(
            &k("wheel_radius_m"),
            Some(a.wheel_radius_m),
            0.3,
            "m",
            "between 0.1 and 2 m",
            |x| (0.1..=2.0).contains(&x),
        ),
        inertia_kgm2: c.num(
            &k("inertia_kgm2"),
            Some(a.inertia_kgm2),
            1.0,
            "kg·m²",
            "> 0 kg·m²",
            |x| x > 0.0,
        ),
        gear_ratio: c.num(
            &k("gear_ratio"),
            a.gear_ratio,
            1.0,
            "",
            "between 0.1 and 100",
            |x| (0.1..=100.0).contains(&x),
        ),
        gear_efficiency_drive: c.num(
            &k("gear_efficiency_drive"),
            a.gear_efficiency_drive,
            eff,
            "",
            "in (0, 1]",
            |x| x > 0.0 && x <= 1.0,
        ),
        gear_efficiency_overrun: c.num(
            &k("gear_efficiency_overrun"),
            a.gear_efficiency_overrun,
            eff,
            "",
            "in (0, 1]",
            |x| x > 0.0 && x <= 1.0,
        ),
        brake_torque_max_nm: c.num(
            &k("brake_torque_max_nm"),
            a.brake_torque_max_nm,
            2000.0,
            "N·m",
            "≥ 0 N·m",
            |x| x >= 0.0,
        ),
        unit_inertia_kgm2: rotor_inertia_kgm2,
        tyre: TyreParams {
            curve: resolve_tyre(c, &k("tyre"), a.tyre.as_ref()),
            relaxation_length_m: c.num(
                &k("relaxation_length_m"),
                a.relaxation_length_m,
                0.3,
                "m",
                "between 0.01 and 2 m",
                |x| (0.01..=2.0).contains(&x),
            ),
        },
        stiffness_rel: c.num(&k("stiffness_rel"), a.stiffness_rel, 1.0, "", "> 0", |x| {
            x > 0.0
        }),
    }
}

/// What a unit's resolution needs from the rest of the file.
pub(crate) struct UnitContext<'a> {
    /// `[timing] lock_memory`.
    pub(crate) lock_memory: bool,
    /// `[rig] mode` (a CAN unit on a real interface refuses lockstep).
    pub(crate) mode: Mode,
    /// Tick period, s.
    pub(crate) period_s: f64,
    /// The config file's folder, for relative DBC paths.
    pub(crate) dir: Option<&'a Path>,
    /// `[rig] stale_feedback_ticks`, each unit's default.
    pub(crate) stale_feedback_ticks: u64,
}

fn resolve_unit(c: &mut Check, key: &str, u: &RawUnit, context: &UnitContext) -> Option<Unit> {
    let k = |f: &str| format!("{key}.{f}");
    let backend = match u.backend.as_str() {
        "sim" => {
            if u.can.is_some() {
                c.fail(
                    &k("can"),
                    "[unit.can] belongs to backend = \"can\"; a sim unit has no CAN interface",
                );
            }
            if u.rotor_inertia_kgm2.is_some() {
                c.fail(
                    &k("rotor_inertia_kgm2"),
                    "a sim unit's rotor inertia is `inertia_kgm2` (`rotor_inertia_kgm2` is for \
                     backend = \"can\")",
                );
            }
            Backend::Sim(resolve_stand(c, key, u, "inertia_kgm2", u.inertia_kgm2)?)
        }
        "can" => Backend::Can(crate::can::resolve_can(c, key, u, context)?),
        "virtual" => {
            refuse_virtual_keys(c, key, u);
            // The stand's dyno is dropped: it is sized from the unit, never from `[unit.dyno]`
            // (refused above), so no dyno rule can fail for it.
            let stand = resolve_stand_with_dyno(
                c,
                key,
                u,
                "inertia_kgm2",
                u.inertia_kgm2,
                &crate::raw::RawDyno::default(),
            )?;
            Backend::Virtual(hilrig_stand::VirtualUnitParams::from_stand(&stand))
        }
        other => {
            c.fail(
                &k("backend"),
                format!("'{other}' is not a backend: use \"sim\", \"can\" or \"virtual\""),
            );
            return None;
        }
    };
    // A virtual unit has no process, dyno or link: those keys were refused, and its values are
    // the defaults (unused), so a refused key is not reported twice.
    let is_virtual = matches!(backend, Backend::Virtual(_));
    let own = |given: Option<f64>| if is_virtual { None } else { given };
    let dyno_mode = match u.dyno.mode.as_deref().filter(|_| !is_virtual) {
        None | Some("speed") => DynoMode::Speed,
        Some("torque") => DynoMode::Torque,
        Some(other) => {
            c.fail(
                &k("dyno.mode"),
                format!("'{other}' is not a dyno mode: use \"speed\" or \"torque\""),
            );
            DynoMode::Speed
        }
    };
    // Plausibility limits of the unit's answers, for every backend.
    let pu = match &backend {
        Backend::Sim(stand) => &stand.power_unit,
        Backend::Can(can) => &can.power_unit,
        Backend::Virtual(v) => &v.power_unit,
    };
    let torque_limit_nm = c.num(
        &k("torque_limit_nm"),
        u.torque_limit_nm,
        1.5 * pu.peak_torque_nm,
        "N·m",
        "> 0 N·m",
        |x| x > 0.0,
    );
    let speed_limit_radps = match u.speed_limit_rpm {
        None => 1.2 * pu.max_speed_radps,
        Some(rpm) => {
            c.num(
                &k("speed_limit_rpm"),
                Some(rpm),
                1.2 * pu.max_speed_radps * 30.0 / std::f64::consts::PI,
                "rpm",
                "> 0 rpm",
                |x| x > 0.0,
            ) * std::f64::consts::PI
                / 30.0
        }
    };
    let stale_feedback_ticks = u
        .stale_feedback_ticks
        .filter(|_| !is_virtual)
        .unwrap_or(context.stale_feedback_ticks);
    if stale_feedback_ticks == 0 {
        c.fail(&k("stale_feedback_ticks"), "must be at least 1 tick, got 0");
    }
    let latency_budget_ticks = u.latency_budget_ticks.filter(|_| !is_virtual).unwrap_or(0);
    if latency_budget_ticks >= stale_feedback_ticks {
        c.fail(
            &k("latency_budget_ticks"),
            format!(
                "must be below the unit's staleness budget ({stale_feedback_ticks} ticks), got \
                 {latency_budget_ticks}"
            ),
        );
    }
    Some(Unit {
        torque_limit_nm,
        speed_limit_radps,
        host: u.host.clone().filter(|_| !is_virtual),
        latency_budget_ticks,
        stale_feedback_ticks,
        id: u.id.clone(),
        axle: usize::MAX,
        backend,
        dyno_mode,
        watchdog_s: c.num(
            &k("watchdog_s"),
            own(u.watchdog_s),
            0.1,
            "s",
            "between 0.005 and 10 s",
            |x| (0.005..=10.0).contains(&x),
        ),
        safe_ramp_radps2: c.num(
            &k("safe_ramp_radps2"),
            own(u.safe_ramp_radps2),
            200.0,
            "rad/s²",
            "> 0 rad/s²",
            |x| x > 0.0,
        ),
        dyno_drive_efficiency: c.num(
            &k("dyno.drive_efficiency"),
            u.dyno.drive_efficiency.filter(|_| !is_virtual),
            0.95,
            "",
            "in (0, 1]",
            |x| x > 0.0 && x <= 1.0,
        ),
        wake: match u.wake.as_deref().filter(|_| !is_virtual) {
            None | Some("event") => UnitWake::Event,
            Some("busy_poll") => UnitWake::BusyPoll,
            Some(other) => {
                c.fail(
                    &k("wake"),
                    format!("'{other}' is not a wake mode: use \"event\" or \"busy_poll\""),
                );
                UnitWake::Event
            }
        },
        realtime: Realtime {
            cpu: u.cpu.filter(|_| !is_virtual),
            fifo_priority: fifo_priority(
                c,
                &k("fifo_priority"),
                u.fifo_priority.filter(|_| !is_virtual),
            ),
            lock_memory: context.lock_memory,
        },
    })
}

/// Refuses, each at its key, what means nothing for a unit the plant steps itself
/// (`backend = "virtual"`): it has no stand (no dyno, no CAN), no process (no host, wake mode,
/// CPU or priority, no watchdog or safe-state ramp) and no link to the plant (never late, never
/// stale).
fn refuse_virtual_keys(c: &mut Check, key: &str, u: &RawUnit) {
    const NO_DYNO: &str = "a virtual unit has no stand and no dynamometer: the plant runs its \
        power unit at the virtual wheel's speed; remove [unit.dyno] (or use \
        backend = \"sim\" for a simulated stand with its dyno)";
    const NO_PROCESS: &str = "a virtual unit has no process of its own: it steps inside the \
        plant's tick, on the plant's thread ([timing] plant_cpu and \
        plant_fifo_priority apply to it); remove this key";
    const NO_LINK: &str = "a virtual unit answers inside the tick that commands it, so it is \
        never late and never stale; remove this key";
    let d = &u.dyno;
    let refused: [(bool, &str, &str); 17] = [
        (d.mode.is_some(), "dyno.mode", NO_DYNO),
        (
            d.drive_efficiency.is_some(),
            "dyno.drive_efficiency",
            NO_DYNO,
        ),
        (d.inertia_kgm2.is_some(), "dyno.inertia_kgm2", NO_DYNO),
        (d.torque_max_nm.is_some(), "dyno.torque_max_nm", NO_DYNO),
        (d.power_max_kw.is_some(), "dyno.power_max_kw", NO_DYNO),
        (
            d.torque_time_constant_s.is_some(),
            "dyno.torque_time_constant_s",
            NO_DYNO,
        ),
        (
            d.speed_bandwidth_radps.is_some(),
            "dyno.speed_bandwidth_radps",
            NO_DYNO,
        ),
        (
            u.can.is_some(),
            "can",
            "a virtual unit has no stand to reach over CAN: [unit.can] belongs to backend = \
             \"can\"; remove it",
        ),
        (
            u.rotor_inertia_kgm2.is_some(),
            "rotor_inertia_kgm2",
            "a virtual unit's rotor inertia is `inertia_kgm2`, as for backend = \"sim\" \
             (`rotor_inertia_kgm2` is for backend = \"can\")",
        ),
        (
            u.host.is_some(),
            "host",
            "a virtual unit runs inside the plant, on the plant's host: there is no process to \
             place on another computer; remove `host` (or use backend = \"sim\" or \"can\" \
             for a unit on a stand there)",
        ),
        (u.wake.is_some(), "wake", NO_PROCESS),
        (u.cpu.is_some(), "cpu", NO_PROCESS),
        (u.fifo_priority.is_some(), "fifo_priority", NO_PROCESS),
        (
            u.watchdog_s.is_some(),
            "watchdog_s",
            "a virtual unit has no process that could lose the plant: it steps inside the \
             plant's tick and stops with it; remove `watchdog_s`",
        ),
        (
            u.safe_ramp_radps2.is_some(),
            "safe_ramp_radps2",
            "a virtual unit has no dyno to ramp down in a safe state: at a torque-off its \
             torque request goes to 0 inside the plant; remove `safe_ramp_radps2`",
        ),
        (
            u.latency_budget_ticks.is_some(),
            "latency_budget_ticks",
            NO_LINK,
        ),
        (
            u.stale_feedback_ticks.is_some(),
            "stale_feedback_ticks",
            NO_LINK,
        ),
    ];
    for (given, field, reason) in refused {
        if given {
            c.fail(&format!("{key}.{field}"), reason);
        }
    }
}

/// The simulated stand of a unit (`backend = "sim"`, or `backend = "can"` with
/// `interface = "sim"`); `inertia_key` names the key that holds the rotor inertia.
pub(crate) fn resolve_stand(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    inertia_key: &str,
    inertia_kgm2: Option<f64>,
) -> Option<StandParams> {
    resolve_stand_with_dyno(c, key, u, inertia_key, inertia_kgm2, &u.dyno)
}

/// [`resolve_stand`] with the dyno overrides `dy` instead of the unit's `[unit.dyno]`.
fn resolve_stand_with_dyno(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    inertia_key: &str,
    inertia_kgm2: Option<f64>,
    dy: &crate::raw::RawDyno,
) -> Option<StandParams> {
    let k = |f: &str| format!("{key}.{f}");
    let induction = match u.model.as_deref() {
        None | Some("envelope") => false,
        Some("induction") => true,
        Some(other) => {
            c.fail(
                &k("model"),
                format!("'{other}' is not a power-unit model: use \"envelope\" or \"induction\""),
            );
            false
        }
    };
    if induction {
        for (given, key) in [
            (u.peak_torque_nm.is_some(), "peak_torque_nm"),
            (u.max_power_kw.is_some(), "max_power_kw"),
            (u.max_speed_rpm.is_some(), "max_speed_rpm"),
            (u.torque_time_constant_s.is_some(), "torque_time_constant_s"),
            (u.efficiency.is_some(), "efficiency"),
            (u.efficiency_map.is_some(), "efficiency_map"),
            (inertia_kgm2.is_some(), inertia_key),
            (u.regen_torque_max_nm.is_some(), "regen_torque_max_nm"),
        ] {
            if given {
                c.fail(
                    &k(key),
                    "the induction model is the thesis's 170 kW machine: its characteristic and \
                     rotor come from the machine equations; remove this key (or use model = \
                     \"envelope\")",
                );
            }
        }
    } else if u.sensorless.is_some() || u.magnetising_inductance_h.is_some() {
        c.fail(
            &k("sensorless"),
            "`sensorless` and `magnetising_inductance_h` belong to model = \"induction\"",
        );
    }
    let d = if induction {
        PowerUnitParams::thesis_170kw()
    } else {
        PowerUnitParams::car_default()
    };
    let pu = resolve_power_unit(c, key, u, inertia_key, inertia_kgm2, &d);
    let mut stand = if induction {
        let mut stand = StandParams::thesis_induction();
        if let hilrig_stand::PowerUnitModel::Induction(machine) = &mut stand.power_unit_model {
            if u.sensorless == Some(true) {
                machine.speed_feedback = hilrig_stand::SpeedFeedback::Mras(
                    hilrig_stand::induction::MrasParams::default_tuning(),
                );
            }
            machine.machine.magnetising_inductance_h = c.num(
                &k("magnetising_inductance_h"),
                u.magnetising_inductance_h,
                machine.machine.magnetising_inductance_h,
                "H",
                "between 0.001 and 0.1 H",
                |x| (0.001..=0.1).contains(&x),
            );
        }
        stand
    } else {
        StandParams::for_power_unit(pu)
    };
    stand.dyno.inertia_kgm2 = c.num(
        &k("dyno.inertia_kgm2"),
        dy.inertia_kgm2,
        stand.dyno.inertia_kgm2,
        "kg·m²",
        "> 0 kg·m²",
        |x| x > 0.0,
    );
    stand.dyno.torque_max_nm = c.num(
        &k("dyno.torque_max_nm"),
        dy.torque_max_nm,
        stand.dyno.torque_max_nm,
        "N·m",
        "> 0 N·m",
        |x| x > 0.0,
    );
    stand.dyno.power_max_w = 1e3
        * c.num(
            &k("dyno.power_max_kw"),
            dy.power_max_kw,
            stand.dyno.power_max_w / 1e3,
            "kW",
            "> 0 kW",
            |x| x > 0.0,
        );
    stand.dyno.torque_time_constant_s = c.num(
        &k("dyno.torque_time_constant_s"),
        dy.torque_time_constant_s,
        stand.dyno.torque_time_constant_s,
        "s",
        "between 0 and 1 s",
        |x| (0.0..=1.0).contains(&x),
    );
    let bandwidth = c.num(
        &k("dyno.speed_bandwidth_radps"),
        dy.speed_bandwidth_radps,
        hilrig_stand::params::DEFAULT_SPEED_LOOP_BANDWIDTH_RADPS,
        "rad/s",
        "between 1 and 500 rad/s",
        |x| (1.0..=500.0).contains(&x),
    );
    let total = stand.dyno.inertia_kgm2 + stand.power_unit.inertia_kgm2;
    stand.dyno.tune_speed_loop(total, bandwidth);
    // The setpoint rate limit is what the dyno can still impose against the full unit torque,
    // with 20 % left for the PI (the stand crate's sizing rule), recomputed for any overrides.
    let headroom_nm = stand.dyno.torque_max_nm - stand.power_unit.peak_torque_nm;
    if headroom_nm <= 0.0 {
        c.fail(
            &k("dyno.torque_max_nm"),
            format!(
                "the dyno's {} N·m cannot hold the unit's {} N·m peak torque: a speed-controlled \
                 dyno needs more torque than the unit it loads",
                stand.dyno.torque_max_nm, stand.power_unit.peak_torque_nm
            ),
        );
        return None;
    }
    stand.dyno.setpoint_rate_limit_radps2 = 0.8 * headroom_nm / total;
    if let Err(e) = stand.validate() {
        c.fail(key, e.to_string());
    }
    Some(stand)
}

/// The power-unit keys of a unit (speed characteristic, lag, efficiency, rotor inertia under
/// `inertia_key`, regen limit), each defaulting to `d`'s value.
pub(crate) fn resolve_power_unit(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    inertia_key: &str,
    inertia_kgm2: Option<f64>,
    d: &PowerUnitParams,
) -> PowerUnitParams {
    let k = |f: &str| format!("{key}.{f}");
    PowerUnitParams {
        peak_torque_nm: c.num(
            &k("peak_torque_nm"),
            u.peak_torque_nm,
            d.peak_torque_nm,
            "N·m",
            "> 0 N·m",
            |x| x > 0.0,
        ),
        max_power_w: 1e3
            * c.num(
                &k("max_power_kw"),
                u.max_power_kw,
                d.max_power_w / 1e3,
                "kW",
                "> 0 kW",
                |x| x > 0.0,
            ),
        max_speed_radps: c.num(
            &k("max_speed_rpm"),
            u.max_speed_rpm,
            d.max_speed_radps * 30.0 / std::f64::consts::PI,
            "rpm",
            "> 0 rpm",
            |x| x > 0.0,
        ) * std::f64::consts::PI
            / 30.0,
        torque_time_constant_s: c.num(
            &k("torque_time_constant_s"),
            u.torque_time_constant_s,
            d.torque_time_constant_s,
            "s",
            "between 0 and 1 s",
            |x| (0.0..=1.0).contains(&x),
        ),
        efficiency: c.num(
            &k("efficiency"),
            u.efficiency,
            d.efficiency,
            "",
            "in (0, 1]",
            |x| x > 0.0 && x <= 1.0,
        ),
        efficiency_map: resolve_efficiency_map(c, key, u),
        inertia_kgm2: c.num(
            &k(inertia_key),
            inertia_kgm2,
            d.inertia_kgm2,
            "kg·m²",
            "> 0 kg·m²",
            |x| x > 0.0,
        ),
        regen_torque_max_nm: c.num(
            &k("regen_torque_max_nm"),
            u.regen_torque_max_nm,
            d.regen_torque_max_nm,
            "N·m",
            "≥ 0 N·m",
            |x| x >= 0.0,
        ),
    }
}

/// `[[unit]] efficiency_map`, checked by the stand's own rules; errors name the key under
/// `efficiency_map` with speeds in rpm, as written.
fn resolve_efficiency_map(c: &mut Check, key: &str, u: &RawUnit) -> Option<EfficiencyMap> {
    let raw = u.efficiency_map.as_ref()?;
    if u.efficiency.is_some() {
        c.fail(
            &format!("{key}.efficiency_map"),
            "give `efficiency` (constant) or `efficiency_map`, not both",
        );
        return None;
    }
    let rpm_to_radps = std::f64::consts::PI / 30.0;
    let speeds_radps = raw.speeds_rpm.iter().map(|n| n * rpm_to_radps).collect();
    EfficiencyMap::new(speeds_radps, raw.torques_nm.clone(), raw.efficiency.clone())
        .map_err(|e| {
            let StandError::InvalidParameter {
                parameter,
                value,
                unit,
                requirement,
            } = e;
            let field = parameter.rsplit('.').next().unwrap_or(parameter);
            let (field, value, unit) = if field == "speeds_radps" {
                ("speeds_rpm", value / rpm_to_radps, "rpm")
            } else {
                (field, value, unit)
            };
            c.fail(
                &format!("{key}.efficiency_map.{field}"),
                format!("{requirement}, got {value} {unit}"),
            );
        })
        .ok()
}

fn fifo_priority(c: &mut Check, key: &str, value: Option<i32>) -> Option<i32> {
    match value {
        Some(p) if !(1..=99).contains(&p) => {
            c.fail(key, format!("SCHED_FIFO priorities are 1 to 99, got {p}"));
            None
        }
        other => other,
    }
}

fn resolve_timing(c: &mut Check, t: &crate::raw::RawTiming) -> Timing {
    let limit = |c: &mut Check| match t.overrun_limit {
        Some(n) if n > 0 => n,
        _ => {
            c.fail(
                "timing.overrun_limit",
                "the fault policies need overrun_limit ≥ 1",
            );
            1
        }
    };
    let overrun_policy = match t.overrun_policy.as_deref() {
        None | Some("count") => OverrunPolicy::Count,
        Some("fault_after_consecutive") => OverrunPolicy::FaultAfterConsecutive(limit(c)),
        Some("fault_after_budget") => OverrunPolicy::FaultAfterBudget(limit(c)),
        Some(other) => {
            c.fail(
                "timing.overrun_policy",
                format!("'{other}': use \"count\", \"fault_after_consecutive\" or \"fault_after_budget\""),
            );
            OverrunPolicy::Count
        }
    };
    Timing {
        overrun_policy,
        spin_us: t.spin_us.unwrap_or(0),
        lockstep_yield_us: match t.lockstep_yield_us {
            None => DEFAULT_LOCKSTEP_YIELD_US,
            Some(us) if us > MAX_LOCKSTEP_YIELD_US => {
                c.fail(
                    "timing.lockstep_yield_us",
                    format!(
                        "{us} µs: at most {MAX_LOCKSTEP_YIELD_US} µs (a wait longer than that \
                         is for something slow, and sleeping is right then)"
                    ),
                );
                DEFAULT_LOCKSTEP_YIELD_US
            }
            Some(us) => us,
        },
        plant: Realtime {
            cpu: t.plant_cpu,
            fifo_priority: fifo_priority(c, "timing.plant_fifo_priority", t.plant_fifo_priority),
            lock_memory: t.lock_memory.unwrap_or(false),
        },
    }
}

fn load_csv_cycle(c: &mut Check, word: &str, dir: Option<&Path>) -> CycleSpec {
    let path = match dir {
        Some(d) if Path::new(word).is_relative() => d.join(word),
        _ => Path::new(word).to_path_buf(),
    };
    match std::fs::read_to_string(&path) {
        Err(e) => {
            c.fail(
                "driver.cycle",
                format!("cannot read cycle file '{}': {e} (relative paths resolve from the config file's folder)", path.display()),
            );
            CycleSpec::Coast
        }
        Ok(text) => match Cycle::from_csv_str(&text) {
            Ok(cycle) => CycleSpec::Table {
                label: path.display().to_string(),
                cycle,
            },
            Err(e) => {
                c.fail("driver.cycle", format!("{}: {e}", path.display()));
                CycleSpec::Coast
            }
        },
    }
}

/// A path from the config: relative paths resolve from the config file's folder.
pub(crate) fn config_path(word: &str, dir: Option<&Path>) -> std::path::PathBuf {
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
fn inline_rows(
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
fn read_config_file(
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

/// `[driver] pedal_profile`: a CSV path or `[[time_s, pedal, brake], ...]`.
fn resolve_pedal_profile(
    c: &mut Check,
    value: &toml::Value,
    dir: Option<&Path>,
) -> Option<PedalSpec> {
    const KEY: &str = "driver.pedal_profile";
    let (label, result) = match value {
        toml::Value::String(word) => {
            let (label, text) = read_config_file(c, KEY, word, dir)?;
            let result = PedalProfile::from_csv_str(&text).map_err(|e| format!("{label}: {e}"));
            (label, result)
        }
        toml::Value::Array(rows) => {
            let rows = inline_rows(c, KEY, rows, 3, "[time_s, pedal, brake] (pedals 0..1)")?;
            let points = rows.iter().map(|r| (r[0], r[1], r[2])).collect();
            let result = PedalProfile::from_points(points).map_err(|e| e.to_string());
            ("inline".to_string(), result)
        }
        other => {
            c.fail(
                KEY,
                format!("must be a CSV path or a table [[time_s, pedal, brake], ...], got {other}"),
            );
            return None;
        }
    };
    match result {
        Ok(profile) => Some(PedalSpec { label, profile }),
        Err(reason) => {
            c.fail(KEY, reason);
            None
        }
    }
}

/// `[road]`: the grade profile (inline or CSV) and the friction zones, as a [`Route`].
fn resolve_route(
    c: &mut Check,
    road: &crate::raw::RawRoad,
    cycle: &CycleSpec,
    dir: Option<&Path>,
) -> Route {
    const GRADE_KEY: &str = "road.grade_profile";
    let errors_before = c.errors.len();
    let grade_points: Vec<(f64, f64)> = match &road.grade_profile {
        None => Vec::new(),
        Some(toml::Value::String(word)) => match read_config_file(c, GRADE_KEY, word, dir) {
            Some((label, text)) => match hilrig_model::grade_profile_from_csv_str(&text) {
                Ok(points) => points,
                Err(e) => {
                    c.fail(GRADE_KEY, format!("{label}: {e}"));
                    Vec::new()
                }
            },
            None => Vec::new(),
        },
        Some(toml::Value::Array(rows)) => {
            if rows.is_empty() {
                c.fail(GRADE_KEY, "needs at least one [distance_m, grade] row");
            }
            inline_rows(
                c,
                GRADE_KEY,
                rows,
                2,
                "[distance_m, grade] (grade as rise/run)",
            )
            .map(|rows| rows.iter().map(|r| (r[0], r[1])).collect())
            .unwrap_or_default()
        }
        Some(other) => {
            c.fail(
                GRADE_KEY,
                format!("must be a CSV path or a table [[distance_m, grade], ...], got {other}"),
            );
            Vec::new()
        }
    };
    // Two grade sources would be a silent choice: refuse a cycle with its own grade.
    if road.grade_profile.is_some()
        && let CycleSpec::Table { label, cycle } = cycle
        && cycle.points().any(|(_, _, g)| g != 0.0)
    {
        c.fail(
            GRADE_KEY,
            format!(
                "the cycle '{label}' has its own (non-zero) grade; a grade profile replaces it: \
                 use a cycle without a grade column, or remove road.grade_profile"
            ),
        );
    }
    let mut zones = Vec::with_capacity(road.friction.len());
    for (i, z) in road.friction.iter().enumerate() {
        if let Some(zone) = resolve_zone(c, i, z) {
            zones.push(zone);
        }
    }
    if c.errors.len() > errors_before {
        return Route::flat();
    }
    match Route::new(grade_points, zones) {
        Ok(route) => route,
        Err(e) => {
            let key = match &e {
                ModelError::InvalidParameter { parameter, .. } => {
                    // `grade_profile[3].grade` → `road.grade_profile[3]`; `friction[1].to_m` as is.
                    match parameter.strip_prefix("grade_profile") {
                        Some(rest) => format!(
                            "road.grade_profile{}",
                            rest.split('.').next().unwrap_or_default()
                        ),
                        None => format!("road.{parameter}"),
                    }
                }
                ModelError::AxleCount { .. } => "road".to_string(),
            };
            c.fail(&key, e.to_string());
            Route::flat()
        }
    }
}

fn resolve_zone(c: &mut Check, i: usize, z: &RawFrictionZone) -> Option<FrictionZone> {
    let key = format!("road.friction[{i}]");
    let friction = match (z.scale, &z.surface) {
        (Some(scale), None) => ZoneFriction::Scale(scale),
        (None, Some(name)) => match ZoneFriction::surface(name) {
            Some(f) => f,
            None => {
                c.fail(
                    &format!("{key}.surface"),
                    format!(
                        "no surface '{name}': use a tyre preset name ({})",
                        TyreCurve::PRESET_NAMES.join(", ")
                    ),
                );
                return None;
            }
        },
        _ => {
            c.fail(
                &key,
                "give exactly one of scale (a μ multiplier, e.g. 0.3) or surface (a tyre preset \
                 name, e.g. \"ice\")",
            );
            return None;
        }
    };
    Some(FrictionZone {
        from_m: z.from_m,
        to_m: z.to_m,
        friction,
    })
}
