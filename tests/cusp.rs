//! The continuation never steps over a fold: the small snaps near the cusp (w/h about 1.6),
//! where the folds of the base and the inverted branch meet and the jump between them
//! shrinks to nothing, are found, located and classified; a really continuous passage stays
//! continuous.

mod common;

use common::{kirchhoff, solver};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions, SAME_BRANCH_DISTANCE};
use ribbon_actuator::solver::sweep::{SnapKind, SweepOptions, SweepResult, Transition, sweep};

fn sweep_with(cfg: &SimConfig, to_deg: f64, step_deg: f64) -> SweepResult {
    let mut s = solver(cfg);
    let opts = SweepOptions {
        to: to_deg.to_radians(),
        step: step_deg.to_radians(),
        ..SweepOptions::default()
    };
    sweep(&mut s, opts, |_| {}).expect("sweep succeeds")
}

fn ribbon(w_over_h: f64, segments: usize) -> SimConfig {
    kirchhoff(|c| {
        c.ribbon.width = w_over_h * c.ribbon.thickness;
        c.segments = segments;
    })
}

/// The one flip of a sweep and its fold (deg).
fn the_flip(cfg: &SimConfig, res: &SweepResult) -> f64 {
    assert_eq!(res.transition, Transition::Flip);
    assert_eq!(
        res.snaps.len(),
        1,
        "{:?}",
        res.snaps.iter().map(|s| s.kind).collect::<Vec<_>>()
    );
    let snap = &res.snaps[0];
    assert_eq!(snap.kind, SnapKind::Flip);
    // A jump, not a continuous passage: energy is released at one stage angle.
    let released = snap.jump.before.energy.elastic() - snap.jump.after.energy.elastic();
    assert!(released > 0.0, "released {released}");
    // Clearly another branch for the reversibility test: the states differ by far more
    // than its same-branch allowance (measured: 0.33 at w/h = 1.6, about 2 beyond).
    let size = solver(cfg).distance(&snap.jump.state_after, &snap.jump.state_before);
    assert!(size > 1e3 * SAME_BRANCH_DISTANCE, "jump size {size}");
    snap.jump.stage_at_fold[0].to_degrees()
}

/// The fold of the inverted branch, followed back from the end of `res` (deg): by the
/// inside-out symmetry of the diagonal path (the state at `phi` turned inside out is the
/// state at `180 - phi`), it lies at `180 - phi*`, and between the two the ribbon is
/// bistable.
fn inverted_fold(cfg: &SimConfig, res: &SweepResult) -> f64 {
    let mut s = solver(cfg);
    let mut state = res.final_state.clone();
    s.newton(&mut state).unwrap();
    let mut cont = Continuation::new(&mut s, &mut state, ContinuationOptions::default());
    let travel = res.final_state.stage[0] - 60f64.to_radians();
    let jumps = cont.advance(&mut state, [-1.0, -1.0], travel).unwrap();
    assert_eq!(jumps.len(), 1, "snaps back: {}", jumps.len());
    jumps[0].stage_at_fold[0].to_degrees()
}

#[test]
fn w_over_h_2_at_n_100_snaps_where_the_coarse_sweep_once_stepped_over_the_fold() {
    // The case: between the samples at 101.5 and 102 deg the torque changed sign
    // discontinuously and the sweep said "continuous".
    let cfg = ribbon(2.0, 100);
    let coarse = sweep_with(&cfg, 120.0, 0.5);
    let phi = the_flip(&cfg, &coarse);
    assert!((101.5..102.0).contains(&phi), "fold at {phi} deg");
    // The same fold from a sweep with a tenth of the step: both locate it to 0.005 deg
    // (half the 0.01 deg interval), so they agree within 0.01 deg.
    let fine = sweep_with(&cfg, 103.0, 0.05);
    let phi_fine = the_flip(&cfg, &fine);
    assert!((phi - phi_fine).abs() <= 0.01, "coarse {phi} vs fine {phi_fine}");
    // The torque is continuous on either side of the fold and changes sign in the jump.
    let snap = &coarse.snaps[0].jump;
    assert!(snap.before.stage_torque[0] > 0.0 && snap.after.stage_torque[0] < 0.0);
    // Back along the inverted branch, its own fold at 180 - phi* (each located to 0.005 deg).
    let back = inverted_fold(&cfg, &coarse);
    assert!(
        (back - (180.0 - phi)).abs() <= 0.01,
        "inverted fold {back} vs {}",
        180.0 - phi
    );
}

