//! Anti-windup: what the controller's integrating states do while the actuator is at its limit.
//!
//! The controller compares its own output `u_k` with the actuator's limit `[lo, hi]` (the clip commutes with the
//! delay line, so this is the excess the plant will see `delay` samples later). At sample k, after the flow or
//! jump update `x_k` of [`crate::stepper::ControllerLanes`] and the output `u_k = C x_k + D e_k`, for each named
//! state i (contribution `C_i x_i` to u):
//! - clamp (conditional integration; Åström & Hägglund, *Advanced PID Control*, 2006, §3.5): where `u_k > hi` and
//!   `C_i (x_k,i - x_k-1,i) > 0`, or `u_k < lo` and `C_i (x_k,i - x_k-1,i) < 0` (the update drives u further into
//!   the limit), the state keeps its previous value `x_k,i = x_k-1,i` and `u_k` loses that contribution
//!   (`u_k -= C_i (x_k,i - x_k-1,i)`, the corrections summed over the states in index order); the decisions are
//!   taken on the `u_k` before any correction;
//! - back-calculation (Åström & Hägglund §3.5): the state's contribution to u receives `gain (sat(u) - u)`,
//!   explicit in the previous sample's excess (no algebraic loop): `x_k,i += (ts gain / C_i) w_k-1` and
//!   `u_k += C_i (ts gain / C_i) w_k-1`, with `w_k = clip(u_k, lo, hi) - u_k` of the final `u_k` (`w` = 0 before
//!   the first sample). `gain = 1 / T_t` (1/s), the tracking time `T_t`.
//!
//! The states are named by the caller (Python: the integrating states by default); they must contribute to u
//! (`C_i != 0`) and not reset. Without a limit, or without an anti-windup, nothing changes: the same operations on
//! the same numbers as the plain controller.

use crate::error::{Error, Result};
use crate::simd::{Lanes, Mask};
use nalgebra::DVector;

/// The anti-windup law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AntiWindupLaw {
    /// Conditional integration: a state whose update drives a saturated u further into the limit keeps its value.
    Clamp,
    /// `d(C_i x_i)/dt += gain (sat(u) - u)`, gain = 1 / T_t (1/s), explicit in the previous sample's excess.
    BackCalculation {
        /// 1 / T_t in 1/s, in `(0, 1 / ts]`.
        gain: f64,
    },
}

/// An anti-windup law on named states of one discretized controller.
#[derive(Debug, Clone, PartialEq)]
pub struct AntiWindup {
    /// The law.
    pub law: AntiWindupLaw,
    /// The states it acts on (increasing indices).
    pub states: Vec<usize>,
    /// `C_i` of each state.
    pub c: Vec<f64>,
    /// `ts gain / C_i` of each state (back-calculation; 0 for the clamp).
    pub k_back: Vec<f64>,
}

impl AntiWindup {
    /// `law` on `states` of the controller with output row `c`, non-resetting states `!resetting[i]` and period
    /// `ts`: each state in range, listed once, not resetting, with `C_i != 0`; a gain in `(0, 1 / ts]`.
    pub fn new(law: AntiWindupLaw, states: &[usize], c: &DVector<f64>, resetting: &[bool], ts: f64) -> Result<Self> {
        let n = c.len();
        if states.is_empty() {
            return Err(Error::invalid("anti_windup states", "[]", "needs at least one controller state"));
        }
        let mut sorted = states.to_vec();
        sorted.sort_unstable();
        sorted.dedup();
        if sorted.len() != states.len() {
            return Err(Error::invalid("anti_windup states", format!("{states:?}"), "each state at most once"));
        }
        for &i in &sorted {
            if i >= n {
                return Err(Error::invalid("anti_windup states", i, format!("must be in 0..{n} (controller states)")));
            }
            if resetting.get(i).copied().unwrap_or(false) {
                return Err(Error::invalid(
                    "anti_windup states",
                    i,
                    "a resetting state (A_rho != 1): its reset already limits its windup",
                ));
            }
            if !(c[i] != 0.0 && c[i].is_finite()) {
                return Err(Error::invalid(
                    "anti_windup states",
                    i,
                    format!("C[{i}] = {}: anti-windup acts on states that contribute to u (C_i != 0)", c[i]),
                ));
            }
        }
        let k_back = match law {
            AntiWindupLaw::Clamp => vec![0.0; sorted.len()],
            AntiWindupLaw::BackCalculation { gain } => {
                if !(gain > 0.0 && gain * ts <= 1.0) {
                    return Err(Error::invalid(
                        "anti_windup gain",
                        gain,
                        format!("must be in (0, fs = {}] 1/s (a tracking time of at least one sample)", 1.0 / ts),
                    ));
                }
                sorted.iter().map(|&i| ts * gain / c[i]).collect()
            }
        };
        Ok(AntiWindup { law, c: sorted.iter().map(|&i| c[i]).collect(), states: sorted, k_back })
    }
}

