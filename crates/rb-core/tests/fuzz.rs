//! Property-based fuzzing of the public constructors and of short simulations with arbitrary parameters and
//! signals: nothing may panic or hang (every run is bounded in steps); each call returns a clean error or
//! finite metrics. The case count is `PROPTEST_CASES` (default 256 here; run with e.g. 100000 to fuzz harder).

use proptest::prelude::*;
use rb_core::closed_loop::{DiscreteLoop, Scenario, simulate, simulate_batch};
use rb_core::lti::ContinuousSs;
use rb_core::quantizer::{Mode, Quantizer};
use rb_core::reset::{Law, Schedule};
use rb_core::signal::{Signal, Sine};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Outcome counts of `short_simulations_never_panic`: rejected at construction, simulated to the end, clean
/// error (divergence or invalid scenario); printed every 2000 cases (`cargo test -- --nocapture`).
static OUTCOMES: [AtomicUsize; 3] = [AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0)];

fn count(outcome: usize) {
    OUTCOMES[outcome].fetch_add(1, Ordering::Relaxed);
    let n: usize = OUTCOMES.iter().map(|c| c.load(Ordering::Relaxed)).sum();
    if n.is_multiple_of(2000) {
        let [a, b, c] = &OUTCOMES;
        eprintln!(
            "fuzz: {n} cases: {} rejected by a constructor, {} simulated to the end, {} clean errors",
            a.load(Ordering::Relaxed),
            b.load(Ordering::Relaxed),
            c.load(Ordering::Relaxed)
        );
    }
}

/// Any f64, weighted towards the awkward ones.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -1e3f64..1e3,
        1 => prop::num::f64::ANY,
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(-1e300),
        1 => Just(1e-300),
    ]
}

/// Mostly plausible values with a few wild ones, so that most cases get past the constructors and simulate.
fn mostly(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![18 => lo..hi, 1 => wild()]
}

fn plausible_matrix(n: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>, f64)> {
    let e = || mostly(-50.0, 50.0);
    (prop::collection::vec(e(), n * n), prop::collection::vec(e(), n), prop::collection::vec(e(), n), e())
}

fn plausible_signal() -> impl Strategy<Value = Signal> {
    prop_oneof![
        1 => Just(Signal::Zero),
        4 => prop::collection::vec((mostly(-1.0, 1.0), mostly(0.1, 1e3), mostly(-3.0, 3.0)), 0..3).prop_map(|v| {
            Signal::Sines(v.into_iter().map(|(amplitude, omega, phase)| Sine { amplitude, omega, phase }).collect())
        }),
        1 => prop::collection::vec(mostly(-1.0, 1.0), 0..400).prop_map(|v| Signal::Samples(Arc::from(v))),
    ]
}

fn matrix(n: usize) -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>, f64)> {
    (prop::collection::vec(wild(), n * n), prop::collection::vec(wild(), n), prop::collection::vec(wild(), n), wild())
}

fn law() -> impl Strategy<Value = Law> {
    prop_oneof![Just(Law::NoReset), Just(Law::ZeroCrossing), mostly(0.0, 1.0).prop_map(Law::Band)]
}

fn mode() -> impl Strategy<Value = Mode> {
    prop_oneof![Just(Mode::Round), Just(Mode::Floor), Just(Mode::Ceil), Just(Mode::Trunc)]
}

fn signal() -> impl Strategy<Value = Signal> {
    prop_oneof![
        Just(Signal::Zero),
        prop::collection::vec((wild(), wild(), wild()), 0..3).prop_map(|v| Signal::Sines(
            v.into_iter().map(|(amplitude, omega, phase)| Sine { amplitude, omega, phase }).collect()
        )),
        prop::collection::vec(wild(), 0..400).prop_map(|v| Signal::Samples(Arc::from(v))),
    ]
}

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(256),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn constructors_never_panic(np in 0usize..4, nc in 0usize..4, p in matrix(3), c in matrix(3),
                                rho in prop::collection::vec(wild(), 0..4), fs in wild(), q in wild(), m in mode(),
                                lo in wild(), hi in wild(), range in wild(), bits in 0u32..80,
                                reference in signal(), n in 0usize..500) {
        if reference.validate("reference", n).is_ok() {
            let _ = (reference.peak(), reference.at(n.saturating_sub(1), 1e-4));
        }
        let plant = ContinuousSs::new(&p.0[..np * np], &p.1[..np], &p.2[..np], p.3);
        let ctrl = ContinuousSs::new(&c.0[..nc * nc], &c.1[..nc], &c.2[..nc], c.3);
        if let (Ok(plant), Ok(ctrl)) = (&plant, &ctrl) {
            let _ = plant.zoh(1.0 / fs);
            let _ = ctrl.tustin(1.0 / fs);
            let _ = DiscreteLoop::new(plant, ctrl, &rho, fs);
        }
        if let Ok(qz) = Quantizer::new(q, m, Some((lo, hi))) {
            for x in [lo, hi, 0.0, q, -q, f64::NAN, 1e300] {
                let _ = qz.apply(x);
            }
        }
        let _ = Quantizer::from_range(range, bits, m, None);
        let _ = Schedule::new(vec![(0, Law::Band(q)), (bits as usize, Law::ZeroCrossing)]);
    }

    #[test]
    fn short_simulations_never_panic(p in plausible_matrix(2), c in plausible_matrix(2),
                                     rho in prop::collection::vec(mostly(-1.0, 1.0), 2),
                                     fs in mostly(100.0, 1e5), q in mostly(1e-6, 1e-1), m in mode(),
                                     noise in prop_oneof![Just(0.0), mostly(0.0, 1e-2)],
                                     laws in prop::collection::vec(law(), 1..3),
                                     reference in plausible_signal(), disturbance in plausible_signal(),
                                     n_steps in 0usize..400, window in 0usize..400, bound in mostly(1.0, 1e6),
                                     seed in any::<u64>()) {
        let (Ok(plant), Ok(ctrl)) = (ContinuousSs::new(&p.0, &p.1, &p.2, 0.0), ContinuousSs::new(&c.0, &c.1, &c.2, c.3)) else {
            count(0);
            return Ok(());
        };
        let Ok(model) = DiscreteLoop::new(&plant, &ctrl, &rho, fs) else { count(0); return Ok(()) };
        let segments: Vec<(usize, Law)> = laws.iter().enumerate().map(|(i, l)| (i * 50, *l)).collect();
        let Ok(schedule) = Schedule::new(segments) else { count(0); return Ok(()) };
        let s = Scenario {
            quantizer: Quantizer::new(q, m, None).ok(),
            noise_std: noise,
            seed,
            disturbance,
            ..Scenario::new(Arc::new(model), schedule, reference, n_steps, window, bound)
        };
        let single = simulate(&s, true, &AtomicBool::new(false));
        count(if single.is_ok() { 1 } else { 2 });
        if let Ok((m, traj)) = &single {
            prop_assert!(m.max_abs_e.is_finite() && m.rms_e_q.is_finite());
            prop_assert_eq!(traj.as_ref().map(|t| t.u.len()), Some(s.n_steps));
        }
        let mut other = s.clone();
        other.n_steps = s.n_steps / 2 + 1;
        other.window_start = 0;
        if let (Ok(batch), Ok((m, _))) = (simulate_batch(&[&s, &other], &AtomicBool::new(false)), single) {
            prop_assert_eq!(batch[0], m);
        }
    }
}
