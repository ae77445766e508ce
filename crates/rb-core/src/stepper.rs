//! The reset controller advanced one sample at a time: from the measured output `y_q` to the control input `u_k`
//! and the reset flag, with the decision signals of the extended triggers and the observer's update from the
//! input the plant receives.
//!
//! At sample k, with the trigger in force ([`TriggerLanes`]):
//! 1. `e_q = r_k - y_q`; the decision signal `s` is `e_q`, the shaped `C_s e_q` or the observer's `r_k - y_hat_k`
//!    ([`crate::trigger`]);
//! 2. the law decides from `(s_{k-1}, s_k)` ([`crate::reset`]);
//! 3. `u_k = cu x_{k-1} + gu_prev e_q,k-1 + gu e_q,k` and `x_k = Φ x_{k-1} + Γ (e_q,k-1 + e_q,k)`, with the jump
//!    map `(Φ_J, Γ_J)` and its folded output where the law fires ([`FoldedOutput`]);
//! 4. where the run has an anti-windup and an actuator limit, the named states and `u_k` follow its law
//!    ([`crate::antiwindup`]);
//! 5. the observer takes `v_k`, the input the plant receives (after delay and saturation), and `y_q`.
//!
//! [`ControllerLanes`] is this step for `L` lanes: the closed-loop kernel runs it for a batch or for one run.
//! [`Controller`] is one run stepped from outside (hardware in the loop, co-simulation): the kernel's extended
//! scalar lane, which keeps the loop's delay line and saturation for its observer and its anti-windup (its
//! output is the controller's `u`; delay and saturation are the plant side's).

use crate::antiwindup::AntiWindupLanes;
use crate::closed_loop::{ActuatorLanes, CHUNK, MAX_CONTROLLER_ORDER, TINY, check_plant_side, check_triggers};
use crate::controller::{DiscreteResetController, FoldedOutput};
use crate::error::{Error, Result, finite};
use crate::reset::{Law, Schedule, Source, Trigger, TriggerLanes, TriggerState, outside_band};
use crate::signal::{Signal, SignalLanes};
use crate::simd::{Lanes, M, Mask, Matrix, V, affine, dot, from_lanes};
use crate::trigger::{Observer, ObserverLanes, Shaping, ShapingLanes};
use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The reset controllers of `L` runs, zero-padded to `NC` states, with their decision signals and law states.
/// `EXT`: the extended triggers (hysteresis, adaptive and varying bands, dwell, shaped and observer signals).
/// `F`: the lane type ([`Lanes`]; the same bits with every one).
#[derive(Debug, Clone)]
#[allow(clippy::struct_excessive_bools)] // the `*_on` flags: what the run's schedules use, tested per sample
pub struct ControllerLanes<const NC: usize, const L: usize, const EXT: bool, F: Lanes<L> = V<L>> {
    phi: Matrix<NC, L, F>,
    gamma: [F; NC],
    phi_jump: Matrix<NC, L, F>,
    gamma_jump: [F; NC],
    cu: [F; NC],
    gu_prev: F,
    gu: F,
    cu_jump: [F; NC],
    gu_prev_jump: F,
    gu_jump: F,
    x: [F; NC],
    e_prev: F,
    shaping_on: bool,
    observer_on: bool,
    varying_on: bool,
    /// Any of the three above.
    signals_on: bool,
    shaping: ShapingLanes<L, F>,
    observer: ObserverLanes<L, F>,
    band: SignalLanes<L, F>,
    state: TriggerState<L, F>,
    es_prev: F,
    obs_prev: F,
    y_hat: F,
    aw: AntiWindupLanes<NC, L, F>,
}

