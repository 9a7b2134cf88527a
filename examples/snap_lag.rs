//! The dynamic lag of the visible transit: the snap's onset is the fold (a property of the
//! equilibria); the midpoint's passage through the ribbon's plane comes later, by a time
//! set by the dynamics. For the default ribbon, through its fold at several stage speeds and
//! integrators: the onset, the transit time (from the onset) in bending times, and the stage
//! angle at the transit.
//!
//! `cargo run --release --example snap_lag`; the table is in README.md.

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::Simulation;
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};

fn main() {
    let cfg = SimConfig::default_config();
    let mut s = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
    let res = sweep(&mut s, SweepOptions::default(), |_| {}).unwrap();
    let fold = res.phi_star.unwrap().to_degrees();
    let t_b = cfg.ribbon.bending_time();
    println!(
        "default ribbon, static fold {fold:.3} deg, t_b = {:.2} ms, dt = t_b/25",
        t_b * 1e3
    );
    println!(
        "{:>10} {:>15} {:>12} {:>16} {:>20}",
        "deg/s", "integrator", "onset[deg]", "transit[t_b]", "stage at transit"
    );
    for rate in [1.0f64, 10.0, 60.0, 180.0] {
        for integrator in ["hybrid", "bdf2", "implicit-euler"] {
            let mut c = cfg.clone();
            c.integrator = integrator.parse().unwrap();
            c.stage.max_speed = rate.to_radians();
            c.dt = t_b / 25.0;
            let span = if rate < 5.0 { 0.3 } else { 3.0 };
            let mut st = s.model.base_state();
            s.newton(&mut st).unwrap();
            Continuation::new(&mut s, &mut st, ContinuationOptions::default())
                .advance(&mut st, [1.0, 1.0], (fold - span).to_radians())
                .unwrap();
            let mut sim = Simulation::from_equilibrium(&c, st).unwrap();
            sim.command([(fold + span).to_radians(); 2]).unwrap();
            let mut t = 0.0;
            while (sim.events.is_empty() || t < 20.0 * t_b) && t < 500.0 * t_b {
                sim.advance(1e-3).unwrap();
                t += 1e-3;
            }
            sim.finish();
            let Some(e) = sim.events.first() else {
                println!("{rate:>10} {integrator:>15} no snap");
                continue;
            };
            let transit = e.transit_time.map_or(f64::NAN, |x| x / t_b);
            // The stages keep moving until they reach fold + span.
            let at = (e.stage_at_onset[0].to_degrees() + rate * e.transit_time.unwrap_or(f64::NAN)).min(fold + span);
            println!(
                "{rate:>10} {integrator:>15} {:>12.3} {transit:>16.2} {at:>20.2}",
                e.stage_at_onset[0].to_degrees()
            );
        }
    }
}
