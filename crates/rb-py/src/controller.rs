//! The steppable controller (`rb_core::stepper::Controller`) as the Python class `resetband._core.Controller`,
//! described with the same loop and schedule tuples as a simulation (see `resetband.controller`).

use crate::closed_loop::{LoopArgs, SegmentArgs, discrete_loop, triggers};
use crate::errors::to_pyerr;
use crate::run::{detached, guarded};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use rb_core::Error;
use rb_core::antiwindup::AntiWindupLaw;
use rb_core::controller::DiscreteResetController;
use rb_core::reset::Schedule;
use rb_core::stepper::Controller as Stepper;

/// One run of the loop's reset controller, stepped sample by sample.
#[pyclass(module = "resetband._core", name = "Controller")]
pub struct Controller {
    inner: Stepper,
    ts: f64,
}

/// The rows of an `n x n` matrix given by its entries.
fn rows(n: usize, entry: impl Fn(usize, usize) -> f64) -> Vec<Vec<f64>> {
    (0..n).map(|i| (0..n).map(|j| entry(i, j)).collect()).collect()
}

fn controller_dict<'py>(py: Python<'py>, c: &DiscreteResetController) -> PyResult<Bound<'py, PyDict>> {
    let n = c.order();
    let d = PyDict::new(py);
    let f = c.folded();
    d.set_item("phi", rows(n, |i, j| c.phi[(i, j)]))?;
    d.set_item("gamma", c.gamma.as_slice().to_vec())?;
    d.set_item("phi_jump", rows(n, |i, j| c.phi_jump[(i, j)]))?;
    d.set_item("gamma_jump", c.gamma_jump.as_slice().to_vec())?;
    d.set_item("c", c.c.as_slice().to_vec())?;
    d.set_item("d", c.d)?;
    d.set_item("cu", f.cu.as_slice().to_vec())?;
    d.set_item("gu_prev", f.gu_prev)?;
    d.set_item("gu", f.gu)?;
    d.set_item("cu_jump", f.cu_jump.as_slice().to_vec())?;
    d.set_item("gu_prev_jump", f.gu_prev_jump)?;
    d.set_item("gu_jump", f.gu_jump)?;
    if let Some(aw) = &c.anti_windup {
        let a = PyDict::new(py);
        a.set_item("clamp", aw.law == AntiWindupLaw::Clamp)?;
        a.set_item("states", aw.states.clone())?;
        a.set_item("c", aw.c.clone())?;
        a.set_item("k_back", aw.k_back.clone())?;
        d.set_item("anti_windup", a)?;
    }
    Ok(d)
}

#[pymethods]
impl Controller {
    /// The controller of `loop` at rest, following `schedule`.
    ///
    /// Args:
    ///     loop: (plant (A, B, C, D), controller (A, B, C, D), A_rho, fs), as for `simulate`.
    ///     schedule: the schedule's segments, as in a scenario.
    ///     plant_side: (delay, u_limit) of the loop, which only an observer trigger and the anti-windup see.
    #[new]
    fn new(
        py: Python<'_>,
        r#loop: LoopArgs<'_>,
        schedule: Vec<SegmentArgs<'_>>,
        plant_side: (usize, Option<(f64, f64)>),
    ) -> PyResult<Self> {
        let build = || -> rb_core::Result<Self> {
            let model = discrete_loop(&r#loop)?;
            let ts = model.ts();
            let t = triggers(&schedule, ts)?;
            let inner = Stepper::new(
                &model.controller,
                Schedule::new(t.segments)?,
                t.shaping,
                t.observer,
                t.band,
                plant_side.0,
                plant_side.1,
            )?;
            Ok(Controller { inner, ts })
        };
        guarded(py, || build().map_err(|e| to_pyerr(py, &e)))
    }

    /// Sample k: reference `r` and measured output `y_meas` (m); returns u[k].
    fn step(&mut self, py: Python<'_>, r: f64, y_meas: f64) -> PyResult<f64> {
        guarded(py, || self.inner.step(r, y_meas).map_err(|e| to_pyerr(py, &e)))
    }

    /// Samples k .. k + n from equal-length arrays `r` and `y_meas`; returns u (GIL released).
    fn steps<'py>(
        &mut self,
        py: Python<'py>,
        r: PyReadonlyArray1<'py, f64>,
        y_meas: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guarded(py, || {
            let (r, y) = (r.as_slice()?, y_meas.as_slice()?);
            let mut u =
                rb_core::error::try_vec(r.len(), format!("{} outputs", r.len())).map_err(|e| to_pyerr(py, &e))?;
            u.resize(r.len(), 0.0);
            let inner = &mut self.inner;
            detached(py, r.len() > 200_000, |stop| inner.steps(r, y, &mut u, stop))?;
            Ok(u.into_pyarray(py))
        })
    }

