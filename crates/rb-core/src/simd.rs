//! Lane vectors for the kernels: one `f64` per independent run, every operation element-wise, so that `L` runs
//! advance side by side. [`Lanes`] is the kernels' vocabulary; its implementations give the same bits:
//!
//! - [`V<L>`] (with masks [`M<L>`]): plain arrays, any width, any target (the steppable controller, the
//!   baseline batch);
//! - `f64` (masks `bool`): one trajectory;
//! - on x86-64, explicit AVX-512 (8 lanes in a `zmm` register, masks in a `k` register) and AVX2 (8 lanes in two
//!   `ymm` registers): the batches of the kernels compiled for those instruction sets ([`crate::isa`]), so that
//!   the compiler cannot regroup the lanes (it did: the array form's 4x4 matrix products became gathers).
//!
//! Every operation is IEEE-exact and none is fused (no FMA contraction in Rust), so a run gives the same bits on
//! every implementation and in every lane.

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Not, Sub};

#[cfg(target_arch = "x86_64")]
pub(crate) mod x86;

/// `L` lanes of `f64` with element-wise arithmetic, comparisons and selects.
pub trait Lanes<const L: usize>:
    Copy + Debug + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// A per-lane boolean.
    type Mask: Mask<L>;
    /// Every lane set to `x`.
    fn splat(x: f64) -> Self;
    /// The lanes of an array.
    fn from_array(a: [f64; L]) -> Self;
    /// The lanes as an array.
    fn to_array(self) -> [f64; L];
    /// Lane-wise `|x|`.
    fn abs(self) -> Self;
    /// Lane-wise `if rhs > self { rhs } else { self }`.
    fn max(self, rhs: Self) -> Self;
    /// Lane-wise `self < rhs` (false if either is NaN).
    fn lt(self, rhs: Self) -> Self::Mask;
    /// Lane-wise `self <= rhs` (false if either is NaN).
    fn le(self, rhs: Self) -> Self::Mask;
    /// Lane-wise `self == rhs` (false if either is NaN).
    fn eq(self, rhs: Self) -> Self::Mask;
    /// Lane-wise `mask ? a : b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;

    /// Lane `i`.
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }

    /// Lane-wise: is the value finite?
    #[inline(always)]
    fn finite(self) -> Self::Mask {
        self.abs().lt(Self::splat(f64::INFINITY))
    }

    /// Sets lanes with `|x| < tiny` to zero (guard against subnormal slow-downs).
    #[inline(always)]
    fn flush(self, tiny: f64) -> Self {
        Self::select(self.abs().lt(Self::splat(tiny)), Self::splat(0.0), self)
    }

    /// 1.0 where `mask` is true, 0.0 elsewhere.
    #[inline(always)]
    fn ones(mask: Self::Mask) -> Self {
        Self::select(mask, Self::splat(1.0), Self::splat(0.0))
    }

    /// How [`Matrix`] stores `rows` for [`Lanes::affine`] (the rows themselves unless a lane type says otherwise).
    #[inline(always)]
    fn layout<const N: usize>(rows: [[Self; N]; N]) -> [[Self; N]; N] {
        rows
    }

    /// `sum_j m[j] x[j]` ([`dot`]), the terms added left to right in every implementation.
    #[inline(always)]
    fn dot<const N: usize>(m: &[Self; N], x: &[Self; N]) -> Self {
        dot_terms(m, x)
    }

    /// `m x + g s` ([`affine`]) for `m` in this type's [`Lanes::layout`]: row `i` is
    /// `((m[i][0] x[0] + m[i][1] x[1]) + ..) + g[i] s` in every implementation.
    #[inline(always)]
    fn affine<const N: usize>(m: &[[Self; N]; N], x: &[Self; N], g: &[Self; N], s: Self) -> [Self; N] {
        affine_rows(m, x, g, s)
    }
}

