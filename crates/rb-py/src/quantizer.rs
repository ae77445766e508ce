//! Quantizer bindings.

use crate::errors::to_pyerr;
use crate::run::detached;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use rb_core::quantizer::{Mode, Quantizer};

/// Builds a core quantizer from its Python description.
pub fn quantizer(q: f64, mode: &str, saturation: Option<(f64, f64)>) -> rb_core::Result<Quantizer> {
    Quantizer::new(q, Mode::parse(mode)?, saturation)
}

/// Quantizes every entry of `x`: `q * n(x / q)` with `n` = round (ties to even), floor, ceil or trunc,
/// then clamps to `saturation` if given.
///
/// Args:
///     x: values (1-D float64 array).
///     q: quantization step (> 0).
///     mode: "round", "floor", "ceil" or "trunc".
///     saturation: optional (lo, hi).
///
/// Returns:
///     The quantized values.
#[pyfunction]
#[pyo3(signature = (x, q, mode, saturation=None))]
pub fn quantize<'py>(
    py: Python<'py>,
    x: PyReadonlyArray1<'py, f64>,
    q: f64,
    mode: &str,
    saturation: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    crate::run::guarded(py, || {
        let quant = quantizer(q, mode, saturation).map_err(|e| to_pyerr(py, &e))?;
        let x = x.as_array();
        let mut out = rb_core::error::try_vec(x.len(), format_args!("{} quantized values", x.len()))
            .map_err(|e| to_pyerr(py, &e))?;
        out.extend(x.iter().copied());
        let out = detached(py, false, |_| {
            for v in &mut out {
                *v = quant.apply(*v);
            }
            Ok(out)
        })?;
        Ok(out.into_pyarray(py))
    })
}
