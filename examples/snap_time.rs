//! The snap time against the time step, and the real-time factor of the snap.
//!
//! `cargo run --release --example snap_time`: the narrow steel ribbon (Kirchhoff rod, N = 50,
//! drag 0.1) at equilibrium at 119.0°, just below its fold; the stages are commanded 0.3°
//! past it, and the snap time is the time until the midpoint's width direction passes
//! through the ribbon's plane. Printed for BDF2 and the hybrid at several dt, with the
//! error against dt = t_b/160 and the real-time factor of the run.

use ribbon_actuator::config::{RibbonStretchForm, SimConfig};
use ribbon_actuator::dynamics::hybrid::Simulation;
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};

/// Snap time (s) and real-time factor for one integrator and dt.
fn snap_time(integrator: &str, dt: f64) -> (f64, f64) {
    let mut cfg = SimConfig::default_config();
    cfg.ribbon_stretch = RibbonStretchForm::Off;
    cfg.damping.drag = 0.1;
    cfg.dt = dt;
    cfg.integrator = integrator.parse().unwrap();
    let mut s = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, [1.0, 1.0], 119f64.to_radians())
        .unwrap();
    let mut sim = Simulation::from_equilibrium(&cfg, st).unwrap();
    sim.command([119.3f64.to_radians(); 2]).unwrap();
    let mut last = (0.0, sim.observe().flip_indicator);
    let clock = std::time::Instant::now();
    // Observe every step (at most every 0.1 ms); the passage is interpolated between the
    // two steps around it.
    while sim.time() < 0.5 {
        sim.advance(dt.min(1e-4)).unwrap();
        let now = (sim.time(), sim.observe().flip_indicator);
        if now.1 * last.1 < 0.0 {
            let t = last.0 + (now.0 - last.0) * last.1 / (last.1 - now.1);
            return (t, sim.time() / clock.elapsed().as_secs_f64());
        }
        last = now;
    }
    panic!("{integrator} at dt = {dt}: no snap in 0.5 s");
}

fn main() {
    let t_b = SimConfig::default_config().ribbon.bending_time();
    println!("t_b = {t_b:.4e} s");
    println!(
        "{:>8} {:>10} {:>12} {:>8} {:>8}",
        "", "dt/t_b", "snap/t_b", "error", "RTF"
    );
    for integrator in ["bdf2", "hybrid"] {
        let (reference, _) = snap_time(integrator, t_b / 160.0);
        for d in [160.0, 20.0, 5.0, 2.5, 1.5, 1.0, 0.7] {
            let (t, rtf) = snap_time(integrator, t_b / d);
            println!(
                "{integrator:>8} {:>10.4} {:>12.3} {:>7.2}% {:>8.1}",
                1.0 / d,
                t / t_b,
                100.0 * (t / reference - 1.0),
                rtf
            );
        }
    }
}
