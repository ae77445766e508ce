//! Many independent scenarios at once: grouped by kernel key, sorted by length, packed [`LANES`] to a batch
//! for the SIMD kernel ([`SMALL_LANES`] to a batch where there are fewer batches than threads and
//! [`SMALL_BATCHES`], so that a small sweep still uses every core, and where the build has no kernel of [`LANES`]
//! on the level, [`wide_batches`]), and the batches spread over every core by a
//! private rayon pool (at most one thread per core whatever `RAYON_NUM_THREADS` asks; serial if the pool cannot be
//! built). Each scenario's result depends on its own inputs and seed only, never on the thread count or on which
//! scenarios share its batch.

use crate::closed_loop::{LANES, Metrics, SMALL_BATCHES, SMALL_LANES, Scenario, simulate_batch_on, wide_batches};
use crate::error::{Error, Result};
use crate::isa::Isa;
use rayon::prelude::*;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The process that first used the thread pool. A child forked after that inherits the pool without its
/// threads, so parallel work there would wait forever: a forked child runs its sweeps on one thread.
static POOL_OWNER: OnceLock<u32> = OnceLock::new();

fn forked() -> bool {
    *POOL_OWNER.get_or_init(std::process::id) != std::process::id()
}

/// The worker count of the sweeps' pool and, when the request was not honoured as given, why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PoolSize {
    /// Worker threads, in `1..=available` (1: the sweeps run on the calling thread).
    pub threads: usize,
    /// A sentence for the user when the request was clamped or unreadable (None: as requested).
    pub warning: Option<String>,
}

/// The pool size for a requested thread count (`RAYON_NUM_THREADS`'s text, None if unset) on a machine with
/// `available` cores: the request clamped to `1..=available`, the available parallelism if unset, 0 or
/// unreadable. A clamped or unreadable request gets a warning.
pub fn pool_size(requested: Option<&str>, available: usize) -> PoolSize {
    let available = available.max(1);
    let Some(text) = requested.map(str::trim).filter(|t| !t.is_empty()) else {
        return PoolSize { threads: available, warning: None };
    };
    match text.parse::<u128>() {
        Ok(0) => PoolSize { threads: available, warning: None },
        Ok(n) if n <= available as u128 => PoolSize { threads: n as usize, warning: None },
        Ok(n) => PoolSize {
            threads: available,
            warning: Some(format!(
                "RAYON_NUM_THREADS = {n} asks for more threads than the {available} this machine runs in parallel: \
                 resetband's sweeps use {available}"
            )),
        },
        Err(_) => PoolSize {
            threads: available,
            warning: Some(format!(
                "RAYON_NUM_THREADS = {text:?} is not a whole number of threads: resetband's sweeps use {available}"
            )),
        },
    }
}

/// The sweeps' own pool (never rayon's global one, whose size a huge `RAYON_NUM_THREADS` would set) with the
/// warning of its size; no pool (the sweeps run serially) if it has one thread or could not be built.
struct Pool {
    pool: Option<rayon::ThreadPool>,
    warning: Option<String>,
}

fn pool() -> &'static Pool {
    static POOL: OnceLock<Pool> = OnceLock::new();
    POOL.get_or_init(|| {
        let available = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        let size = pool_size(std::env::var("RAYON_NUM_THREADS").ok().as_deref(), available);
        let built =
            (size.threads > 1).then(|| rayon::ThreadPoolBuilder::new().num_threads(size.threads).build()).transpose();
        match built {
            Ok(pool) => Pool { pool, warning: size.warning },
            Err(e) => Pool {
                pool: None,
                warning: Some(format!("the sweeps' thread pool could not be built ({e}): they run on one thread")),
            },
        }
    })
}

/// Why the sweeps' pool does not have the size asked for (`RAYON_NUM_THREADS` clamped to the available cores,
/// unreadable, or the pool could not be built); None when it has. Builds the pool if needed.
pub fn pool_warning() -> Option<&'static str> {
    pool().warning.as_deref()
}

/// A batch's metrics, each with its scenario's index.
type Indexed = Vec<(usize, Metrics)>;