impl<const NC: usize, const L: usize, const EXT: bool, F: Lanes<L>> ControllerLanes<NC, L, EXT, F> {
    /// At rest: `controllers` (order <= NC) with the shaping filters, observers and varying bands their
    /// `schedules` use, sampled every `ts` seconds; their anti-windups act with the actuator `limits`.
    pub fn new(
        controllers: [&DiscreteResetController; L],
        schedules: [&Schedule; L],
        shaping: [Option<&Shaping>; L],
        observers: [Option<&Observer>; L],
        bands: [&Signal; L],
        ts: f64,
        limits: [Option<(f64, f64)>; L],
    ) -> Self {
        let z = F::splat(0.0);
        let uses = |f: &dyn Fn(&Trigger) -> bool| EXT && schedules.iter().any(|s| s.any(f));
        let folded: [FoldedOutput; L] = controllers.map(DiscreteResetController::folded);
        let n = |l: usize| controllers[l].order();
        // Lane l's entry i of `f`, zero past its order.
        let vector = |f: &dyn Fn(usize, usize) -> f64| -> [F; NC] {
            std::array::from_fn(|i| from_lanes(|l| if i < n(l) { f(l, i) } else { 0.0 }))
        };
        let matrix = |f: &dyn Fn(usize, usize, usize) -> f64| {
            Matrix::from_fn(|i, j| from_lanes(|l| if i < n(l) && j < n(l) { f(l, i, j) } else { 0.0 }))
        };
        let scalar = |f: &dyn Fn(&FoldedOutput) -> f64| from_lanes(|l| f(&folded[l]));
        let shaping_on = uses(&|t| t.source == Source::Shaped);
        let observer_on = uses(&|t| t.source == Source::Observer);
        let varying_on = uses(&|t| t.law == Law::VaryingBand);
        ControllerLanes {
            phi: matrix(&|l, i, j| controllers[l].phi[(i, j)]),
            gamma: vector(&|l, i| controllers[l].gamma[i]),
            phi_jump: matrix(&|l, i, j| controllers[l].phi_jump[(i, j)]),
            gamma_jump: vector(&|l, i| controllers[l].gamma_jump[i]),
            cu: vector(&|l, i| folded[l].cu[i]),
            gu_prev: scalar(&|f| f.gu_prev),
            gu: scalar(&|f| f.gu),
            cu_jump: vector(&|l, i| folded[l].cu_jump[i]),
            gu_prev_jump: scalar(&|f| f.gu_prev_jump),
            gu_jump: scalar(&|f| f.gu_jump),
            x: [z; NC],
            e_prev: z,
            shaping_on,
            observer_on,
            varying_on,
            signals_on: shaping_on || observer_on || varying_on,
            shaping: ShapingLanes::new(shaping),
            observer: ObserverLanes::new(observers),
            band: SignalLanes::new(bands, ts),
            state: TriggerState::new(uses(&|t| matches!(t.law, Law::Adaptive { .. }))),
            es_prev: z,
            obs_prev: z,
            y_hat: z,
            aw: AntiWindupLanes::new(controllers.map(|c| c.anti_windup.as_ref()), limits),
        }
    }

    /// Runs of the closed-loop kernel, whose `schedules` are fixed: the law state keeps only what they read
    /// ([`TriggerState::fix`]; a stepped [`Controller`] keeps all of it, which its state words hold).
    pub(crate) fn fix_schedules(&mut self, schedules: [&Schedule; L]) {
        self.state.fix(schedules);
    }

    /// Sets the states below the kernel's subnormal guard to zero (at every [`CHUNK`]-th sample).
    #[inline(always)]
    pub fn flush(&mut self) {
        for x in &mut self.x {
            *x = x.flush(TINY);
        }
        self.e_prev = self.e_prev.flush(TINY);
        if self.aw.on {
            self.aw.excess = self.aw.excess.flush(TINY);
        }
        if EXT {
            self.shaping.flush(TINY);
            self.observer.flush(TINY);
            self.es_prev = self.es_prev.flush(TINY);
            self.obs_prev = self.obs_prev.flush(TINY);
        }
    }

