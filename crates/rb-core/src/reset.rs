//! Reset laws decided at each sample from the previous and the current value `(s_{k-1}, s_k)` of the decision
//! signal `s` — the measured error `e_q` by default, or its shaped or observer-based version ([`Source`]).
//!
//! - zero crossing: `s_{k-1} s_k < 0` or `s_k == 0`;
//! - reset band `B_delta` (reset on *entering* the band): `s_{k-1} < -delta <= s_k` or `s_{k-1} > delta >= s_k`;
//! - none: the base linear system.
//!
//! All three are one lane-wise formula with parameters `(delta, zc)`: none is `delta = inf`, zero crossing is
//! `delta = 0` plus the `s_k == 0` term. The mitigation laws of the second round extend it ([`TriggerLanes`]):
//!
//! - hysteresis band: fires on entering `|s| <= delta_on` while armed, then disarms; re-arms when
//!   `|s| > delta_off` (so `delta_off = delta_on` is the band);
//! - adaptive band: `delta_k = max(delta_min, kappa max_{k-W <= j < k} h_j)` with `h_j = |s_j|` where `s_j` was
//!   outside the band in force at `j` and 0 inside it (`W` samples of history);
//! - varying band: `delta_k` read from a sampled signal;
//! - time regularization (minimum dwell): a fired reset is carried out only if the last carried-out reset is
//!   `m` or more samples back; a blocked one is dropped.

use crate::error::{Error, Result};
use crate::simd::{Lanes, Mask, V};
use std::collections::VecDeque;

/// A reset law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// Never reset: the base linear system (A_rho ignored).
    NoReset,
    /// Reset when the decision signal crosses or touches zero.
    ZeroCrossing,
    /// Reset when the decision signal enters the band `|s| <= delta` (delta >= 0).
    Band(f64),
    /// A band that must be re-armed: fires on entering `|s| <= on` while armed, re-arms when `|s| > off`.
    Hysteresis {
        /// Inner (firing) half-width.
        on: f64,
        /// Outer (re-arming) half-width, `off >= on`.
        off: f64,
    },
    /// A band adapted in real time to the recent peak of the decision signal outside the band.
    Adaptive {
        /// Gain on the recent peak (> 0).
        kappa: f64,
        /// History length in samples (>= 1).
        window: usize,
        /// Smallest half-width (>= 0).
        delta_min: f64,
    },
    /// A band whose half-width at sample k is the scenario's band signal at k.
    VaryingBand,
}

fn non_negative(name: &str, v: f64) -> Result<f64> {
    if v.is_finite() && v >= 0.0 { Ok(v) } else { Err(Error::invalid(name, v, "must be a finite number >= 0")) }
}

impl Law {
    /// Checks the law's parameters.
    pub fn validate(self) -> Result<Self> {
        match self {
            Law::Band(d) if !(d.is_finite() && d >= 0.0) => {
                Err(Error::invalid("delta", d, "the reset band half-width must be a finite number >= 0"))
            }
            Law::Hysteresis { on, off } => {
                non_negative("delta_on", on)?;
                non_negative("delta_off", off)?;
                if off < on {
                    return Err(Error::invalid("delta_off", off, format!("must be >= delta_on = {on}")));
                }
                Ok(self)
            }
            Law::Adaptive { kappa, window, delta_min } => {
                crate::error::positive("kappa", kappa)?;
                non_negative("delta_min", delta_min)?;
                if window == 0 {
                    return Err(Error::invalid("window", 0, "must cover at least one sample"));
                }
                Ok(self)
            }
            law => Ok(law),
        }
    }

    /// `(delta, zero-crossing term)` of the unified formula (the static part for the extended laws).
    pub fn params(self) -> (f64, bool) {
        match self {
            Law::NoReset => (f64::INFINITY, false),
            Law::ZeroCrossing => (0.0, true),
            Law::Band(d) | Law::Hysteresis { on: d, .. } => (d, false),
            Law::Adaptive { delta_min, .. } => (delta_min, false),
            Law::VaryingBand => (0.0, false),
        }
    }

