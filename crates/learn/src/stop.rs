//! A process-wide request to stop training at the next episode boundary.
//!
//! The command line's signal handler calls [`request`] on SIGINT or SIGTERM; every stage's loop
//! checks [`requested`] after each episode and, when set, writes its checkpoint and returns
//! [`LearnError::Stopped`](crate::LearnError::Stopped), so the run resumes exactly where it
//! stopped. A library user may call [`request`] from any thread.

use std::sync::atomic::{AtomicI32, Ordering};

/// 0: none; otherwise the signal number asked (or -1 for a request with no signal).
static STOP: AtomicI32 = AtomicI32::new(0);

/// Asks every training loop to stop at its next episode boundary; `signal` is the signal's
/// number (2 for SIGINT, 15 for SIGTERM) or -1.
pub fn request(signal: i32) {
    STOP.store(if signal == 0 { -1 } else { signal }, Ordering::SeqCst);
}

/// The stop asked, if any: the signal number given to [`request`].
pub fn requested() -> Option<i32> {
    match STOP.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Withdraws a request (for tests and long-lived hosts that go on after a stop).
pub fn clear() {
    STOP.store(0, Ordering::SeqCst);
}

/// The signal's name for messages: `SIGINT`, `SIGTERM`, `signal 10`, or `a stop request`.
pub fn signal_name(signal: i32) -> String {
    match signal {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        s if s > 0 => format!("signal {s}"),
        _ => "a stop request".into(),
    }
}

/// The error a loop returns when it stopped for `signal` after `episodes_done` episodes.
pub fn stopped(signal: i32, episodes_done: usize) -> crate::LearnError {
    crate::LearnError::Stopped {
        signal: signal_name(signal),
        episodes_done,
    }
}
