//! Which kernels to compile. Every build has the AVX2 single runs and batches of four lanes. The kernels of the
//! x86-64 baseline (single runs in SSE2 scalars, batches of eight and four lanes in four and two `xmm` registers),
//! the AVX-512 batches and the AVX2 batches of eight lanes (two `ymm` registers per value) are a large part of the
//! crate's compile time, so a build for the machine it runs on (host = target, e.g. `pip install .`) compiles
//! them only where that CPU would gain from them: the baseline kernels on a CPU without AVX2 and FMA, the AVX-512
//! batches on one with AVX-512 (F, DQ, VL, BW), the AVX2 batches of eight lanes never (batches of four run their
//! lanes at 0.87-1.0x the speed, docs/performance.md). Without them an AVX-512 batch runs on the AVX2 batch, an
//! AVX2 batch of eight as two of four, with the same numbers (every kernel gives the same bits), and the
//! baseline level is not there to choose (`RESETBAND_ISA=baseline` falls back with a warning, `rb_core::isa::Isa::available`).
//! The feature `every-isa` (the release wheels) and cross builds compile all.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(rb_baseline_kernels)");
    println!("cargo::rustc-check-cfg=cfg(rb_avx512_batches)");
    println!("cargo::rustc-check-cfg=cfg(rb_avx2_batches)");
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-env-changed=CARGO_FEATURE_EVERY_ISA");
    let every = std::env::var_os("CARGO_FEATURE_EVERY_ISA").is_some()
        || std::env::var("HOST").ok() != std::env::var("TARGET").ok()
        || std::env::var("CARGO_CFG_TARGET_ARCH").as_deref() != Ok("x86_64");
    let (baseline, avx512) = if every { (true, true) } else { host() };
    if baseline {
        println!("cargo::rustc-cfg=rb_baseline_kernels");
    }
    if avx512 {
        println!("cargo::rustc-cfg=rb_avx512_batches");
    }
    if every {
        println!("cargo::rustc-cfg=rb_avx2_batches");
    }
}

/// `(baseline kernels, AVX-512 batches)` for this x86-64 machine.
#[cfg(target_arch = "x86_64")]
fn host() -> (bool, bool) {
    use std::is_x86_feature_detected as has;
    let avx2 = has!("avx2") && has!("fma");
    let avx512 = has!("avx512f") && has!("avx512dq") && has!("avx512vl") && has!("avx512bw");
    (!avx2, avx512 && avx2)
}

/// Not reached: a build script for a non-x86-64 host targets it only in cross builds, which compile every kernel.
#[cfg(not(target_arch = "x86_64"))]
fn host() -> (bool, bool) {
    (true, true)
}
