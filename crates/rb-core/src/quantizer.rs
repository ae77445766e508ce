//! Sensor quantization: `quantize(x) = q * n(x / q)`, with the level index `n` chosen by the mode,
//! then an optional saturation to `[lo, hi]`.

use crate::error::{Error, Result, finite, positive};
use crate::simd::{Lanes, Mask, V};

/// How the level index is chosen from `x / q`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Mode {
    /// Nearest level, ties to even (`|quantize(x) - x| <= q/2`).
    Round,
    /// Largest level not above x (the paper's truncation, `0 <= x - quantize(x) < q`).
    Floor,
    /// Smallest level not below x.
    Ceil,
    /// Towards zero.
    Trunc,
}

impl Mode {
    /// Parses `round`, `floor`, `ceil` or `trunc`.
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "round" => Ok(Mode::Round),
            "floor" => Ok(Mode::Floor),
            "ceil" => Ok(Mode::Ceil),
            "trunc" => Ok(Mode::Trunc),
            _ => Err(Error::invalid("mode", format!("{name:?}"), "must be one of 'round', 'floor', 'ceil', 'trunc'")),
        }
    }

    /// The mode's name as [`Mode::parse`] accepts it.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Round => "round",
            Mode::Floor => "floor",
            Mode::Ceil => "ceil",
            Mode::Trunc => "trunc",
        }
    }
}

/// A uniform quantizer with step `q > 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantizer {
    q: f64,
    mode: Mode,
    lo: f64,
    hi: f64,
}

/// `2^51`: below it, `(v + 1.5 * 2^52) - 1.5 * 2^52` rounds `v` to the nearest integer, ties to even.
const MAGIC_LIMIT: f64 = 2_251_799_813_685_248.0;
const MAGIC: f64 = 6_755_399_441_055_744.0;
/// `2^38`: below it `x * (1/q)` and `x / q` differ by less than `1 - 2 NEAR_HALF` (see [`QuantizerLanes`]).
const ROUND_LIMIT: f64 = 274_877_906_944.0;
/// Round mode takes `x * (1/q)` where it lies at most this far from its nearest integer.
const NEAR_HALF: f64 = 0.4999;

/// Rounds to the nearest integer with ties to even, using only additions where `|v| < 2^51`
/// (`f64::round_ties_even` is a library call on the baseline x86-64 target).
#[inline]
pub fn round_ties_even(v: f64) -> f64 {
    if v.abs() < MAGIC_LIMIT { (v + MAGIC) - MAGIC } else { v.round_ties_even() }
}

impl Quantizer {
    /// A quantizer with step `q` (> 0, finite) and an optional saturation range `[lo, hi]` (lo < hi).
    pub fn new(q: f64, mode: Mode, saturation: Option<(f64, f64)>) -> Result<Self> {
        positive("q", q)?;
        let (lo, hi) = match saturation {
            None => (f64::NEG_INFINITY, f64::INFINITY),
            Some((lo, hi)) => {
                finite("saturation lower bound", lo)?;
                finite("saturation upper bound", hi)?;
                if lo >= hi {
                    return Err(Error::invalid("saturation", format!("({lo}, {hi})"), "must be (lo, hi) with lo < hi"));
                }
                (lo, hi)
            }
        };
        Ok(Quantizer { q, mode, lo, hi })
    }

    /// The quantizer of a sensor with a measuring `range` resolved in `bits` bits: `q = range / 2^bits`
    /// (the paper's `Q = Range / 2^bits`, e.g. 5 mm / 2^9 = 9.77 um).
    pub fn from_range(range: f64, bits: u32, mode: Mode, saturation: Option<(f64, f64)>) -> Result<Self> {
        positive("range", range)?;
        if bits > 62 {
            return Err(Error::invalid("bits", bits, "must be an integer in 0..=62"));
        }
        Self::new(range / (1u64 << bits) as f64, mode, saturation)
    }

    /// Step q.
    pub fn q(&self) -> f64 {
        self.q
    }

    /// Mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Saturation range, if any.
    pub fn saturation(&self) -> Option<(f64, f64)> {
        self.lo.is_finite().then_some((self.lo, self.hi))
    }

    /// Level index of `x`: the nearest level of `x / q` (round, ties to even), or for the directed modes the
    /// level `n` with `q n <= x < q (n + 1)` (floor), `q (n - 1) < x <= q n` (ceil), or towards zero (trunc).
    /// Deciding the directed modes on the product `q n` rather than on the rounded quotient makes every output
    /// level a fixed point: `apply(apply(x)) == apply(x)`.
    pub fn level(&self, x: f64) -> f64 {
        QuantizerLanes::<1, f64>::new([self]).level(x)
    }

    /// Quantized value `q * level(x)`, clamped to the saturation range.
    pub fn apply(&self, x: f64) -> f64 {
        QuantizerLanes::<1, f64>::new([self]).apply(x)
    }
}

