//! The node's control-period budget without DDS: what one 1 ms control period of the
//! simulation costs while a controller turns both stages at their 180 deg/s limit (the
//! ribbon flips every half turn), at N = 50 and 100.
//!
//! `cargo run --release --example node_budget [-- N SECONDS [adaptive|fixed]]`: for the
//! default adaptive steps and for fixed steps of 1e-4 s (the former default), or only the
//! one named (to profile it alone, e.g. under `perf record`), the node's loop body (a
//! command, `advance` of one period, `catch_up`, `observe`) for SECONDS of simulated time
//! (default 3), with the wall time per period (mean, 99th percentile, max), the share of
//! periods over budget, and where the work went (the dynamics' solver and the followed
//! equilibrium's, as counts).

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::Simulation;

fn main() {
    let mut args = std::env::args().skip(1);
    let sizes: Vec<usize> = match args.next().and_then(|a| a.parse().ok()) {
        Some(n) => vec![n],
        None => vec![50, 100],
    };
    let seconds: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(3.0);
    let modes: &[bool] = match args.next().as_deref() {
        Some("adaptive") => &[true],
        Some("fixed") => &[false],
        None => &[true, false],
        Some(other) => {
            eprintln!("node_budget: the third argument is `adaptive` or `fixed`, not `{other}`");
            std::process::exit(2);
        }
    };
    let period = 1e-3;
    for (n, adaptive) in sizes.iter().flat_map(|&n| modes.iter().map(move |&a| (n, a))) {
        let mut cfg = SimConfig::default_config();
        cfg.segments = n;
        if !adaptive {
            // The former default: fixed steps of 1e-4 s.
            cfg.adaptive = false;
            cfg.dt = 1e-4;
        }
        let mut sim = Simulation::new(&cfg).unwrap();
        let rate = cfg.stage.max_speed;
        let mut walls = Vec::new();
        let start = std::time::Instant::now();
        let mut t = 0.0;
        while t < seconds {
            let clock = std::time::Instant::now();
            t += period;
            sim.command([rate * t, rate * t]).unwrap();
            sim.advance(period).unwrap();
            sim.catch_up();
            let _ = sim.observe();
            walls.push(clock.elapsed().as_secs_f64());
        }
        let total = start.elapsed().as_secs_f64();
        let mut sorted = walls.clone();
        sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let over = walls.iter().filter(|w| **w > period).count();
        let c = sim.counters;
        println!(
            "N = {n}, {}: {} periods, real-time factor {:.2}; per period mean {:.0} µs, p99 {:.0} µs, max {:.1} ms; over budget {:.1} %; {} snaps",
            if adaptive {
                "adaptive (default)"
            } else {
                "fixed dt = 1e-4 s"
            },
            walls.len(),
            seconds / total,
            1e6 * total / walls.len() as f64,
            1e6 * sorted[sorted.len() * 99 / 100],
            1e3 * sorted[sorted.len() - 1],
            100.0 * over as f64 / walls.len() as f64,
            sim.events.len()
        );
        println!(
            "  dynamic steps {}, rejected {}, retries {}, Newton {}, factorizations {}, tracking updates {}",
            c.dynamic_steps, c.rejected_steps, c.retries, c.newton_iterations, c.factorizations, c.tracking_updates
        );
        println!("  dynamics solver {:?}", sim.solver.stats);
        println!("  tracker solver  {:?}", sim.tracker().solver.stats);
    }
}
