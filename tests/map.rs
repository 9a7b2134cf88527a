//! The snap map: the first fold along rays of the stage plane, from the base state and from
//! the inverted arch, against the sweeps and the ribbon's symmetries.

mod common;

use common::{config_file, solver};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::rod::RodState;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
use ribbon_actuator::solver::map::{RayFold, fold_along, fold_map, ray_direction};
use ribbon_actuator::solver::sweep::{SnapKind, SweepOptions, sweep};
use std::f64::consts::PI;

/// Two locations of the same fold agree within 0.01 deg (each is located to half the 0.01 deg
/// interval), in the same kind of snap.
fn same_fold(followed: &RayFold, mapped: &RayFold, what: &str) {
    let tol = 0.01f64.to_radians();
    assert_eq!(followed.kind, mapped.kind, "{what}");
    assert_eq!(followed.direction, mapped.direction, "{what}");
    match (followed.fold, mapped.fold) {
        (Some(f), Some(g)) => assert!(
            (f[0] - g[0]).abs() <= tol && (f[1] - g[1]).abs() <= tol,
            "{what}: followed {f:?}, mapped {g:?}"
        ),
        (None, None) => {}
        other => panic!("{what}: {other:?}"),
    }
}

#[test]
fn the_snap_map_has_the_ribbons_symmetries_and_the_sweeps_folds() {
    let cfg = SimConfig::default_config();
    let s = solver(&cfg);
    // 24 rays, 15 deg apart, each up to a full turn.
    let map = fold_map(&s, 24, 2.0 * PI, 2).unwrap();
    assert_eq!(map.base.len(), 24);
    assert_eq!(map.inverted.len(), 24);
    let inv = map.inverted_at.expect("the diagonal flips");
    assert!((inv[0] - PI).abs() < 1e-12 && (inv[1] - PI).abs() < 1e-12);
    // Every fold located to 0.005 deg (half the 0.01 deg interval): two locations of the
    // same fold agree within 0.01 deg.
    let tol = 0.01f64.to_radians();
    // The diagonal ray is the paper's protocol: the sweep's phi*.
    let mut sv = solver(&cfg);
    let res = sweep(&mut sv, SweepOptions::default(), |_| {}).unwrap();
    let phi_star = res.phi_star.unwrap();
    let diag = &map.base[3];
    assert!((diag.angle - PI / 4.0).abs() < 1e-12);
    assert_eq!(diag.kind, Some(SnapKind::Flip));
    assert!((diag.travel.unwrap() - phi_star).abs() <= tol, "{diag:?} vs {phi_star}");
    for k in 0..24 {
        let (b, i) = (&map.base[k], &map.inverted[k]);
        // Turned inside out, the arch at (pi, pi) + t u is the arch at t u: the inverted
        // branch folds after the same travel along every ray.
        match (b.travel, i.travel) {
            (Some(tb), Some(ti)) => assert!((tb - ti).abs() <= tol, "ray {k}: {tb} vs {ti}"),
            (None, None) => {}
            other => panic!("ray {k}: {other:?}"),
        }
        // Mirror symmetry x -> -x swaps the stages: the ray at angle a folds where the ray at
        // 90 deg - a does, with the stages swapped.
        let m = &map.base[(24 + 6 - k) % 24];
        match (b.fold, m.fold) {
            (Some(f), Some(g)) => {
                assert!(
                    (f[0] - g[1]).abs() <= tol && (f[1] - g[0]).abs() <= tol,
                    "ray {k}: {f:?} vs {g:?}"
                )
            }
            (None, None) => {}
            other => panic!("ray {k} and its mirror: {other:?}"),
        }
    }
    // The map follows a quarter of the base rays and mirrors them (x -> -x swaps the stages,
    // y -> -y turns them the other way): rays followed from the base state meet the same
    // folds as the mirrored ones, in the same kinds of snap. Every third ray: rays 0 and 3
    // are followed, the others mirrored from rays 0-3 by each of the mirrors. Measured: within
    // 6e-8 deg of each other (the solver's tolerance carried through the folds' location).
    let every_third = |from: &RodState, mapped: &[RayFold], what: &str| {
        for k in (0..24).step_by(3) {
            let u = ray_direction(2.0 * PI * k as f64 / 24.0);
            let followed = fold_along(&mut solver(&cfg), from, u, 2.0 * PI).unwrap();
            same_fold(&followed, &mapped[k], &format!("{what} ray {k}"));
        }
    };
    let mut b0 = s.model.base_state();
    solver(&cfg).newton(&mut b0).unwrap();
    every_third(&b0, &map.base, "base");
    // The inverted rays are the base rays moved by (pi, pi) (the arch with its directors
    // turned by pi): rays followed from the inverted arch itself, where the diagonal's
    // continuation leaves it, meet the same folds, in the same kinds of snap. Every third
    // ray, so that each kind of fold of the map is among them (one stage alone, both
    // together, the antisymmetric ones). Measured: within 2e-6 deg of each other, far inside
    // the 0.01 deg interval.
    let mut st = s.model.base_state();
    let mut sv = solver(&cfg);
    sv.newton(&mut st).unwrap();
    Continuation::new(&mut sv, &mut st, ContinuationOptions::default())
        .advance(&mut st, [1.0, 1.0], PI)
        .unwrap();
    every_third(&st, &map.inverted, "inverted");
    // One stage alone snaps too, later than both together (about 1.8 times).
    let one = map.base[0].travel.expect("the left stage alone snaps");
    assert!(
        one > 1.5 * phi_star && one < 2.0 * phi_star,
        "one-sided {one} vs {phi_star}"
    );
}

