//! The `can` backend: a unit's stand reached over CAN, as its DBC and `[unit.can]` mapping
//! describe it.
//!
//! # One tick
//!
//! 1. drain every received frame into the [`StandInterface`] (rejected frames are counted per
//!    kind and change no reading);
//! 2. map the plant's command to the CAN command: speed mode, the shaft speed setpoint and its
//!    derivative, and the power-unit torque request from the plant's pedal and regen through
//!    the unit's speed characteristic ([`PowerUnitParams::torque_request_nm`], at the latest
//!    measured speed), each limited to what its DBC signal can carry;
//! 3. encode and send the command frames;
//! 4. (`interface = "sim"`) step the simulated stand on the far end of the loopback, which
//!    answers with its reading frames, and drain those;
//! 5. check the readings: torque, speed and every mapped fault word no older than
//!    `reading_timeout_s`, no fault bit set — otherwise the unit faults;
//! 6. answer the plant with the latest torque and speed readings, and the shaft acceleration
//!    from successive speed readings.
//!
//! Nothing here allocates, locks or does I/O besides the CAN frames once the backend is open:
//! frames are fixed-size values, the codec works on arrays, errors carry shared names, and the
//! loopback's bounded channel only takes its lock to wake a peer blocked in it, which neither
//! end ever is (both poll with a zero timeout). `processes/dyno/tests/can_no_alloc.rs` counts.
//!
//! # Time
//!
//! A real interface uses the monotonic clock. The simulated stand (`interface = "sim"`) is
//! stepped inside the tick and runs on a simulated bus clock (start + ticks·period), so reading
//! ages — and therefore the whole run — do not depend on how the OS schedules the process:
//! lockstep runs stay bit-for-bit repeatable.
//!
//! # Safe state
//!
//! The backend commands it over CAN in real time, whatever the interface: a frame
//! set every period with torque request 0 and the speed setpoint ramped to 0 at the unit's
//! `safe_ramp_radps2`, until a fresh speed reading confirms standstill (or, with no readings,
//! after holding 0 for [`UNCONFIRMED_HOLD_S`]); then standby, when the mapping has it.

use std::time::{Duration, Instant};

use hilrig_can::{
    BadFrameCounts, BadFrameKind, CanFrame, CommandFrames, CommandLimits, DeviceReadings,
    DriveMode, DynoMode, Loopback, ReadingFrames, Sample, SocketCanTransport, StandDevice,
    StandInterface, Transport, TransportError,
};
use hilrig_config::{CanInterface, CanUnit, Mode, Rig};
use hilrig_results::{BadFrames, CanReport, SafeState, SimStandReport};
use hilrig_runtime::{clock, exit};
use hilrig_stand::params::REGEN_FADE_SPEED_RADPS;
use hilrig_stand::{
    PowerUnitParams, Stand, StandCommand, StandError, StandMeasurement, StandParams,
};

use crate::backend::{
    Answer, Refusal, SAFE_RAMP_MAX_S, SAFE_SPEED_RADPS, UnitFault, ramp_toward_zero,
};

/// Frames one loopback direction holds: a tick's commands and readings many times over.
const LOOPBACK_CAPACITY_FRAMES: usize = 64;
/// Most frames taken from the bus in one drain, so a flooding bus cannot hold the tick.
const MAX_FRAMES_PER_DRAIN: usize = 256;
/// With no fresh speed reading, the safe state holds the setpoint at 0 this long before it
/// gives up waiting for a confirmation, s.
pub const UNCONFIRMED_HOLD_S: f64 = 2.0;
/// Periods the standby command is repeated after the ramp (a lost frame must not leave the
/// drive in speed mode).
const STANDBY_REPEATS: u32 = 3;
/// Dyno status bit the simulated stand sets while its drive is in speed control.
pub const SIM_STATUS_SPEED_CONTROL: u64 = 1 << 0;

