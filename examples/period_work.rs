//! The distribution of one control period's work while a controller cycles both stages
//! 0 <-> 180 deg at their speed limit with no dwell (each reversal as soon as the stages
//! arrive), the ribbon flipping on every half cycle: what the node's simulation thread does
//! each 1 ms period (the commands, [`Actuator::period`], the landing taken as soon as it is
//! ready, [`Actuator::view`]) without DDS.
//!
//! `cargo run --release --example period_work [-- CYCLES N...] [--sync]`: for each N
//! (default 24 50 100) and CYCLES full cycles (default 5), one row: the periods, the load (their
//! work's sum over their simulated time: above 1 the loop cannot keep up), their work's p50,
//! p99, p99.9 and max (ms), the periods over the 1 ms budget, the snaps, and the work of
//! the periods in which a snap began (max). Paced to the wall clock as the node's realtime
//! loop is (a period ahead of it waits), so that the scout and the landing share the two
//! cores with the loop as in the node. With `--sync` the landing past each fold is
//! computed in the period of the onset (the library's default), as the node did before it
//! moved it off the control thread; both rows for each N with `--both`. Each N has two rows:
//! the work in wall time (what a controller waits for) and in the thread's CPU time (its own
//! work, without the time the scheduler, or a virtual machine's host, gave its core to
//! another). `--explain` prints, for each period over budget, where its work went; `--counts`
//! the dynamics' work over the whole run (deterministic with `--sync`, where no landing waits
//! for the wall clock).

use ribbon_actuator::actuator::Actuator;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::parallel::thread_cpu_time as thread_cpu;
use std::time::Instant;

const PERIOD: f64 = 1e-3;

/// The `q`-quantile of sorted `v`.
fn quantile(v: &[f64], q: f64) -> f64 {
    let k = ((v.len() as f64 - 1.0) * q).round() as usize;
    v[k.min(v.len() - 1)]
}

fn run(n: usize, cycles: usize, defer: bool, explain: bool, counts: bool) {
    let mut cfg = SimConfig::default_config();
    cfg.segments = n;
    let mut a = Actuator::new(&cfg, 4.0 * std::f64::consts::PI).expect("the default ribbon");
    a.defer_landings(defer);
    let targets = [std::f64::consts::PI, 0.0];
    let mut leg = 0;
    a.command([targets[0]; 2]);
    let (mut works, mut cpus) = (Vec::new(), Vec::new());
    let (mut onset_works, mut onset_cpus) = (Vec::new(), Vec::new());
    let mut last_onset = None;
    let mut snaps = 0;
    // Paced as the node's realtime loop: a period ahead of the wall clock waits for it.
    let start = Instant::now();
    while leg < 2 * cycles {
        let c0 = a.simulation().counters;
        let ts0 = a.simulation().tracker().solver.stats;
        let clock = Instant::now();
        let cpu0 = thread_cpu();
        if a.landing_ready() {
            a.take_landing();
        }
        let t_take = clock.elapsed().as_secs_f64();
        let _ = a.period(PERIOD);
        let t_period = clock.elapsed().as_secs_f64();
        let (view, _) = a.view();
        let t_view = clock.elapsed().as_secs_f64();
        snaps += a.take_events().len();
        let work = clock.elapsed().as_secs_f64();
        let cpu = thread_cpu() - cpu0;
        works.push(work);
        cpus.push(cpu);
        if explain && work > PERIOD {
            let c = a.simulation().counters;
            let ts = a.simulation().tracker().solver.stats;
            // (The tracker's counts include a landing's when it takes the landing's solver.)
            eprintln!(
                "t = {:.4} s: {:.2} ms, {:.2} ms of CPU (taking a landing {:.2}, the period {:.2}, the view {:.2}); {} steps, {} Newton iterations, {} rejected, {} factorizations, {} retries; {} tracker updates, {} Hessians; {:?}{}",
                view.time,
                work * 1e3,
                cpu * 1e3,
                t_take * 1e3,
                (t_period - t_take) * 1e3,
                (t_view - t_period) * 1e3,
                c.dynamic_steps - c0.dynamic_steps,
                c.newton_iterations - c0.newton_iterations,
                c.rejected_steps - c0.rejected_steps,
                c.factorizations - c0.factorizations,
                c.retries - c0.retries,
                c.tracking_updates - c0.tracking_updates,
                ts.hessians.saturating_sub(ts0.hessians),
                view.mode,
                if view.snapping.is_some() { ", snapping" } else { "" }
            );
        }
        if view.snapping.is_some() && view.snapping != last_onset {
            onset_works.push(work);
            onset_cpus.push(cpu);
        }
        last_onset = view.snapping;
        // No dwell: the next leg as soon as both stages have arrived.
        let target = targets[leg % 2];
        if view.stage.iter().all(|p| (p - target).abs() < 1e-12) {
            leg += 1;
            a.command([targets[leg % 2]; 2]);
        }
        let ahead = view.time - start.elapsed().as_secs_f64();
        if ahead > 0.0 {
            std::thread::sleep(std::time::Duration::from_secs_f64(ahead));
        }
    }
    let c = a.simulation().counters;
    let totals = format!(
        "{} dynamic steps, {} Newton iterations, {} factorizations, {} rejected, {} retried",
        c.dynamic_steps, c.newton_iterations, c.factorizations, c.rejected_steps, c.retries
    );
    for (clock, v, onsets) in [("wall", &mut works, &onset_works), ("cpu", &mut cpus, &onset_cpus)] {
        let onset_max = onsets.iter().copied().fold(0.0, f64::max);
        let load = v.iter().sum::<f64>() / (v.len() as f64 * PERIOD);
        let over = v.iter().filter(|w| **w > PERIOD).count();
        v.sort_by(|x, y| x.total_cmp(y));
        println!(
            "{n:>4} {:>6} {clock:>5} {:>7} {:>6.2} {:>8.3} {:>8.3} {:>8.3} {:>8.2} {:>6} {:>6} {:>10.3}",
            if defer { "off" } else { "in" },
            v.len(),
            load,
            quantile(v, 0.5) * 1e3,
            quantile(v, 0.99) * 1e3,
            quantile(v, 0.999) * 1e3,
            v.last().copied().unwrap_or(0.0) * 1e3,
            over,
            snaps,
            onset_max * 1e3
        );
    }
    if counts {
        println!("{n:>4} {:>6} work  {totals}", if defer { "off" } else { "in" });
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sync = args.iter().any(|a| a == "--sync");
    let both = args.iter().any(|a| a == "--both");
    let explain = args.iter().any(|a| a == "--explain");
    let counts = args.iter().any(|a| a == "--counts");
    let mut numbers = args.iter().filter_map(|a| a.parse::<usize>().ok());
    let cycles = numbers.next().unwrap_or(5);
    let sizes: Vec<usize> = numbers.collect();
    let sizes = if sizes.is_empty() { vec![24, 50, 100] } else { sizes };
    println!("{cycles} cycles 0 <-> 180 deg at the speed limit, no dwell; work per 1 ms control period (ms)");
    println!(
        "{:>4} {:>6} {:>5} {:>7} {:>6} {:>8} {:>8} {:>8} {:>8} {:>6} {:>6} {:>10}",
        "N", "land", "clock", "periods", "load", "p50", "p99", "p99.9", "max", ">1ms", "snaps", "onset max"
    );
    for n in sizes {
        if both || sync {
            run(n, cycles, false, explain, counts);
        }
        if both || !sync {
            run(n, cycles, true, explain, counts);
        }
    }
}
