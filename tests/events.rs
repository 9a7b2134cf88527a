//! Snap events you can trust: the same events at the static folds whatever the stage speed
//! (1 deg/s to the 180 deg/s limit), the arch radius and the integrator; reversals before
//! the ringing has died; a reversal so quick that the ribbon stays where it was; the wide
//! ribbon (no event) and the elastomer (an M-shape, then the flip).
//!
//! The reference of every onset is the static fold of the same configuration, located by
//! the continuation to 0.005 deg (half its 0.01 deg interval); the simulation's tracker
//! locates the same fold to the same resolution, so the two agree within 0.01 deg; the
//! issue's bound, 0.05 deg, leaves room for the tracker's path being the chord of the
//! stages' path between updates (at most 0.18 deg long at the speed limit, straight for the
//! diagonal). Each run is also checked against its own dynamics: the ribbon ends inverted
//! exactly when an odd number of flips was reported.

mod common;

use common::solver;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::{Simulation, SnapEnd, SnapEvent, SnapKind};
use ribbon_actuator::params::ParamMap;
use ribbon_actuator::rod::RodState;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};

const RADII: [f64; 3] = [0.065, 0.108, 0.178];
const INTEGRATORS: [&str; 3] = ["hybrid", "bdf2", "implicit-euler"];
/// Onset against the static fold (deg), see the module doc.
const ONSET_TOL: f64 = 0.05;

fn config(file: Option<&str>, sets: &[&str]) -> SimConfig {
    let mut p = ParamMap::defaults();
    if let Some(f) = file {
        p.load_file(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config").join(f))
            .unwrap();
    }
    for s in sets {
        p.set_from_str(s, "test").unwrap();
    }
    SimConfig::from_params(&p).unwrap()
}

/// The equilibrium on the base branch at `phi` deg on the diagonal.
fn equilibrium_at(cfg: &SimConfig, phi: f64) -> RodState {
    let mut s = solver(cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    let jumps = Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, [1.0, 1.0], phi.to_radians())
        .unwrap();
    assert!(jumps.is_empty(), "a jump before {phi} deg");
    st
}

/// The static folds on the diagonal: those met going up from 0 to `to` deg with their kinds,
/// and the fold of the branch landed on, met coming back down.
fn static_folds(cfg: &SimConfig, to: f64) -> (Vec<(f64, SnapKind)>, Option<f64>) {
    let mut s = solver(cfg);
    let opts = SweepOptions {
        to: to.to_radians(),
        ..SweepOptions::default()
    };
    let res = sweep(&mut s, opts, |_| {}).unwrap();
    let up: Vec<_> = res
        .snaps
        .iter()
        .map(|j| (j.jump.stage_at_fold[0].to_degrees(), j.kind))
        .collect();
    let mut st = res.final_state.clone();
    s.newton(&mut st).unwrap();
    let back = st.stage[0];
    let down = Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, [-1.0, -1.0], back)
        .unwrap()
        .first()
        .map(|j| j.stage_at_fold[0].to_degrees());
    (up, down)
}

