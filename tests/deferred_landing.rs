//! The landing past a fold computed off the simulation's thread
//! (`Simulation::defer_landings`, the realtime node's mode): the snap begins in the step in
//! which the stages cross the fold, before its landing is known, and the events are those of
//! the simulation that lands in that step (the library's default), whenever the landing is
//! taken: at once, or only at its deadline.

mod common;

use common::solver;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::{BesideMode, FOLD_STEP, LANDING_DEADLINE, Simulation, SnapEvent};
use ribbon_actuator::params::ParamMap;
use ribbon_actuator::rod::RodState;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};

/// When a deferred landing is taken.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Take {
    /// Computed in the onset's step (no deferral).
    InStep,
    /// At the first period after it is ready, as the realtime node does.
    WhenReady,
    /// Never asked for: at its deadline.
    AtDeadline,
}

fn config(sets: &[&str]) -> SimConfig {
    let mut p = ParamMap::defaults();
    for s in sets {
        p.set_from_str(s, "test").unwrap();
    }
    SimConfig::from_params(&p).unwrap()
}

/// The static fold going up the diagonal, and the fold of the inverted branch coming back
/// (deg).
fn folds(cfg: &SimConfig) -> (f64, f64) {
    let mut s = solver(cfg);
    let opts = SweepOptions {
        to: 180f64.to_radians(),
        ..SweepOptions::default()
    };
    let res = sweep(&mut s, opts, |_| {}).unwrap();
    let up = res.snaps[0].jump.stage_at_fold[0].to_degrees();
    let mut st = res.final_state.clone();
    s.newton(&mut st).unwrap();
    let back = st.stage[0];
    let down = Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, [-1.0, -1.0], back)
        .unwrap()[0]
        .stage_at_fold[0]
        .to_degrees();
    (up, down)
}

fn equilibrium_at(cfg: &SimConfig, phi: [f64; 2]) -> RodState {
    let mut s = solver(cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    let jumps = Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, phi.map(f64::to_radians), 1.0)
        .unwrap();
    assert!(jumps.is_empty());
    st
}

/// What a run showed: the events, and each onset as the simulation showed it (the end of the
/// step in which it first did, its stage angles, and whether its landing was then still
/// awaited). With deferral, an onset can be provisional: its fold proves, once landed past,
/// to lie within a locating step before the true one, which then takes its place (the
/// ribbon snapping all the while).
struct Run {
    events: Vec<SnapEvent>,
    onsets: Vec<(f64, [f64; 2], bool)>,
}

/// Drives the stages from `start` (deg) through `legs` (setpoints, deg) at 180 deg/s in 1 ms
/// periods, no dwell, then holds until the last snap has settled.
fn drive(cfg: &SimConfig, integrator: &str, start: [f64; 2], legs: &[[f64; 2]], take: Take) -> Run {
    let mut cfg = cfg.clone();
    cfg.integrator = integrator.parse().unwrap();
    let t_b = cfg.ribbon.bending_time();
    let mut sim = Simulation::from_equilibrium(&cfg, equilibrium_at(&cfg, start)).unwrap();
    sim.defer_landings(take != Take::InStep);
    let period = 1e-3;
    let mut onsets = Vec::new();
    let mut shown = None;
    let mut step = |sim: &mut Simulation| {
        if take == Take::WhenReady && sim.landing_ready() {
            sim.take_landing();
        }
        sim.advance(period).unwrap();
        sim.catch_up();
        let now = sim.snap_in_progress().map(|(stage, _)| stage);
        if let Some(stage) = now
            && now != shown
        {
            onsets.push((sim.time(), stage, sim.landing_awaited()));
        }
        shown = now;
    };
    run_legs(&mut sim, legs, t_b, &mut step);
    Run {
        events: sim.events.clone(),
        onsets,
    }
}

