//! A test plan's steps in the report: each step's time span, from the plant's `/rig/events`
//! step-end records (the plan's own account of when each step ended), drawn as shaded bands on
//! every time plot, and a table of the steps with how they ended.

use crate::recording::{Recording, Values};
use hilrig_ipc_schema::event_kind;
use hilrig_ipc_schema::recording::{fields, topic};

/// One step of the plan as the recording tells it.
#[derive(Clone, Debug, PartialEq)]
pub struct StepSpan {
    /// Position in the plan, from 0.
    pub index: usize,
    /// Simulated time it began (the previous step's end, or the run's start), s.
    pub start_s: f64,
    /// Simulated time it ended, s.
    pub end_s: f64,
    /// What the plant said when it ended: number, name, outcome, checks passed.
    pub text: String,
    /// Its `fail` checks that failed.
    pub failed_checks: u32,
}

/// The recording's plan steps, in order (none for a run without a plan).
pub fn step_spans(rec: &Recording) -> Vec<StepSpan> {
    let Some(t) = rec.table(topic::RIG_EVENTS) else {
        return Vec::new();
    };
    let f = fields::RIG_EVENT;
    let (Some(kinds), Some(times), Some(values), Some(thresholds)) = (
        t.numbers(f.kind.name),
        t.numbers(f.time_s.name),
        t.numbers(f.value.name),
        t.numbers(f.threshold.name),
    ) else {
        return Vec::new();
    };
    let reasons = match t.column(f.reason.name).map(|c| &c.values) {
        Some(Values::Text(v)) => Some(v),
        _ => None,
    };
    let mut out: Vec<StepSpan> = Vec::new();
    for i in (0..t.len()).filter(|&i| kinds[i] == f64::from(event_kind::PLAN_STEP)) {
        let start_s = out.last().map_or(0.0, |s| s.end_s);
        out.push(StepSpan {
            index: values[i] as usize,
            start_s,
            end_s: times[i],
            text: reasons.map(|r| r[i].clone()).unwrap_or_default(),
            failed_checks: thresholds[i] as u32,
        });
    }
    out
}
