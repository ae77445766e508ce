//! `resetband._core`: thin PyO3 bindings of `rb-core`. Inputs are converted and validated here, the work runs
//! in the core with the GIL released, and core errors become `resetband.errors` exceptions.

// PyO3 extracts #[pyfunction] arguments by value; borrowing them is not an option.
#![allow(clippy::needless_pass_by_value)]

mod closed_loop;
mod controller;
mod errors;
mod lti;
mod quantizer;
mod run;

use pyo3::prelude::*;

/// Test hook: panics inside the core with `message`, to check that a Rust panic surfaces as
/// `resetband.ResetbandError` and leaves the interpreter running.
#[pyfunction]
fn _panic(py: Python<'_>, message: String) -> PyResult<()> {
    run::detached(py, false, |_| -> rb_core::Result<()> { panic!("{message}") })
}

/// The compiled core of resetband.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(lti::zoh, m)?)?;
    m.add_function(wrap_pyfunction!(lti::tustin, m)?)?;
    m.add_function(wrap_pyfunction!(quantizer::quantize, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::sweep, m)?)?;
    m.add_class::<controller::Controller>()?;
    m.add_function(wrap_pyfunction!(_panic, m)?)?;
    Ok(())
}
