//! Independent work on every core: the snap map's rays ([`crate::solver::map::fold_map`]),
//! the phase diagrams' sweeps ([`crate::phase::run_all`]) and the pareto study's runs, each a
//! pure function of its item, spread over a pool of `jobs` threads (rayon's work stealing)
//! and returned in the items' order. No item sees another's work (each starts from the same
//! inputs, its solver a fresh copy, never one warmed by the item before it), so the results
//! are the same bits whatever the number of threads and whichever thread ran which item
//! (`tests/parallel.rs`).
//!
//! (The node's own threads are not here: the scout and the landing run beside a control
//! loop at a lower priority, [`crate::background`], where work spread over both cores would
//! take the loop's.)

use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The number of threads a command uses by default: the cores there are (1 if unknown).
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The calling thread's CPU time (s): its own work, without the time its core went to
/// another thread or, on a virtual machine, to the host; what a run would take alone on an
/// idle core, whatever ran beside it. (The process's wall clock elsewhere than Linux.)
pub fn thread_cpu_time() -> f64 {
    #[cfg(target_os = "linux")]
    {
        let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: `t` is a valid timespec for the call to fill.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0 {
            return t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9;
        }
    }
    use std::sync::OnceLock;
    static START: OnceLock<std::time::Instant> = OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed().as_secs_f64()
}

/// `f` of each of `items` on `jobs` threads (at least 1), in the items' order;
/// `progress(done, total)` after each item (from the thread that finished it).
pub fn ordered_map<T: Sync, R: Send>(
    items: &[T],
    jobs: usize,
    f: impl Fn(&T) -> R + Sync,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<R> {
    let done = AtomicUsize::new(0);
    let total = items.len();
    let run = |item: &T| {
        let r = f(item);
        progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
        r
    };
    if jobs <= 1 {
        return items.iter().map(run).collect();
    }
    match rayon::ThreadPoolBuilder::new().num_threads(jobs).build() {
        Ok(pool) => pool.install(|| items.par_iter().map(run).collect()),
        // No thread to be had (a process at its thread limit): the same results, in turn.
        Err(_) => items.iter().map(run).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_are_in_order_and_progress_counts_every_item() {
        let items: Vec<u64> = (0..100).collect();
        let seen = AtomicUsize::new(0);
        let progress = |done: usize, total: usize| {
            assert!(done >= 1 && done <= total && total == 100);
            seen.fetch_add(1, Ordering::Relaxed);
        };
        for jobs in [0, 1, 2, 7] {
            seen.store(0, Ordering::Relaxed);
            let out = ordered_map(&items, jobs, |x| x * x, &progress);
            assert_eq!(out, items.iter().map(|x| x * x).collect::<Vec<_>>(), "jobs = {jobs}");
            assert_eq!(seen.load(Ordering::Relaxed), 100, "jobs = {jobs}");
        }
    }
}
