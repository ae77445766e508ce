//! The decision signals of the shaped and the observer-based reset triggers.
//!
//! - Shaped: `e_s = C_s e_q` with the filter `C_s` on the trapezoidal rule at the loop's rate, as the controller
//!   (`x_k = Φ x_{k-1} + Γ (e_q,k-1 + e_q,k)`, `e_s,k = C x_k + D e_q,k`, i.e. Tustin); the controller itself
//!   still integrates `e_q`.
//! - Observer: `y_hat_k = C x_hat_k` and `x_hat_k+1 = A_d x_hat_k + B_d v_k + L (y_q,k - C x_hat_k)`, a discrete
//!   observer of the plant driven by the input the plant receives (`v_k`, after delay and saturation) and the
//!   measurement; the law decides on `r_k - y_hat_k`.

use crate::controller::DiscreteResetController;
use crate::error::{Error, Result};
use crate::lti::{ContinuousSs, DiscreteSs};
use crate::simd::{V, affine, dot};

/// Largest order of a shaping filter.
pub const MAX_FILTER_ORDER: usize = 4;
/// Largest order of an observer's model.
pub const MAX_OBSERVER_ORDER: usize = 8;

/// A shaping filter discretized at the loop's rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Shaping {
    flow: DiscreteResetController,
}

impl Shaping {
    /// `filter` (order <= [`MAX_FILTER_ORDER`]) on the trapezoidal rule with period `ts`.
    pub fn new(filter: &ContinuousSs, ts: f64) -> Result<Self> {
        let n = filter.order();
        if n > MAX_FILTER_ORDER {
            return Err(Error::invalid("filter order", n, format!("must be at most {MAX_FILTER_ORDER}")));
        }
        Ok(Shaping { flow: DiscreteResetController::new(filter, &vec![1.0; n], ts)? })
    }

    /// The discretized filter: `x_k = Φ x_{k-1} + Γ (e_{k-1} + e_k)`, `e_s,k = C x_k + D e_k`.
    pub fn discrete(&self) -> &DiscreteResetController {
        &self.flow
    }
}

/// A discrete observer `(A_d, B_d, C, L)` of the plant.
#[derive(Debug, Clone, PartialEq)]
pub struct Observer {
    model: DiscreteSs,
    gain: Vec<f64>,
}

impl Observer {
    /// The observer of `model` (discretized at the loop's rate, order <= [`MAX_OBSERVER_ORDER`]) with gain `L`.
    pub fn new(model: DiscreteSs, gain: Vec<f64>) -> Result<Self> {
        let n = model.order();
        if !(1..=MAX_OBSERVER_ORDER).contains(&n) {
            return Err(Error::invalid("observer model order", n, format!("must be in 1..={MAX_OBSERVER_ORDER}")));
        }
        if gain.len() != n {
            return Err(Error::invalid("observer gain", format!("{} entries", gain.len()), format!("needs {n}")));
        }
        if let Some(g) = gain.iter().find(|g| !g.is_finite()) {
            return Err(Error::invalid("observer gain", g, "entries must be finite"));
        }
        Ok(Observer { model, gain })
    }

    /// Sample period of the model.
    pub fn ts(&self) -> f64 {
        self.model.ts()
    }

    /// The discrete model `(A_d, B_d, C)`.
    pub fn model(&self) -> &DiscreteSs {
        &self.model
    }

    /// The gain `L`.
    pub fn gain(&self) -> &[f64] {
        &self.gain
    }
}

/// The shaping filters of `L` lanes (zero where a lane has none) and their states.
#[derive(Debug, Clone)]
pub struct ShapingLanes<const L: usize> {
    phi: [[V<L>; MAX_FILTER_ORDER]; MAX_FILTER_ORDER],
    gamma: [V<L>; MAX_FILTER_ORDER],
    c: [V<L>; MAX_FILTER_ORDER],
    d: V<L>,
    pub(crate) x: [V<L>; MAX_FILTER_ORDER],
}

