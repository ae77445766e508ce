//! Eight lanes in AVX-512 (`zmm`, masks in `k` registers), in AVX2 (two `ymm`, masks as all-ones lanes) and in
//! SSE2 (four `xmm`, the x86-64 baseline).
//!
//! Invariant of the AVX types: a value exists only in code running on a CPU with the instruction set, because
//! only the kernels compiled for it ([`crate::isa`], after [`crate::isa::Isa::check`]) build them; the types are
//! private to the crate. That is what makes the intrinsic calls below sound. SSE2 is part of every x86-64 CPU.

// A build for its own machine compiles only the batches that machine runs (crates/rb-core/build.rs): the lane
// types of the others are then unused.
#![cfg_attr(not(all(rb_baseline_kernels, rb_avx512_batches)), allow(dead_code))]

use super::{Lanes, Mask, affine_rows, dot_terms};
use std::arch::x86_64::{
    __m128d, _mm_add_pd, _mm_and_pd, _mm_andnot_pd, _mm_castsi128_pd, _mm_cmpeq_pd, _mm_cmple_pd, _mm_cmplt_pd,
    _mm_cvtsd_f64, _mm_div_pd, _mm_loadu_pd, _mm_max_pd, _mm_movemask_pd, _mm_mul_pd, _mm_or_pd, _mm_set1_epi64x,
    _mm_set1_pd, _mm_setzero_pd, _mm_sub_pd, _mm_unpackhi_pd, _mm_xor_pd,
};
use std::arch::x86_64::{
    __m256d, __m512d, _CMP_EQ_OQ, _CMP_LE_OQ, _CMP_LT_OQ, _mm256_add_pd, _mm256_and_pd, _mm256_blendv_pd,
    _mm256_castpd256_pd128, _mm256_castsi256_pd, _mm256_cmp_pd, _mm256_div_pd, _mm256_extractf128_pd, _mm256_loadu_pd,
    _mm256_max_pd, _mm256_movemask_pd, _mm256_mul_pd, _mm256_or_pd, _mm256_set1_epi64x, _mm256_set1_pd,
    _mm256_setzero_pd, _mm256_storeu_pd, _mm256_sub_pd, _mm256_xor_pd, _mm512_abs_pd, _mm512_add_pd,
    _mm512_cmp_pd_mask, _mm512_div_pd, _mm512_loadu_pd, _mm512_mask_blend_pd, _mm512_maskz_mov_pd, _mm512_max_pd,
    _mm512_mul_pd, _mm512_set1_pd, _mm512_sub_pd,
};
use std::ops::{Add, Div, Mul, Not, Sub};

/// Eight lanes in one AVX-512 register.
#[derive(Debug, Clone, Copy)]
#[repr(transparent)]
pub(crate) struct Avx512(__m512d);

/// Eight per-lane booleans in an AVX-512 mask register (bit `i`: lane `i`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(transparent)]
pub(crate) struct K8(u8);

/// `$op` of two lane vectors through the intrinsic `$f`.
macro_rules! binary {
    ($ty:ident, $trait:ident, $method:ident, |$a:ident, $b:ident| $body:expr) => {
        impl $trait for $ty {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                let ($a, $b) = (self, rhs);
                // SAFETY: values of this type exist only on CPUs with its instruction set (module invariant).
                unsafe { $body }
            }
        }
    };
}

binary!(Avx512, Add, add, |a, b| Avx512(_mm512_add_pd(a.0, b.0)));
binary!(Avx512, Sub, sub, |a, b| Avx512(_mm512_sub_pd(a.0, b.0)));
binary!(Avx512, Mul, mul, |a, b| Avx512(_mm512_mul_pd(a.0, b.0)));
binary!(Avx512, Div, div, |a, b| Avx512(_mm512_div_pd(a.0, b.0)));

