//! The decision signals of the shaped and the observer-based reset triggers.
//!
//! - Shaped: `e_s = C_s e_q` with the filter `C_s` on the trapezoidal rule at the loop's rate, as the controller
//!   (`x_k = Φ x_{k-1} + Γ (e_q,k-1 + e_q,k)`, `e_s,k = C x_k + D e_q,k`, i.e. Tustin); the controller itself
//!   still integrates `e_q`.
//! - Observer: `y_hat_k = C x_hat_k` and `x_hat_k+1 = A_d x_hat_k + B_d v_k + L (y_q,k - C x_hat_k)`, a discrete
//!   observer of the plant driven by the input the plant receives (`v_k`, after delay and saturation) and the
//!   measurement; the law decides on `r_k - y_hat_k`.

use crate::closed_loop::size_class;
use crate::controller::DiscreteResetController;
use crate::error::{Error, Result};
use crate::lti::{ContinuousSs, DiscreteSs};
use crate::simd::{Lanes, Mask, Matrix, V, affine, dot, from_lanes};

/// Largest order of a shaping filter.
pub const MAX_FILTER_ORDER: usize = 4;
/// Largest order of an observer's model: the plant's ([`crate::closed_loop::MAX_PLANT_ORDER`]).
pub const MAX_OBSERVER_ORDER: usize = crate::closed_loop::MAX_PLANT_ORDER;
/// The padding of the observers of up to this many states (those of the kernels before 16-state plants).
const SMALL_OBSERVER_PADDING: usize = 8;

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

/// The shaping filters of `L` lanes (zero where a lane has none) and their states, zero-padded to
/// [`MAX_FILTER_ORDER`] states. As the observers ([`ObserverLanes`]), the products run over the smallest class
/// (1, 2 or 4 states) holding every lane's filter until an input turns non-finite.
#[derive(Debug, Clone)]
pub struct ShapingLanes<const L: usize, F: Lanes<L> = V<L>> {
    phi: Matrix<MAX_FILTER_ORDER, L, F>,
    phi1: Matrix<1, L, F>,
    phi2: Matrix<2, L, F>,
    gamma: [F; MAX_FILTER_ORDER],
    c: [F; MAX_FILTER_ORDER],
    d: F,
    pub(crate) x: [F; MAX_FILTER_ORDER],
    /// 1, 2 or [`MAX_FILTER_ORDER`]: the states the products run over.
    class: usize,
}

/// `x[..N] = Φ x[..N] + Γ s`, then `e_s = C x[..N] + D e`; None (and nothing done) if `s` or a state is not
/// finite in some lane while `N` is below the padding.
#[inline(always)]
fn shape_in<const N: usize, const L: usize, F: Lanes<L>>(
    phi: &Matrix<N, L, F>,
    gamma: &[F; MAX_FILTER_ORDER],
    c: &[F; MAX_FILTER_ORDER],
    d: F,
    x: &mut [F; MAX_FILTER_ORDER],
    s: F,
    e: F,
) -> Option<F> {
    if N < MAX_FILTER_ORDER {
        let mut finite = s.finite();
        for x in lead::<N, MAX_FILTER_ORDER, L, F>(x) {
            finite = finite.and(x.finite());
        }
        if (!finite).any() {
            crate::simd::cold_path();
            return None;
        }
    }
    let next = affine(phi, lead(x), lead(gamma), s);
    x[..N].copy_from_slice(&next);
    Some(dot(lead(c), &next) + d * e)
}

impl<const L: usize, F: Lanes<L>> ShapingLanes<L, F> {
    /// Lanes of `filters`, at rest.
    pub fn new(filters: [Option<&Shaping>; L]) -> Self {
        let n = |l: usize| filters[l].map_or(0, |f| f.flow.order());
        let at = |l: usize, i: usize, f: &dyn Fn(&DiscreteResetController) -> f64| {
            filters[l].filter(|_| i < n(l)).map_or(0.0, |s| f(&s.flow))
        };
        let phi = |i: usize, j: usize| from_lanes(|l| if j < n(l) { at(l, i, &|c| c.phi[(i, j)]) } else { 0.0 });
        let order = (0..L).map(n).max().unwrap_or(0);
        ShapingLanes {
            phi: Matrix::from_fn(phi),
            phi1: Matrix::from_fn(phi),
            phi2: Matrix::from_fn(phi),
            gamma: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|c| c.gamma[i]))),
            c: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|c| c.c[i]))),
            d: from_lanes(|l| filters[l].map_or(0.0, |f| f.flow.d)),
            x: [F::splat(0.0); MAX_FILTER_ORDER],
            class: size_class(order, &[1, 2, MAX_FILTER_ORDER]),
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
        let s = e_prev + e;
        let (gamma, c, d, x) = (&self.gamma, &self.c, self.d, &mut self.x);
        let sized = match self.class {
            1 => shape_in(&self.phi1, gamma, c, d, x, s, e),
            2 => shape_in(&self.phi2, gamma, c, d, x, s, e),
            _ => None,
        };
        if let Some(shaped) = sized {
            return shaped;
        }
        self.class = MAX_FILTER_ORDER;
        shape_in(&self.phi, gamma, c, d, x, s, e).expect("the full products always run")
    }
}

