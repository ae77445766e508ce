//! Early stops against the full run's trajectory, evaluated sample by sample here: where a run with a reset
//! budget or a steady-state test ends, and its window metrics over `[window_start, stopped_after)`; the batched
//! kernels give the same bits as single runs, lanes with and without a stop mixed.

use rb_core::closed_loop::{DiscreteLoop, Metrics, Scenario, Trajectory, simulate_batch_on, simulate_on};
use rb_core::early_stop::{EarlyStop, Steady};
use rb_core::isa::Isa;
use rb_core::lti::ContinuousSs;
use rb_core::quantizer::{Mode, Quantizer};
use rb_core::reset::{Law, Schedule};
use rb_core::signal::{Signal, Sine};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

const FS: f64 = 1e4;
/// A 50 Hz reference: 200 samples per period.
const OMEGA: f64 = 2.0 * std::f64::consts::PI * 50.0;

/// A mass 1/s^2 with a GFORE -> lead -> PI chain (the paper's mass example) at 10 kHz.
fn mass_loop() -> Arc<DiscreteLoop> {
    let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
    let lead = |wd: f64, wt: f64| ContinuousSs::new(&[-wt], &[1.0], &[wt - wt * wt / wd], wt / wd).unwrap();
    let gfore = ContinuousSs::new(&[-160.0], &[160.0], &[1.0], 0.0).unwrap();
    let k = 6.0954e5;
    let pi = ContinuousSs::new(&[0.0], &[1.0], &[k * 94.0], k).unwrap();
    let ctrl = gfore.series(&lead(172.0, 9420.0)).series(&lead(530.0, 1680.0)).series(&pi);
    Arc::new(DiscreteLoop::new(&plant, &ctrl, &[0.5, 1.0, 1.0, 1.0], FS).unwrap())
}

fn scenario(law: Law, q: Option<f64>, early_stop: EarlyStop) -> Scenario {
    Scenario {
        quantizer: q.map(|q| Quantizer::new(q, Mode::Round, None).unwrap()),
        early_stop,
        ..Scenario::new(
            mass_loop(),
            Schedule::constant(law).unwrap(),
            Signal::Sines(vec![Sine { amplitude: 5e-3, omega: OMEGA, phase: 0.0 }]),
            40_000,
            10_000,
            1e3,
        )
    }
}

fn full(s: &Scenario) -> (Metrics, Trajectory) {
    let (m, t) = simulate_on(Isa::detected(), s, true, &AtomicBool::new(false)).unwrap();
    (m, t.unwrap())
}

fn metrics(s: &Scenario) -> Metrics {
    simulate_on(Isa::detected(), s, false, &AtomicBool::new(false)).unwrap().0
}

/// The window metrics of the samples `[w, end)` of a trajectory, summed in the kernel's order.
fn window(t: &Trajectory, w: usize, end: usize) -> (f64, f64, f64, f64, u64) {
    let (mut max_e, mut max_eq, mut s2, mut sq2) = (0.0f64, 0.0f64, 0.0, 0.0);
    for k in w..end {
        max_e = max_e.max(t.e[k].abs());
        max_eq = max_eq.max(t.e_q[k].abs());
        s2 += t.e[k] * t.e[k];
        sq2 += t.e_q[k] * t.e_q[k];
    }
    let n = (end - w) as f64;
    let resets = t.reset[w..end].iter().filter(|&&r| r).count() as u64;
    (max_e, (s2 / n).sqrt(), max_eq, (sq2 / n).sqrt(), resets)
}

fn assert_window(m: &Metrics, t: &Trajectory, w: usize, end: usize) {
    let (max_e, rms_e, max_eq, rms_eq, resets) = window(t, w, end);
    assert_eq!((m.max_abs_e, m.rms_e, m.max_abs_e_q, m.rms_e_q), (max_e, rms_e, max_eq, rms_eq));
    assert_eq!(m.resets_window, resets);
    assert_eq!(m.resets_total, t.reset[..end].iter().filter(|&&r| r).count() as u64);
}

#[test]
fn a_reset_budget_ends_the_run_at_the_first_window_reset_beyond_it() {
    // zero crossing with a 10 um encoder: resets every half period
    let plain = scenario(Law::ZeroCrossing, Some(1e-5), EarlyStop::default());
    let (m_full, t) = full(&plain);
    assert_eq!(m_full.stopped_after, None);
    let w = plain.window_start;
    let window_resets: Vec<usize> = (w..plain.n_steps).filter(|&k| t.reset[k]).collect();
    assert!(window_resets.len() > 20, "{}", window_resets.len());
    for budget in [0u64, 1, 7] {
        let s = Scenario { early_stop: EarlyStop { resets: Some(budget), steady: None }, ..plain.clone() };
        let (m, t_stop) = full(&s);
        let end = window_resets[budget as usize] + 1;
        assert_eq!(m.stopped_after, Some(end), "budget {budget}");
        assert_eq!(m.resets_window, budget + 1);
        assert_window(&m, &t, w, end);
        // up to its end the run is the full run, sample for sample
        assert_eq!(t_stop.y, t.y[..end]);
        assert_eq!(t_stop.u, t.u[..end]);
    }
    // a budget the run stays within changes nothing
    let s = Scenario { early_stop: EarlyStop { resets: Some(10_000), steady: None }, ..plain.clone() };
    assert_eq!(metrics(&s), m_full);
}

