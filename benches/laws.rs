//! Cost of each reset law and of the plant-side options (delay, saturation) against zero crossing on the
//! paper's mass example (quantized, 50 rad/s), measured in one process with the variants interleaved round by
//! round, so that machine noise hits every variant alike. Prints ns per step (scalar kernel, one trajectory) and
//! ns per run-step (batched SIMD kernel, 8 lanes) with the ratio to zero crossing, then met / not met against
//! issue 19's bound (1.3x per run-step; the one trajectory's ratio per step beside it).
//!
//! `cargo bench -p rb-bench --bench laws`

use rb_bench::{mass_loop, mass_scenario};
use rb_core::closed_loop::{LANES, Scenario, simulate, simulate_batch};
use rb_core::lti::ContinuousSs;
use rb_core::reset::{Law, Schedule, Source, Trigger};
use rb_core::trigger::{Observer, Shaping};
use std::hint::black_box;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

const STEPS: usize = 200_000;
const ROUNDS: usize = 7;
/// Issue 19's bound on a law's cost, as a ratio to zero crossing.
const LIMIT: f64 = 1.3;

/// A named change of the base scenario.
type Variant = (&'static str, Box<dyn Fn(&mut Scenario)>);

fn variants() -> Vec<Variant> {
    let ts = 1e-4;
    let lowpass = ContinuousSs::new(&[-1000.0], &[1000.0], &[1.0], 0.0).expect("low-pass");
    let shaping = Arc::new(Shaping::new(&lowpass, ts).expect("shaping"));
    let plant = ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).expect("plant");
    let observer = Arc::new(Observer::new(plant.zoh(ts).expect("zoh"), vec![0.3, 0.02]).expect("observer"));
    let trig = |law: Law, dwell: usize, source: Source| Trigger { law, dwell, source };
    let set = |t: Trigger| move |s: &mut Scenario| s.schedule = Schedule::constant(t).expect("law");
    vec![
        ("zero_crossing", Box::new(|_: &mut Scenario| {})),
        ("band", Box::new(set(Law::Band(20e-6).into()))),
        ("delay_2", Box::new(|s: &mut Scenario| s.delay = 2)),
        ("saturation", Box::new(|s: &mut Scenario| s.u_limit = Some((-300.0, 300.0)))),
        ("delay_2_saturation", Box::new(|s: &mut Scenario| (s.delay, s.u_limit) = (2, Some((-300.0, 300.0))))),
        ("time_regularized", Box::new(set(trig(Law::ZeroCrossing, 20, Source::Error)))),
        ("hysteresis", Box::new(set(Law::Hysteresis { on: 10e-6, off: 40e-6 }.into()))),
        ("adaptive", Box::new(set(Law::Adaptive { kappa: 0.5, window: 50, delta_min: 2e-6 }.into()))),
        (
            "shaped",
            Box::new(move |s: &mut Scenario| {
                s.shaping = Some(Arc::clone(&shaping));
                s.schedule = Schedule::constant(trig(Law::ZeroCrossing, 0, Source::Shaped)).expect("law");
            }),
        ),
        (
            "observer",
            Box::new(move |s: &mut Scenario| {
                s.observer = Some(Arc::clone(&observer));
                s.schedule = Schedule::constant(trig(Law::ZeroCrossing, 0, Source::Observer)).expect("law");
            }),
        ),
    ]
}

fn main() {
    let model = mass_loop();
    let stop = AtomicBool::new(false);
    let vs = variants();
    let singles: Vec<Scenario> = vs
        .iter()
        .map(|(_, f)| {
            let mut s = mass_scenario(&model, false, true, 50.0, STEPS);
            f(&mut s);
            s
        })
        .collect();
    let batches: Vec<Vec<Scenario>> = vs
        .iter()
        .map(|(_, f)| {
            (0..LANES)
                .map(|i| {
                    let mut s = mass_scenario(&model, false, true, 20.0 + 10.0 * i as f64, STEPS / 4);
                    f(&mut s);
                    s
                })
                .collect()
        })
        .collect();
    let mut best = vec![(f64::INFINITY, f64::INFINITY); vs.len()];
    for _ in 0..ROUNDS {
        for (i, (single, batch)) in singles.iter().zip(&batches).enumerate() {
            let t = Instant::now();
            simulate(black_box(single), false, &stop).expect("run");
            let ns_step = t.elapsed().as_secs_f64() * 1e9 / STEPS as f64;
            let refs: Vec<&Scenario> = batch.iter().collect();
            let t = Instant::now();
            simulate_batch(black_box(&refs), &stop).expect("batch");
            let ns_run_step = t.elapsed().as_secs_f64() * 1e9 / (LANES * STEPS / 4) as f64;
            best[i] = (best[i].0.min(ns_step), best[i].1.min(ns_run_step));
        }
    }
    let (zc_single, zc_batch) = best[0];
    println!("{:<20} {:>10} {:>7} {:>14} {:>7}", "law", "ns/step", "ratio", "ns/run-step", "ratio");
    for ((name, _), (single, batch)) in vs.iter().zip(&best) {
        println!("{name:<20} {single:>10.2} {:>7.2} {batch:>14.3} {:>7.2}", single / zc_single, batch / zc_batch);
    }
    println!("\ntarget (issue 19): each law and plant-side option <= {LIMIT}x zero crossing per run-step (batch of 8)");
    let verdict = |ratio: f64| if ratio <= LIMIT { "met    " } else { "NOT met" };
    for ((name, _), (single, batch)) in vs.iter().zip(&best).skip(1) {
        let (per_step, per_run_step) = (single / zc_single, batch / zc_batch);
        println!(
            "  {}  {name}: {per_run_step:.2}x per run-step; one trajectory {per_step:.2}x per step ({})",
            verdict(per_run_step),
            verdict(per_step).trim_end(),
        );
    }
}