    /// Whether the law fires at a sample with previous value `e_prev` and current value `e` (reference form of
    /// the memoryless laws; the hysteresis and adaptive laws also need their state, see [`TriggerLanes`]).
    pub fn fires(self, e_prev: f64, e: f64) -> bool {
        match self {
            Law::NoReset => false,
            Law::ZeroCrossing => e_prev * e < 0.0 || e == 0.0,
            _ => {
                let d = self.params().0;
                (e_prev < -d && -d <= e) || (e_prev > d && d >= e)
            }
        }
    }

    /// One of the first round's laws (no state, no band signal).
    pub fn is_basic(self) -> bool {
        matches!(self, Law::NoReset | Law::ZeroCrossing | Law::Band(_))
    }
}

/// What the law decides on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Source {
    /// The measured error `e_q = r - y_q`.
    #[default]
    Error,
    /// The shaped error `e_s = C_s e_q` of the scenario's shaping filter.
    Shaped,
    /// `r - y_hat`, the error of the scenario's observer estimate.
    Observer,
}

/// A law with its decision signal and minimum dwell: what a schedule segment holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trigger {
    /// The law.
    pub law: Law,
    /// Minimum dwell in samples between carried-out resets (0: none).
    pub dwell: usize,
    /// The decision signal.
    pub source: Source,
}

impl From<Law> for Trigger {
    fn from(law: Law) -> Self {
        Trigger { law, dwell: 0, source: Source::Error }
    }
}

impl Trigger {
    /// Checks the law.
    pub fn validate(self) -> Result<Self> {
        self.law.validate()?;
        Ok(self)
    }

    /// Decided by the first round's formula alone ([`LawLanes`]).
    pub fn is_basic(self) -> bool {
        self.law.is_basic() && self.dwell == 0 && self.source == Source::Error
    }
}

/// The laws of `L` lanes in the unified form.
#[derive(Debug, Clone, Copy)]
pub struct LawLanes<const L: usize, F: Lanes<L> = V<L>> {
    delta: F,
    neg_delta: F,
    zc: F::Mask,
    /// Whether any lane has the zero-crossing term (else its comparison is skipped: it could only add false).
    any_zc: bool,
}

impl<const L: usize, F: Lanes<L>> LawLanes<L, F> {
    /// Lanes of `laws`.
    pub fn new(laws: [Law; L]) -> Self {
        let delta = F::from_array(laws.map(|l| l.params().0));
        let zc = F::Mask::from_fn(|l| laws[l].params().1);
        LawLanes { delta, neg_delta: F::splat(0.0) - delta, zc, any_zc: zc.any() }
    }

    /// Lane-wise: does the law fire for `(e_prev, e)`?
    #[inline(always)]
    pub fn fires(&self, e_prev: F, e: F) -> F::Mask {
        let entered = band(e_prev, e, self.delta, self.neg_delta);
        if self.any_zc { entered.or(self.zc.and(e.eq(F::splat(0.0)))) } else { entered }
    }
}

/// `e_prev < -delta <= e` or `e_prev > delta >= e`, lane-wise.
#[inline(always)]
fn band<const L: usize, F: Lanes<L>>(e_prev: F, e: F, delta: F, neg_delta: F) -> F::Mask {
    let from_below = e_prev.lt(neg_delta).and(neg_delta.le(e));
    let from_above = delta.lt(e_prev).and(e.le(delta));
    from_below.or(from_above)
}

/// `h` of the adaptive band's history: `|s|` where `s` lies outside the band `delta`, 0 inside.
#[inline(always)]
pub fn outside_band<const L: usize, F: Lanes<L>>(s: F, delta: F) -> F {
    let outside = s.abs();
    F::select(delta.lt(outside), outside, F::splat(0.0))
}

/// The extended laws of `L` lanes for one chunk (the triggers in force), with the per-run state carried across
/// chunks in [`TriggerState`].
#[derive(Debug, Clone)]
#[allow(clippy::struct_excessive_bools)] // the `any_*` flags: each skips one step of `fires`, tested per sample
pub struct TriggerLanes<const L: usize, F: Lanes<L> = V<L>> {
    base: LawLanes<L, F>,
    hysteresis: F::Mask,
    off: F,
    adaptive: F::Mask,
    kappa: F,
    varying: F::Mask,
    dwell: F,
    shaped: F::Mask,
    observed: F::Mask,
    window: [usize; L],
    /// Whether any lane has a hysteresis law or a dwell (else their steps are skipped: they could only keep every
    /// lane armed and every reset carried out).
    any_hysteresis: bool,
    any_dwell: bool,
    /// The decision signal of every lane where all lanes decide on the same one (then picked without a select).
    source: Option<Source>,
    /// Whether any lane has the varying band (else the law's own half-width is taken without a select).
    any_varying: bool,
}

