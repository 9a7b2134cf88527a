//! Speed against accuracy: a fixed snap scene run with every integrator over a grid of
//! `N` and `dt`, each run's error measured against a converged reference.
//!
//! ## The scene
//! The narrow steel ribbon (Kirchhoff rod, drag 1 N s/m²) at equilibrium at 118.5°, just
//! below its fold (119.06° at N = 50, 120.03° at N = 25, 118.82° at N = 100). The stage
//! setpoints ramp at 10°/s to 124° and hold; the run ends at 0.8 s, after the snap and
//! most of its ringing.
//!
//! ## Errors, each against the reference run (BDF2, N = 100, dt = t_b/160)
//! - `phi_star`: the stage angle at which the snap becomes visible, the kinetic energy
//!   reaching [`VISIBLE_KINETIC`] of the elastic energy (deg): one definition for every
//!   integrator, the hybrid included;
//! - `y0_after`: `y0` at the end, relative to `R`;
//! - `y0_trajectory`: the RMS over the snap window (from 10 t_b before the reference's
//!   onset to 20 t_b after it) of the difference of `y0(t)` sampled every 0.5 ms, relative to
//!   `R`.

use crate::Real;
use crate::config::{DampingParams, RibbonStretchForm, SimConfig};
use crate::dynamics::hybrid::Simulation;
use crate::rod::RodModel;
use crate::solver::Solver;
use crate::solver::continuation::{Continuation, ContinuationOptions};

/// Start of the scene's ramp (deg).
pub const FROM_DEG: Real = 118.5;
/// End of the ramp (deg).
pub const TO_DEG: Real = 124.0;
/// Ramp rate (deg/s).
pub const RATE_DEG_PER_S: Real = 10.0;
/// Duration of a run (s).
pub const DURATION: Real = 0.8;
/// Sampling period of `y0(t)` (s).
pub const SAMPLE: Real = 5e-4;
/// Kinetic over elastic energy that makes a snap visible: defines the study's `phi*`.
pub const VISIBLE_KINETIC: Real = 1e-3;

/// One run of the scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Run {
    /// `implicit-euler`, `bdf2`, `newmark`, `symplectic` or `hybrid`.
    pub integrator: String,
    /// Segments.
    pub segments: usize,
    /// Time step (s); the longest step of an adaptive run.
    pub dt: Real,
    /// The local-error tolerance of an adaptive run (relative to R).
    pub tolerance: Option<Real>,
    /// `dt / t_b`.
    pub dt_over_tb: Real,
    /// Wall time (s).
    pub wall: Real,
    /// The run's own CPU time (s, [`crate::parallel::thread_cpu_time`]): its wall time alone
    /// on an idle core, whatever ran beside it (`ribbon-sim pareto` runs them side by side).
    pub cpu: Real,
    /// Onset angle (deg), if a snap was seen.
    pub phi_star_deg: Option<Real>,
    /// Onset time (s).
    pub onset_time: Option<Real>,
    /// `y0 / R` at the end.
    pub y0_after: Real,
    /// `y0(t) / R` every [`SAMPLE`] seconds.
    #[serde(skip)]
    pub trajectory: Vec<Real>,
    /// Why the run failed, if it did.
    pub failure: Option<String>,
}

/// A run with its errors against the reference.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Scored {
    /// The run.
    #[serde(flatten)]
    pub run: Run,
    /// `|phi* - phi*_ref|` (deg).
    pub phi_star_error: Option<Real>,
    /// `|y0_after - y0_after_ref| / R`.
    pub y0_after_error: Option<Real>,
    /// RMS of `(y0(t) - y0_ref(t)) / R` over the snap window.
    pub y0_trajectory_error: Option<Real>,
}

/// The scene's configuration for `segments`, at fixed steps `dt`.
pub fn scene(segments: usize, integrator: &str, dt: Real) -> SimConfig {
    let base = SimConfig::default();
    SimConfig {
        segments,
        damping: DampingParams {
            drag: 1.0,
            ..base.damping
        },
        integrator: integrator.parse().expect("a study integrator"),
        dt,
        adaptive: false,
        ..base
    }
    .with_ribbon_stretch(Some(RibbonStretchForm::Off))
}

