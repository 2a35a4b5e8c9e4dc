//! The plant's tick as a library: everything the plant computes in one period, without any I/O.
//!
//! One tick is three calls on a [`PlantCore`]:
//! 1. [`PlantCore::accept`] once per unit: the answer the step uses (or none), which sets that
//!    axle's shaft input and the unit's electrical power for the DC circuit's books;
//! 2. [`PlantCore::step`] with a [`TickContext`] (tick number, rig state, a controlled stop's
//!    ramp, the counters that go into the state): driver → pedals, one vehicle step, the DC
//!    circuit, and a [`TickOutput`] with each axle's command and the vehicle's state;
//! 3. for a rig with `backend = "virtual"` units, [`VirtualUnits::answer`] with the new
//!    commands, whose answers the next tick accepts like a stand's.
//!
//! Before any of that, the plant's read of a unit's answer blackboard passes every write
//! through [`session::AnswerGate`]: only answers that carry this run's session id reach the
//! supervision and `accept` (a stale or foreign writer's are counted, never used). `accept`
//! itself takes answers already vetted, as replay feeds it a recording's, which carry no
//! session id.
//!
//! # Why a crate of its own
//!
//! Three callers must compute exactly the same thing: the plant process (which wraps the tick
//! in pacing, supervision and shared memory), `hilrig replay` (which feeds it a recording's
//! answers and compares what it computes with what was recorded, bit for bit) and the
//! `plant_tick` benchmark. One computation for all three is what makes a replay mean
//! something; as a library it is linked by each without any of them depending on a process.
//!
//! Nothing here allocates after construction: the loop's hard-timed path calls `accept` and
//! `step` every period (the plant's allocation tests count it).

#![warn(missing_docs)]

pub mod channels;
mod energy;
pub mod session;
mod tick;
pub mod virtual_units;

pub use tick::{ErrorAcc, PlantCore, StopRamp, TickContext, TickOutput};
pub use virtual_units::VirtualUnits;