impl Lanes<8> for Avx512 {
    type Mask = K8;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: module invariant (AVX-512 present).
        Avx512(unsafe { _mm512_set1_pd(x) })
    }

    #[inline(always)]
    fn from_array(a: [f64; 8]) -> Self {
        // SAFETY: module invariant; `a` is 8 readable f64 (unaligned load).
        Avx512(unsafe { _mm512_loadu_pd(a.as_ptr()) })
    }

    #[inline(always)]
    fn to_array(self) -> [f64; 8] {
        // SAFETY: __m512d and [f64; 8] have the same size and every bit pattern is valid for both.
        unsafe { std::mem::transmute::<__m512d, [f64; 8]>(self.0) }
    }

    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: module invariant.
        Avx512(unsafe { _mm512_abs_pd(self.0) })
    }

    #[inline(always)]
    fn max(self, rhs: Self) -> Self {
        // MAXPD returns its first operand where it is greater, else the second (also for NaN and signed zeros):
        // `if rhs > self { rhs } else { self }`.
        // SAFETY: module invariant.
        Avx512(unsafe { _mm512_max_pd(rhs.0, self.0) })
    }

    #[inline(always)]
    fn lt(self, rhs: Self) -> K8 {
        // SAFETY: module invariant.
        K8(unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, rhs.0) })
    }

    #[inline(always)]
    fn le(self, rhs: Self) -> K8 {
        // SAFETY: module invariant.
        K8(unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, rhs.0) })
    }

    #[inline(always)]
    fn eq(self, rhs: Self) -> K8 {
        // SAFETY: module invariant.
        K8(unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(self.0, rhs.0) })
    }

    #[inline(always)]
    fn select(mask: K8, a: Self, b: Self) -> Self {
        // The blend takes its second vector where the mask bit is set.
        // SAFETY: module invariant.
        Avx512(unsafe { _mm512_mask_blend_pd(mask.0, b.0, a.0) })
    }

    #[inline(always)]
    fn ones(mask: K8) -> Self {
        // SAFETY: module invariant.
        Avx512(unsafe { _mm512_maskz_mov_pd(mask.0, _mm512_set1_pd(1.0)) })
    }
}

impl Not for K8 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        K8(!self.0)
    }
}

impl Mask<8> for K8 {
    #[inline(always)]
    fn none() -> Self {
        K8(0)
    }

    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        K8((0..8).fold(0, |m, i| m | (u8::from(f(i)) << i)))
    }

    #[inline(always)]
    fn and(self, rhs: Self) -> Self {
        K8(self.0 & rhs.0)
    }

    #[inline(always)]
    fn or(self, rhs: Self) -> Self {
        K8(self.0 | rhs.0)
    }

    #[inline(always)]
    fn select(mask: Self, a: Self, b: Self) -> Self {
        K8((a.0 & mask.0) | (b.0 & !mask.0))
    }

    #[inline(always)]
    fn any(self) -> bool {
        self.0 != 0
    }

    #[inline(always)]
    fn get(self, i: usize) -> bool {
        (self.0 >> i) & 1 != 0
    }
}

/// `$body` on each of the registers `$h` (`$i` the index), wrapped in `$wrap`.
macro_rules! regs {
    ($wrap:ident, [$($h:literal),+], |$i:ident| $body:expr) => {
        // SAFETY: values of this type exist only on CPUs with AVX2 (module invariant).
        $wrap(unsafe { [$({
            let $i = $h;
            $body
        }),+] })
    };
}

