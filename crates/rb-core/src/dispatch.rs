//! A run or a batch dispatched to the kernel ([`crate::closed_loop`]) of its plant and controller size class and
//! of the instruction-set level chosen ([`crate::isa`]).
//!
//! Every `(NP, NC)` size class has a module of its own holding its kernels. The compiler places a generic
//! function's instances in a codegen unit of the module that defines the function, so with one module per class
//! a release build optimizes the twelve classes in parallel (one codegen unit each) rather than all in one unit
//! on one core. The code of every class is the same text ([`class_kernels`]).

use crate::closed_loop::{KernelKey, Metrics, Recorder, Scenario, Trajectory, kernel};
use crate::error::{Error, Result};
use crate::isa::Isa;
use crate::simd::Lanes;
use std::sync::atomic::AtomicBool;

/// Lane width of the batched kernel.
pub const LANES: usize = 8;

/// Lane width of the small batches, where there are registers narrower than a batch ([`SMALL_BATCHES`]): a batch
/// of at most this many scenarios runs in them, and a sweep with fewer batches than threads splits its batches
/// to this width so that every core has work.
pub const SMALL_LANES: usize = 4;

/// Whether batches of [`SMALL_LANES`] run in registers of their own: on x86-64 at every level, one AVX2
/// register (AVX-512, AVX2) or two SSE2 registers (baseline) instead of a batch's full width. On two cores two
/// 4-lane batches beat one 8-lane batch on one (measured in `benches/targets.rs`).
pub const SMALL_BATCHES: bool = cfg!(target_arch = "x86_64");

/// Why a build without the baseline kernels never reaches them.
#[cfg(not(rb_baseline_kernels))]
const NO_BASELINE: &str = "Isa::available: this build has no baseline kernels (build.rs)";

/// The kernel of the lanes' key (basic or extended triggers) on the lane type `F`.
#[inline(always)]
fn by_key<const NP: usize, const NC: usize, const L: usize, R: Recorder, F: Lanes<L>>(
    lanes: &[&Scenario; L],
    rec: &mut R,
    stop: &AtomicBool,
) -> Result<[Metrics; L]> {
    if lanes[0].kernel_key().extended {
        kernel::<NP, NC, L, true, R, F>(lanes, rec, stop)
    } else {
        kernel::<NP, NC, L, false, R, F>(lanes, rec, stop)
    }
}

/// Why a build without the AVX2 batches of eight lanes never reaches them.
#[cfg(all(target_arch = "x86_64", not(rb_avx2_batches)))]
const NO_AVX2_BATCHES: &str = "wide_batches: this build runs AVX2 batches as batches of four lanes (build.rs)";

/// Whether batches of [`LANES`] on `isa` have a kernel in this build. The release wheels have one on every level;
/// a source build leaves out the AVX2 batch of eight lanes (two registers per value, 45 % of a size class's code;
/// crates/rb-core/build.rs): it runs them as batches of [`SMALL_LANES`] in one register, the same bits.
pub const fn wide_batches(isa: Isa) -> bool {
    match isa {
        Isa::Baseline => true,
        Isa::Avx2 => cfg!(rb_avx2_batches),
        Isa::Avx512 => cfg!(rb_avx512_batches) || cfg!(rb_avx2_batches),
    }
}

