//! The dyno process: one per unit; closes its stand's loop on the plant's shaft-speed setpoint.
