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
use crate::simd::{Lanes, Matrix, V, affine, dot, from_lanes};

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
pub struct ShapingLanes<const L: usize, F: Lanes<L> = V<L>> {
    phi: Matrix<MAX_FILTER_ORDER, L, F>,
    gamma: [F; MAX_FILTER_ORDER],
    c: [F; MAX_FILTER_ORDER],
    d: F,
    pub(crate) x: [F; MAX_FILTER_ORDER],
}

impl<const L: usize, F: Lanes<L>> ShapingLanes<L, F> {
    /// Lanes of `filters`, at rest.
    pub fn new(filters: [Option<&Shaping>; L]) -> Self {
        let n = |l: usize| filters[l].map_or(0, |f| f.flow.order());
        let at = |l: usize, i: usize, f: &dyn Fn(&DiscreteResetController) -> f64| {
            filters[l].filter(|_| i < n(l)).map_or(0.0, |s| f(&s.flow))
        };
        ShapingLanes {
            phi: Matrix::from_rows(std::array::from_fn(|i| {
                std::array::from_fn(|j| from_lanes(|l| if j < n(l) { at(l, i, &|c| c.phi[(i, j)]) } else { 0.0 }))
            })),
            gamma: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|c| c.gamma[i]))),
            c: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|c| c.c[i]))),
            d: from_lanes(|l| filters[l].map_or(0.0, |f| f.flow.d)),
            x: [F::splat(0.0); MAX_FILTER_ORDER],
        }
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
    pub fn step(&mut self, e_prev: F, e: F) -> F {
        self.x = affine(&self.phi, &self.x, &self.gamma, e_prev + e);
        dot(&self.c, &self.x) + self.d * e
    }
}

/// The observers of `L` lanes (zero where a lane has none) and their estimates.
#[derive(Debug, Clone)]
pub struct ObserverLanes<const L: usize, F: Lanes<L> = V<L>> {
    a: Matrix<MAX_OBSERVER_ORDER, L, F>,
    b: [F; MAX_OBSERVER_ORDER],
    c: [F; MAX_OBSERVER_ORDER],
    l: [F; MAX_OBSERVER_ORDER],
    pub(crate) x: [F; MAX_OBSERVER_ORDER],
}

impl<const L: usize, F: Lanes<L>> ObserverLanes<L, F> {
    /// Lanes of `observers`, with zero initial estimates.
    pub fn new(observers: [Option<&Observer>; L]) -> Self {
        let at = |lane: usize, i: usize, f: &dyn Fn(&Observer) -> f64| {
            observers[lane].filter(|o| i < o.model.order()).map_or(0.0, f)
        };
        ObserverLanes {
            a: Matrix::from_rows(std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    from_lanes(|l| at(l, i, &|o| if j < o.model.order() { o.model.a[(i, j)] } else { 0.0 }))
                })
            })),
            b: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|o| o.model.b[i]))),
            c: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|o| o.model.c[i]))),
            l: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|o| o.gain[i]))),
            x: [F::splat(0.0); MAX_OBSERVER_ORDER],
        }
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
    pub fn estimate(&self) -> F {
        dot(&self.c, &self.x)
    }

    /// `x_hat_k+1 = A x_hat_k + B v_k + L (y_q,k - y_hat_k)`.
    #[inline(always)]
    pub fn update(&mut self, v: F, y_q: F, y_hat: F) {
        let innovation = y_q - y_hat;
        let mut next = affine(&self.a, &self.x, &self.b, v);
        for i in 0..MAX_OBSERVER_ORDER {
            next[i] = next[i] + self.l[i] * innovation;
        }
        self.x = next;
    }
}
