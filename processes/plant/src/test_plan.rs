//! The test plan in the plant's loop: stage *plan* gives the driver the current step's target
//! before the vehicle step and hands the sequencer the tick's channels after it; the run ends
//! when the last step has; the plan's results go into the plant's report.
//!
//! The sequencer's tables are sized before the loop starts ([`hilrig_plan::Sequencer::new`]),
//! so the stage allocates nothing; the directive depends only on the plan and simulated time,
//! so lockstep runs of a plan repeat bit for bit.

use crate::state_machine::Cause;
use crate::supervise::Reason;
use crate::tick_loop::PlantLoop;
use hilrig_ipc_schema::{FixedStr, RigEvent, RigState, event_kind, reaction};
use hilrig_model::Conditions;
use hilrig_plan::compliance::TraceCompliance;
use hilrig_plan::{Directive, Parameter, Sequencer, Severity, StepOutcome, Verdict};
use hilrig_plant_core::channels::channel_value;
use hilrig_results::{CheckReport, ExcursionReport, StepReport, TestReport};
use std::collections::BTreeMap;
use std::fmt::Write as _;

impl PlantLoop<'_> {
    /// The plan's directive for this tick: while the rig runs and the plan has steps left.
    pub(crate) fn plan_directive(&mut self) -> Option<Directive> {
        let time_s = self.core.state().time_s;
        match (self.sm.state, self.plan.as_mut()) {
            (RigState::Running, Some(seq)) => seq.target(time_s),
            _ => None,
        }
    }

    /// Stage *plan*, after the step: the measures take the tick's channels, a step whose end
    /// came ends. No allocation.
    pub(crate) fn follow_plan(&mut self) {
        let Some(seq) = self.plan.as_mut() else {
            return;
        };
        if self.sm.state != RigState::Running {
            return;
        }
        let state = self.core.state();
        let tracks = &self.tracks;
        let ended = seq.observe(state.time_s, |channel| {
            channel_value(channel, state, |ui| {
                let t = &tracks[ui];
                (t.seen && !t.lost).then_some(t.last)
            })
        });
        if let Some(index) = ended {
            self.record_step_end(index);
        }
    }

    /// Records each run-time parameter the plan's directive changes, before the step that
    /// applies it: `/rig/events` `PARAMETER_SET` (key, old, new, and the plan's step as the
    /// source). No allocation.
    pub(crate) fn record_settings(&mut self, d: &Directive) {
        if d.conditions == self.conditions {
            return;
        }
        let Some(seq) = self.plan.as_ref() else {
            return;
        };
        let mut source = Reason::empty();
        let _ = write!(
            source,
            "the plan's step {} '{}'",
            d.step + 1,
            seq.plan().steps[d.step].name
        );
        self.record_changes(d.conditions, &source);
    }

    /// Takes the `hilrig set` requests the control service received and records them; they
    /// apply from this tick's step on (and to the plan's following directives). No allocation.
    pub(crate) fn take_operator_settings(&mut self) {
        let Some((values, pid)) = self.ports.control().take_settings() else {
            return;
        };
        let mut next = self.conditions;
        for (parameter, _) in Parameter::ALL {
            let v = values[parameter.wire() as usize];
            if !v.is_nan() {
                next = parameter.with(next, v);
            }
        }
        let mut source = Reason::empty();
        let _ = write!(source, "hilrig set (pid {pid})");
        self.record_changes(next, &source);
        if let Some(seq) = self.plan.as_mut() {
            seq.set_conditions(next);
        }
    }

    /// Records every parameter that differs between the conditions in force and `next`, set
    /// by `source`, and puts `next` in force.
    fn record_changes(&mut self, next: Conditions, source: &Reason) {
        for (parameter, key) in Parameter::ALL {
            let (old, new) = (parameter.get(&self.conditions), parameter.get(&next));
            if old == new {
                continue;
            }
            let mut reason = Reason::empty();
            let _ = write!(reason, "{key} {old} -> {new}, set by {source}");
            let event = self.info_event(event_kind::PARAMETER_SET, key, new, old, reason);
            self.ports.send_event(event);
        }
        self.conditions = next;
    }

    /// Records the end of plan step `index` on `/rig/events` (`PLAN_STEP`): its outcome and
    /// how its checks came out, which the terminal shows as they complete. No allocation.
    fn record_step_end(&mut self, index: usize) {
        let Some(seq) = self.plan.as_ref() else {
            return;
        };
        let step = &seq.plan().steps[index];
        let r = &seq.results()[index];
        let passed = r.passed.iter().filter(|p| **p == Some(true)).count();
        let failed_fail = step
            .checks
            .iter()
            .zip(&r.passed)
            .filter(|(c, p)| c.severity == Severity::Fail && **p == Some(false))
            .count();
        let mut reason = Reason::empty();
        let _ = write!(
            reason,
            "step {}/{} '{}' {}: {passed}/{} checks passed",
            index + 1,
            seq.plan().steps.len(),
            step.name,
            r.outcome.name(),
            step.checks.len()
        );
        let event = self.info_event(
            event_kind::PLAN_STEP,
            "",
            index as f64,
            failed_fail as f64,
            reason,
        );
        self.ports.send_event(event);
    }

    /// A `controlled_stop` limit tripped (`cause`): when the plan's current step has an
    /// `on_fault`, the step is marked faulted and the plan brings the rig to a standstill and
    /// goes on at its `goto`; the trip is recorded as what it was, with what the plan does in
    /// its reason. True then; false: the plant's own reaction runs. No allocation.
    pub(crate) fn recover(&mut self, cause: &Cause, reason: &mut Reason) -> bool {
        if self.sm.state != RigState::Running {
            return false;
        }
        let state = self.core.state();
        let (time_s, speed_mps) = (state.time_s, state.speed_mps);
        let Some(seq) = self.plan.as_mut() else {
            return false;
        };
        let index = seq
            .results()
            .iter()
            .position(|r| r.outcome == StepOutcome::Running);
        if !seq.fault(time_s, speed_mps) {
            return false;
        }
        if let Some(step) = index.and_then(|i| seq.plan().steps.get(i))
            && let Some(on_fault) = step.on_fault
        {
            let _ = write!(
                reason,
                "; the plan's on_fault: controlled stop, then step '{}'",
                seq.plan().steps[on_fault.goto].name
            );
        }
        let mut event = self.info_event(
            cause.kind,
            cause.channel,
            cause.value,
            cause.threshold,
            *reason,
        );
        event.reaction = reaction::CONTROLLED_STOP;
        event.unit_index = cause.unit_index.map_or(u32::MAX, |u| u as u32);
        self.ports.send_event(event);
        if let Some(i) = index {
            self.record_step_end(i);
        }
        true
    }

    /// An event that only informs (no reaction, no unit).
    fn info_event(
        &self,
        kind: u32,
        channel: &str,
        value: f64,
        threshold: f64,
        reason: Reason,
    ) -> RigEvent {
        RigEvent {
            tick: self.tick,
            time_s: self.core.state().time_s,
            kind,
            reaction: reaction::WARN,
            unit_index: u32::MAX,
            reserved: 0,
            value,
            threshold,
            channel: FixedStr::new_truncated(channel),
            reason,
        }
    }

    /// Whether the plan has run its last step.
    pub(crate) fn plan_finished(&self) -> bool {
        self.plan.as_ref().is_some_and(Sequencer::finished)
    }
}

