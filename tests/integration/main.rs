//! Multi-process integration tests: real `hilrig` processes talking over real iceoryx2.
//!
//! One test binary (so cargo builds and links it once), one module per concern. Every test
//! runs its rig under its own iceoryx2 prefix and temporary folder ([`harness::Sandbox`]), so
//! tests in parallel cannot see each other, and checks that it leaves no shared memory behind.

mod harness;
mod rig_text;
mod skipped;

mod can_backend;
mod cli_args;
mod config_errors;
mod coupling;
mod credentials;
mod determinism;
mod dyno_modes;
mod end_to_end;
mod energy;
mod exit_codes;
mod faults;
mod handshake;
mod identify;
mod inject_guard;
mod live_view;
mod local_security;
mod loggers;
mod outcomes;
mod plant_overrun;
mod plausible;
mod readme;
mod recording_ends;
mod remote;
mod replay;
mod report;
mod session;
mod shutdown;
mod small_errors;
mod terminal;
mod test_plans;