#[test]
fn the_snap_begins_in_the_step_of_its_onset_and_ends_as_if_it_had_landed_there() {
    let cfg = config(&[]);
    let (up, _) = folds(&cfg);
    let legs = [[up + 3.0; 2]];
    let start = [up - 3.0; 2];
    for integrator in ["hybrid", "bdf2"] {
        let base = drive(&cfg, integrator, start, &legs, Take::InStep);
        assert_eq!(base.events.len(), 1, "{integrator}: {:?}", base.events);
        let (t_base, stage_base, _) = base.onsets[0];
        for take in [Take::WhenReady, Take::AtDeadline] {
            let run = drive(&cfg, integrator, start, &legs, take);
            // Shown in the step of the onset without deferral (or, provisionally, in the one
            // before: a locating step, 0.01 deg, is 0.06 ms at 180 deg/s), with its landing
            // not yet known; the true fold's angles those of the run without deferral.
            let (t, _, awaited) = run.onsets[0];
            assert!(
                t <= t_base && t >= t_base - 1.5e-3,
                "{integrator} {take:?}: shown at {t} s, without deferral at {t_base} s"
            );
            assert!(
                awaited,
                "{integrator} {take:?}: the landing was known in the onset's step"
            );
            assert_eq!(
                run.onsets.last().unwrap().1,
                stage_base,
                "{integrator} {take:?}: {:?}",
                run.onsets
            );
            assert!(run.onsets.len() <= 2, "{integrator} {take:?}: {:?}", run.onsets);
            // One fold, landed on by the same computation (a copy of the same solver), and
            // the same dynamics: the same event to the bit.
            assert_eq!(run.events, base.events, "{integrator} {take:?}");
        }
    }
}

