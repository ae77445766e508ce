//! Lane vectors for the batched kernel: `V<L>` holds one `f64` per independent run and every operation is
//! element-wise, so a loop over runs compiles to SIMD. `V<1>` is the plain scalar kernel: the same source
//! serves a single trajectory and a batch, so both give bit-identical results (no FMA contraction in Rust).

use std::ops::{Add, Div, Mul, Sub};

/// One `f64` per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub struct V<const L: usize>(pub [f64; L]);

/// A per-lane boolean (all bits set for true), the result of a lane comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(transparent)]
pub struct M<const L: usize>(pub [u64; L]);

macro_rules! lanewise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl<const L: usize> $trait for V<L> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                let mut out = self.0;
                for i in 0..L {
                    out[i] = self.0[i] $op rhs.0[i];
                }
                V(out)
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl<const L: usize> V<L> {
    /// Every lane set to `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        V([x; L])
    }

    /// Lane-wise `f(lane)`.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut out = self.0;
        for v in &mut out {
            *v = f(*v);
        }
        V(out)
    }

    /// Lane-wise `|x|`.
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f64::abs)
    }

    /// Lane-wise maximum (NaN-propagating is not needed: diverged lanes are masked separately).
    #[inline(always)]
    pub fn max(self, rhs: Self) -> Self {
        let mut out = self.0;
        for i in 0..L {
            out[i] = if rhs.0[i] > self.0[i] { rhs.0[i] } else { self.0[i] };
        }
        V(out)
    }

    #[inline(always)]
    fn compare(self, rhs: Self, f: impl Fn(f64, f64) -> bool) -> M<L> {
        let mut out = [0u64; L];
        for i in 0..L {
            out[i] = if f(self.0[i], rhs.0[i]) { u64::MAX } else { 0 };
        }
        M(out)
    }

    /// Lane-wise `self < rhs`.
    #[inline(always)]
    pub fn lt(self, rhs: Self) -> M<L> {
        self.compare(rhs, |a, b| a < b)
    }

    /// Lane-wise `self <= rhs`.
    #[inline(always)]
    pub fn le(self, rhs: Self) -> M<L> {
        self.compare(rhs, |a, b| a <= b)
    }

    /// Lane-wise: is the value finite?
    #[inline(always)]
    pub fn finite(self) -> M<L> {
        self.abs().compare(Self::splat(f64::INFINITY), |a, b| a < b)
    }

    /// Lane-wise `self == rhs`.
    #[inline(always)]
    pub fn eq(self, rhs: Self) -> M<L> {
        self.compare(rhs, |a, b| a == b)
    }

    /// Lane-wise `mask ? a : b`.
    #[inline(always)]
    pub fn select(mask: M<L>, a: Self, b: Self) -> Self {
        let mut out = b.0;
        for i in 0..L {
            out[i] = f64::from_bits((a.0[i].to_bits() & mask.0[i]) | (b.0[i].to_bits() & !mask.0[i]));
        }
        V(out)
    }

    /// Sets lanes with `|x| < tiny` to zero (guard against subnormal slow-downs).
    #[inline(always)]
    pub fn flush(self, tiny: f64) -> Self {
        Self::select(self.abs().lt(Self::splat(tiny)), Self::splat(0.0), self)
    }
}

impl<const L: usize> std::ops::Not for M<L> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        M(self.0.map(|v| !v))
    }
}

impl<const L: usize> M<L> {
    /// All lanes false.
    #[inline(always)]
    pub fn none() -> Self {
        M([0; L])
    }

    /// Lane-wise and.
    #[inline(always)]
    pub fn and(self, rhs: Self) -> Self {
        let mut out = self.0;
        for i in 0..L {
            out[i] &= rhs.0[i];
        }
        M(out)
    }

    /// Lane-wise or.
    #[inline(always)]
    pub fn or(self, rhs: Self) -> Self {
        let mut out = self.0;
        for i in 0..L {
            out[i] |= rhs.0[i];
        }
        M(out)
    }

    /// Lane-wise `mask ? a : b`.
    #[inline(always)]
    pub fn select(mask: Self, a: Self, b: Self) -> Self {
        let mut out = b.0;
        for i in 0..L {
            out[i] = (a.0[i] & mask.0[i]) | (b.0[i] & !mask.0[i]);
        }
        M(out)
    }

    /// True if any lane is true.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().fold(0, |acc, &m| acc | m) != 0
    }

    /// Lane `i` as a bool.
    #[inline(always)]
    pub fn get(self, i: usize) -> bool {
        self.0[i] != 0
    }

    /// 1.0 where true, 0.0 elsewhere.
    #[inline(always)]
    pub fn ones(self) -> V<L> {
        V::select(self, V::splat(1.0), V::splat(0.0))
    }
}

/// `sum_j m[j] * x[j]` with the terms added left to right (the same order in every kernel).
#[inline(always)]
pub fn dot<const N: usize, const L: usize>(m: &[V<L>; N], x: &[V<L>; N]) -> V<L> {
    let mut acc = m[0] * x[0];
    for j in 1..N {
        acc = acc + m[j] * x[j];
    }
    acc
}

/// `m x + g s` for an `N x N` matrix `m`, vector `g` and scalar-per-lane `s`.
#[inline(always)]
pub fn affine<const N: usize, const L: usize>(m: &[[V<L>; N]; N], x: &[V<L>; N], g: &[V<L>; N], s: V<L>) -> [V<L>; N] {
    let mut out = [V::splat(0.0); N];
    for i in 0..N {
        out[i] = dot(&m[i], x) + g[i] * s;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn select_picks_per_lane() {
        let a = V([1.0, 2.0, 3.0]);
        let b = V([10.0, 20.0, 30.0]);
        let m = a.lt(V([2.0, 2.0, 4.0]));
        assert_eq!(V::select(m, a, b).0, [1.0, 20.0, 3.0]);
        assert!(m.any());
        assert!(!M::<3>::none().any());
    }

    #[test]
    fn flush_zeroes_tiny_lanes_only() {
        let x = V([1e-300, -1e-180, 1.0, f64::MIN_POSITIVE / 4.0]);
        assert_eq!(x.flush(1e-200).0, [0.0, -1e-180, 1.0, 0.0]);
    }
}
