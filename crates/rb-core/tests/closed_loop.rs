//! Properties of the sampled-data closed loop that hold whatever the parameters.

use proptest::prelude::*;
use rb_core::closed_loop::{DiscreteLoop, Scenario, simulate, simulate_batch};
use rb_core::lti::ContinuousSs;
use rb_core::quantizer::{Mode, Quantizer};
use rb_core::reset::{Law, Schedule};
use rb_core::signal::{Signal, Sine};
use rb_core::{Error, Result};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn tf1(k: f64, w: f64) -> ContinuousSs {
    ContinuousSs::new(&[-w], &[w], &[k], 0.0).unwrap()
}

/// A mass 1/s^2 with a CgLp-PID-like chain: GFORE(gamma) -> lead -> PI, crossover near 150 Hz.
fn mass_loop(gamma: f64, fs: f64) -> Arc<DiscreteLoop> {
    let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
    let gfore = tf1(1.0, 160.0);
    let (wr, wf) = (172.0, 9420.0);
    let cglp_lead = ContinuousSs::new(&[-wf], &[1.0], &[wf - wf * wf / wr], wf / wr).unwrap();
    let (wd, wt) = (530.0, 1680.0);
    let lead = ContinuousSs::new(&[-wt], &[1.0], &[wt - wt * wt / wd], wt / wd).unwrap();
    let k = 6.0954e5;
    let pi = ContinuousSs::new(&[0.0], &[1.0], &[k * 94.0], k).unwrap();
    let ctrl = gfore.series(&cglp_lead).series(&lead).series(&pi);
    Arc::new(DiscreteLoop::new(&plant, &ctrl, &[gamma, 1.0, 1.0, 1.0], fs).unwrap())
}

fn scenario(model: Arc<DiscreteLoop>, law: Law, omega: f64, q: Option<f64>, n_steps: usize) -> Scenario {
    Scenario {
        quantizer: q.map(|q| Quantizer::new(q, Mode::Round, None).unwrap()),
        seed: 1,
        ..Scenario::new(
            model,
            Schedule::constant(law).unwrap(),
            Signal::Sines(vec![Sine { amplitude: 5e-3, omega, phase: 0.0 }]),
            n_steps,
            n_steps / 2,
            1e3,
        )
    }
}

fn run(s: &Scenario) -> Result<rb_core::closed_loop::Metrics> {
    simulate(s, false, &AtomicBool::new(false)).map(|r| r.0)
}

#[test]
fn identity_reset_matrix_equals_no_reset_bit_for_bit() {
    let lin = mass_loop(1.0, 1e4);
    let a =
        simulate(&scenario(lin.clone(), Law::ZeroCrossing, 50.0, Some(1e-5), 20_000), true, &AtomicBool::new(false));
    let b =
        simulate(&scenario(mass_loop(0.5, 1e4), Law::NoReset, 50.0, Some(1e-5), 20_000), true, &AtomicBool::new(false));
    let (ta, tb) = (a.unwrap().1.unwrap(), b.unwrap().1.unwrap());
    assert_eq!(ta.y, tb.y);
    assert_eq!(ta.u, tb.u);
}

#[test]
fn band_above_the_error_range_never_resets() {
    let m = mass_loop(0.5, 1e4);
    let s = scenario(m, Law::Band(1.0), 50.0, Some(1e-5), 30_000);
    let (metrics, traj) = simulate(&s, true, &AtomicBool::new(false)).unwrap();
    assert_eq!(metrics.resets_total, 0);
    assert!(traj.unwrap().reset.iter().all(|r| !r));
}

#[test]
fn zero_crossing_resets_exactly_where_the_measured_error_changes_sign() {
    let s = scenario(mass_loop(0.5, 1e4), Law::ZeroCrossing, 100.0, Some(1e-5), 20_000);
    let t = simulate(&s, true, &AtomicBool::new(false)).unwrap().1.unwrap();
    for k in 1..t.e_q.len() {
        let crossed = t.e_q[k - 1] * t.e_q[k] < 0.0 || t.e_q[k] == 0.0;
        assert_eq!(t.reset[k], crossed, "sample {k}");
    }
    assert!(t.reset.iter().filter(|r| **r).count() > 10);
}

