//! A plant set in one batch: lanes of one SIMD batch may carry different plants of one size class (each scenario
//! its own discretized loop; the kernel packs the plant matrices per lane). Every lane's metrics equal the run of
//! its plant alone, bit for bit, on every instruction-set level this CPU runs, and a sweep mixing plants (and size
//! classes) equals the single runs.

use rb_core::closed_loop::{DiscreteLoop, Metrics, Scenario, simulate_batch_on, simulate_on};
use rb_core::isa::Isa;
use rb_core::lti::ContinuousSs;
use rb_core::quantizer::{Mode, Quantizer};
use rb_core::reset::{Law, Schedule};
use rb_core::signal::{Signal, Sine};
use rb_core::sweep::sweep_on;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};

const N: usize = 5_000;

fn lead(wd: f64, wt: f64) -> ContinuousSs {
    ContinuousSs::new(&[-wt], &[1.0], &[wt - wt * wt / wd], wt / wd).unwrap()
}

/// The mass example's CgLp-PID (gamma = 0.5) and its reset matrix.
fn controller() -> (ContinuousSs, Vec<f64>) {
    let k = 6.0954e5;
    let pi = ContinuousSs::new(&[0.0], &[1.0], &[k * 94.0], k).unwrap();
    let c = ContinuousSs::new(&[-160.0], &[160.0], &[1.0], 0.0)
        .unwrap()
        .series(&lead(172.0, 9420.0))
        .series(&lead(530.0, 1680.0))
        .series(&pi);
    (c, vec![0.5, 1.0, 1.0, 1.0])
}

/// A moving mass `1 / (m s^2)`.
fn mass(m: f64) -> ContinuousSs {
    ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0 / m, 0.0], &[0.0, 1.0], 0.0).unwrap()
}

/// A moving mass with a second-order actuator lag at `w` rad/s (order 4: another size class).
fn mass_with_lag(m: f64, w: f64) -> ContinuousSs {
    let lag = ContinuousSs::new(&[0.0, 1.0, -w * w, -1.4 * w], &[0.0, w * w], &[1.0, 0.0], 0.0).unwrap();
    lag.series(&mass(m))
}

fn scenario(plant: &ContinuousSs, seed: u64) -> Scenario {
    let (c, rho) = controller();
    Scenario {
        quantizer: Some(Quantizer::new(5e-3 / 512.0, Mode::Round, None).unwrap()),
        noise_std: 1e-6,
        seed,
        ..Scenario::new(
            Arc::new(DiscreteLoop::new(plant, &c, &rho, 1e4).unwrap()),
            Schedule::constant(Law::Band(20e-6)).unwrap(),
            Signal::Sines(vec![Sine { amplitude: 5e-3, omega: 50.0, phase: 0.0 }]),
            N,
            N / 2,
            1e3,
        )
    }
}

fn bits(m: &Metrics) -> Vec<u64> {
    let mut v: Vec<u64> = [m.max_abs_e, m.rms_e, m.max_abs_e_q, m.rms_e_q].iter().map(|x| x.to_bits()).collect();
    v.extend([m.resets_window, m.resets_total, u64::from(m.divergence.is_some())]);
    v
}

fn alone(isa: Isa, s: &Scenario) -> Vec<u64> {
    bits(&simulate_on(isa, s, false, &AtomicBool::new(false)).unwrap().0)
}

/// Eight masses from 0.8 to 1.2 kg (one size class), then four with an actuator lag moving from 2 to 4 kHz.
fn plant_set() -> Vec<Scenario> {
    let masses = (0..8).map(|i| scenario(&mass(0.8 + 0.4 * f64::from(i) / 7.0), 1));
    let lagged =
        (0..4).map(|i| scenario(&mass_with_lag(1.0, 2.0 * std::f64::consts::PI * (2e3 + 670.0 * f64::from(i))), 1));
    masses.chain(lagged).collect()
}

fn levels() -> Vec<Isa> {
    Isa::ALL.into_iter().filter(|i| i.available()).collect()
}

#[test]
fn a_batch_of_different_plants_equals_each_plant_alone_on_every_isa() {
    let set = plant_set();
    for isa in levels() {
        let masses: Vec<&Scenario> = set[..8].iter().collect();
        let got = simulate_batch_on(isa, &masses, &AtomicBool::new(false)).unwrap();
        for (s, g) in masses.iter().zip(&got) {
            assert_eq!(bits(g), alone(isa, s), "a mass lane on {}", isa.name());
        }
    }
}

#[test]
fn the_plants_really_differ() {
    let set = plant_set();
    let first = alone(Isa::detected(), &set[0]);
    assert!(set[1..8].iter().all(|s| alone(Isa::detected(), s) != first));
}

#[test]
fn a_sweep_over_a_plant_set_with_two_size_classes_equals_the_single_runs_on_every_isa() {
    let set = plant_set();
    for isa in levels() {
        let swept = sweep_on(isa, &set, &AtomicBool::new(false), &AtomicUsize::new(0)).unwrap();
        for (s, m) in set.iter().zip(&swept) {
            assert_eq!(bits(m), alone(isa, s), "swept on {}", isa.name());
        }
    }
}
