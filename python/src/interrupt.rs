//! Work that runs without the GIL and stops on Ctrl-C. The work runs on a
//! scoped thread; the calling (main) thread waits for it in slices of
//! [`POLL`] with the GIL released, and between slices takes the GIL back
//! to let Python run its signal handlers (`PyErr_CheckSignals`, which only
//! the main thread may do). A pending KeyboardInterrupt sets the work's
//! cancel flag, which the run loop reads every few thousand steps, so the
//! call returns within about a tenth of a second and raises it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use pyo3::prelude::*;

/// How long the main thread waits between two looks at Python's signals.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work(cancel)` off the GIL; `tick` runs with the GIL at every poll
/// (a progress callback). A signal handler's exception (KeyboardInterrupt)
/// or `tick`'s cancels the work and is raised once the work has stopped.
pub fn run<T: Send>(py: Python<'_>, work: impl FnOnce(&AtomicBool) -> T + Send, mut tick: impl FnMut(Python<'_>) -> PyResult<()>) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel();
    std::thread::scope(|s| {
        let flag = &cancel;
        s.spawn(move || {
            // A panic is reported as an exception rather than taking the interpreter down.
            let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(flag))));
        });
        let mut rx = rx;
        let mut raised: Option<PyErr> = None;
        loop {
            // The receiver moves through the GIL-free closure (it is Send, not Sync).
            let (got, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
            rx = back;
            match got {
                Ok(Ok(v)) => return raised.map_or(Ok(v), Err),
                Ok(Err(_)) | Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(raised.unwrap_or_else(|| pyo3::exceptions::PyRuntimeError::new_err("phonate: the run's thread panicked (a bug; please report it)")));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if raised.is_none() {
                        if let Err(e) = py.check_signals().and_then(|()| tick(py)) {
                            cancel.store(true, Ordering::Relaxed);
                            raised = Some(e);
                        }
                    }
                }
            }
        }
    })
}