/// The state of the extended laws of `L` runs.
#[derive(Debug, Clone)]
pub struct TriggerState<const L: usize, F: Lanes<L> = V<L>> {
    pub(crate) armed: F::Mask,
    pub(crate) last_reset: F,
    /// Whether `last_reset` is kept (a run whose schedules have no dwell never reads it, [`TriggerState::fix`]).
    track_resets: bool,
    /// Per lane: the `(sample, h)` candidates for the running maximum of the adaptive band, decreasing in h.
    pub(crate) history: Option<[VecDeque<(usize, f64)>; L]>,
    /// The same maximum for runs whose one law uses one window ([`TriggerState::slide`]); replaces `history`.
    sliding: Option<SlidingPeak<L, F>>,
}

/// Longest window [`SlidingPeak`] takes (its memory: two of them per lane).
const SLIDING_WINDOW_MAX: usize = 4096;

/// `max_{k-W <= j < k} h_j` (0 before any sample) for all lanes at once, by blocks of `W` samples (van Herk,
/// Gil and Werman): the window is the tail of the previous block, whose suffix maxima are taken once per block, and
/// the head of the current one, whose running maximum is kept. Constant work per sample; the same values as the
/// history's front (a maximum of the same numbers, `h >= 0`, never NaN).
#[derive(Debug, Clone)]
struct SlidingPeak<const L: usize, F: Lanes<L>> {
    window: usize,
    /// `k mod W`.
    pos: usize,
    /// `h_j` of the current block at `j mod W`.
    block: Vec<F>,
    /// `max(h_j, .., end of block)` of the previous block at `j mod W`.
    suffix: Vec<F>,
    /// `max(h_j)` over the current block so far.
    prefix: F,
}

impl<const L: usize, F: Lanes<L>> SlidingPeak<L, F> {
    fn new(window: usize) -> Self {
        let z = F::splat(0.0);
        SlidingPeak { window, pos: 0, block: vec![z; window], suffix: vec![z; window], prefix: z }
    }

    /// The maximum over the `W` samples before this one.
    #[inline(always)]
    fn peak(&mut self) -> F {
        if self.pos == 0 {
            let mut acc = F::splat(0.0);
            for (s, h) in self.suffix.iter_mut().zip(&self.block).rev() {
                acc = acc.max(*h);
                *s = acc;
            }
            self.prefix = F::splat(0.0);
        }
        self.suffix[self.pos].max(self.prefix)
    }

    /// This sample's `h`.
    #[inline(always)]
    fn push(&mut self, h: F) {
        self.block[self.pos] = h;
        self.prefix = self.prefix.max(h);
        self.pos = if self.pos + 1 == self.window { 0 } else { self.pos + 1 };
    }
}

impl<const L: usize, F: Lanes<L>> TriggerState<L, F> {
    /// Armed, no reset yet; `adaptive`: keep the history the adaptive band needs.
    pub fn new(adaptive: bool) -> Self {
        TriggerState {
            armed: !F::Mask::none(),
            last_reset: F::splat(f64::NEG_INFINITY),
            track_resets: true,
            history: adaptive.then(|| std::array::from_fn(|_| VecDeque::new())),
            sliding: None,
        }
    }

    /// For runs whose `schedules` are fixed (the closed-loop kernel's; a stepped controller may change its law):
    /// the time of the last reset is kept only where a segment has a dwell, and the adaptive band's maximum is
    /// kept in a [`SlidingPeak`] instead of the history where that gives the same numbers: a history is kept,
    /// every lane's schedule is one law for the whole run, and the adaptive ones share one window (of at most
    /// [`SLIDING_WINDOW_MAX`] samples); then a sample's window holds every sample of the last `W` (a switch of
    /// law or window would drop the history's older entries).
    pub(crate) fn fix(&mut self, schedules: [&Schedule; L]) {
        self.track_resets = schedules.iter().any(|s| s.any(|t| t.dwell > 0));
        if self.history.is_none() || schedules.iter().any(|s| s.segments().len() != 1) {
            return;
        }
        let mut windows = schedules.iter().filter_map(|s| match s.law_at(0).law {
            Law::Adaptive { window, .. } => Some(window),
            _ => None,
        });
        let Some(window) = windows.next() else { return };
        if windows.all(|w| w == window) && window <= SLIDING_WINDOW_MAX {
            (self.history, self.sliding) = (None, Some(SlidingPeak::new(window)));
        }
    }
}

