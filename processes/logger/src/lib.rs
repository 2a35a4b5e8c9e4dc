//! The logger process: attaches to a running rig and records every sample to MCAP.