/// The observers of `L` lanes (zero where a lane has none) and their estimates, zero-padded to 8 states
/// (observers of up to 8 states) or [`MAX_OBSERVER_ORDER`] (larger ones).
///
/// The products run over the smallest size class (2, 4, 8 or 16 states) that holds every lane's observer: the
/// terms beyond it are zeros times zeros. That changes no estimate (at most the sign of an exact zero inside the
/// observer, which no law can see: they compare magnitudes) until an input turns non-finite, where the padding's
/// `0 x inf = NaN` is part of the padded products' result: from that sample on the products run over every state
/// of the padding.
#[derive(Debug, Clone)]
pub struct ObserverLanes<const L: usize, F: Lanes<L> = V<L>> {
    a: Matrix<MAX_OBSERVER_ORDER, L, F>,
    a2: Matrix<2, L, F>,
    a4: Matrix<4, L, F>,
    a8: Matrix<8, L, F>,
    b: [F; MAX_OBSERVER_ORDER],
    c: [F; MAX_OBSERVER_ORDER],
    l: [F; MAX_OBSERVER_ORDER],
    pub(crate) x: [F; MAX_OBSERVER_ORDER],
    /// 2, 4, 8 or [`MAX_OBSERVER_ORDER`]: the states the products run over.
    class: usize,
    /// 8 or [`MAX_OBSERVER_ORDER`]: the states of the padding (the class once an input is not finite).
    padding: usize,
}

/// The leading `N` entries of `y`.
#[inline(always)]
fn lead<const N: usize, const M: usize, const L: usize, F: Lanes<L>>(y: &[F; M]) -> &[F; N] {
    y.first_chunk::<N>().expect("a size class within the padding")
}

/// `x[..N] = A x[..N] + B v + L innovation` for the leading `N` states; false (and nothing done) if `v` or the
/// innovation is not finite in some lane while `N` is below the `padding`. The innovation `y_q - C x` of this `x`
/// ([`ObserverLanes::estimate`]) is not finite where a leading state is not (a term `c_i x_i` is then inf or NaN).
#[inline(always)]
fn observe_in<const N: usize, const L: usize, F: Lanes<L>>(
    a: &Matrix<N, L, F>,
    b: &[F; MAX_OBSERVER_ORDER],
    l: &[F; MAX_OBSERVER_ORDER],
    x: &mut [F; MAX_OBSERVER_ORDER],
    (v, innovation): (F, F),
    padding: usize,
) -> bool {
    if N < padding && (!v.finite().and(innovation.finite())).any() {
        crate::simd::cold_path();
        return false;
    }
    let mut next = affine(a, lead(x), lead(b), v);
    for i in 0..N {
        next[i] = next[i] + l[i] * innovation;
    }
    x[..N].copy_from_slice(&next);
    true
}

