//! The fold located to its claimed 0.01 deg, held by an estimate that does not use the
//! code's fold search: the fold's normal form fitted to equilibria solved short of it.
//!
//! Near a fold of the branch, with `s` the branch's arc length from the fold, the stage
//! travel and the lowest eigenvalue of `H v = lambda M v` are smooth in `s`:
//! `phi = phi* - c s² + O(s³)` and `lambda = k s + O(s²)`. Eliminating `s`,
//! `phi = phi* + p2 lambda² + p3 lambda³ + p4 lambda⁴ + O(lambda⁵)`: linear in the unknowns,
//! so a least-squares fit over equilibria at known angles short of the fold gives `phi*` as
//! its intercept. The equilibria come from the continuation (which only follows the branch
//! here, at angles chosen by the test), the eigenvalues from a dense eigensolver.
//!
//! The sweep, the scout's `fold_along` and the simulation's tracker each locate the fold
//! with a search of their own, to an interval of the 0.01 deg claimed (`docs/results.md`,
//! `docs/model.md`) reported at its middle; each must be within half of it of the fit, along
//! the paper's diagonal at N = 50 and 100 and for one stage alone. Any of their locating
//! intervals made 20 times wider fails this (checked by hand, docs/TESTING.md).

mod common;

use common::{generalized_modes, solver};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::Simulation;
use ribbon_actuator::rod::RodState;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
use ribbon_actuator::solver::map::fold_along;
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};

/// The claim (deg).
const CLAIM: f64 = 0.01;

/// Distances (deg) short of the located fold at which the branch is solved first,
/// geometric from 1 deg to 0.01 deg.
const COARSE: [f64; 12] = [1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.13, 0.09, 0.065, 0.045, 0.03, 0.01];

/// Distances (deg) short of the first fit's fold at which it is solved again, geometric
/// from 0.2 deg to 0.002 deg.
const FINE: [f64; 14] = [
    0.2, 0.14, 0.1, 0.07, 0.05, 0.035, 0.025, 0.018, 0.013, 0.009, 0.0065, 0.0045, 0.003, 0.002,
];

/// The intercept (deg) of `phi = phi* + p2 lambda² + .. + p_degree lambda^degree` fitted by
/// least squares to the points `(phi deg, lambda)`.
fn intercept(points: &[(f64, f64)], degree: i32) -> f64 {
    // lambda scaled by its largest value, so that the columns are of order one.
    let scale = points.iter().map(|p| p.1).fold(0.0, f64::max);
    let a = nalgebra::DMatrix::from_fn(points.len(), degree as usize, |i, j| {
        if j == 0 {
            1.0
        } else {
            (points[i].1 / scale).powi(j as i32 + 1)
        }
    });
    let b = nalgebra::DVector::from_iterator(points.len(), points.iter().map(|p| p.0));
    let x = a.svd(true, true).solve(&b, 1e-14).expect("least squares");
    x[0]
}

/// The stable equilibrium at stage angles `dir * t` (rad) on the base branch, with the
/// solver whose last factorization is of it.
fn follow(cfg: &SimConfig, dir: [f64; 2], t: f64) -> (Solver, RodState) {
    let mut s = solver(cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    let jumps = Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, dir, t)
        .unwrap();
    assert!(jumps.is_empty(), "a jump before {t} rad");
    (s, st)
}

/// The branch's points `(travel deg along dir, lowest eigenvalue)` at `distances` (deg,
/// decreasing) short of `near`, as far as the branch goes: past its fold the continuation
/// jumps or fails, and the points so far are all.
fn points_short_of(cfg: &SimConfig, dir: [f64; 2], near: f64, distances: &[f64]) -> Vec<(f64, f64)> {
    let mut at = near - distances[0];
    let (mut s, mut st) = follow(cfg, dir, at.to_radians());
    let mut cont = Continuation::new(&mut s, &mut st, ContinuationOptions::default());
    let mut points = Vec::new();
    for d in distances {
        let to = near - d;
        if to > at
            && cont
                .advance(&mut st, dir, (to - at).to_radians())
                .map_or(true, |jumps| !jumps.is_empty())
        {
            break;
        }
        at = to;
        let mut probe = st.clone();
        let lambda = generalized_modes(cont.solver, &mut probe)[0].0;
        assert!(lambda > 0.0, "unstable at {to} deg: {lambda}");
        points.push((to, lambda));
    }
    points
}

/// The fold's travel (deg along `dir`) from the normal form, seeded by the fold located at
/// `located` (deg) but not depending on it; and the fit's spread (deg).
///
/// A first fit over points from 1 deg short of `located` gives a first fold; the points
/// from 0.2 to 0.002 deg short of that one give the next, until it stays put. The reference
/// is the fit with `lambda³` over the nearer half of those points (0.013 to 0.002 deg short,
/// where the next term, `lambda⁴`, moves it by 2e-6 to 2e-5 deg); its spread is its distance
/// to the fit with `lambda⁴` over all of them (a range 15 times wider, measured 5e-6 to
/// 4e-5 deg).
fn normal_form_fold(cfg: &SimConfig, dir: [f64; 2], located: f64) -> (f64, f64) {
    let coarse = points_short_of(cfg, dir, located, &COARSE);
    assert!(coarse.len() >= 6, "only {} points short of {located} deg", coarse.len());
    let first = intercept(&coarse, 3);
    // The fine points again from each fit's fold until the fit stays put (the first fit can
    // be off by some 0.01 deg, when lambda³ does not hold over a whole degree).
    let mut reference = first;
    for _ in 0..4 {
        let fine = points_short_of(cfg, dir, reference, &FINE);
        assert!(fine.len() >= 8, "only {} points short of {reference} deg", fine.len());
        let previous = reference;
        reference = intercept(&fine[fine.len() / 2..], 3);
        let wide = intercept(&fine, 4);
        let (last, lambda) = *fine.last().unwrap();
        eprintln!(
            "normal form: fold at {reference:.6} deg (first fit {first:.5}, over all the fine points {wide:.6}); branch solved up to {last:.5} deg, lambda {lambda:.3e} there",
        );
        // The branch exists up to the last point solved: a bound the fit must respect.
        assert!(
            last < reference,
            "solved at {last} deg, past the fit's fold {reference}"
        );
        if (reference - previous).abs() < SPREAD {
            return (reference, (reference - wide).abs());
        }
    }
    panic!("the fit does not settle near {reference} deg");
}