/// Drives the stages from the equilibrium at `start` deg through the legs `(setpoint deg,
/// speed limit deg/s)`, both stages alike, waiting `dwell` bending times after each arrival,
/// then holds for 20 bending times and until no snap is under way; the events and whether the ribbon ends inverted (the
/// middle's easy-axis curvature reversed).
fn drive_legs(
    cfg: &SimConfig,
    integrator: &str,
    start: f64,
    legs: &[(f64, f64)],
    dwell: f64,
) -> (Vec<SnapEvent>, bool) {
    let mut cfg = cfg.clone();
    cfg.integrator = integrator.parse().unwrap();
    let t_b = cfg.ribbon.bending_time();
    // BDF2 at t_b/25 has a snap-time error well below 1 % (docs/BENCHMARKS.md).
    cfg.dt = t_b / 25.0;
    let mut sim = Simulation::from_equilibrium(&cfg, equilibrium_at(&cfg, start)).unwrap();
    let period = 1e-3;
    for &(w, rate) in legs {
        sim.drive.limits.max_speed = rate.to_radians();
        sim.command([w.to_radians(); 2]).unwrap();
        while !sim.drive.settled() {
            sim.advance(period).unwrap();
        }
        let t = sim.time();
        while sim.time() < t + dwell * t_b {
            sim.advance(period).unwrap();
        }
    }
    // Until the last snap has settled (its ringing lasts some 100 t_b), so that the final
    // state tells where it landed.
    let t = sim.time();
    while sim.time() < t + 20.0 * t_b || (sim.snap_in_progress().is_some() && sim.time() < t + 300.0 * t_b) {
        sim.advance(period).unwrap();
    }
    sim.finish();
    let mut rod = sim.state.rod.clone();
    let inverted = sim.solver.shape(&mut rod).omega2_r[1] < 0.0;
    (sim.events.clone(), inverted)
}

/// [`drive_legs`] with every leg at `rate` deg/s.
fn drive(
    cfg: &SimConfig,
    integrator: &str,
    rate: f64,
    start: f64,
    waypoints: &[f64],
    dwell: f64,
) -> (Vec<SnapEvent>, bool) {
    let legs: Vec<_> = waypoints.iter().map(|&w| (w, rate)).collect();
    drive_legs(cfg, integrator, start, &legs, dwell)
}

/// Checks a run's events against the expected (fold deg, kind) list; returns a message per
/// mismatch.
fn check(label: &str, events: &[SnapEvent], inverted: bool, expected: &[(f64, SnapKind)]) -> Vec<String> {
    let mut bad = Vec::new();
    let got: Vec<_> = events
        .iter()
        .map(|e| (e.stage_at_onset[0].to_degrees(), e.kind, e.end))
        .collect();
    if got.len() != expected.len() {
        bad.push(format!("{label}: {} events {got:?}, expected {expected:?}", got.len()));
        return bad;
    }
    for (e, &(phi, kind)) in events.iter().zip(expected) {
        let onset = e.stage_at_onset[0].to_degrees();
        if e.kind != kind || (onset - phi).abs() > ONSET_TOL || e.stage_at_onset[0] != e.stage_at_onset[1] {
            bad.push(format!(
                "{label}: {:?} at {:?} deg, expected {kind:?} at {phi:.3}",
                e.kind,
                e.stage_at_onset.map(f64::to_degrees)
            ));
        }
        if !(e.energy_released.is_finite() && e.y0_before.is_finite() && e.y0_after.is_finite()) {
            bad.push(format!("{label}: non-finite event {e:?}"));
        }
    }
    if let Some(e) = events.iter().find(|e| e.end == SnapEnd::Unfinished) {
        bad.push(format!(
            "{label}: a snap still under way 300 t_b after the stages stopped: {e:?}"
        ));
    }
    let flips = events.iter().filter(|e| e.kind == SnapKind::Flip).count();
    if inverted != (flips % 2 == 1) {
        bad.push(format!(
            "{label}: {flips} flips reported {got:?} but the ribbon ends inverted = {inverted}"
        ));
    }
    bad
}

/// Runs the cells on both cores and fails with every mismatch.
fn run_cells(cells: Vec<Box<dyn Fn() -> Vec<String> + Send + Sync>>) {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let bad = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    let Some(cell) = cells.get(k) else { break };
                    let b = cell();
                    bad.lock().unwrap().extend(b);
                }
            });
        }
    });
    let bad = bad.into_inner().unwrap();
    assert!(bad.is_empty(), "{} cells wrong:\n{}", bad.len(), bad.join("\n"));
}

fn steel_scenes() -> Vec<(&'static str, Vec<&'static str>)> {
    vec![
        ("narrow Kirchhoff", vec!["model.ribbon_stretch=off"]),
        ("default", vec![]),
        ("w/h = 2", vec!["model.ribbon_stretch=off", "ribbon.width=0.0004"]),
    ]
}

