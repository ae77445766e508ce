//! The sampled-data closed loop: exact-ZOH plant, trapezoidal reset controller, quantizing sensor.
//!
//! At each sample k (t_k = k ts):
//! 1. `y_k = C_p x_p,k` (strictly proper plant);
//! 2. `y_q = quantize(y_k + n_k)` (optional seeded Gaussian noise `n_k`);
//! 3. `e_k = r_k - y_k` (true error), `e_q = r_k - y_q` (what the controller sees);
//! 4. the law decides from `(e_q,k-1, e_q,k)`; the controller takes its flow or jump map
//!    ([`crate::controller`]) with `s = e_q,k-1 + e_q,k`;
//! 5. `u_k = C_c x_c,k + D_c e_q,k`; the plant receives `v_k = sat(u_(k-delay)) + d_k` (zeros before the first
//!    delayed sample, `sat` the actuator's clip to `[lo, hi]`, the controller not told unless it has an
//!    anti-windup, [`crate::antiwindup`]), held over `[t_k, t_k+1)`:
//!    `x_p,k+1 = A_d x_p,k + B_d v_k`.
//!
//! One generic kernel advances `L` independent runs side by side (`L = 1`: a single trajectory); steps 3-4 are the
//! controller's ([`crate::stepper::ControllerLanes`]), 5 the plant side's ([`ActuatorLanes`]). Metrics (errors,
//! resets, the share of samples at the actuator limit, the peak requested |u|) are streamed; trajectories are
//! stored only when asked. A run diverges where `|y|` exceeds its bound or `|u|` its bound (or is not finite).

use crate::controller::DiscreteResetController;
pub use crate::dispatch::{
    LANES, SMALL_BATCHES, SMALL_LANES, simulate, simulate_batch, simulate_batch_on, simulate_on, wide_batches,
};
use crate::early_stop::{EarlyStop, SteadyLane};
use crate::error::{Error, Result, positive};
use crate::lti::{ContinuousSs, DiscreteSs};
use crate::noise::Gaussian;
use crate::quantizer::{Quantizer, QuantizerLanes};
use crate::reset::{Cursor, Law, Schedule, Source, TriggerLanes};
use crate::signal::{RESYNC, Signal, SignalLanes};
use crate::simd::{Lanes, Mask, Matrix, V, affine, dot, from_lanes};
use crate::stepper::ControllerLanes;
use crate::trigger::{Observer, Shaping};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest plant order the kernels take.
pub const MAX_PLANT_ORDER: usize = 16;
/// Largest controller order the kernels take.
pub const MAX_CONTROLLER_ORDER: usize = 16;
/// Largest computation delay in samples.
pub const MAX_DELAY: usize = 64;
/// Samples between subnormal flushes, stop checks and law updates.
pub(crate) const CHUNK: usize = 64;
/// States below this magnitude are flushed to zero: far below any physical signal, and high enough that no
/// product or square in the loop (e.g. the RMS sums) reaches the subnormal range.
pub(crate) const TINY: f64 = 1e-150;

/// A plant and a reset controller discretized at one sample rate.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteLoop {
    /// Plant, exact ZOH.
    pub plant: DiscreteSs,
    /// Controller, trapezoidal rule with reset.
    pub controller: DiscreteResetController,
}

impl DiscreteLoop {
    /// Discretizes `plant` (strictly proper, order 1..=[`MAX_PLANT_ORDER`]) and the reset controller `(controller, a_rho)`
    /// (order <= 16) at the sampling rate `fs` (Hz).
    pub fn new(plant: &ContinuousSs, controller: &ContinuousSs, a_rho: &[f64], fs: f64) -> Result<Self> {
        positive("fs", fs)?;
        if plant.d != 0.0 {
            return Err(Error::invalid(
                "plant D",
                plant.d,
                "the plant must be strictly proper (D = 0): the loop has no algebraic path from u to y",
            ));
        }
        if !(1..=MAX_PLANT_ORDER).contains(&plant.order()) {
            return Err(Error::invalid("plant order", plant.order(), format!("must be in 1..={MAX_PLANT_ORDER}")));
        }
        if controller.order() > MAX_CONTROLLER_ORDER {
            return Err(Error::invalid(
                "controller order",
                controller.order(),
                format!("must be at most {MAX_CONTROLLER_ORDER}"),
            ));
        }
        let ts = 1.0 / fs;
        Ok(DiscreteLoop { plant: plant.zoh(ts)?, controller: DiscreteResetController::new(controller, a_rho, ts)? })
    }

