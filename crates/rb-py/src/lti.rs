//! Discretization bindings.

use crate::run::detached;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use rb_core::lti::{ContinuousSs, DiscreteSs};

type Discretized<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, f64);

/// Builds a continuous model from numpy inputs (A n x n, B and C length n).
pub fn continuous(
    a: &PyReadonlyArray2<'_, f64>,
    b: &PyReadonlyArray1<'_, f64>,
    c: &PyReadonlyArray1<'_, f64>,
    d: f64,
) -> rb_core::Result<ContinuousSs> {
    let shape = a.shape();
    let a_data: Vec<f64> = a.as_array().iter().copied().collect();
    if shape[0] != shape[1] {
        return Err(rb_core::Error::invalid("A", format!("shape {shape:?}"), "A must be square (n x n)"));
    }
    ContinuousSs::new(
        &a_data,
        b.as_slice().unwrap_or(&b.as_array().to_vec()),
        c.as_slice().unwrap_or(&c.as_array().to_vec()),
        d,
    )
}

fn to_numpy<'py>(py: Python<'py>, s: &DiscreteSs) -> Discretized<'py> {
    let n = s.order();
    let a = numpy::ndarray::Array2::from_shape_vec((n, n), s.a_row_major()).expect("n x n").into_pyarray(py);
    (a, s.b.as_slice().to_vec().into_pyarray(py), s.c.iter().copied().collect::<Vec<_>>().into_pyarray(py), s.d)
}

/// Exact zero-order-hold discretization of (A, B, C, D) with sample period `ts`.
///
/// Args:
///     a, b, c, d: continuous SISO state space (A n x n, B and C length n).
///     ts: sample period in seconds.
///
/// Returns:
///     (Ad, Bd, Cd, Dd) with Ad = e^(A ts) and Bd = int_0^ts e^(A t) dt B.
#[pyfunction]
pub fn zoh<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray1<'py, f64>,
    c: PyReadonlyArray1<'py, f64>,
    d: f64,
    ts: f64,
) -> PyResult<Discretized<'py>> {
    crate::run::guarded(py, || {
        let sys = continuous(&a, &b, &c, d).map_err(|e| crate::errors::to_pyerr(py, &e))?;
        let out = detached(py, false, |_| sys.zoh(ts))?;
        Ok(to_numpy(py, &out))
    })
}

/// Tustin (bilinear) discretization of (A, B, C, D) with sample period `ts`, as scipy's `cont2discrete(method="bilinear")`.
///
/// Args:
///     a, b, c, d: continuous SISO state space.
///     ts: sample period in seconds.
///
/// Returns:
///     (Ad, Bd, Cd, Dd).
#[pyfunction]
pub fn tustin<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray1<'py, f64>,
    c: PyReadonlyArray1<'py, f64>,
    d: f64,
    ts: f64,
) -> PyResult<Discretized<'py>> {
    crate::run::guarded(py, || {
        let sys = continuous(&a, &b, &c, d).map_err(|e| crate::errors::to_pyerr(py, &e))?;
        let out = detached(py, false, |_| sys.tustin(ts))?;
        Ok(to_numpy(py, &out))
    })
}
