//! The work of the static path, as deterministic counts (not times): the whole default
//! sweep (0 -> 180 deg, phi* to 0.01 deg) at N = 50 and 100, and the one landing descent in
//! it, from the fold to the flipped equilibrium; the continuation's steps away from the
//! fold (0 -> 110 deg, at the sweep's 0.5 deg); and a quasi-static update, both as
//! `benches/equilibrium.rs` measures it (`Solver::track` by 0.1 deg, back and forth: a
//! tangent predictor and the corrector) and as the hybrid makes it (`Tracker::follow` by
//! 0.1 and 0.01 deg, onward: the quadratic predictor, the corrector and the lowest mode
//! for the fold's test), and the realtime tracker's approach to the fold at the stages' speed
//! limit (`Tracker::follow_deferring` by 0.18 deg). Counts from `Solver::stats`: Hessians,
//! gradients, energies, factorizations, solves; wall times are of one run, for orientation only.
//!
//! `cargo run --release --example descent_work`

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::solver::SolverStats;
use ribbon_actuator::solver::continuation::Continuation;
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};

#[path = "common/work.rs"]
mod work;

/// Work per unit, as text.
fn per(work: SolverStats, units: usize) -> String {
    let [h, g, e, f, s] = work::per(work, units);
    format!("{h:.2} Hessians, {g:.2} gradients, {e:.2} energies, {f:.2} factorizations, {s:.2} solves")
}

fn main() {
    for n in [50, 100] {
        let mut cfg = SimConfig::default_config();
        cfg.segments = n;
        let mut s = work::solver(&cfg);
        let wall = std::time::Instant::now();
        let res = sweep(&mut s, SweepOptions::default(), |_| {}).unwrap();
        let wall = wall.elapsed().as_secs_f64() * 1e3;
        println!(
            "N = {n}: sweep phi* {:.4} deg, {:?} ({wall:.1} ms, one run)",
            res.phi_star.unwrap().to_degrees(),
            s.stats
        );
        // The landing alone, as the continuation starts it.
        let wall = std::time::Instant::now();
        let (report, landing, mut st) = work::landing_descent(&cfg, &res.snaps[0].jump);
        let wall = wall.elapsed().as_secs_f64() * 1e3;
        let y0 = work::solver(&cfg).observe(&mut st).y0 / cfg.ribbon.arch_radius;
        println!(
            "N = {n}: landing descent {} iterations to y0/R {y0:.6}, {landing:?} ({wall:.1} ms, the mode and the nudge included)",
            report.iterations
        );
        // The continuation away from the fold: 220 steps of 0.5 deg.
        let (mut c, mut st) = work::equilibrium_at(&cfg, 0.0);
        let before = c.stats;
        Continuation::new(&mut c, &mut st, Default::default())
            .advance(&mut st, [1.0, 1.0], 110f64.to_radians())
            .unwrap();
        println!(
            "N = {n}: continuation 0 -> 110 deg, per 0.5 deg step: {}",
            per(work::since(c.stats, before), 220)
        );
        // The bench's update: back and forth by 0.1 deg about 60 deg.
        let (mut c, mut st) = work::equilibrium_at(&cfg, 60.0);
        let step = 0.1f64.to_radians();
        let updates = 1000;
        let mut sign = 1.0;
        let before = c.stats;
        for _ in 0..updates {
            st = c.track(&mut st, [sign, sign], step, None).unwrap();
            sign = -sign;
        }
        println!(
            "N = {n}: Solver::track by 0.1 deg (the bench's update), per update: {}",
            per(work::since(c.stats, before), updates)
        );
        // The realtime tracker's approach to the fold at the speed limit: 0.18 deg an update.
        let (approach, fold) = work::approach_fold(&cfg, 112.0, 0.18);
        let hessians: Vec<usize> = approach.iter().map(|w| w.hessians).collect();
        println!(
            "N = {n}: Tracker::follow_deferring by 0.18 deg from 112 deg to the fold at {:.4} deg, Hessians per update: {hessians:?}",
            fold.to_degrees()
        );
        // The hybrid's update: the tracker brought on by 0.1 or 0.01 deg at a time.
        for step_deg in [0.1, 0.01] {
            let updates = 100;
            println!(
                "N = {n}: Tracker::follow by {step_deg} deg (the hybrid's update), per update: {}",
                per(work::follow_updates(&cfg, step_deg, updates), updates)
            );
        }
    }
}
