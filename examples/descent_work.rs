//! The work of the static path, as deterministic counts (not times): the whole default
//! sweep (0 -> 180 deg, phi* to 0.01 deg) at N = 50 and 100, and the one landing descent in
//! it, from the fold to the flipped equilibrium (`Solver::stats`: Hessians, gradients,
//! energies, factorizations, solves).
//!
//! `cargo run --release --example descent_work`

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::continuation::LANDING_NUDGE;
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};

fn main() {
    for n in [50, 100] {
        let mut cfg = SimConfig::default_config();
        cfg.segments = n;
        let mut s = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
        let wall = std::time::Instant::now();
        let res = sweep(&mut s, SweepOptions::default(), |_| {}).unwrap();
        let wall = wall.elapsed().as_secs_f64() * 1e3;
        println!(
            "N = {n}: sweep phi* {:.4} deg, {:?} ({wall:.1} ms, one run)",
            res.phi_star.unwrap().to_degrees(),
            s.stats
        );
        // The landing alone: from the last stable state before the fold, moved to the
        // stages just past it and nudged down its softest mode, as the continuation does.
        let jump = &res.snaps[0].jump;
        let mut d = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
        let mut st = jump.state_before.clone();
        let (_, mode) = d.lowest_mode(&mut st);
        st.set_stage(&d.model, jump.stage_after);
        d.nudge_downhill(&mut st, &mode, LANDING_NUDGE);
        let before = d.stats;
        let wall = std::time::Instant::now();
        let report = d.descend(&mut st).unwrap();
        let wall = wall.elapsed().as_secs_f64() * 1e3;
        let y0 = d.observe(&mut st).y0 / cfg.ribbon.arch_radius;
        println!(
            "N = {n}: landing descent {} iterations to y0/R {y0:.6}, {:?} minus {:?} ({wall:.1} ms)",
            report.iterations, d.stats, before
        );
    }
}
