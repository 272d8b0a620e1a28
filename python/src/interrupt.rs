//! Long jobs (renders, radiosity solves) run with the GIL released on a worker thread while
//! the calling thread waits and lets Python handle signals: Ctrl-C then stops the job the
//! way it stops the command line's (the renderers' cancel flag), and `KeyboardInterrupt`
//! is raised once the workers have let go of everything they borrowed.

use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

/// How often the waiting thread looks for a pending signal.
const POLL: Duration = Duration::from_millis(50);

/// Runs `work(cancel)` on a scoped worker thread, the GIL released, checking Python's
/// signal handlers every [`POLL`]. When a handler raises (KeyboardInterrupt), `cancel` is
/// set, the worker is waited for and the exception is returned instead of its result.
pub fn run<T: Send>(py: Python<'_>, work: impl FnOnce(&AtomicBool) -> T + Send) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|scope| {
        let (cancel_ref, done_ref) = (&cancel, &done);
        let handle = scope.spawn(move || {
            let out = work(cancel_ref);
            *done_ref.0.lock().unwrap_or_else(|e| e.into_inner()) = true;
            done_ref.1.notify_all();
            out
        });
        let mut raised: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                let guard = done.0.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) =
                    done.1.wait_timeout_while(guard, POLL, |d| !*d).unwrap_or_else(|e| e.into_inner());
                *guard || handle.is_finished()
            });
            if finished {
                break;
            }
            if raised.is_none()
                && let Err(e) = py.check_signals()
            {
                cancel.store(true, Ordering::SeqCst);
                raised = Some(e);
            }
        }
        let out = py.detach(|| handle.join());
        match (raised, out) {
            (Some(e), _) => Err(e),
            (None, Ok(v)) => Ok(v),
            (None, Err(_)) => Err(pyo3::exceptions::PyRuntimeError::new_err(
                "prism: a worker thread panicked (this is a bug in Prism; please report it)",
            )),
        }
    })
}