/// Runs the scene once at fixed steps `dt`.
pub fn run(segments: usize, integrator: &str, dt: Real) -> Run {
    run_config(&scene(segments, integrator, dt), integrator.to_string())
}

/// Runs the scene once with adaptive steps of `integrator` (`bdf2` or `hybrid`) at the
/// local-error `tolerance`, steps up to the default `dynamics.dt` (its `dt`); named
/// `<integrator>-adaptive`.
pub fn run_adaptive(segments: usize, integrator: &str, tolerance: Real) -> Run {
    let mut cfg = scene(segments, integrator, SimConfig::default().dt);
    cfg.adaptive = true;
    cfg.tolerance = tolerance;
    let mut run = run_config(&cfg, format!("{integrator}-adaptive"));
    run.tolerance = Some(tolerance);
    run
}

fn run_config(cfg: &SimConfig, name: String) -> Run {
    let (segments, dt) = (cfg.segments, cfg.dt);
    let t_b = cfg.ribbon.bending_time();
    let mut out = Run {
        integrator: name,
        segments,
        dt,
        tolerance: None,
        dt_over_tb: dt / t_b,
        wall: 0.0,
        cpu: 0.0,
        phi_star_deg: None,
        onset_time: None,
        y0_after: Real::NAN,
        trajectory: Vec::new(),
        failure: None,
    };
    let start_state = {
        let model = RodModel::new(cfg).expect("valid scene");
        let mut s = Solver::new(model, cfg.solver);
        let mut st = s.model.base_state();
        s.newton(&mut st).expect("base state");
        Continuation::new(&mut s, &mut st, ContinuationOptions::default())
            .advance(&mut st, [1.0, 1.0], FROM_DEG.to_radians())
            .expect("below the fold");
        st
    };
    let r = cfg.ribbon.arch_radius;
    let clock = std::time::Instant::now();
    let cpu = crate::parallel::thread_cpu_time();
    let mut sim = match Simulation::from_equilibrium(cfg, start_state) {
        Ok(s) => s,
        Err(e) => {
            out.failure = Some(e.to_string());
            return out;
        }
    };
    // Advance by the larger of dt and the sampling period (the simulation sub-steps
    // within), recording y0, the stage angle and the energies after each call.
    let h = dt.max(SAMPLE);
    let mut record: Vec<[Real; 4]> = vec![[0.0, FROM_DEG, sim.observe().y0 / r, 0.0]];
    let mut t = 0.0;
    while t < DURATION - 1e-12 {
        let step = h.min(DURATION - t);
        let phi = (FROM_DEG + RATE_DEG_PER_S * (t + step)).min(TO_DEG).to_radians();
        if let Err(e) = sim.command([phi, phi]).and_then(|_| sim.advance(step)) {
            out.failure = Some(e.to_string());
            break;
        }
        t += step;
        let o = sim.observe();
        let ratio = sim.kinetic_energy() / o.energy.elastic().abs().max(Real::MIN_POSITIVE);
        record.push([t, o.stage[0].to_degrees(), o.y0 / r, ratio]);
    }
    out.wall = clock.elapsed().as_secs_f64();
    out.cpu = crate::parallel::thread_cpu_time() - cpu;
    if out.failure.is_some() {
        return out;
    }
    out.y0_after = record.last().map_or(Real::NAN, |x| x[2]);
    // y0(t) on the common grid, by linear interpolation.
    let mut j = 0;
    for k in 0..=(DURATION / SAMPLE).round() as usize {
        let tk = k as Real * SAMPLE;
        while j + 2 < record.len() && record[j + 1][0] < tk {
            j += 1;
        }
        let (a, b) = (record[j], record[(j + 1).min(record.len() - 1)]);
        let f = if b[0] > a[0] {
            ((tk - a[0]) / (b[0] - a[0])).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.trajectory.push(a[2] + f * (b[2] - a[2]));
    }
    // The visible onset, the same for every integrator: the first time the kinetic
    // energy exceeds VISIBLE_KINETIC of the elastic energy.
    if let Some(k) = (1..record.len()).find(|&k| record[k][3] > VISIBLE_KINETIC) {
        let (a, b) = (record[k - 1], record[k]);
        let f = if b[3] > a[3] {
            ((VISIBLE_KINETIC - a[3]) / (b[3] - a[3])).clamp(0.0, 1.0)
        } else {
            1.0
        };
        out.onset_time = Some(a[0] + f * (b[0] - a[0]));
        out.phi_star_deg = Some(a[1] + f * (b[1] - a[1]));
    }
    out
}

/// Scores `runs` against `reference`.
pub fn score(reference: &Run, runs: Vec<Run>) -> Vec<Scored> {
    let t_b = scene(reference.segments, "bdf2", reference.dt).ribbon.bending_time();
    let onset = reference.onset_time.unwrap_or(0.0);
    let k0 = ((onset - 10.0 * t_b) / SAMPLE).floor().max(0.0) as usize;
    let k1 = (((onset + 20.0 * t_b) / SAMPLE).ceil() as usize).min(reference.trajectory.len());
    runs.into_iter()
        .map(|run| {
            let ok = run.failure.is_none();
            let phi_star_error = match (run.phi_star_deg, reference.phi_star_deg) {
                (Some(a), Some(b)) if ok => Some((a - b).abs()),
                _ => None,
            };
            let y0_after_error = ok.then(|| (run.y0_after - reference.y0_after).abs());
            let y0_trajectory_error = (ok && run.trajectory.len() >= k1 && k1 > k0).then(|| {
                let s: Real = (k0..k1)
                    .map(|k| (run.trajectory[k] - reference.trajectory[k]).powi(2))
                    .sum();
                (s / (k1 - k0) as Real).sqrt()
            });
            Scored {
                run,
                phi_star_error,
                y0_after_error,
                y0_trajectory_error,
            }
        })
        .collect()
}

/// The grid: every implicit integrator and the hybrid at `N` in `segments` and
/// `dt = t_b / d` for `d` in `divisions`; the explicit integrator at 0.9 and 0.45 times its
/// stability limit for `N` in `explicit_segments`.
pub fn grid(segments: &[usize], divisions: &[Real], explicit_segments: &[usize]) -> Vec<(usize, String, Real)> {
    let t_b = scene(50, "bdf2", 1e-4).ribbon.bending_time();
    let mut out = Vec::new();
    for &n in segments {
        for name in ["implicit-euler", "bdf2", "newmark", "hybrid"] {
            for &d in divisions {
                out.push((n, name.to_string(), t_b / d));
            }
        }
    }
    for &n in explicit_segments {
        let cfg = scene(n, "symplectic", 1e-6);
        let model = RodModel::new(&cfg).expect("valid scene");
        let limit = crate::dynamics::explicit_limit(&model);
        for f in [crate::dynamics::EXPLICIT_SHARE, crate::dynamics::EXPLICIT_SHARE / 2.0] {
            out.push((n, "symplectic".to_string(), f * limit));
        }
    }
    out
}

/// A sampled signal `(t, y, dy/dt)` (times increasing), read between its samples by
/// cubic Hermite interpolation of values and slopes: its error is at most `h⁴ |y''''| / 384`
/// for samples `h` apart, `(omega h)⁴ / 384` of a swing's amplitude (2.5e-5 of it at 20
/// samples a period), where an interpolation of the values alone (Catmull–Rom, third order)
/// leaves 5e-4 of it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// The samples.
    pub samples: Vec<(Real, Real, Real)>,
}

