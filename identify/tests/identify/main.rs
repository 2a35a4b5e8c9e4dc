//! Every test of this crate in one binary (one link instead of one per file).

#[path = "../common/mod.rs"]
mod common;

mod closed_loop;
mod csv;
mod energy;
mod mcap;
mod options;