#[test]
fn one_flip_at_the_fold_whatever_the_speed_the_radius_and_the_integrator() {
    let mut cells: Vec<Box<dyn Fn() -> Vec<String> + Send + Sync>> = Vec::new();
    for (name, sets) in steel_scenes() {
        for r in RADII {
            let radius = format!("ribbon.arch_radius={r}");
            let mut all = sets.clone();
            all.push(Box::leak(radius.into_boxed_str()));
            let cfg = config(None, &all);
            // The statics decide what must happen: one flip, or (the default ribbon at
            // R = 65 mm, whose width is then 0.96 w*) a fold without a jump.
            let (up, _) = static_folds(&cfg, 125.0);
            let fold = up.first().map_or(110.0, |u| u.0);
            for rate in [1.0, 10.0, 180.0] {
                for integrator in INTEGRATORS {
                    let cfg = cfg.clone();
                    // From 0.3 deg before the fold to 0.3 deg past it at 1 deg/s (the ramp's
                    // own quasi-static motion), 3 deg at the faster speeds.
                    let span = if rate < 5.0 { 0.3 } else { 3.0 };
                    let up = up.clone();
                    cells.push(Box::new(move || {
                        let label = format!("{name}, R {r}, {rate} deg/s, {integrator}");
                        let (events, inverted) = drive(&cfg, integrator, rate, fold - span, &[fold + span], 0.0);
                        check(&label, &events, inverted, &up)
                    }));
                }
            }
        }
    }
    run_cells(cells);
}

#[test]
fn reversals_before_the_ringing_has_died_report_every_flip_at_its_fold() {
    // Up through the fold, back down through the inverted branch's fold, up again; the
    // stages turn 10 deg past each fold (far enough for the ribbon to have left the lost
    // branch: see the next test for less), at once or after 2 or 5 bending times, while the
    // last snap still rings (its ringing lasts some 100 t_b).
    let mut cells: Vec<Box<dyn Fn() -> Vec<String> + Send + Sync>> = Vec::new();
    for (name, sets) in steel_scenes() {
        let cfg = config(None, &sets);
        let (up, down) = static_folds(&cfg, 180.0);
        let (fold_up, fold_down) = (up[0].0, down.expect("the inverted branch folds"));
        for rate in [60.0, 180.0] {
            for integrator in INTEGRATORS {
                for dwell in [0.0, 2.0, 5.0] {
                    let cfg = cfg.clone();
                    cells.push(Box::new(move || {
                        let label = format!("{name}, {rate} deg/s, {integrator}, dwell {dwell} t_b");
                        let path = [fold_up + 10.0, fold_down - 10.0, fold_up + 10.0];
                        let (events, inverted) = drive(&cfg, integrator, rate, fold_up - 3.0, &path, dwell);
                        let flip = SnapKind::Flip;
                        check(
                            &label,
                            &events,
                            inverted,
                            &[(fold_up, flip), (fold_down, flip), (fold_up, flip)],
                        )
                    }));
                }
            }
        }
    }
    run_cells(cells);
}

