//! Closed-loop simulation and sweep bindings. Python describes loops, signals and scenarios with plain tuples
//! and numpy arrays (see `resetband.loop`); they are converted to core values here, then run detached.

use crate::errors::to_pyerr;
use crate::run::{detached, guarded};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rb_core::Error;
use rb_core::antiwindup::AntiWindupLaw;
use rb_core::closed_loop::{DiscreteLoop, Metrics, Scenario, simulate as core_simulate};
use rb_core::early_stop::{EarlyStop, Steady};
use rb_core::lti::ContinuousSs;
use rb_core::reset::{Law, Schedule, Source, Trigger};
use rb_core::signal::{Signal, Sine};
use rb_core::trigger::{Observer, Shaping};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

type Abcd<'py> = (PyReadonlyArray2<'py, f64>, PyReadonlyArray1<'py, f64>, PyReadonlyArray1<'py, f64>, f64);

/// The controller's anti-windup: `(law, states, gain)` with law `clamp` or `back_calculation` (gain in 1/s).
pub(crate) type AntiWindupArgs = Option<(String, Vec<usize>, f64)>;

/// `(plant (A, B, C, D), controller (A, B, C, D), A_rho, fs, anti_windup)` (see [`AntiWindupArgs`]).
pub(crate) type LoopArgs<'py> = (Abcd<'py>, Abcd<'py>, PyReadonlyArray1<'py, f64>, f64, AntiWindupArgs);

/// One schedule segment: `(start_step, kind, params, dwell, source, filter, observer, band)` with kind `none`,
/// `zero_crossing`, `band` `[delta]`, `hysteresis` `[on, off]`, `adaptive` `[kappa, window, delta_min]` or
/// `varying_band`; source `error`, `shaped` (with `filter` (A, B, C, D)) or `observer` (with `observer` the
/// continuous model (A, B, C, D) and the gain L); `band` the varying band's samples.
pub(crate) type SegmentArgs<'py> = (
    usize,
    String,
    Vec<f64>,
    usize,
    String,
    Option<Abcd<'py>>,
    Option<(Abcd<'py>, PyReadonlyArray1<'py, f64>)>,
    Option<PyReadonlyArray1<'py, f64>>,
);

/// The divergence bounds on |y| and |u| (`inf`: u must only stay finite), optionally with an early stop:
/// `(bound, u_bound)` or `(bound, u_bound, resets, steady)`, `resets` `None | budget` and `steady`
/// `None | (period in samples, periods, rtol)` ([`rb_core::early_stop`]).
#[derive(FromPyObject)]
enum BoundsArgs {
    Plain((f64, f64)),
    Early((f64, f64, Option<u64>, Option<SteadyArgs>)),
}

/// `(period in samples, periods, rtol)` of a steady-state test.
type SteadyArgs = (f64, usize, f64);

impl BoundsArgs {
    fn split(self) -> (f64, f64, EarlyStop) {
        match self {
            BoundsArgs::Plain((bound, u_bound)) => (bound, u_bound, EarlyStop::default()),
            BoundsArgs::Early((bound, u_bound, resets, steady)) => (
                bound,
                u_bound,
                EarlyStop { resets, steady: steady.map(|(period, periods, rtol)| Steady { period, periods, rtol }) },
            ),
        }
    }
}

/// `(loop index, quantizer, noise_std, seed, schedule, reference index, disturbance index, n_steps, window_start,
/// bounds, (delay, u_limit))` with quantizer `None | (q, mode, saturation)`, schedule `[segment]` (see
/// [`SegmentArgs`]), bounds as [`BoundsArgs`] and u_limit `None | (lo, hi)`.
type ScenarioArgs<'py> = (
    usize,
    Option<(f64, String, Option<(f64, f64)>)>,
    f64,
    u64,
    Vec<SegmentArgs<'py>>,
    usize,
    usize,
    usize,
    usize,
    BoundsArgs,
    (usize, Option<(f64, f64)>),
);