    /// Sample period in seconds.
    pub fn ts(&self) -> f64 {
        self.plant.ts()
    }
}

/// One closed-loop run: the loop, the sensor, the reset schedule, the signals and the metric window.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The discretized loop.
    pub model: Arc<DiscreteLoop>,
    /// The sensor's quantizer (None: ideal sensor).
    pub quantizer: Option<Quantizer>,
    /// Standard deviation of the Gaussian measurement noise (m).
    pub noise_std: f64,
    /// Seed of the noise stream.
    pub seed: u64,
    /// Reset laws over time.
    pub schedule: Schedule,
    /// Reference r.
    pub reference: Signal,
    /// Input disturbance d (added to u at the plant input).
    pub disturbance: Signal,
    /// Number of samples.
    pub n_steps: usize,
    /// First sample of the metric window.
    pub window_start: usize,
    /// Divergence bound on |y|.
    pub bound: f64,
    /// Divergence bound on the |u| the controller requests (`f64::INFINITY`: u must only stay finite).
    pub u_bound: f64,
    /// Computation delay in samples: `u_k` reaches the plant at sample `k + delay`.
    pub delay: usize,
    /// Actuator saturation `(lo, hi)`: the plant receives `clip(u, lo, hi)` (None: no limit).
    pub u_limit: Option<(f64, f64)>,
    /// The shaping filter of the schedule's shaped triggers.
    pub shaping: Option<Arc<Shaping>>,
    /// The observer of the schedule's observer triggers.
    pub observer: Option<Arc<Observer>>,
    /// The half-width of the schedule's varying bands, one sample per step (m).
    pub band_signal: Signal,
    /// When the run may end before `n_steps` ([`crate::early_stop`]; the default: never).
    pub early_stop: EarlyStop,
}

impl Scenario {
    /// The plain run of `model` under `schedule`: `n_steps` samples of `reference` with the metric window from
    /// `window_start`, an ideal sensor (no quantizer, no noise, seed 0), no disturbance, no delay, no actuator
    /// limit, `|y|` bounded by `bound` and `u` only required to stay finite, no early stop. Set the other fields
    /// with struct update syntax (`Scenario { quantizer, ..Scenario::new(..) }`).
    pub fn new(
        model: Arc<DiscreteLoop>,
        schedule: Schedule,
        reference: Signal,
        n_steps: usize,
        window_start: usize,
        bound: f64,
    ) -> Self {
        Scenario {
            model,
            quantizer: None,
            noise_std: 0.0,
            seed: 0,
            schedule,
            reference,
            disturbance: Signal::Zero,
            n_steps,
            window_start,
            bound,
            u_bound: f64::INFINITY,
            delay: 0,
            u_limit: None,
            shaping: None,
            observer: None,
            band_signal: Signal::Zero,
            early_stop: EarlyStop::default(),
        }
    }