/// `L` per-lane booleans.
pub trait Mask<const L: usize>: Copy + Debug + Not<Output = Self> {
    /// All lanes false.
    fn none() -> Self;
    /// Lane `i` is `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> bool) -> Self;
    /// Lane-wise and.
    fn and(self, rhs: Self) -> Self;
    /// Lane-wise or.
    fn or(self, rhs: Self) -> Self;
    /// Lane-wise `mask ? a : b`.
    fn select(mask: Self, a: Self, b: Self) -> Self;
    /// True if any lane is true.
    fn any(self) -> bool;
    /// Lane `i`.
    fn get(self, i: usize) -> bool;
}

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

impl<const L: usize> Lanes<L> for V<L> {
    type Mask = M<L>;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        V::splat(x)
    }

    #[inline(always)]
    fn from_array(a: [f64; L]) -> Self {
        V(a)
    }

    #[inline(always)]
    fn to_array(self) -> [f64; L] {
        self.0
    }

    #[inline(always)]
    fn abs(self) -> Self {
        V::abs(self)
    }

    #[inline(always)]
    fn max(self, rhs: Self) -> Self {
        V::max(self, rhs)
    }

    #[inline(always)]
    fn lt(self, rhs: Self) -> M<L> {
        V::lt(self, rhs)
    }

    #[inline(always)]
    fn le(self, rhs: Self) -> M<L> {
        V::le(self, rhs)
    }

    #[inline(always)]
    fn eq(self, rhs: Self) -> M<L> {
        V::eq(self, rhs)
    }

    #[inline(always)]
    fn select(mask: M<L>, a: Self, b: Self) -> Self {
        V::select(mask, a, b)
    }

    #[inline(always)]
    fn finite(self) -> M<L> {
        V::finite(self)
    }

    #[inline(always)]
    fn flush(self, tiny: f64) -> Self {
        V::flush(self, tiny)
    }
}

impl<const L: usize> Not for M<L> {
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

impl<const L: usize> Mask<L> for M<L> {
    #[inline(always)]
    fn none() -> Self {
        M::none()
    }

    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        M(std::array::from_fn(|l| if f(l) { u64::MAX } else { 0 }))
    }

    #[inline(always)]
    fn and(self, rhs: Self) -> Self {
        M::and(self, rhs)
    }

    #[inline(always)]
    fn or(self, rhs: Self) -> Self {
        M::or(self, rhs)
    }

    #[inline(always)]
    fn select(mask: Self, a: Self, b: Self) -> Self {
        M::select(mask, a, b)
    }

    #[inline(always)]
    fn any(self) -> bool {
        M::any(self)
    }

    #[inline(always)]
    fn get(self, i: usize) -> bool {
        M::get(self, i)
    }
}

/// One trajectory as plain scalars: the compiler sees ordinary `f64` code (no lane arrays to regroup).
impl Lanes<1> for f64 {
    type Mask = bool;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }

    #[inline(always)]
    fn from_array(a: [f64; 1]) -> Self {
        a[0]
    }

    #[inline(always)]
    fn to_array(self) -> [f64; 1] {
        [self]
    }

    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }

    #[inline(always)]
    fn max(self, rhs: Self) -> Self {
        if rhs > self { rhs } else { self }
    }

    #[inline(always)]
    fn lt(self, rhs: Self) -> bool {
        self < rhs
    }

    #[inline(always)]
    fn le(self, rhs: Self) -> bool {
        self <= rhs
    }

    #[inline(always)]
    fn eq(self, rhs: Self) -> bool {
        self == rhs
    }

    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask { a } else { b }
    }
}

impl Mask<1> for bool {
    #[inline(always)]
    fn none() -> Self {
        false
    }

    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        f(0)
    }

    #[inline(always)]
    fn and(self, rhs: Self) -> Self {
        self & rhs
    }

    #[inline(always)]
    fn or(self, rhs: Self) -> Self {
        self | rhs
    }

    #[inline(always)]
    fn select(mask: Self, a: Self, b: Self) -> Self {
        if mask { a } else { b }
    }

    #[inline(always)]
    fn any(self) -> bool {
        self
    }

    #[inline(always)]
    fn get(self, _: usize) -> bool {
        self
    }
}

