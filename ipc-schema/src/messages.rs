//! The wire types. Each says who publishes it, who reads it, and why each field exists.

use crate::{FixedStr, ID_LEN, MAX_AXLES, RIG_NAME_LEN};
use iceoryx2::prelude::ZeroCopySend;

/// Where the rig is in its life. Carried in every command so a unit knows, tick by tick, whether
/// it may produce torque. Stored as `u32` on the wire ([`RigState::to_wire`]) because an enum
/// read from shared memory could hold any bit pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RigState {
    /// Plant up, waiting for every unit's hello.
    Idle,
    /// Every unit said hello with the same schema and config; not yet ticking.
    Armed,
    /// Ticking: units follow the setpoints and produce torque.
    Running,
    /// Controlled stop: torque requests zero, speed setpoints ramp down.
    Stopping,
    /// Stopped normally; units go to their safe state and may exit.
    Stopped,
    /// Stopped because of a fault; units go to their safe state at once.
    Fault,
}

impl RigState {
    /// The `u32` stored in messages.
    pub const fn to_wire(self) -> u32 {
        match self {
            RigState::Idle => 0,
            RigState::Armed => 1,
            RigState::Running => 2,
            RigState::Stopping => 3,
            RigState::Stopped => 4,
            RigState::Fault => 5,
        }
    }

    /// Decodes a wire value; unknown values read as [`RigState::Fault`] (the safe reading).
    pub const fn from_wire(value: u32) -> RigState {
        match value {
            0 => RigState::Idle,
            1 => RigState::Armed,
            2 => RigState::Running,
            3 => RigState::Stopping,
            4 => RigState::Stopped,
            _ => RigState::Fault,
        }
    }

    /// Lower-case name, as printed and recorded.
    pub const fn name(self) -> &'static str {
        match self {
            RigState::Idle => "idle",
            RigState::Armed => "armed",
            RigState::Running => "running",
            RigState::Stopping => "stopping",
            RigState::Stopped => "stopped",
            RigState::Fault => "fault",
        }
    }

    /// True in the states where a unit must hold its stand safe (no torque, speed ramping down).
    pub const fn is_terminal(self) -> bool {
        matches!(self, RigState::Stopped | RigState::Fault)
    }
}

/// Plant → one axle's unit, every tick. Service `hilrig/<rig>/axle/<axle>/command`.
///
/// Also published for undriven axles (nobody listens but loggers), so every axle's wheel state
/// is recorded the same way.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("hilrig::AxleCommand/v6")]
#[repr(C)]
pub struct AxleCommand {
    /// Tick this command belongs to; the unit echoes it in its feedback.
    pub tick: u64,
    /// Simulated time at the end of this tick's step, s.
    pub time_s: f64,
    /// [`RigState::to_wire`].
    pub rig_state: u32,
    /// Axle index in the rig description (0-based).
    pub axle_index: u32,
    /// Shaft speed the dynamometer must track: gear ratio × wheel speed, rad/s.
    pub shaft_speed_setpoint_radps: f64,
    /// Derivative of the setpoint over the last step, rad/s² (dyno inertia feed-forward).
    pub shaft_accel_setpoint_radps2: f64,
    /// Accelerator pedal 0..1 from the driver; the unit maps it to a torque request through its
    /// speed characteristic.
    pub pedal: f64,
    /// Regenerative-braking request 0..1 (share of the brake pedal given to the unit).
    pub regen: f64,
    /// Friction brake demand 0..1 at this axle (applied inside the plant; informative here).
    pub brake: f64,
    /// Wheel angular speed, rad/s.
    pub omega_radps: f64,
    /// Tyre longitudinal slip (transient state), dimensionless.
    pub slip: f64,
    /// Longitudinal tyre force on the body, whole axle, N.
    pub fx_n: f64,
    /// Normal load on the axle, N.
    pub fz_n: f64,
    /// Friction brake torque applied at the wheel, N·m (magnitude).
    pub brake_torque_nm: f64,
    /// Shaft torque the plant integrated this tick (from the unit's last valid feedback), N·m.
    pub shaft_torque_used_nm: f64,
    /// Dyno torque setpoint for torque mode: the load the road puts on the shaft, N·m,
    /// positive absorbing (against forward rotation), as `AxleFeedback::dyno_torque_nm`.
    /// 0 in speed mode.
    pub dyno_torque_setpoint_nm: f64,
    /// How the dyno is run: [`dyno_mode::SPEED`] (tracks `shaft_speed_setpoint_radps`, the
    /// default) or [`dyno_mode::TORQUE`] (applies `dyno_torque_setpoint_nm`).
    pub dyno_mode: u32,
    /// Zero; keeps the layout explicit.
    pub reserved: u32,
    /// Symmetric limit on the power unit's torque from the DC link's power-flow controller,
    /// N·m (≥ 0; caps motoring and regenerating alike): the source cannot supply (or the link
    /// absorb) what the unit's request needs this tick. `+∞` (recorded as `null`): not
    /// limited, which is every tick of a rig without `[energy]` equipment.
    pub pu_torque_limit_nm: f64,
    /// The plant's run ([`RigDescription::session_id`]); the unit echoes it in every answer.
    /// Not recorded: it differs from run to run (the recording's metadata holds it once).
    pub session_id: u64,
}

