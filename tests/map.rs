//! The snap map: the first fold along rays of the stage plane, from the base state and from
//! the inverted arch, against the sweeps and the ribbon's symmetries.

mod common;

use common::solver;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::solver::map::fold_map;
use ribbon_actuator::solver::sweep::{SnapKind, SweepOptions, sweep};
use std::f64::consts::PI;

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
    // One stage alone snaps too, later than both together (about 1.8 times).
    let one = map.base[0].travel.expect("the left stage alone snaps");
    assert!(
        one > 1.5 * phi_star && one < 2.0 * phi_star,
        "one-sided {one} vs {phi_star}"
    );
}