#[test]
fn metrics_match_the_recorded_trajectory() {
    let s = scenario(mass_loop(0.5, 1e4), Law::ZeroCrossing, 60.0, Some(1e-5), 25_000);
    let (m, traj) = simulate(&s, true, &AtomicBool::new(false)).unwrap();
    let t = traj.unwrap();
    let w = s.window_start;
    let max_e = t.e[w..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let rms_q = (t.e_q[w..].iter().map(|v| v * v).sum::<f64>() / (t.e_q.len() - w) as f64).sqrt();
    assert_eq!(m.max_abs_e, max_e);
    assert!((m.rms_e_q - rms_q).abs() <= 1e-15 * rms_q);
    assert_eq!(m.resets_window as usize, t.reset[w..].iter().filter(|r| **r).count());
    assert_eq!(m.resets_total as usize, t.reset.iter().filter(|r| **r).count());
}

#[test]
fn unstable_loop_raises_divergence_with_its_time() {
    let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
    let ctrl = ContinuousSs::new(&[], &[], &[], -1e4).unwrap(); // positive feedback: y'' = 1e4 (r - y)... unstable
    let model = Arc::new(DiscreteLoop::new(&plant, &ctrl, &[], 1e4).unwrap());
    let mut s = scenario(model, Law::NoReset, 10.0, None, 200_000);
    s.bound = 1.0;
    match run(&s) {
        Err(Error::Divergence { time, signal, .. }) => {
            assert!(time > 0.0 && time < 1.0, "{time}");
            assert_eq!(signal, "y");
        }
        other => panic!("expected divergence, got {other:?}"),
    }
}

#[test]
fn a_loop_decaying_to_rest_never_holds_subnormal_values() {
    let n = 100_000;
    let mut s = scenario(mass_loop(0.5, 1e4), Law::Band(1e-5), 50.0, None, n);
    let mut samples = vec![0.0; n];
    samples[..100].fill(1e-3);
    s.reference = Signal::Samples(samples.into());
    let t = simulate(&s, true, &AtomicBool::new(false)).unwrap().1.unwrap();
    for x in [&t.y, &t.u, &t.e, &t.e_q] {
        assert!(x.iter().all(|v| *v == 0.0 || v.is_normal()), "a subnormal value appeared");
    }
    assert_eq!(t.u[n - 1], 0.0, "the loop comes to rest exactly");
}

#[test]
fn stop_flag_interrupts() {
    let s = scenario(mass_loop(0.5, 1e4), Law::ZeroCrossing, 60.0, None, 1_000_000);
    assert_eq!(simulate(&s, false, &AtomicBool::new(true)).unwrap_err(), Error::Interrupted);
}

#[test]
fn schedule_switches_the_law_mid_run() {
    let m = mass_loop(0.5, 1e4);
    let mut s = scenario(m, Law::ZeroCrossing, 60.0, Some(1e-5), 40_000);
    s.schedule = Schedule::new(vec![(0, Law::ZeroCrossing), (20_000, Law::NoReset)]).unwrap();
    let (metrics, traj) = simulate(&s, true, &AtomicBool::new(false)).unwrap();
    let t = traj.unwrap();
    assert!(t.reset[..20_000].iter().any(|r| *r));
    assert!(t.reset[20_000..].iter().all(|r| !r));
    assert_eq!(metrics.resets_window, 0);
}

#[test]
fn plant_with_feedthrough_is_rejected() {
    let plant = ContinuousSs::new(&[-1.0], &[1.0], &[1.0], 0.5).unwrap();
    let err = DiscreteLoop::new(&plant, &tf1(1.0, 1.0), &[1.0], 1e3).unwrap_err();
    assert!(err.to_string().contains("strictly proper"), "{err}");
}

fn batch_matches_single(scenarios: &[Scenario]) {
    let refs: Vec<&Scenario> = scenarios.iter().collect();
    let batched = simulate_batch(&refs, &AtomicBool::new(false)).unwrap();
    for (s, b) in scenarios.iter().zip(&batched) {
        let single = simulate(s, false, &AtomicBool::new(false)).map(|r| r.0);
        match single {
            Ok(m) => assert_eq!(&m, b),
            Err(Error::Divergence { time, .. }) => assert_eq!(b.divergence.map(|d| d.time), Some(time)),
            Err(e) => panic!("{e}"),
        }
    }
}

#[test]
fn batched_kernel_equals_single_runs_bit_for_bit() {
    let m = mass_loop(0.5, 1e4);
    let laws = [Law::ZeroCrossing, Law::Band(2e-5), Law::NoReset, Law::Band(0.0)];
    let scenarios: Vec<Scenario> = (0..7)
        .map(|i| {
            let mut s = scenario(m.clone(), laws[i % 4], 20.0 + 15.0 * i as f64, Some(5e-3 / 512.0), 15_000 + 1000 * i);
            s.window_start = 5_000 + 500 * i;
            s
        })
        .collect();
    batch_matches_single(&scenarios);
}

#[test]
fn batched_kernel_with_noise_and_mixed_plants_equals_single_runs() {
    let scenarios: Vec<Scenario> = (0..8u32)
        .map(|i| {
            let mut s = scenario(mass_loop(0.1 * f64::from(i), 1e4), Law::ZeroCrossing, 40.0, Some(1e-5), 12_000);
            s.noise_std = 1e-6 * f64::from(i);
            s.noise_std += 1e-7;
            s.seed = u64::from(i);
            s
        })
        .collect();
    batch_matches_single(&scenarios);
}

#[test]
fn batched_kernel_flags_a_diverging_lane_and_finishes_the_others() {
    let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
    let bad = Arc::new(DiscreteLoop::new(&plant, &ContinuousSs::new(&[], &[], &[], -1e4).unwrap(), &[], 1e4).unwrap());
    let good = Arc::new(DiscreteLoop::new(&plant, &ContinuousSs::new(&[], &[], &[], 1e4).unwrap(), &[], 1e4).unwrap());
    let mut a = scenario(bad, Law::NoReset, 10.0, None, 20_000);
    a.bound = 1.0;
    let mut b = scenario(good, Law::NoReset, 10.0, None, 20_000);
    b.bound = 1.0;
    let out = simulate_batch(&[&a, &b], &AtomicBool::new(false)).unwrap();
    assert!(out[0].divergence.is_some());
    assert!(out[1].divergence.is_none());
    assert!(out[1].max_abs_e.is_finite());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn band_zero_equals_zero_crossing_when_no_error_sample_is_zero(omega in 5.0f64..300.0, q in 1e-6f64..1e-4) {
        let m = mass_loop(0.5, 1e4);
        let mut a = scenario(m.clone(), Law::ZeroCrossing, omega, Some(q), 6_000);
        a.reference = Signal::Sines(vec![Sine { amplitude: 5e-3, omega, phase: 0.1 }]);
        let mut b = a.clone();
        b.schedule = Schedule::constant(Law::Band(0.0)).unwrap();
        let (ma, ta) = simulate(&a, true, &AtomicBool::new(false)).unwrap();
        let (mb, tb) = simulate(&b, true, &AtomicBool::new(false)).unwrap();
        let (ta, tb) = (ta.unwrap(), tb.unwrap());
        prop_assume!(ta.e_q.iter().all(|e| *e != 0.0));
        prop_assert_eq!(ma, mb);
        prop_assert_eq!(ta.u, tb.u);
    }
}

#[test]
fn a_trajectory_too_large_to_allocate_is_out_of_memory_not_an_abort() {
    let s = scenario(mass_loop(0.5, 1e4), Law::ZeroCrossing, 50.0, None, 1 << 58);
    match simulate(&s, true, &AtomicBool::new(false)) {
        Err(Error::OutOfMemory { what, bytes }) => {
            assert!(what.contains("trajectory of 288230376151711744 samples"), "{what}");
            assert_eq!(bytes, (1usize << 58) * 8);
        }
        other => panic!("expected OutOfMemory, got {other:?}"),
    }
}