/// The report's form of the frames a bus end rejected, per kind.
fn bad_frames(c: &BadFrameCounts) -> BadFrames {
    BadFrames {
        unknown_id: c.unknown_id,
        wrong_dlc: c.wrong_dlc,
        remote: c.remote,
        out_of_range: c.out_of_range,
        other: c.other,
        total: c.total(),
    }
}

/// Pedal and regen (each 0..1) that make [`PowerUnitParams::torque_request_nm`] give
/// `torque_nm` at `speed_radps`: how a simulated inverter that only knows pedals honours a
/// torque request. Exact where the request is inside the unit's envelope; a request beyond it
/// saturates at pedal or regen 1, as the envelope would.
pub fn pedals_for_torque(pu: &PowerUnitParams, torque_nm: f64, speed_radps: f64) -> (f64, f64) {
    let ratio = |num: f64, den: f64| {
        if den > 0.0 && num.is_finite() {
            (num / den).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    if torque_nm > 0.0 {
        (ratio(torque_nm, pu.torque_limit_nm(speed_radps)), 0.0)
    } else if torque_nm < 0.0 {
        let regen_nm =
            pu.regen_limit_nm(speed_radps) * (speed_radps / REGEN_FADE_SPEED_RADPS).tanh();
        (0.0, ratio(-torque_nm, regen_nm))
    } else {
        (0.0, 0.0)
    }
}

/// A simulated stand on the far end of a CAN link: a [`hilrig_stand::Stand`] behind a
/// [`StandDevice`]. Each [`Self::step`] takes the unit's command frames from the bus, advances
/// the stand holding the latest command, and sends the reading frames a real dyno drive,
/// inverter and torque flange would. Generic over the transport: the dyno uses a
/// [`Loopback`]; a test may put it on a vcan interface.
///
/// The stand is speed-controlled; a torque-mode command is followed as speed mode (hilrig
/// never sends one), standby as speed mode with the power unit off. The torque request is
/// honoured through [`pedals_for_torque`] at the stand's speed.
pub struct SimulatedStand<T: Transport> {
    bus: T,
    device: StandDevice,
    params: StandParams,
    stand: Option<Stand>,
    frames: ReadingFrames,
    inject_every: Option<u64>,
    silent: bool,
    dyno_fault_bits: u64,
    pu_fault_bits: u64,
    report: SimStandReport,
}

impl<T: Transport> SimulatedStand<T> {
    /// A simulated stand speaking through `device` on `bus`; with `inject_every = Some(n)` it
    /// also sends a malformed frame every n-th step (wrong DLC, unknown id, out-of-range
    /// signal, in turn). Fails if `params` do not validate.
    pub fn new(
        device: StandDevice,
        params: StandParams,
        bus: T,
        inject_every: Option<u64>,
    ) -> Result<Self, StandError> {
        params.validate()?;
        Ok(SimulatedStand {
            bus,
            device,
            params,
            stand: None,
            frames: ReadingFrames::default(),
            inject_every: inject_every.filter(|n| *n > 0),
            silent: false,
            dyno_fault_bits: 0,
            pu_fault_bits: 0,
            report: SimStandReport::default(),
        })
    }

    /// One device cycle of `dt_s` seconds at bus time `now`: see the type's docs. Before the
    /// first valid command the stand does not exist yet (it starts at the first speed
    /// setpoint) and nothing is sent. Never allocates.
    pub fn step(&mut self, dt_s: f64, now: Instant) {
        loop {
            match self.bus.recv_timeout(Duration::ZERO) {
                Ok(frame) => {
                    self.report.frames_received += 1;
                    let _ = self.device.on_frame(&frame, now);
                }
                Err(e) if e.is_timeout() => break,
                Err(_) => break,
            }
        }
        if self.device.command_received_at().is_none() {
            return;
        }
        let c = *self.device.command();
        let stand = match &mut self.stand {
            Some(s) => s,
            None => match Stand::new(self.params.clone(), c.dyno_speed_setpoint_radps) {
                Ok(s) => self.stand.insert(s),
                Err(_) => return,
            },
        };
        let speed_radps = stand.measurement().shaft_speed_radps;
        let (pedal, regen) = match c.dyno_mode {
            DriveMode::Standby => (0.0, 0.0),
            DriveMode::Control(_) => {
                pedals_for_torque(&self.params.power_unit, c.pu_torque_request_nm, speed_radps)
            }
        };
        let m = stand.step(
            dt_s,
            &StandCommand {
                shaft_speed_setpoint_radps: c.dyno_speed_setpoint_radps,
                shaft_accel_setpoint_radps2: c.dyno_accel_setpoint_radps2,
                pedal,
                regen,
                ..StandCommand::default()
            },
        );
        self.report.steps += 1;
        let readings = DeviceReadings {
            torque_sensor_nm: m.shaft_torque_nm,
            shaft_speed_radps: m.shaft_speed_radps,
            // The stand counts dyno torque positive when braking; CAN, positive driving.
            dyno_torque_nm: -m.dyno_torque_nm,
            dyno_status_bits: if c.dyno_mode == DriveMode::Standby {
                0
            } else {
                SIM_STATUS_SPEED_CONTROL
            },
            dyno_fault_bits: self.dyno_fault_bits,
            // The simulated power unit's own latched faults (an inverter trip) are in its
            // fault word, as a real drive reports them.
            pu_fault_bits: self.pu_fault_bits | m.pu_fault_bits,
        };
        if self.silent {
            return;
        }
        if self
            .device
            .encode_readings(&readings, &mut self.frames)
            .is_err()
        {
            return;
        }
        for f in self.frames.as_slice() {
            match self.bus.send(f) {
                Ok(()) => self.report.frames_sent += 1,
                Err(_) => self.report.send_errors += 1,
            }
        }
        if let (Some(every), Some(good)) = (self.inject_every, self.frames.as_slice().first())
            && self.report.steps.is_multiple_of(every)
        {
            self.inject(*good);
        }
    }

    /// Sends the next malformed variant of `good` in the rotation (skipping kinds the DBC
    /// makes impossible).
    fn inject(&mut self, good: CanFrame) {
        const ROTATION: [BadFrameKind; 3] = [
            BadFrameKind::WrongDlc,
            BadFrameKind::UnknownId,
            BadFrameKind::OutOfRange,
        ];
        let start = (self.report.injected.total % 3) as usize;
        for offset in 0..3 {
            let kind = ROTATION[(start + offset) % 3];
            let Some(bad) = self.device.malformed(kind, &good) else {
                continue;
            };
            match self.bus.send(&bad) {
                Ok(()) => {
                    self.report.frames_sent += 1;
                    let i = &mut self.report.injected;
                    match kind {
                        BadFrameKind::WrongDlc => i.wrong_dlc += 1,
                        BadFrameKind::UnknownId => i.unknown_id += 1,
                        _ => i.out_of_range += 1,
                    }
                    i.total += 1;
                }
                Err(_) => self.report.send_errors += 1,
            }
            return;
        }
    }

    /// Fault injection: the fault words the stand reports from its next step on (the dyno
    /// drive's and the inverter's; non-zero = fault).
    pub fn set_fault_bits(&mut self, dyno_fault_bits: u64, pu_fault_bits: u64) {
        self.dyno_fault_bits = dyno_fault_bits;
        self.pu_fault_bits = pu_fault_bits;
    }

    /// Fault injection: a silent stand keeps running but sends no frame (a dead flange, a cut
    /// cable).
    pub fn set_silent(&mut self, silent: bool) {
        self.silent = silent;
    }

    /// The stand (after its first step).
    pub fn stand(&self) -> Option<&Stand> {
        self.stand.as_ref()
    }

    /// The device (its latest command, counters).
    pub fn device(&self) -> &StandDevice {
        &self.device
    }

    /// Counters so far.
    pub fn report(&self) -> SimStandReport {
        SimStandReport {
            bad_frames: bad_frames(self.device.bad_frames()),
            alive_counter_errors: self.device.alive_counter_errors(),
            ..self.report
        }
    }
}

/// Where the unit's frames go.
enum Link {
    /// The in-process simulated stand behind a loopback.
    Sim {
        bus: Loopback,
        stand: Box<SimulatedStand<Loopback>>,
    },
    /// A SocketCAN interface.
    Socket(SocketCanTransport),
}

impl Link {
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        match self {
            Link::Sim { bus, .. } => bus.send(frame),
            Link::Socket(s) => s.send(frame),
        }
    }

    fn recv(&mut self) -> Result<CanFrame, TransportError> {
        match self {
            Link::Sim { bus, .. } => bus.recv_timeout(Duration::ZERO),
            Link::Socket(s) => s.recv_timeout(Duration::ZERO),
        }
    }
}

/// The bus clock: simulated (start + ticks·period) for the in-process stand, monotonic for a
/// real interface. See the module docs, "Time".
enum BusClock {
    Simulated {
        start: Instant,
        ticks: u64,
        period_ns: u64,
    },
    Real,
}

impl BusClock {
    /// The time of the next period (simulated: one period later than the last).
    fn tick(&mut self) -> Instant {
        match self {
            BusClock::Simulated {
                start,
                ticks,
                period_ns,
            } => {
                *ticks += 1;
                *start + Duration::from_nanos(ticks.saturating_mul(*period_ns))
            }
            BusClock::Real => Instant::now(),
        }
    }
}

/// The `can` backend of one unit.
pub struct CanBackend {
    iface: StandInterface,
    link: Link,
    frames: CommandFrames,
    limits: CommandLimits,
    power_unit: PowerUnitParams,
    reading_timeout: Duration,
    period_s: f64,
    period_ns: u64,
    watches_dyno_fault: bool,
    watches_pu_fault: bool,
    clock: BusClock,
    started_at: Option<Instant>,
    last_send_ok_at: Option<Instant>,
    last_send_error: Option<TransportError>,
    last_setpoint_radps: f64,
    last_torque_request_nm: f64,
    speed_prev: Option<Sample<f64>>,
    accel_radps2: f64,
    dyno_energy_absorbed_j: f64,
    dyno_energy_motoring_j: f64,
    report: CanReport,
}

impl CanBackend {
    /// Builds the interface from the config's DBC text and mapping, opens the link (the
    /// simulated stand, or the SocketCAN interface), and sizes everything the ticks use.
    pub(crate) fn open(rig: &Rig, can: &CanUnit) -> Result<CanBackend, Refusal> {
        let refuse = |exit_code: i32, message: String| Refusal { exit_code, message };
        let iface = can
            .stand_interface()
            .map_err(|e| refuse(exit::CONFIG, format!("CAN mapping: {e}")))?;
        let period_s = rig.period_s();
        let period_ns = (period_s * 1e9).round() as u64;
        let (link, clock) = match &can.interface {
            CanInterface::Sim {
                stand,
                inject_bad_frames_every,
            } => {
                let device = iface
                    .device()
                    .map_err(|e| refuse(exit::CONFIG, format!("CAN mapping: {e}")))?;
                let (bus, far) = Loopback::pair(LOOPBACK_CAPACITY_FRAMES);
                let sim = SimulatedStand::new(device, stand.clone(), far, *inject_bad_frames_every)
                    .map_err(|e| refuse(exit::CONFIG, format!("simulated stand: {e}")))?;
                (
                    Link::Sim {
                        bus,
                        stand: Box::new(sim),
                    },
                    BusClock::Simulated {
                        start: Instant::now(),
                        ticks: 0,
                        period_ns,
                    },
                )
            }
            CanInterface::SocketCan { name } => {
                let mut socket = SocketCanTransport::open(name)
                    .map_err(|e| refuse(exit::CONFIG, open_refusal(name, &e)))?;
                socket
                    .set_receive_filter(&iface.reading_ids())
                    .map_err(|e| {
                        refuse(
                            exit::CONFIG,
                            format!("CAN interface '{name}': cannot set the receive filter: {e}"),
                        )
                    })?;
                (Link::Socket(socket), BusClock::Real)
            }
        };
        Ok(CanBackend {
            limits: iface.command_limits(),
            watches_dyno_fault: can.mapping.dyno_fault.is_some(),
            watches_pu_fault: can.mapping.pu_fault.is_some(),
            iface,
            link,
            frames: CommandFrames::default(),
            power_unit: can.power_unit.clone(),
            reading_timeout: Duration::from_secs_f64(can.reading_timeout_s),
            period_s,
            period_ns,
            clock,
            started_at: None,
            last_send_ok_at: None,
            last_send_error: None,
            last_setpoint_radps: 0.0,
            last_torque_request_nm: 0.0,
            speed_prev: None,
            accel_radps2: 0.0,
            dyno_energy_absorbed_j: 0.0,
            dyno_energy_motoring_j: 0.0,
            report: CanReport {
                interface: can.interface_name().to_string(),
                dbc: can.dbc.label.clone(),
                ..CanReport::default()
            },
        })
    }

    /// Lockstep runs as fast as the processes allow; a physical stand cannot.
    pub(crate) fn check_mode(&self, mode: Mode) -> Result<(), Refusal> {
        match (&self.link, mode) {
            (Link::Socket(s), Mode::Lockstep) => Err(Refusal {
                exit_code: exit::CONFIG,
                message: format!(
                    "CAN interface '{}' reaches a physical stand, which runs in real time, but \
                     the plant runs in lockstep: start the rig with --mode realtime (or [rig] \
                     mode = \"realtime\"), or use [unit.can] interface = \"sim\"; nothing was \
                     sent to the stand",
                    s.interface()
                ),
            }),
            _ => Ok(()),
        }
    }

    /// One plant tick: see the module docs. Never allocates.
    #[allow(clippy::needless_update)] // as in `measurement`
    pub(crate) fn step(
        &mut self,
        period_s: f64,
        cmd: &StandCommand,
        pu_torque_limit_nm: f64,
    ) -> Result<Answer, UnitFault> {
        let now = self.clock.tick();
        self.started_at.get_or_insert(now);
        self.drain(now)?;
        let fresh_speed = self
            .iface
            .readings()
            .shaft_speed_radps
            .filter(|s| s.age(now) <= self.reading_timeout)
            .map(|s| s.value);
        let speed_radps = fresh_speed.unwrap_or(cmd.shaft_speed_setpoint_radps);
        // The DC link's limit caps the request the inverter is sent (NaN counts as 0).
        let limit_nm = if pu_torque_limit_nm.is_nan() {
            0.0
        } else {
            pu_torque_limit_nm.max(0.0)
        };
        let torque_nm = self
            .power_unit
            .torque_request_nm(cmd.pedal, cmd.regen, speed_radps)
            .clamp(-limit_nm, limit_nm);
        self.exchange(
            now,
            DriveMode::Control(DynoMode::Speed),
            cmd.shaft_speed_setpoint_radps,
            cmd.shaft_accel_setpoint_radps2,
            torque_nm,
        )?;
        self.check(now)?;
        let r = *self.iface.readings();
        let (Some(speed), Some(_)) = (r.shaft_speed_radps, r.torque_sensor_nm) else {
            // `check` let this pass only within the start-up grace: nothing measured yet.
            return Ok(Answer {
                measurement: StandMeasurement {
                    shaft_speed_radps: cmd.shaft_speed_setpoint_radps,
                    pu_torque_request_nm: self.last_torque_request_nm,
                    pu_torque_nm: f64::NAN,
                    dyno_torque_nm: f64::NAN,
                    dyno_energy_absorbed_j: f64::NAN,
                    dyno_energy_motoring_j: f64::NAN,
                    pu_energy_motoring_j: f64::NAN,
                    pu_energy_generating_j: f64::NAN,
                    ..StandMeasurement::default()
                },
                shaft_accel_radps2: 0.0,
                pu_electrical_power_w: f64::NAN,
            });
        };
        if self
            .speed_prev
            .is_none_or(|p| p.received_at != speed.received_at)
        {
            if let Some(prev) = self.speed_prev {
                let dt_s = speed
                    .received_at
                    .saturating_duration_since(prev.received_at)
                    .as_secs_f64();
                if dt_s > 0.0 {
                    self.accel_radps2 = (speed.value - prev.value) / dt_s;
                }
            }
            self.speed_prev = Some(speed);
        }
        if let Some(dyno) = r.dyno_torque_nm {
            // CAN counts dyno torque positive when driving; absorbed power is −T·ω.
            let power_w = -dyno.value * speed.value;
            if power_w >= 0.0 {
                self.dyno_energy_absorbed_j += power_w * period_s;
            } else {
                self.dyno_energy_motoring_j -= power_w * period_s;
            }
        }
        Ok(Answer {
            measurement: self.measurement(),
            shaft_accel_radps2: self.accel_radps2,
            pu_electrical_power_w: f64::NAN,
        })
    }

    /// The latest readings as a measurement; what CAN does not carry is NaN ("not measured").
    // `..default()` names no field today; it keeps this compiling (new fields at their default)
    // when the stand crate adds measurements.
    #[allow(clippy::needless_update)]
    pub(crate) fn measurement(&self) -> StandMeasurement {
        let r = self.iface.readings();
        let dyno_mapped = r.dyno_torque_nm.is_some();
        StandMeasurement {
            shaft_speed_radps: r.shaft_speed_radps.map_or(0.0, |s| s.value),
            shaft_torque_nm: r.torque_sensor_nm.map_or(0.0, |s| s.value),
            pu_torque_nm: f64::NAN,
            pu_torque_request_nm: self.last_torque_request_nm,
            // Feedback counts dyno torque positive when absorbing; CAN, positive driving.
            dyno_torque_nm: r.dyno_torque_nm.map_or(f64::NAN, |s| -s.value),
            dyno_energy_absorbed_j: if dyno_mapped {
                self.dyno_energy_absorbed_j
            } else {
                f64::NAN
            },
            dyno_energy_motoring_j: if dyno_mapped {
                self.dyno_energy_motoring_j
            } else {
                f64::NAN
            },
            pu_energy_motoring_j: f64::NAN,
            pu_energy_generating_j: f64::NAN,
            ..StandMeasurement::default()
        }
    }

    /// Takes every frame waiting on the bus into the interface.
    fn drain(&mut self, now: Instant) -> Result<(), UnitFault> {
        for _ in 0..MAX_FRAMES_PER_DRAIN {
            match self.link.recv() {
                Ok(frame) => {
                    self.report.frames_received += 1;
                    // A rejected frame is counted by the interface and changes nothing.
                    let _ = self.iface.on_frame(&frame, now);
                }
                Err(e) if e.is_timeout() => return Ok(()),
                Err(TransportError::BusError { .. }) => self.report.bus_errors += 1,
                Err(TransportError::Closed) => {
                    return Err(self.fault("the simulated stand's loopback closed".into()));
                }
                Err(_) => {
                    self.report.receive_errors += 1;
                    return Ok(());
                }
            }
        }
        self.report.drains_limited += 1;
        Ok(())
    }

    /// Limits, encodes and sends one command; steps the simulated stand and takes its answer.
    fn exchange(
        &mut self,
        now: Instant,
        mode: DriveMode,
        setpoint_radps: f64,
        accel_radps2: f64,
        torque_nm: f64,
    ) -> Result<(), UnitFault> {
        let l = self.limits;
        let speed = CommandLimits::clamp(setpoint_radps, l.dyno_speed_setpoint_radps);
        let accel = l
            .dyno_accel_setpoint_radps2
            .map_or(accel_radps2, |r| CommandLimits::clamp(accel_radps2, r));
        let torque = CommandLimits::clamp(torque_nm, l.pu_torque_request_nm);
        if speed != setpoint_radps || accel != accel_radps2 || torque != torque_nm {
            self.report.setpoints_limited += 1;
        }
        // Non-finite inputs (never from the plant) are sent as 0, the safe value.
        let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
        let command = hilrig_can::StandCommand {
            dyno_mode: mode,
            dyno_speed_setpoint_radps: finite(speed),
            dyno_accel_setpoint_radps2: finite(accel),
            dyno_torque_setpoint_nm: 0.0,
            pu_torque_request_nm: finite(torque),
        };
        self.last_setpoint_radps = command.dyno_speed_setpoint_radps;
        self.last_torque_request_nm = command.pu_torque_request_nm;
        if self
            .iface
            .encode_commands(&command, &mut self.frames)
            .is_ok()
        {
            let mut all_sent = true;
            for f in self.frames.as_slice() {
                match self.link.send(f) {
                    Ok(()) => self.report.frames_sent += 1,
                    Err(e) => {
                        self.report.send_errors += 1;
                        self.last_send_error = Some(e);
                        all_sent = false;
                    }
                }
            }
            if all_sent {
                self.last_send_ok_at = Some(now);
            }
        }
        if let Link::Sim { stand, .. } = &mut self.link {
            stand.step(self.period_s, now);
            self.drain(now)?;
        }
        Ok(())
    }

    /// Stale readings, a silent bus or a fault bit fault the unit. Formats (allocates) only
    /// when it faults.
    fn check(&mut self, now: Instant) -> Result<(), UnitFault> {
        let since_start = now.saturating_duration_since(self.started_at.unwrap_or(now));
        let timeout = self.reading_timeout;
        let r = *self.iface.readings();
        let age_f = |s: Option<Sample<f64>>| s.map_or(since_start, |s| s.age(now));
        let age_u = |s: Option<Sample<u64>>| s.map_or(since_start, |s| s.age(now));
        let stale = [
            (true, age_f(r.torque_sensor_nm), "shaft torque"),
            (true, age_f(r.shaft_speed_radps), "shaft speed"),
            (
                self.watches_dyno_fault,
                age_u(r.dyno_fault_bits),
                "dyno drive fault word",
            ),
            (
                self.watches_pu_fault,
                age_u(r.pu_fault_bits),
                "inverter fault word",
            ),
        ]
        .into_iter()
        .find(|(watched, age, _)| *watched && *age > timeout);
        if let Some((_, age, what)) = stale {
            return Err(self.fault(format!(
                "no valid {what} reading on CAN interface '{}' for {:.3} s (reading_timeout_s \
                 {:.3} s): the stand is silent or its frames are rejected ({} bad frames)",
                self.report.interface,
                age.as_secs_f64(),
                timeout.as_secs_f64(),
                self.iface.bad_frames().total()
            )));
        }
        if r.any_fault() {
            let bits = |s: Option<Sample<u64>>| s.map_or(0, |s| s.value);
            return Err(self.fault(format!(
                "the stand reports a fault on CAN interface '{}': dyno drive fault bits 0x{:X}, \
                 inverter fault bits 0x{:X}",
                self.report.interface,
                bits(r.dyno_fault_bits),
                bits(r.pu_fault_bits)
            )));
        }
        let since_sent = now.saturating_duration_since(
            self.last_send_ok_at
                .unwrap_or(self.started_at.unwrap_or(now)),
        );
        if since_sent > timeout {
            let why = self
                .last_send_error
                .as_ref()
                .map_or_else(|| "no error reported".to_string(), ToString::to_string);
            return Err(self.fault(format!(
                "cannot send commands on CAN interface '{}' for {:.3} s: {why}",
                self.report.interface,
                since_sent.as_secs_f64()
            )));
        }
        Ok(())
    }

    fn fault(&mut self, reason: String) -> UnitFault {
        self.report.fault = Some(reason.clone());
        UnitFault { reason }
    }

    /// See the module docs, "Safe state". Real time: one command per period.
    pub(crate) fn safe_state(&mut self, ramp_radps2: f64) -> SafeState {
        if self.started_at.is_none() {
            // Never commanded: a speed command now would switch a drive in standby on.
            let state = SafeState {
                reached: true,
                ..SafeState::default()
            };
            self.report.safe_state = Some(state);
            return state;
        }
        let started_ns = clock::now_ns();
        let mut deadline_ns = started_ns;
        let first = self.clock.tick();
        let _ = self.drain(first);
        let fresh_speed = |s: &Self, now: Instant| {
            s.iface
                .readings()
                .shaft_speed_radps
                .filter(|r| r.age(now) <= s.reading_timeout)
                .map(|r| r.value)
        };
        let mut setpoint_radps = fresh_speed(self, first).unwrap_or(self.last_setpoint_radps);
        let max_steps = ((SAFE_RAMP_MAX_S / self.period_s).ceil() as u64).max(1);
        let hold_steps = ((UNCONFIRMED_HOLD_S / self.period_s).ceil() as u64).max(1);
        let mut steps = 0u64;
        let mut held = 0u64;
        let mut reached = false;
        let mut now = first;
        while steps < max_steps {
            let (next, accel) = ramp_toward_zero(setpoint_radps, ramp_radps2, self.period_s);
            setpoint_radps = next;
            let _ = self.exchange(
                now,
                DriveMode::Control(DynoMode::Speed),
                setpoint_radps,
                accel,
                0.0,
            );
            steps += 1;
            if setpoint_radps == 0.0 {
                if fresh_speed(self, now).is_some_and(|w| w.abs() < SAFE_SPEED_RADPS) {
                    reached = true;
                    break;
                }
                held += 1;
                if held >= hold_steps {
                    break;
                }
            }
            deadline_ns += self.period_ns;
            clock::sleep_until_ns(deadline_ns);
            now = self.clock.tick();
            let _ = self.drain(now);
        }
        let standby = self.iface.has_standby();
        if standby {
            for _ in 0..STANDBY_REPEATS {
                deadline_ns += self.period_ns;
                clock::sleep_until_ns(deadline_ns);
                now = self.clock.tick();
                let _ = self.drain(now);
                let _ = self.exchange(now, DriveMode::Standby, 0.0, 0.0, 0.0);
                steps += 1;
            }
        }
        let state = SafeState {
            duration_s: clock::now_ns().saturating_sub(started_ns) as f64 * 1e-9,
            simulated: false,
            steps,
            reached,
            standby,
        };
        self.report.safe_state = Some(state);
        state
    }

    /// The simulated stand on the far end (`interface = "sim"`), e.g. to inject faults.
    pub fn simulated_stand_mut(&mut self) -> Option<&mut SimulatedStand<Loopback>> {
        match &mut self.link {
            Link::Sim { stand, .. } => Some(stand),
            Link::Socket(_) => None,
        }
    }

    /// The counters so far.
    pub(crate) fn report(&self) -> CanReport {
        CanReport {
            bad_frames: bad_frames(self.iface.bad_frames()),
            sim_stand: match &self.link {
                Link::Sim { stand, .. } => Some(stand.report()),
                Link::Socket(_) => None,
            },
            ..self.report.clone()
        }
    }
}

/// Why `interface` cannot be opened, and what to do: one line naming the interface (the dyno
/// prints its unit before it: "dyno[rig]: unit 'front': CAN interface 'vcan0' …").
fn open_refusal(interface: &str, e: &TransportError) -> String {
    let fix = match e {
        TransportError::NoKernelSupport { .. } => format!(
            "this kernel has no SocketCAN (socket(PF_CAN) fails with EAFNOSUPPORT): load the \
             modules (`modprobe can can_raw`, and `modprobe vcan` for a virtual bus), bring the \
             interface up (e.g. `ip link add dev {interface} type vcan && ip link set up \
             {interface}`), or set [unit.can] interface = \"sim\" to run the unit against its \
             simulated stand"
        ),
        TransportError::NoSuchInterface { .. } => format!(
            "no interface '{interface}' on this machine: check the name (`ip link show`), bring \
             it up (`ip link set up {interface}`; a virtual bus: `ip link add dev {interface} \
             type vcan`), or set [unit.can] interface = \"sim\""
        ),
        other => format!("{other}"),
    };
    format!("CAN interface '{interface}' cannot be opened: {fix}; nothing was started")
}
