//! The test plan in the plant's loop: stage *plan* gives the driver the current step's target
//! before the vehicle step and hands the sequencer the tick's channels after it; the run ends
//! when the last step has; the plan's results go into the plant's report.
//!
//! The sequencer's tables are sized before the loop starts ([`hilrig_plan::Sequencer::new`]),
//! so the stage allocates nothing; the directive depends only on the plan and simulated time,
//! so lockstep runs of a plan repeat bit for bit.

use crate::tick_loop::PlantLoop;
use hilrig_ipc_schema::RigState;
use hilrig_plan::{Directive, Sequencer, Verdict};
use hilrig_plant_core::channels::channel_value;
use hilrig_results::{CheckReport, StepReport, TestReport};
use std::collections::BTreeMap;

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
        seq.observe(state.time_s, |channel| {
            channel_value(channel, state, |ui| {
                let t = &tracks[ui];
                (t.seen && !t.lost).then_some(t.last)
            })
        });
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
                start_s: known(r.start_s),
                end_s: known(r.end_s),
                outcome: r.outcome.name().to_string(),
                results: step
                    .measures
                    .iter()
                    .zip(&r.values)
                    .map(|(m, v)| (m.name.clone(), known(*v)))
                    .collect::<BTreeMap<_, _>>(),
                checks: step
                    .checks
                    .iter()
                    .zip(&r.passed)
                    .map(|(c, passed)| CheckReport {
                        name: c.name.clone(),
                        value: r.values.get(c.measure).copied().and_then(known),
                        low: bound(c.low),
                        high: bound(c.high),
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