    /// Sample `k` with the trigger `law` in force: reference `r`, measured output `y_q`; returns `(u_k, fired)`.
    #[inline(always)]
    pub fn step(&mut self, k: usize, law: &TriggerLanes<L, F>, r: F, y_q: F) -> (F, F::Mask) {
        let e_q = r - y_q;
        let e_prev = self.e_prev;
        let fire = if EXT && !self.signals_on {
            // Every segment decides on the error with a fixed band (`pick` gives the error).
            law.fires(k, e_prev, e_q, F::splat(0.0), &mut self.state)
        } else if EXT {
            // The shaped and observer signals only where a segment of the run decides on them.
            let e_s = if self.shaping_on { self.shaping.step(e_prev, e_q) } else { e_q };
            if self.observer_on {
                self.y_hat = self.observer.estimate();
            }
            let e_o = if self.observer_on { r - self.y_hat } else { e_q };
            let s_prev = law.pick(e_prev, self.es_prev, self.obs_prev);
            let s_now = law.pick(e_q, e_s, e_o);
            let delta = if self.varying_on { self.band.next(k) } else { F::splat(0.0) };
            if self.shaping_on {
                self.es_prev = e_s;
            }
            if self.observer_on {
                self.obs_prev = e_o;
            }
            law.fires(k, s_prev, s_now, delta, &mut self.state)
        } else {
            law.basic().fires(e_prev, e_q)
        };
        let s = e_prev + e_q;
        let x_prev = self.x;
        let u_flow = (dot(&self.cu, &self.x) + self.gu_prev * e_prev) + self.gu * e_q;
        let flow = affine(&self.phi, &self.x, &self.gamma, s);
        let u = if fire.any() {
            let u_jump = (dot(&self.cu_jump, &self.x) + self.gu_prev_jump * e_prev) + self.gu_jump * e_q;
            let jump = affine(&self.phi_jump, &self.x, &self.gamma_jump, s);
            for i in 0..NC {
                self.x[i] = F::select(fire, jump[i], flow[i]);
            }
            F::select(fire, u_jump, u_flow)
        } else {
            self.x = flow;
            u_flow
        };
        let u = if self.aw.on { self.aw.apply(&mut self.x, &x_prev, u) } else { u };
        self.e_prev = e_q;
        (u, fire)
    }

    /// The observer's update from `v_k`, the input the plant receives at sample k, and `y_q` (after [`Self::step`]).
    #[inline(always)]
    pub fn observe(&mut self, v: F, y_q: F) {
        if EXT && self.observer_on {
            self.observer.update(v, y_q, self.y_hat);
        }
    }
}

/// The lanes of one run in the size class of its controller.
#[derive(Debug, Clone)]
enum Sized {
    C4(Box<ControllerLanes<4, 1, true>>),
    C8(Box<ControllerLanes<8, 1, true>>),
    C16(Box<ControllerLanes<16, 1, true>>),
}

macro_rules! on_lanes {
    ($lanes:expr, $l:ident => $e:expr) => {
        match $lanes {
            Sized::C4($l) => $e,
            Sized::C8($l) => $e,
            Sized::C16($l) => $e,
        }
    };
}

/// The part of a stepped run that does not depend on the controller's size.
#[derive(Debug, Clone)]
struct Run {
    actuator: ActuatorLanes<1>,
    schedule: Schedule,
    law: TriggerLanes<1>,
    next_switch: usize,
    k: usize,
    resets: u64,
}

impl Run {
    /// The trigger in force at `self.k` and the next switching sample.
    fn refresh(&mut self) {
        let segments = self.schedule.segments();
        let i = segments.partition_point(|s| s.0 <= self.k).saturating_sub(1);
        self.law = TriggerLanes::new([segments[i].1]);
        self.next_switch = segments.get(i + 1).map_or(usize::MAX, |s| s.0);
    }

    #[inline(always)]
    fn step<const NC: usize>(&mut self, lanes: &mut ControllerLanes<NC, 1, true>, r: f64, y_q: f64) -> f64 {
        let k = self.k;
        if k.is_multiple_of(CHUNK) {
            lanes.flush();
        }
        if k >= self.next_switch {
            self.refresh();
        }
        let (u, fire) = lanes.step(k, &self.law, V([r]), V([y_q]));
        let v = self.actuator.apply(u);
        lanes.observe(v, V([y_q]));
        self.k += 1;
        self.resets += u64::from(fire.get(0));
        u.0[0]
    }
}

/// Samples between polls of the stop flag in [`Controller::steps`].
const POLL: usize = 1 << 16;
/// Tag of the state layout of [`Controller::state`].
const STATE_TAG: u64 = 0x7262_7374_6570_0002;

