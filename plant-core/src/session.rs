//! The first check of every unit answer: is it this run's?
//!
//! A unit's answer blackboard is shared memory any process of the same user may map (iceoryx2
//! trusts the same uid). A process left over from an earlier run, a second run on the same
//! prefix, or one that writes a captured answer back cannot be told from the unit by the bytes
//! it writes — except by the session id: 64 random bits the plant draws at start-up, carried in
//! every command and in the rig description, echoed by the unit in every answer. An answer with
//! another id is *foreign*: it is never integrated, never judged as the unit's (a foreign
//! "ended" status does not take the unit out, a foreign torque is not a plausibility fault of
//! the unit), only counted. The unit's own answers keep being taken; if foreign writes keep
//! displacing them, the unit looks silent and the staleness budget (or the lockstep timeout)
//! ends the run as for any silent unit, with the foreign answers named.
//!
//! [`AnswerGate`] is that check for one unit, together with telling a new write from the one
//! already seen: what the plant's blackboard read does before anything else looks at an answer.
//! Answers of `backend = "virtual"` units never cross shared memory and do not pass it.

use hilrig_ipc_schema::AxleFeedback;
#[cfg(test)]
use hilrig_ipc_schema::NO_SESSION;

/// What one look at a unit's answer blackboard found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Seen {
    /// The same write as last time (or the blackboard's initial value): nothing new.
    Nothing,
    /// A new answer of this run: the unit's own.
    Own,
    /// A new write with another session id: foreign, counted, not to be used.
    Foreign,
}

/// One unit's answer blackboard as the plant sees it. Fixed size, no allocation.
#[derive(Clone, Copy, Debug)]
pub struct AnswerGate {
    session_id: u64,
    /// `answered_ns` of the last write seen (own or foreign); a write is new when it differs.
    seen_ns: u64,
    /// Foreign writes seen so far.
    foreign: u64,
}

impl AnswerGate {
    /// The gate of a run with `session_id` (not [`hilrig_ipc_schema::NO_SESSION`]).
    pub const fn new(session_id: u64) -> Self {
        AnswerGate {
            session_id,
            seen_ns: 0,
            foreign: 0,
        }
    }

    /// Classifies the blackboard's current value. The session id is checked before anything
    /// else about the answer: a foreign one is only counted.
    pub fn look(&mut self, answer: &AxleFeedback) -> Seen {
        if answer.answered_ns == self.seen_ns {
            return Seen::Nothing;
        }
        self.seen_ns = answer.answered_ns;
        if answer.session_id == self.session_id {
            Seen::Own
        } else {
            self.foreign += 1;
            Seen::Foreign
        }
    }

    /// Foreign writes seen so far (kept across [`AnswerGate::forget`]: they are the run's).
    pub const fn foreign(&self) -> u64 {
        self.foreign
    }

    /// The unit's process went away (a restarted one writes a fresh blackboard): the next
    /// write is new whatever its time.
    pub fn forget(&mut self) {
        self.seen_ns = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RUN: u64 = 0x5eed_0000_0000_0001;

    fn answer(session_id: u64, answered_ns: u64, torque: f64) -> AxleFeedback {
        AxleFeedback {
            session_id,
            answered_ns,
            shaft_torque_nm: torque,
            ..Default::default()
        }
    }

    #[test]
    fn only_this_runs_answers_are_taken_and_every_foreign_write_is_counted() {
        let mut gate = AnswerGate::new(RUN);
        // The blackboard's initial value is nothing, not a foreign answer.
        assert_eq!(gate.look(&AxleFeedback::default()), Seen::Nothing);
        assert_eq!(gate.look(&answer(RUN, 10, 5.0)), Seen::Own);
        assert_eq!(gate.look(&answer(RUN, 10, 5.0)), Seen::Nothing);
        // A captured answer of another run, written over the unit's.
        let forged = answer(RUN ^ 1, 7, 123.456);
        assert_eq!(gate.look(&forged), Seen::Foreign);
        assert_eq!(gate.look(&forged), Seen::Nothing, "the same write once");
        // The unit's next answer is taken again; the forger's next write counted again.
        assert_eq!(gate.look(&answer(RUN, 20, 6.0)), Seen::Own);
        assert_eq!(gate.look(&forged), Seen::Foreign);
        // An answer written before the unit knew its run is foreign too.
        assert_eq!(gate.look(&answer(NO_SESSION, 30, 0.0)), Seen::Foreign);
        assert_eq!(gate.foreign(), 3);
    }

    #[test]
    fn a_forgotten_unit_is_seen_afresh_and_the_count_stays() {
        let mut gate = AnswerGate::new(RUN);
        assert_eq!(gate.look(&answer(RUN ^ 2, 10, 1.0)), Seen::Foreign);
        gate.forget();
        assert_eq!(gate.look(&answer(RUN, 10, 1.0)), Seen::Own);
        assert_eq!(gate.foreign(), 1);
    }
}
