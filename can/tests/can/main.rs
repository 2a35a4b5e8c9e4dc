//! Every test of this crate that needs no process-wide state, in one binary: one link
//! instead of one per file keeps the workspace's test build short. (Tests that count heap
//! allocations with their own global allocator stay binaries of their own.)

#[path = "../common/mod.rs"]
mod common;
#[path = "../../../tests/integration/skipped.rs"]
mod skipped;

mod codec;
mod decoder_props;
mod device;
mod socket;
mod stand;
