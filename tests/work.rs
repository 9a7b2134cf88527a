//! Change detectors: the work of the static path as deterministic counts (`Solver::stats`),
//! never times. They hold no physics (a right answer at a new cost may move them, and is
//! then re-measured here with what moved it): they catch a change that quietly makes a
//! piece dearer than docs/BENCHMARKS.md says ("The targets", "What bounds them"),
//! such as a factorization no longer reused or the line search's extrapolation lost, where
//! only a benchmark nobody reran would show it. The counts are those of `cargo run
//! --release --example descent_work`, on the default ribbon at N = 50; each bound leaves a
//! margin for a change of round-off in the path, below what the guarded defects add, and
//! each test's name begins with `change_detector`.

#[path = "../examples/common/work.rs"]
mod work;

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::solver::continuation::Continuation;
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};

/// The one landing descent of the sweep, from the fold to the flipped equilibrium, started
/// as the continuation starts it: 379 shifted Newton iterations and Hessians, 408
/// factorizations and 582 energies, from the fold of the sweep that solves every sample. The
/// counts follow the fold's state at round-off: the energy's Hessian summed in another
/// order (2026-12-22, the same Hessian to round-off) moved them from 373, 386 and 560, and
/// its three variants measured gave 376-379 iterations, 382-408 factorizations and 575-583
/// energies; the samples inside long steps from the branch's cubic gave 376-383 iterations.
/// Its line search extrapolates accepted full steps (the quadratic model reaches about 1e-2
/// along this valley): taking the parabola's trial only where it is higher instead of lower
/// takes 391 iterations, 416 factorizations and 602 energies, and without any extrapolation
/// 386, 386 and 557 (measured on the code of 2026-12-22; docs/BENCHMARKS.md, "The line
/// search's extrapolation"). The iterations, 383 at most (1 % above the measured, above the
/// round-off variants), catch both; the energies, 595 at most, the first again; the
/// factorizations, which round-off alone moves by 7 %, only a defect of more than that.
#[test]
fn change_detector_the_landing_descent_takes_its_measured_work() {
    let cfg = SimConfig::default_config();
    let solved = SweepOptions {
        max_step: SweepOptions::default().step,
        ..SweepOptions::default()
    };
    let res = sweep(&mut work::solver(&cfg), solved, |_| {}).unwrap();
    let (report, landing, mut st) = work::landing_descent(&cfg, &res.snaps[0].jump);
    let [hessians, _, energies, factorizations, _] = work::per(landing, 1);
    // The flipped equilibrium, where the sweep lands (y0/R = 0.4035).
    let y0 = work::solver(&cfg).observe(&mut st).y0 / cfg.ribbon.arch_radius;
    assert!((y0 - 0.4035).abs() < 1e-3, "landed at y0/R = {y0}");
    assert!(
        report.iterations <= 383 && hessians <= 383.0 && factorizations <= 436.0 && energies <= 595.0,
        "{} iterations, {hessians} Hessians, {factorizations} factorizations, {energies} energies (measured 379, 379, 408, 582)",
        report.iterations
    );
}

/// The continuation's steps away from the fold (0 -> 110 deg at the sweep's 0.5 deg) take
/// 1.72 Hessians and factorizations a step: the corrector's, then the converged point's for
/// the lowest eigenvalue where the corrector's is not within `FACTOR_REUSE_DISTANCE`.
/// Without that reuse every step would take 2 or more.
#[test]
fn change_detector_a_continuation_step_takes_under_two_hessians() {
    let cfg = SimConfig::default_config();
    let (mut c, mut st) = work::equilibrium_at(&cfg, 0.0);
    let before = c.stats;
    Continuation::new(&mut c, &mut st, Default::default())
        .advance(&mut st, [1.0, 1.0], 110f64.to_radians())
        .unwrap();
    let [hessians, gradients, _, factorizations, _] = work::per(work::since(c.stats, before), 220);
    assert!(
        hessians <= 1.85 && factorizations <= 1.85 && gradients <= 1.7,
        "per step: {hessians} Hessians, {gradients} gradients, {factorizations} factorizations (measured 1.72, 1.52, 1.72)"
    );
}

/// The hybrid's update of the followed equilibrium (`Tracker::follow` by 0.1 deg onward)
/// takes one Hessian, one factorization and one gradient: the corrector's Newton step from
/// the cubic predictor, its convergence test, and the lowest mode on the corrector's
/// factorization (its point within `FACTOR_REUSE_DISTANCE` of the converged one).
#[test]
fn change_detector_a_quasi_static_update_takes_one_hessian() {
    let updates = 100;
    let [hessians, gradients, _, factorizations, _] = work::per(
        work::follow_updates(&SimConfig::default_config(), 0.1, updates),
        updates,
    );
    assert!(
        hessians <= 1.0 && factorizations <= 1.0 && gradients <= 1.0,
        "per update: {hessians} Hessians, {gradients} gradients, {factorizations} factorizations (measured 1, 1, 1)"
    );
}

/// The realtime tracker's approach to the default ribbon's fold at the stages' speed limit
/// (0.18 deg an update: 180 deg/s at the node's 1 kHz) from 112 deg: the last two updates,
/// which meet the fold (at 115.59 deg, the sweep's), take 44 Hessians of the 20 updates' 99.
/// The last one (39 of them here) used to try the 0.01 deg locating step that the fold's normal form says
/// crosses the fold, whose corrector slid for all its 12 iterations before failing (57 and 112
/// then); that step is declared the fold instead. The bound leaves room for a change of
/// round-off in the path (a few Hessians), below the defect's 13.
#[test]
fn change_detector_the_fold_is_met_without_a_corrector_sliding_past_it() {
    let cfg = SimConfig::default_config();
    let (work, fold) = work::approach_fold(&cfg, 112.0, 0.18);
    assert!(
        (fold.to_degrees() - 115.59).abs() < 0.01,
        "fold at {} deg",
        fold.to_degrees()
    );
    let last_two: usize = work.iter().rev().take(2).map(|w| w.hessians).sum();
    let all: usize = work.iter().map(|w| w.hessians).sum();
    assert!(
        last_two <= 48,
        "the last two updates took {last_two} Hessians (measured 44), all {} updates {all}",
        work.len()
    );
}
