//! The snap with adaptive, error-controlled BDF2 steps against fixed steps.
//!
//! `cargo run --release --example adaptive_snap`: the narrow steel ribbon (Kirchhoff rod,
//! drag 0.1) at equilibrium 0.5 deg below its fold phi* (from the sweep at the same N); the
//! stages are commanded 0.3 deg past it and the ribbon snaps (BDF2 throughout, no quasi-static phase). For
//! N = 50 and 100, each run is integrated over 25 t_b from the command (the transit and ten
//! bending times of the swing after it): the transit time of the snap event (from the
//! onset at the fold until the midpoint's width direction passes through the ribbon's
//! plane, interpolated between steps), and the largest difference of y0 from the reference
//! run (fixed dt = t_b/160) over the ten bending times after each run's own passage, with the dynamic steps taken, the rejected steps, the factorizations, the
//! Newton iterations and the real-time factor.

use ribbon_actuator::config::{RibbonStretchForm, SimConfig};
use ribbon_actuator::dynamics::hybrid::Simulation;
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};
use ribbon_actuator::study::{Trace, trace_y0};

/// The span of each run, in bending times: the transit (about 14 t_b from the onset) and
/// ten bending times of its swing. Later the swing turns sensitive: two fixed-step
/// references (t_b/160 and t_b/320) agree in y0 to 2e-5 R up to 23 t_b, but differ by 3e-2
/// R at 29 t_b.
const SPAN: f64 = 25.0;

struct Run {
    transit: f64,
    /// Time of the passage (t_b).
    passage: f64,
    /// y0 / R and its rate (per t_b) every t_b / 5, over time / t_b.
    y0: Trace,
    steps: usize,
    rejected: usize,
    factorizations: usize,
    newton: usize,
    rtf: f64,
}

fn run(n: usize, adaptive: bool, dt: f64, tolerance: f64) -> Run {
    let mut cfg = SimConfig::default_config();
    cfg.segments = n;
    cfg.ribbon_stretch = RibbonStretchForm::Off;
    cfg.damping.drag = 0.1;
    cfg.integrator = "bdf2".parse().unwrap();
    cfg.adaptive = adaptive;
    cfg.dt = dt;
    cfg.tolerance = tolerance;
    let t_b = cfg.ribbon.bending_time();
    let mut s = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
    let fold = sweep(&mut s, SweepOptions::default(), |_| {})
        .unwrap()
        .phi_star
        .expect("the narrow ribbon snaps");
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    Continuation::new(&mut s, &mut st, ContinuationOptions::default())
        .advance(&mut st, [1.0, 1.0], fold - 0.5f64.to_radians())
        .unwrap();
    let mut sim = Simulation::from_equilibrium(&cfg, st).unwrap();
    sim.command([fold + 0.3f64.to_radians(); 2]).unwrap();
    let clock = std::time::Instant::now();
    // y0 sampled every t_b / 5 (no shorter than the longest step).
    let y0 = trace_y0(&mut sim, t_b / 5.0, SPAN * t_b).unwrap();
    sim.finish();
    let transit = sim.events.first().and_then(|e| e.transit_time);
    let onset = sim.events.first().map(|e| e.time);
    let wall = clock.elapsed().as_secs_f64();
    let c = sim.counters;
    Run {
        transit: transit.expect("a snap with its transit within the span") / t_b,
        passage: (onset.unwrap() + transit.unwrap()) / t_b,
        y0,
        steps: c.dynamic_steps,
        rejected: c.rejected_steps,
        factorizations: c.factorizations,
        newton: c.newton_iterations,
        rtf: sim.time() / wall,
    }
}

impl Run {
    /// The largest difference of y0 from `reference`'s over the ten bending times after
    /// each run's own passage (the shift of the passage itself is the transit error), read
    /// every t_b / 4 by cubic Hermite interpolation ([`Trace`]: with 22 samples per period of
    /// the swing, about 4.5 t_b, at most 1.7e-5 of its amplitude).
    fn swing_error(&self, reference: &Run) -> f64 {
        self.y0
            .largest_difference_after(self.passage, &reference.y0, reference.passage, 10.0, 40)
    }
}

fn main() {
    let t_b = SimConfig::default_config().ribbon.bending_time();
    let default = SimConfig::default_config();
    println!(
        "t_b = {t_b:.4e} s; default dynamics.tolerance = {:e}, dynamics.dt = {:e} s",
        default.tolerance, default.dt
    );
    println!(
        "{:>4} {:>24} {:>10} {:>8} {:>13} {:>7} {:>8} {:>8} {:>8} {:>8}",
        "N", "run", "transit/tb", "error", "max |dy0|/R", "steps", "rejected", "factors", "newton", "RTF"
    );
    for n in [50, 100] {
        let reference = run(n, false, t_b / 160.0, 1e-5);
        let mut rows = vec![
            ("fixed t_b/160".to_string(), false, t_b / 160.0, 0.0),
            ("fixed t_b/320".to_string(), false, t_b / 320.0, 0.0),
        ];
        rows.push(("fixed t_b/20".to_string(), false, t_b / 20.0, 0.0));
        for tol in [1e-4, 1e-5, 1e-6] {
            rows.push((format!("adaptive tol {tol:e}"), true, default.dt, tol));
        }
        for (name, adaptive, dt, tol) in rows {
            let r = if name == "fixed t_b/160" {
                run(n, adaptive, dt, 1e-5)
            } else {
                run(n, adaptive, dt, tol)
            };
            let dy = r.swing_error(&reference);
            println!(
                "{n:>4} {name:>24} {:>10.4} {:>7.3}% {:>13.2e} {:>7} {:>8} {:>8} {:>8} {:>8.1}",
                r.transit,
                100.0 * (r.transit / reference.transit - 1.0),
                dy,
                r.steps,
                r.rejected,
                r.factorizations,
                r.newton,
                r.rtf
            );
        }
    }
}