impl Default for AxleCommand {
    /// Every field 0 (tick 0, state idle, no pedal), except the torque limit: not limited.
    fn default() -> Self {
        AxleCommand {
            tick: 0,
            time_s: 0.0,
            rig_state: 0,
            axle_index: 0,
            shaft_speed_setpoint_radps: 0.0,
            shaft_accel_setpoint_radps2: 0.0,
            pedal: 0.0,
            regen: 0.0,
            brake: 0.0,
            omega_radps: 0.0,
            slip: 0.0,
            fx_n: 0.0,
            fz_n: 0.0,
            brake_torque_nm: 0.0,
            shaft_torque_used_nm: 0.0,
            dyno_torque_setpoint_nm: 0.0,
            dyno_mode: 0,
            reserved: 0,
            pu_torque_limit_nm: f64::INFINITY,
            session_id: 0,
        }
    }
}

/// Values of [`AxleCommand::dyno_mode`].
pub mod dyno_mode {
    /// The dyno tracks the virtual shaft speed; the measured torque drives the virtual wheel.
    pub const SPEED: u32 = 0;
    /// The dyno applies the plant's load torque; the measured speed drives the virtual wheel.
    pub const TORQUE: u32 = 1;
}

/// Bits in [`AxleFeedback::status`].
pub mod unit_status {
    /// The unit follows the plant's setpoints.
    pub const TRACKING: u32 = 1 << 0;
    /// The unit's watchdog fired: no fresh command within its budget; it holds its stand safe.
    pub const WATCHDOG: u32 = 1 << 1;
    /// The unit is in its safe state (torque request 0, dyno speed ramping to 0).
    pub const SAFE_STATE: u32 = 1 << 2;
    /// The unit reports a fault of its own (see the unit's log).
    pub const FAULT: u32 = 1 << 3;
    /// Any of these: the unit no longer follows the plant (the plant stops the rig at once).
    pub const ENDED: u32 = WATCHDOG | SAFE_STATE | FAULT;
}

