//! The virtual actuator without the middleware: what the node shows of a control period
//! (the onset in the period the fold is crossed, one numbered event, the distance to snap,
//! the setpoint limit), checked against the offline sweep.

use ribbon_actuator::actuator::Actuator;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};

/// The node's control period (s).
const PERIOD: f64 = 1e-3;

/// The default config with slow, damped stages (0.5 rad/s: 0.03 deg per control period),
/// as in the node's ramp test, so that the hybrid follows the equilibrium to the fold.
fn slow() -> SimConfig {
    let mut cfg = SimConfig::default_config();
    cfg.stage.max_speed = 0.5;
    cfg.damping.drag = 2.0;
    cfg
}

#[test]
fn a_ramp_shows_the_distance_to_snap_then_the_onset_in_its_period_then_one_event() {
    let cfg = slow();
    let fold = {
        let mut s = Solver::new(ribbon_actuator::rod::RodModel::new(&cfg).unwrap(), cfg.solver);
        sweep(&mut s, SweepOptions::default(), |_| {})
            .unwrap()
            .phi_star
            .unwrap()
    };
    let mut a = Actuator::new(&cfg, 10.0).unwrap();
    // Up to 1.2 rad (70 deg) along (1, 1), then held there until the scout, on its own
    // thread (about 0.4 s of a core per answer at N = 50), has answered: the simulation
    // itself runs far faster than that in this loop.
    let hold = 1.2;
    assert!(!a.command([hold; 2]), "inside the limit");
    let started = std::time::Instant::now();
    let predicted = loop {
        a.period(PERIOD);
        let (v, _) = a.view();
        if a.simulation().settled() && v.stage[0] >= hold - 1e-9 && v.margins[0] >= 0.0 {
            break v.stage[0] + v.margins[0];
        }
        assert!(started.elapsed().as_secs() < 60, "the scout answered within a minute");
    };
    // Along (1, 1) the travel is the max-norm path, so the fold is this far on; the scout
    // finds it by its own continuation, each fold to the sweep's 0.01 deg: 0.02 deg
    // (measured 0.009 deg).
    assert!(
        (predicted - fold).abs().to_degrees() < 0.02,
        "predicted fold {predicted} vs the sweep's {fold}"
    );
    let target = std::f64::consts::PI;
    assert!(!a.command([target; 2]));
    let mut onset = None;
    let mut events = Vec::new();
    let mut last_stage = hold;
    for _ in 0..20_000 {
        assert!(a.period(PERIOD).is_none(), "no step fails on this ramp");
        let (v, _) = a.view();
        events.extend(a.take_events());
        if onset.is_none()
            && let Some(p) = v.snapping
        {
            onset = Some((p, last_stage, v.stage[0]));
        }
        last_stage = v.stage[0];
        if onset.is_some() && a.simulation().settled() && v.stage[0] >= target - 1e-9 {
            break;
        }
    }
    let (p, before, at) = onset.expect("a snap began");
    // The onset is the fold (the tracker's location of the crossing against the sweep's,
    // each to 0.01 deg: 0.02 deg, measured 0.004 deg), seen in the very period whose step
    // crossed it: the stages were before it one period earlier.
    assert!((p[0] - fold).abs().to_degrees() < 0.02, "onset {p:?} vs fold {fold}");
    assert!(
        before < p[0] && at + 1e-6 >= p[0],
        "seen in its period: {before} .. {at}"
    );
    assert_eq!(events.len(), 1, "one event: {events:?}");
    assert_eq!(events[0].sequence, 1);
    assert!((events[0].event.stage_at_onset[0] - p[0]).abs() < 1e-12);
    assert_eq!(a.events_so_far(), 1);
}

#[test]
fn setpoints_beyond_the_limit_are_limited_and_said_to_be() {
    let mut a = Actuator::new(&slow(), 1.0).unwrap();
    assert!(a.command([2.0, -3.0]));
    a.period(PERIOD);
    let (v, _) = a.view();
    assert_eq!(v.setpoint, [1.0, -1.0]);
    assert!(!a.command([0.5, -1.0]), "at or inside the limit is not limited");
}

#[test]
fn a_reset_keeps_the_clock_and_numbers_events_from_one() {
    let mut a = Actuator::new(&slow(), 10.0).unwrap();
    for _ in 0..50 {
        a.period(PERIOD);
    }
    let t = a.time();
    assert!(a.reset(&slow(), 10.0).unwrap().is_empty(), "no snap under way");
    assert!((a.time() - t).abs() < 1e-12, "the clock goes on: {} vs {t}", a.time());
    assert_eq!(a.events_so_far(), 0);
    let (v, _) = a.view();
    assert_eq!(v.stage, [0.0; 2]);
}