/// The anti-windup of `L` runs, zero-padded to `NC` states: per lane and state whether it clamps or
/// back-calculates, the lanes' limits and the previous sample's excess.
#[derive(Debug, Clone)]
pub struct AntiWindupLanes<const NC: usize, const L: usize, F: Lanes<L>> {
    /// Some lane has an anti-windup and a limit.
    pub(crate) on: bool,
    used: [bool; NC],
    clamp: [F::Mask; NC],
    back: [F::Mask; NC],
    back_lanes: F::Mask,
    c: [F; NC],
    k_back: [F; NC],
    lo: F,
    hi: F,
    /// `clip(u_k-1) - u_k-1` of the back-calculating lanes (zero elsewhere).
    pub(crate) excess: F,
}

impl<const NC: usize, const L: usize, F: Lanes<L>> AntiWindupLanes<NC, L, F> {
    /// The lanes' anti-windups (each acts only with its lane's `limits`).
    pub fn new(aw: [Option<&AntiWindup>; L], limits: [Option<(f64, f64)>; L]) -> Self {
        let active: [Option<&AntiWindup>; L] = std::array::from_fn(|l| aw[l].filter(|_| limits[l].is_some()));
        // Lane l's law and the position of state i among its states.
        let entry = |l: usize, i: usize| active[l].and_then(|a| a.states.iter().position(|&s| s == i).map(|j| (a, j)));
        let is = |l: usize, i: usize, clamp: bool| {
            entry(l, i).is_some_and(|(a, _)| (a.law == AntiWindupLaw::Clamp) == clamp)
        };
        let value = |f: &dyn Fn(&AntiWindup, usize) -> f64, i: usize| {
            F::from_array(std::array::from_fn(|l| entry(l, i).map_or(0.0, |(a, j)| f(a, j))))
        };
        let bound = |f: fn((f64, f64)) -> f64, none: f64| F::from_array(limits.map(|b| b.map_or(none, f)));
        AntiWindupLanes {
            on: active.iter().any(Option::is_some),
            used: std::array::from_fn(|i| (0..L).any(|l| entry(l, i).is_some())),
            clamp: std::array::from_fn(|i| F::Mask::from_fn(|l| is(l, i, true))),
            back: std::array::from_fn(|i| F::Mask::from_fn(|l| is(l, i, false))),
            back_lanes: F::Mask::from_fn(|l| {
                active[l].is_some_and(|a| matches!(a.law, AntiWindupLaw::BackCalculation { .. }))
            }),
            c: std::array::from_fn(|i| value(&|a, j| a.c[j], i)),
            k_back: std::array::from_fn(|i| value(&|a, j| a.k_back[j], i)),
            lo: bound(|b| b.0, f64::NEG_INFINITY),
            hi: bound(|b| b.1, f64::INFINITY),
            excess: F::splat(0.0),
        }
    }

    /// Whether some lane has an anti-windup and a limit.
    pub fn is_on(&self) -> bool {
        self.on
    }

    /// The law at sample k on the updated states `x` (from `x_prev`) and the output `u`; returns the final `u_k`
    /// (see the module documentation). Call only where [`Self::on`].
    #[inline(always)]
    pub fn apply(&mut self, x: &mut [F; NC], x_prev: &[F; NC], u: F) -> F {
        let zero = F::splat(0.0);
        let (above, below) = (self.hi.lt(u), u.lt(self.lo));
        let mut clamped = zero;
        if above.or(below).any() {
            for i in 0..NC {
                if self.used[i] {
                    let du = self.c[i] * (x[i] - x_prev[i]);
                    let into = above.and(zero.lt(du)).or(below.and(du.lt(zero)));
                    let freeze = self.clamp[i].and(into);
                    x[i] = F::select(freeze, x_prev[i], x[i]);
                    clamped = clamped + F::select(freeze, du, zero);
                }
            }
        }
        // `u - 0` is `u` bit for bit: lanes without a freeze keep their output.
        let mut u = u - clamped;
        if self.back_lanes.any() {
            let mut fed = zero;
            for i in 0..NC {
                if self.used[i] {
                    let inc = self.k_back[i] * self.excess;
                    x[i] = F::select(self.back[i], x[i] + inc, x[i]);
                    fed = fed + F::select(self.back[i], self.c[i] * inc, zero);
                }
            }
            u = F::select(self.back_lanes, u + fed, u);
            let sat = F::select(u.lt(self.lo), self.lo, F::select(self.hi.lt(u), self.hi, u));
            self.excess = F::select(self.back_lanes, sat - u, zero);
        }
        u
    }
}