#[test]
fn reversals_one_stage_alone_and_a_return_report_the_same_events_whenever_the_landing_is_taken() {
    let cfg = config(&[]);
    let (up, down) = folds(&cfg);
    // (name, start, legs), in degrees.
    type Scene = (&'static str, [f64; 2], Vec<[f64; 2]>);
    let scenes: Vec<Scene> = vec![
        // Up through the fold, straight back through the inverted branch's, up again: each
        // reversal as soon as the stages arrive, while the last snap still rings.
        (
            "reversals",
            [up - 3.0; 2],
            vec![[up + 10.0; 2], [down - 10.0; 2], [up + 10.0; 2]],
        ),
        // Cycled 0 <-> 180 deg with no dwell, as a controller at the speed limit does.
        ("full cycle", [0.0; 2], vec![[180.0; 2], [0.0; 2], [180.0; 2]]),
        // Sent back 0.05 deg past the fold: the ribbon stays (a return, no flip).
        ("return", [up - 3.0; 2], vec![[up + 0.05; 2], [up - 10.0; 2]]),
        // The left stage alone, from 0 past its fold (about 210 deg) and back.
        ("left alone", [0.0, 0.0], vec![[240.0, 0.0], [0.0, 0.0]]),
    ];
    let r = cfg.ribbon.arch_radius;
    let fold_step_deg = FOLD_STEP.to_degrees();
    let mut bad = Vec::new();
    for (name, start, legs) in &scenes {
        let base = drive(&cfg, "hybrid", *start, legs, Take::InStep);
        assert!(!base.events.is_empty(), "{name}: no event");
        for take in [Take::WhenReady, Take::AtDeadline] {
            let run = drive(&cfg, "hybrid", *start, legs, take);
            let label = format!("{name}, {take:?}");
            if run.events.len() != base.events.len() {
                bad.push(format!("{label}: {:?} against {:?}", run.events, base.events));
                continue;
            }
            for (k, (e, b)) in run.events.iter().zip(&base.events).enumerate() {
                // A fold met after a deferred landing is located by the tracker's own steps,
                // cut differently along the same straight path: within the locating
                // resolution, 0.01 deg (both to half of it). y0 moves by about R per rad
                // along the branch, so 0.01 deg of onset moves y0 by 1.7e-4 R.
                let onset = (0..2)
                    .map(|i| (e.stage_at_onset[i] - b.stage_at_onset[i]).abs().to_degrees())
                    .fold(0.0, f64::max);
                let y0 = (e.y0_before - b.y0_before).abs().max((e.y0_after - b.y0_after).abs()) / r;
                if e.kind != b.kind || e.end != b.end || onset > fold_step_deg || y0 > 2e-4 {
                    bad.push(format!("{label}: event {k} {e:?} against {b:?}"));
                }
                // Its time: when the stages crossed it, by the trace, however late the
                // tracker met it: within the time the stages take for the onset's slack.
                if (e.time - b.time).abs() > fold_step_deg / 180.0 + 1e-9 {
                    bad.push(format!("{label}: event {k} at {} s against {} s", e.time, b.time));
                }
            }
            // Every onset of the run without deferral is shown at its angles (within the
            // locating resolution), in its step or, for a fold met while a landing was
            // awaited or caught up on, no later than the deadline plus the catch-up (0.5 deg
            // an update against the stages' 0.18 deg a period: a deadline's 36 deg of lag in
            // at most 0.12 s) after it.
            for b in &base.onsets {
                let shown = run
                    .onsets
                    .iter()
                    .find(|o| (0..2).all(|i| (o.1[i] - b.1[i]).abs() <= FOLD_STEP) && o.0 >= b.0 - 1e-9);
                match shown {
                    Some(o) if o.0 <= b.0 + LANDING_DEADLINE + 0.12 => {}
                    _ => bad.push(format!("{label}: onset {b:?} shown as {shown:?} ({:?})", run.onsets)),
                }
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Drives the stages from `start` through `legs` (deg) in 1 ms periods as the realtime node
/// does (`advance_and_catch_up_with`), each landing taken at its deadline (so at the same
/// step in every run), with the tracker's end-of-period update computed as `mode` says;
/// returns the simulation after the last snap has settled.
fn drive_beside(cfg: &SimConfig, start: [f64; 2], legs: &[[f64; 2]], mode: BesideMode) -> Simulation {
    let t_b = cfg.ribbon.bending_time();
    let mut sim = Simulation::from_equilibrium(cfg, equilibrium_at(cfg, start)).unwrap();
    sim.defer_landings(true);
    sim.follow_beside(mode);
    let mut period = |sim: &mut Simulation| sim.advance_and_catch_up_with(1e-3, &mut |_, _| false).unwrap();
    run_legs(&mut sim, legs, t_b, &mut period);
    sim
}

/// Commands `legs` (setpoints, deg) in turn, each as soon as the stages arrive, running
/// `period` until they do; then holds until the last snap has settled (at least 20 `t_b`, at
/// most 300), and finishes the run.
fn run_legs(sim: &mut Simulation, legs: &[[f64; 2]], t_b: f64, period: &mut dyn FnMut(&mut Simulation)) {
    for leg in legs {
        sim.command(leg.map(f64::to_radians)).unwrap();
        while !sim.drive.settled() {
            period(sim);
        }
    }
    let t = sim.time();
    while sim.time() < t + 20.0 * t_b || (sim.snap_in_progress().is_some() && sim.time() < t + 300.0 * t_b) {
        period(sim);
    }
    sim.finish();
}

#[test]
fn the_trackers_update_computed_beside_the_period_is_the_update_in_place_to_the_bit() {
    let cfg = config(&[]);
    // (name, start, legs), in degrees.
    let scenes = [
        ("full cycle", [0.0; 2], [[180.0; 2], [0.0; 2]]),
        ("left alone", [0.0, 0.0], [[240.0, 0.0], [0.0, 0.0]]),
    ];
    for (name, start, legs) in &scenes {
        let here = drive_beside(&cfg, *start, legs, BesideMode::Off);
        let beside = drive_beside(&cfg, *start, legs, BesideMode::Always);
        assert_eq!(here.counters.tracking_beside, 0, "{name}");
        // Most periods of the motion end in an update that can run beside (not those that
        // catch up on the path held for a landing): else this test would hold nothing.
        let (served, updates) = (beside.counters.tracking_beside, beside.counters.tracking_updates);
        assert!(2 * served > updates, "{name}: {served} of {updates} updates beside");
        assert!(!here.events.is_empty(), "{name}: no snap");
        assert_eq!(beside.events, here.events, "{name}");
        assert_eq!(beside.state.rod.q, here.state.rod.q, "{name}: the state");
        assert_eq!(beside.tracker().state.q, here.tracker().state.q, "{name}: the tracker");
        let mut counters = beside.counters;
        counters.tracking_beside = 0;
        assert_eq!(counters, here.counters, "{name}");
    }
}
