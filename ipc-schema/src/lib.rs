//! Every message that crosses a hilrig process boundary, the service names of a rig, and the
//! one function per service that opens it.
//!
//! Why a crate of its own: the plant, every dyno and every logger are separate programs (possibly
//! built at different times). iceoryx2 matches a service by name, type name, size and alignment,
//! and the first process to create a service fixes its quality of service. Keeping every wire type
//! and every `open_*` function here means two processes cannot disagree on either: they either
//! share this crate's version, or iceoryx2 refuses the connection with `IncompatibleTypes`, which
//! [`OpenError`] turns into a message naming the service and the schema version.
//!
//! Wire types are `#[repr(C)]`, `Copy`, fixed-size (no heap, no pointers) and carry a
//! `#[type_name("hilrig::Name/vN")]` so that the *same* struct compiled into two binaries has the
//! same iceoryx2 identity. Bump [`SCHEMA_VERSION`] (and the `/vN` suffixes) whenever a field
//! changes.
//!
//! Between hosts the same types travel as [`wire`] bytes: field by field, behind the schema
//! version. What a recording holds of them — topics, field tables, encoding, metadata — is
//! [`recording`].
//!
//! Units: SI, and every field says its unit in its name. Signs: shaft torque positive when the
//! power unit drives the shaft; speeds positive forward.

#![warn(missing_docs)]

mod fixed_str;
mod messages;
pub mod recording;
mod services;
pub mod wire;

pub use fixed_str::FixedStr;
pub use messages::*;
pub use services::*;

/// Version of every type in this crate; part of each unit's hello and of the rig description,
/// so a unit built from another schema is refused with a message that names both versions.
pub const SCHEMA_VERSION: u32 = 6;

/// The session id that means "none" ([`RigDescription::session_id`]): a blackboard's initial
/// value, an answer written before its unit knew its run. A plant never draws it.
pub const NO_SESSION: u64 = 0;

/// Most axles a rig can have (a fixed bound keeps every message fixed-size).
pub const MAX_AXLES: usize = 8;

/// Most units (stands) a rig can have: at most one per axle.
pub const MAX_UNITS: usize = MAX_AXLES;

/// Longest axle or unit id, in bytes.
pub const ID_LEN: usize = 32;

/// Longest rig name, in bytes.
pub const RIG_NAME_LEN: usize = 64;
