//! The end of a run: lockstep's last answers, the terminal state to every unit and logger, and
//! the one place that completes the plant's report.

use crate::report::energy_report;
use crate::start::apply;
use crate::state_machine::{Record, StateMachine};
use crate::tick_loop::PlantLoop;
use hilrig_config::{Backend, Mode};
use hilrig_ipc_schema::RigState;
use hilrig_plant_core::ErrorAcc;
use hilrig_results::{LimitReport, PlantReport, ReactionRecord, Rejected, SpeedError, UnitEnergy};
use std::time::Instant;

/// How a run ended, as the report tells it.
pub(crate) struct Ending {
    /// The terminal state.
    pub(crate) state: RigState,
    /// The report's end reason.
    pub(crate) reason: String,
    /// A fault's time, s, and what it was (the report's fault line).
    pub(crate) fault_time_s: f64,
    pub(crate) fault_reason: String,
    /// Stopped by a signal or a request rather than run to its end.
    pub(crate) aborted: bool,
}

impl Ending {
    /// A run that ends before its first tick, at time 0 (a fault, or stopped while armed).
    pub(crate) fn refused(state: RigState, reason: String) -> Ending {
        Ending {
            state,
            fault_time_s: 0.0,
            fault_reason: reason.clone(),
            reason,
            aborted: state != RigState::Fault,
        }
    }
}

/// A wait before the first tick that ended without its units (or logger): `stopped` (exit 3)
/// when a signal ended it, `fault` (exit 1) when a unit was refused or never came.
impl From<String> for Ending {
    fn from(reason: String) -> Ending {
        let state = if hilrig_runtime::shutdown::requested().is_some() {
            RigState::Stopped
        } else {
            RigState::Fault
        };
        Ending::refused(state, reason)
    }
}

/// What every run's report says of its end: outcome, end reason, first fault, reactions,
/// transitions and wall time.
pub(crate) fn complete_report(
    report: &mut PlantReport,
    sm: &StateMachine,
    ending: &Ending,
    first_fault: Option<ReactionRecord>,
    wall_start: Instant,
) {
    if ending.state == RigState::Fault {
        report.fault(ending.fault_time_s, &ending.fault_reason);
    }
    if ending.aborted {
        report.aborted = true;
    }
    report.finish();
    report.end_reason = ending.reason.clone();
    report.first_fault = first_fault;
    report.reactions = sm.reactions.iter().map(Record::reaction).collect();
    report.transitions = sm.transitions.iter().map(Record::transition).collect();
    report.wall_time_s = wall_start.elapsed().as_secs_f64();
}

