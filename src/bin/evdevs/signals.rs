//! SIGINT, SIGTERM and SIGHUP stop `evdevs run` cleanly: the handler only records the signal;
//! the run loop (through its series sink) and the writing of the outputs check it and unwind
//! normally, so every temporary file is removed by its guard and no output is written. A
//! second signal ends the process at once (`_exit`): the first one has already stopped the
//! run, and while it runs nothing is in a named temporary file (the series and the trace
//! spool into unlinked files). While the outputs are staged into named temporary files
//! ([`Staging`]) it takes a third: the first one's unwinding removes them.
//!
//! Built on `libc` (already compiled for other dependencies, so it adds no build time);
//! `ctrlc` or `signal-hook` would have done the same with one more crate.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// The signal received, 0 for none.
static CAUGHT: AtomicI32 = AtomicI32::new(0);
/// Signals received so far.
static COUNT: AtomicI32 = AtomicI32::new(0);
/// While the outputs are staged into named temporary files: a second signal is not enough to
/// end the process at once (the first one is already unwinding the staging, which removes
/// them), a third is.
static STAGING: AtomicBool = AtomicBool::new(false);

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    // Only async-signal-safe operations: atomics and `_exit`.
    let _ = CAUGHT.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
    let n = COUNT.fetch_add(1, Ordering::SeqCst) + 1;
    let at_once = if STAGING.load(Ordering::SeqCst) { 3 } else { 2 };
    if n >= at_once {
        // SAFETY: `_exit` is async-signal-safe.
        unsafe { libc::_exit(128 + sig) };
    }
}

/// Marks the staging of the outputs (named temporary files) until dropped: a second signal
/// then lets the first one's unwinding remove them; a third still ends the process at once.
pub struct Staging;

impl Staging {
    /// Enters the staging section.
    pub fn enter() -> Staging {
        STAGING.store(true, Ordering::SeqCst);
        Staging
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        STAGING.store(false, Ordering::SeqCst);
    }
}

/// Installs the handler for SIGINT, SIGTERM and SIGHUP (once is enough; again is harmless).
pub fn install() {
    #[cfg(unix)]
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed `sigaction` is a valid value; the handler only touches an atomic
        // and calls `_exit`, both async-signal-safe. No SA_RESTART: a blocking call (the
        // wait for the output directory's lock) returns EINTR and the command unwinds; the
        // writes std retries on EINTR by itself.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            libc::sigemptyset(&mut sa.sa_mask);
            sa.sa_flags = 0;
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
}

/// The signal received so far, if any.
pub fn caught() -> Option<i32> {
    match CAUGHT.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// The name of signal `sig`, for messages.
pub fn name(sig: i32) -> String {
    #[cfg(unix)]
    {
        match sig {
            libc::SIGINT => return "SIGINT".into(),
            libc::SIGTERM => return "SIGTERM".into(),
            libc::SIGHUP => return "SIGHUP".into(),
            _ => {}
        }
    }
    format!("signal {sig}")
}