/// The kernels of the size class `(NP, NC)` (constants of the module this expands in).
macro_rules! class_kernels {
    () => {
        use super::*;
        #[cfg(target_arch = "x86_64")]
        use crate::simd::x86;

        /// [`by_key`] compiled for AVX-512 (F, DQ, VL, BW) with AVX2 and FMA.
        #[cfg(all(target_arch = "x86_64", rb_avx512_batches))]
        #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx512bw,avx2,fma")]
        fn on_avx512<const L: usize, R: Recorder, F: Lanes<L>>(
            lanes: &[&Scenario; L],
            rec: &mut R,
            stop: &AtomicBool,
        ) -> Result<[Metrics; L]> {
            by_key::<NP, NC, L, R, F>(lanes, rec, stop)
        }

        /// [`by_key`] compiled for AVX2 and FMA.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        fn on_avx2<const L: usize, R: Recorder, F: Lanes<L>>(
            lanes: &[&Scenario; L],
            rec: &mut R,
            stop: &AtomicBool,
        ) -> Result<[Metrics; L]> {
            by_key::<NP, NC, L, R, F>(lanes, rec, stop)
        }

        /// One run compiled for `isa` (which the CPU must have and the build compiled): scalars, with the matrix products four rows per
        /// AVX register where the CPU has AVX2 (on AVX-512 CPUs too: these kernels use 256-bit registers only, and
        /// one compiled copy fewer keeps the source build short).
        pub(super) fn single(
            isa: Isa,
            s: &Scenario,
            mut rec: Option<&mut Trajectory>,
            stop: &AtomicBool,
        ) -> Result<Metrics> {
            debug_assert!(isa.available());
            let lanes = [s];
            let rec = &mut rec;
            let m = match isa {
                // SAFETY: every caller passes a level the CPU has (`Isa::check`ed); AVX-512 includes AVX2 and FMA.
                #[cfg(target_arch = "x86_64")]
                Isa::Avx512 | Isa::Avx2 => unsafe { on_avx2::<1, _, x86::Avx1>(&lanes, rec, stop) },
                #[cfg(rb_baseline_kernels)]
                _ => by_key::<NP, NC, 1, _, f64>(&lanes, rec, stop),
                #[cfg(not(rb_baseline_kernels))]
                Isa::Baseline => unreachable!("{NO_BASELINE}"),
            }?;
            Ok(m[0])
        }

        /// One batch on the lane type of `isa` (which the CPU must have and the build compiled): AVX-512, AVX2 or
        /// SSE2 registers on x86-64, plain arrays elsewhere.
        // A build for an AVX2 machine without AVX-512 has no kernel of eight lanes to call (build.rs, [`wide_batches`]).
        #[cfg_attr(
            all(target_arch = "x86_64", not(any(rb_avx2_batches, rb_avx512_batches, rb_baseline_kernels))),
            expect(unused_variables)
        )]
        pub(super) fn batch(isa: Isa, lanes: &[&Scenario; LANES], stop: &AtomicBool) -> Result<[Metrics; LANES]> {
            debug_assert!(isa.available());
            match isa {
                // SAFETY: every caller passes a level the CPU has (`Isa::check`ed); the AVX-512 lanes are built
                // only in there.
                #[cfg(all(target_arch = "x86_64", rb_avx512_batches))]
                Isa::Avx512 => unsafe { on_avx512::<LANES, (), x86::Avx512>(lanes, &mut (), stop) },
                // SAFETY: as above, for AVX2 (which AVX-512 includes: a build without the AVX-512 batches,
                // build.rs).
                #[cfg(all(target_arch = "x86_64", rb_avx2_batches, not(rb_avx512_batches)))]
                Isa::Avx512 | Isa::Avx2 => unsafe { on_avx2::<LANES, (), x86::Avx2>(lanes, &mut (), stop) },
                // SAFETY: as above, for AVX2.
                #[cfg(all(target_arch = "x86_64", rb_avx2_batches, rb_avx512_batches))]
                Isa::Avx2 => unsafe { on_avx2::<LANES, (), x86::Avx2>(lanes, &mut (), stop) },
                #[cfg(all(target_arch = "x86_64", not(rb_avx2_batches), not(rb_avx512_batches)))]
                Isa::Avx512 | Isa::Avx2 => unreachable!("{NO_AVX2_BATCHES}"),
                #[cfg(all(target_arch = "x86_64", not(rb_avx2_batches), rb_avx512_batches))]
                Isa::Avx2 => unreachable!("{NO_AVX2_BATCHES}"),
                #[cfg(all(target_arch = "x86_64", rb_baseline_kernels))]
                _ => by_key::<NP, NC, LANES, (), x86::Sse2>(lanes, &mut (), stop),
                #[cfg(not(rb_baseline_kernels))]
                Isa::Baseline => unreachable!("{NO_BASELINE}"),
                #[cfg(not(target_arch = "x86_64"))]
                _ => by_key::<NP, NC, LANES, (), crate::simd::V<LANES>>(lanes, &mut (), stop),
            }
        }

        /// One small batch compiled for `isa` (which the CPU must have).
        #[cfg(target_arch = "x86_64")]
        pub(super) fn small_batch(
            isa: Isa,
            lanes: &[&Scenario; SMALL_LANES],
            stop: &AtomicBool,
        ) -> Result<[Metrics; SMALL_LANES]> {
            debug_assert!(isa.available());
            match isa {
                // SAFETY: called only with `isa` checked (`Isa::check`); AVX-512 includes AVX2 and FMA. One AVX2
                // register holds the four lanes on either level (one compiled copy).
                Isa::Avx512 | Isa::Avx2 => unsafe { on_avx2::<SMALL_LANES, (), x86::Avx2x4>(lanes, &mut (), stop) },
                #[cfg(rb_baseline_kernels)]
                Isa::Baseline => by_key::<NP, NC, SMALL_LANES, (), x86::Sse2x4>(lanes, &mut (), stop),
                #[cfg(not(rb_baseline_kernels))]
                Isa::Baseline => unreachable!("{NO_BASELINE}"),
            }
        }
    };
}

