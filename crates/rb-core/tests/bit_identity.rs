//! Speed work must not move a single bit: every scenario below (every law, trigger source, quantizer mode, plant
//! side option, signal kind and size class) is pinned by a digest of its metrics, its recorded trajectory
//! (r, y, y_q, e, e_q, u and every reset instant) and its metrics run batched and swept. The digests were recorded
//! with the kernels of commit 2f78a9b (before the second speed pass) and hold on every instruction-set level
//! ([`Isa`]) this CPU runs; `PRINT_DIGESTS=1 cargo test --test
//! bit_identity -- --nocapture` prints the table again.

use rb_core::closed_loop::{DiscreteLoop, Metrics, Scenario, Trajectory, simulate_batch_on, simulate_on};
use rb_core::isa::Isa;
use rb_core::lti::ContinuousSs;
use rb_core::quantizer::{Mode, Quantizer};
use rb_core::reset::{Law, Schedule, Source, Trigger};
use rb_core::signal::{Signal, Sine};
use rb_core::sweep::sweep_on;
use rb_core::trigger::{Observer, Shaping};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize};

/// FNV-1a over 64-bit words: a digest that stays the same across Rust releases.
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }

    fn word(&mut self, w: u64) {
        for b in w.to_le_bytes() {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn floats(&mut self, x: &[f64]) {
        self.word(x.len() as u64);
        for v in x {
            self.word(v.to_bits());
        }
    }

    fn metrics(&mut self, m: &Metrics) {
        for v in [m.max_abs_e, m.rms_e, m.max_abs_e_q, m.rms_e_q] {
            self.word(v.to_bits());
        }
        self.word(m.resets_window);
        self.word(m.resets_total);
        match m.divergence {
            None => self.word(0),
            Some(d) => {
                self.word(d.time.to_bits());
                self.word(d.value.to_bits());
                self.word(u64::from(d.signal == "y"));
            }
        }
    }

    fn trajectory(&mut self, t: &Trajectory) {
        for x in [&t.r, &t.y, &t.y_q, &t.e, &t.e_q, &t.u] {
            self.floats(x);
        }
        let resets: Vec<u64> = t.reset.iter().enumerate().filter(|r| *r.1).map(|r| r.0 as u64).collect();
        self.word(resets.len() as u64);
        for r in resets {
            self.word(r);
        }
    }
}

fn lowpass(w: f64) -> ContinuousSs {
    ContinuousSs::new(&[-w], &[w], &[1.0], 0.0).unwrap()
}

fn lead(wd: f64, wt: f64) -> ContinuousSs {
    ContinuousSs::new(&[-wt], &[1.0], &[wt - wt * wt / wd], wt / wd).unwrap()
}

fn mass_plant() -> ContinuousSs {
    ContinuousSs::new(&[0.0, 0.0, 1.0, 0.0], &[1.0, 0.0], &[0.0, 1.0], 0.0).unwrap()
}

/// The paper's CgLp-PID for the mass (4 states), with `extra` low-pass filters after it.
fn cglp_pid(gamma: f64, extra: usize) -> (ContinuousSs, Vec<f64>) {
    let k = 6.0954e5;
    let pi = ContinuousSs::new(&[0.0], &[1.0], &[k * 94.0], k).unwrap();
    let mut c = ContinuousSs::new(&[-160.0], &[160.0], &[1.0], 0.0)
        .unwrap()
        .series(&lead(172.0, 9420.0))
        .series(&lead(530.0, 1680.0))
        .series(&pi);
    let mut rho = vec![gamma, 1.0, 1.0, 1.0];
    for i in 0..extra {
        c = c.series(&lowpass(2e4 + 5e3 * i as f64));
        rho.push(1.0);
    }
    (c, rho)
}

/// The loops of the size classes: (plant order, controller order) (2, 4), (3, 5), (2, 9).
fn loops() -> Vec<Arc<DiscreteLoop>> {
    let (c4, r4) = cglp_pid(0.5, 0);
    let (c5, r5) = cglp_pid(0.3, 1);
    let (c9, r9) = cglp_pid(0.0, 5);
    let actuator = mass_plant().series(&lowpass(3e4));
    vec![
        Arc::new(DiscreteLoop::new(&mass_plant(), &c4, &r4, 1e4).unwrap()),
        Arc::new(DiscreteLoop::new(&actuator, &c5, &r5, 1e4).unwrap()),
        Arc::new(DiscreteLoop::new(&mass_plant(), &c9, &r9, 1e4).unwrap()),
    ]
}

const N: usize = 6_000;

fn base(model: &Arc<DiscreteLoop>, omega: f64) -> Scenario {
    Scenario {
        quantizer: Some(Quantizer::new(5e-3 / 512.0, Mode::Round, None).unwrap()),
        ..Scenario::new(
            Arc::clone(model),
            Schedule::constant(Law::ZeroCrossing).unwrap(),
            Signal::Sines(vec![Sine { amplitude: 5e-3, omega, phase: 0.0 }]),
            N,
            N / 2,
            1e3,
        )
    }
}

/// A named change of the base scenario.
type Variant = (&'static str, Box<dyn Fn(&mut Scenario)>);

fn variants() -> Vec<Variant> {
    let ts = 1e-4;
    let shaping = Arc::new(Shaping::new(&lowpass(1000.0), ts).unwrap());
    let observer = Arc::new(Observer::new(mass_plant().zoh(ts).unwrap(), vec![0.3, 0.02]).unwrap());
    let trig = |law: Law, dwell: usize, source: Source| Trigger { law, dwell, source };
    let law = |t: Trigger| move |s: &mut Scenario| s.schedule = Schedule::constant(t).unwrap();
    let quant = |mode: Mode, sat: Option<(f64, f64)>| {
        move |s: &mut Scenario| s.quantizer = Some(Quantizer::new(5e-3 / 512.0, mode, sat).unwrap())
    };
    let wave: Arc<[f64]> = (0..N).map(|k| 4e-3 * (k as f64 * 7e-3).sin() + 1e-3 * (k as f64 * 0.05).cos()).collect();
    let band: Arc<[f64]> = (0..N).map(|k| 1e-5 + 1e-5 * (k as f64 * 2e-3).sin().abs()).collect();
    vec![
        ("zero_crossing", Box::new(|_: &mut Scenario| {})),
        ("band", Box::new(law(Law::Band(20e-6).into()))),
        ("band_zero", Box::new(law(Law::Band(0.0).into()))),
        ("no_reset", Box::new(law(Law::NoReset.into()))),
        ("ideal_sensor", Box::new(|s: &mut Scenario| s.quantizer = None)),
        ("floor", Box::new(quant(Mode::Floor, None))),
        ("ceil", Box::new(quant(Mode::Ceil, None))),
        ("trunc", Box::new(quant(Mode::Trunc, None))),
        ("round_saturated", Box::new(quant(Mode::Round, Some((-4e-3, 4e-3))))),
        ("noise", Box::new(|s: &mut Scenario| (s.noise_std, s.seed) = (2e-6, 7))),
        ("multisine", {
            Box::new(|s: &mut Scenario| {
                s.reference = Signal::Sines(vec![
                    Sine { amplitude: 5e-3, omega: 31.4, phase: 0.3 },
                    Sine { amplitude: 2e-3, omega: 157.0, phase: -1.0 },
                ]);
            })
        }),
        ("sampled_reference", Box::new(move |s: &mut Scenario| s.reference = Signal::Samples(Arc::clone(&wave)))),
        ("disturbance", {
            Box::new(|s: &mut Scenario| {
                s.disturbance = Signal::Sines(vec![Sine { amplitude: 3.0, omega: 300.0, phase: 0.0 }]);
            })
        }),
        ("sampled_disturbance", {
            Box::new(|s: &mut Scenario| {
                s.disturbance = Signal::Samples((0..N).map(|k| ((k % 97) as f64 - 48.0) * 0.05).collect());
            })
        }),
        ("schedule", {
            Box::new(|s: &mut Scenario| {
                s.schedule =
                    Schedule::new(vec![(0, Law::ZeroCrossing), (2500, Law::Band(20e-6)), (4000, Law::NoReset)])
                        .unwrap();
            })
        }),
        ("delay_2", Box::new(|s: &mut Scenario| s.delay = 2)),
        ("saturation", Box::new(|s: &mut Scenario| s.u_limit = Some((-300.0, 300.0)))),
        ("delay_3_saturation", Box::new(|s: &mut Scenario| (s.delay, s.u_limit) = (3, Some((-300.0, 250.0))))),
        ("dwell", Box::new(law(trig(Law::ZeroCrossing, 20, Source::Error)))),
        ("hysteresis", Box::new(law(Law::Hysteresis { on: 10e-6, off: 40e-6 }.into()))),
        ("adaptive", Box::new(law(Law::Adaptive { kappa: 0.5, window: 50, delta_min: 2e-6 }.into()))),
        ("adaptive_short_window", Box::new(law(Law::Adaptive { kappa: 0.8, window: 7, delta_min: 1e-6 }.into()))),
        ("adaptive_switches", {
            Box::new(|s: &mut Scenario| {
                let adaptive = |window| Law::Adaptive { kappa: 0.5, window, delta_min: 2e-6 };
                s.schedule = Schedule::new(vec![
                    (0, Law::ZeroCrossing),
                    (1500, adaptive(30)),
                    (3000, adaptive(80)),
                    (4000, adaptive(10)),
                    (5000, Law::Band(20e-6)),
                ])
                .unwrap();
            })
        }),
        ("varying_band", {
            Box::new(move |s: &mut Scenario| {
                s.band_signal = Signal::Samples(Arc::clone(&band));
                s.schedule = Schedule::constant(Law::VaryingBand).unwrap();
            })
        }),
        ("shaped", {
            let shaping = Arc::clone(&shaping);
            Box::new(move |s: &mut Scenario| {
                s.shaping = Some(Arc::clone(&shaping));
                s.schedule = Schedule::constant(trig(Law::ZeroCrossing, 0, Source::Shaped)).unwrap();
            })
        }),
        ("observer", {
            let observer = Arc::clone(&observer);
            Box::new(move |s: &mut Scenario| {
                s.observer = Some(Arc::clone(&observer));
                s.schedule = Schedule::constant(trig(Law::Band(2e-6), 10, Source::Observer)).unwrap();
            })
        }),
        ("observer_diverging", {
            // An unstable observer: its estimate overflows to inf and NaN within the run.
            let wild = Arc::new(Observer::new(mass_plant().zoh(ts).unwrap(), vec![-60.0, 3.5]).unwrap());
            Box::new(move |s: &mut Scenario| {
                s.observer = Some(Arc::clone(&wild));
                s.schedule = Schedule::constant(trig(Law::ZeroCrossing, 0, Source::Observer)).unwrap();
            })
        }),
        ("observer_of_order_4", {
            let model = mass_plant().series(&lowpass(3e4)).series(&lowpass(5e4)).zoh(ts).unwrap();
            let big = Arc::new(Observer::new(model, vec![0.3, 0.02, 0.01, 0.005]).unwrap());
            Box::new(move |s: &mut Scenario| {
                s.observer = Some(Arc::clone(&big));
                s.schedule = Schedule::constant(trig(Law::Band(3e-6), 0, Source::Observer)).unwrap();
            })
        }),
        ("mixed_schedule", {
            Box::new(move |s: &mut Scenario| {
                s.shaping = Some(Arc::clone(&shaping));
                s.observer = Some(Arc::clone(&observer));
                s.delay = 1;
                s.schedule = Schedule::new(vec![
                    (0, trig(Law::Hysteresis { on: 5e-6, off: 30e-6 }, 0, Source::Shaped)),
                    (2000, trig(Law::Adaptive { kappa: 0.3, window: 20, delta_min: 1e-6 }, 5, Source::Observer)),
                    (4500, trig(Law::ZeroCrossing, 0, Source::Error)),
                ])
                .unwrap();
            })
        }),
        ("diverging", Box::new(|s: &mut Scenario| s.bound = 4.5e-3)),
    ]
}

/// Every pinned scenario: each variant on the mass loop, the common ones on the larger size classes too.
fn scenarios() -> Vec<(String, Scenario)> {
    let loops = loops();
    let mut out = vec![];
    for (name, f) in variants() {
        for (i, model) in loops.iter().enumerate() {
            if i > 0 && !matches!(name, "zero_crossing" | "band" | "delay_2" | "adaptive" | "observer" | "shaped") {
                continue;
            }
            let mut s = base(model, 50.0 + 10.0 * i as f64);
            f(&mut s);
            out.push((format!("{name}/{i}"), s));
        }
    }
    out
}

/// The digest of a run recorded on `isa` and what it did (resets, or where it diverged).
fn single(isa: Isa, s: &Scenario) -> (u64, String) {
    let stop = AtomicBool::new(false);
    let mut h = Fnv::new();
    let what = match simulate_on(isa, s, true, &stop) {
        Ok((m, t)) => {
            h.metrics(&m);
            h.trajectory(&t.expect("recorded"));
            format!("{} resets, max |e| {:.3e}", m.resets_total, m.max_abs_e)
        }
        Err(rb_core::Error::Divergence { time, value, .. }) => {
            h.word(time.to_bits());
            h.word(value.to_bits());
            format!("diverged at {time} s")
        }
        Err(e) => panic!("{e}"),
    };
    (h.0, what)
}

/// `(name, digest)` recorded at 2f78a9b.
#[rustfmt::skip]
const PINNED: &[(&str, u64)] = &[
    ("zero_crossing/0", 0xc3c9_af8b_8fb9_4fd3), // 427 resets, max |e| 5.882e-5
    ("zero_crossing/1", 0xb99d_54a4_733a_027e), // 205 resets, max |e| 7.613e-5
    ("zero_crossing/2", 0x761f_9317_95ca_f8b1), // 123 resets, max |e| 9.741e-5
    ("band/0", 0xae62_c595_0800_9ca8), // 81 resets, max |e| 1.364e-5
    ("band/1", 0x358d_b632_227f_3f94), // 303 resets, max |e| 1.099e-4
    ("band/2", 0x76f8_23f1_fce4_bc93), // 229 resets, max |e| 2.029e-4
    ("band_zero/0", 0x6f87_ecba_4649_fbc7), // 426 resets, max |e| 5.882e-5
    ("no_reset/0", 0xd36d_f1d0_3cf6_f45e), // 0 resets, max |e| 1.171e-5
    ("ideal_sensor/0", 0x8d09_1cae_d7a2_e98b), // 49 resets, max |e| 1.257e-5
    ("floor/0", 0xfcd3_5580_90ff_f768), // 419 resets, max |e| 5.819e-5
    ("ceil/0", 0xf7ec_2d29_8b7f_993c), // 395 resets, max |e| 5.504e-5
    ("trunc/0", 0xeea7_2ceb_60a2_a8eb), // 437 resets, max |e| 6.956e-5
    ("round_saturated/0", 0xeae1_9fca_1c6c_2dec), // 16 resets, max |e| 6.012e2
    ("noise/0", 0xb4da_9cbf_eec7_f00d), // 489 resets, max |e| 6.149e-5
    ("multisine/0", 0x6b1e_e6bb_82d1_6214), // 107 resets, max |e| 1.703e-4
    ("sampled_reference/0", 0x10d6_c0a9_08b0_b110), // 284 resets, max |e| 6.546e-4
    ("disturbance/0", 0xd229_aebe_dbd2_af2c), // 471 resets, max |e| 6.127e-5
    ("sampled_disturbance/0", 0x67ef_c7b8_b2db_d0a3), // 469 resets, max |e| 5.927e-5
    ("schedule/0", 0xcdd8_abb5_56fb_19e9), // 199 resets, max |e| 1.253e-5
    ("delay_2/0", 0x1b6a_6436_736b_b9d4), // 467 resets, max |e| 6.676e-5
    ("delay_2/1", 0xc7df_cff6_d3e5_46e4), // 341 resets, max |e| 1.177e-4
    ("delay_2/2", 0x2d98_b3e5_81dc_2df8), // 335 resets, max |e| 2.193e-4
    ("saturation/0", 0x6445_e5b4_6d6f_5a55), // 355 resets, max |e| 5.071e-5
    ("delay_3_saturation/0", 0x35cd_607d_f075_b0aa), // 14 resets, max |e| 5.001e0
    ("dwell/0", 0xbb7c_6722_f8a9_87c7), // 158 resets, max |e| 3.569e-5
    ("hysteresis/0", 0x9c0a_d5bf_e793_c133), // 8 resets, max |e| 1.232e-5
    ("adaptive/0", 0x5f04_ab5b_5b0e_119a), // 500 resets, max |e| 5.486e-5
    ("adaptive/1", 0x4eab_4ad6_3492_6cdc), // 339 resets, max |e| 1.066e-4
    ("adaptive/2", 0x4c2e_d5e3_21ea_eedf), // 273 resets, max |e| 2.107e-4
    ("adaptive_short_window/0", 0xe2ac_d60f_a651_a086), // 826 resets, max |e| 7.234e-5
    ("adaptive_switches/0", 0xacf5_8fb8_f79c_b17d), // 418 resets, max |e| 5.382e-5
    ("varying_band/0", 0x440c_32a3_d31d_7f1b), // 155 resets, max |e| 5.270e-5
    ("shaped/0", 0x13e5_05c8_314e_957b), // 45 resets, max |e| 1.818e-5
    ("shaped/1", 0xe0c7_d5d3_8ce0_4dd8), // 43 resets, max |e| 2.844e-5
    ("shaped/2", 0x05f8_2715_1041_0ef2), // 255 resets, max |e| 2.169e-4
    ("observer/0", 0xed25_182d_ac6e_919f), // 57 resets, max |e| 1.974e-5
    ("observer/1", 0xecc4_073e_b198_480b), // 64 resets, max |e| 4.915e-5
    ("observer/2", 0x4b2e_13d3_c65b_7309), // 69 resets, max |e| 9.298e-5
    ("observer_diverging/0", 0xa246_4695_69d5_3731), // 780 resets, max |e| 1.217e-5
    ("observer_of_order_4/0", 0x037a_a374_8eed_cccd), // 157 resets, max |e| 3.619e-5
    ("mixed_schedule/0", 0xb164_d53a_88f6_f7b3), // 172 resets, max |e| 6.758e-5
    ("diverging/0", 0xcb61_2957_e9b6_fca0), // diverged at 0.0223 s
];

/// The levels this CPU runs; the others are skipped with a message.
fn levels() -> Vec<Isa> {
    Isa::ALL
        .into_iter()
        .filter(|i| {
            let ok = i.available();
            if !ok {
                eprintln!("skipped: this CPU or build lacks the {} kernel path", i.name());
            }
            ok
        })
        .collect()
}

fn pinned_on(isa: Isa) {
    let all = scenarios();
    let got: Vec<(String, u64)> = all
        .iter()
        .map(|(n, s)| {
            let (digest, what) = single(isa, s);
            if std::env::var_os("PRINT_DIGESTS").is_some() {
                println!(
                    "    (\"{n}\", 0x{}), // {what}",
                    format!("{digest:016x}")
                        .as_bytes()
                        .chunks(4)
                        .map(|c| std::str::from_utf8(c).unwrap())
                        .collect::<Vec<_>>()
                        .join("_")
                );
            }
            (n.clone(), digest)
        })
        .collect();
    assert_eq!(got.len(), PINNED.len(), "one pinned digest per scenario");
    for ((name, digest), (pinned_name, pinned)) in got.iter().zip(PINNED) {
        assert_eq!(name, pinned_name);
        assert_eq!(digest, pinned, "{name} on {}: the trajectory or metrics moved", isa.name());
    }
}

#[test]
fn every_scenario_is_bit_identical_to_the_pinned_kernels_on_every_isa() {
    for isa in levels() {
        pinned_on(isa);
    }
}

/// The bits of every metric.
fn bits(m: &Metrics) -> Vec<u64> {
    let mut v: Vec<u64> = [m.max_abs_e, m.rms_e, m.max_abs_e_q, m.rms_e_q].iter().map(|x| x.to_bits()).collect();
    v.extend([m.resets_window, m.resets_total]);
    if let Some(d) = m.divergence {
        v.extend([d.time.to_bits(), d.value.to_bits(), d.bound.to_bits(), u64::from(d.signal == "y")]);
    }
    v
}

/// The metrics of `s` in a batch of its own on `isa`; a run that diverges there diverges alone at the same sample.
fn alone(isa: Isa, s: &Scenario) -> Vec<u64> {
    let m = simulate_batch_on(isa, &[s], &AtomicBool::new(false)).unwrap()[0];
    match simulate_on(isa, s, false, &AtomicBool::new(false)) {
        Ok((single, _)) => assert_eq!(bits(&single), bits(&m)),
        Err(rb_core::Error::Divergence { time, signal, value, bound }) => {
            let d = m.divergence.expect("diverged alone, diverges batched");
            assert_eq!((d.time, d.signal, d.value, d.bound), (time, signal, value, bound));
        }
        Err(e) => panic!("{e}"),
    }
    bits(&m)
}

fn batched_on(isa: Isa, all: &[Scenario], want: &[Vec<u64>]) {
    let swept = sweep_on(isa, all, &AtomicBool::new(false), &AtomicUsize::new(0)).unwrap();
    assert_eq!(swept.iter().map(bits).collect::<Vec<_>>(), want, "swept on {}", isa.name());
    // Batches of every width up to 8, mixing lengths, windows and seeds: a run never depends on its batch mates.
    for (i, s) in all.iter().enumerate() {
        let mates: Vec<Scenario> = (1..=i % 8)
            .map(|j| {
                let mut m = s.clone();
                m.n_steps = N - 700 * j;
                m.window_start = (N / 3 + 100 * j).min(m.n_steps - 1);
                m.seed += j as u64;
                m
            })
            .collect();
        let refs: Vec<&Scenario> = std::iter::once(s).chain(&mates).collect();
        let got = simulate_batch_on(isa, &refs, &AtomicBool::new(false)).unwrap();
        assert_eq!(bits(&got[0]), want[i], "scenario {i} in a batch of {} on {}", refs.len(), isa.name());
        for (m, g) in mates.iter().zip(&got[1..]) {
            assert_eq!(bits(g), alone(isa, m), "a mate of scenario {i} on {}", isa.name());
        }
    }
}

#[test]
fn batched_and_swept_metrics_equal_the_single_runs_on_every_isa() {
    let all: Vec<Scenario> = scenarios().into_iter().map(|(_, s)| s).collect();
    let want: Vec<Vec<u64>> = all.iter().map(|s| alone(Isa::detected(), s)).collect();
    for isa in levels() {
        batched_on(isa, &all, &want);
    }
}

#[test]
fn a_small_sweep_split_over_the_threads_equals_the_single_runs_on_every_isa() {
    // Fewer batches than threads: a path with narrower registers (AVX2) splits them into batches of 4.
    for (name, s) in scenarios().into_iter().step_by(7) {
        let few: Vec<Scenario> = (0..6)
            .map(|j| {
                let mut m = s.clone();
                m.n_steps = N - 500 * j;
                m.seed += j as u64;
                m
            })
            .collect();
        for isa in levels() {
            let swept = sweep_on(isa, &few, &AtomicBool::new(false), &AtomicUsize::new(0)).unwrap();
            for (m, got) in few.iter().zip(&swept) {
                assert_eq!(bits(got), alone(isa, m), "{name} in a sweep of {} on {}", few.len(), isa.name());
            }
        }
    }
}

#[test]
fn a_level_the_cpu_lacks_is_an_error_not_a_crash() {
    let s = &scenarios()[0].1;
    for isa in Isa::ALL.into_iter().filter(|i| !i.available()) {
        let err = simulate_on(isa, s, false, &AtomicBool::new(false)).unwrap_err();
        assert!(err.to_string().contains(isa.name()), "{err}");
        assert!(simulate_batch_on(isa, &[s], &AtomicBool::new(false)).is_err());
    }
    assert!(Isa::detected().available());
}
