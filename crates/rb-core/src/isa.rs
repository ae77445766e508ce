//! The instruction sets the kernels are compiled for, chosen at run time.
//!
//! Every kernel is one generic source compiled three times: for the baseline x86-64 target, for AVX2 + FMA and
//! for AVX-512 (F, DQ, VL, BW). Rust never contracts `a * b + c` into an FMA, so the three give the same bits;
//! they differ only in speed. The fastest path the CPU has runs, unless `RESETBAND_ISA` (`avx512`, `avx2` or
//! `baseline`, read once per process) asks for another; a request the CPU (or a source build without that path's
//! kernels, crates/rb-core/build.rs) cannot honour falls back to the best path below it, with a warning
//! ([`warning`]).

use crate::error::{Error, Result};
use std::sync::OnceLock;

/// An instruction-set level of the kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Isa {
    /// The x86-64 baseline (SSE2), and every other architecture.
    Baseline,
    /// AVX2 and FMA.
    Avx2,
    /// AVX-512 F, DQ, VL and BW.
    Avx512,
}

impl Isa {
    /// Every level, lowest first.
    pub const ALL: [Isa; 3] = [Isa::Baseline, Isa::Avx2, Isa::Avx512];

    /// The name `RESETBAND_ISA` takes.
    pub fn name(self) -> &'static str {
        match self {
            Isa::Baseline => "baseline",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }

    /// Parses `baseline`, `avx2` or `avx512`.
    pub fn parse(name: &str) -> Result<Self> {
        Isa::ALL.into_iter().find(|i| i.name() == name).ok_or_else(|| {
            Error::invalid("RESETBAND_ISA", format!("{name:?}"), "must be 'avx512', 'avx2' or 'baseline'")
        })
    }

    /// Whether this build has the level's kernels: all but the baseline's always; the baseline's where the
    /// feature `every-isa` asks for them, in cross builds, and where the build's CPU lacks AVX2 (build.rs).
    pub fn compiled(self) -> bool {
        self != Isa::Baseline || cfg!(rb_baseline_kernels)
    }

    /// Whether the kernels of the level run here: this build has them ([`Isa::compiled`]) and this CPU has the
    /// instructions.
    pub fn available(self) -> bool {
        self.compiled() && self.on_cpu()
    }

    /// Whether this CPU has the level's instructions.
    fn on_cpu(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                Isa::Avx2.on_cpu()
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx512bw")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The best level this CPU runs.
    pub fn detected() -> Self {
        Isa::ALL.into_iter().rev().find(|i| i.available()).unwrap_or(Isa::Baseline)
    }

    /// The level the kernels run: `RESETBAND_ISA` if set and available, else [`Isa::detected`].
    pub fn selected() -> Self {
        selection().0
    }

    /// `Ok(self)` if the level's kernels run here, else an error naming it and why not.
    pub fn check(self) -> Result<Self> {
        if self.available() { Ok(self) } else { Err(Error::invalid("isa", self.name(), self.missing())) }
    }

    /// Why the level's kernels do not run here.
    fn missing(self) -> &'static str {
        if self.compiled() {
            "this CPU lacks the instructions of that kernel path"
        } else {
            "this build lacks the kernels of that path (a source build compiles those of its own CPU; the feature \
             every-isa compiles all)"
        }
    }
}

/// The level for a requested name (`RESETBAND_ISA`'s text, None if unset) on a CPU whose best level is
/// `detected` and where `available` says which levels run: the request if it runs, else the best level below it
/// (`detected` if none is, or if the name is unknown), with a warning when the request was not honoured.
pub fn choose(requested: Option<&str>, detected: Isa, available: impl Fn(Isa) -> bool) -> (Isa, Option<String>) {
    let Some(text) = requested.map(str::trim).filter(|t| !t.is_empty()) else {
        return (detected, None);
    };
    match Isa::parse(&text.to_ascii_lowercase()) {
        Ok(isa) if available(isa) => (isa, None),
        Ok(isa) => {
            let below = Isa::ALL.into_iter().rev().find(|&i| i < isa && available(i)).unwrap_or(detected);
            let (lacks, what) = if isa.compiled() { ("this CPU", "instructions") } else { ("this build", "kernels") };
            let why = format!(
                "RESETBAND_ISA = {text:?}: {lacks} lacks the {} {what}; resetband's kernels use {}",
                isa.name(),
                below.name()
            );
            (below, Some(why))
        }
        Err(_) => (
            detected,
            Some(format!(
                "RESETBAND_ISA = {text:?} is not one of 'avx512', 'avx2', 'baseline'; resetband's kernels use {}",
                detected.name()
            )),
        ),
    }
}

fn selection() -> &'static (Isa, Option<String>) {
    static SELECTION: OnceLock<(Isa, Option<String>)> = OnceLock::new();
    SELECTION.get_or_init(|| choose(std::env::var("RESETBAND_ISA").ok().as_deref(), Isa::detected(), Isa::available))
}

/// Why the kernels do not run the level `RESETBAND_ISA` asks for (None when they do or it is unset).
pub fn warning() -> Option<&'static str> {
    selection().1.as_deref()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_the_cpu_honours_is_taken_as_given() {
        let all = |_: Isa| true;
        assert_eq!(choose(None, Isa::Avx512, all), (Isa::Avx512, None));
        assert_eq!(choose(Some(""), Isa::Avx2, all), (Isa::Avx2, None));
        assert_eq!(choose(Some("baseline"), Isa::Avx512, all), (Isa::Baseline, None));
        assert_eq!(choose(Some(" AVX2 "), Isa::Avx512, all), (Isa::Avx2, None));
    }

    #[test]
    fn a_request_the_cpu_cannot_honour_falls_back_below_with_a_warning() {
        let up_to_avx2 = |i: Isa| i <= Isa::Avx2;
        let (isa, why) = choose(Some("avx512"), Isa::Avx2, up_to_avx2);
        assert_eq!(isa, Isa::Avx2);
        assert!(why.unwrap().contains("lacks the avx512 instructions"));
        let (isa, why) = choose(Some("avx2"), Isa::Baseline, |i| i == Isa::Baseline);
        assert_eq!(isa, Isa::Baseline);
        assert!(why.is_some());
        let (isa, why) = choose(Some("sse9"), Isa::Avx2, up_to_avx2);
        assert_eq!(isa, Isa::Avx2);
        assert!(why.unwrap().contains("is not one of"));
    }

    #[test]
    fn a_level_this_build_lacks_falls_back_with_a_warning_naming_the_build() {
        if Isa::Baseline.compiled() {
            eprintln!("skipped: this build has the baseline kernels");
            return;
        }
        assert!(!Isa::Baseline.available());
        let (isa, why) = choose(Some("baseline"), Isa::Avx2, Isa::available);
        assert_eq!(isa, Isa::Avx2);
        assert!(why.unwrap().contains("this build lacks the baseline kernels"));
        assert!(Isa::Baseline.check().unwrap_err().to_string().contains("every-isa"));
    }

    #[test]
    fn names_round_trip() {
        for isa in Isa::ALL {
            assert_eq!(Isa::parse(isa.name()).unwrap(), isa);
        }
        assert!(Isa::parse("avx").is_err());
        assert!(Isa::detected().available());
    }
}
