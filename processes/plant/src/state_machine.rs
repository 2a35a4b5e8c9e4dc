//! The rig's life, as the plant runs it: idle → armed → running → stopping → stopped, or fault.
//!
//! ```text
//!  idle ──hellos──▶ armed ──▶ running ──stop request / fault (controlled stop)──▶ stopping
//!    │                          │  │                                                │
//!    └─refused─▶ fault ◀────────┘  └─end of cycle, signal, e-stop─▶ stopped ◀──standstill
//!                  ▲                                                                │
//!                  └────────── torque-off, stop timeout, a fault caused the stop ◀──┘
//! ```
//!
//! Every transition is published on the status topic with its reason and kept for the summary;
//! every reaction (controlled stop, torque-off) is kept too, with the first fault. Everything
//! here runs inside the tick, so the records are fixed arrays and reasons fixed strings.
//!
//! A controlled stop commands every unit to zero torque (pedal and regeneration 0, carried in
//! each command with the state `stopping`) and brakes the virtual vehicle along a speed ramp of
//! `[safety] stop_decel_mps2`, so each dyno's speed setpoint ramps to zero with the wheel it
//! follows. It ends at standstill, or after `stop_timeout_s` with a torque-off. A torque-off
//! ends the run at once: the terminal state in every command tells each unit to bring its stand
//! to its safe state by itself.

use crate::supervise::{Reason, reaction_wire};
use hilrig_config::{Reaction, Rig};
use hilrig_ipc_schema::{FixedStr, RigEvent, RigState, event_kind, reaction};
use hilrig_plant_core::StopRamp;
use hilrig_results::{ReactionRecord, TransitionRecord};

/// One thing that happened, as kept in the loop (fixed size).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Record {
    pub(crate) tick: u64,
    pub(crate) time_s: f64,
    /// A [`RigState::to_wire`] (transitions) or a [`reaction`] value (reactions).
    pub(crate) code: u32,
    pub(crate) reason: Reason,
}

/// The first `N` records and how many there were.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Book<const N: usize> {
    items: [Record; N],
    len: usize,
    pub(crate) total: u64,
}

impl<const N: usize> Book<N> {
    fn new() -> Self {
        Self {
            items: [Record::default(); N],
            len: 0,
            total: 0,
        }
    }

    fn push(&mut self, record: Record) {
        if self.len < N {
            self.items[self.len] = record;
            self.len += 1;
        }
        self.total += 1;
    }

    pub(crate) fn iter(&self) -> impl Iterator<Item = &Record> {
        self.items[..self.len].iter()
    }
}

impl Record {
    pub(crate) fn transition(&self) -> TransitionRecord {
        TransitionRecord {
            state: RigState::from_wire(self.code).name().to_string(),
            tick: self.tick,
            time_s: self.time_s,
            reason: self.reason.as_str().to_string(),
        }
    }

    pub(crate) fn reaction(&self) -> ReactionRecord {
        ReactionRecord {
            reaction: reaction::name(self.code).to_string(),
            tick: self.tick,
            time_s: self.time_s,
            reason: self.reason.as_str().to_string(),
        }
    }
}

/// How a stop request reached the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Via {
    /// `hilrig stop` over the control service.
    Service,
    /// The e-stop signal (`hilrig stop --estop` when the control service cannot be reached).
    Signal,
}

/// A controlled stop in progress.
#[derive(Clone, Copy, Debug)]
struct StopPlan {
    started_time_s: f64,
    from_speed_mps: f64,
    /// `Stopped` when requested, `Fault` when a fault asked for it.
    end_state: RigState,
}

/// Where the plant's loop is and what it has done.
pub(crate) struct StateMachine {
    /// `Running` or `Stopping` while the loop ticks; the last state entered otherwise.
    pub(crate) state: RigState,
    stop: Option<StopPlan>,
    /// Set when the loop must end, with the final state.
    pub(crate) end: Option<RigState>,
    /// Why the run ended (the first fault or request when one caused it).
    pub(crate) end_reason: Reason,
    /// The run was ended on request (control service, signal), not by a fault or completion.
    pub(crate) on_request: bool,
    pub(crate) first_fault: Option<Record>,
    pub(crate) reactions: Book<32>,
    pub(crate) transitions: Book<16>,
    standstill_after_s: Option<f64>,
    stop_decel_mps2: f64,
    stop_timeout_s: f64,
    stop_below_mps: f64,
}

