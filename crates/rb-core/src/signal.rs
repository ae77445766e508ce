//! Reference and disturbance signals, evaluated at the sample instants `t_k = k ts`.
//!
//! A sum of sines is advanced by rotating each phasor `(sin θ_k, cos θ_k)` by `ω ts` per sample and re-anchored
//! exactly (`sin(ω t_k + φ)` from the library) every [`RESYNC`] samples, which keeps the error below 1e-12
//! relative without a `sin` call per sample.

use crate::error::{Error, Result, finite};
use crate::simd::{Lanes, V};
use std::sync::Arc;

/// Samples between exact re-anchoring of the sine phasors.
pub const RESYNC: usize = 256;

/// `amplitude * sin(omega t + phase)` (m, rad/s, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine {
    /// Amplitude.
    pub amplitude: f64,
    /// Angular frequency in rad/s.
    pub omega: f64,
    /// Phase in rad.
    pub phase: f64,
}

/// A signal defined at every sample.
#[derive(Debug, Clone, PartialEq)]
pub enum Signal {
    /// Identically zero.
    Zero,
    /// A sum of sines (one entry: a sine).
    Sines(Vec<Sine>),
    /// Arbitrary samples, one per step (at least as many as the run has steps).
    Samples(Arc<[f64]>),
}

impl Signal {
    /// Checks finiteness and, for sampled signals, that `n_steps` samples are present.
    pub fn validate(&self, name: &str, n_steps: usize) -> Result<()> {
        match self {
            Signal::Zero => Ok(()),
            Signal::Sines(sines) => {
                for s in sines {
                    finite(&format!("{name} amplitude"), s.amplitude)?;
                    finite(&format!("{name} omega"), s.omega)?;
                    finite(&format!("{name} phase"), s.phase)?;
                }
                Ok(())
            }
            Signal::Samples(x) => {
                if x.len() < n_steps {
                    return Err(Error::invalid(
                        name,
                        format!("{} samples", x.len()),
                        format!("a sampled signal needs one sample per step: at least {n_steps}"),
                    ));
                }
                match x.iter().find(|v| !v.is_finite()) {
                    Some(v) => Err(Error::invalid(name, v, "samples must be finite")),
                    None => Ok(()),
                }
            }
        }
    }

    /// An upper bound of `|signal(t)|`.
    pub fn peak(&self) -> f64 {
        match self {
            Signal::Zero => 0.0,
            Signal::Sines(s) => s.iter().map(|s| s.amplitude.abs()).sum(),
            Signal::Samples(x) => x.iter().fold(0.0, |m, v| m.max(v.abs())),
        }
    }

    /// The value at sample `k` (direct evaluation; the kernels use [`SignalLanes`]); 0 past the samples.
    pub fn at(&self, k: usize, ts: f64) -> f64 {
        match self {
            Signal::Zero => 0.0,
            Signal::Sines(s) => s.iter().map(|s| s.amplitude * (s.omega * (k as f64 * ts) + s.phase).sin()).sum(),
            Signal::Samples(x) => x.get(k).copied().unwrap_or(0.0),
        }
    }

    fn sines(&self) -> &[Sine] {
        match self {
            Signal::Sines(s) => s,
            _ => &[],
        }
    }
}

/// One sine component across lanes.
#[derive(Debug, Clone)]
struct SineLanes<const L: usize, F: Lanes<L>> {
    amplitude: F,
    omega: [f64; L],
    phase: [f64; L],
    cos_step: F,
    sin_step: F,
    sin: F,
    cos: F,
}

impl<const L: usize, F: Lanes<L>> SineLanes<L, F> {
    /// `acc + a sin θ_k`; rotates the phasor to `θ_k+1`.
    #[inline(always)]
    fn advance(&mut self, acc: F) -> F {
        let out = acc + self.amplitude * self.sin;
        let sin = self.sin * self.cos_step + self.cos * self.sin_step;
        self.cos = self.cos * self.cos_step - self.sin * self.sin_step;
        self.sin = sin;
        out
    }
}

/// What a [`SignalLanes`] evaluates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Zero,
    OneSine,
    Sines,
    Samples,
}

/// The signals of `L` independent runs, advanced together one sample at a time.
#[derive(Debug, Clone)]
pub struct SignalLanes<const L: usize, F: Lanes<L> = V<L>> {
    /// One dispatch per sample on what the lanes hold.
    kind: Kind,
    /// The first sine component (zero amplitude if none), kept inline so that its phasor can stay in registers.
    first: SineLanes<L, F>,
    /// The further components.
    rest: Vec<SineLanes<L, F>>,
    /// The lanes' samples (empty unless every lane is sampled).
    samples: [Arc<[f64]>; L],
    ts: f64,
}