/// One run of a reset controller stepped sample by sample from outside: `step(r, y_q) -> u` is sample `k` of the
/// closed-loop kernel's scalar lane (extended path), so feeding the `y_q` of a simulated run reproduces its `u`
/// bit for bit. The loop's schedule switches at its samples until [`Controller::set_law`] replaces it.
#[derive(Debug, Clone)]
pub struct Controller {
    lanes: Sized,
    fresh: Sized,
    run: Run,
    model: DiscreteResetController,
    shaping: Option<Arc<Shaping>>,
    observer: Option<Arc<Observer>>,
    band: Signal,
    band_len: usize,
}

fn same<T: PartialEq>(mine: Option<&T>, theirs: Option<&T>) -> bool {
    theirs.is_none() || mine == theirs
}

impl Controller {
    /// The controller `model` (order <= 16) at rest with its `schedule`, the shaping filter, observer and varying
    /// band the schedule uses, and the loop's `delay` and `u_limit` (which only the observer and the model's
    /// anti-windup see).
    pub fn new(
        model: &DiscreteResetController,
        schedule: Schedule,
        shaping: Option<Arc<Shaping>>,
        observer: Option<Arc<Observer>>,
        band: Signal,
        delay: usize,
        u_limit: Option<(f64, f64)>,
    ) -> Result<Self> {
        let nc = model.order();
        if nc > MAX_CONTROLLER_ORDER {
            return Err(Error::invalid("controller order", nc, format!("must be at most {MAX_CONTROLLER_ORDER}")));
        }
        check_plant_side(delay, u_limit)?;
        let band_len = match &band {
            Signal::Samples(x) => x.len(),
            _ => 0,
        };
        check_triggers(&schedule, shaping.as_deref(), observer.as_deref(), &band, model.ts, band_len)?;
        // Keep only what the schedule uses: a later law may take exactly these, which have run since sample 0.
        let shaping = shaping.filter(|_| schedule.any(|t| t.source == Source::Shaped));
        let observer = observer.filter(|_| schedule.any(|t| t.source == Source::Observer));
        let (band, band_len) =
            if schedule.any(|t| t.law == Law::VaryingBand) { (band, band_len) } else { (Signal::Zero, 0) };
        macro_rules! lanes {
            ($n:literal, $variant:ident) => {{
                let l = ControllerLanes::<$n, 1, true>::new(
                    [model],
                    [&schedule],
                    [shaping.as_deref()],
                    [observer.as_deref()],
                    [&band],
                    model.ts,
                    [u_limit],
                );
                Sized::$variant(Box::new(l))
            }};
        }
        let lanes = match nc {
            0..=4 => lanes!(4, C4),
            5..=8 => lanes!(8, C8),
            _ => lanes!(16, C16),
        };
        let mut run = Run {
            actuator: ActuatorLanes::new(delay, [u_limit]),
            law: TriggerLanes::new([schedule.law_at(0)]),
            schedule,
            next_switch: 0,
            k: 0,
            resets: 0,
        };
        run.refresh();
        Ok(Controller { fresh: lanes.clone(), lanes, run, model: model.clone(), shaping, observer, band, band_len })
    }

    /// Samples stepped since the start (the next sample's index k).
    pub fn k(&self) -> usize {
        self.run.k
    }

    /// Resets carried out since the start.
    pub fn resets(&self) -> u64 {
        self.run.resets
    }

    /// The discretized controller.
    pub fn model(&self) -> &DiscreteResetController {
        &self.model
    }

    /// The shaping filter the schedule uses.
    pub fn shaping(&self) -> Option<&Shaping> {
        self.shaping.as_deref()
    }

    /// The observer the schedule uses.
    pub fn observer(&self) -> Option<&Observer> {
        self.observer.as_deref()
    }