fn continuous(name: &str, m: &Abcd<'_>) -> rb_core::Result<ContinuousSs> {
    let shape = m.0.shape();
    if shape[0] != shape[1] {
        return Err(Error::invalid(format!("{name} A"), format!("shape {shape:?}"), "must be square"));
    }
    let a: Vec<f64> = m.0.as_array().iter().copied().collect();
    ContinuousSs::new(&a, &m.1.as_array().to_vec(), &m.2.as_array().to_vec(), m.3)
}

pub(crate) fn discrete_loop(args: &LoopArgs<'_>) -> rb_core::Result<Arc<DiscreteLoop>> {
    let plant = continuous("plant", &args.0)?;
    let ctrl = continuous("controller", &args.1)?;
    let a_rho = args.2.as_array().to_vec();
    let mut model = DiscreteLoop::new(&plant, &ctrl, &a_rho, args.3)?;
    if let Some((law, states, gain)) = &args.4 {
        let law = match law.as_str() {
            "clamp" => AntiWindupLaw::Clamp,
            "back_calculation" => AntiWindupLaw::BackCalculation { gain: *gain },
            other => {
                return Err(Error::invalid("anti_windup", format!("{other:?}"), "clamp or back_calculation"));
            }
        };
        model.controller = model.controller.with_anti_windup(law, states, &a_rho)?;
    }
    Ok(Arc::new(model))
}

/// A signal: `None`, `("sines", K x 3 array of (amplitude, omega, phase))` or `("samples", array)`.
fn signal(obj: &Bound<'_, PyAny>) -> PyResult<Signal> {
    if obj.is_none() {
        return Ok(Signal::Zero);
    }
    let (kind, data): (String, Bound<'_, PyAny>) = obj.extract()?;
    match kind.as_str() {
        "sines" => {
            let arr: PyReadonlyArray2<'_, f64> = data.extract()?;
            let a = arr.as_array();
            if a.ncols() != 3 {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "a sines signal is a K x 3 array of (amplitude, omega, phase), got {} columns",
                    a.ncols()
                )));
            }
            Ok(Signal::Sines(
                a.rows().into_iter().map(|r| Sine { amplitude: r[0], omega: r[1], phase: r[2] }).collect(),
            ))
        }
        "samples" => {
            let arr: PyReadonlyArray1<'_, f64> = data.extract()?;
            let a = arr.as_array();
            // `Arc<[f64]>` has no fallible constructor: a fallible allocation of the same size, freed right before
            // the copy, turns an allocation failure into MemoryError instead of an abort.
            let probe = rb_core::error::try_vec::<f64>(a.len(), format_args!("a copy of {} signal samples", a.len()));
            drop(probe.map_err(|e| to_pyerr(obj.py(), &e))?);
            Ok(Signal::Samples(match a.as_slice() {
                Some(s) => Arc::from(s),
                None => Arc::from(a.to_vec()),
            }))
        }
        other => Err(pyo3::exceptions::PyValueError::new_err(format!("unknown signal kind {other:?}"))),
    }
}

fn law(kind: &str, p: &[f64]) -> rb_core::Result<Law> {
    let need = |n: usize| {
        if p.len() == n {
            Ok(())
        } else {
            Err(Error::invalid("reset", format!("{kind} with {p:?}"), format!("{n} parameters")))
        }
    };
    let law = match kind {
        "none" => Law::NoReset,
        "zero_crossing" => Law::ZeroCrossing,
        "band" => {
            need(1)?;
            Law::Band(p[0])
        }
        "hysteresis" => {
            need(2)?;
            Law::Hysteresis { on: p[0], off: p[1] }
        }
        "adaptive" => {
            need(3)?;
            Law::Adaptive { kappa: p[0], window: p[1] as usize, delta_min: p[2] }
        }
        "varying_band" => Law::VaryingBand,
        other => {
            return Err(Error::invalid(
                "reset",
                format!("{other:?}"),
                "must be none, zero_crossing, band, hysteresis, adaptive or varying_band",
            ));
        }
    };
    law.validate()
}

