//! Running core work with the GIL released, panics caught and Ctrl-C honoured.

use crate::errors::{panic_to_pyerr, to_pyerr};
use pyo3::prelude::*;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

/// Runs `body`, which holds the GIL (converting inputs and outputs), with panics caught: a panic becomes
/// `ResetbandError`, never pyo3's `PanicException` (a `BaseException` that `except Exception` does not catch).
pub fn guarded<T>(py: Python<'_>, body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|payload| Err(panic_to_pyerr(py, payload.as_ref())))
}

/// Runs `work` without the GIL. Work that may take long (`long = true`) runs on a helper thread while this
/// thread waits for it and checks for Ctrl-C every 20 ms and raises `stop` when one arrives; `work` polls `stop`.
/// A panic inside `work` becomes `ResetbandError`, a core error its Python class.
pub fn detached<T: Send>(
    py: Python<'_>,
    long: bool,
    work: impl FnOnce(&AtomicBool) -> rb_core::Result<T> + Send,
) -> PyResult<T> {
    let stop = AtomicBool::new(false);
    let mut signal: Option<PyErr> = None;
    let outcome = py.detach(|| {
        if !long {
            return catch_unwind(AssertUnwindSafe(|| work(&stop)));
        }
        std::thread::scope(|scope| {
            let (done, finished) = mpsc::channel::<()>();
            let stop_flag = &stop;
            let handle = scope.spawn(move || {
                let result = catch_unwind(AssertUnwindSafe(|| work(stop_flag)));
                let _ = done.send(());
                result
            });
            while let Err(RecvTimeoutError::Timeout) = finished.recv_timeout(Duration::from_millis(20)) {
                #[allow(clippy::redundant_closure_for_method_calls)] // the method is not general over the lifetime
                if signal.is_none()
                    && let Err(e) = Python::attach(|py| py.check_signals())
                {
                    signal = Some(e);
                    stop.store(true, Ordering::Relaxed);
                }
            }
            handle.join().unwrap_or_else(Err)
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    match outcome {
        Ok(result) => result.map_err(|e| to_pyerr(py, &e)),
        Err(payload) => Err(panic_to_pyerr(py, payload.as_ref())),
    }
}
