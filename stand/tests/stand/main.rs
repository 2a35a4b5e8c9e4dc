//! Every test of this crate that needs no process-wide state, in one binary: one link
//! instead of one per file keeps the workspace's test build short. (Tests that count heap
//! allocations with their own global allocator stay binaries of their own.)

#[path = "../common/mod.rs"]
mod common;

mod determinism;
mod energy;
mod envelope;
mod induction;
mod induction_mras;
mod limits;
mod sensor_torque;
mod torque_mode;
mod tracking;
mod virtual_unit;