/// One unit → plant, every tick it received a command: blackboard `hilrig/<rig>/axle/<axle>/answer`.
/// The plant republishes what it consumed each tick on `hilrig/<rig>/axle/<axle>/feedback` for
/// loggers, with [`AxleFeedback::consumed_tick`] set.
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("hilrig::AxleFeedback/v6")]
#[repr(C)]
pub struct AxleFeedback {
    /// The command tick this answers (the plant checks freshness with it).
    pub tick_echo: u64,
    /// [`unit_status`] bits.
    pub status: u32,
    /// Index of the unit in the rig description.
    pub unit_index: u32,
    /// Measured shaft speed, rad/s.
    pub shaft_speed_radps: f64,
    /// Measured shaft torque at the sensor between power unit and dyno, N·m, positive driving.
    pub shaft_torque_nm: f64,
    /// Measured shaft acceleration over the tick, rad/s². With the rotor inertia J_u ahead of
    /// the sensor, `T_s + J_u·α` is the unit's own (air-gap) torque: what the plant integrates.
    pub shaft_accel_radps2: f64,
    /// The setpoint the unit tracked (echo), rad/s.
    pub shaft_speed_setpoint_radps: f64,
    /// Torque the power unit was asked for, N·m.
    pub pu_torque_request_nm: f64,
    /// Torque the power unit delivered (air gap), N·m.
    pub pu_torque_nm: f64,
    /// Dynamometer torque, N·m, positive absorbing.
    pub dyno_torque_nm: f64,
    /// Energy the dyno absorbed since the unit started, J.
    pub dyno_energy_absorbed_j: f64,
    /// Energy the dyno delivered to the shaft since the unit started, J.
    pub dyno_energy_motoring_j: f64,
    /// Electrical power the power unit drew from its supply over the tick, W (positive drawn,
    /// negative returned): measured by a power analyser, or a simulated unit's model. NaN when
    /// the unit does not know it; the plant then estimates it from `pu_torque_nm`, the shaft
    /// speed and the unit's efficiency.
    pub pu_electrical_power_w: f64,
    /// `CLOCK_MONOTONIC` when the unit published this answer, ns (same clock as the plant's on
    /// one machine: the plant's loop round-trip measurement).
    pub answered_ns: u64,
    /// The plant tick whose model step used this answer (set by the plant when it republishes
    /// for loggers; 0 from the unit). `consumed_tick − 1 − tick_echo` is how many ticks late the
    /// answer was: 0 normally, more when the plant reused an older answer.
    pub consumed_tick: u64,
    /// The session id of the run the unit shook hands with, echoed from its commands: the
    /// plant takes only answers that carry its own ([`RigDescription::session_id`]); any other
    /// (a stale writer, another run, a replayed capture) is foreign and never integrated. Not
    /// recorded.
    pub session_id: u64,
}

impl Default for AxleFeedback {
    /// Every field 0, except the electrical power: not known (NaN).
    fn default() -> Self {
        AxleFeedback {
            tick_echo: 0,
            status: 0,
            unit_index: 0,
            shaft_speed_radps: 0.0,
            shaft_torque_nm: 0.0,
            shaft_accel_radps2: 0.0,
            shaft_speed_setpoint_radps: 0.0,
            pu_torque_request_nm: 0.0,
            pu_torque_nm: 0.0,
            dyno_torque_nm: 0.0,
            dyno_energy_absorbed_j: 0.0,
            dyno_energy_motoring_j: 0.0,
            pu_electrical_power_w: f64::NAN,
            answered_ns: 0,
            consumed_tick: 0,
            session_id: 0,
        }
    }
}

/// Plant → loggers, every tick. Service `hilrig/<rig>/plant/state`.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::PlantState/v6")]
#[repr(C)]
pub struct PlantState {
    /// Tick number, from 0.
    pub tick: u64,
    /// Simulated time at the end of the tick, s.
    pub time_s: f64,
    /// [`RigState::to_wire`].
    pub rig_state: u32,
    /// Number of axles whose [`AxleCommand`] this tick also carries.
    pub axle_count: u32,
    /// Vehicle speed, m/s.
    pub speed_mps: f64,
    /// Distance travelled, m.
    pub distance_m: f64,
    /// Body acceleration, m/s².
    pub accel_mps2: f64,
    /// Road grade (rise/run, 0.18 = 18 %), positive uphill.
    pub grade: f64,
    /// Accelerator pedal 0..1.
    pub pedal: f64,
    /// Brake pedal 0..1.
    pub brake: f64,
    /// Speed the drive cycle asks for, m/s.
    pub target_speed_mps: f64,
    /// Periods the plant missed, counted from the clock (realtime mode).
    pub deadline_misses: u64,
    /// Unit answers that were not there in time (summed over units).
    pub late_feedback: u64,
}

/// A unit → plant, once at start and whenever it (re)starts. Service
/// `hilrig/<rig>/unit/<unit>/hello`, history 1.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::UnitHello/v6")]
#[repr(C)]
pub struct UnitHello {
    /// The unit's id, as in the config.
    pub unit_id: FixedStr<ID_LEN>,
    /// [`crate::SCHEMA_VERSION`] the unit was built with.
    pub schema_version: u32,
    /// OS process id of the unit (for the summary and for messages).
    pub pid: u32,
    /// Hash of the rig config the unit loaded; must equal the plant's.
    pub config_hash: u64,
}