impl Trace {
    /// The signal at `t`, within the samples' span (extrapolated from the end intervals
    /// outside it). Needs two samples.
    pub fn at(&self, t: Real) -> Real {
        let s = &self.samples;
        let k = s.partition_point(|p| p.0 <= t).clamp(1, s.len() - 1) - 1;
        let ((t0, y0, d0), (t1, y1, d1)) = (s[k], s[k + 1]);
        let h = t1 - t0;
        let u = (t - t0) / h;
        let (u2, u3) = (u * u, u * u * u);
        (2.0 * u3 - 3.0 * u2 + 1.0) * y0
            + (u3 - 2.0 * u2 + u) * h * d0
            + (-2.0 * u3 + 3.0 * u2) * y1
            + (u3 - u2) * h * d1
    }

    /// The largest difference from `reference` over `span` after an event of each (this
    /// at `t0`, the reference at `t0_reference`), read at `points` evenly spaced times: the
    /// error of a motion once the shift of the event itself is taken out.
    pub fn largest_difference_after(
        &self,
        t0: Real,
        reference: &Trace,
        t0_reference: Real,
        span: Real,
        points: usize,
    ) -> Real {
        (1..=points)
            .map(|k| {
                let s = span * k as Real / points as Real;
                (self.at(t0 + s) - reference.at(t0_reference + s)).abs()
            })
            .fold(0.0, Real::max)
    }
}