/// Runs every scenario and returns their metrics in input order. A diverging scenario is flagged in its
/// [`Metrics::divergence`] and the others carry on. `done` counts finished scenarios (for progress bars);
/// `stop` ends the sweep with [`Error::Interrupted`].
pub fn sweep(scenarios: &[Scenario], stop: &AtomicBool, done: &AtomicUsize) -> Result<Vec<Metrics>> {
    sweep_on(Isa::selected(), scenarios, stop, done)
}

/// [`sweep`] on the kernels compiled for `isa` (an error if this CPU lacks it); the results are the same bits on
/// every level.
pub fn sweep_on(isa: Isa, scenarios: &[Scenario], stop: &AtomicBool, done: &AtomicUsize) -> Result<Vec<Metrics>> {
    let isa = isa.check()?;
    for s in scenarios {
        s.validate()?;
    }
    let mut order: Vec<usize> = (0..scenarios.len()).collect();
    order.sort_by_key(|&i| (scenarios[i].kernel_key(), scenarios[i].n_steps));
    let mut batches: Vec<Vec<usize>> = Vec::new();
    for i in order {
        match batches.last_mut() {
            Some(b) if b.len() < LANES && scenarios[b[0]].kernel_key() == scenarios[i].kernel_key() => b.push(i),
            _ => batches.push(vec![i]),
        }
    }
    // The pool the batches run on (None: on this thread).
    let parallel = pool().pool.as_ref().filter(|_| !forked());
    let few = batches.len() < parallel.map_or(1, rayon::ThreadPool::current_num_threads);
    if SMALL_BATCHES && (few || !wide_batches(isa)) {
        batches = batches.iter().flat_map(|b| b.chunks(SMALL_LANES).map(<[usize]>::to_vec)).collect();
    }
    let run = |batch: &Vec<usize>| {
        if stop.load(Ordering::Relaxed) {
            return Err(Error::Interrupted);
        }
        let refs: Vec<&Scenario> = batch.iter().map(|&i| &scenarios[i]).collect();
        let metrics = simulate_batch_on(isa, &refs, stop)?;
        done.fetch_add(batch.len(), Ordering::Relaxed);
        Ok(batch.iter().copied().zip(metrics).collect())
    };
    let results: Vec<Indexed> = match parallel {
        // No more batches than workers: this thread runs the first batch while workers wake for the others
        // (handed the whole sweep, the pool would leave this thread idle and wait for a worker to wake first,
        // which on a cold pool takes about as long as a small batch runs).
        Some(pool) if (1..=pool.current_num_threads()).contains(&batches.len()) => {
            let (first, others) = batches.split_first().expect("at least one batch");
            let rest: Vec<OnceLock<Result<Indexed>>> = others.iter().map(|_| OnceLock::new()).collect();
            let first = pool.in_place_scope(|scope| {
                for (batch, slot) in others.iter().zip(&rest) {
                    let run = &run;
                    scope.spawn(move |_| {
                        slot.get_or_init(|| run(batch));
                    });
                }
                run(first)
            });
            std::iter::once(first)
                .chain(rest.into_iter().map(|slot| slot.into_inner().expect("the scope ran every batch")))
                .collect::<Result<_>>()?
        }
        Some(pool) => pool.install(|| batches.par_iter().with_max_len(1).map(run).collect::<Result<_>>())?,
        None => batches.iter().map(run).collect::<Result<_>>()?,
    };
    let mut out = vec![Metrics::default(); scenarios.len()];
    for (i, m) in results.into_iter().flatten() {
        out[i] = m;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::pool_size;

    #[test]
    fn pool_size_clamps_to_the_available_cores_with_a_warning() {
        assert_eq!(pool_size(None, 4).threads, 4);
        assert_eq!(pool_size(Some("3"), 4), super::PoolSize { threads: 3, warning: None });
        assert_eq!(pool_size(Some("0"), 4).threads, 4);
        let huge = pool_size(Some("100000"), 2);
        assert_eq!(huge.threads, 2);
        assert!(huge.warning.unwrap().contains("RAYON_NUM_THREADS = 100000"));
        let bad = pool_size(Some("many"), 2);
        assert_eq!(bad.threads, 2);
        assert!(bad.warning.unwrap().contains("not a whole number"));
        assert_eq!(pool_size(Some("99999999999999999999999999999999999999999"), 2).threads, 2);
        assert_eq!(pool_size(Some("4"), 0).threads, 1);
    }
}