    /// Checks everything the kernel relies on.
    pub fn validate(&self) -> Result<()> {
        if self.n_steps == 0 {
            return Err(Error::invalid("n_steps", 0, "a run needs at least one sample"));
        }
        if self.window_start >= self.n_steps {
            return Err(Error::invalid(
                "window start",
                self.window_start,
                format!("the metric window must start before the last sample ({})", self.n_steps),
            ));
        }
        if !(self.noise_std.is_finite() && self.noise_std >= 0.0) {
            return Err(Error::invalid("noise_std", self.noise_std, "must be a finite number >= 0"));
        }
        positive("divergence bound", self.bound)?;
        if self.u_bound.is_nan() || self.u_bound <= 0.0 {
            return Err(Error::invalid("u divergence bound", self.u_bound, "must be > 0 (infinite: no bound)"));
        }
        check_plant_side(self.delay, self.u_limit)?;
        self.early_stop.validate()?;
        let (np, nc) = (self.model.plant.order(), self.model.controller.order());
        if !(1..=MAX_PLANT_ORDER).contains(&np) || nc > MAX_CONTROLLER_ORDER {
            return Err(Error::invalid(
                "loop orders",
                format!("plant {np}, controller {nc}"),
                format!("plant order 1..={MAX_PLANT_ORDER}, controller order <= {MAX_CONTROLLER_ORDER}"),
            ));
        }
        check_triggers(
            &self.schedule,
            self.shaping.as_deref(),
            self.observer.as_deref(),
            &self.band_signal,
            self.model.ts(),
            self.n_steps,
        )?;
        self.reference.validate("reference", self.n_steps)?;
        self.disturbance.validate("disturbance", self.n_steps)
    }

    /// Which kernel variant runs this scenario; scenarios with equal keys may share a batch.
    pub fn kernel_key(&self) -> KernelKey {
        KernelKey {
            plant_order: size_class(self.model.plant.order(), &[2, 4, 8, MAX_PLANT_ORDER]),
            controller_order: size_class(self.model.controller.order(), &[4, 8, 16]),
            quantizer: self.quantizer.map(|q| (q.mode(), q.saturation().is_some())),
            noise: self.noise_std > 0.0,
            sampled_reference: matches!(self.reference, Signal::Samples(_)),
            sampled_disturbance: matches!(self.disturbance, Signal::Samples(_)),
            ts_bits: self.model.ts().to_bits(),
            delay: self.delay,
            saturate: self.u_limit.is_some(),
            extended: !self.schedule.is_basic(),
            sampled_band: matches!(self.band_signal, Signal::Samples(_)),
        }
    }
}

/// Checks the plant side: `delay <= MAX_DELAY` samples, `u_limit` a finite `lo < hi`.
pub(crate) fn check_plant_side(delay: usize, u_limit: Option<(f64, f64)>) -> Result<()> {
    if delay > MAX_DELAY {
        return Err(Error::invalid("delay", delay, format!("must be at most {MAX_DELAY} samples")));
    }
    if let Some((lo, hi)) = u_limit
        && !(lo.is_finite() && hi.is_finite() && lo < hi)
    {
        return Err(Error::invalid("u_limit", format!("({lo}, {hi})"), "needs finite lo < hi"));
    }
    Ok(())
}

/// Checks that the triggers of `schedule` have what they decide on, for a run of `n_steps` at period `ts`: the
/// shaping filter, the observer (at the loop's rate) and the varying band's half-widths (finite, >= 0).
pub(crate) fn check_triggers(
    schedule: &Schedule,
    shaping: Option<&Shaping>,
    observer: Option<&Observer>,
    band: &Signal,
    ts: f64,
    n_steps: usize,
) -> Result<()> {
    if schedule.any(|t| t.source == Source::Shaped) && shaping.is_none() {
        return Err(Error::invalid("reset", "a shaped trigger", "needs the scenario's shaping filter"));
    }
    if schedule.any(|t| t.source == Source::Observer) {
        match observer {
            None => return Err(Error::invalid("reset", "an observer trigger", "needs the scenario's observer")),
            Some(o) if o.ts().to_bits() != ts.to_bits() => {
                return Err(Error::invalid("observer", o.ts(), "must be discretized at the loop's rate"));
            }
            Some(_) => {}
        }
    }
    if schedule.any(|t| t.law == Law::VaryingBand) {
        let Signal::Samples(x) = band else {
            return Err(Error::invalid("delta", "not sampled", "a varying band needs one half-width per step"));
        };
        if let Some(v) = x.iter().take(n_steps).find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(Error::invalid("delta", v, "a varying band's half-widths must be finite and >= 0"));
        }
    }
    band.validate("delta", if matches!(band, Signal::Zero) { 0 } else { n_steps })
}

