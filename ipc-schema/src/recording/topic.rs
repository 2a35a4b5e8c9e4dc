//! The recording's topic names: one channel per topic, each carrying one recorded type.
//!
//! Every rig's recording has the plant's five topics (a topic the rig does not publish, such as
//! [`PLANT_TIMING`] in lockstep or [`PLANT_ENERGY`] without `[energy]` equipment, is a channel
//! without messages), one command topic per axle and one feedback topic per driven axle.

/// The vehicle state, every tick ([`crate::PlantState`]).
pub const PLANT_STATE: &str = "/plant/state";
/// Rig state changes (running, stopped, fault) with their reasons ([`crate::RigStatus`]).
pub const RIG_STATUS: &str = "/rig/status";
/// Live timing counters, ten times a second of a realtime run ([`crate::PlantTiming`]).
pub const PLANT_TIMING: &str = "/plant/timing";
/// The DC circuit, every tick of a rig with `[energy]` equipment ([`crate::PlantEnergy`]).
pub const PLANT_ENERGY: &str = "/plant/energy";
/// What supervision saw and did ([`crate::RigEvent`]).
pub const RIG_EVENTS: &str = "/rig/events";

const AXLE_PREFIX: &str = "/axle/";
const COMMAND_SUFFIX: &str = "/command";
const FEEDBACK_SUFFIX: &str = "/feedback";

/// The command topic of axle `axle` (`/axle/front/command`, [`crate::AxleCommand`]).
pub fn axle_command(axle: &str) -> String {
    format!("{AXLE_PREFIX}{axle}{COMMAND_SUFFIX}")
}

/// The feedback topic of axle `axle` (`/axle/front/feedback`, [`crate::AxleFeedback`]): the
/// answers the plant consumed, present only for an axle with a unit.
pub fn axle_feedback(axle: &str) -> String {
    format!("{AXLE_PREFIX}{axle}{FEEDBACK_SUFFIX}")
}

/// The axle of a command topic (`/axle/front/command` → `front`); `None` for another topic.
pub fn command_axle(topic: &str) -> Option<&str> {
    topic
        .strip_prefix(AXLE_PREFIX)
        .and_then(|rest| rest.strip_suffix(COMMAND_SUFFIX))
}

/// True for a feedback topic (`/axle/<axle>/feedback`).
pub fn is_feedback(topic: &str) -> bool {
    topic.starts_with(AXLE_PREFIX) && topic.ends_with(FEEDBACK_SUFFIX)
}
