//! Work spread over threads gives the same bits whatever their number: the snap map's rays
//! and a phase diagram's sweeps, each on 1, 2 and 3 threads (3 is more than these machines'
//! cores: rayon then shares them, and the items land on other threads in another order).

mod common;

use common::solver;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::phase::{self, PhaseKind};
use ribbon_actuator::solver::map::fold_map;
use std::f64::consts::PI;

#[test]
fn the_snap_map_is_the_same_on_any_number_of_threads() {
    let cfg = SimConfig::default_config();
    let s = solver(&cfg);
    // 8 rays a branch (45 deg apart), up to half a turn: folds on some, none on others.
    let one = fold_map(&s, 8, PI, 1).unwrap();
    assert_eq!((one.base.len(), one.inverted.len()), (8, 8));
    assert!(one.base.iter().any(|r| r.travel.is_some()) && one.base.iter().any(|r| r.travel.is_none()));
    for threads in [2, 3] {
        // Bit for bit: every ray starts from a fresh copy of the solver, whatever ran before
        // it on its thread (the Debug form prints each f64's shortest exact representation).
        let many = fold_map(&s, 8, PI, threads).unwrap();
        assert_eq!(format!("{many:?}"), format!("{one:?}"), "{threads} threads");
    }
}

#[test]
fn a_phase_diagrams_sweeps_are_the_same_on_any_number_of_threads() {
    // Four points of Fig. 2a: narrow ribbons that flip and wide ones that fold.
    let all = phase::configs(PhaseKind::FlipFold, &SimConfig::default());
    let configs: Vec<SimConfig> = [0, 7, 14, 50].iter().map(|&k| all[k].clone()).collect();
    let one = phase::run_all(&configs, 1, &|_, _| {});
    assert_eq!(one.len(), 4);
    assert!(one.iter().all(|p| p.error.is_none()), "{one:?}");
    for threads in [2, 3] {
        let many = phase::run_all(&configs, threads, &|_, _| {});
        assert_eq!(format!("{many:?}"), format!("{one:?}"), "{threads} threads");
    }
}
