//! Stage *take answers*: each unit's newest answer, supervised before it may enter the model.
//!
//! Per unit, in config order: foreign writes on its answer blackboard (another session id: a
//! stale writer, another run, a replayed capture) were already set aside by the read, which
//! takes only this run's answers; here they are counted and, the first time, recorded as a
//! warning, never as the unit's fault. Then: a unit that is out contributes nothing; an answer that says the
//! unit ended takes it out; a fresh answer is checked for plausibility and its tick echo
//! (`supervise`), and only an accepted one becomes the unit's last valid answer; lateness is
//! judged against the unit's own latency budget, and a unit late beyond its staleness budget is
//! lost. The answer the step then uses (fresh or the last valid one again) goes to the tick's
//! computation and to the recording, with the tick that used it — replay feeds exactly these
//! back.

use crate::state_machine::Cause;
use crate::supervise::{CountRejection, Reason, check_answer};
use crate::tick_loop::PlantLoop;
use core::fmt::Write;
use hilrig_config::{InvalidFeedback, Mode, Reaction};
use hilrig_ipc_schema::{AxleFeedback, event_kind, unit_status};
use hilrig_results::Rejected;

/// Per-unit bookkeeping of the loop (fixed size, no allocation).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct UnitTrack {
    /// Last feedback accepted.
    pub(crate) last: AxleFeedback,
    /// Has any feedback been accepted yet?
    pub(crate) seen: bool,
    /// The unit is out of the rig (lost, left, or its answers refused): the plant neither waits
    /// for it nor integrates anything from it.
    pub(crate) lost: bool,
    /// Consecutive ticks without a fresh answer.
    pub(crate) stale_ticks: u64,
    /// Of those, the ticks whose period the plant itself overran (no unit could answer them).
    pub(crate) stale_overrun_ticks: u64,
    /// Ticks on which this unit's answer was late.
    pub(crate) late: u64,
    /// Answers refused by the plausibility checks, per kind.
    pub(crate) rejected: Rejected,
    /// Shaft energy, motoring (≥ 0) and generating (≤ 0), J.
    pub(crate) energy_pos_j: f64,
    pub(crate) energy_neg_j: f64,
}

/// What taking one unit's answer gave the loop round trip.
enum Taken {
    /// The unit is out (or left this tick): it has no say in the round trip.
    Out,
    /// The step uses an answer to the previous command, given at `answered_ns` (its clock).
    OnTime { answered_ns: u64 },
    /// The step uses an older answer (or none yet).
    NotOnTime,
}