impl<const L: usize, F: Lanes<L>> TriggerLanes<L, F> {
    /// Lanes of `triggers`.
    pub fn new(triggers: [Trigger; L]) -> Self {
        let law = |l: usize| triggers[l].law;
        let mask = |f: &dyn Fn(usize) -> bool| F::Mask::from_fn(f);
        let hysteresis = mask(&|l| matches!(law(l), Law::Hysteresis { .. }));
        let varying = mask(&|l| law(l) == Law::VaryingBand);
        let shaped = mask(&|l| triggers[l].source == Source::Shaped);
        let observed = mask(&|l| triggers[l].source == Source::Observer);
        TriggerLanes {
            base: LawLanes::new(triggers.map(|t| t.law)),
            hysteresis,
            off: F::from_array(std::array::from_fn(|l| match law(l) {
                Law::Hysteresis { off, .. } => off,
                _ => f64::INFINITY,
            })),
            adaptive: mask(&|l| matches!(law(l), Law::Adaptive { .. })),
            kappa: F::from_array(std::array::from_fn(|l| match law(l) {
                Law::Adaptive { kappa, .. } => kappa,
                _ => 0.0,
            })),
            varying,
            dwell: F::from_array(triggers.map(|t| t.dwell as f64)),
            shaped,
            observed,
            window: std::array::from_fn(|l| match law(l) {
                Law::Adaptive { window, .. } => window,
                _ => 0,
            }),
            any_hysteresis: hysteresis.any(),
            any_dwell: triggers.iter().any(|t| t.dwell > 0),
            source: triggers.first().map(|t| t.source).filter(|&s| triggers.iter().all(|t| t.source == s)),
            any_varying: varying.any(),
        }
    }

    /// The first round's laws of these triggers (their static part).
    #[inline(always)]
    pub fn basic(&self) -> &LawLanes<L, F> {
        &self.base
    }

    /// The half-width of the lanes that are not adaptive: the varying band's `band_signal`, else the law's own.
    #[inline(always)]
    pub fn band_delta(&self, band_signal: F) -> F {
        if self.any_varying { F::select(self.varying, band_signal, self.base.delta) } else { self.base.delta }
    }

    /// `(s_prev, s)` of each lane from the candidate decision signals.
    #[inline(always)]
    pub fn pick(&self, error: F, shaped: F, observed: F) -> F {
        match self.source {
            Some(Source::Error) => error,
            Some(Source::Shaped) => shaped,
            Some(Source::Observer) => observed,
            None => F::select(self.observed, observed, F::select(self.shaped, shaped, error)),
        }
    }

    /// Lane-wise: does the trigger carry out a reset at sample `k` for `(s_prev, s)`? `band_signal` is the varying
    /// band's half-width at `k`. Updates the state.
    #[inline(always)]
    pub fn fires(&self, k: usize, s_prev: F, s: F, band_signal: F, state: &mut TriggerState<L, F>) -> F::Mask {
        let mut delta = self.band_delta(band_signal);
        if let Some(sliding) = &mut state.sliding {
            delta = F::select(self.adaptive, (self.kappa * sliding.peak()).max(self.base.delta), delta);
            sliding.push(outside_band(s, delta));
        } else if let Some(history) = &mut state.history {
            let mut peak = [0.0; L];
            for l in 0..L {
                let h = &mut history[l];
                // `j <= k` (pushed at an earlier sample), so `k - j` cannot wrap; `j + window` could (a window of
                // usize::MAX from a window of 1e30 s expired the history at once).
                while h.front().is_some_and(|&(j, _)| k - j > self.window[l]) {
                    h.pop_front();
                }
                peak[l] = h.front().map_or(0.0, |&(_, v)| v);
            }
            delta = F::select(self.adaptive, (self.kappa * F::from_array(peak)).max(self.base.delta), delta);
            let h_k = outside_band(s, delta).to_array();
            for l in 0..L {
                let h = &mut history[l];
                while h.back().is_some_and(|&(_, v)| v <= h_k[l]) {
                    h.pop_back();
                }
                h.push_back((k, h_k[l]));
            }
        }
        let neg = F::splat(0.0) - delta;
        let entered = band(s_prev, s, delta, neg);
        let entered = if self.base.any_zc { entered.or(self.base.zc.and(s.eq(F::splat(0.0)))) } else { entered };
        let fired = entered.and(state.armed);
        state.armed = if self.any_hysteresis {
            F::Mask::select(self.hysteresis, state.armed.and(!fired).or(self.off.lt(s.abs())), !F::Mask::none())
        } else {
            !F::Mask::none()
        };
        if !state.track_resets {
            return fired;
        }
        let now = F::splat(k as f64);
        // With no dwell, `0 <= now - last_reset` holds (`last_reset` is -inf or an earlier sample).
        let carried = if self.any_dwell { fired.and(self.dwell.le(now - state.last_reset)) } else { fired };
        state.last_reset = F::select(carried, now, state.last_reset);
        carried
    }
}

