//! Every test of this crate that needs no process-wide state, in one binary: one link
//! instead of one per file keeps the workspace's test build short. (Tests that count heap
//! allocations with their own global allocator stay binaries of their own.)

#[path = "../common/mod.rs"]
mod common;

mod adhesion;
mod brakes;
mod coastdown;
mod cycle;
mod driver;
mod energy;
mod energy_cycle;
mod energy_equipment;
mod inertia_compensation;
mod normal_loads;
mod proptest_finite;
mod route_and_bogie;
mod shaft_speed_coupling;
mod stability;
mod stability_presets;
mod steady_slip;