/// Where a [`RigEvent`] came from, for [`StateMachine::react`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cause<'a> {
    pub(crate) kind: u32,
    pub(crate) unit_index: Option<usize>,
    /// Channel name of a limit, or empty.
    pub(crate) channel: &'a str,
    pub(crate) value: f64,
    pub(crate) threshold: f64,
}

impl Cause<'_> {
    pub(crate) fn new(kind: u32) -> Self {
        Self {
            kind,
            unit_index: None,
            channel: "",
            value: f64::NAN,
            threshold: f64::NAN,
        }
    }
}

/// What the tick must do with the ports after [`StateMachine`] changed something.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Publish {
    /// A status and/or an event to send.
    Status(RigState, Reason),
}

impl StateMachine {
    pub(crate) fn new(rig: &Rig) -> Self {
        Self {
            state: RigState::Idle,
            stop: None,
            end: None,
            end_reason: Reason::empty(),
            on_request: false,
            first_fault: None,
            reactions: Book::new(),
            transitions: Book::new(),
            standstill_after_s: None,
            stop_decel_mps2: rig.safety.stop_decel_mps2,
            stop_timeout_s: rig.safety.stop_timeout_s,
            stop_below_mps: rig.run.stop_below_mps.max(0.01),
        }
    }

    /// Enters `state`; returns the status to publish.
    pub(crate) fn enter(
        &mut self,
        state: RigState,
        tick: u64,
        time_s: f64,
        reason: &str,
    ) -> Publish {
        let reason = FixedStr::new_truncated(reason);
        self.state = state;
        self.transitions.push(Record {
            tick,
            time_s,
            code: state.to_wire(),
            reason,
        });
        Publish::Status(state, reason)
    }

    /// Ends the loop now in `state`.
    pub(crate) fn end_now(&mut self, state: RigState, reason: Reason) {
        if self.end.is_none() {
            self.end = Some(state);
            self.end_reason = reason;
        }
    }

    /// A fault or a limit: records it, and runs `reaction`. Returns the event to publish and,
    /// when the state changes, the status.
    pub(crate) fn react(
        &mut self,
        cause: Cause,
        reaction: Reaction,
        reason: Reason,
        tick: u64,
        time_s: f64,
        speed_mps: f64,
    ) -> (RigEvent, Option<Publish>) {
        let event = RigEvent {
            tick,
            time_s,
            kind: cause.kind,
            reaction: reaction_wire(reaction),
            unit_index: cause.unit_index.map_or(u32::MAX, |u| u as u32),
            reserved: 0,
            value: cause.value,
            threshold: cause.threshold,
            channel: FixedStr::new_truncated(cause.channel),
            reason,
        };
        if reaction == Reaction::Warn {
            return (event, None);
        }
        let record = Record {
            tick,
            time_s,
            code: reaction_wire(reaction),
            reason,
        };
        if self.first_fault.is_none() {
            self.first_fault = Some(record);
            self.end_reason = reason;
            self.on_request = false;
        }
        // A stop already under way on request becomes a fault stop.
        if let Some(plan) = self.stop.as_mut() {
            plan.end_state = RigState::Fault;
        }
        match reaction {
            Reaction::Warn => unreachable!(),
            Reaction::ControlledStop if self.state == RigState::Running => {
                let publish = self.begin_stop(record, RigState::Fault, speed_mps);
                (event, Some(publish))
            }
            // Already stopping: the stop goes on (the unit at fault is out of it).
            Reaction::ControlledStop => (event, None),
            Reaction::TorqueOff => {
                self.reactions.push(record);
                self.end_now(RigState::Fault, reason);
                (event, None)
            }
        }
    }