/// Marks the path that calls it as rare, so that it does not shape a kernel's registers (as
/// `std::hint::cold_path`, which needs Rust 1.95).
#[cold]
#[inline(never)]
pub fn cold_path() {}

/// The lanes `f(0), .., f(L - 1)`.
#[inline(always)]
pub fn from_lanes<const L: usize, F: Lanes<L>>(f: impl FnMut(usize) -> f64) -> F {
    F::from_array(std::array::from_fn(f))
}

/// `sum_j m[j] * x[j]` with the terms added left to right (the same order in every kernel, [`Lanes::dot`]).
#[inline(always)]
pub fn dot<const N: usize, const L: usize, F: Lanes<L>>(m: &[F; N], x: &[F; N]) -> F {
    F::dot(m, x)
}

/// [`dot`] term by term (a loop, not an iterator: see [`affine_rows`]).
#[inline(always)]
pub fn dot_terms<const N: usize, const L: usize, F: Lanes<L>>(m: &[F; N], x: &[F; N]) -> F {
    let mut acc = m[0] * x[0];
    for j in 1..N {
        acc = acc + m[j] * x[j];
    }
    acc
}

/// An `N x N` matrix of lanes, stored as its lane type multiplies it ([`Lanes::layout`]).
#[derive(Debug, Clone)]
#[repr(C, align(64))]
pub struct Matrix<const N: usize, const L: usize, F: Lanes<L>>([[F; N]; N]);

impl<const N: usize, const L: usize, F: Lanes<L>> Matrix<N, L, F> {
    /// The matrix whose row `i` is `rows[i]`.
    pub fn from_rows(rows: [[F; N]; N]) -> Self {
        Matrix(F::layout(rows))
    }

    /// The matrix whose entry `(i, j)` is `entry(i, j)`.
    pub fn from_fn(entry: impl Fn(usize, usize) -> F) -> Self {
        Self::from_rows(std::array::from_fn(|i| std::array::from_fn(|j| entry(i, j))))
    }
}

/// `m x + g s` for an `N x N` matrix `m`, vector `g` and scalar-per-lane `s`: row `i` is
/// `dot(m[i], x) + g[i] s`, its terms added left to right ([`Lanes::affine`], which a lane type may compute its
/// own way in the same order).
#[inline(always)]
pub fn affine<const N: usize, const L: usize, F: Lanes<L>>(
    m: &Matrix<N, L, F>,
    x: &[F; N],
    g: &[F; N],
    s: F,
) -> [F; N] {
    F::affine(&m.0, x, g, s)
}

