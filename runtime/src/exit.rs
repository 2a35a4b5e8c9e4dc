//! Exit codes of every hilrig command (written down in the README): the contract's own
//! definitions in `hilrig-results`, under the path every process uses, and the one place that
//! turns an error into its code.

pub use hilrig_results::exit::*;

use hilrig_ipc_schema::{OpenError, OpenErrorKind};

/// The exit code for a command that failed with `error`, from the first cause in its chain
/// that has one of its own:
/// - a shared-memory set-up this user cannot have ([`crate::rundir::SetupError`]): bad usage or
///   environment, [`CONFIG`];
/// - a rig service another hilrig version made ([`OpenErrorKind::OtherSchema`]): refused like a
///   hello of another schema, [`FAULT`];
/// - a [`Failure`]: its own code;
/// - anything else: [`INTERNAL`].
pub fn code_of(error: &(dyn std::error::Error + 'static)) -> i32 {
    let mut cause = Some(error);
    while let Some(e) = cause {
        if e.is::<crate::rundir::SetupError>() {
            return CONFIG;
        }
        if e.downcast_ref::<OpenError>()
            .is_some_and(|o| o.kind == OpenErrorKind::OtherSchema)
        {
            return FAULT;
        }
        if let Some(f) = e.downcast_ref::<Failure>() {
            return f.code;
        }
        cause = e.source();
    }
    INTERNAL
}