/// One axle as the rig description lists it.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct AxleInfo {
    /// Axle id.
    pub axle_id: FixedStr<ID_LEN>,
    /// Id of the unit driving it; empty when undriven.
    pub unit_id: FixedStr<ID_LEN>,
    /// Shaft speed / wheel speed.
    pub gear_ratio: f64,
    /// Wheel radius, m.
    pub wheel_radius_m: f64,
}

/// Plant → anyone, history 1: what this rig is, so a logger attaching later discovers the axles
/// and units from the plant itself instead of guessing. Service `hilrig/<rig>/rig`.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::RigDescription/v6")]
#[repr(C)]
pub struct RigDescription {
    /// Rig name.
    pub rig_name: FixedStr<RIG_NAME_LEN>,
    /// [`crate::SCHEMA_VERSION`] of the plant.
    pub schema_version: u32,
    /// How the plant paces its ticks: [`rig_mode::LOCKSTEP`] or [`rig_mode::REALTIME`]; read it
    /// with [`RigDescription::is_lockstep`].
    pub mode: u32,
    /// Hash of the rig config text.
    pub config_hash: u64,
    /// This run's session id: 64 random bits the plant draws at start-up (never 0, which
    /// means "no session"). Every [`AxleCommand`] carries it and every [`AxleFeedback`]
    /// echoes it, so an answer from anyone but the units that shook hands with this run is
    /// told apart.
    pub session_id: u64,
    /// Plant tick rate, Hz.
    pub rate_hz: f64,
    /// OS process id of the plant.
    pub plant_pid: u32,
    /// Valid entries in `axles`.
    pub axle_count: u32,
    /// The axles, in config order.
    pub axles: [AxleInfo; MAX_AXLES],
}

impl RigDescription {
    /// Whether the plant paces this rig in lockstep; any other value reads as realtime. The one
    /// reading of [`RigDescription::mode`].
    pub const fn is_lockstep(&self) -> bool {
        self.mode == rig_mode::LOCKSTEP
    }
}

/// Values of [`RigDescription::mode`].
pub mod rig_mode {
    /// Every tick waits for every unit's answer: as fast as the processes allow, repeatable.
    pub const LOCKSTEP: u32 = 0;
    /// An absolute-time period that waits for nobody; late answers are counted.
    pub const REALTIME: u32 = 1;
}

/// Plant → anyone, on every state change, history 1. Service `hilrig/<rig>/status`.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::RigStatus/v6")]
#[repr(C)]
pub struct RigStatus {
    /// [`RigState::to_wire`].
    pub state: u32,
    /// Number of faults so far.
    pub fault_count: u32,
    /// Tick at which the state was entered.
    pub tick: u64,
    /// Simulated time at which the state was entered, s.
    pub time_s: f64,
    /// Why the state was entered, for people.
    pub reason: FixedStr<160>,
}

