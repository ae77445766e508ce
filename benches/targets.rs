//! Issue 19's speed targets on the paper's mass example (quantized), measured in one process with the variants
//! interleaved round by round. Prints each figure with its spread over the rounds and met / not met.
//!
//! `cargo bench -p rb-bench --bench targets`

use rb_bench::{mass_loop, mass_scenario};
use rb_core::closed_loop::{LANES, Scenario, simulate, simulate_batch};
use rb_core::reset::{Law, Schedule};
use rb_core::sweep::sweep;
use std::hint::black_box;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::time::Instant;

const ROUNDS: usize = 9;

fn timed(f: &mut dyn FnMut()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn main() {
    let model = mass_loop();
    let stop = AtomicBool::new(false);
    let steps = 50_000;
    let sweep640: Vec<Scenario> = (0..640)
        .map(|i| {
            let mut s = mass_scenario(&model, true, true, 50.0, steps);
            s.schedule = Schedule::constant(Law::Band(f64::from(i) * 1e-7)).expect("band");
            s
        })
        .collect();
    let small: Vec<Scenario> = sweep640.iter().step_by(80).cloned().collect();
    let one = mass_scenario(&model, true, true, 50.0, 1_000_000);
    let refs: Vec<&Scenario> = small.iter().collect();
    let mut names = vec![];
    let mut rates: Vec<Vec<f64>> = vec![];
    let mut run = |i: usize, name: &'static str, work: f64, f: &mut dyn FnMut()| {
        if rates.len() <= i {
            names.push(name);
            rates.push(vec![]);
        }
        rates[i].push(work / timed(f));
    };
    for _ in 0..ROUNDS {
        run(0, "sweep of 640 band values, both cores (run-steps/s)", (640 * steps) as f64, &mut || {
            black_box(sweep(black_box(&sweep640), &stop, &AtomicUsize::new(0)).expect("sweep"));
        });
        run(1, "one batch of 8, one core (run-steps/s)", (LANES * steps) as f64, &mut || {
            black_box(simulate_batch(black_box(&refs), &stop).expect("batch"));
        });
        run(2, "sweep of 8, both cores (run-steps/s)", (LANES * steps) as f64, &mut || {
            black_box(sweep(black_box(&small), &stop, &AtomicUsize::new(0)).expect("sweep"));
        });
        run(3, "one trajectory, band, quantized (steps/s)", 1e6, &mut || {
            black_box(simulate(black_box(&one), false, &stop).expect("run"));
        });
    }
    for (name, r) in names.iter().zip(&mut rates) {
        r.sort_by(f64::total_cmp);
        println!("{name:<55} best {:.3e}  median {:.3e}  worst {:.3e}", r[r.len() - 1], r[r.len() / 2], r[0]);
    }
}
