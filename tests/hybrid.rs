//! The hybrid simulation against a fully dynamic one and the statics: the same snap angle
//! and the same post-snap state; snap events; bad commands.

mod common;

use common::{kirchhoff, run_sweep, solver};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::{Mode, SimError, Simulation, SnapKind};
use ribbon_actuator::dynamics::stage::StageDrive;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};

/// Runs `cfg` from its equilibrium at `from` deg with the setpoints ramping at `rate` deg/s
/// to `to` deg, until the stages are there, a snap is over and the motion has settled
/// (back to quasi-static tracking for the hybrid), or `t_max` s.
fn ramp(cfg: &SimConfig, from: f64, to: f64, rate: f64, t_max: f64) -> Simulation {
    let mut s = solver(cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, [1.0, 1.0], from.to_radians())
        .unwrap();
    let mut sim = Simulation::from_equilibrium(cfg, st).unwrap();
    let period = 1e-3;
    while sim.time() < t_max {
        let phi = (from + rate * (sim.time() + period)).min(to).to_radians();
        sim.command([phi, phi]).unwrap();
        sim.advance(period).unwrap();
        if !sim.events.is_empty() && sim.drive.settled() && sim.settled() {
            break;
        }
    }
    sim
}

#[test]
fn hybrid_and_dynamic_ramps_agree_with_the_statics() {
    // Kirchhoff rod, N = 50; drag 1 N s/m² so the ringing settles in ~0.1 s. A ramp of
    // 1 deg/s through the fold: both put the onset at the fold of the equilibrium they
    // follow alongside the motion, located to 0.005 deg like the static one.
    let statics = run_sweep(&kirchhoff(|_| {}), 125.0);
    let static_phi = statics.phi_star.unwrap().to_degrees();
    let jump = statics.snaps[0].jump.clone();
    let released = jump.before.energy.elastic() - jump.after.energy.elastic();
    let mut results = Vec::new();
    let mut peaks = Vec::new();
    for integrator in ["hybrid", "bdf2"] {
        let cfg = kirchhoff(|c| {
            c.integrator = integrator.parse().unwrap();
            c.damping.drag = 1.0;
        });
        let mut sim = ramp(&cfg, 118.5, 120.0, 1.0, 3.0);
        assert_eq!(sim.events.len(), 1, "{integrator}: {:?}", sim.events);
        let e = sim.events[0].clone();
        assert_eq!(e.kind, SnapKind::Flip);
        // The event's jump is the static one: the landing's y0 (a smooth branch, 4e-4 R per
        // 0.05 deg) within 1e-3 R and the released energy within 1 % (the onset within 0.02
        // deg of the static fold, below). The kinetic energy comes from the released elastic
        // energy (the stages, at 1 deg/s, add little: an estimated 1 %), and the drag and the
        // ribbon's own strain take their share: its peak is below it (measured 0.265 of it,
        // the same for both integrators to 5e-4: compared below).
        let r = cfg.ribbon.arch_radius;
        assert!((e.y0_after - jump.after.y0).abs() < 1e-3 * r, "{integrator}: {e:?}");
        assert!(
            (e.energy_released / released - 1.0).abs() < 1e-2,
            "{integrator}: {e:?} vs {released}"
        );
        assert!(
            e.peak_kinetic_energy > 0.0 && e.peak_kinetic_energy < e.energy_released,
            "{e:?}"
        );
        let obs = sim.observe();
        peaks.push(e.peak_kinetic_energy);
        results.push((
            integrator,
            e.stage_at_onset[0].to_degrees(),
            obs.y0,
            obs.flip_indicator,
            sim.mode,
        ));
    }
    let (_, phi_h, y_h, f_h, mode_h) = results[0];
    let (_, phi_d, y_d, f_d, _) = results[1];
    eprintln!("phi*: static {static_phi}, hybrid {phi_h}, dynamic {phi_d}; y0 {y_h} vs {y_d}");
    // The hybrid's onset is the fold itself: within the static location's 0.01 deg.
    assert!(
        (phi_h - static_phi).abs() < 0.02,
        "hybrid {phi_h} vs static {static_phi}"
    );
    assert!(
        (phi_d - static_phi).abs() < 0.02,
        "dynamic {phi_d} vs static {static_phi}"
    );
    // The same post-snap equilibrium (the dynamic one still rings by ~1e-4 R).
    let r = kirchhoff(|_| {}).ribbon.arch_radius;
    assert!((y_h - y_d).abs() < 1e-3 * r, "y0 {y_h} vs {y_d}");
    assert!(f_h < 0.0 && f_d < 0.0);
    // The same motion from the fold: the peak kinetic energies agree to 1 % (measured 5e-4;
    // the dynamic run leaves the fold a little later and faster).
    assert!(
        (peaks[0] / peaks[1] - 1.0).abs() < 1e-2,
        "peak kinetic energies {peaks:?}"
    );
    assert_eq!(mode_h, Mode::QuasiStatic);
}