/// What the plant receives from the controller's output: `v_k = sat(u_(k-delay))`, zeros before the first
/// delayed sample, `sat` the clip to `[lo, hi]` where the run has an actuator limit.
#[derive(Debug, Clone)]
pub struct ActuatorLanes<const L: usize, F: Lanes<L> = V<L>> {
    pub(crate) delay: usize,
    line: [F; MAX_DELAY],
    pos: usize,
    saturate: bool,
    lo: F,
    hi: F,
}

impl<const L: usize, F: Lanes<L>> ActuatorLanes<L, F> {
    /// A delay of `delay <= MAX_DELAY` samples (zeros in the line) and the lanes' `limits` (all or none set).
    pub fn new(delay: usize, limits: [Option<(f64, f64)>; L]) -> Self {
        ActuatorLanes {
            delay,
            line: [F::splat(0.0); MAX_DELAY],
            pos: 0,
            saturate: limits[0].is_some(),
            lo: F::from_array(limits.map(|l| l.map_or(f64::NEG_INFINITY, |l| l.0))),
            hi: F::from_array(limits.map(|l| l.map_or(f64::INFINITY, |l| l.1))),
        }
    }

    /// `v_k` for the controller's output `u_k`; advances the delay line.
    #[inline(always)]
    pub fn apply(&mut self, u: F) -> F {
        let mut v = u;
        if self.delay > 0 {
            v = self.line[self.pos];
            self.line[self.pos] = u;
            self.pos = if self.pos + 1 == self.delay { 0 } else { self.pos + 1 };
        }
        if self.saturate {
            v = F::select(v.lt(self.lo), self.lo, F::select(self.hi.lt(v), self.hi, v));
        }
        v
    }

    /// Where `v` (from [`Self::apply`]) is at the limit: the lanes the actuator clipped (or that asked exactly
    /// for the limit).
    #[inline(always)]
    pub(crate) fn at_limit(&self, v: F) -> F::Mask {
        v.le(self.lo).or(self.hi.le(v))
    }

    /// Lane 0's limit.
    pub(crate) fn limit(&self) -> Option<(f64, f64)> {
        self.saturate.then_some((self.lo.lane(0), self.hi.lane(0)))
    }
}

impl ActuatorLanes<1> {
    pub(crate) fn save(&self, w: &mut Vec<u64>) {
        w.push(self.pos as u64);
        w.extend(self.line.iter().map(|v| v.0[0].to_bits()));
    }

    pub(crate) fn load(&mut self, it: &mut impl Iterator<Item = u64>) -> Option<()> {
        let pos = usize::try_from(it.next()?).ok()?;
        if pos >= self.delay.max(1) {
            return None;
        }
        self.pos = pos;
        for v in &mut self.line {
            *v = V([f64::from_bits(it.next()?)]);
        }
        Some(())
    }
}

/// The structure that selects a kernel instantiation.
#[allow(clippy::struct_excessive_bools)] // independent switches of the kernel, compared as a whole
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct KernelKey {
    pub(crate) plant_order: usize,
    pub(crate) controller_order: usize,
    quantizer: Option<(crate::quantizer::Mode, bool)>,
    noise: bool,
    sampled_reference: bool,
    sampled_disturbance: bool,
    ts_bits: u64,
    delay: usize,
    saturate: bool,
    pub(crate) extended: bool,
    sampled_band: bool,
}

/// The smallest of the increasing `classes` that holds `n` (`usize::MAX` where none does).
pub(crate) fn size_class(n: usize, classes: &[usize]) -> usize {
    classes.iter().copied().find(|&c| n <= c).unwrap_or(usize::MAX)
}

/// Where a run left the divergence bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    /// Time in seconds.
    pub time: f64,
    /// `y` or `u`.
    pub signal: &'static str,
    /// The value there.
    pub value: f64,
    /// The bound it exceeded (for a non-finite `u` without a bound on it, the largest finite number).
    pub bound: f64,
}

impl Divergence {
    /// As an error.
    pub fn error(self) -> Error {
        Error::Divergence { time: self.time, signal: self.signal, value: self.value, bound: self.bound }
    }
}

