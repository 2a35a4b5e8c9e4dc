//! The rig description: TOML schema, validation with errors that name file, key and reason, and example rigs.
