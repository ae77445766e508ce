//! Issue 19's speed targets on the paper's mass example (quantized, 20 um band unless said), measured in one
//! process with the workloads interleaved round by round, so that machine noise hits all alike. Each figure is
//! printed with its spread over the rounds (best / median / worst) from the wall clock and, beside it, from the
//! CPU time the process was given (`cpu`: work / CPU-seconds x threads used, what the figure would be on idle
//! cores of a machine shared with other jobs), then met / not met on the best wall-clock round.
//!
//! `cargo bench -p rb-bench --bench targets` (`-- --quick`: fewer, shorter rounds; `-- --only TEXT`: only the
//! workloads whose name contains TEXT, e.g. under `perf record` or `valgrind --tool=callgrind`; `-- --rounds N`)

use rb_bench::{mass_loop, mass_scenario};
use rb_core::closed_loop::{LANES, SMALL_LANES, Scenario, simulate_batch_on, simulate_on};
use rb_core::isa::Isa;
use rb_core::reset::{Law, Schedule};
use rb_core::sweep::sweep_on;
use std::hint::black_box;
use std::sync::atomic::{AtomicBool, AtomicUsize};
use std::time::Instant;

#[repr(C)]
struct Timespec {
    sec: i64,
    nsec: i64,
}

unsafe extern "C" {
    fn clock_gettime(clock: i32, t: *mut Timespec) -> i32;
}

/// CPU seconds used by the whole process (all threads), Linux's `CLOCK_PROCESS_CPUTIME_ID`.
fn process_cpu() -> f64 {
    let mut t = Timespec { sec: 0, nsec: 0 };
    // SAFETY: `t` is a valid, writable timespec and clock 2 (CLOCK_PROCESS_CPUTIME_ID) exists on Linux.
    let rc = unsafe { clock_gettime(2, &raw mut t) };
    assert_eq!(rc, 0, "clock_gettime");
    t.sec as f64 + t.nsec as f64 * 1e-9
}

/// Run-steps of a set of runs.
fn work(set: &[Scenario]) -> f64 {
    set.iter().map(|s| s.n_steps).sum::<usize>() as f64
}

/// One workload: its name, the work it does per call (run-steps), the threads it may use and the call.
struct Workload<'a> {
    name: String,
    work: f64,
    threads: f64,
    call: Box<dyn FnMut() + 'a>,
    wall: Vec<f64>,
    cpu: Vec<f64>,
    busy: Vec<f64>,
}

impl<'a> Workload<'a> {
    fn new(name: String, work: f64, threads: f64, call: impl FnMut() + 'a) -> Self {
        Workload { name, work, threads, call: Box::new(call), wall: vec![], cpu: vec![], busy: vec![] }
    }

    /// A sweep of `set` (`what` it holds) on `threads` threads of the `isa` path.
    fn sweep(what: &str, set: &'a [Scenario], isa: Isa, threads: f64, stop: &'a AtomicBool) -> Self {
        Workload::new(format!("sweep of {what}, {threads} threads, {}", isa.name()), work(set), threads, move || {
            black_box(sweep_on(isa, black_box(set), stop, &AtomicUsize::new(0)).expect("sweep"));
        })
    }

    fn round(&mut self) {
        let (t, c) = (Instant::now(), process_cpu());
        (self.call)();
        let (wall, cpu) = (t.elapsed().as_secs_f64(), process_cpu() - c);
        self.wall.push(self.work / wall);
        self.cpu.push(self.work / cpu * self.threads);
        self.busy.push(cpu / wall);
    }

    fn best(&self) -> f64 {
        self.wall.iter().copied().fold(0.0, f64::max)
    }