/// A lane type of `$n = 4 x $regs` lanes in `$regs` AVX2 registers (`$h`: the register indices) and its mask.
macro_rules! ymm_lanes {
    ($doc:literal, $ty:ident, $mask:ident, $n:literal, $regs:literal, [$($h:literal),+]) => {
        #[doc = $doc]
        #[derive(Debug, Clone, Copy)]
        pub(crate) struct $ty([__m256d; $regs]);

        /// Per-lane booleans of the same lanes, as AVX2 registers of all-ones or all-zeros lanes.
        #[derive(Debug, Clone, Copy)]
        pub(crate) struct $mask([__m256d; $regs]);

        ymm_binary!($ty, [$($h),+], Add, add, _mm256_add_pd);
        ymm_binary!($ty, [$($h),+], Sub, sub, _mm256_sub_pd);
        ymm_binary!($ty, [$($h),+], Mul, mul, _mm256_mul_pd);
        ymm_binary!($ty, [$($h),+], Div, div, _mm256_div_pd);

        impl Lanes<$n> for $ty {
            type Mask = $mask;

            #[inline(always)]
            fn splat(x: f64) -> Self {
                regs!($ty, [$($h),+], |_i| _mm256_set1_pd(x))
            }

            #[inline(always)]
            fn from_array(a: [f64; $n]) -> Self {
                // `a` holds 4 readable f64 per register: one unaligned load of 4 each.
                regs!($ty, [$($h),+], |i| _mm256_loadu_pd(a[4 * i..].as_ptr()))
            }

            #[inline(always)]
            fn to_array(self) -> [f64; $n] {
                // SAFETY: [__m256d; H] and [f64; 4 H] have the same size and every bit pattern is valid for both.
                unsafe { std::mem::transmute::<[__m256d; $regs], [f64; $n]>(self.0) }
            }

            #[inline(always)]
            fn abs(self) -> Self {
                regs!($ty, [$($h),+], |i| _mm256_and_pd(self.0[i], _mm256_castsi256_pd(_mm256_set1_epi64x(i64::MAX))))
            }

            #[inline(always)]
            fn max(self, rhs: Self) -> Self {
                // As for AVX-512: `if rhs > self { rhs } else { self }`.
                regs!($ty, [$($h),+], |i| _mm256_max_pd(rhs.0[i], self.0[i]))
            }

            #[inline(always)]
            fn lt(self, rhs: Self) -> $mask {
                regs!($mask, [$($h),+], |i| _mm256_cmp_pd::<_CMP_LT_OQ>(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn le(self, rhs: Self) -> $mask {
                regs!($mask, [$($h),+], |i| _mm256_cmp_pd::<_CMP_LE_OQ>(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn eq(self, rhs: Self) -> $mask {
                regs!($mask, [$($h),+], |i| _mm256_cmp_pd::<_CMP_EQ_OQ>(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn select(mask: $mask, a: Self, b: Self) -> Self {
                // The blend takes its second vector where the mask lane's sign bit is set.
                regs!($ty, [$($h),+], |i| _mm256_blendv_pd(b.0[i], a.0[i], mask.0[i]))
            }

            #[inline(always)]
            fn ones(mask: $mask) -> Self {
                regs!($ty, [$($h),+], |i| _mm256_and_pd(mask.0[i], _mm256_set1_pd(1.0)))
            }
        }

        impl Not for $mask {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                regs!($mask, [$($h),+], |i| _mm256_xor_pd(self.0[i], _mm256_castsi256_pd(_mm256_set1_epi64x(-1))))
            }
        }

        impl Mask<$n> for $mask {
            #[inline(always)]
            fn none() -> Self {
                regs!($mask, [$($h),+], |_i| _mm256_setzero_pd())
            }

            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
                let bits: [u64; $n] = std::array::from_fn(|l| if f(l) { u64::MAX } else { 0 });
                // SAFETY: [u64; 4 H] and [__m256d; H] have the same size and every bit pattern is valid for both.
                $mask(unsafe { std::mem::transmute::<[u64; $n], [__m256d; $regs]>(bits) })
            }

            #[inline(always)]
            fn and(self, rhs: Self) -> Self {
                regs!($mask, [$($h),+], |i| _mm256_and_pd(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn or(self, rhs: Self) -> Self {
                regs!($mask, [$($h),+], |i| _mm256_or_pd(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn select(mask: Self, a: Self, b: Self) -> Self {
                regs!($mask, [$($h),+], |i| _mm256_blendv_pd(b.0[i], a.0[i], mask.0[i]))
            }

            #[inline(always)]
            fn any(self) -> bool {
                // SAFETY: module invariant.
                unsafe {
                    let mut any = self.0[0];
                    for r in &self.0[1..] {
                        any = _mm256_or_pd(any, *r);
                    }
                    _mm256_movemask_pd(any) != 0
                }
            }

            #[inline(always)]
            fn get(self, i: usize) -> bool {
                // SAFETY: module invariant.
                unsafe { (_mm256_movemask_pd(self.0[i / 4]) >> (i % 4)) & 1 != 0 }
            }
        }
    };
}

/// `$op` of two AVX2 lane vectors, register by register, through the intrinsic `$f`.
macro_rules! ymm_binary {
    ($ty:ident, [$($h:literal),+], $trait:ident, $method:ident, $f:ident) => {
        impl $trait for $ty {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                regs!($ty, [$($h),+], |i| $f(self.0[i], rhs.0[i]))
            }
        }
    };
}

ymm_lanes!("Eight lanes in two AVX2 registers.", Avx2, M256, 8, 2, [0, 1]);
ymm_lanes!(
    "Four lanes in one AVX2 register (the small batches, [`crate::closed_loop::SMALL_LANES`]).",
    Avx2x4,
    M256x4,
    4,
    1,
    [0]
);

/// One lane (one trajectory) on a CPU with AVX2: scalar arithmetic, except that [`Lanes::affine`] computes four
/// rows per register, broadcasting `x[j]` against column `j` (matrices stored by columns, [`Lanes::layout`]), so
/// that each row still adds its terms left to right.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(transparent)]
pub(crate) struct Avx1(f64);

macro_rules! scalar_binary {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for Avx1 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                Avx1(self.0 $op rhs.0)
            }
        }
    };
}
scalar_binary!(Add, add, +);
scalar_binary!(Sub, sub, -);
scalar_binary!(Mul, mul, *);
scalar_binary!(Div, div, /);

impl Lanes<1> for Avx1 {
    type Mask = bool;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        Avx1(x)
    }

    #[inline(always)]
    fn from_array(a: [f64; 1]) -> Self {
        Avx1(a[0])
    }

    #[inline(always)]
    fn to_array(self) -> [f64; 1] {
        [self.0]
    }

    #[inline(always)]
    fn abs(self) -> Self {
        Avx1(self.0.abs())
    }

    #[inline(always)]
    fn max(self, rhs: Self) -> Self {
        if rhs.0 > self.0 { rhs } else { self }
    }

    #[inline(always)]
    fn lt(self, rhs: Self) -> bool {
        self.0 < rhs.0
    }

    #[inline(always)]
    fn le(self, rhs: Self) -> bool {
        self.0 <= rhs.0
    }

    #[inline(always)]
    fn eq(self, rhs: Self) -> bool {
        self.0 == rhs.0
    }

    #[inline(always)]
    fn select(mask: bool, a: Self, b: Self) -> Self {
        if mask { a } else { b }
    }

    /// Columns for sizes of four rows or more per register, else rows.
    #[inline(always)]
    fn layout<const N: usize>(rows: [[Self; N]; N]) -> [[Self; N]; N] {
        if N.is_multiple_of(4) { std::array::from_fn(|j| std::array::from_fn(|i| rows[i][j])) } else { rows }
    }

    /// Four products per register (the vector `x` read as it was stored: a whole register, which the store
    /// forwards), then added one by one, left to right.
    #[inline(always)]
    fn dot<const N: usize>(m: &[Self; N], x: &[Self; N]) -> Self {
        if !N.is_multiple_of(4) {
            return dot_terms(m, x);
        }
        let mut acc = None;
        let mut r = 0;
        while r < N {
            // SAFETY: module invariant (AVX2); `m[r..r + 4]` and `x[r..r + 4]` are four readable f64 each.
            let (lo, hi) = unsafe {
                let p = _mm256_mul_pd(_mm256_loadu_pd(m[r..].as_ptr().cast()), _mm256_loadu_pd(x[r..].as_ptr().cast()));
                (_mm256_castpd256_pd128(p), _mm256_extractf128_pd::<1>(p))
            };
            // SAFETY: SSE2 (part of every x86-64 CPU).
            let terms = unsafe {
                [
                    _mm_cvtsd_f64(lo),
                    _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo)),
                    _mm_cvtsd_f64(hi),
                    _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi)),
                ]
            };
            for t in terms {
                acc = Some(acc.map_or(t, |a| a + t));
            }
            r += 4;
        }
        Avx1(acc.unwrap_or(0.0))
    }

    #[inline(always)]
    fn affine<const N: usize>(m: &[[Self; N]; N], x: &[Self; N], g: &[Self; N], s: Self) -> [Self; N] {
        if !N.is_multiple_of(4) {
            return affine_rows(m, x, g, s);
        }
        // `m[j]` is column j; rows r..r + 4 of it are contiguous.
        let mut out = [Avx1(0.0); N];
        let mut r = 0;
        while r < N {
            // SAFETY: module invariant (AVX2); `m[j][r..r + 4]`, `g[r..r + 4]` are four readable and
            // `out[r..r + 4]` four writable f64 (`Avx1` is a transparent f64).
            unsafe {
                let mut acc = _mm256_mul_pd(_mm256_loadu_pd(m[0][r..].as_ptr().cast()), _mm256_set1_pd(x[0].0));
                for j in 1..N {
                    let column = _mm256_loadu_pd(m[j][r..].as_ptr().cast());
                    acc = _mm256_add_pd(acc, _mm256_mul_pd(column, _mm256_set1_pd(x[j].0)));
                }
                let g = _mm256_loadu_pd(g[r..].as_ptr().cast::<f64>());
                acc = _mm256_add_pd(acc, _mm256_mul_pd(g, _mm256_set1_pd(s.0)));
                _mm256_storeu_pd(out[r..].as_mut_ptr().cast::<f64>(), acc);
            }
            r += 4;
        }
        out
    }
}

/// `$body` on each of the SSE2 registers `$h` (`$i` the index), wrapped in `$wrap`.
macro_rules! xmm_regs {
    ($wrap:ident, [$($h:literal),+], |$i:ident| $body:expr) => {
        // SAFETY: SSE2 is part of the x86-64 baseline, which every x86-64 CPU has and the target enables.
        $wrap(unsafe { [$({
            let $i = $h;
            $body
        }),+] })
    };
}

/// `(a & m) | (b & !m)`: SSE2 has no blend.
#[inline]
#[target_feature(enable = "sse2")]
fn blend(m: __m128d, a: __m128d, b: __m128d) -> __m128d {
    _mm_or_pd(_mm_and_pd(m, a), _mm_andnot_pd(m, b))
}

/// A lane type of `$n = 2 x $regs` lanes in `$regs` SSE2 registers (`$h`: the register indices) and its mask.
macro_rules! xmm_lanes {
    ($doc:literal, $ty:ident, $mask:ident, $n:literal, $regs:literal, [$($h:literal),+]) => {
        #[doc = $doc]
        #[derive(Debug, Clone, Copy)]
        pub(crate) struct $ty([__m128d; $regs]);

        /// Per-lane booleans of the same lanes, as SSE2 registers of all-ones or all-zeros lanes.
        #[derive(Debug, Clone, Copy)]
        pub(crate) struct $mask([__m128d; $regs]);

        xmm_binary!($ty, [$($h),+], Add, add, _mm_add_pd);
        xmm_binary!($ty, [$($h),+], Sub, sub, _mm_sub_pd);
        xmm_binary!($ty, [$($h),+], Mul, mul, _mm_mul_pd);
        xmm_binary!($ty, [$($h),+], Div, div, _mm_div_pd);

        impl Lanes<$n> for $ty {
            type Mask = $mask;

            #[inline(always)]
            fn splat(x: f64) -> Self {
                xmm_regs!($ty, [$($h),+], |_i| _mm_set1_pd(x))
            }

            #[inline(always)]
            fn from_array(a: [f64; $n]) -> Self {
                // `a` holds 2 readable f64 per register: one unaligned load of 2 each.
                xmm_regs!($ty, [$($h),+], |i| _mm_loadu_pd(a[2 * i..].as_ptr()))
            }

            #[inline(always)]
            fn to_array(self) -> [f64; $n] {
                // SAFETY: [__m128d; H] and [f64; 2 H] have the same size and every bit pattern is valid for both.
                unsafe { std::mem::transmute::<[__m128d; $regs], [f64; $n]>(self.0) }
            }

            #[inline(always)]
            fn abs(self) -> Self {
                xmm_regs!($ty, [$($h),+], |i| _mm_and_pd(self.0[i], _mm_castsi128_pd(_mm_set1_epi64x(i64::MAX))))
            }

            #[inline(always)]
            fn max(self, rhs: Self) -> Self {
                // As for AVX-512: `if rhs > self { rhs } else { self }`.
                xmm_regs!($ty, [$($h),+], |i| _mm_max_pd(rhs.0[i], self.0[i]))
            }

            #[inline(always)]
            fn lt(self, rhs: Self) -> $mask {
                xmm_regs!($mask, [$($h),+], |i| _mm_cmplt_pd(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn le(self, rhs: Self) -> $mask {
                xmm_regs!($mask, [$($h),+], |i| _mm_cmple_pd(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn eq(self, rhs: Self) -> $mask {
                xmm_regs!($mask, [$($h),+], |i| _mm_cmpeq_pd(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn select(mask: $mask, a: Self, b: Self) -> Self {
                xmm_regs!($ty, [$($h),+], |i| blend(mask.0[i], a.0[i], b.0[i]))
            }

            #[inline(always)]
            fn ones(mask: $mask) -> Self {
                xmm_regs!($ty, [$($h),+], |i| _mm_and_pd(mask.0[i], _mm_set1_pd(1.0)))
            }
        }

        impl Not for $mask {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                xmm_regs!($mask, [$($h),+], |i| _mm_xor_pd(self.0[i], _mm_castsi128_pd(_mm_set1_epi64x(-1))))
            }
        }

        impl Mask<$n> for $mask {
            #[inline(always)]
            fn none() -> Self {
                xmm_regs!($mask, [$($h),+], |_i| _mm_setzero_pd())
            }

            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
                let bits: [u64; $n] = std::array::from_fn(|l| if f(l) { u64::MAX } else { 0 });
                // SAFETY: [u64; 2 H] and [__m128d; H] have the same size and every bit pattern is valid for both.
                $mask(unsafe { std::mem::transmute::<[u64; $n], [__m128d; $regs]>(bits) })
            }

            #[inline(always)]
            fn and(self, rhs: Self) -> Self {
                xmm_regs!($mask, [$($h),+], |i| _mm_and_pd(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn or(self, rhs: Self) -> Self {
                xmm_regs!($mask, [$($h),+], |i| _mm_or_pd(self.0[i], rhs.0[i]))
            }

            #[inline(always)]
            fn select(mask: Self, a: Self, b: Self) -> Self {
                xmm_regs!($mask, [$($h),+], |i| blend(mask.0[i], a.0[i], b.0[i]))
            }

            #[inline(always)]
            fn any(self) -> bool {
                // SAFETY: SSE2 is part of the x86-64 baseline.
                unsafe {
                    let mut any = self.0[0];
                    for r in &self.0[1..] {
                        any = _mm_or_pd(any, *r);
                    }
                    _mm_movemask_pd(any) != 0
                }
            }

            #[inline(always)]
            fn get(self, i: usize) -> bool {
                // SAFETY: SSE2 is part of the x86-64 baseline.
                unsafe { (_mm_movemask_pd(self.0[i / 2]) >> (i % 2)) & 1 != 0 }
            }
        }
    };
}

/// `$op` of two SSE2 lane vectors, register by register, through the intrinsic `$f`.
macro_rules! xmm_binary {
    ($ty:ident, [$($h:literal),+], $trait:ident, $method:ident, $f:ident) => {
        impl $trait for $ty {
            type Output = Self;
            #[inline(always)]
            fn $method(self, rhs: Self) -> Self {
                xmm_regs!($ty, [$($h),+], |i| $f(self.0[i], rhs.0[i]))
            }
        }
    };
}

xmm_lanes!("Eight lanes in four SSE2 registers (every x86-64 CPU).", Sse2, M128, 8, 4, [0, 1, 2, 3]);
xmm_lanes!(
    "Four lanes in two SSE2 registers (the small batches, [`crate::closed_loop::SMALL_LANES`]).",
    Sse2x4,
    M128x4,
    4,
    2,
    [0, 1]
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isa::Isa;

    #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx2,fma")]
    fn on_avx512() {
        crate::simd::tests::same_bits_as_arrays::<8, Avx512>();
    }

    #[target_feature(enable = "avx2,fma")]
    fn on_avx2() {
        crate::simd::tests::same_bits_as_arrays::<8, Avx2>();
        crate::simd::tests::same_bits_as_arrays::<4, Avx2x4>();
    }

    #[test]
    fn sse2_lanes_give_the_bits_of_the_arrays() {
        crate::simd::tests::same_bits_as_arrays::<8, Sse2>();
        crate::simd::tests::same_bits_as_arrays::<4, Sse2x4>();
    }

    #[target_feature(enable = "avx2,fma")]
    fn avx1_products() {
        let w = crate::simd::tests::awkward();
        for n in 0..w.len() {
            let pick = |i: usize| w[(i * 7 + n) % w.len()] * if i.is_multiple_of(3) { 1e-3 } else { 1.0 };
            let m: [[Avx1; 8]; 8] = std::array::from_fn(|i| std::array::from_fn(|j| Avx1(pick(8 * i + j))));
            let x: [Avx1; 8] = std::array::from_fn(|j| Avx1(pick(j + 3)));
            let g: [Avx1; 8] = std::array::from_fn(|j| Avx1(pick(2 * j + 1)));
            let bit = |a: Avx1| if a.0.is_nan() { u64::MAX } else { a.0.to_bits() };
            let bits = |v: [Avx1; 8]| v.map(bit);
            let fast = Avx1::affine(&Avx1::layout(m), &x, &g, Avx1(pick(5)));
            assert_eq!(bits(fast), bits(affine_rows(&m, &x, &g, Avx1(pick(5)))));
            for i in 0..8 {
                assert_eq!(bit(Avx1::dot(&m[i], &x)), bit(written_out(&m[i], &x)), "row {i}");
            }
            let long: [Avx1; 16] = std::array::from_fn(|j| Avx1(pick(j + 11)));
            let x16: [Avx1; 16] = std::array::from_fn(|j| Avx1(pick(3 * j)));
            assert_eq!(bit(Avx1::dot(&long, &x16)), bit(written_out(&long, &x16)));
            let odd: [Avx1; 3] = std::array::from_fn(|j| Avx1(pick(j + 1)));
            assert_eq!(bit(Avx1::dot(&odd, &odd)), bit(written_out(&odd, &odd)));
        }
    }

    /// `((m[0] x[0] + m[1] x[1]) + ..)`, one scalar operation at a time.
    fn written_out<const N: usize>(m: &[Avx1; N], x: &[Avx1; N]) -> Avx1 {
        let mut acc = m[0].0 * x[0].0;
        for j in 1..N {
            acc += m[j].0 * x[j].0;
        }
        Avx1(acc)
    }

    #[test]
    fn one_avx2_lane_multiplies_matrices_and_vectors_in_the_row_order() {
        if Isa::Avx2.available() {
            // SAFETY: checked just above.
            unsafe { avx1_products() }
        } else {
            eprintln!("skipped: this CPU lacks AVX2");
        }
    }

    #[test]
    fn avx512_lanes_give_the_bits_of_the_arrays() {
        if Isa::Avx512.available() {
            // SAFETY: checked just above.
            unsafe { on_avx512() }
        } else {
            eprintln!("skipped: this CPU lacks AVX-512");
        }
    }

    #[test]
    fn avx2_lanes_give_the_bits_of_the_arrays() {
        if Isa::Avx2.available() {
            // SAFETY: checked just above.
            unsafe { on_avx2() }
        } else {
            eprintln!("skipped: this CPU lacks AVX2");
        }
    }
}