/// The triggers of a schedule, with the shaping filter, observer and band signal its segments carry (one of each
/// per run: segments that use them must agree).
pub(crate) struct Triggers {
    pub(crate) segments: Vec<(usize, Trigger)>,
    pub(crate) shaping: Option<Arc<Shaping>>,
    pub(crate) observer: Option<Arc<Observer>>,
    pub(crate) band: Signal,
}

fn one<T: PartialEq>(slot: &mut Option<T>, value: T, what: &str) -> rb_core::Result<()> {
    match slot {
        Some(old) if *old != value => {
            Err(Error::invalid("reset", format!("two different {what}s"), format!("a run takes one {what}")))
        }
        Some(_) => Ok(()),
        None => {
            *slot = Some(value);
            Ok(())
        }
    }
}

pub(crate) fn triggers(schedule: &[SegmentArgs<'_>], ts: f64) -> rb_core::Result<Triggers> {
    let (mut shaping, mut observer, mut band) = (None, None, None);
    let mut segments = Vec::with_capacity(schedule.len());
    for (k, kind, params, dwell, source, filter, obs, samples) in schedule {
        let source = match source.as_str() {
            "error" => Source::Error,
            "shaped" => {
                let f = filter.as_ref().ok_or_else(|| Error::invalid("reset", "shaped", "needs its filter"))?;
                one(&mut shaping, Shaping::new(&continuous("filter", f)?, ts)?, "shaping filter")?;
                Source::Shaped
            }
            "observer" => {
                let (m, gain) =
                    obs.as_ref().ok_or_else(|| Error::invalid("reset", "observer", "needs its observer"))?;
                let model = continuous("observer model", m)?.zoh(ts)?;
                one(&mut observer, Observer::new(model, gain.as_array().to_vec())?, "observer")?;
                Source::Observer
            }
            other => return Err(Error::invalid("reset source", format!("{other:?}"), "error, shaped or observer")),
        };
        let law = law(kind, params)?;
        if law == Law::VaryingBand {
            let x =
                samples.as_ref().ok_or_else(|| Error::invalid("delta", "missing", "a varying band needs samples"))?;
            one(&mut band, x.as_array().to_vec(), "varying band")?;
        }
        segments.push((*k, Trigger { law, dwell: *dwell, source }));
    }
    Ok(Triggers {
        segments,
        shaping: shaping.map(Arc::new),
        observer: observer.map(Arc::new),
        band: band.map_or(Signal::Zero, |x| Signal::Samples(Arc::from(x))),
    })
}

fn scenario(args: ScenarioArgs<'_>, loops: &[Arc<DiscreteLoop>], signals: &[Signal]) -> rb_core::Result<Scenario> {
    let (
        loop_index,
        quantizer,
        noise_std,
        seed,
        schedule,
        reference,
        disturbance,
        n_steps,
        window_start,
        bounds,
        plant_side,
    ) = args;
    let (bound, u_bound, early_stop) = bounds.split();
    let pick = |what: &str, i: usize| {
        signals.get(i).cloned().ok_or_else(|| Error::invalid(what, i, "signal index out of range"))
    };
    let model = Arc::clone(loops.get(loop_index).ok_or_else(|| Error::invalid("loop", loop_index, "out of range"))?);
    let t = triggers(&schedule, model.ts())?;
    Ok(Scenario {
        model,
        quantizer: quantizer.map(|(q, mode, sat)| crate::quantizer::quantizer(q, &mode, sat)).transpose()?,
        noise_std,
        seed,
        schedule: Schedule::new(t.segments)?,
        reference: pick("reference", reference)?,
        disturbance: pick("disturbance", disturbance)?,
        n_steps,
        window_start,
        bound,
        u_bound,
        delay: plant_side.0,
        u_limit: plant_side.1,
        shaping: t.shaping,
        observer: t.observer,
        band_signal: t.band,
        early_stop,
    })
}

/// Scenarios converted between two checks for Ctrl-C.
const CONVERT_CHUNK: usize = 4096;

fn inputs(
    py: Python<'_>,
    loops: &[LoopArgs<'_>],
    signals: &[Bound<'_, PyAny>],
    scenarios: &Bound<'_, PyAny>,
) -> PyResult<Vec<Scenario>> {
    let loops = loops.iter().map(discrete_loop).collect::<rb_core::Result<Vec<_>>>().map_err(|e| to_pyerr(py, &e))?;
    let signals = signals.iter().map(signal).collect::<PyResult<Vec<_>>>()?;
    let mut out = Vec::with_capacity(scenarios.len().unwrap_or(0));
    for (i, item) in scenarios.try_iter()?.enumerate() {
        if i % CONVERT_CHUNK == CONVERT_CHUNK - 1 {
            py.check_signals()?;
        }
        let args: ScenarioArgs<'_> = item?.extract()?;
        out.push(scenario(args, &loops, &signals).map_err(|e| to_pyerr(py, &e))?);
    }
    Ok(out)
}

/// Whether a run is long enough to need a Ctrl-C watcher: its cost in sample-updates (steps times the sine
/// components it evaluates per step) beyond about a millisecond of work.
fn long(s: &Scenario) -> bool {
    let components = |sig: &Signal| match sig {
        Signal::Sines(v) => v.len(),
        _ => 0,
    };
    let per_step = 1 + components(&s.reference) + components(&s.disturbance);
    s.n_steps.saturating_mul(per_step) > 100_000
}

fn metrics_dict<'py>(py: Python<'py>, m: &Metrics) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("max_abs_e", m.max_abs_e)?;
    d.set_item("rms_e", m.rms_e)?;
    d.set_item("max_abs_e_q", m.max_abs_e_q)?;
    d.set_item("rms_e_q", m.rms_e_q)?;
    d.set_item("resets_window", m.resets_window)?;
    d.set_item("resets_total", m.resets_total)?;
    d.set_item("saturation_window", m.saturation_window)?;
    d.set_item("saturation_total", m.saturation_total)?;
    d.set_item("u_peak", m.u_peak)?;
    // Only where an early stop ended the run (the Python layer's single runs have none).
    if let Some(n) = m.stopped_after {
        d.set_item("stopped_after", n)?;
    }
    Ok(d)
}

/// Simulates one closed-loop scenario.
///
/// Args:
///     loop: (plant (A, B, C, D), controller (A, B, C, D), A_rho, fs, anti_windup None | (law, states, gain)).
///     signals: signal descriptions referenced by index from the scenario.
///     scenario: the scenario tuple (see `resetband.loop`).
///     record: also return the trajectory.
///
/// Returns:
///     (metrics dict, trajectory dict of arrays or None). Raises DivergenceError if the loop diverges.
#[pyfunction]
#[pyo3(name = "simulate")]
pub fn simulate<'py>(
    py: Python<'py>,
    r#loop: LoopArgs<'py>,
    signals: Vec<Bound<'py, PyAny>>,
    scenario: Bound<'py, PyAny>,
    record: bool,
) -> PyResult<(Bound<'py, PyDict>, Option<Bound<'py, PyDict>>)> {
    guarded(py, || {
        let one = pyo3::types::PyList::new(py, [scenario])?;
        let s = inputs(py, std::slice::from_ref(&r#loop), &signals, one.as_any())?.remove(0);
        let (metrics, traj) = detached(py, long(&s), |stop| core_simulate(&s, record, stop))?;
        warn_pool_size(py)?;
        let traj = traj
            .map(|t| -> PyResult<Bound<'py, PyDict>> {
                let d = PyDict::new(py);
                d.set_item("r", t.r.into_pyarray(py))?;
                d.set_item("y", t.y.into_pyarray(py))?;
                d.set_item("y_q", t.y_q.into_pyarray(py))?;
                d.set_item("e", t.e.into_pyarray(py))?;
                d.set_item("e_q", t.e_q.into_pyarray(py))?;
                d.set_item("u", t.u.into_pyarray(py))?;
                d.set_item("reset", t.reset.into_pyarray(py))?;
                Ok(d)
            })
            .transpose()?;
        Ok((metrics_dict(py, &metrics)?, traj))
    })
}

/// Runs many scenarios in parallel (rayon, SIMD batches) and returns their metrics as arrays.
///
/// Args:
///     loops: loop descriptions referenced by index.
///     signals: signal descriptions referenced by index.
///     scenarios: scenario tuples.
///
/// Returns:
///     dict of arrays: max_abs_e, rms_e, max_abs_e_q, rms_e_q, resets_window, resets_total, saturation_window,
///     saturation_total, u_peak (float64), diverged_at (time in s, NaN where the run did not diverge),
///     diverged_value (the value that left its bound, NaN where none), diverged_on_u (1 where u left its
///     bound, 0 where y did, NaN where none) and stopped_after (the samples a run ran where its early stop ended
///     it, NaN where it ran to the end).
#[pyfunction]
#[pyo3(name = "sweep")]
pub fn sweep<'py>(
    py: Python<'py>,
    loops: Vec<LoopArgs<'py>>,
    signals: Vec<Bound<'py, PyAny>>,
    scenarios: Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    guarded(py, || {
        let scenarios = inputs(py, &loops, &signals, &scenarios)?;
        let done = AtomicUsize::new(0);
        let metrics = detached(py, true, |stop| rb_core::sweep::sweep(&scenarios, stop, &done))?;
        warn_pool_size(py)?;
        let column = |f: &dyn Fn(&Metrics) -> f64| -> Bound<'py, PyArray1<f64>> {
            metrics.iter().map(f).collect::<Vec<f64>>().into_pyarray(py)
        };
        let d = PyDict::new(py);
        d.set_item("max_abs_e", column(&|m| m.max_abs_e))?;
        d.set_item("rms_e", column(&|m| m.rms_e))?;
        d.set_item("max_abs_e_q", column(&|m| m.max_abs_e_q))?;
        d.set_item("rms_e_q", column(&|m| m.rms_e_q))?;
        d.set_item("resets_window", column(&|m| m.resets_window as f64))?;
        d.set_item("resets_total", column(&|m| m.resets_total as f64))?;
        d.set_item("saturation_window", column(&|m| m.saturation_window))?;
        d.set_item("saturation_total", column(&|m| m.saturation_total))?;
        d.set_item("u_peak", column(&|m| m.u_peak))?;
        d.set_item("stopped_after", column(&|m| m.stopped_after.map_or(f64::NAN, |n| n as f64)))?;
        d.set_item("diverged_at", column(&|m| m.divergence.map_or(f64::NAN, |v| v.time)))?;
        d.set_item("diverged_value", column(&|m| m.divergence.map_or(f64::NAN, |v| v.value)))?;
        d.set_item(
            "diverged_on_u",
            column(&|m| m.divergence.map_or(f64::NAN, |v| f64::from(u8::from(v.signal == "u")))),
        )?;
        Ok(d)
    })
}

/// Warns (`RuntimeWarning`, once per process each) when the sweeps' pool does not have the size asked for
/// (`RAYON_NUM_THREADS` above the available cores or unreadable, or no pool could be built), and when the kernels
/// do not run the instruction set `RESETBAND_ISA` asks for.
fn warn_pool_size(py: Python<'_>) -> PyResult<()> {
    static WARNED: [AtomicBool; 2] = [AtomicBool::new(false), AtomicBool::new(false)];
    for (warned, w) in WARNED.iter().zip([rb_core::sweep::pool_warning(), rb_core::isa::warning()]) {
        if let Some(w) = w
            && !warned.swap(true, Ordering::Relaxed)
        {
            let message = std::ffi::CString::new(w).unwrap_or_default();
            PyErr::warn(py, &py.get_type::<pyo3::exceptions::PyRuntimeWarning>(), &message, 1)?;
        }
    }
    Ok(())
}
