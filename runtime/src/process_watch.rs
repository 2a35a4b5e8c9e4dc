//! Whether another process of the rig is still running, asked from a hard-timed loop.
//!
//! A pidfd (Linux 5.3+) opened on the process while it is known alive reads ready the moment it
//! dies, even before its parent reaps it, and it can never name a later process that reuses the
//! pid. Asking is one `poll` with no timeout: no allocation, no file system, no lock. The
//! descriptor is opened off the hard-timed path (at start-up or when the pid becomes known).

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

/// A process watched through a pidfd.
#[derive(Debug)]
pub struct ProcessWatch {
    /// The watched process id.
    pub pid: u32,
    /// The pidfd (`None`: it could not be opened, e.g. the process had already gone or the
    /// kernel has no pidfds; the process then reads alive and the caller's timeouts apply).
    fd: Option<OwnedFd>,
}

impl ProcessWatch {
    /// Watches process `pid` (opens its pidfd: call it off the hard-timed path).
    pub fn open(pid: u32) -> ProcessWatch {
        ProcessWatch {
            pid,
            fd: open_pidfd(pid),
        }
    }

    /// Whether the process may still run: `false` only once it has exited. A watch without a
    /// pidfd reads alive.
    pub fn alive(&self) -> bool {
        self.fd.as_ref().is_none_or(|fd| !exited(fd))
    }
}

/// A pidfd on process `pid`, if it runs and may be watched.
fn open_pidfd(pid: u32) -> Option<OwnedFd> {
    let pid = libc::pid_t::try_from(pid).ok().filter(|p| *p > 0)?;
    // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid, 0) };
    let fd = i32::try_from(fd).ok().filter(|fd| *fd >= 0)?;
    // SAFETY: fd is a descriptor we own from here on.
    Some(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// Whether the process of pidfd `fd` has exited (the pidfd polls readable).
fn exited(fd: &OwnedFd) -> bool {
    let mut poll = libc::pollfd {
        fd: fd.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd, no timeout.
    let ready = unsafe { libc::poll(&mut poll, 1, 0) };
    ready > 0 && poll.revents & libc::POLLIN != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_reads_alive_until_it_exits() {
        let mut child = std::process::Command::new("sleep")
            .arg("0.2")
            .spawn()
            .unwrap();
        let watch = ProcessWatch::open(child.id());
        assert!(watch.alive());
        // Dead before it is reaped.
        while watch.alive() {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        child.wait().unwrap();
        assert!(!watch.alive());
        // No process: nothing to watch, reads alive (the caller's timeouts decide).
        assert!(ProcessWatch::open(0).alive());
    }
}