impl PlantLoop<'_> {
    /// Every unit's answer for this tick's step; in realtime, the loop round trip of a tick
    /// whose every answer is to the previous command.
    pub(crate) fn take_answers(&mut self) {
        let mut answered_ns: u64 = 0;
        let mut all_answered = self.tick > 0;
        for ui in 0..self.unit_count {
            match self.take_answer(ui) {
                Taken::Out => {}
                Taken::OnTime { answered_ns: ns } => answered_ns = answered_ns.max(ns),
                Taken::NotOnTime => all_answered = false,
            }
        }
        if self.mode == Mode::Realtime && all_answered && self.process_units > 0 {
            self.timing.round_trip_until(answered_ns);
        }
    }

    /// Unit `ui`'s answer: supervised, accepted into the computation and recorded.
    fn take_answer(&mut self, ui: usize) -> Taken {
        self.note_foreign(ui);
        if self.tracks[ui].lost {
            self.core.accept(ui, None, false);
            return Taken::Out;
        }
        let mut answer = AxleFeedback::default();
        let fresh = self.tick > 0 && self.read_answer(ui, &mut answer);
        if fresh && answer.status & unit_status::ENDED != 0 {
            self.unit_ended(ui, &answer);
            self.core.accept(ui, None, false);
            return Taken::Out;
        }
        let on_time = fresh && self.supervise(ui, &answer);
        if self.tick > 0 {
            self.judge_lateness(ui, on_time);
        }
        let track = self.tracks[ui];
        let usable = track.seen && !track.lost;
        self.core.accept(ui, usable.then_some(&track.last), on_time);
        if usable {
            self.ports.record_feedback(ui, &track.last, self.tick);
            self.book_shaft_energy(ui);
        }
        if self.tick > 0 && on_time {
            Taken::OnTime {
                answered_ns: track.last.answered_ns,
            }
        } else {
            Taken::NotOnTime
        }
    }

    /// Unit `ui`'s newest answer into `out`: a virtual unit's from the plant's own step, any
    /// other's from its answer blackboard. True if one arrived since the last read.
    pub(crate) fn read_answer(&mut self, ui: usize, out: &mut AxleFeedback) -> bool {
        if self.virtuals.is_virtual(ui) {
            self.virtuals.take(ui, out)
        } else {
            self.ports.read_feedback(ui, out)
        }
    }

    /// Counts the foreign writes the reads of unit `ui`'s blackboard set aside; the first one
    /// is recorded (a warning: the unit's own answers are still taken).
    fn note_foreign(&mut self, ui: usize) {
        let seen = self.ports.foreign_answers(ui);
        let track = &mut self.tracks[ui];
        if seen == track.rejected.foreign {
            return;
        }
        let first = track.rejected.foreign == 0;
        track.rejected.foreign = seen;
        if !first {
            return;
        }
        let mut reason = Reason::empty();
        let _ = write!(
            reason,
            "unit '{}': a foreign answer (another session's: a stale or foreign writer) \
             ignored; its own answers are still taken",
            self.rig.units[ui].id
        );
        let mut cause = crate::state_machine::Cause::new(event_kind::FEEDBACK_REJECTED);
        cause.unit_index = Some(ui);
        self.react(cause, Reaction::Warn, reason);
    }

    /// The unit left on its own (its fault, its watchdog, a signal): it is out.
    fn unit_ended(&mut self, ui: usize, answer: &AxleFeedback) {
        self.tracks[ui].lost = true;
        let mut reason = Reason::empty();
        let _ = write!(reason, "unit '{}' left the rig (", self.rig.units[ui].id);
        let mut first = true;
        for (bit, name) in [
            (unit_status::FAULT, "fault"),
            (unit_status::WATCHDOG, "watchdog"),
            (unit_status::SAFE_STATE, "safe state"),
        ] {
            if answer.status & bit != 0 {
                let _ = write!(reason, "{}{name}", if first { "" } else { ", " });
                first = false;
            }
        }
        let _ = write!(reason, "): see its log");
        self.lose_unit(ui, event_kind::UNIT_ENDED, reason);
    }

    /// A fresh answer's plausibility and tick echo: accepted, it becomes the unit's last valid
    /// answer (true when it answers the previous command); refused, it is counted and reacted
    /// to as `[safety] invalid_feedback` says.
    fn supervise(&mut self, ui: usize, answer: &AxleFeedback) -> bool {
        let unit = &self.rig.units[ui];
        let track = &mut self.tracks[ui];
        let expected = self.tick.wrapping_sub(1);
        let accepted = track.seen.then_some(track.last.tick_echo);
        let rejection = match check_answer(unit, answer, accepted, expected) {
            Ok(()) => {
                track.last = *answer;
                track.seen = true;
                return answer.tick_echo == expected;
            }
            Err(rejection) => rejection,
        };
        track.rejected.count(&rejection);
        let reaction = match self.rig.safety.invalid_feedback {
            InvalidFeedback::Fault => Reaction::ControlledStop,
            InvalidFeedback::Reject => Reaction::Warn,
        };
        if reaction == Reaction::ControlledStop {
            // A unit whose answers cannot be trusted is out of the stop too.
            track.lost = true;
        }
        let mut cause = Cause::new(event_kind::FEEDBACK_REJECTED);
        cause.unit_index = Some(ui);
        cause.value = rejection.value();
        let reason = rejection.describe(&unit.id);
        self.react(cause, reaction, reason);
        false
    }

    /// Late or not is judged against the unit's own latency budget (a remote unit's round
    /// trip may take a tick or two): the answer the step uses is on time when it answers one
    /// of the last `latency_budget_ticks + 1` commands. Late beyond the staleness budget, the
    /// unit is lost. A tick whose period the plant overran (its commands went out after the
    /// deadline) does not count against the unit: it had no period to answer in. Silent for
    /// more than the budget in such ticks, the fault is the plant's overrun, not the unit's.
    fn judge_lateness(&mut self, ui: usize, on_time: bool) {
        let unit = &self.rig.units[ui];
        let track = &mut self.tracks[ui];
        let expected = self.tick.wrapping_sub(1);
        let within_budget =
            on_time || (track.seen && track.last.tick_echo + unit.latency_budget_ticks >= expected);
        if within_budget {
            track.stale_ticks = 0;
            track.stale_overrun_ticks = 0;
            return;
        }
        track.late += 1;
        self.late_total += 1;
        track.stale_ticks += 1;
        if self.timing.overran {
            track.stale_overrun_ticks += 1;
        }
        if track.lost {
            return;
        }
        let own_ticks = track.stale_ticks - track.stale_overrun_ticks;
        if own_ticks > unit.stale_feedback_ticks {
            track.lost = true;
            let mut reason = Reason::empty();
            let _ = write!(
                reason,
                "unit '{}' did not answer for {own_ticks} ticks (staleness budget {} ticks)",
                unit.id, unit.stale_feedback_ticks
            );
            if track.stale_overrun_ticks > 0 {
                let overran = track.stale_overrun_ticks;
                let _ = write!(reason, ", besides {overran} ticks the plant overran");
            }
            foreign_seen(&mut reason, track.rejected.foreign);
            self.lose_unit(ui, event_kind::UNIT_LOST, reason);
        } else if track.stale_overrun_ticks > unit.stale_feedback_ticks {
            let overrun_ticks = track.stale_overrun_ticks;
            self.plant_overran(ui, overrun_ticks);
        }
    }

    /// The plant's own overrun left unit `ui` no period to answer for `ticks` ticks, more than
    /// its staleness budget: the plant cannot keep the rig's rate, so torque goes off, with the
    /// plant named as the cause (once).
    fn plant_overran(&mut self, ui: usize, ticks: u64) {
        if self.overrun_blamed {
            return;
        }
        self.overrun_blamed = true;
        let (_, compute_max_ns, _) = self.timing.maxima_ns();
        let mut reason = Reason::empty();
        let _ = write!(
            reason,
            "the plant overran for {} periods (compute up to {:.2} ms, period {:.2} ms): unit \
             '{}' had no time to answer for {ticks} ticks",
            self.timing.deadline_misses,
            compute_max_ns as f64 / 1e6,
            self.timing.period_ns() as f64 / 1e6,
            self.rig.units[ui].id,
        );
        self.react(Cause::new(event_kind::OVERRUN), Reaction::TorqueOff, reason);
    }

    /// The shaft energy of the answer the step uses, motoring and generating apart.
    fn book_shaft_energy(&mut self, ui: usize) {
        let period_s = self.rig.period_s();
        let track = &mut self.tracks[ui];
        let power_w = track.last.shaft_torque_nm * track.last.shaft_speed_radps;
        if power_w >= 0.0 {
            track.energy_pos_j += power_w * period_s;
        } else {
            track.energy_neg_j += power_w * period_s;
        }
    }
}

/// Adds to a lost unit's reason that foreign answers were seen on its blackboard (they may have
/// displaced its own), when there were any.
pub(crate) fn foreign_seen(reason: &mut Reason, foreign: u64) {
    if foreign > 0 {
        let _ = write!(
            reason,
            "; {foreign} foreign answers seen (another session's writer)"
        );
    }
}