impl<const L: usize> ShapingLanes<L> {
    /// Lanes of `filters`, at rest.
    pub fn new(filters: [Option<&Shaping>; L]) -> Self {
        let z = V::splat(0.0);
        let mut p =
            ShapingLanes { phi: [[z; MAX_FILTER_ORDER]; MAX_FILTER_ORDER], gamma: [z; 4], c: [z; 4], d: z, x: [z; 4] };
        for (l, f) in filters.iter().enumerate() {
            let Some(f) = f else { continue };
            let c = &f.flow;
            for i in 0..c.order() {
                for j in 0..c.order() {
                    p.phi[i][j].0[l] = c.phi[(i, j)];
                }
                p.gamma[i].0[l] = c.gamma[i];
                p.c[i].0[l] = c.c[i];
            }
            p.d.0[l] = c.d;
        }
        p
    }

    /// Sets states below `tiny` to zero (the kernel's subnormal guard).
    #[inline(always)]
    pub fn flush(&mut self, tiny: f64) {
        for x in &mut self.x {
            *x = x.flush(tiny);
        }
    }

    /// `e_s,k` from `(e_q,k-1, e_q,k)`; advances the state.
    #[inline(always)]
    pub fn step(&mut self, e_prev: V<L>, e: V<L>) -> V<L> {
        self.x = affine(&self.phi, &self.x, &self.gamma, e_prev + e);
        dot(&self.c, &self.x) + self.d * e
    }
}

/// The observers of `L` lanes (zero where a lane has none) and their estimates.
#[derive(Debug, Clone)]
pub struct ObserverLanes<const L: usize> {
    a: [[V<L>; MAX_OBSERVER_ORDER]; MAX_OBSERVER_ORDER],
    b: [V<L>; MAX_OBSERVER_ORDER],
    c: [V<L>; MAX_OBSERVER_ORDER],
    l: [V<L>; MAX_OBSERVER_ORDER],
    pub(crate) x: [V<L>; MAX_OBSERVER_ORDER],
}

impl<const L: usize> ObserverLanes<L> {
    /// Lanes of `observers`, with zero initial estimates.
    pub fn new(observers: [Option<&Observer>; L]) -> Self {
        const N: usize = MAX_OBSERVER_ORDER;
        let z = V::splat(0.0);
        let mut p = ObserverLanes { a: [[z; N]; N], b: [z; N], c: [z; N], l: [z; N], x: [z; N] };
        for (lane, o) in observers.iter().enumerate() {
            let Some(o) = o else { continue };
            let m = &o.model;
            for i in 0..m.order() {
                for j in 0..m.order() {
                    p.a[i][j].0[lane] = m.a[(i, j)];
                }
                p.b[i].0[lane] = m.b[i];
                p.c[i].0[lane] = m.c[i];
                p.l[i].0[lane] = o.gain[i];
            }
        }
        p
    }

    /// Sets states below `tiny` to zero (the kernel's subnormal guard).
    #[inline(always)]
    pub fn flush(&mut self, tiny: f64) {
        for x in &mut self.x {
            *x = x.flush(tiny);
        }
    }

    /// The estimate `y_hat_k = C x_hat_k`.
    #[inline(always)]
    pub fn estimate(&self) -> V<L> {
        dot(&self.c, &self.x)
    }

    /// `x_hat_k+1 = A x_hat_k + B v_k + L (y_q,k - y_hat_k)`.
    #[inline(always)]
    pub fn update(&mut self, v: V<L>, y_q: V<L>, y_hat: V<L>) {
        let innovation = y_q - y_hat;
        let mut next = affine(&self.a, &self.x, &self.b, v);
        for i in 0..MAX_OBSERVER_ORDER {
            next[i] = next[i] + self.l[i] * innovation;
        }
        self.x = next;
    }
}