/// A piecewise-constant schedule of laws: `(start_step, law)` pairs, the first starting at step 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    segments: Vec<(usize, Trigger)>,
}

impl Schedule {
    /// One law for the whole run.
    pub fn constant(law: impl Into<Trigger>) -> Result<Self> {
        Ok(Schedule { segments: vec![(0, law.into().validate()?)] })
    }

    /// Laws switching at the given steps (strictly increasing, the first at step 0).
    pub fn new<T: Into<Trigger>>(segments: Vec<(usize, T)>) -> Result<Self> {
        let segments: Vec<(usize, Trigger)> = segments.into_iter().map(|(k, t)| (k, t.into())).collect();
        if segments.first().is_none_or(|s| s.0 != 0) {
            return Err(Error::invalid(
                "reset",
                "a schedule not starting at t = 0",
                "the first law must start at t = 0",
            ));
        }
        if segments.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err(Error::invalid("reset", "unsorted switching times", "switching times must strictly increase"));
        }
        for s in &segments {
            s.1.validate()?;
        }
        Ok(Schedule { segments })
    }

    /// The `(start_step, trigger)` pairs.
    pub fn segments(&self) -> &[(usize, Trigger)] {
        &self.segments
    }

    /// The trigger in force at step `k` (a binary search).
    pub fn law_at(&self, k: usize) -> Trigger {
        let i = self.segments.partition_point(|s| s.0 <= k);
        self.segments[i.saturating_sub(1)].1
    }

    /// Every segment decided by the first round's formula alone.
    pub fn is_basic(&self) -> bool {
        self.segments.iter().all(|s| s.1.is_basic())
    }

    /// Whether any segment satisfies `f`.
    pub fn any(&self, f: impl Fn(&Trigger) -> bool) -> bool {
        self.segments.iter().any(|s| f(&s.1))
    }
}

/// The segment in force of each lane of a batch, advanced as the run goes (no scan of the schedule per chunk).
#[derive(Debug, Clone)]
pub struct Cursor<const L: usize> {
    index: [usize; L],
}

impl<const L: usize> Cursor<L> {
    /// At step 0.
    pub fn new() -> Self {
        Cursor { index: [0; L] }
    }

    /// Advances every lane to step `k` (non-decreasing calls) and returns the triggers in force and the first
    /// switching step after `k` of any lane.
    pub fn at(&mut self, schedules: [&Schedule; L], k: usize) -> ([Trigger; L], usize) {
        let mut next = usize::MAX;
        for l in 0..L {
            let segs = &schedules[l].segments;
            while self.index[l] + 1 < segs.len() && segs[self.index[l] + 1].0 <= k {
                self.index[l] += 1;
            }
            if let Some(s) = segs.get(self.index[l] + 1) {
                next = next.min(s.0);
            }
        }
        (std::array::from_fn(|l| schedules[l].segments[self.index[l]].1), next)
    }
}