#[test]
fn non_finite_commands_are_refused_and_change_nothing() {
    let cfg = kirchhoff(|c| c.segments = 20);
    let mut sim = Simulation::new(&cfg).unwrap();
    sim.command([0.1, 0.1]).unwrap();
    for bad in [[f64::NAN, 0.0], [0.0, f64::INFINITY], [f64::NEG_INFINITY, f64::NAN]] {
        assert!(matches!(sim.command(bad), Err(SimError::NonFiniteCommand(_))));
        assert_eq!(sim.drive.target, [0.1, 0.1]);
    }
    sim.advance(0.05).unwrap();
    let o = sim.observe();
    // "Change nothing": the run is the same, to the bit, as one that never saw them (the
    // simulation is deterministic), and the stages have moved toward the setpoint.
    let mut clean = Simulation::new(&cfg).unwrap();
    clean.command([0.1, 0.1]).unwrap();
    clean.advance(0.05).unwrap();
    let c = clean.observe();
    assert!(o.stage[0] > 0.05, "stage {:?}", o.stage);
    assert_eq!(o.stage, c.stage);
    assert_eq!(o.y0, c.y0);
    assert_eq!(o.stage_torque, c.stage_torque);
}

#[test]
fn fast_stages_switch_to_dynamics_and_back() {
    // A 30 deg step command: the stages move at their 180 deg/s limit, i.e. 2 deg per t_b
    // (fast), so the hybrid integrates in time, then settles back to tracking. With adaptive
    // steps (the default) and with fixed ones (`dynamics.adaptive = false`, `dt` = 1e-4 s):
    // the same settled state.
    for adaptive in [true, false] {
        switch_to_dynamics_and_back(adaptive);
    }
}

fn switch_to_dynamics_and_back(adaptive: bool) {
    let cfg = kirchhoff(|c| {
        c.segments = 30;
        c.damping.drag = 2.0;
        c.adaptive = adaptive;
        c.dt = if adaptive { c.dt } else { 1e-4 };
    });
    let mut sim = Simulation::new(&cfg).unwrap();
    sim.command([30f64.to_radians(); 2]).unwrap();
    sim.advance(0.05).unwrap();
    assert_eq!(sim.mode, Mode::Dynamic);
    // The clock: adaptive steps land on the requested time; fixed ones stay within one dt
    // behind it, in whole steps (docs/dynamics.md).
    if adaptive {
        assert!((sim.time() - 0.05).abs() < 1e-12, "t = {}", sim.time());
    } else {
        assert!(
            sim.time() <= 0.05 + 1e-12 && sim.time() > 0.05 - cfg.dt,
            "t = {}",
            sim.time()
        );
    }
    assert!(sim.kinetic_energy() > 0.0);
    sim.advance(1.0).unwrap();
    assert_eq!(sim.mode, Mode::QuasiStatic, "{:?}", sim.counters);
    assert!(sim.counters.mode_switches >= 2);
    assert!(sim.events.is_empty(), "no snap below the fold: {:?}", sim.events);
    // The settled state is the static equilibrium at 30 deg.
    assert!((sim.observe().y0 - static_y0(&cfg, 30.0)).abs() < 1e-3 * cfg.ribbon.arch_radius);
}

/// `y0` of the static equilibrium of `cfg` with both stages at `deg`, by continuation.
fn static_y0(cfg: &SimConfig, deg: f64) -> f64 {
    let mut s = solver(cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, [1.0, 1.0], deg.to_radians())
        .unwrap();
    s.observe(&mut st).y0
}

#[test]
fn a_dynamic_run_does_not_take_the_ramp_for_a_snap() {
    // A setpoint ramped at 10 deg/s in commands 10 ms apart (as `ribbon-sim run` sends them
    // over a long ramp) moves the stages in bursts: they cover each 0.1 deg step in 0.6 ms
    // and then stand still. Near the fold the quasi-static motion itself has a kinetic energy
    // above 1e-5 of the elastic energy, from about 107 deg on: an onset test that looked at
    // the stages' speed of the moment saw a snap there, 8 deg before the fold, between two
    // bursts. The onset is now the fold of the equilibrium followed alongside the motion,
    // whatever the motion: within the two locations' 0.01 deg of the static fold.
    let cfg = {
        let mut c = SimConfig::default_config();
        c.ribbon.arch_radius = 0.115;
        c.integrator = "bdf2".parse().unwrap();
        c.damping.drag = 1.0;
        c
    };
    let static_phi = run_sweep(&cfg, 125.0).phi_star.unwrap().to_degrees();
    let mut s = solver(&cfg);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, [1.0, 1.0], 100f64.to_radians())
        .unwrap();
    let mut sim = Simulation::from_equilibrium(&cfg, st).unwrap();
    let period = 1e-2;
    while sim.time() < 3.0 && sim.events.is_empty() {
        let phi = (100.0 + 10.0 * (sim.time() + period)).min(125.0).to_radians();
        sim.command([phi, phi]).unwrap();
        sim.advance(period).unwrap();
    }
    while sim.time() < 6.0 && sim.events.is_empty() {
        sim.advance(period).unwrap();
    }
    assert!(!sim.events.is_empty(), "no snap");
    let onset = sim.events[0].stage_at_onset[0].to_degrees();
    assert!(
        (onset - static_phi).abs() <= 0.01,
        "onset {onset}, static fold {static_phi}"
    );
}

