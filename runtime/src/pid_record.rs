//! A running plant's pid record: how `hilrig stop --estop` reaches a plant whose control service
//! it cannot use (another user's files, a broken domain, a plant that does not answer).
//!
//! The plant writes `plants/<prefix>.<rig>.pid` in the run directory ([`crate::rundir`], 0700,
//! checked to be this user's) once its e-stop signal handler is installed, and removes it as it
//! exits. The record holds the pid and the process's start time (field 22 of
//! `/proc/<pid>/stat`, clock ticks since boot), so a pid the kernel has given to another process
//! since is never signalled: the signal goes through a pidfd opened on the process and checked
//! against that start time before anything is sent.

use crate::rundir::{self, SetupError};
use std::path::{Path, PathBuf};

/// A plant process as its record names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Plant {
    /// Process id.
    pub pid: u32,
    /// Start time, clock ticks since boot (`/proc/<pid>/stat` field 22).
    pub start_time: u64,
}

/// The record of this process, removed when dropped.
#[derive(Debug)]
pub struct Record {
    path: PathBuf,
    text: String,
}

impl Drop for Record {
    fn drop(&mut self) {
        // Only our own record: a later plant of the same rig may have replaced it.
        if std::fs::read_to_string(&self.path).ok().as_deref() == Some(self.text.as_str()) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Where the record of `rig` under the prefix in force is (`None` for a rig name that cannot
/// be one: ids are 1 to 32 letters, digits, `-` or `_`).
fn path(run_dir: &Path, rig: &str) -> Result<Option<PathBuf>, SetupError> {
    let id_ok = !rig.is_empty()
        && rig.len() <= 32
        && rig
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    if !id_ok {
        return Ok(None);
    }
    let prefix = crate::node::checked_prefix()?;
    let dir = rundir::ensure_subdir(run_dir, "plants")?;
    Ok(Some(dir.join(format!("{prefix}.{rig}.pid"))))
}

/// Writes this process's record as the plant of `rig`.
pub fn write(rig: &str) -> anyhow::Result<Record> {
    let run_dir = rundir::ensure()?;
    let path =
        path(&run_dir, rig)?.ok_or_else(|| anyhow::anyhow!("'{rig}' cannot name a pid record"))?;
    let pid = std::process::id();
    let start_time =
        start_time(pid).ok_or_else(|| anyhow::anyhow!("cannot read this process's start time"))?;
    let text = format!("{pid} {start_time}\n");
    rundir::write_owner_only(&path, &text)
        .map_err(|e| anyhow::anyhow!("cannot write the pid record {}: {e}", path.display()))?;
    Ok(Record { path, text })
}

/// The live plant the record of `rig` names, if there is a record of this user and the process
/// it names still runs with the recorded start time.
pub fn read(rig: &str) -> Result<Option<Plant>, SetupError> {
    let run_dir = rundir::ensure()?;
    let Some(path) = path(&run_dir, rig)? else {
        return Ok(None);
    };
    if std::fs::symlink_metadata(&path).is_err() {
        return Ok(None);
    }
    rundir::check_owner_only(&path, false)?;
    let text = std::fs::read_to_string(&path).unwrap_or_default();
    let mut fields = text.split_whitespace().map(str::parse::<u64>);
    let (Some(Ok(pid)), Some(Ok(start_time))) = (fields.next(), fields.next()) else {
        return Ok(None);
    };
    let Ok(pid) = u32::try_from(pid) else {
        return Ok(None);
    };
    let plant = Plant { pid, start_time };
    if !plant.runs() {
        // A plant that was killed could not remove its record; nobody needs it any more.
        let _ = std::fs::remove_file(&path);
        return Ok(None);
    }
    Ok(Some(plant))
}

/// Removes the record of `rig` when the plant it names no longer runs (a SIGKILLed plant leaves
/// its record behind): `hilrig run` calls it once its plant has exited.
pub fn clear_stale(rig: &str) {
    let _ = read(rig);
}

impl Plant {
    /// Whether this very process (pid and start time) still runs.
    pub fn runs(&self) -> bool {
        crate::process_runs(self.pid) && start_time(self.pid) == Some(self.start_time)
    }

    /// Sends `signal` to this process, through a pidfd checked against the start time, so a
    /// reused pid is never signalled. `Ok(false)`: the process had already gone.
    pub fn signal(&self, signal: i32) -> std::io::Result<bool> {
        let Ok(pid) = libc::pid_t::try_from(self.pid) else {
            return Ok(false);
        };
        // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
        let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid, 0) };
        if fd < 0 {
            let e = std::io::Error::last_os_error();
            return match e.raw_os_error() {
                Some(libc::ESRCH) => Ok(false),
                _ => Err(e),
            };
        }
        // SAFETY: fd is a descriptor we own from here on (closed when `owned` drops).
        let owned =
            unsafe { <std::os::fd::OwnedFd as std::os::fd::FromRawFd>::from_raw_fd(fd as i32) };
        // The pidfd refers to the process that had the pid when it was opened; if that one
        // has the recorded start time, it is the plant, whatever happens to the pid later.
        if !self.runs() {
            return Ok(false);
        }
        use std::os::fd::AsRawFd;
        // SAFETY: pidfd_send_signal on a valid pidfd with a null siginfo and no flags.
        let sent = unsafe {
            libc::syscall(
                libc::SYS_pidfd_send_signal,
                owned.as_raw_fd(),
                signal,
                core::ptr::null::<libc::siginfo_t>(),
                0,
            )
        };
        if sent == 0 {
            return Ok(true);
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::ESRCH) => Ok(false),
            _ => Err(e),
        }
    }
}

/// The start time of process `pid`, clock ticks since boot (`/proc/<pid>/stat` field 22).
pub fn start_time(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // After "pid (comm) ", the state is field 3: field 22 is the 20th after the comm.
    let (_, rest) = stat.rsplit_once(") ")?;
    rest.split_whitespace().nth(19)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_time_is_stable_and_differs_from_a_new_process() {
        let me = std::process::id();
        let t = start_time(me).expect("own start time");
        assert_eq!(start_time(me), Some(t));
        let mut child = std::process::Command::new("sleep")
            .arg("1")
            .spawn()
            .unwrap();
        let tc = start_time(child.id()).expect("child's start time");
        assert!(tc >= t, "a later process starts later: {tc} < {t}");
        let _ = child.kill();
        let _ = child.wait();
    }

    #[test]
    fn a_stale_record_names_no_process() {
        let stale = Plant {
            pid: std::process::id(),
            start_time: start_time(std::process::id()).unwrap() + 1,
        };
        assert!(!stale.runs());
        assert!(
            !stale.signal(libc::SIGTERM).unwrap(),
            "a stale record is never signalled"
        );
    }
}