/// The quantizers of `L` lanes sharing one mode (steps and saturation may differ per lane), applied lane-wise.
///
/// Speed without changing a single result: `x / q` is computed as `x * (1/q)`, which is within 2.3e-16
/// relative of the quotient (both within 3.4e-16 of each other). The directed modes then decide on `q n` exactly
/// as above, so they need the quotient only to within half a level. Round mode falls back to the true quotient
/// where `x * (1/q)` lies within 1e-4 of a half-integer or beyond 2^38 in magnitude: elsewhere the two are less
/// than 3.4e-16 * 2^38 < 1e-4 apart, so they round to the same integer.
#[derive(Debug, Clone, Copy)]
pub struct QuantizerLanes<const L: usize, F: Lanes<L> = V<L>> {
    q: F,
    inv_q: F,
    lo: F,
    hi: F,
    /// None: an ideal sensor ([`QuantizerLanes::ideal`]).
    mode: Option<Mode>,
    saturate: bool,
}

impl<const L: usize, F: Lanes<L>> QuantizerLanes<L, F> {
    /// Lanes of `quantizers`; all must share the mode of the first.
    pub fn new(quantizers: [&Quantizer; L]) -> Self {
        let q = F::from_array(quantizers.map(|q| q.q));
        QuantizerLanes {
            q,
            inv_q: F::splat(1.0) / q,
            lo: F::from_array(quantizers.map(|q| q.lo)),
            hi: F::from_array(quantizers.map(|q| q.hi)),
            mode: Some(quantizers[0].mode),
            saturate: quantizers.iter().any(|q| q.saturation().is_some()),
        }
    }

    /// An ideal sensor: [`QuantizerLanes::apply`] returns its input (and [`QuantizerLanes::level`] too).
    pub fn ideal() -> Self {
        let one = F::splat(1.0);
        QuantizerLanes { q: one, inv_q: one, lo: one, hi: one, mode: None, saturate: false }
    }

    /// `r`, with the lanes of `risky` replaced by the rounded true quotient `x / q`.
    #[inline(always)]
    fn exact(&self, x: F, r: F, risky: F::Mask) -> F {
        if !risky.any() {
            return r;
        }
        // About one sample in 5000 per lane: marked cold so that it does not shape the kernel's registers.
        crate::simd::cold_path();
        let (xs, qs, mut rs) = (x.to_array(), self.q.to_array(), r.to_array());
        for i in 0..L {
            if risky.get(i) {
                rs[i] = round_ties_even(xs[i] / qs[i]);
            }
        }
        F::from_array(rs)
    }

    /// The level index of `x` in `mode`.
    #[inline(always)]
    fn level_in(&self, x: F, mode: Mode) -> F {
        let v = x * self.inv_q;
        let r = (v + F::splat(MAGIC)) - F::splat(MAGIC);
        if mode == Mode::Round {
            return self.exact(x, r, !(v - r).abs().le(F::splat(NEAR_HALF)).and(v.abs().lt(F::splat(ROUND_LIMIT))));
        }
        let r = self.exact(x, r, !v.abs().lt(F::splat(MAGIC_LIMIT)));
        let level = r * self.q;
        match mode {
            Mode::Floor => r - F::ones(x.lt(level)),
            Mode::Ceil => r + F::ones(level.lt(x)),
            _ => F::select(F::splat(0.0).le(x), r - F::ones(x.lt(level)), r + F::ones(level.lt(x))),
        }
    }

    /// Lane-wise [`Quantizer::level`] (the input itself for an ideal sensor).
    #[inline(always)]
    pub fn level(&self, x: F) -> F {
        match self.mode {
            None => x,
            Some(mode) => self.level_in(x, mode),
        }
    }

    /// Whether the lanes round (mode round) without saturation ([`QuantizerLanes::apply_round`]).
    pub fn is_plain_round(&self) -> bool {
        self.mode == Some(Mode::Round) && !self.saturate
    }

    /// [`QuantizerLanes::apply`] where [`QuantizerLanes::is_plain_round`], without the dispatch on the mode.
    #[inline(always)]
    pub fn apply_round(&self, x: F) -> F {
        self.level_in(x, Mode::Round) * self.q
    }

