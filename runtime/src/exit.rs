//! Exit codes of every hilrig command (written down in the README): the contract's own
//! definitions in `hilrig-results`, under the path every process uses.

pub use hilrig_results::exit::*;
