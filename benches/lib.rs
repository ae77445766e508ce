//! The paper's mass example as rb-core scenarios, shared by the benchmarks.

use rb_core::closed_loop::{DiscreteLoop, Scenario};
use rb_core::lti::ContinuousSs;
use rb_core::quantizer::{Mode, Quantizer};
use rb_core::reset::{Law, Schedule};
use rb_core::signal::{Signal, Sine};
use std::sync::Arc;

fn lead(wd: f64, wt: f64) -> ContinuousSs {
    ContinuousSs::new(&[-wt], &[1.0], &[wt - wt * wt / wd], wt / wd).expect("valid lead")
}

/// Plant 1/s^2 and the CgLp-PID of the paper's Table "Settingsmass" at 10 kHz (6 states).
pub fn mass_loop() -> Arc<DiscreteLoop> {
    let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).expect("valid plant");
    let gfore = ContinuousSs::new(&[-160.0], &[160.0], &[1.0], 0.0).expect("valid GFORE");
    let k = 6.0954e5;
    let pi = ContinuousSs::new(&[0.0], &[1.0], &[k * 94.0], k).expect("valid PI");
    let ctrl = gfore.series(&lead(172.0, 9420.0)).series(&lead(530.0, 1680.0)).series(&pi);
    Arc::new(DiscreteLoop::new(&plant, &ctrl, &[0.5, 1.0, 1.0, 1.0], 1e4).expect("valid loop"))
}

/// One run of `n_steps` with a 5 mm sine at `omega`, zero crossing or a 20 um band, with or without the
/// 5 mm / 2^9 encoder.
pub fn mass_scenario(model: &Arc<DiscreteLoop>, band: bool, quantized: bool, omega: f64, n_steps: usize) -> Scenario {
    Scenario {
        quantizer: quantized.then(|| Quantizer::new(5e-3 / 512.0, Mode::Round, None).expect("valid q")),
        ..Scenario::new(
            Arc::clone(model),
            Schedule::constant(if band { Law::Band(20e-6) } else { Law::ZeroCrossing }).expect("valid law"),
            Signal::Sines(vec![Sine { amplitude: 5e-3, omega, phase: 0.0 }]),
            n_steps,
            n_steps / 2,
            1e3,
        )
    }
}
