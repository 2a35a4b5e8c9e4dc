//! Termination requests as one atomic flag.
//!
//! iceoryx2 installs capture-only handlers for SIGINT, SIGTERM and others the first time it
//! creates shared memory or waits, and they never chain; a process that never calls
//! `node.wait()` would then ignore Ctrl-C. hilrig installs its own handlers *after* the ports
//! exist ([`install`]), and the loops poll [`requested`], a relaxed atomic load, every tick.
//!
//! The plant also takes [`ESTOP_SIGNAL`] ([`install_estop`]): an e-stop that needs no shared
//! memory, sent by `hilrig stop --estop` when the control service cannot be reached; the tick
//! reads it with [`take_estop`], one atomic swap.

use core::sync::atomic::{AtomicBool, AtomicI32, Ordering};

static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// The signal that asks a plant for an e-stop (immediate torque-off): SIGUSR1.
pub const ESTOP_SIGNAL: i32 = libc::SIGUSR1;
/// [`ESTOP_SIGNAL`]'s name, for messages.
pub const ESTOP_SIGNAL_NAME: &str = "SIGUSR1";

static ESTOP: AtomicBool = AtomicBool::new(false);
static ESTOP_SENDER: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_estop(_signal: libc::c_int, info: *mut libc::siginfo_t, _: *mut libc::c_void) {
    // SAFETY: the kernel passes a valid siginfo to an SA_SIGINFO handler; reading si_pid and
    // storing atomics is async-signal-safe.
    let sender = if info.is_null() {
        0
    } else {
        unsafe { (*info).si_pid() }
    };
    ESTOP_SENDER.store(sender, Ordering::Relaxed);
    ESTOP.store(true, Ordering::Release);
}

/// Routes [`ESTOP_SIGNAL`] to the e-stop flag (the plant only; other processes keep its default
/// action). Call after [`install`].
pub fn install_estop() {
    // SAFETY: as in `install`, with an SA_SIGINFO handler that only stores atomics.
    unsafe {
        let mut action: libc::sigaction = core::mem::zeroed();
        action.sa_sigaction = on_estop
            as extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void)
            as usize;
        action.sa_flags = libc::SA_SIGINFO;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(ESTOP_SIGNAL, &action, core::ptr::null_mut());
    }
}

/// Takes a pending [`ESTOP_SIGNAL`]: the sender's pid (0 when the kernel did not say).
pub fn take_estop() -> Option<u32> {
    if ESTOP.swap(false, Ordering::AcqRel) {
        Some(ESTOP_SENDER.load(Ordering::Relaxed).max(0) as u32)
    } else {
        None
    }
}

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