    /// A stop (`estop = false`) or e-stop request from the control service.
    pub(crate) fn request(
        &mut self,
        estop: bool,
        pid: u32,
        via: Via,
        tick: u64,
        time_s: f64,
        speed_mps: f64,
    ) -> (RigEvent, Option<Publish>) {
        use core::fmt::Write;
        let mut reason = Reason::empty();
        let what = if estop { "e-stop" } else { "stop" };
        let _ = match via {
            Via::Service => write!(
                reason,
                "{what} requested over the control service (pid {pid})"
            ),
            Via::Signal => write!(
                reason,
                "{what} by signal {} (pid {pid})",
                hilrig_runtime::shutdown::ESTOP_SIGNAL_NAME
            ),
        };
        let reaction = if estop {
            Reaction::TorqueOff
        } else {
            Reaction::ControlledStop
        };
        let event = RigEvent {
            tick,
            time_s,
            kind: event_kind::STOP_REQUEST,
            reaction: reaction_wire(reaction),
            unit_index: u32::MAX,
            reserved: 0,
            value: f64::NAN,
            threshold: f64::NAN,
            channel: FixedStr::empty(),
            reason,
        };
        let record = Record {
            tick,
            time_s,
            code: reaction_wire(reaction),
            reason,
        };
        if self.first_fault.is_none() {
            self.on_request = true;
            self.end_reason = reason;
        }
        if estop {
            self.reactions.push(record);
            let end_state = if self.first_fault.is_some() {
                RigState::Fault
            } else {
                RigState::Stopped
            };
            self.end_now(end_state, reason);
            return (event, None);
        }
        if self.state != RigState::Running {
            return (event, None);
        }
        let publish = self.begin_stop(record, RigState::Stopped, speed_mps);
        (event, Some(publish))
    }

    /// Starts a controlled stop at `record`'s tick and time from `speed_mps`, to end in
    /// `end_state`; returns the `stopping` status to publish.
    fn begin_stop(&mut self, record: Record, end_state: RigState, speed_mps: f64) -> Publish {
        self.reactions.push(record);
        self.stop = Some(StopPlan {
            started_time_s: record.time_s,
            from_speed_mps: speed_mps.max(0.0),
            end_state,
        });
        self.enter(
            RigState::Stopping,
            record.tick,
            record.time_s,
            record.reason.as_str(),
        )
    }

    /// In a controlled stop: the speed ramp the brake follows. `None` while running.
    pub(crate) fn stop_ramp(&self) -> Option<StopRamp> {
        self.stop.map(|plan| StopRamp {
            started_time_s: plan.started_time_s,
            from_speed_mps: plan.from_speed_mps,
            decel_mps2: self.stop_decel_mps2,
        })
    }

    /// After a tick in a controlled stop: standstill ends it in its end state, the timeout with
    /// a torque-off. Returns the event to publish on a timeout.
    pub(crate) fn check_stop(
        &mut self,
        tick: u64,
        time_s: f64,
        speed_mps: f64,
    ) -> Option<RigEvent> {
        let plan = self.stop?;
        if self.end.is_some() {
            return None;
        }
        let took_s = time_s - plan.started_time_s;
        if speed_mps.abs() < self.stop_below_mps {
            let reason = self.end_reason;
            self.end_now(plan.end_state, reason);
            self.standstill_after_s = Some(took_s);
            return None;
        }
        if took_s > self.stop_timeout_s {
            use core::fmt::Write;
            let mut reason = Reason::empty();
            let _ = write!(
                reason,
                "controlled stop not at standstill after {:.1} s ({:.2} m/s): torque-off",
                self.stop_timeout_s, speed_mps
            );
            let record = Record {
                tick,
                time_s,
                code: reaction::TORQUE_OFF,
                reason,
            };
            self.reactions.push(record);
            if self.first_fault.is_none() {
                self.first_fault = Some(record);
            }
            let end_reason = self.end_reason;
            self.end_now(RigState::Fault, end_reason);
            return Some(RigEvent {
                tick,
                time_s,
                kind: event_kind::STOP_TIMEOUT,
                reaction: reaction::TORQUE_OFF,
                unit_index: u32::MAX,
                reserved: 0,
                value: speed_mps,
                threshold: self.stop_below_mps,
                channel: FixedStr::new_truncated("plant.speed_mps"),
                reason,
            });
        }
        None
    }

    /// How long the controlled stop took to standstill, s (`None` without one, or when it
    /// ended otherwise).
    pub(crate) fn standstill_after_s(&self) -> Option<f64> {
        self.standstill_after_s
    }
}