impl<const L: usize, F: Lanes<L>> ObserverLanes<L, F> {
    /// Lanes of `observers`, with zero initial estimates.
    pub fn new(observers: [Option<&Observer>; L]) -> Self {
        let at = |lane: usize, i: usize, f: &dyn Fn(&Observer) -> f64| {
            observers[lane].filter(|o| i < o.model.order()).map_or(0.0, f)
        };
        let a = |i: usize, j: usize| {
            from_lanes(|l| at(l, i, &|o| if j < o.model.order() { o.model.a[(i, j)] } else { 0.0 }))
        };
        let order = observers.iter().map(|o| o.map_or(0, |o| o.model.order())).max().unwrap_or(0);
        ObserverLanes {
            a: Matrix::from_fn(a),
            a2: Matrix::from_fn(a),
            a4: Matrix::from_fn(a),
            a8: Matrix::from_fn(a),
            b: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|o| o.model.b[i]))),
            c: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|o| o.model.c[i]))),
            l: std::array::from_fn(|i| from_lanes(|l| at(l, i, &|o| o.gain[i]))),
            x: [F::splat(0.0); MAX_OBSERVER_ORDER],
            class: size_class(order, &[2, 4, 8, MAX_OBSERVER_ORDER]),
            padding: size_class(order, &[SMALL_OBSERVER_PADDING, MAX_OBSERVER_ORDER]),
        }
    }

    /// Sets states below `tiny` to zero (the kernel's subnormal guard).
    #[inline(always)]
    pub fn flush(&mut self, tiny: f64) {
        for x in &mut self.x {
            *x = x.flush(tiny);
        }
    }

    /// The estimate `y_hat_k = C x_hat_k` (over every state where a leading one is not finite: the padding may
    /// then hold NaN, as it does in a state restored from a run that overflowed).
    #[inline(always)]
    pub fn estimate(&self) -> F {
        #[inline(always)]
        fn sized<const N: usize, const L: usize, F: Lanes<L>>(o: &ObserverLanes<L, F>) -> Option<F> {
            let x = lead::<N, MAX_OBSERVER_ORDER, L, F>(&o.x);
            let mut finite = x[0].finite();
            for v in &x[1..] {
                finite = finite.and(v.finite());
            }
            if (!finite).any() {
                crate::simd::cold_path();
                return None;
            }
            Some(dot(lead(&o.c), x))
        }
        let y_hat = match self.class {
            2 => sized::<2, L, F>(self),
            4 => sized::<4, L, F>(self),
            8 if self.padding > 8 => sized::<8, L, F>(self),
            _ => None,
        };
        match (y_hat, self.padding) {
            (Some(y_hat), _) => y_hat,
            (None, SMALL_OBSERVER_PADDING) => dot(lead::<8, MAX_OBSERVER_ORDER, L, F>(&self.c), lead(&self.x)),
            (None, _) => dot(&self.c, &self.x),
        }
    }

    /// `x_hat_k+1 = A x_hat_k + B v_k + L (y_q,k - y_hat_k)`, `y_hat_k` the [`Self::estimate`] of this state.
    #[inline(always)]
    pub fn update(&mut self, v: F, y_q: F, y_hat: F) {
        let innovation = y_q - y_hat;
        let (b, l, x, padding) = (&self.b, &self.l, &mut self.x, self.padding);
        let inputs = (v, innovation);
        let done = match self.class {
            2 => observe_in(&self.a2, b, l, x, inputs, padding),
            4 => observe_in(&self.a4, b, l, x, inputs, padding),
            8 => observe_in(&self.a8, b, l, x, inputs, padding),
            _ => observe_in(&self.a, b, l, x, inputs, padding),
        };
        if !done {
            self.class = padding;
            match padding {
                SMALL_OBSERVER_PADDING => observe_in(&self.a8, b, l, x, inputs, padding),
                _ => observe_in(&self.a, b, l, x, inputs, padding),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The observer as the padded products compute it: every row and column of the `P` states.
    struct Padded<const P: usize> {
        a: [[f64; P]; P],
        b: [f64; P],
        c: [f64; P],
        l: [f64; P],
        x: [f64; P],
    }

    impl<const P: usize> Padded<P> {
        fn new(o: &Observer) -> Self {
            let n = o.model.order();
            let mut p = Padded { a: [[0.0; P]; P], b: [0.0; P], c: [0.0; P], l: [0.0; P], x: [0.0; P] };
            for i in 0..n {
                for j in 0..n {
                    p.a[i][j] = o.model.a[(i, j)];
                }
                (p.b[i], p.c[i], p.l[i]) = (o.model.b[i], o.model.c[i], o.gain[i]);
            }
            p
        }

        fn estimate(&self) -> f64 {
            (1..P).fold(self.c[0] * self.x[0], |acc, j| acc + self.c[j] * self.x[j])
        }

        fn update(&mut self, v: f64, y_q: f64, y_hat: f64) {
            let innovation = y_q - y_hat;
            let x = self.x;
            for i in 0..P {
                let dot = (1..P).fold(self.a[i][0] * x[0], |acc, j| acc + self.a[i][j] * x[j]);
                self.x[i] = (dot + self.b[i] * v) + self.l[i] * innovation;
            }
        }
    }

    /// Steps the sized observer and its padding `P` side by side for 3000 samples; whether the estimate overflowed.
    fn padded_and_sized_agree<const P: usize>(o: &Observer, class: usize) -> bool {
        let (mut sized, mut padded) = (ObserverLanes::<1, f64>::new([Some(o)]), Padded::<P>::new(o));
        assert_eq!((sized.class, sized.padding), (class, P));
        let mut overflowed = false;
        for k in 0..3000 {
            let (y_hat, want) = (sized.estimate(), padded.estimate());
            assert!(same(y_hat, want), "gain {:?}, sample {k}: {y_hat} vs {want}", o.gain);
            overflowed |= !want.is_finite();
            let (v, y_q) = ((f64::from(k) * 0.01).sin(), 1e-3 * (f64::from(k) * 0.003).cos());
            sized.update(v, y_q, y_hat);
            padded.update(v, y_q, want);
        }
        if overflowed {
            assert_eq!(sized.class, P, "the overflow switches to the padded products");
        }
        overflowed
    }

    /// Equal as a law sees them: the same number, or both NaN (the sign of an exact zero aside).
    fn same(a: f64, b: f64) -> bool {
        a == b || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn sized_shaping_filter_gives_the_padded_products_through_overflow() {
        let lowpass = ContinuousSs::new(&[-1000.0], &[1000.0], &[1.0], 0.0).unwrap();
        let second = ContinuousSs::new(&[-800.0, -4e5, 1.0, -900.0], &[1.0, 0.0], &[3e5, 200.0], 0.5).unwrap();
        for (filter, class) in [(lowpass, 1), (second, 2)] {
            let f = Shaping::new(&filter, 1e-4).unwrap();
            let (c, n) = (f.discrete(), filter.order());
            let mut sized = ShapingLanes::<1, f64>::new([Some(&f)]);
            assert_eq!(sized.class, class);
            let (mut x, mut e_prev) = ([0.0f64; MAX_FILTER_ORDER], 0.0);
            // The filter padded to 4 states.
            let row = |i: usize, j: usize| if i < n && j < n { c.phi[(i, j)] } else { 0.0 };
            let gamma = |i: usize| if i < n { c.gamma[i] } else { 0.0 };
            let out = |j: usize| if j < n { c.c[j] } else { 0.0 };
            for k in 0..400 {
                // The error grows until it overflows: inf, then NaN.
                let e = (f64::from(k) * 0.37).sin() * 10f64.powi(k * 2);
                let s = e_prev + e;
                let next: [f64; 4] = std::array::from_fn(|i| {
                    (1..4).fold(row(i, 0) * x[0], |acc, j| acc + row(i, j) * x[j]) + gamma(i) * s
                });
                x = next;
                let want = (1..4).fold(out(0) * x[0], |acc, j| acc + out(j) * x[j]) + c.d * e;
                let got = sized.step(e_prev, e);
                assert!(same(got, want), "order {n}, sample {k}: {got} vs {want}");
                e_prev = e;
            }
            assert_eq!(sized.class, MAX_FILTER_ORDER, "the overflow switches to the full products");
        }
    }

    #[test]
    fn sized_observer_estimates_as_the_padded_products_through_overflow() {
        let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
        for gain in [vec![0.3, 0.02], vec![-60.0, 3.5]] {
            let o = Observer::new(plant.zoh(1e-4).unwrap(), gain.clone()).unwrap();
            let overflowed = padded_and_sized_agree::<8>(&o, 2);
            assert_eq!(overflowed, gain[0] < 0.0, "the unstable gain must overflow, the stable one not");
        }
    }

    #[test]
    fn observers_of_up_to_16_states_estimate_as_their_16_state_padding_through_overflow() {
        let mass = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
        let lowpass = |w: f64| ContinuousSs::new(&[-w], &[w], &[1.0], 0.0).unwrap();
        // 10 and 16 states: the mass behind 8 and 14 first-order lags.
        for (lags, class) in [(8, 16), (14, 16)] {
            let plant = (0..lags).fold(mass.clone(), |p, i| lowpass(3e3 + 500.0 * f64::from(i)).series(&p));
            let n = plant.order();
            let stable = Observer::new(plant.zoh(1e-4).unwrap(), vec![0.0; n]).unwrap();
            assert!(!padded_and_sized_agree::<16>(&stable, class), "{n} states, no gain: no overflow");
            let unstable = Observer::new(plant.zoh(1e-4).unwrap(), vec![-60.0; n]).unwrap();
            assert!(padded_and_sized_agree::<16>(&unstable, class), "{n} states, gain -60: overflows");
        }
        // 6 states: class 8 in the 8-state padding of the kernels before 16-state plants.
        let plant = (0..4).fold(mass.clone(), |p, i| lowpass(3e3 + 500.0 * f64::from(i)).series(&p));
        let unstable = Observer::new(plant.zoh(1e-4).unwrap(), vec![-60.0; 6]).unwrap();
        assert!(padded_and_sized_agree::<8>(&unstable, 8), "6 states, gain -60: overflows");
        let big = (0..15).fold(mass, |p, i| lowpass(3e3 + 500.0 * f64::from(i)).series(&p));
        let err = Observer::new(big.zoh(1e-4).unwrap(), vec![0.0; 17]).unwrap_err();
        assert!(err.to_string().contains("1..=16"), "{err}");
    }
}