    /// Fails if a varying band would be in force at a sample of `[k, k + n)` past its half-widths.
    fn check_band(&self, n: usize) -> Result<()> {
        let (k, end) = (self.run.k, self.run.k.saturating_add(n));
        let from = k.max(self.band_len);
        let segments = self.run.schedule.segments();
        for (i, (start, t)) in segments.iter().enumerate() {
            let stop = segments.get(i + 1).map_or(usize::MAX, |s| s.0);
            if t.law == Law::VaryingBand && *start < end && stop > from && from < end {
                return Err(Error::invalid(
                    "delta",
                    format!("{} half-widths", self.band_len),
                    format!("a varying band needs one half-width per sample: sample {} is past them", from.max(*start)),
                ));
            }
        }
        Ok(())
    }

    /// Sample k: the reference `r` and the measured (quantized) output `y_q`; returns `u_k`.
    pub fn step(&mut self, r: f64, y_q: f64) -> Result<f64> {
        finite("r", r)?;
        finite("y_meas", y_q)?;
        self.check_band(1)?;
        Ok(on_lanes!(&mut self.lanes, l => self.run.step(l, r, y_q)))
    }

    /// Samples k .. k + n: `u[i]` from `r[i]` and `y_q[i]` (all of equal length, finite). `stop` is polled.
    pub fn steps(&mut self, r: &[f64], y_q: &[f64], u: &mut [f64], stop: &AtomicBool) -> Result<()> {
        if r.len() != y_q.len() || u.len() != r.len() {
            return Err(Error::invalid(
                "y_meas",
                format!("{} samples", y_q.len()),
                format!("needs one per reference sample ({})", r.len()),
            ));
        }
        if let Some(v) = r.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("r", v, "samples must be finite"));
        }
        if let Some(v) = y_q.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid("y_meas", v, "samples must be finite"));
        }
        self.check_band(r.len())?;
        for start in (0..r.len()).step_by(POLL) {
            if stop.load(Ordering::Relaxed) {
                return Err(Error::Interrupted);
            }
            let end = (start + POLL).min(r.len());
            on_lanes!(&mut self.lanes, l => {
                for i in start..end {
                    u[i] = self.run.step(l, r[i], y_q[i]);
                }
            });
        }
        Ok(())
    }

    /// Back to rest at sample 0 (the law set by [`Controller::set_law`], if any, stays).
    pub fn reset_state(&mut self) {
        self.lanes = self.fresh.clone();
        self.run.actuator = ActuatorLanes::new(self.run.actuator.delay, [self.run.actuator.limit()]);
        (self.run.k, self.run.resets) = (0, 0);
        self.run.refresh();
        if self.run.schedule.any(|t| matches!(t.law, Law::Adaptive { .. })) {
            let (k, law) = (self.run.k, &self.run.law);
            on_lanes!(&mut self.lanes, l => l.start_history(k, law));
        }
    }

    /// From the next sample on, `trigger` decides instead of the schedule. What it decides on must be what the
    /// schedule provided since sample 0: its `shaping` filter, `observer` or varying `band` (when given) must
    /// equal the controller's.
    pub fn set_law(
        &mut self,
        trigger: Trigger,
        shaping: Option<&Shaping>,
        observer: Option<&Observer>,
        band: &Signal,
    ) -> Result<()> {
        let trigger = trigger.validate()?;
        let missing = |what: &str| {
            Error::invalid(
                "law",
                format!("a law with a new {what}"),
                format!(
                    "the controller's {what} runs from sample 0: build the controller from a loop whose schedule uses it"
                ),
            )
        };
        if (trigger.source == Source::Shaped && self.shaping.is_none()) || !same(self.shaping.as_deref(), shaping) {
            return Err(missing("shaping filter"));
        }
        if (trigger.source == Source::Observer && self.observer.is_none()) || !same(self.observer.as_deref(), observer)
        {
            return Err(missing("observer"));
        }
        if trigger.law == Law::VaryingBand && (matches!(self.band, Signal::Zero) || *band != self.band) {
            return Err(missing("varying band"));
        }
        if matches!(trigger.law, Law::Adaptive { .. }) {
            let (k, law) = (self.run.k, &self.run.law);
            on_lanes!(&mut self.lanes, l => l.start_history(k, law));
        }
        self.run.schedule = Schedule::constant(trigger)?;
        self.run.refresh();
        Ok(())
    }

    /// The state as words (`f64` as bits), to be restored by [`Controller::set_state`] on a controller built
    /// the same way.
    pub fn state(&self) -> Vec<u64> {
        let mut w = vec![STATE_TAG, self.run.k as u64, self.run.resets];
        on_lanes!(&self.lanes, l => l.save(&mut w));
        self.run.actuator.save(&mut w);
        w
    }

    /// Restores [`Controller::state`].
    pub fn set_state(&mut self, words: &[u64]) -> Result<()> {
        let bad =
            || Error::invalid("state", format!("{} words", words.len()), "must come from this controller's state()");
        let mut it = words.iter().copied();
        if it.next() != Some(STATE_TAG) {
            return Err(bad());
        }
        let mut restored = self.clone();
        let (k, resets) = (it.next().ok_or_else(bad)?, it.next().ok_or_else(bad)?);
        (restored.run.k, restored.run.resets) = (usize::try_from(k).map_err(|_| bad())?, resets);
        on_lanes!(&mut restored.lanes, l => l.load(&mut it)).ok_or_else(bad)?;
        restored.run.actuator.load(&mut it).ok_or_else(bad)?;
        if it.next().is_some() {
            return Err(bad());
        }
        restored.run.refresh();
        *self = restored;
        Ok(())
    }
}