#[test]
fn stages_sent_back_before_the_ribbon_leaves_report_a_return_not_a_flip() {
    // 0.05 deg past the fold and straight back at the speed limit: the ribbon, slow to
    // leave a fold (the departure grows from rest along the critical mode), is still on the
    // lost branch when it exists again, and stays. 3 deg past: it has left, and flips. 0.5
    // deg past: it is leaving, still near the lost branch for a while after the stages are
    // back (the boundary lies near 0.3 deg, where the hybrid and BDF2 part ways), and flips:
    // only the dwell (RETURN_DWELL, longer than the slowest mode's period) tells this
    // passage from a stay; without it the event would say returned with the ribbon inside
    // out (a mutant the mutation campaign found missed).
    let cfg = config(None, &[]);
    let (up, _) = static_folds(&cfg, 125.0);
    let fold = up[0].0;
    let mut cells: Vec<Box<dyn Fn() -> Vec<String> + Send + Sync>> = Vec::new();
    for integrator in INTEGRATORS {
        for (past, kind) in [(0.05, SnapKind::Returned), (0.5, SnapKind::Flip), (3.0, SnapKind::Flip)] {
            let cfg = cfg.clone();
            cells.push(Box::new(move || {
                let label = format!("{past} deg past, {integrator}");
                let (events, inverted) = drive(&cfg, integrator, 180.0, fold - 3.0, &[fold + past, fold - 10.0], 0.0);
                let mut bad = check(&label, &events, inverted, &[(fold, kind)]);
                if kind == SnapKind::Returned && inverted {
                    bad.push(format!("{label}: a return, but the ribbon ended inverted"));
                }
                bad
            }));
        }
    }
    run_cells(cells);
}

#[test]
fn the_wide_ribbon_folds_without_an_event_and_the_elastomer_snaps_twice_in_order() {
    let mut cells: Vec<Box<dyn Fn() -> Vec<String> + Send + Sync>> = Vec::new();
    for r in RADII {
        let radius = format!("ribbon.arch_radius={r}");
        let cfg = config(Some("wide.yaml"), &[Box::leak(radius.into_boxed_str())]);
        let (up, _) = static_folds(&cfg, 180.0);
        assert!(up.is_empty(), "wide, R {r}: {up:?}");
        for rate in [30.0, 180.0] {
            for integrator in INTEGRATORS {
                let cfg = cfg.clone();
                cells.push(Box::new(move || {
                    let label = format!("wide, R {r}, {rate} deg/s, {integrator}");
                    let (events, inverted) = drive(&cfg, integrator, rate, 120.0, &[180.0], 0.0);
                    check(&label, &events, inverted, &[])
                }));
            }
        }
    }
    let cfg = config(Some("elastomer.yaml"), &[]);
    let (up, _) = static_folds(&cfg, 180.0);
    let kinds: Vec<_> = up.iter().map(|u| u.1).collect();
    assert_eq!(kinds, [SnapKind::MShape, SnapKind::Flip], "{up:?}");
    let (m_fold, flip_fold) = (up[0].0, up[1].0);
    for rate in [1.0, 10.0, 180.0] {
        for integrator in INTEGRATORS {
            let (cfg, up) = (cfg.clone(), up.clone());
            cells.push(Box::new(move || {
                let label = format!("elastomer, {rate} deg/s, {integrator}");
                // At 1 deg/s from 0.3 deg before each fold to 0.3 deg past it, and at the
                // speed limit between them.
                let legs = if rate < 5.0 {
                    vec![(m_fold + 0.3, rate), (flip_fold - 0.3, 60.0), (flip_fold + 0.3, rate)]
                } else {
                    vec![(flip_fold + 3.0, rate)]
                };
                let start = if rate < 5.0 { m_fold - 0.3 } else { m_fold - 3.0 };
                let (events, inverted) = drive_legs(&cfg, integrator, start, &legs, 0.0);
                check(&label, &events, inverted, &up)
            }));
        }
    }
    run_cells(cells);
}

