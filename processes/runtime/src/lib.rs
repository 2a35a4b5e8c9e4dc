//! Shared process plumbing: iceoryx2 node per rig prefix, absolute-deadline clock, signals, CPU pinning.