fn value(it: &mut impl Iterator<Item = u64>) -> Option<V<1>> {
    it.next().map(|b| V([f64::from_bits(b)]))
}

impl<const NC: usize> ControllerLanes<NC, 1, true> {
    /// Starts the adaptive band's history at sample `k` if it is not kept yet (the schedule had no adaptive band),
    /// as the kernel holds it under `previous`, the law of sample `k - 1`: one entry, `(k - 1, h_(k-1))`.
    fn start_history(&mut self, k: usize, previous: &TriggerLanes<1>) {
        if self.state.history.is_some() {
            return;
        }
        let mut history = VecDeque::new();
        if k > 0 {
            let s = previous.pick(self.e_prev, self.es_prev, self.obs_prev);
            let band = if self.varying_on { self.band.next(k - 1) } else { V::splat(0.0) };
            history.push_back((k - 1, outside_band(s, previous.band_delta(band)).0[0]));
        }
        self.state.history = Some([history]);
    }

    fn save(&self, w: &mut Vec<u64>) {
        let bits = |v: &V<1>| v.0[0].to_bits();
        w.push(NC as u64);
        w.extend(self.x.iter().map(bits));
        w.extend([&self.e_prev, &self.es_prev, &self.obs_prev, &self.y_hat, &self.aw.excess].map(bits));
        w.extend(self.shaping.x.iter().map(bits));
        w.extend(self.observer.x.iter().map(bits));
        w.extend([self.state.armed.0[0], self.state.last_reset.0[0].to_bits()]);
        match &self.state.history {
            None => w.push(0),
            Some(history) => {
                w.extend([1, history[0].len() as u64]);
                for &(j, h) in &history[0] {
                    w.extend([j as u64, h.to_bits()]);
                }
            }
        }
    }

