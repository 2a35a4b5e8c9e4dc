//! This run's session id: 64 bits from the kernel's random source, drawn once at start-up.
//!
//! Unpredictable, so a writer that did not shake hands with this run cannot guess it, and new
//! every run, so an answer written by a process of an earlier run (or copied from its
//! recording) is told apart (`hilrig_plant_core::session`). Not a secret from the same user: it
//! is in the rig description and every command, which that user can read.

use anyhow::{Context, Result};
use hilrig_ipc_schema::NO_SESSION;
use std::io::Read;

/// Where the bits come from: the kernel's CSPRNG, never blocking once it is seeded.
const SOURCE: &str = "/dev/urandom";

/// A fresh session id (never [`NO_SESSION`]).
pub(crate) fn draw() -> Result<u64> {
    let mut file = std::fs::File::open(SOURCE)
        .with_context(|| format!("cannot open {SOURCE} for the run's session id"))?;
    loop {
        let mut bytes = [0u8; 8];
        file.read_exact(&mut bytes)
            .with_context(|| format!("cannot read the run's session id from {SOURCE}"))?;
        let id = u64::from_le_bytes(bytes);
        if id != NO_SESSION {
            return Ok(id);
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn two_draws_differ_and_neither_is_no_session() {
        let (a, b) = (super::draw().unwrap(), super::draw().unwrap());
        assert_ne!(a, b, "64 random bits twice alike");
        assert!(a != 0 && b != 0);
    }
}
