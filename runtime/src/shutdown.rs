//! Termination requests as one atomic flag.
//!
//! iceoryx2 installs capture-only handlers for SIGINT, SIGTERM and others the first time it
//! creates shared memory or waits, and they never chain; a process that never calls
//! `node.wait()` would then ignore Ctrl-C. hilrig installs its own handlers *after* the ports
//! exist ([`install`]), and the loops poll [`requested`], a relaxed atomic load, every tick.

use core::sync::atomic::{AtomicI32, Ordering};

static SIGNAL: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(signal: libc::c_int) {
    SIGNAL.store(signal, Ordering::Relaxed);
}

/// Routes SIGINT, SIGTERM and SIGHUP to the flag (replacing iceoryx2's handlers). Call after
/// the process has created its iceoryx2 ports; calling it again is harmless.
pub fn install() {
    for signal in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction with a plain handler is valid; the handler only stores an
        // atomic, which is async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = core::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(signal, &action, core::ptr::null_mut());
        }
    }
}

/// The signal that asked this process to stop, if any.
pub fn requested() -> Option<i32> {
    match SIGNAL.load(Ordering::Relaxed) {
        0 => None,
        s => Some(s),
    }
}

/// Asks this process to stop as if `signal` had arrived (used by the plant's own end of run
/// and by tests).
pub fn request(signal: i32) {
    SIGNAL.store(signal, Ordering::Relaxed);
}
