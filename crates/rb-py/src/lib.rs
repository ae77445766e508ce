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

/// Test hook: panics with `message` inside the core (`detached`, the GIL released) or while holding the GIL
/// (as input conversion does), to check that a Rust panic surfaces as `resetband.ResetbandError` and leaves the
/// interpreter running.
#[pyfunction]
#[pyo3(signature = (message, detached = true))]
fn _panic(py: Python<'_>, message: String, detached: bool) -> PyResult<()> {
    if detached {
        return run::detached(py, false, |_| -> rb_core::Result<()> { panic!("{message}") });
    }
    run::guarded(py, || -> PyResult<()> { panic!("{message}") })
}

/// The compiled core of resetband.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_PLANT_ORDER", rb_core::closed_loop::MAX_PLANT_ORDER)?;
    m.add("MAX_CONTROLLER_ORDER", rb_core::closed_loop::MAX_CONTROLLER_ORDER)?;
    m.add("MAX_OBSERVER_ORDER", rb_core::trigger::MAX_OBSERVER_ORDER)?;
    m.add("KERNEL_ISA", rb_core::isa::Isa::selected().name())?;
    m.add_function(wrap_pyfunction!(lti::zoh, m)?)?;
    m.add_function(wrap_pyfunction!(lti::tustin, m)?)?;
    m.add_function(wrap_pyfunction!(quantizer::quantize, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(closed_loop::sweep, m)?)?;
    m.add_class::<controller::Controller>()?;
    m.add_function(wrap_pyfunction!(_panic, m)?)?;
    Ok(())
}