impl<const L: usize, F: Lanes<L>> SignalLanes<L, F> {
    /// Lanes of `signals` (one per lane, all sines or all sampled or zero; shorter sums are padded with zero
    /// amplitude), sampled every `ts` seconds.
    pub fn new(signals: [&Signal; L], ts: f64) -> Self {
        let sampled = signals.iter().all(|s| matches!(s, Signal::Samples(_)));
        let samples = std::array::from_fn(|i| match signals[i] {
            Signal::Samples(x) if sampled => Arc::clone(x),
            _ => Arc::from([]),
        });
        let count = signals.iter().map(|s| s.sines().len()).max().unwrap_or(0);
        let component = |c: usize| {
            let pick =
                |f: fn(&Sine) -> f64| -> [f64; L] { std::array::from_fn(|i| signals[i].sines().get(c).map_or(0.0, f)) };
            let omega = pick(|s| s.omega);
            SineLanes {
                amplitude: F::from_array(pick(|s| s.amplitude)),
                omega,
                phase: pick(|s| s.phase),
                cos_step: F::from_array(omega.map(|w| (w * ts).cos())),
                sin_step: F::from_array(omega.map(|w| (w * ts).sin())),
                sin: F::splat(0.0),
                cos: F::splat(1.0),
            }
        };
        let kind = match (sampled, count) {
            (true, _) => Kind::Samples,
            (false, 0) => Kind::Zero,
            (false, 1) => Kind::OneSine,
            _ => Kind::Sines,
        };
        let mut lanes =
            SignalLanes { kind, first: component(0), rest: (1..count).map(component).collect(), samples, ts };
        lanes.resync(0);
        lanes
    }

    /// Re-anchors the phasors exactly at sample `k`.
    pub fn resync(&mut self, k: usize) {
        if !matches!(self.kind, Kind::OneSine | Kind::Sines) {
            return;
        }
        let t = k as f64 * self.ts;
        for s in std::iter::once(&mut self.first).chain(&mut self.rest) {
            let theta: [f64; L] = std::array::from_fn(|i| s.omega[i] * t + s.phase[i]);
            // Lanes of one angle (a sweep over anything but the reference) share one library call.
            let mut sin_cos = [(0.0, 1.0); L];
            for i in 0..L {
                sin_cos[i] = match (0..i).find(|&j| theta[j].to_bits() == theta[i].to_bits()) {
                    Some(j) => sin_cos[j],
                    None => (theta[i].sin(), theta[i].cos()),
                };
            }
            s.sin = F::from_array(sin_cos.map(|v| v.0));
            s.cos = F::from_array(sin_cos.map(|v| v.1));
        }
    }

    /// Whether every lane holds one sine ([`SignalLanes::next_sine`]).
    pub fn is_one_sine(&self) -> bool {
        self.kind == Kind::OneSine
    }

    /// Whether every lane holds zero.
    pub fn is_zero(&self) -> bool {
        self.kind == Kind::Zero
    }

    /// [`SignalLanes::next`] where every lane holds one sine, without the dispatch on the kind.
    #[inline(always)]
    pub fn next_sine(&mut self) -> F {
        self.first.advance(F::splat(0.0))
    }

    /// The value at sample `k`; advances the phasors to `k + 1` (call with consecutive `k`).
    #[inline(always)]
    pub fn next(&mut self, k: usize) -> F {
        match self.kind {
            Kind::Zero => F::splat(0.0),
            Kind::OneSine => self.next_sine(),
            Kind::Sines => {
                let mut acc = self.first.advance(F::splat(0.0));
                for s in &mut self.rest {
                    acc = s.advance(acc);
                }
                acc
            }
            // A lane past its own end (shorter run in a batch) reads 0; its samples are no longer used.
            Kind::Samples => F::from_array(std::array::from_fn(|i| self.samples[i].get(k).copied().unwrap_or(0.0))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn multisine_tracks_library_sine_over_a_long_run() {
        let sig = Signal::Sines(vec![
            Sine { amplitude: 5e-3, omega: 31.4, phase: 0.3 },
            Sine { amplitude: 5e-3 / 3.0, omega: 157.0, phase: -1.0 },
        ]);
        let ts = 1e-4;
        let mut lanes = SignalLanes::<1>::new([&sig], ts);
        let mut worst: f64 = 0.0;
        for k in 0..200_000 {
            if k % RESYNC == 0 {
                lanes.resync(k);
            }
            worst = worst.max((lanes.next(k).0[0] - sig.at(k, ts)).abs());
        }
        assert!(worst < 1e-12 * sig.peak(), "worst {worst:e}");
    }

    #[test]
    fn sampled_signal_needs_enough_samples() {
        let sig = Signal::Samples(Arc::from(vec![0.0; 10]));
        assert!(sig.validate("reference", 10).is_ok());
        let err = sig.validate("reference", 11).unwrap_err();
        assert!(err.to_string().contains("at least 11"), "{err}");
    }

    #[test]
    fn lanes_pad_shorter_sums() {
        let one = Signal::Sines(vec![Sine { amplitude: 1.0, omega: 10.0, phase: 0.0 }]);
        let zero = Signal::Sines(vec![]);
        let mut lanes = SignalLanes::<2>::new([&one, &zero], 1e-3);
        lanes.next(0);
        let v = lanes.next(1);
        assert!((v.0[0] - (0.01f64).sin()).abs() < 1e-16);
        assert_eq!(v.0[1], 0.0);
    }
}