/// Largest spread of the reference fit (deg) for it to referee the locating: a hundredth of
/// the claim (measured 5e-6 to 4e-5 deg).
const SPREAD: f64 = 1e-4;

/// Checks a located fold (deg) against the normal form's. A fold located to 0.01 deg lies in
/// an interval that wide and is reported at its middle: within half of it of the true fold,
/// and of the reference within that plus the reference's own spread.
fn within_claim(what: &str, located: f64, reference: f64, spread: f64) {
    assert!(spread < SPREAD, "{what}: the fit's spread {spread} deg");
    let err = located - reference;
    eprintln!("{what}: located {located:.5} deg, normal form {reference:.5}, off by {err:+.5}");
    assert!(
        err.abs() <= 0.5 * CLAIM + SPREAD,
        "{what}: {located} deg against the normal form's {reference}"
    );
}

/// The simulation's onset (deg along `dir`) driving the stages from 2 deg short of `rough`
/// at `speed` deg/s.
fn tracker_onset(cfg: &SimConfig, dir: [f64; 2], rough: f64, speed: f64) -> f64 {
    let start = rough - 2.0;
    let mut sim = Simulation::from_equilibrium(cfg, follow(cfg, dir, start.to_radians()).1).unwrap();
    sim.drive.limits.max_speed = speed.to_radians();
    let end = (rough + 3.0).to_radians();
    sim.command([dir[0] * end, dir[1] * end]).unwrap();
    while sim.events.is_empty() && sim.snap_in_progress().is_none() {
        assert!(!sim.drive.settled(), "no onset up to {} deg", rough + 3.0);
        sim.advance(1e-3).unwrap();
    }
    let onset = sim
        .snap_in_progress()
        .map(|p| p.0)
        .unwrap_or_else(|| sim.events[0].stage_at_onset);
    // On the line of motion: the moving stage's angle.
    let k = if dir[0] != 0.0 { 0 } else { 1 };
    onset[k].to_degrees() / dir[k]
}

#[test]
fn the_diagonals_fold_is_where_its_normal_form_puts_it_at_n_50_and_100() {
    for segments in [50, 100] {
        let mut cfg = SimConfig::default_config();
        cfg.segments = segments;
        let mut s = solver(&cfg);
        let res = sweep(
            &mut s,
            SweepOptions {
                to: 125_f64.to_radians(),
                ..SweepOptions::default()
            },
            |_| {},
        )
        .unwrap();
        let jump = &res.snaps[0].jump;
        let swept = jump.stage_at_fold[0].to_degrees();
        assert_eq!(Some(jump.stage_at_fold[0]), res.phi_star);
        let (reference, spread) = normal_form_fold(&cfg, [1.0, 1.0], swept);
        within_claim(&format!("N = {segments}: sweep"), swept, reference, spread);
        // The interval itself: from the last stable state, 0.01 deg wide, holding the fold.
        let before = jump.stage_before[0].to_degrees();
        assert!(
            before < reference && reference <= before + CLAIM + SPREAD,
            "N = {segments}: the sweep's interval from {before} deg misses the fold at {reference}"
        );
        let mut st = s.model.base_state();
        s.newton(&mut st).unwrap();
        let ray = fold_along(&mut s, &st, [1.0, 1.0], 150_f64.to_radians()).unwrap();
        let scouted = ray.fold.expect("a fold")[0].to_degrees();
        within_claim(
            &format!("N = {segments}: scout's fold_along"),
            scouted,
            reference,
            spread,
        );
        // Slowly and at the speed limit: the tracker's continuation runs along the stages'
        // path (straight here) whatever the speed.
        for speed in [10.0, 180.0] {
            let onset = tracker_onset(&cfg, [1.0, 1.0], swept, speed);
            within_claim(
                &format!("N = {segments}: tracker at {speed} deg/s"),
                onset,
                reference,
                spread,
            );
        }
    }
}

#[test]
fn one_stage_alones_fold_is_where_its_normal_form_puts_it() {
    let cfg = SimConfig::default_config();
    let mut s = solver(&cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    let ray = fold_along(&mut s, &st, [1.0, 0.0], 360_f64.to_radians()).unwrap();
    let scouted = ray.fold.expect("a fold").map(f64::to_degrees);
    assert_eq!(scouted[1], 0.0);
    let (reference, spread) = normal_form_fold(&cfg, [1.0, 0.0], scouted[0]);
    within_claim("scout's fold_along, left stage", scouted[0], reference, spread);
    let onset = tracker_onset(&cfg, [1.0, 0.0], scouted[0], 180.0);
    within_claim("tracker, left stage at 180 deg/s", onset, reference, spread);
}
