//! An adaptive band's window longer than the run is one law, whatever its length: no window wraps the history's
//! expiry test (issue 31: `window = usize::MAX`, from a window of 1e30 s, expired the history at once).

use rb_core::closed_loop::{DiscreteLoop, Scenario, simulate};
use rb_core::lti::ContinuousSs;
use rb_core::quantizer::{Mode, Quantizer};
use rb_core::reset::{Law, Schedule};
use rb_core::signal::{Signal, Sine};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

fn mass(window: usize) -> Scenario {
    let lead = |wd: f64, wt: f64| ContinuousSs::new(&[-wt], &[1.0], &[wt - wt * wt / wd], wt / wd).unwrap();
    let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
    let gfore = ContinuousSs::new(&[-160.0], &[160.0], &[1.0], 0.0).unwrap();
    let pi = ContinuousSs::new(&[0.0], &[1.0], &[6.0954e5 * 94.0], 6.0954e5).unwrap();
    let ctrl = gfore.series(&lead(172.0, 9420.0)).series(&lead(530.0, 1680.0)).series(&pi);
    Scenario {
        quantizer: Some(Quantizer::new(5e-3 / 512.0, Mode::Round, None).unwrap()),
        ..Scenario::new(
            Arc::new(DiscreteLoop::new(&plant, &ctrl, &[0.5, 1.0, 1.0, 1.0], 1e4).unwrap()),
            Schedule::constant(Law::Adaptive { kappa: 0.5, window, delta_min: 2e-6 }).unwrap(),
            Signal::Sines(vec![Sine { amplitude: 5e-3, omega: 50.0, phase: 0.0 }]),
            3000,
            1000,
            1e3,
        )
    }
}

#[test]
fn a_window_longer_than_the_run_gives_the_same_run_up_to_the_largest_window() {
    let run = |w| simulate(&mass(w), true, &AtomicBool::new(false)).unwrap();
    let (m, t) = run(3001);
    assert_eq!(m.resets_total, 4);
    for w in [1 << 20, 1 << 53, usize::MAX - 3000, usize::MAX] {
        let (mw, tw) = run(w);
        assert_eq!(mw.resets_total, m.resets_total, "window {w}");
        assert_eq!(tw.as_ref().unwrap().u, t.as_ref().unwrap().u, "window {w}");
    }
}
