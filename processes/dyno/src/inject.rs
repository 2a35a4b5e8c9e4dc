//! Fault injection for the fault-injection suite (`hilrig dyno --inject`): a deliberate defect
//! in this unit's answers or hello, so the plant's supervision can be proven from the outside.

use hilrig_ipc_schema::AxleFeedback;
use hilrig_runtime::tick_span::TickSpan;

/// A deliberate defect in this unit's answers or hello, to prove the plant's supervision from
/// the outside (`hilrig dyno --inject KIND@TICK[+COUNT]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Inject {
    /// What goes wrong.
    pub kind: InjectKind,
    /// The command ticks whose answers are broken.
    pub span: TickSpan,
}

/// What [`Inject`] breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InjectKind {
    /// Shaft torque NaN (`nan-torque`).
    NanTorque,
    /// Shaft torque +∞ (`inf-torque`).
    InfTorque,
    /// Shaft speed −∞ (`neg-inf-speed`).
    NegInfSpeed,
    /// Shaft torque 10× the unit's plausibility limit (`over-torque`).
    OverTorque,
    /// The answer echoes a tick already answered (`past-echo`).
    PastEcho,
    /// The hello names another schema version (`schema`; the tick is ignored).
    Schema,
}

impl Inject {
    /// Parses `KIND@TICK[+COUNT]`, e.g. `nan-torque@300` or `past-echo@120+5`.
    pub fn parse(text: &str) -> Result<Inject, String> {
        let usage = "use KIND@TICK[+COUNT], KIND one of nan-torque, inf-torque, neg-inf-speed, \
                     over-torque, past-echo, schema";
        let (kind, rest) = text
            .split_once('@')
            .ok_or_else(|| format!("'{text}': {usage}"))?;
        let kind = match kind {
            "nan-torque" => InjectKind::NanTorque,
            "inf-torque" => InjectKind::InfTorque,
            "neg-inf-speed" => InjectKind::NegInfSpeed,
            "over-torque" => InjectKind::OverTorque,
            "past-echo" => InjectKind::PastEcho,
            "schema" => InjectKind::Schema,
            other => return Err(format!("'{other}' is not a kind of fault: {usage}")),
        };
        Ok(Inject {
            kind,
            span: TickSpan::parse(rest, text, usage)?,
        })
    }

    /// Breaks `answer` when its tick is in the injected span.
    pub(crate) fn apply(&self, answer: &mut AxleFeedback, torque_limit_nm: f64) {
        let t = answer.tick_echo;
        if !self.span.covers(t) {
            return;
        }
        match self.kind {
            InjectKind::NanTorque => answer.shaft_torque_nm = f64::NAN,
            InjectKind::InfTorque => answer.shaft_torque_nm = f64::INFINITY,
            InjectKind::NegInfSpeed => answer.shaft_speed_radps = f64::NEG_INFINITY,
            InjectKind::OverTorque => answer.shaft_torque_nm = 10.0 * torque_limit_nm,
            InjectKind::PastEcho => answer.tick_echo = t.saturating_sub(2),
            InjectKind::Schema => {}
        }
    }
}