    fn print(&mut self) {
        let spread = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            format!("{:.3e} / {:.3e} / {:.3e}", v[v.len() - 1], v[v.len() / 2], v[0])
        };
        println!("{:<52} {}   cpu {}", self.name, spread(&mut self.wall), spread(&mut self.cpu));
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    let only = args.iter().position(|a| a == "--only").and_then(|i| args.get(i + 1)).cloned();
    let (mut rounds, steps) = if quick { (3, 10_000) } else { (9, 50_000) };
    if let Some(n) = args.iter().position(|a| a == "--rounds").and_then(|i| args.get(i + 1)) {
        rounds = n.parse().expect("--rounds takes a whole number");
    }
    let model = mass_loop();
    let stop = AtomicBool::new(false);
    let threads = std::thread::available_parallelism().map_or(1, std::num::NonZero::get) as f64;
    let sweep640: Vec<Scenario> = (0..640)
        .map(|i| {
            let mut s = mass_scenario(&model, true, true, 50.0, steps);
            s.schedule = Schedule::constant(Law::Band(f64::from(i) * 1e-7)).expect("band");
            s
        })
        .collect();
    // The small sweep's runs as long as the one trajectory: a sleeping worker takes about a millisecond to wake
    // on this VM, as long as a batch of the 640 sweep's short runs takes (`sweep of 8 short runs` shows it).
    let short: Vec<Scenario> = sweep640.iter().step_by(80).take(LANES).cloned().collect();
    let small: Vec<Scenario> =
        short.iter().map(|s| Scenario { n_steps: 20 * steps, window_start: 10 * steps, ..s.clone() }).collect();
    let one = mass_scenario(&model, true, true, 50.0, 20 * steps);
    let levels: Vec<Isa> = Isa::ALL.into_iter().rev().filter(|i| i.available()).collect();
    for i in Isa::ALL.into_iter().filter(|i| !i.available()) {
        println!("skipped: this CPU lacks the {} kernel path", i.name());
    }
    let mut loads: Vec<Workload<'_>> = vec![];
    let st = &stop;
    for &isa in &levels {
        loads.push(Workload::sweep("640 band values", &sweep640, isa, threads, st));
    }
    for width in [LANES, SMALL_LANES] {
        for &isa in &levels {
            let refs: Vec<&Scenario> = small[..width].iter().collect();
            loads.push(Workload::new(
                format!("one batch of {width}, 1 thread, {}", isa.name()),
                work(&small[..width]),
                1.0,
                move || {
                    black_box(simulate_batch_on(isa, black_box(&refs), st).expect("batch"));
                },
            ));
        }
    }
    let selected = Isa::selected();
    for &isa in &levels {
        for (what, set) in [("band values", &small), ("short runs", &short)] {
            loads.push(Workload::sweep(&format!("{LANES} {what}"), set, isa, threads, st));
        }
    }
    for &isa in &levels {
        let one = &one;
        loads.push(Workload::new(
            format!("one trajectory (steps/s), {}", isa.name()),
            one.n_steps as f64,
            1.0,
            move || {
                black_box(simulate_on(isa, black_box(one), false, st).expect("run"));
            },
        ));
    }
    if let Some(only) = &only {
        loads.retain(|w| w.name.contains(only.as_str()));
    }
    for _ in 0..rounds {
        for w in &mut loads {
            w.round();
        }
    }
    println!(
        "mass example, quantized, 20 um band ({steps} steps per run of the 640 sweep and the short runs, {} in the \
         others), best / median / worst of {rounds} rounds",
        20 * steps
    );
    println!("{:<52} {:<37}   from CPU time", "workload (run-steps/s)", "wall clock");
    for w in &mut loads {
        w.print();
    }
    if only.is_some() {
        return;
    }
    let find = |prefix: &str, isa: Isa| {
        loads.iter().find(|w| w.name.starts_with(prefix) && w.name.ends_with(isa.name())).map(Workload::best)
    };
    let small_busy = |isa: Isa| {
        loads.iter().find(|w| w.name.starts_with("sweep of 8 band") && w.name.ends_with(isa.name())).map(|w| {
            let mut b = w.busy.clone();
            b.sort_by(f64::total_cmp);
            b[b.len() / 2]
        })
    };
    let small_gain = |isa: Isa| Some(find("sweep of 8 band", isa)? / find("one batch of 8", isa)?);
    println!("\ntargets (issue 19), on the best wall-clock round:");
    let target = |name: String, value: Option<f64>, goal: f64, unit: &str| match value {
        Some(v) => {
            println!("  {}  {name}: {v:.3e}{unit} (target {goal:.2e})", if v >= goal { "met    " } else { "NOT met" });
        }
        None => println!("  skipped  {name}: this CPU lacks the path"),
    };
    target(
        format!("sweep of 640, both cores, {}", selected.name()),
        find("sweep of 640", selected),
        6e8,
        " run-steps/s",
    );
    target("sweep of 640, both cores, avx2".into(), find("sweep of 640", Isa::Avx2), 3.5e8, " run-steps/s");
    target(format!("one trajectory, {}", selected.name()), find("one trajectory", selected), 1e8, " steps/s");
    for isa in Isa::ALL.into_iter().rev() {
        let name = isa.name();
        target(
            format!("sweep of 8 keeps both cores busy, {name} (median CPU-s per s)"),
            small_busy(isa),
            0.8 * threads,
            "",
        );
        target(format!("sweep of 8 on both cores vs one batch on one, {name}"), small_gain(isa), 1.0, "x");
    }
}