/// The plan's results after a run that ended in `end_state`: the sequencer's verdict when the
/// plan ran to its end on a healthy rig, `error` when the rig faulted or was stopped first.
pub(crate) fn test_report(seq: &Sequencer, end_state: RigState, aborted: bool) -> TestReport {
    let plan = seq.plan();
    let verdict = if end_state == RigState::Fault || aborted || !seq.finished() {
        "error"
    } else {
        match seq.verdict() {
            Verdict::Passed => "passed",
            Verdict::Failed => "failed",
        }
    };
    let steps = plan
        .steps
        .iter()
        .zip(seq.results())
        .enumerate()
        .map(|(index, (step, r))| {
            let known = |v: f64| (!v.is_nan()).then_some(v);
            let bound = |v: f64| v.is_finite().then_some(v);
            StepReport {
                index,
                name: step.name.clone(),
                kind: step.kind.name().to_string(),
                point: (!step.point.is_empty()).then(|| step.point.iter().cloned().collect()),
                start_s: known(r.start_s),
                end_s: known(r.end_s),
                outcome: r.outcome.name().to_string(),
                results: r
                    .values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| (step.result_name(i).to_string(), known(*v)))
                    .collect::<BTreeMap<_, _>>(),
                excursions: seq.compliance(index).map(excursions),
                checks: step
                    .checks
                    .iter()
                    .zip(r.passed.iter().zip(&r.limits))
                    .map(|(c, (passed, (low, high)))| CheckReport {
                        name: c.name.clone(),
                        value: r.values.get(c.result).copied().and_then(known),
                        low: bound(*low),
                        high: bound(*high),
                        passed: *passed,
                        severity: c.severity.name().to_string(),
                    })
                    .collect(),
            }
        })
        .collect();
    TestReport {
        plan: plan.name.clone(),
        verdict: verdict.to_string(),
        steps,
    }
}

/// A drive's excursions as the report lists them (the first ones, with their times).
fn excursions(c: &TraceCompliance) -> Vec<ExcursionReport> {
    c.excursions()
        .iter()
        .map(|x| ExcursionReport {
            start_s: x.start_s,
            end_s: x.end_s,
            worst_kmh: x.worst_mps * 3.6,
            above: x.above,
        })
        .collect()
}