    /// Back to rest at sample 0.
    fn reset_state(&mut self) {
        self.inner.reset_state();
    }

    /// From the next sample on, the law of `segment` (a schedule segment tuple; its start is ignored).
    fn set_law(&mut self, py: Python<'_>, segment: SegmentArgs<'_>) -> PyResult<()> {
        let mut apply = || -> rb_core::Result<()> {
            let t = triggers(std::slice::from_ref(&segment), self.ts)?;
            let trigger = t.segments[0].1;
            self.inner.set_law(trigger, t.shaping.as_deref(), t.observer.as_deref(), &t.band)
        };
        guarded(py, || apply().map_err(|e| to_pyerr(py, &e)))
    }

    /// Resets carried out since the start.
    #[getter]
    fn n_resets(&self) -> u64 {
        self.inner.resets()
    }

    /// Samples stepped since the start.
    #[getter]
    fn k(&self) -> usize {
        self.inner.k()
    }

    /// The state as bytes (for pickling).
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let bytes: Vec<u8> = self.inner.state().iter().flat_map(|w| w.to_le_bytes()).collect();
        PyBytes::new(py, &bytes)
    }

    /// Restores `state()` of a controller built the same way.
    fn set_state(&mut self, py: Python<'_>, state: &[u8]) -> PyResult<()> {
        guarded(py, || {
            if !state.len().is_multiple_of(8) {
                let e = Error::invalid("state", format!("{} bytes", state.len()), "must come from state()");
                return Err(to_pyerr(py, &e));
            }
            let words: Vec<u64> =
                state.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
            self.inner.set_state(&words).map_err(|e| to_pyerr(py, &e))
        })
    }

    /// The numbers the kernel runs: the controller's flow and jump maps and folded outputs, the shaping filter
    /// and the observer the schedule uses.
    ///
    /// Returns:
    ///     dict: controller {phi, gamma, phi_jump, gamma_jump, c, d, cu, gu_prev, gu, cu_jump, gu_prev_jump,
    ///     gu_jump}, shaping {phi, gamma, c, d} or None, observer {a, b, c, l} or None (lists of floats).
    fn matrices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guarded(py, || self.matrices_dict(py))
    }
}

impl Controller {
    fn matrices_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("controller", controller_dict(py, self.inner.model())?)?;
        let shaping = self.inner.shaping().map(|s| controller_dict(py, s.discrete())).transpose()?;
        d.set_item("shaping", shaping)?;
        let observer = self
            .inner
            .observer()
            .map(|o| -> PyResult<Bound<'py, PyDict>> {
                let (m, n) = (o.model(), o.model().order());
                let od = PyDict::new(py);
                od.set_item("a", rows(n, |i, j| m.a[(i, j)]))?;
                od.set_item("b", m.b.as_slice().to_vec())?;
                od.set_item("c", m.c.iter().copied().collect::<Vec<f64>>())?;
                od.set_item("l", o.gain().to_vec())?;
                Ok(od)
            })
            .transpose()?;
        d.set_item("observer", observer)?;
        Ok(d)
    }
}