/// One module per size class, and `by_size!` dispatching a [`KernelKey`] to a function of its class's module.
macro_rules! size_classes {
    ($(($np:literal, $nc:literal) => $class:ident),+ $(,)?) => {
        $(
            #[doc = concat!("The kernels of plants of at most ", $np, " and controllers of at most ", $nc, " states.")]
            mod $class {
                const NP: usize = $np;
                const NC: usize = $nc;
                class_kernels!();
            }
        )+

        /// The function `$f` of the size class of `$key`.
        macro_rules! by_size {
            ($key:expr, $f:ident, $args:tt) => {
                match ($key.plant_order, $key.controller_order) {
                    $(($np, $nc) => $class::$f $args,)+
                    _ => unreachable!("DiscreteLoop::new bounds the orders"),
                }
            };
        }
    };
}

size_classes! {
    (2, 4) => p2_c4,
    (2, 8) => p2_c8,
    (2, 16) => p2_c16,
    (4, 4) => p4_c4,
    (4, 8) => p4_c8,
    (4, 16) => p4_c16,
    (8, 4) => p8_c4,
    (8, 8) => p8_c8,
    (8, 16) => p8_c16,
    // Plants of 9-16 states (three or four modes) with the controllers that come with them.
    (16, 4) => p16_c4,
    (16, 8) => p16_c8,
    (16, 16) => p16_c16,
}

/// Simulates one scenario; stores the trajectory when `record` is set. A diverging loop is an
/// [`Error::Divergence`]. `stop` is polled and ends the run with [`Error::Interrupted`].
pub fn simulate(s: &Scenario, record: bool, stop: &AtomicBool) -> Result<(Metrics, Option<Trajectory>)> {
    simulate_on(Isa::selected(), s, record, stop)
}

/// [`simulate`] on the kernel compiled for `isa` (an error if this CPU lacks it); the results are the same bits
/// on every level.
pub fn simulate_on(isa: Isa, s: &Scenario, record: bool, stop: &AtomicBool) -> Result<(Metrics, Option<Trajectory>)> {
    let isa = isa.check()?;
    s.validate()?;
    let key: KernelKey = s.kernel_key();
    let mut traj = if record { Some(Trajectory::try_with_capacity(s.n_steps)?) } else { None };
    let metrics = by_size!(key, single, (isa, s, traj.as_mut(), stop))?;
    match metrics.divergence {
        Some(d) => Err(d.error()),
        None => Ok((metrics, traj)),
    }
}

/// Runs up to [`LANES`] scenarios of the same [`KernelKey`] side by side with the batched (SIMD) kernel (in
/// [`SMALL_LANES`] where there are [`SMALL_BATCHES`] and the batch fits, or the build has no kernel for
/// [`LANES`] on `isa`, [`wide_batches`]) and returns their metrics; results equal [`simulate`] run by run. Unused
/// lanes repeat the first scenario.
pub fn simulate_batch(batch: &[&Scenario], stop: &AtomicBool) -> Result<Vec<Metrics>> {
    simulate_batch_on(Isa::selected(), batch, stop)
}

/// [`simulate_batch`] on the kernel compiled for `isa` (an error if this CPU lacks it); the results are the same
/// bits on every level.
pub fn simulate_batch_on(isa: Isa, batch: &[&Scenario], stop: &AtomicBool) -> Result<Vec<Metrics>> {
    let isa = isa.check()?;
    let first = *batch.first().ok_or_else(|| Error::invalid("batch", "empty", "needs at least one scenario"))?;
    let key = first.kernel_key();
    for s in batch {
        s.validate()?;
        if s.kernel_key() != key {
            return Err(Error::invalid(
                "batch",
                "mixed kernel keys",
                "all scenarios of a batch must share a kernel key",
            ));
        }
    }
    #[cfg(target_arch = "x86_64")]
    if SMALL_BATCHES && (batch.len() <= SMALL_LANES || !wide_batches(isa)) {
        let mut metrics = Vec::with_capacity(batch.len());
        for part in batch.chunks(SMALL_LANES) {
            let lanes: [&Scenario; SMALL_LANES] = std::array::from_fn(|l| *part.get(l).unwrap_or(&first));
            metrics.extend_from_slice(&by_size!(key, small_batch, (isa, &lanes, stop))?[..part.len()]);
        }
        return Ok(metrics);
    }
    let lanes: [&Scenario; LANES] = std::array::from_fn(|l| *batch.get(l).unwrap_or(&first));
    let metrics = by_size!(key, batch, (isa, &lanes, stop))?;
    Ok(metrics[..batch.len().min(LANES)].to_vec())
}