    /// Lane-wise [`Quantizer::apply`] (the input itself for an ideal sensor).
    #[inline(always)]
    pub fn apply(&self, x: F) -> F {
        let Some(mode) = self.mode else { return x };
        let y = self.level_in(x, mode) * self.q;
        if self.saturate { F::select(y.lt(self.lo), self.lo, F::select(self.hi.lt(y), self.hi, y)) } else { y }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn quantizer(mode: Mode) -> Quantizer {
        Quantizer::new(5e-3 / 512.0, mode, None).unwrap()
    }

    #[test]
    fn round_breaks_ties_to_even() {
        let q = Quantizer::new(1.0, Mode::Round, None).unwrap();
        assert_eq!(q.apply(0.5), 0.0);
        assert_eq!(q.apply(1.5), 2.0);
        assert_eq!(q.apply(2.5), 2.0);
        assert_eq!(q.apply(-0.5), 0.0);
        assert_eq!(q.apply(-1.5), -2.0);
    }

    #[test]
    fn modes_on_a_negative_value() {
        let x = -2.3;
        let make = |m| Quantizer::new(1.0, m, None).unwrap().apply(x);
        assert_eq!(make(Mode::Round), -2.0);
        assert_eq!(make(Mode::Floor), -3.0);
        assert_eq!(make(Mode::Ceil), -2.0);
        assert_eq!(make(Mode::Trunc), -2.0);
    }

    #[test]
    fn huge_values_fall_back_to_library_rounding() {
        let q = Quantizer::new(1.0, Mode::Floor, None).unwrap();
        assert_eq!(q.apply(1e17 + 0.0), 1e17);
        assert_eq!(round_ties_even(4.5e15 + 0.5), (4.5e15f64 + 0.5).round_ties_even());
    }

    #[test]
    fn from_range_gives_paper_resolution() {
        let q = Quantizer::from_range(5e-3, 9, Mode::Round, None).unwrap();
        assert_eq!(q.q(), 5e-3 / 512.0);
        assert!((q.q() - 9.765_625e-6).abs() < 1e-20);
    }

    #[test]
    fn saturation_clamps() {
        let q = Quantizer::new(0.1, Mode::Round, Some((-1.0, 1.0))).unwrap();
        assert_eq!(q.apply(5.0), 1.0);
        assert_eq!(q.apply(-5.0), -1.0);
    }

    #[test]
    fn rejects_bad_parameters() {
        for q in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let err = Quantizer::new(q, Mode::Round, None).unwrap_err();
            assert!(err.to_string().starts_with("invalid q = "), "{err}");
        }
        assert!(Quantizer::new(1.0, Mode::Round, Some((1.0, -1.0))).is_err());
        assert!(Mode::parse("nearest").is_err());
        assert!(Quantizer::from_range(1.0, 63, Mode::Round, None).is_err());
    }

    #[test]
    fn round_mode_equals_the_rounded_true_quotient_next_to_every_half_level() {
        // x a few ulps around (n + 1/2) q: where x * (1/q) and x / q can round to different levels.
        let mut parted = 0;
        for q in [5e-3 / 512.0, 0.1, 0.37, 1e-9, 3.0, 7.7e-6] {
            let quantizer = Quantizer::new(q, Mode::Round, None).unwrap();
            for n in (-3000i64..3000).chain([1 << 20, -(1 << 30), 1 << 37, (1 << 38) + 5, 1 << 45]) {
                let half = (n as f64 + 0.5) * q;
                let mut x = half;
                for _ in 0..4 {
                    x = x.next_down();
                }
                for _ in 0..9 {
                    let want = (x / q).round_ties_even();
                    parted += usize::from((x * (1.0 / q)).round_ties_even() != want);
                    assert_eq!(quantizer.level(x), want, "q = {q:e}, x = {x:e}");
                    x = x.next_up();
                }
            }
        }
        assert!(parted > 0, "the test must reach values where the fast quotient alone rounds wrongly");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn round_error_is_at_most_half_a_step(x in -1.0f64..1.0) {
            let q = quantizer(Mode::Round);
            prop_assert!((q.apply(x) - x).abs() <= q.q() / 2.0 * (1.0 + 1e-12));
        }

        #[test]
        fn floor_is_below_by_less_than_a_step(x in -1.0f64..1.0) {
            let q = quantizer(Mode::Floor);
            let d = x - q.apply(x);
            prop_assert!(d >= 0.0 && d < q.q() * (1.0 + 1e-12));
        }

        #[test]
        fn level_matches_library_rounding_off_the_levels(x in -1e3f64..1e3, mode in 0usize..4) {
            let m = [Mode::Round, Mode::Floor, Mode::Ceil, Mode::Trunc][mode];
            let q = Quantizer::new(0.37, m, None).unwrap();
            let v = x / 0.37;
            prop_assume!((v - v.round()).abs() > 1e-9 || m == Mode::Round);
            let want = match m { Mode::Round => v.round_ties_even(), Mode::Floor => v.floor(), Mode::Ceil => v.ceil(), Mode::Trunc => v.trunc() };
            prop_assert_eq!(q.level(x), want);
        }

        #[test]
        fn idempotent(x in -1.0f64..1.0, mode in 0usize..4) {
            let m = [Mode::Round, Mode::Floor, Mode::Ceil, Mode::Trunc][mode];
            let q = Quantizer::new(0.25, m, None).unwrap();
            prop_assert_eq!(q.apply(q.apply(x)), q.apply(x));
        }

        #[test]
        fn monotone(x in -1.0f64..1.0, dx in 0.0f64..0.1, mode in 0usize..4) {
            let m = [Mode::Round, Mode::Floor, Mode::Ceil, Mode::Trunc][mode];
            let q = quantizer(m);
            prop_assert!(q.apply(x) <= q.apply(x + dx));
        }
    }
}