/// Advances `sim` by `every` (s) at a time until `until` (s), tracing `y0 / R` and its rate
/// (per `t_b`, from the velocities: [`crate::observe::midpoint_y`]) against time over `t_b`,
/// from its state now. Sample no more often than the longest step, so that the samples do
/// not cut the steps.
pub fn trace_y0(sim: &mut Simulation, every: Real, until: Real) -> Result<Trace, crate::dynamics::hybrid::SimError> {
    let ribbon = &sim.solver.model.ribbon;
    let (t_b, r, n) = (ribbon.bending_time(), ribbon.arch_radius, sim.solver.model.segments);
    let sample = |sim: &mut Simulation| {
        let rate = crate::observe::midpoint_y(n, &sim.state.v) * t_b / r;
        (sim.time() / t_b, sim.observe().y0 / r, rate)
    };
    let mut trace = Trace {
        samples: vec![sample(sim)],
    };
    while sim.time() < until * (1.0 - 1e-9) {
        sim.advance(every)?;
        trace.samples.push(sample(sim));
    }
    Ok(trace)
}

#[cfg(test)]
mod tests {
    use super::Trace;
    use std::f64::consts::TAU;

    #[test]
    fn the_hermite_trace_is_exact_for_a_cubic_and_fourth_order_for_a_swing() {
        // Exact for cubics: 1e-12 is round-off.
        let cubic = |t: f64| (3.0 - 2.0 * t + 0.5 * t * t - 0.1 * t * t * t, -2.0 + t - 0.3 * t * t);
        let trace = Trace {
            samples: (0..10)
                .map(|k| (k as f64, cubic(k as f64).0, cubic(k as f64).1))
                .collect(),
        };
        for t in [2.3, 4.5, 8.99] {
            assert!((trace.at(t) - cubic(t).0).abs() < 1e-12, "{t}");
        }
        // A sine sampled 20 times a period against one sampled 1000 times (its own error
        // 1e-12), read after events at 0.2 and 0.57, off each other's sample grid: at most
        // (2 pi / 20)^4 / 384 = 2.5e-5 of the amplitude, a bound the sine attains where its
        // fourth derivative peaks (measured 2.50e-5, held to 3e-5); the values-only
        // Catmull-Rom interpolation leaves 5.0e-4 and fails.
        let sine = |dt: f64, shift: f64| Trace {
            samples: (0..(3.0 / dt) as usize)
                .map(|k| {
                    let t = k as f64 * dt;
                    (t + shift, (TAU * t).sin(), TAU * (TAU * t).cos())
                })
                .collect(),
        };
        let worst = sine(0.05, 0.0).largest_difference_after(0.2, &sine(0.001, 0.37), 0.57, 2.0, 97);
        eprintln!("sampled swing: {worst:.3e}");
        assert!(worst < 3e-5, "{worst}");
    }
}
