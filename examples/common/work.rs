//! The scenes of the static path's work, shared by `examples/descent_work.rs`, which prints
//! their counts (`Solver::stats`) for docs/BENCHMARKS.md, and `tests/work.rs`, which holds
//! them (included there by path: an example and an integration test share no crate).

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::rod::{RodModel, RodState};
use ribbon_actuator::solver::continuation::{Continuation, Jump, LANDING_NUDGE, Tracker};
use ribbon_actuator::solver::{SolveReport, Solver, SolverStats};

/// The configuration of the parameter file `config/<name>` of the repository (also the
/// integration tests', tests/common).
#[allow(dead_code)]
pub fn config_file(name: &str) -> SimConfig {
    let mut p = ribbon_actuator::params::ParamMap::defaults();
    p.load_file(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("config")
            .join(name),
    )
    .expect("a config of the repository");
    SimConfig::from_params(&p).expect("a valid config")
}

/// A solver of `cfg`.
pub fn solver(cfg: &SimConfig) -> Solver {
    Solver::new(RodModel::new(cfg).expect("a valid configuration"), cfg.solver)
}

/// The work from `before` to `after`.
pub fn since(after: SolverStats, before: SolverStats) -> SolverStats {
    SolverStats {
        hessians: after.hessians - before.hessians,
        gradients: after.gradients - before.gradients,
        energies: after.energies - before.energies,
        factorizations: after.factorizations - before.factorizations,
        solves: after.solves - before.solves,
    }
}

/// `work` per unit: Hessians, gradients, energies, factorizations and solves over `units`.
pub fn per(work: SolverStats, units: usize) -> [f64; 5] {
    let u = units as f64;
    [
        work.hessians as f64 / u,
        work.gradients as f64 / u,
        work.energies as f64 / u,
        work.factorizations as f64 / u,
        work.solves as f64 / u,
    ]
}

/// A solver of `cfg` and its equilibrium at `deg` on the branch from the arch at rest (both
/// stages together).
pub fn equilibrium_at(cfg: &SimConfig, deg: f64) -> (Solver, RodState) {
    let mut s = solver(cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    Continuation::new(&mut s, &mut st, Default::default())
        .advance(&mut st, [1.0, 1.0], deg.to_radians())
        .unwrap();
    (s, st)
}

/// The landing descent of `jump` alone, with a fresh solver of `cfg`: from the last stable
/// state before the fold, moved to the stages just past it and nudged down its softest
/// mode, as the continuation starts it. Its report, its work and where it landed.
pub fn landing_descent(cfg: &SimConfig, jump: &Jump) -> (SolveReport, SolverStats, RodState) {
    let mut d = solver(cfg);
    let mut st = jump.state_before.clone();
    let (_, mode) = d.lowest_mode(&mut st);
    st.set_stage(&d.model, jump.stage_after);
    d.nudge_downhill(&mut st, &mode, LANDING_NUDGE);
    let before = d.stats;
    let report = d.descend(&mut st).unwrap();
    (report, since(d.stats, before), st)
}

/// The hybrid's update of the followed equilibrium: the tracker brought on by `step_deg`
/// at a time from the equilibrium at 60 deg, `updates` times after ten that put the
/// branch's memory (the previous points, the step) in place. The updates' work.
pub fn follow_updates(cfg: &SimConfig, step_deg: f64, updates: usize) -> SolverStats {
    let (c, st) = equilibrium_at(cfg, 60.0);
    let mut phi = st.stage[0];
    let mut tracker = Tracker::new(c, st, Default::default());
    let step = step_deg.to_radians();
    for _ in 0..10 {
        phi += step;
        tracker.follow([phi, phi]).unwrap();
    }
    let before = tracker.solver.stats;
    for _ in 0..updates {
        phi += step;
        tracker.follow([phi, phi]).unwrap();
    }
    since(tracker.solver.stats, before)
}

/// The realtime tracker's approach to the first fold of the branch from the arch at rest:
/// brought on by `step_deg` at a time (both stages) from its equilibrium at `from_deg`,
/// stopping at the fold without landing (`Tracker::follow_deferring`, as the node does in
/// `realtime` mode). Each update's work, the last the one that met the fold, and the fold's
/// stage angle (rad).
pub fn approach_fold(cfg: &SimConfig, from_deg: f64, step_deg: f64) -> (Vec<SolverStats>, f64) {
    let (c, st) = equilibrium_at(cfg, from_deg);
    let mut phi = st.stage[0];
    let mut tracker = Tracker::new(c, st, Default::default());
    let step = step_deg.to_radians();
    let mut work = Vec::new();
    loop {
        phi += step;
        assert!(phi < std::f64::consts::PI, "no fold before 180 deg");
        let before = tracker.solver.stats;
        let (jumps, fold) = tracker.follow_deferring([phi, phi]).unwrap();
        assert!(jumps.is_empty(), "a saddle-node stops the tracker before any landing");
        work.push(since(tracker.solver.stats, before));
        if let Some(fold) = fold {
            return (work, fold.stage_at_fold[0]);
        }
    }
}