/// A logger → plant: how far it has received. Service `hilrig/<rig>/logger/progress`.
///
/// Only a logger the plant was told to wait for (`hilrig run` in lockstep mode) limits the plant:
/// lockstep runs as fast as its processes allow, and a recording of a lockstep run must hold
/// every tick to be bit-for-bit repeatable. In realtime mode nothing waits for any logger.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::LoggerProgress/v6")]
#[repr(C)]
pub struct LoggerProgress {
    /// Highest plant tick whose state the logger has received, or `u64::MAX` before the first.
    pub last_tick: u64,
    /// OS process id of the logger.
    pub pid: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// Plant → loggers, ten times a second: live timing counters. Service `hilrig/<rig>/plant/timing`.
/// Percentiles are computed at the end of the run (they walk the histogram); this carries the
/// counters and the maxima so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::PlantTiming/v6")]
#[repr(C)]
pub struct PlantTiming {
    /// Tick at which these counters were taken.
    pub tick: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Periods missed so far, counted from the clock.
    pub deadline_misses: u64,
    /// Late answers so far, per unit index.
    pub late_feedback: [u64; MAX_AXLES],
    /// Largest wake lateness so far, ns.
    pub wake_lateness_max_ns: u64,
    /// Largest compute time so far, ns.
    pub compute_max_ns: u64,
    /// Largest loop round trip so far, ns.
    pub round_trip_max_ns: u64,
}

/// Plant → loggers, every tick of a rig with `[energy]` equipment: the DC circuit (genset, DC
/// link, storage, brake resistor) and the power-flow controller's limits. Service
/// `hilrig/<rig>/plant/energy`. Powers are means over the tick; the energies are the run's
/// books so far, so a recording's last sample is its energy balance.
///
/// Signs: unit power positive drawn from the link; storage power positive discharging into it.
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::PlantEnergy/v6")]
#[repr(C)]
pub struct PlantEnergy {
    /// Tick number.
    pub tick: u64,
    /// Simulated time at the end of the tick, s.
    pub time_s: f64,
    /// DC link voltage, V.
    pub dc_link_voltage_v: f64,
    /// The genset's power command, W.
    pub genset_command_w: f64,
    /// Electrical power the genset delivered to the link, W.
    pub genset_power_w: f64,
    /// Fuel power burnt, W (lower heating value).
    pub fuel_power_w: f64,
    /// Storage power at its terminals, W (positive discharging; 0 without storage).
    pub storage_power_w: f64,
    /// Storage state of charge 0..1 (NaN without storage).
    pub storage_soc: f64,
    /// Power the brake resistor dissipated, W.
    pub brake_resistor_power_w: f64,
    /// Net electrical power of all units, W (positive drawn).
    pub units_power_w: f64,
    /// Electrical power of each unit, W, by unit index (positive drawn).
    pub unit_power_w: [f64; MAX_AXLES],
    /// Share of their demand the motoring units may draw for the next tick, 0..1 (1 = free).
    pub motoring_scale: f64,
    /// Share of their demand the regenerating units may return for the next tick, 0..1.
    pub generating_scale: f64,
    /// Fuel energy burnt so far, J.
    pub fuel_j: f64,
    /// Energy delivered to the units so far, J.
    pub delivered_j: f64,
    /// Energy the units returned so far, J.
    pub recuperated_j: f64,
    /// Change of stored energy (link and storage) so far, J.
    pub stored_j: f64,
    /// Energy dissipated so far (genset losses, storage losses, brake resistor), J.
    pub dissipated_j: f64,
    /// Energy the units drew from an empty link so far, J (0 unless it collapsed).
    pub unserved_j: f64,
}

/// Text of a [`RigEvent`]'s reason or a control response, bytes.
pub const REASON_LEN: usize = 160;
/// Text of a channel name in a [`RigEvent`], bytes.
pub const CHANNEL_LEN: usize = 64;

/// Values of [`RigEvent::kind`].
pub mod event_kind {
    /// A channel crossed a warn level of its `[[limit]]`.
    pub const LIMIT_WARN: u32 = 1;
    /// A channel stayed beyond a shutdown level for the limit's delay; `reaction` was run.
    pub const LIMIT_SHUTDOWN: u32 = 2;
    /// A unit's answer failed a plausibility check and was not integrated.
    pub const FEEDBACK_REJECTED: u32 = 3;
    /// A unit stopped answering beyond its staleness budget or the lockstep timeout.
    pub const UNIT_LOST: u32 = 4;
    /// A unit left the rig on its own (its fault, watchdog or safe state).
    pub const UNIT_ENDED: u32 = 5;
    /// A stop or e-stop request arrived on the control service.
    pub const STOP_REQUEST: u32 = 6;
    /// A controlled stop did not end within `[safety] stop_timeout_s`: torque-off.
    pub const STOP_TIMEOUT: u32 = 7;
    /// The plant missed too many periods (overrun policy).
    pub const OVERRUN: u32 = 8;
    /// A run-time parameter changed (a test plan's `set`): `channel` is its key, `value`
    /// the new value, `threshold` the old one, `reason` who set it.
    pub const PARAMETER_SET: u32 = 9;
    /// A test plan's step ended: `value` is its index, `threshold` its failed `fail`
    /// checks, `reason` its name, outcome and checks.
    pub const PLAN_STEP: u32 = 10;
}

/// Values of [`RigEvent::reaction`] (the config words of `[[limit]] reaction`).
pub mod reaction {
    /// Nothing but this record.
    pub const WARN: u32 = 0;
    /// Controlled stop: torque requests 0, the vehicle braked, then stopped.
    pub const CONTROLLED_STOP: u32 = 1;
    /// Immediate torque-off: every unit to its safe state at once.
    pub const TORQUE_OFF: u32 = 2;