/// [`affine`] row by row (a loop, not `array::from_fn`: every call between a kernel and the lane operations must
/// inline, so that the explicit AVX lanes' intrinsics land in the kernel compiled for them).
#[inline(always)]
pub fn affine_rows<const N: usize, const L: usize, F: Lanes<L>>(
    m: &[[F; N]; N],
    x: &[F; N],
    g: &[F; N],
    s: F,
) -> [F; N] {
    let mut out = [F::splat(0.0); N];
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

    /// Values where the implementations could part: signed zeros, NaN, infinities, subnormals, ties.
    pub(crate) fn awkward() -> [f64; 16] {
        [
            0.0,
            -0.0,
            1.0,
            -1.5,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            5e-324,
            -1e-151,
            1e-149,
            2.5,
            -2.5,
            1e300,
            0.1,
            -7.0,
            3.0,
        ]
    }

    /// Every operation of `F` against the plain arrays, bit for bit (NaNs aside), on all pairs of awkward values.
    pub(crate) fn same_bits_as_arrays<const L: usize, F: Lanes<L>>() {
        let w = awkward();
        for shift in 0..w.len() {
            let a: [f64; L] = std::array::from_fn(|i| w[(i + shift / 2) % w.len()]);
            let b: [f64; L] = std::array::from_fn(|i| w[(i + shift) % w.len()]);
            let (va, vb, fa, fb) = (V(a), V(b), F::from_array(a), F::from_array(b));
            // NaN's sign and payload are not specified (LLVM folds constants its own way): any NaN equals any NaN.
            let bits = |x: [f64; L]| x.map(|v| if v.is_nan() { u64::MAX } else { v.to_bits() });
            let masks = |m: F::Mask| std::array::from_fn::<bool, L, _>(|i| m.get(i));
            let plain = |m: M<L>| std::array::from_fn::<bool, L, _>(|i| m.get(i));
            assert_eq!(bits((fa + fb).to_array()), bits((va + vb).0));
            assert_eq!(bits((fa - fb).to_array()), bits((va - vb).0));
            assert_eq!(bits((fa * fb).to_array()), bits((va * vb).0));
            assert_eq!(bits((fa / fb).to_array()), bits((va / vb).0));
            assert_eq!(bits(fa.abs().to_array()), bits(va.abs().0));
            assert_eq!(bits(fa.max(fb).to_array()), bits(va.max(vb).0));
            assert_eq!(bits(fa.flush(1e-150).to_array()), bits(va.flush(1e-150).0));
            assert_eq!(masks(fa.lt(fb)), plain(va.lt(vb)));
            assert_eq!(masks(fa.le(fb)), plain(va.le(vb)));
            assert_eq!(masks(fa.eq(fb)), plain(va.eq(vb)));
            assert_eq!(masks(fa.finite()), plain(va.finite()));
            let (m, pm) = (fa.lt(fb), va.lt(vb));
            assert_eq!(bits(F::select(m, fa, fb).to_array()), bits(V::select(pm, va, vb).0));
            assert_eq!(bits(F::ones(m).to_array()), bits(pm.ones().0));
            let (n, pn) = (fa.eq(fa), va.eq(va));
            assert_eq!(masks(m.and(n)), plain(pm.and(pn)));
            assert_eq!(masks(m.or(!n)), plain(pm.or(!pn)));
            assert_eq!(masks(F::Mask::select(n, m, !m)), plain(M::select(pn, pm, !pm)));
            assert_eq!(m.any(), pm.any());
            assert_eq!(masks(F::Mask::from_fn(|i| i % 3 == 0)), plain(M::from_fn(|i| i % 3 == 0)));
            assert!(!F::Mask::none().any());
            assert_eq!(F::splat(a[1]).lane(L - 1).to_bits(), a[1].to_bits());
            assert_eq!(fa.lane(L / 2).to_bits(), a[L / 2].to_bits());
        }
    }

    #[test]
    fn scalars_give_the_bits_of_one_lane() {
        let w = awkward();
        for &a in &w {
            for &b in &w {
                let (va, vb) = (V([a]), V([b]));
                assert_eq!(Lanes::max(a, b).to_bits(), va.max(vb).0[0].to_bits());
                assert_eq!(Lanes::flush(a, 1e-150).to_bits(), va.flush(1e-150).0[0].to_bits());
                assert_eq!(Lanes::lt(a, b), va.lt(vb).get(0));
                assert_eq!(Lanes::le(a, b), va.le(vb).get(0));
                assert_eq!(Lanes::eq(a, b), va.eq(vb).get(0));
                assert_eq!(Lanes::finite(a), va.finite().get(0));
                assert_eq!(<f64 as Lanes<1>>::ones(a < b).to_bits(), va.lt(vb).ones().0[0].to_bits());
            }
        }
    }

    #[test]
    fn dot_adds_left_to_right() {
        let m = [V([1e16]), V([1.0]), V([-1e16])];
        let x = [V([1.0]), V([1.0]), V([1.0])];
        // (1e16 + 1) rounds to 1e16, so left to right gives 0 (another order would give 1).
        assert_eq!(dot(&m, &x).0[0], 0.0);
        let s = [1e16, 1.0, -1e16];
        assert_eq!(dot(&s, &[1.0; 3]), 0.0);
    }
}
