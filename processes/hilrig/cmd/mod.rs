//! What each subcommand does, one file per subcommand; this file dispatches and holds the few
//! helpers several of them share.
//!
//! Every subcommand returns its exit code ([`hilrig_runtime::exit`]): a refusal it can explain
//! (bad config, a missing unit, a refused request) is printed here and becomes its code; an
//! `Err` is an internal error, which `main` prints and turns into [`exit::INTERNAL`].

mod bridge;
mod check;
mod control;
mod credentials;
mod dyno;
mod export;
mod identify;
mod log;
mod plant;
mod replay;
mod report;
mod run;
mod test;

use crate::args::{Cmd, LiveArgs, RealtimeArgs};
use anyhow::Result;
use hilrig_config::Rig;
use hilrig_runtime::exit;
use std::path::{Path, PathBuf};

/// Runs `command`; its exit code, or an internal error.
pub fn run(command: Cmd) -> Result<i32> {
    match command {
        Cmd::Run(a) => run::run(a),
        Cmd::Test(a) => test::run(a),
        Cmd::Plant(a) => plant::run(a),
        Cmd::Dyno(a) => dyno::run(a),
        Cmd::Bridge(a) => bridge::run(a),
        Cmd::Log(a) => log::run(a),
        Cmd::Stop(a) => Ok(control::stop(a)),
        Cmd::Start(a) => Ok(control::start(a)),
        Cmd::Set(a) => Ok(control::set(a)),
        Cmd::Check(a) => Ok(check::run(a)),
        Cmd::Credentials(a) => Ok(credentials::run(a)),
        Cmd::Export(a) => Ok(export::run(a)),
        Cmd::Identify(a) => Ok(identify::run(a)),
        Cmd::Replay(a) => Ok(replay::run(a)),
        Cmd::Report(a) => Ok(report::run(a)),
    }
}

/// The rig `spec` names, or (its errors printed) the exit code for a bad config. A rig whose
/// link between hosts is insecure is said so, loudly, by every process that loads it.
fn load(spec: &str) -> Result<Rig, i32> {
    let rig = hilrig_config::load(spec).map_err(|errors| config_errors(&errors))?;
    if rig.link_is_insecure() {
        eprintln!(
            "hilrig: WARNING: INSECURE LINK: rig '{}' has `insecure_link = true`: its bridges \
             speak plain TCP, unauthenticated and unencrypted; anyone who reaches their ports \
             can read and command the rig",
            rig.name
        );
    }
    Ok(rig)
}

/// Prints a config's errors; the exit code for a bad config.
fn config_errors(errors: &hilrig_config::ConfigErrors) -> i32 {
    eprintln!("hilrig: the rig config has errors:");
    for e in &errors.0 {
        eprintln!("  {e}");
    }
    exit::CONFIG
}

/// `name` in the folder of `file` (the folder itself for an empty name).
fn beside(file: &Path, name: &str) -> PathBuf {
    let dir = match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if name.is_empty() { dir } else { dir.join(name) }
}

impl RealtimeArgs {
    /// The config's requests, each overridden by the flag when given.
    fn request(
        &self,
        config: &hilrig_config::Realtime,
    ) -> hilrig_runtime::realtime::RealtimeRequest {
        hilrig_runtime::realtime::RealtimeRequest {
            cpu: self.cpu.or(config.cpu),
            fifo_priority: self.fifo.or(config.fifo_priority),
            lock_memory: self.mlock || config.lock_memory,
        }
    }
}

impl LiveArgs {
    /// The live view asked for, if any.
    fn options(&self) -> Option<hilrig_logger::LiveOptions> {
        self.live.then_some(hilrig_logger::LiveOptions {
            addr: self.live_addr,
            rate_hz: self.live_rate_hz,
        })
    }
}