/// Gravity along x breaks the mirror x -> -x (it pulls the ribbon toward one clamp) but keeps
/// y -> -y: the map then follows every ray that mirror does not give, and each ray, followed
/// or mirrored, meets the fold that a ray followed on its own meets. Eight rays, a full turn.
#[test]
fn with_gravity_along_x_only_the_mirror_it_keeps_is_used() {
    let mut cfg = SimConfig::default_config();
    cfg.gravity = nalgebra::Vector3::new(2.0, 0.0, -9.81);
    let s = solver(&cfg);
    let map = fold_map(&s, 8, 2.0 * PI, 2).unwrap();
    let mut b0 = s.model.base_state();
    solver(&cfg).newton(&mut b0).unwrap();
    let mut folds = 0;
    for (k, mapped) in map.base.iter().enumerate() {
        let direct = fold_along(
            &mut solver(&cfg),
            &b0,
            ray_direction(2.0 * PI * k as f64 / 8.0),
            2.0 * PI,
        )
        .unwrap();
        same_fold(&direct, mapped, &format!("ray {k}"));
        folds += usize::from(direct.fold.is_some());
    }
    assert_eq!(folds, 8);
    // Swapped, the left stage alone is not the right stage alone any more: a map that used
    // the broken mirror would have put ray 2's fold where ray 0's is (measured 0.39 deg apart).
    let (left, right) = (map.base[0].travel.unwrap(), map.base[2].travel.unwrap());
    assert!((left - right).abs() > 0.01f64.to_radians(), "{left} vs {right}");
}

/// A fold whose jump is small (0.005 R) and whose bistable stretch is shorter than the
/// continuation's 0.5 deg step: the wide ribbon's ray at 102.5 deg, where the lowest
/// eigenvalue falls like the square root of the distance to the fold at 42.497 deg of
/// travel (measured with 0.01 deg steps: 1444 1/s² at 42.49 deg, against 15 140 at 38.5 deg).
/// A step across it landed on the branch past it, and the reversibility test passed it (the
/// branch past the fold does not reach back to the step's start, and the descent it then
/// makes returns to the branch left), so the ray reported the next fold, at 69.2 deg. A step
/// whose eigenvalue rises after falling while the state moved unlike the branch before it is
/// now halved until it is a locating step.
#[test]
fn a_small_jump_shorter_than_a_step_is_not_stepped_over() {
    let cfg = config_file("wide.yaml");
    let mut s = solver(&cfg);
    let mut b0 = s.model.base_state();
    s.newton(&mut b0).unwrap();
    let ray = fold_along(&mut s, &b0, ray_direction(102.5f64.to_radians()), PI).unwrap();
    let travel = ray.travel.expect("a fold within half a turn").to_degrees();
    // Located to 0.005 deg (half the 0.01 deg interval), against the 0.01 deg steps' 42.497.
    assert!((travel - 42.497).abs() < 0.01, "first fold at {travel} deg of travel");
    assert_eq!(ray.kind, Some(SnapKind::Other));
}
