//! Anti-windup (`rb_core::antiwindup`): the laws on lanes, their checks, and the kernel's batches, single runs and
//! the stepped controller agreeing bit for bit with an anti-windup in some lanes.
use nalgebra::DVector;
use rb_core::antiwindup::{AntiWindup, AntiWindupLanes, AntiWindupLaw};
use rb_core::closed_loop::{DiscreteLoop, Scenario, simulate, simulate_batch};
use rb_core::lti::ContinuousSs;
use rb_core::quantizer::{Mode, Quantizer};
use rb_core::reset::{Law, Schedule};
use rb_core::signal::{Signal, Sine};
use rb_core::simd::V;
use rb_core::stepper::Controller;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The paper's mass loop (CgLp-PID, the PI's integrator is state 3) with a 400 N limit and `law`.
fn mass(law: Option<AntiWindupLaw>, amplitude: f64) -> Scenario {
    let lead = |wd: f64, wt: f64| ContinuousSs::new(&[-wt], &[1.0], &[wt - wt * wt / wd], wt / wd).unwrap();
    let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap();
    let gfore = ContinuousSs::new(&[-160.0], &[160.0], &[1.0], 0.0).unwrap();
    let pi = ContinuousSs::new(&[0.0], &[1.0], &[6.0954e5 * 94.0], 6.0954e5).unwrap();
    let ctrl = gfore.series(&lead(172.0, 9420.0)).series(&lead(530.0, 1680.0)).series(&pi);
    let a_rho = [0.5, 1.0, 1.0, 1.0];
    let mut model = DiscreteLoop::new(&plant, &ctrl, &a_rho, 1e4).unwrap();
    if let Some(law) = law {
        model.controller = model.controller.with_anti_windup(law, &[3], &a_rho).unwrap();
    }
    Scenario {
        quantizer: Some(Quantizer::new(5e-3 / 512.0, Mode::Round, None).unwrap()),
        delay: 2,
        u_limit: Some((-400.0, 400.0)),
        ..Scenario::new(
            Arc::new(model),
            Schedule::constant(Law::ZeroCrossing).unwrap(),
            Signal::Sines(vec![Sine { amplitude, omega: 50.0, phase: 0.0 }]),
            3000,
            1000,
            1e3,
        )
    }
}

const LAWS: [Option<AntiWindupLaw>; 3] =
    [None, Some(AntiWindupLaw::Clamp), Some(AntiWindupLaw::BackCalculation { gain: 200.0 })];

#[test]
fn batches_mixing_laws_equal_single_runs_and_the_stepped_controller() {
    let stop = AtomicBool::new(false);
    let runs: Vec<Scenario> = LAWS.iter().flat_map(|&law| [5e-3, 8e-3, 1.2e-2].map(|a| mass(law, a))).take(8).collect();
    let batch = simulate_batch(&runs.iter().collect::<Vec<_>>(), &stop).unwrap();
    for (s, m) in runs.iter().zip(&batch) {
        let (single, traj) = simulate(s, true, &stop).unwrap();
        assert_eq!(*m, single);
        let t = traj.unwrap();
        let c = &s.model.controller;
        let mut stepped = Controller::new(c, s.schedule.clone(), None, None, Signal::Zero, 2, s.u_limit).unwrap();
        let u: Vec<f64> = t.r.iter().zip(&t.y_q).map(|(&r, &y)| stepped.step(r, y).unwrap()).collect();
        assert_eq!(u, t.u);
    }
    // The laws act on the saturated runs: three different results at the largest amplitude.
    let m: Vec<_> = LAWS.iter().map(|&law| simulate(&mass(law, 1.2e-2), false, &stop).unwrap().0.max_abs_e).collect();
    assert!(m[0] != m[1] && m[1] != m[2] && m[0] != m[2], "{m:?}");
}

fn pi_c() -> DVector<f64> {
    DVector::from_vec(vec![0.0, 2.0])
}

#[test]
fn refuses_states_that_cannot_carry_anti_windup() {
    let c = pi_c();
    let ok = |s: &[usize], r: &[bool]| AntiWindup::new(AntiWindupLaw::Clamp, s, &c, r, 1e-4);
    assert!(ok(&[1], &[false, false]).is_ok());
    assert!(ok(&[0], &[false, false]).unwrap_err().to_string().contains("C_i != 0"));
    assert!(ok(&[2], &[false, false]).is_err());
    assert!(ok(&[1, 1], &[false, false]).is_err());
    assert!(ok(&[], &[false, false]).is_err());
    assert!(ok(&[1], &[false, true]).unwrap_err().to_string().contains("resetting"));
    let bc = |g: f64| AntiWindup::new(AntiWindupLaw::BackCalculation { gain: g }, &[1], &c, &[false; 2], 1e-4);
    assert_eq!(bc(100.0).unwrap().k_back, vec![1e-4 * 100.0 / 2.0]);
    assert!(bc(0.0).is_err() && bc(2e4).is_err() && bc(f64::NAN).is_err());
}

#[test]
fn clamp_freezes_only_the_state_driving_u_into_the_limit() {
    let aw = AntiWindup::new(AntiWindupLaw::Clamp, &[1], &pi_c(), &[false; 2], 1e-4).unwrap();
    let mut lanes = AntiWindupLanes::<2, 2, V<2>>::new([Some(&aw), None], [Some((-1.0, 1.0)), Some((-1.0, 1.0))]);
    let prev = [V([0.0, 0.0]), V([1.0, 1.0])];
    let mut x = [V([0.5, 0.5]), V([1.5, 1.5])];
    // u = 5 above the limit, state 1 rose by 0.5 (contribution +1): lane 0 freezes it, lane 1 has no law.
    let u = lanes.apply(&mut x, &prev, V([5.0, 5.0]));
    assert_eq!((x[1].0, x[0].0, u.0), ([1.0, 1.5], [0.5, 0.5], [4.0, 5.0]));
    // u below the limit with a rising state: the update pulls u back out, it stays.
    let mut x = [V([0.5, 0.5]), V([1.5, 1.5])];
    let u = lanes.apply(&mut x, &prev, V([-5.0, -5.0]));
    assert_eq!((x[1].0, u.0), ([1.5, 1.5], [-5.0, -5.0]));
}

#[test]
fn back_calculation_feeds_the_previous_excess() {
    let aw =
        AntiWindup::new(AntiWindupLaw::BackCalculation { gain: 1000.0 }, &[1], &pi_c(), &[false; 2], 1e-3).unwrap();
    let mut lanes = AntiWindupLanes::<2, 1, V<1>>::new([Some(&aw)], [Some((-1.0, 1.0))]);
    let prev = [V([0.0]), V([0.0])];
    let mut x = prev;
    assert_eq!(lanes.apply(&mut x, &prev, V([3.0])).0, [3.0], "no excess before the first sample");
    let u = lanes.apply(&mut x, &prev, V([3.0]));
    // ts gain = 1: the state takes -2 / C_1 = -1, u loses the whole excess.
    assert_eq!((x[1].0, u.0), ([-1.0], [1.0]));
    // Without a limit the law does nothing.
    assert!(!AntiWindupLanes::<2, 1, V<1>>::new([Some(&aw)], [None]).is_on());
}