/// Streaming metrics of one run over its window `[window_start, n_steps)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// max |r - y| in the window.
    pub max_abs_e: f64,
    /// RMS of r - y in the window.
    pub rms_e: f64,
    /// max |r - y_q| in the window.
    pub max_abs_e_q: f64,
    /// RMS of r - y_q in the window.
    pub rms_e_q: f64,
    /// Resets in the window.
    pub resets_window: u64,
    /// Resets in the whole run.
    pub resets_total: u64,
    /// Fraction of the window's samples where the plant received the actuator's limit (0 without a limit).
    pub saturation_window: f64,
    /// Fraction of the run's samples where the plant received the actuator's limit (0 without a limit).
    pub saturation_total: f64,
    /// Peak |u| the controller requested over the run (up to a divergence, without its sample).
    pub u_peak: f64,
    /// Set when the run diverged (the other fields are then NaN or partial).
    pub divergence: Option<Divergence>,
    /// The samples the run ran where its [`EarlyStop`] ended it before `n_steps` (None: it ran to the end); the
    /// window metrics then cover `[window_start, stopped_after)`.
    pub stopped_after: Option<usize>,
}

/// A recorded trajectory, one entry per sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// Reference.
    pub r: Vec<f64>,
    /// Plant output.
    pub y: Vec<f64>,
    /// Measured (noisy, quantized) output.
    pub y_q: Vec<f64>,
    /// True error r - y.
    pub e: Vec<f64>,
    /// Measured error r - y_q.
    pub e_q: Vec<f64>,
    /// Control input.
    pub u: Vec<f64>,
    /// Whether the law fired at the sample.
    pub reset: Vec<bool>,
}

/// Receives lane 0 of every sample (no-op for `()`).
pub trait Recorder {
    /// One sample.
    fn record(&mut self, r: f64, y: f64, y_q: f64, e: f64, e_q: f64, u: f64, reset: bool);
}

impl Recorder for () {
    #[inline(always)]
    fn record(&mut self, _: f64, _: f64, _: f64, _: f64, _: f64, _: f64, _: bool) {}
}

/// A single run's recorder: the trajectory if asked for. One kernel serves runs with and without it (a test per
/// sample, predicted), which halves the single-run kernels a build compiles.
impl Recorder for Option<&mut Trajectory> {
    #[inline(always)]
    fn record(&mut self, r: f64, y: f64, y_q: f64, e: f64, e_q: f64, u: f64, reset: bool) {
        if let Some(t) = self {
            t.record(r, y, y_q, e, e_q, u, reset);
        }
    }
}

impl Recorder for Trajectory {
    #[inline(always)]
    fn record(&mut self, r: f64, y: f64, y_q: f64, e: f64, e_q: f64, u: f64, reset: bool) {
        self.r.push(r);
        self.y.push(y);
        self.y_q.push(y_q);
        self.e.push(e);
        self.e_q.push(e_q);
        self.u.push(u);
        self.reset.push(reset);
    }
}

impl Trajectory {
    /// Room for `n` samples, or [`Error::OutOfMemory`] naming the trajectory and its total size.
    pub(crate) fn try_with_capacity(n: usize) -> Result<Self> {
        let bytes = n.saturating_mul(6 * std::mem::size_of::<f64>() + std::mem::size_of::<bool>());
        let what = || format!("a trajectory of {n} samples, {bytes} bytes in all");
        let f = || crate::error::try_vec(n, what());
        Ok(Trajectory {
            r: f()?,
            y: f()?,
            y_q: f()?,
            e: f()?,
            e_q: f()?,
            u: f()?,
            reset: crate::error::try_vec(n, what())?,
        })
    }
}

/// The plants of `L` runs, zero-padded to the size class `NP`, with the output folded into the state update so
/// that the loop-carried chain `y -> y_q -> e_q -> u -> y` is as short as possible (the controller's output is
/// folded likewise, [`crate::controller::FoldedOutput`]): `y_k+1 = (C_p A_d) x_p,k + (C_p B_d) d_k + (C_p B_d) v_k`.
struct PlantLanes<const NP: usize, const L: usize, F: Lanes<L>> {
    ad: Matrix<NP, L, F>,
    bd: [F; NP],
    cy: [F; NP],
    gy: F,
}