impl PlantLoop<'_> {
    /// Lockstep collects the answers to the last tick, so every run records the same samples,
    /// and records them as the next tick would have consumed them (every lockstep recording
    /// ends with the answer to its last command). Not after a fault or a signal.
    pub(crate) fn wind_down(&mut self) {
        let end_state = self.sm.end.unwrap_or(RigState::Stopped);
        if self.mode != Mode::Lockstep
            || end_state == RigState::Fault
            || self.report.aborted
            || self.tick == 0
        {
            return;
        }
        let live = self.live_units();
        let window = self
            .wait_logger
            .then_some((&mut self.logger_tick, self.tick, 1));
        let _ = self.ports.await_answers(
            &live[..self.unit_count],
            self.lockstep_timeout_ns,
            &self.handoff,
            window,
        );
        for ui in 0..self.unit_count {
            if self.tracks[ui].lost {
                continue;
            }
            let mut last = self.tracks[ui].last;
            if self.read_answer(ui, &mut last) {
                self.ports.record_feedback(ui, &last, self.tick);
            }
            self.tracks[ui].last = last;
        }
    }

    /// Tells every unit and logger the terminal state and completes the report.
    pub(crate) fn finish(mut self) -> PlantReport {
        let end_state = self.sm.end.unwrap_or(RigState::Stopped);
        let final_time_s = self.core.state().time_s;
        let reason = match self.sm.standstill_after_s() {
            Some(took_s) => format!(
                "{} (controlled stop to standstill in {took_s:.2} s)",
                self.sm.end_reason
            ),
            None => self.sm.end_reason.as_str().to_string(),
        };
        let final_words = match end_state {
            RigState::Fault => format!("fault: {reason}"),
            _ => reason.clone(),
        };
        let ending = Ending {
            state: end_state,
            fault_time_s: self.sm.first_fault.map_or(final_time_s, |f| f.time_s),
            fault_reason: self.sm.end_reason.as_str().to_string(),
            aborted: self.sm.on_request && end_state != RigState::Fault,
            reason,
        };
        let publish = self
            .sm
            .enter(end_state, self.tick, final_time_s, &final_words);
        apply(&mut self.ports, publish, self.tick, final_time_s);
        self.ports
            .publish_terminal(self.rig, end_state, self.tick, final_time_s);
        let first_fault = self.sm.first_fault.map(|r| r.reaction());
        if let Some(seq) = &self.plan {
            self.report.test = Some(crate::test_plan::test_report(
                seq,
                end_state,
                ending.aborted,
            ));
        }
        complete_report(
            &mut self.report,
            &self.sm,
            &ending,
            first_fault,
            self.wall_start,
        );
        self.report_run();
        // Publishes what is still queued for loggers and keeps every port a moment, so units
        // and loggers read the terminal command and state before they disappear.
        let PlantLoop {
            ports,
            report,
            reporter,
            ..
        } = self;
        drop(reporter);
        ports.finish();
        report
    }

    /// What the loop measured: ticks, time, limits, timing, speed error, per-unit energies and
    /// the DC circuit's books.
    fn report_run(&mut self) {
        let rig = self.rig;
        let report = &mut self.report;
        let state = self.core.state();
        report.ticks = self.tick;
        report.sim_time_s = state.time_s;
        report.limits = self
            .limits
            .iter()
            .map(|w| LimitReport {
                channel: w.limit.name.clone(),
                warnings: w.warnings,
                tripped: w.trips > 0,
            })
            .collect();
        report.deadline_misses = self.timing.deadline_misses;
        report.timing = self.timing.report(
            self.grant.line(),
            self.at_tick_end.allocations - self.at_start.allocations,
            self.at_tick_end.loans - self.at_start.loans,
            self.at_tick_end.ipc_allocations - self.at_start.ipc_allocations,
            self.ports.fanout_dropped(),
        );
        if self.mode == Mode::Lockstep {
            report.timing.lockstep_handoff = self.handoff.describe();
            report.timing.lockstep_waits_awake = self.waits_awake;
            report.timing.lockstep_waits_slept = self.waits_slept;
        }
        report.late_feedback = self.late_total;
        report.final_speed_kmh = state.speed_mps * 3.6;
        report.distance_m = state.distance_m;
        report.speed_error_kmh = speed_error(&self.core.errors);
        report.units = rig
            .units
            .iter()
            .zip(&self.tracks)
            .enumerate()
            .map(|(ui, (u, track))| UnitEnergy {
                id: u.id.clone(),
                axle: rig.axles[u.axle].id.clone(),
                energy_kwh_positive: track.energy_pos_j / 3.6e6,
                energy_kwh_negative: track.energy_neg_j / 3.6e6,
                late_feedback: track.late,
                // Foreign writes seen up to the last read, the run's end included.
                rejected: Rejected {
                    foreign: self.ports.foreign_answers(ui),
                    ..track.rejected
                },
                lost: track.lost,
                backend: match u.backend {
                    Backend::Sim(_) => "sim",
                    Backend::Can(_) => "can",
                    Backend::Virtual(_) => "virtual",
                }
                .to_string(),
            })
            .collect();
        report.energy = self
            .core
            .energy()
            .map(|system| energy_report(rig, system, self.core.energy_limited_ticks()));
    }
}

/// The speed error against the cycle from its accumulators, km/h (0 without samples).
fn speed_error(errors: &ErrorAcc) -> SpeedError {
    let n = errors.count as f64;
    SpeedError {
        mean_abs: if errors.count > 0 {
            errors.sum_abs / n
        } else {
            0.0
        },
        rms: if errors.count > 0 {
            (errors.sum_sq / n).sqrt()
        } else {
            0.0
        },
        max_abs: errors.max_abs,
    }
}