    /// The config word of a reaction value.
    pub const fn name(value: u32) -> &'static str {
        match value {
            WARN => "warn",
            CONTROLLED_STOP => "controlled_stop",
            _ => "torque_off",
        }
    }
}

/// Plant → loggers: something its supervision saw, and what it did about it. Service
/// `hilrig/<rig>/events`. Recorded, so the samples before and after the event are in the same
/// file; state changes themselves are on [`RigStatus`].
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::RigEvent/v6")]
#[repr(C)]
pub struct RigEvent {
    /// Tick at which it was seen.
    pub tick: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// [`event_kind`].
    pub kind: u32,
    /// [`reaction`] taken.
    pub reaction: u32,
    /// Unit concerned (index in the rig description), or `u32::MAX`.
    pub unit_index: u32,
    /// Zero.
    pub reserved: u32,
    /// The channel's value (limit events; the rejected value for rejections), in its unit.
    pub value: f64,
    /// The level crossed (limit events), in the channel's unit; NaN otherwise.
    pub threshold: f64,
    /// Channel name (`unit.front.shaft_torque_nm`), or empty.
    pub channel: FixedStr<CHANNEL_LEN>,
    /// For people.
    pub reason: FixedStr<REASON_LEN>,
}

/// Values of [`ControlRequest::command`].
pub mod control_command {
    /// Controlled stop: torque requests 0, the vehicle braked to standstill, then stopped.
    pub const STOP: u32 = 1;
    /// E-stop: immediate torque-off, every unit to its safe state at once.
    pub const ESTOP: u32 = 2;
    /// Start a plant that holds the rig `armed` (`hilrig plant --hold`).
    pub const START: u32 = 3;
    /// Change a run-time parameter ([`ControlRequest::parameter`] to
    /// [`ControlRequest::value`]) at the next tick boundary (`hilrig set`).
    pub const SET: u32 = 4;
}

/// Values of [`ControlRequest::parameter`]: the run-time parameters (`hilrig set KEY=VALUE`,
/// a test plan's `set`).
pub mod parameter {
    /// `friction_scale`: every tyre's adhesion multiplied, 0..=1.
    pub const FRICTION_SCALE: u32 = 1;
    /// `road_load_scale`: the road load multiplied, 0..=2.
    pub const ROAD_LOAD_SCALE: u32 = 2;
    /// `wind_mps`: wind over ground, m/s, positive a tail wind.
    pub const WIND_MPS: u32 = 3;
}

/// Anyone → plant, request-response service `hilrig/<rig>/control` (`hilrig stop`).
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::ControlRequest/v6")]
#[repr(C)]
pub struct ControlRequest {
    /// [`control_command`].
    pub command: u32,
    /// OS process id of the requester (recorded with the request).
    pub pid: u32,
    /// Who or why, for the record.
    pub reason: FixedStr<CHANNEL_LEN>,
    /// [`control_command::SET`]: which parameter ([`parameter`]); 0 otherwise.
    pub parameter: u32,
    /// Zero.
    pub reserved: u32,
    /// [`control_command::SET`]: the new value, in the parameter's unit; 0 otherwise.
    pub value: f64,
}

/// Plant → the requester of a [`ControlRequest`].
#[derive(Clone, Copy, Debug, Default, PartialEq, ZeroCopySend)]
#[type_name("hilrig::ControlResponse/v6")]
#[repr(C)]
pub struct ControlResponse {
    /// 1 when the plant took the request, 0 when it refused it (see `message`).
    pub accepted: u32,
    /// [`RigState::to_wire`] of the rig when the request arrived.
    pub state: u32,
    /// Plant tick when the request arrived.
    pub tick: u64,
    /// For people.
    pub message: FixedStr<REASON_LEN>,
}