/// The first period end after which the last `m` periods of the recorded run had equal resets and the window's
/// peak |r - y| grew over them by at most `rtol` (the test of rb_core::early_stop, written out on the trajectory).
fn first_repeat(t: &Trajectory, s: &Scenario, steady: Steady) -> Option<usize> {
    let w = s.window_start;
    let end_of = |b: usize| w + ((b + 1) as f64 * steady.period).floor() as usize;
    let m = steady.periods;
    let mut peaks: Vec<f64> = Vec::new(); // the window's peak at the end of each period
    let mut resets: Vec<usize> = Vec::new();
    let mut b = 0;
    while end_of(b) < s.n_steps {
        let start = if b == 0 { w } else { end_of(b - 1) };
        peaks.push((w..end_of(b)).map(|k| t.e[k].abs()).fold(0.0, f64::max));
        resets.push(t.reset[start..end_of(b)].iter().filter(|&&r| r).count());
        let n = peaks.len();
        if n > m
            && resets[n - m..].iter().all(|&r| r == resets[n - 1])
            && peaks[n - 1] <= (1.0 + steady.rtol) * peaks[n - m - 1]
        {
            return Some(end_of(b));
        }
        b += 1;
    }
    None
}

#[test]
fn a_steady_state_test_ends_the_run_where_its_periods_first_repeat() {
    for (law, q, rtol, period) in [
        // the linear loop without a quantizer: periodic to rounding after its transient
        (Law::NoReset, None, 1e-9, 200.0),
        // a reset band with an encoder: no resets, the peak settling within 1 %
        (Law::Band(20e-6), Some(5e-3 / 512.0), 1e-2, 200.0),
        // a fractional period: the ends follow floor(b P)
        (Law::Band(20e-6), Some(5e-3 / 512.0), 1e-2, 133.3),
        // zero crossing: the resets per period vary
        (Law::ZeroCrossing, Some(1e-5), 5e-2, 200.0),
    ] {
        let steady = Steady { period, periods: 4, rtol };
        let plain = scenario(law, q, EarlyStop::default());
        let (_, t) = full(&plain);
        let expected = first_repeat(&t, &plain, steady);
        let s = Scenario { early_stop: EarlyStop { resets: None, steady: Some(steady) }, ..plain.clone() };
        let m = metrics(&s);
        assert_eq!(m.stopped_after, expected, "{law:?}");
        let end = expected.unwrap_or(plain.n_steps);
        assert_window(&m, &t, plain.window_start, end);
    }
    // the linear loop does repeat, and well before the end
    let s = scenario(
        Law::NoReset,
        None,
        EarlyStop { resets: None, steady: Some(Steady { period: 200.0, periods: 4, rtol: 1e-9 }) },
    );
    assert!(metrics(&s).stopped_after.unwrap() < 20_000);
}

#[test]
fn batched_lanes_with_and_without_stops_equal_single_runs_bit_for_bit() {
    let steady = Some(Steady { period: 200.0, periods: 3, rtol: 1e-2 });
    let stops = [
        EarlyStop::default(),
        EarlyStop { resets: Some(0), steady: None },
        EarlyStop { resets: Some(5), steady },
        EarlyStop { resets: None, steady },
        EarlyStop { resets: Some(3), steady: None },
        EarlyStop::default(),
        EarlyStop { resets: None, steady: Some(Steady { period: 133.3, periods: 2, rtol: 0.1 }) },
        EarlyStop { resets: Some(1_000_000), steady: None },
    ];
    let runs: Vec<Scenario> = stops
        .iter()
        .enumerate()
        .map(|(i, &e)| {
            let law = if i % 2 == 0 { Law::ZeroCrossing } else { Law::Band(20e-6 * i as f64) };
            Scenario { n_steps: 30_000 + 1_000 * i, ..scenario(law, Some(5e-3 / 512.0), e) }
        })
        .collect();
    let single: Vec<Metrics> = runs.iter().map(metrics).collect();
    assert!(single.iter().filter(|m| m.stopped_after.is_some()).count() >= 3);
    let refs: Vec<&Scenario> = runs.iter().collect();
    for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512].into_iter().filter(|i| i.available()) {
        for width in [8, 4, 1] {
            for chunk in refs.chunks(width) {
                let batch = simulate_batch_on(isa, chunk, &AtomicBool::new(false)).unwrap();
                for (m, s) in batch.iter().zip(chunk) {
                    let i = runs.iter().position(|r| std::ptr::eq(r, *s)).unwrap();
                    assert_eq!(*m, single[i], "{isa:?} width {width} run {i}");
                }
            }
        }
    }
}

#[test]
fn bad_steady_numbers_are_refused_before_the_run() {
    let s = scenario(
        Law::ZeroCrossing,
        None,
        EarlyStop { resets: None, steady: Some(Steady { period: 0.5, periods: 3, rtol: 0.0 }) },
    );
    let err = simulate_on(Isa::detected(), &s, false, &AtomicBool::new(false)).unwrap_err().to_string();
    assert!(err.contains("steady period"), "{err}");
}