impl<const L: usize> Default for Cursor<L> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn band_fires_on_entering_only() {
        let b = Law::Band(1.0);
        assert!(b.fires(-1.5, -0.5));
        assert!(b.fires(1.5, 1.0));
        assert!(!b.fires(-0.5, 0.5), "moving inside the band");
        assert!(!b.fires(0.5, 1.5), "leaving the band");
        assert!(b.fires(-1.5, 1.5), "jumping across the band enters it");
    }

    #[test]
    fn zero_crossing_fires_on_sign_change_or_zero() {
        let z = Law::ZeroCrossing;
        assert!(z.fires(1.0, -1.0));
        assert!(z.fires(1.0, 0.0));
        assert!(!z.fires(0.0, 1.0));
        assert!(!z.fires(1.0, 2.0));
    }

    #[test]
    fn each_lane_decides_on_its_own_signal_in_uniform_and_mixed_batches() {
        let (error, shaped, observed) = (V([1.0, 2.0, 3.0, 4.0]), V([10.0, 20.0, 30.0, 40.0]), V([-1.0; 4]));
        let candidate = |source: Source, l: usize| match source {
            Source::Error => error.0[l],
            Source::Shaped => shaped.0[l],
            Source::Observer => observed.0[l],
        };
        let mixed = [Source::Error, Source::Shaped, Source::Observer, Source::Error];
        for sources in [mixed, [Source::Shaped; 4], [Source::Observer; 4], [Source::Error; 4]] {
            let lanes =
                TriggerLanes::<4>::new(sources.map(|source| Trigger { law: Law::ZeroCrossing, dwell: 0, source }));
            let picked = lanes.pick(error, shaped, observed);
            for (l, &source) in sources.iter().enumerate() {
                assert_eq!(picked.0[l], candidate(source, l), "{sources:?}, lane {l}");
            }
        }
    }

    #[test]
    fn schedule_finds_the_law_in_force() {
        let s = Schedule::new(vec![(0, Law::ZeroCrossing), (100, Law::Band(2.0))]).unwrap();
        assert_eq!(s.law_at(99).law, Law::ZeroCrossing);
        assert_eq!(s.law_at(100).law, Law::Band(2.0));
        assert_eq!(s.law_at(1000).law, Law::Band(2.0));
        assert!(Schedule::new(vec![(5, Law::NoReset)]).is_err());
        assert!(Schedule::new(vec![(0, Law::NoReset), (0, Law::NoReset)]).is_err());
        assert!(Schedule::constant(Law::Band(-1.0)).is_err());
        assert!(Schedule::constant(Law::Band(f64::NAN)).is_err());
    }

    proptest! {
        #[test]
        fn sliding_peak_is_the_maximum_of_the_last_window(
            h in proptest::collection::vec(prop_oneof![Just(0.0), 0.0f64..1e-3, Just(f64::INFINITY)], 1..300),
            window in 1usize..40,
        ) {
            let mut sliding = SlidingPeak::<2, V<2>>::new(window);
            for (k, &hk) in h.iter().enumerate() {
                // Brute force over the same samples; lane 1 sees h reversed in sign of zero-ness: 1e-3 - h.
                let want = |f: &dyn Fn(f64) -> f64| h[k.saturating_sub(window)..k].iter().map(|&v| f(v)).fold(0.0, f64::max);
                let other = |v: f64| if v.is_finite() { 1e-3 - v } else { 0.0 };
                let got = sliding.peak();
                prop_assert_eq!(got.0, [want(&|v| v), want(&other)], "sample {}", k);
                sliding.push(V([hk, other(hk)]));
            }
        }

        #[test]
        fn lane_formula_equals_reference(ep in -3.0f64..3.0, e in -3.0f64..3.0, d in 0.0f64..2.0, pick in 0usize..3) {
            let ep = if pick == 0 { 0.0 } else { ep };
            for law in [Law::NoReset, Law::ZeroCrossing, Law::Band(d), Law::Band(0.0)] {
                let lanes = LawLanes::<1>::new([law]);
                prop_assert_eq!(lanes.fires(V([ep]), V([e])).get(0), law.fires(ep, e), "{:?}", law);
                prop_assert_eq!(lanes.fires(V([ep]), V([0.0])).get(0), law.fires(ep, 0.0), "{:?}", law);
            }
        }

        #[test]
        fn band_zero_equals_zero_crossing_off_zero(ep in -1.0f64..1.0, e in -1.0f64..1.0) {
            prop_assume!(e != 0.0 && ep != 0.0);
            prop_assert_eq!(Law::Band(0.0).fires(ep, e), Law::ZeroCrossing.fires(ep, e));
        }
    }
}
