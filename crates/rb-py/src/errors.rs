//! Maps `rb_core::Error` and Rust panics to the exception classes of `resetband.errors`.

use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError};
use pyo3::prelude::*;

/// Builds an instance of the Python class `resetband.errors.<class>` with `message`.
fn resetband_error(py: Python<'_>, class: &str, message: String) -> PyErr {
    match py.import("resetband.errors").and_then(|m| m.getattr(class)) {
        Ok(cls) => match cls.call1((message,)) {
            Ok(instance) => PyErr::from_value(instance),
            Err(e) => e,
        },
        Err(e) => e,
    }
}

/// Converts a core error to the matching Python exception.
pub fn to_pyerr(py: Python<'_>, err: &rb_core::Error) -> PyErr {
    use rb_core::Error;
    let message = err.to_string();
    match err {
        Error::InvalidParameter { .. } | Error::Singular { .. } => {
            resetband_error(py, "InvalidParameterError", message)
        }
        Error::Divergence { .. } => resetband_error(py, "DivergenceError", message),
        Error::Interrupted => PyKeyboardInterrupt::new_err("interrupted"),
        Error::OutOfMemory { .. } => PyMemoryError::new_err(message),
    }
}

/// Converts a caught panic payload to `resetband.errors.ResetbandError`.
pub fn panic_to_pyerr(py: Python<'_>, payload: &(dyn std::any::Any + Send)) -> PyErr {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    resetband_error(py, "ResetbandError", format!("internal error in the Rust core (please report it): {what}"))
}