impl<const NP: usize, const L: usize, F: Lanes<L>> PlantLanes<NP, L, F> {
    fn new(lanes: &[&Scenario; L]) -> Self {
        let plant = |l: usize| &lanes[l].model.plant;
        let cy: [nalgebra::RowDVector<f64>; L] = std::array::from_fn(|l| &plant(l).c * &plant(l).a);
        let n = |l: usize| plant(l).order();
        PlantLanes {
            ad: Matrix::from_fn(|i, j| from_lanes(|l| if i < n(l) && j < n(l) { plant(l).a[(i, j)] } else { 0.0 })),
            bd: std::array::from_fn(|i| from_lanes(|l| if i < n(l) { plant(l).b[i] } else { 0.0 })),
            cy: std::array::from_fn(|i| from_lanes(|l| if i < n(l) { cy[l][i] } else { 0.0 })),
            gy: from_lanes(|l| plant(l).c.dot(&plant(l).b.transpose())),
        }
    }
}

/// Runs `L` scenarios of one kernel key side by side on the lane type `F`. Lanes may differ in every number
/// (matrices, q, delta, signals, lengths, windows); a lane that diverges is flagged and no longer counted.
#[inline(always)]
pub(crate) fn kernel<const NP: usize, const NC: usize, const L: usize, const EXT: bool, R: Recorder, F: Lanes<L>>(
    lanes: &[&Scenario; L],
    rec: &mut R,
    stop: &AtomicBool,
) -> Result<[Metrics; L]> {
    let p = PlantLanes::<NP, L, F>::new(lanes);
    let ts = lanes[0].model.ts();
    let quantizer = match lanes[0].quantizer {
        Some(_) => QuantizerLanes::<L, F>::new(std::array::from_fn(|l| {
            lanes[l].quantizer.as_ref().expect("one kernel key: all quantized")
        })),
        None => QuantizerLanes::ideal(),
    };
    let noise = lanes[0].noise_std > 0.0;
    let noise_std = F::from_array(lanes.map(|s| s.noise_std));
    let mut gauss: [Gaussian; L] = std::array::from_fn(|l| Gaussian::new(lanes[l].seed));
    let mut reference = SignalLanes::<L, F>::new(lanes.map(|s| &s.reference), ts);
    let mut disturbance = SignalLanes::<L, F>::new(lanes.map(|s| &s.disturbance), ts);
    let bound = F::from_array(lanes.map(|s| s.bound));
    // |u| <= f64::MAX is `u` finite: the one comparison checks both.
    let u_bound = F::from_array(lanes.map(|s| s.u_bound.min(f64::MAX)));
    let n_end: [usize; L] = lanes.map(|s| s.n_steps);
    let n_max = n_end.iter().copied().max().unwrap_or(0);
    let win_start = lanes.map(|s| s.window_start);
    let mut actuator = ActuatorLanes::<L, F>::new(lanes[0].delay, lanes.map(|s| s.u_limit));
    let schedules = lanes.map(|s| &s.schedule);
    let mut cursor = Cursor::<L>::new();
    let mut ctrl = ControllerLanes::<NC, L, EXT, F>::new(
        lanes.map(|s| &s.model.controller),
        schedules,
        lanes.map(|s| s.shaping.as_deref()),
        lanes.map(|s| s.observer.as_deref()),
        lanes.map(|s| &s.band_signal),
        ts,
        lanes.map(|s| s.u_limit),
    );
    ctrl.fix_schedules(schedules);

    let zero = F::splat(0.0);
    let mut xp = [zero; NP];
    let mut y = zero;
    let (mut max_e, mut max_eq, mut sum_e2, mut sum_eq2) = (zero, zero, zero, zero);
    let (mut resets_win, mut resets_all) = (zero, zero);
    let (mut sat_win, mut sat_all) = (zero, zero);
    let saturate = actuator.saturate;
    // The peak |u| of the runs' counted samples.
    let mut u_peak = zero;
    let mut divergence: [Option<Divergence>; L] = [None; L];
    let mut alive = !F::Mask::none();
    // Early stops (off unless a lane asks): the window resets beyond a budget, a repeating steady state.
    let early = lanes.map(|s| s.early_stop);
    let reset_stop = early.iter().any(|e| e.resets.is_some());
    let reset_limit = F::from_array(early.map(|e| e.resets.map_or(f64::INFINITY, |r| r as f64)));
    let steady_on = early.iter().any(|e| e.steady.is_some());
    let mut steady: [SteadyLane; L] = std::array::from_fn(|l| SteadyLane::new(early[l].steady, win_start[l], n_end[l]));
    let mut stopped: [Option<usize>; L] = [None; L];

    // Most runs (the paper's): one sine, no disturbance, no noise, a round-mode encoder.
    let common = !noise && quantizer.is_plain_round() && reference.is_one_sine() && disturbance.is_zero();
    // The laws in force, rebuilt only where a lane's schedule switches.
    let (triggers, mut next_switch) = cursor.at(schedules, 0);
    let mut law = TriggerLanes::<L, F>::new(triggers);
    let mut k = 0;
    while k < n_max {
        if k % RESYNC == 0 {
            reference.resync(k);
            disturbance.resync(k);
        }
        if stop.load(Ordering::Relaxed) {
            return Err(Error::Interrupted);
        }
        // At fixed samples only (not at the lane events that also end chunks), so that a run's result never
        // depends on the other runs of its batch.
        if k % CHUNK == 0 {
            for x in &mut xp {
                *x = x.flush(TINY);
            }
            y = y.flush(TINY);
            ctrl.flush();
        }
        if k >= next_switch {
            let (triggers, next) = cursor.at(schedules, k);
            (law, next_switch) = (TriggerLanes::new(triggers), next);
        }
        // The chunk ends where any lane's law, window or run changes, so the masks below hold throughout it.
        let mut next_event =
            lanes.iter().flat_map(|s| [s.window_start, s.n_steps]).filter(|&s| s > k).fold(next_switch, usize::min);
        if steady_on {
            next_event = steady.iter().map(SteadyLane::next).filter(|&s| s > k).fold(next_event, usize::min);
        }
        let mut end = (k - k % CHUNK + CHUNK).min(n_max).min(next_event);
        let in_window = F::Mask::from_fn(|l| k >= win_start[l]);
        let running = F::Mask::from_fn(|l| k < n_end[l]);
        let (counted, active) = (in_window.and(running).and(alive), running.and(alive));
        let counting = counted.any();
        // The chunk's peak |u| in every lane, off the loop's chain: merged where counted at the chunk's end or at a
        // divergence.
        let mut chunk_peak = zero;
        // The sample loop; `$common` for the configuration of most runs (`common`), whose checks it drops: the
        // same operations on the same numbers.
        macro_rules! samples {
            ($common:expr) => {
                while k < end {
                    let r = if $common { reference.next_sine() } else { reference.next(k) };
                    let d = if $common { zero } else { disturbance.next(k) };
                    let y_m = if !$common && noise { y + noise_std * from_lanes(|l| gauss[l].sample()) } else { y };
                    let y_q = if $common { quantizer.apply_round(y_m) } else { quantizer.apply(y_m) };
                    let e_q = r - y_q;
                    let (u, fire) = ctrl.step(k, &law, r, y_q);
                    rec.record(r.lane(0), y.lane(0), y_q.lane(0), (r - y).lane(0), e_q.lane(0), u.lane(0), fire.get(0));

                    let u_abs = u.abs();
                    let ok = y.abs().le(bound).and(u_abs.le(u_bound));
                    if (!ok).and(alive).any() {
                        crate::simd::cold_path();
                        let (ys, us, bounds, u_bounds) =
                            (y.to_array(), u.to_array(), bound.to_array(), u_bound.to_array());
                        for l in 0..L {
                            if alive.get(l) && !ok.get(l) && k < n_end[l] {
                                divergence[l] = Some(if ys[l].abs() <= bounds[l] {
                                    Divergence { time: k as f64 * ts, signal: "u", value: us[l], bound: u_bounds[l] }
                                } else {
                                    Divergence { time: k as f64 * ts, signal: "y", value: ys[l], bound: bounds[l] }
                                });
                            }
                        }
                        // The diverging lanes' peak up to the previous sample.
                        u_peak = F::select(active.and(alive).and(!ok), u_peak.max(chunk_peak), u_peak);
                        alive = alive.and(ok);
                        if L == 1 {
                            break;
                        }
                    }
                    resets_all = resets_all + F::ones(fire.and(active).and(ok));
                    chunk_peak = chunk_peak.max(u_abs);
                    // Before every lane's window (half of a typical run) the window's metrics would add zeros.
                    if counting {
                        // The true error only here: computed beside e_q, it was packed with it into the loop's chain.
                        let e = r - y;
                        let win = counted.and(ok);
                        resets_win = resets_win + F::ones(fire.and(win));
                        max_e = F::select(win, max_e.max(e.abs()), max_e);
                        max_eq = F::select(win, max_eq.max(e_q.abs()), max_eq);
                        sum_e2 = sum_e2 + F::select(win, e * e, zero);
                        sum_eq2 = sum_eq2 + F::select(win, e_q * e_q, zero);
                        if reset_stop {
                            let over = reset_limit.lt(resets_win).and(win);
                            if over.any() {
                                crate::simd::cold_path();
                                for l in 0..L {
                                    if over.get(l) {
                                        stopped[l] = Some(k + 1);
                                        steady[l].end();
                                    }
                                }
                                u_peak = F::select(over, u_peak.max(chunk_peak), u_peak);
                                alive = alive.and(!over);
                                // The chunk ends after this sample: its masks are recomputed without the lane.
                                end = k + 1;
                            }
                        }
                    }

                    let v = actuator.apply(u);
                    if saturate {
                        let at_limit = actuator.at_limit(v);
                        sat_all = sat_all + F::ones(at_limit.and(active).and(ok));
                        if counting {
                            sat_win = sat_win + F::ones(at_limit.and(counted).and(ok));
                        }
                    }
                    ctrl.observe(v, y_q);
                    y = (dot(&p.cy, &xp) + p.gy * d) + p.gy * v;
                    xp = affine(&p.ad, &xp, &p.bd, v + d);
                    k += 1;
                }
            };
        }
        if common {
            samples!(true);
        } else {
            samples!(false);
        }
        u_peak = F::select(active.and(alive), u_peak.max(chunk_peak), u_peak);
        if steady_on {
            let (peaks, resets) = (max_e.to_array(), resets_win.to_array());
            let holds: [bool; L] =
                std::array::from_fn(|l| steady[l].next() == k && alive.get(l) && steady[l].close(peaks[l], resets[l]));
            if holds.contains(&true) {
                for l in (0..L).filter(|&l| holds[l]) {
                    stopped[l] = Some(k);
                }
                alive = alive.and(!F::Mask::from_fn(|l| holds[l]));
            }
        }
        // Done when no lane that is still counted (not diverged, not stopped) has samples left.
        if !F::Mask::from_fn(|l| k < n_end[l]).and(alive).any() {
            break;
        }
    }
    let (max_e, max_eq, sum_e2, sum_eq2) = (max_e.to_array(), max_eq.to_array(), sum_e2.to_array(), sum_eq2.to_array());
    let (resets_win, resets_all) = (resets_win.to_array(), resets_all.to_array());
    let (sat_win, sat_all, u_peak) = (sat_win.to_array(), sat_all.to_array(), u_peak.to_array());
    Ok(std::array::from_fn(|l| {
        let ran = stopped[l].unwrap_or(n_end[l]);
        let count = (ran - win_start[l]) as f64;
        Metrics {
            max_abs_e: max_e[l],
            rms_e: (sum_e2[l] / count).sqrt(),
            max_abs_e_q: max_eq[l],
            rms_e_q: (sum_eq2[l] / count).sqrt(),
            resets_window: resets_win[l] as u64,
            resets_total: resets_all[l] as u64,
            saturation_window: sat_win[l] / count,
            saturation_total: sat_all[l] / ran as f64,
            u_peak: u_peak[l],
            divergence: divergence[l],
            stopped_after: stopped[l],
        }
    }))
}