#[test]
fn an_interrupted_advance_stops_consistent_and_its_step_count_reproduces_it() {
    // The node interrupts a control period that has run long when a stop or a reset waits
    // (the wall clock decides when), and a replay interrupts it after the same count of
    // dynamic steps: the two must stop at the same state, bit for bit, and both go on from
    // a consistent one. With adaptive and with fixed steps.
    for adaptive in [true, false] {
        let cfg = kirchhoff(|c| {
            c.segments = 20;
            c.damping.drag = 2.0;
            c.adaptive = adaptive;
            c.dt = if adaptive { c.dt } else { 1e-4 };
        });
        let run = |interrupt: &mut dyn FnMut(usize, f64) -> bool| {
            let mut sim = Simulation::new(&cfg).unwrap();
            sim.command([30f64.to_radians(); 2]).unwrap();
            sim.advance(0.02).unwrap();
            let r = sim.advance_with(0.05, interrupt);
            (sim, r)
        };
        // "The wall clock": a condition the replay does not know, on the simulated time.
        let (mut a, ra) = run(&mut |_, t| t > 0.04);
        let Err(SimError::Interrupted { time, steps }) = ra else {
            panic!("not interrupted: {ra:?}");
        };
        assert!(steps > 0 && time > 0.04 && time < 0.07, "{steps} steps, t = {time}");
        assert_eq!(a.time(), time);
        let (mut b, rb) = run(&mut |k, _| k == steps);
        assert_eq!(rb, ra);
        assert_eq!(a.state.rod.q, b.state.rod.q);
        assert_eq!(a.state.v, b.state.v);
        assert_eq!(a.drive, b.drive);
        // Consistent: the stages where their own motion puts them at the time reached (the
        // trapezoidal profile from rest, computed here in one go), not at the end of the
        // interval the step was in (up to TRACK_STEPS dt = 10 ms later: some 1e-2 rad at
        // the speed limit). 1e-9 rad allows the round-off of the run's many short advances.
        let mut drive = StageDrive::at_rest([0.0; 2], cfg.stage);
        drive.target = [30f64.to_radians(); 2];
        drive.advance(time);
        for i in 0..2 {
            let gap = (a.drive.angle[i] - drive.angle[i]).abs();
            assert!(gap < 1e-9, "stage {i}: {gap:e} rad from its profile at t = {time}");
        }
        // Both go on from there to the same settled state, the statics' at 30 deg (as in
        // `fast_stages_switch_to_dynamics_and_back`).
        for sim in [&mut a, &mut b] {
            sim.advance(1.0).unwrap();
            assert_eq!(sim.mode, Mode::QuasiStatic, "{:?}", sim.counters);
        }
        assert_eq!(a.state.rod.q, b.state.rod.q);
        assert!((a.observe().y0 - static_y0(&cfg, 30.0)).abs() < 1e-3 * cfg.ribbon.arch_radius);
        assert!((a.drive.angle[0] - 30f64.to_radians()).abs() < 1e-12);
    }
}

#[test]
fn the_onset_does_not_depend_on_the_clocks_origin() {
    // The same ramp (both stages from rest to 180 deg at their speed limit) started on a
    // clock at 0, 65537 s and 1048577 s (12 days): the same flip, to the bit. The simulation
    // runs on the time since its last rest; on the absolute f64 clock it used to, the onset
    // moved by 2.1e-7 deg at 65537 s and -3.9e-6 deg at 1048577 s (`examples/clock_offset`),
    // as the clock's resolution fell.
    let cfg = kirchhoff(|c| c.segments = 30);
    let flip = |offset: f64| {
        let mut sim = Simulation::new(&cfg).unwrap();
        sim.shift_clock(offset);
        sim.command([std::f64::consts::PI; 2]).unwrap();
        while sim.events.is_empty() && sim.time() < offset + 5.0 {
            sim.advance(1e-3).unwrap();
            sim.catch_up();
        }
        let e = sim.events.remove(0);
        (e.stage_at_onset, e.y0_after, e.time - offset)
    };
    let (stage, y0, t) = flip(0.0);
    for offset in [65537.0, 1048577.0] {
        let (s, y, dt) = flip(offset);
        assert_eq!((s, y), (stage, y0), "clock at {offset} s");
        // Its time is the same to the clock's own resolution there (ulp(2^20 s) = 2.3e-10 s).
        assert!(
            (dt - t).abs() <= 4.0 * f64::EPSILON * offset,
            "clock at {offset} s: {dt} against {t}"
        );
    }
}