#[test]
fn across_the_cusp_each_ribbon_flips_continuously_or_snaps_and_phi_star_is_smooth() {
    let mut rows = Vec::new();
    // w/h from 1.5 to 2.5 in steps of 0.1, and 1.55 to bracket the boundary.
    let widths = std::iter::once(1.5)
        .chain(std::iter::once(1.55))
        .chain((1..=10).map(|k| 1.5 + 0.1 * k as f64));
    for wh in widths {
        let res = sweep_with(&ribbon(wh, 50), 125.0, 0.5);
        let phi = match res.transition {
            Transition::Continuous => {
                assert!(res.snaps.is_empty(), "w/h = {wh}");
                assert!(res.samples.iter().all(|s| s.negative_eigenvalues == 0), "w/h = {wh}");
                None
            }
            Transition::Flip => {
                let phi = the_flip(&ribbon(wh, 50), &res);
                let back = inverted_fold(&ribbon(wh, 50), &res);
                assert!(
                    (back - (180.0 - phi)).abs() <= 0.01,
                    "w/h = {wh}: {back} vs {}",
                    180.0 - phi
                );
                Some(phi)
            }
            other => panic!("w/h = {wh}: {other:?}"),
        };
        // The jump's size: the energy it releases, relative to the elastic energy.
        let released = res.snaps.first().map_or(0.0, |s| {
            let before = s.jump.before.energy.elastic();
            (before - s.jump.after.energy.elastic()) / before
        });
        eprintln!(
            "w/h = {wh:.1}: phi* = {:.4} deg, released {released:.3e}",
            res.phi_star.unwrap().to_degrees()
        );
        rows.push((wh, phi, res.phi_star.unwrap().to_degrees(), released));
    }
    // The boundary, measured at N = 50 between w/h = 1.55 (continuous) and 1.6 (a flip of
    // 2e-3 R at 90.05 deg): continuous below, snaps from 1.6 on.
    for &(wh, phi, _, _) in &rows {
        assert_eq!(phi.is_some(), wh > 1.55, "w/h = {wh}: {phi:?}");
    }
    // phi* is smooth across the boundary: a continuous passage has its torque zero at
    // 90 deg (the inside-out symmetry of the diagonal path), the first snap lies within
    // 0.1 deg of it (the jump vanishes at the cusp), and phi* and the jump grow
    // monotonically with w/h beyond.
    for w in rows.windows(2) {
        let ((wa, _, pa, da), (wb, _, pb, db)) = (w[0], w[1]);
        assert!(pb >= pa - 1e-6, "phi* {pa} at w/h = {wa}, {pb} at {wb}");
        assert!(db >= da, "released {da} at w/h = {wa}, {db} at {wb}");
    }
    assert!((rows[0].2 - 90.0).abs() < 1e-6, "continuous phi* {}", rows[0].2);
    let first = rows.iter().find(|r| r.1.is_some()).unwrap();
    assert!(first.2 - 90.0 < 0.1, "first snap at {} deg", first.2);
    assert!(first.3 < 1e-3, "the first jump releases {} of the energy", first.3);
}

#[test]
fn a_path_just_longer_than_the_locating_step_across_a_fold_ends() {
    // From the last stable state before the fold, a path of 1.02 locating steps: the first
    // step (the whole path, no sliver left) fails at the fold, and its retry must be the
    // halved step, not the whole path again (a loop that once hung the simulation).
    let cfg = ribbon(40.0, 50);
    let res = sweep_with(&cfg, 125.0, 0.5);
    let start = res.snaps[0].jump.state_before.clone();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut s = solver(&cfg);
        let mut st = start;
        s.newton(&mut st).unwrap();
        let opts = ContinuationOptions::default();
        let mut cont = Continuation::new(&mut s, &mut st, opts);
        let jumps = cont.advance(&mut st, [1.0, 1.0], 1.02 * opts.locate_tol).unwrap();
        let _ = tx.send(jumps.len());
    });
    let jumps = rx
        .recv_timeout(std::time::Duration::from_secs(120))
        .expect("the continuation ends");
    assert_eq!(jumps, 1);
}