#[test]
fn one_stage_alone_snaps_where_the_sweep_and_the_map_put_the_fold() {
    // The left stage alone (what `left_stage/command` does): the statics along (1, 0), the
    // map's ray at 0 deg, and dynamic runs at 10 and 180 deg/s agree on the onset.
    let cfg = config(None, &[]);
    let mut s = solver(&cfg);
    let opts = SweepOptions {
        to: 260f64.to_radians(),
        direction: [1.0, 0.0],
        ..SweepOptions::default()
    };
    let res = sweep(&mut s, opts, |_| {}).unwrap();
    assert_eq!(
        res.snaps.len(),
        1,
        "{:?}",
        res.snaps.iter().map(|s| s.kind).collect::<Vec<_>>()
    );
    let fold = res.snaps[0].jump.stage_at_fold;
    assert_eq!(fold[1], 0.0);
    let fold_deg = fold[0].to_degrees();
    // Measured 209.65 deg: the one-sided snap needs about 1.8 times the diagonal's angle.
    assert!((200.0..220.0).contains(&fold_deg), "one-sided fold at {fold_deg}");
    let mut base = s.model.base_state();
    s.newton(&mut base).unwrap();
    let ray = ribbon_actuator::solver::map::fold_along(&mut s, &base, [1.0, 0.0], 2.0 * std::f64::consts::PI).unwrap();
    let ray_deg = ray.fold.unwrap()[0].to_degrees();
    assert!((ray_deg - fold_deg).abs() <= 0.01, "map {ray_deg} vs sweep {fold_deg}");
    let mut cells: Vec<Box<dyn Fn() -> Vec<String> + Send + Sync>> = Vec::new();
    for rate in [10.0f64, 180.0] {
        for integrator in INTEGRATORS {
            let cfg = cfg.clone();
            cells.push(Box::new(move || {
                let label = format!("left alone, {rate} deg/s, {integrator}");
                let mut c = cfg.clone();
                c.integrator = integrator.parse().unwrap();
                c.stage.max_speed = rate.to_radians();
                let t_b = c.ribbon.bending_time();
                c.dt = t_b / 25.0;
                let mut s = solver(&c);
                let mut st = s.model.base_state();
                s.newton(&mut st).unwrap();
                Continuation::new(&mut s, &mut st, ContinuationOptions::default())
                    .advance(&mut st, [1.0, 0.0], (fold_deg - 3.0).to_radians())
                    .unwrap();
                let mut sim = Simulation::from_equilibrium(&c, st).unwrap();
                sim.command([(fold_deg + 3.0).to_radians(), 0.0]).unwrap();
                let mut t = 0.0;
                while (!sim.drive.settled() || sim.snap_in_progress().is_some() || t < 20.0 * t_b) && t < 400.0 * t_b {
                    sim.advance(1e-3).unwrap();
                    t += 1e-3;
                }
                sim.finish();
                let e = &sim.events;
                if e.len() != 1 {
                    return vec![format!("{label}: {e:?}")];
                }
                let onset = e[0].stage_at_onset.map(f64::to_degrees);
                if (onset[0] - fold_deg).abs() > ONSET_TOL || onset[1] != 0.0 {
                    return vec![format!("{label}: onset {onset:?}, fold {fold_deg}")];
                }
                vec![]
            }));
        }
    }
    run_cells(cells);
}

#[test]
fn at_n_100_the_events_are_those_of_its_own_statics() {
    // The finer rod folds at its own angle (N = 100: about 0.3 deg below N = 50 for the
    // Kirchhoff ribbon); the events follow it at the speed limit, through a reversal too.
    let cfg = config(None, &["model.segments=100"]);
    let (up, down) = static_folds(&cfg, 180.0);
    let (fold_up, fold_down) = (up[0].0, down.expect("the inverted branch folds"));
    let mut cells: Vec<Box<dyn Fn() -> Vec<String> + Send + Sync>> = Vec::new();
    for integrator in ["hybrid", "bdf2"] {
        let cfg = cfg.clone();
        cells.push(Box::new(move || {
            let label = format!("N = 100, 180 deg/s, {integrator}");
            let path = [fold_up + 10.0, fold_down - 10.0];
            let (events, inverted) = drive(&cfg, integrator, 180.0, fold_up - 3.0, &path, 0.0);
            check(
                &label,
                &events,
                inverted,
                &[(fold_up, SnapKind::Flip), (fold_down, SnapKind::Flip)],
            )
        }));
    }
    run_cells(cells);
}
