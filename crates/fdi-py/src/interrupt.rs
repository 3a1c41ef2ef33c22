//! Long calls that Ctrl-C interrupts within a tenth of a second: the computation runs on its
//! own thread (the GIL released) while the caller's thread checks Python's pending signals.
//! On `KeyboardInterrupt` the call returns at once and tells the computation to stop
//! ([`lti::cancel::Cancel`]: a design stops at its next candidate); what it is in the middle
//! of (one factorization, say) finishes on its own thread, its result dropped.

use crate::arrays::error;
use pyo3::prelude::*;
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

/// How often the caller's thread looks for a signal.
const POLL: Duration = Duration::from_millis(50);

/// Runs `job` on its own thread and waits for it, or for Ctrl-C (then `cancel` is set and the
/// signal's exception returned).
pub fn run<T: Send + 'static>(
    py: Python<'_>,
    cancel: &lti::cancel::Cancel,
    job: impl FnOnce() -> T + Send + 'static,
) -> PyResult<T> {
    let (tx, rx) = channel();
    std::thread::Builder::new()
        .name("fdi".into())
        .spawn(move || {
            // The caller may have gone (interrupted): then nobody wants the result.
            let _ = tx.send(job());
        })
        .map_err(|e| error(format!("could not start a thread for the computation: {e}")))?;
    let mut rx = rx;
    loop {
        // The receiver goes to the thread without the GIL and comes back.
        let (got, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
        rx = back;
        match got {
            Ok(out) => return Ok(out),
            Err(RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    cancel.cancel();
                    return Err(e);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(error(
                    "the computation stopped without a result (an internal error of fdi: please report it with the call that gave it)",
                ))
            }
        }
    }
}