    fn load(&mut self, it: &mut impl Iterator<Item = u64>) -> Option<()> {
        if it.next()? != NC as u64 {
            return None;
        }
        for x in &mut self.x {
            *x = value(it)?;
        }
        for v in [&mut self.e_prev, &mut self.es_prev, &mut self.obs_prev, &mut self.y_hat, &mut self.aw.excess] {
            *v = value(it)?;
        }
        for x in self.shaping.x.iter_mut().chain(self.observer.x.iter_mut()) {
            *x = value(it)?;
        }
        let armed = it.next()?;
        if armed != 0 && armed != u64::MAX {
            return None;
        }
        self.state.armed = M([armed]);
        self.state.last_reset = value(it)?;
        self.state.history = match it.next()? {
            0 => None,
            1 => {
                let n = usize::try_from(it.next()?).ok()?;
                let mut h = VecDeque::new();
                for _ in 0..n {
                    let j = usize::try_from(it.next()?).ok()?;
                    h.push_back((j, f64::from_bits(it.next()?)));
                }
                Some([h])
            }
            _ => return None,
        };
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closed_loop::{DiscreteLoop, Scenario, simulate};
    use crate::lti::ContinuousSs;
    use crate::quantizer::{Mode, Quantizer};
    use crate::signal::Sine;

    fn mass(schedule: Schedule, delay: usize, u_limit: Option<(f64, f64)>) -> Scenario {
        let lead = |wd: f64, wt: f64| ContinuousSs::new(&[-wt], &[1.0], &[wt - wt * wt / wd], wt / wd).unwrap();
        let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
        let gfore = ContinuousSs::new(&[-160.0], &[160.0], &[1.0], 0.0).unwrap();
        let pi = ContinuousSs::new(&[0.0], &[1.0], &[6.0954e5 * 94.0], 6.0954e5).unwrap();
        let ctrl = gfore.series(&lead(172.0, 9420.0)).series(&lead(530.0, 1680.0)).series(&pi);
        let model = Arc::new(DiscreteLoop::new(&plant, &ctrl, &[0.5, 1.0, 1.0, 1.0], 1e4).unwrap());
        let observer = Observer::new(plant.zoh(1e-4).unwrap(), vec![0.3, 0.02]).unwrap();
        Scenario {
            quantizer: Some(Quantizer::new(5e-3 / 512.0, Mode::Round, None).unwrap()),
            delay,
            u_limit,
            observer: Some(Arc::new(observer)),
            ..Scenario::new(
                model,
                schedule,
                Signal::Sines(vec![Sine { amplitude: 5e-3, omega: 50.0, phase: 0.0 }]),
                3000,
                1000,
                1e3,
            )
        }
    }

    fn controller(s: &Scenario) -> Controller {
        let (m, sh, o) = (&s.model.controller, s.shaping.clone(), s.observer.clone());
        Controller::new(m, s.schedule.clone(), sh, o, s.band_signal.clone(), s.delay, s.u_limit).unwrap()
    }

    fn observed(law: Law, dwell: usize) -> Trigger {
        Trigger { law, dwell, source: Source::Observer }
    }

    #[test]
    fn stepping_the_measured_output_reproduces_the_simulated_input_bit_for_bit() {
        let laws = [
            Schedule::constant(Law::ZeroCrossing).unwrap(),
            Schedule::new(vec![(0, Trigger::from(Law::ZeroCrossing)), (1234, Law::Band(20e-6).into())]).unwrap(),
            Schedule::constant(observed(Law::Band(2e-6), 10)).unwrap(),
            Schedule::constant(Law::Adaptive { kappa: 0.5, window: 50, delta_min: 2e-6 }).unwrap(),
        ];
        for schedule in laws {
            for (delay, u_limit) in [(0, None), (2, Some((-400.0, 400.0)))] {
                let s = mass(schedule.clone(), delay, u_limit);
                let (m, traj) = simulate(&s, true, &AtomicBool::new(false)).unwrap();
                let t = traj.unwrap();
                let mut c = controller(&s);
                let u: Vec<f64> = t.r.iter().zip(&t.y_q).map(|(&r, &y)| c.step(r, y).unwrap()).collect();
                assert_eq!(u, t.u, "{schedule:?}");
                assert_eq!(c.resets(), m.resets_total);
                assert!(c.resets() > 0);
            }
        }
    }

    #[test]
    fn state_round_trips_mid_run() {
        let s = mass(Schedule::constant(Law::Adaptive { kappa: 0.5, window: 50, delta_min: 2e-6 }).unwrap(), 2, None);
        let t = simulate(&s, true, &AtomicBool::new(false)).unwrap().1.unwrap();
        let (mut a, mut b) = (controller(&s), controller(&s));
        let mut u = vec![0.0; 1500];
        a.steps(&t.r[..1500], &t.y_q[..1500], &mut u, &AtomicBool::new(false)).unwrap();
        b.set_state(&a.state()).unwrap();
        for k in 1500..3000 {
            assert_eq!(b.step(t.r[k], t.y_q[k]).unwrap(), t.u[k]);
        }
        assert!(b.set_state(&a.state()[..10]).is_err());
        b.reset_state();
        assert_eq!((b.k(), b.resets()), (0, 0));
        assert_eq!(b.step(t.r[0], t.y_q[0]).unwrap(), t.u[0]);
    }

    #[test]
    fn set_law_is_a_schedule_switch() {
        let switched = mass(
            Schedule::new(vec![(0, Trigger::from(Law::ZeroCrossing)), (700, observed(Law::ZeroCrossing, 0))]).unwrap(),
            0,
            None,
        );
        let t = simulate(&switched, true, &AtomicBool::new(false)).unwrap().1.unwrap();
        let mut c = controller(&switched);
        c.set_law(Law::ZeroCrossing.into(), None, None, &Signal::Zero).unwrap();
        let mut u: Vec<f64> = (0..700).map(|k| c.step(t.r[k], t.y_q[k]).unwrap()).collect();
        c.set_law(observed(Law::ZeroCrossing, 0), None, switched.observer.as_deref(), &Signal::Zero).unwrap();
        u.extend((700..3000).map(|k| c.step(t.r[k], t.y_q[k]).unwrap()));
        assert_eq!(u, t.u);
        let err = c.set_law(Trigger { source: Source::Shaped, ..Law::ZeroCrossing.into() }, None, None, &Signal::Zero);
        assert!(err.unwrap_err().to_string().contains("shaping filter"));
        assert!(c.set_law(Law::VaryingBand.into(), None, None, &Signal::Zero).is_err());
    }

    #[test]
    fn set_law_to_an_adaptive_band_starts_its_history_as_the_schedule_keeps_it() {
        let adaptive = Law::Adaptive { kappa: 0.5, window: 50, delta_min: 2e-6 };
        for (first, k) in [(Law::Band(20e-6), 1500), (Law::ZeroCrossing, 1234), (Law::Band(20e-6), 0)] {
            let sched = if k == 0 {
                Schedule::constant(adaptive).unwrap()
            } else {
                Schedule::new(vec![(0, Trigger::from(first)), (k, adaptive.into())]).unwrap()
            };
            let switched = mass(sched, 0, None);
            let t = simulate(&switched, true, &AtomicBool::new(false)).unwrap().1.unwrap();
            // The schedule's own controller keeps the history from sample 0; the other starts it at the switch.
            let mut reference = controller(&switched);
            let mut c = controller(&mass(Schedule::constant(first).unwrap(), 0, None));
            let mut u: Vec<f64> = (0..k).map(|i| c.step(t.r[i], t.y_q[i]).unwrap()).collect();
            for i in 0..k {
                reference.step(t.r[i], t.y_q[i]).unwrap();
            }
            c.set_law(adaptive.into(), None, None, &Signal::Zero).unwrap();
            assert_eq!(c.state(), reference.state(), "{first:?} then adaptive at {k}: the same history");
            u.extend((k..3000).map(|i| c.step(t.r[i], t.y_q[i]).unwrap()));
            assert_eq!(u, t.u, "{first:?} then adaptive at {k}");
            let words = c.state();
            c.set_law(Law::ZeroCrossing.into(), None, None, &Signal::Zero).unwrap();
            let mut d = controller(&mass(Schedule::constant(Law::ZeroCrossing).unwrap(), 0, None));
            d.set_state(&words).unwrap();
            assert_eq!(d.state(), words, "the history travels with the state");
        }
    }

    #[test]
    fn a_varying_band_ends_with_its_half_widths() {
        let mut s = mass(Schedule::constant(Law::VaryingBand).unwrap(), 0, None);
        s.band_signal = Signal::Samples(Arc::from(vec![1e-5; 5]));
        let mut c = controller(&s);
        let mut u = [0.0; 6];
        assert!(c.steps(&[1e-3; 6], &[0.0; 6], &mut u, &AtomicBool::new(false)).is_err());
        assert_eq!(c.k(), 0, "refused before any step");
        for _ in 0..5 {
            c.step(1e-3, 0.0).unwrap();
        }
        assert!(c.step(1e-3, 0.0).unwrap_err().to_string().contains("past them"));
        assert!(c.step(f64::NAN, 0.0).is_err());
    }
}
