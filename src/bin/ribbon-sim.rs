//! `ribbon-sim`: offline runs of the ribbon core.
//!
//! `ribbon-sim sweep [--config FILE] [--set KEY=VALUE]... [--to-deg DEG] [--step-deg DEG] [--json]`
//! ramps `phi_left = phi_right = phi` quasi-statically from 0 and reports the snap.

use anyhow::Result;
use clap::{Parser, Subcommand};
use ribbon_actuator::params::{ParamMap, SimConfig};
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, SweepResult, sweep};
use ribbon_actuator::theory;
use serde_json::json;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "ribbon-sim",
    version,
    about = "Offline simulations of the twist-actuated ribbon"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Ramp both stages together from 0 and locate the snap (the paper's protocol).
    Sweep {
        /// ROS 2 parameter file (default: the built-in defaults, i.e. config/default.yaml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override a parameter, e.g. --set ribbon.width=0.015 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Final stage angle (deg).
        #[arg(long, default_value_t = 180.0)]
        to_deg: f64,
        /// Sampling step (deg).
        #[arg(long, default_value_t = 0.5)]
        step_deg: f64,
        /// The stage path's direction DL,DR: phi_left = DL s, phi_right = DR s for s from 0
        /// to --to-deg, scaled so that the faster stage turns by s (1,0: the left stage alone).
        #[arg(long, default_value = "1,1", value_name = "DL,DR")]
        direction: String,
        /// Print one JSON object on stdout instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// The snap map: the fold curves of the base and the inverted branch in the plane of the
    /// two stage angles, by continuation along rays, and the bistable region between them.
    Map {
        /// ROS 2 parameter file.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override a parameter (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Rays per branch, evenly spaced in angle.
        #[arg(long, default_value_t = 72)]
        rays: usize,
        /// Longest stage travel along a ray (deg; one stage alone snaps at about 210 deg).
        #[arg(long, default_value_t = 360.0)]
        horizon_deg: f64,
        /// The chart (SVG).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the map as one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Speed against accuracy: every integrator over a grid of N and dt on a fixed snap
    /// scene, errors against a converged reference, drawn against wall time.
    Pareto {
        /// The chart (SVG); the table is written beside it as .json and .csv.
        #[arg(long, default_value = "docs/pareto.svg")]
        out: PathBuf,
    },
    /// The paper's phase diagrams: Fig. 2a (flip-fold), Fig. 3 (phi-eps), Fig. 4a (gravity),
    /// each many sweeps run in parallel over the cores.
    Phase {
        /// Which diagram.
        #[arg(long, value_enum)]
        kind: PhaseArg,
        /// The chart (SVG).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the points as one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// A dynamic run: both stages ramp together at --rate to --to-deg, then hold until the
    /// motion settles (at most 100 t_b more).
    Run {
        /// ROS 2 parameter file.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Override a parameter (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Final stage angle (deg).
        #[arg(long)]
        to_deg: f64,
        /// Ramp rate of the stage setpoints (deg/s); the stages' own limits apply.
        #[arg(long)]
        rate: f64,
        /// The stage path's direction DL,DR (as for sweep): the setpoints ramp along it.
        #[arg(long, default_value = "1,1", value_name = "DL,DR")]
        direction: String,
        /// implicit-euler | bdf2 | newmark | symplectic | hybrid (default: dynamics.integrator).
        #[arg(long)]
        integrator: Option<String>,
        /// Time step (s); default dynamics.dt, or 0.9 l/v_s for symplectic.
        #[arg(long)]
        dt: Option<f64>,
        /// Print one JSON object on stdout instead of a table.
        #[arg(long)]
        json: bool,
    },
}

/// An input error: printed, exit status 2.
struct InputError(String);

fn config_of(config: &Option<PathBuf>, set: &[String]) -> Result<SimConfig, InputError> {
    let mut params = ParamMap::defaults();
    if let Some(path) = config {
        params.load_file(path).map_err(|e| InputError(e.to_string()))?;
    }
    for s in set {
        params.set_from_str(s, "--set").map_err(|e| InputError(e.to_string()))?;
    }
    SimConfig::from_params(&params).map_err(|e| InputError(e.to_string()))
}

/// `--direction DL,DR`: two finite numbers, not both zero, scaled to max-norm 1.
fn parse_direction(text: &str) -> Result<[f64; 2], InputError> {
    let bad = || {
        InputError(format!(
            "--direction = {text}: must be DL,DR, two finite numbers not both 0"
        ))
    };
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [l, r] = parts.as_slice() else { return Err(bad()) };
    let (l, r): (f64, f64) = (l.parse().map_err(|_| bad())?, r.parse().map_err(|_| bad())?);
    let n = l.abs().max(r.abs());
    if !(l.is_finite() && r.is_finite() && n > 0.0) {
        return Err(bad());
    }
    Ok([l / n, r / n])
}

/// The value, or `None` after printing why the input is invalid.
fn valid<T>(checked: Result<T, InputError>) -> Option<T> {
    match checked {
        Ok(cfg) => Some(cfg),
        Err(InputError(msg)) => {
            eprintln!("ribbon-sim: invalid input: {msg}");
            None
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("ribbon-sim: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Sweep {
            config,
            set,
            to_deg,
            step_deg,
            direction,
            json,
        } => {
            let checked = config_of(&config, &set).and_then(|cfg| {
                let dir = parse_direction(&direction)?;
                if !(to_deg.is_finite() && (0.0..=3600.0).contains(&to_deg)) {
                    return Err(InputError(format!(
                        "--to-deg = {to_deg}: must be finite and in [0, 3600]"
                    )));
                }
                if !(step_deg.is_finite() && step_deg > 0.0 && step_deg <= 10.0) {
                    return Err(InputError(format!(
                        "--step-deg = {step_deg}: must be finite and in (0, 10]"
                    )));
                }
                Ok((cfg, dir))
            });
            let Some((cfg, dir)) = valid(checked) else {
                return Ok(ExitCode::from(2));
            };
            run_sweep(&cfg, to_deg, step_deg, dir, json)
        }
        Command::Map {
            config,
            set,
            rays,
            horizon_deg,
            out,
            json,
        } => {
            let checked = config_of(&config, &set).and_then(|cfg| {
                if !(4..=3600).contains(&rays) {
                    return Err(InputError(format!("--rays = {rays}: must be in [4, 3600]")));
                }
                if !(horizon_deg.is_finite() && horizon_deg > 0.0 && horizon_deg <= 720.0) {
                    return Err(InputError(format!(
                        "--horizon-deg = {horizon_deg}: must be finite and in (0, 720]"
                    )));
                }
                Ok(cfg)
            });
            let Some(cfg) = valid(checked) else {
                return Ok(ExitCode::from(2));
            };
            run_map(&cfg, rays, horizon_deg, out.as_deref(), json)
        }
        Command::Pareto { out } => run_pareto(&out),
        Command::Phase { kind, out, json } => run_phase(kind, out.as_deref(), json),
        Command::Run {
            config,
            set,
            to_deg,
            rate,
            direction,
            integrator,
            dt,
            json,
        } => {
            let checked = config_of(&config, &set).and_then(|mut cfg| {
                let dir = parse_direction(&direction)?;
                if !(to_deg.is_finite() && to_deg.abs() <= 3600.0) {
                    return Err(InputError(format!(
                        "--to-deg = {to_deg}: must be finite and in [-3600, 3600]"
                    )));
                }
                if !(rate.is_finite() && rate > 0.0) {
                    return Err(InputError(format!("--rate = {rate}: must be finite and > 0 (deg/s)")));
                }
                if let Some(name) = integrator {
                    cfg.integrator = ribbon_actuator::config::Method::from_name(&name).ok_or_else(|| {
                        InputError(format!(
                            "--integrator = {name}: must be one of {}",
                            ribbon_actuator::params::INTEGRATORS.join(" | ")
                        ))
                    })?;
                }
                match dt {
                    Some(dt) if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) => {
                        return Err(InputError(format!("--dt = {dt}: must be finite and in (0, 1] (s)")));
                    }
                    Some(dt) => cfg.dt = dt,
                    None if cfg.integrator.is_explicit() => {
                        let model = RodModel::new(&cfg).map_err(|e| InputError(e.to_string()))?;
                        cfg.dt = 0.9 * model.rest_length / cfg.ribbon.sound_speed();
                    }
                    None => {}
                }
                Ok((cfg, dir))
            });
            let Some((cfg, dir)) = valid(checked) else {
                return Ok(ExitCode::from(2));
            };
            run_dynamic(&cfg, to_deg, rate, dir, json)
        }
    }
}

fn run_dynamic(cfg: &SimConfig, to_deg: f64, rate_deg: f64, dir: [f64; 2], json: bool) -> Result<ExitCode> {
    use ribbon_actuator::dynamics::hybrid::Simulation;
    let mut sim = Simulation::new(cfg)?;
    let r = cfg.ribbon.arch_radius;
    let t_b = sim.t_b;
    let to = to_deg.to_radians();
    let rate = rate_deg.to_radians();
    let t_ramp = to.abs() / rate;
    let t_max = t_ramp + 100.0 * t_b;
    // The control period: commands and samples; the simulation steps within it.
    let period = (t_max / 2000.0).max(cfg.dt);
    let start = std::time::Instant::now();
    let mut samples = Vec::new();
    let progress = !json && std::io::stderr().is_terminal();
    loop {
        let t = sim.time() + period;
        let phi = to.signum() * (rate * t).min(to.abs());
        sim.command([phi * dir[0], phi * dir[1]])?;
        sim.advance(period)?;
        let o = sim.observe();
        samples.push(json!({
            "time": sim.time(),
            "phi_deg": o.stage[0].to_degrees(),
            "y0_over_r": o.y0 / r,
            "kinetic_energy": sim.kinetic_energy(),
            "elastic_energy": o.energy.elastic(),
            "mode": sim.mode,
        }));
        if progress && samples.len() % 100 == 0 {
            eprint!("\r  t = {:.4} s of at most {t_max:.4}", sim.time());
        }
        let at_end = sim.time() >= t_ramp && sim.drive.settled();
        if (at_end && sim.settled() && sim.time() > t_ramp + t_b) || sim.time() >= t_max {
            break;
        }
    }
    // A snap still under way is reported, as unfinished.
    sim.finish();
    if progress {
        eprint!("\r{:50}\r", "");
    }
    let wall = start.elapsed().as_secs_f64();
    let c = sim.counters;
    let snaps: Vec<_> = sim
        .events
        .iter()
        .map(|e| {
            json!({
                "time": e.time,
                "phi_deg": e.stage_at_onset[0].to_degrees(),
                "stage_deg": [e.stage_at_onset[0].to_degrees(), e.stage_at_onset[1].to_degrees()],
                "y0_before_over_r": e.y0_before / r,
                "y0_after_over_r": e.y0_after / r,
                "energy_released": e.energy_released,
                "peak_kinetic_energy": e.peak_kinetic_energy,
                "duration": e.duration,
                "duration_over_tb": e.duration_over_tb,
                "transit_time": e.transit_time,
                "kind": e.kind,
                "end": e.end,
            })
        })
        .collect();
    if json {
        println!(
            "{}",
            json!({
                "integrator": cfg.integrator.name(),
                "dt": cfg.dt,
                "t_b": t_b,
                "snaps": snaps,
                "steps": c.steps,
                "quasi_static_updates": c.quasi_static_updates,
                "newton_iterations": c.newton_iterations,
                "retries": c.retries,
                "adaptive": cfg.adaptive && !cfg.integrator.is_explicit(),
                "tolerance": cfg.tolerance,
                "dynamic_steps": c.dynamic_steps,
                "rejected_steps": c.rejected_steps,
                "factorizations": c.factorizations,
                "tracking_updates": c.tracking_updates,
                "mode_switches": c.mode_switches,
                "wall_ms": wall * 1e3,
                "sim_time": sim.time(),
                "real_time_factor": sim.time() / wall,
                "samples": samples,
            })
        );
    } else {
        println!(
            "{} run to {to_deg} deg at {rate_deg} deg/s, dt = {:.3e} s, t_b = {t_b:.4e} s",
            cfg.integrator.name(),
            cfg.dt
        );
        for e in &sim.events {
            println!(
                "snap at t = {:.4} s, phi = {:.3} deg ({:?}): y0/R {:+.4} -> {:+.4}, released {:.4e} J, peak KE {:.4e} J, duration {:.1} t_b",
                e.time,
                e.stage_at_onset[0].to_degrees(),
                e.kind,
                e.y0_before / r,
                e.y0_after / r,
                e.energy_released,
                e.peak_kinetic_energy,
                e.duration_over_tb
            );
        }
        println!(
            "sim time {:.4} s, wall {:.1} ms, real-time factor {:.2}, {} steps ({} quasi-static), {} Newton iterations, {} retries",
            sim.time(),
            wall * 1e3,
            sim.time() / wall,
            c.steps,
            c.quasi_static_updates,
            c.newton_iterations,
            c.retries
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn run_sweep(cfg: &SimConfig, to_deg: f64, step_deg: f64, dir: [f64; 2], json: bool) -> Result<ExitCode> {
    let model = RodModel::new(cfg)?;
    let ribbon = model.ribbon;
    let r = ribbon.arch_radius;
    let c = model.c;
    let mut solver = Solver::new(model, cfg.solver);
    let options = SweepOptions {
        to: to_deg.to_radians(),
        step: step_deg.to_radians(),
        direction: dir,
        ..SweepOptions::default()
    };
    let start = std::time::Instant::now();
    let mut next_report = 10.0;
    let progress = !json && std::io::stderr().is_terminal();
    let res = sweep(&mut solver, options, |s| {
        let deg = s.phi.to_degrees();
        if progress && deg + 1e-9 >= next_report {
            eprint!("\r  phi = {deg:6.1} deg of {to_deg:.1}");
            let _ = std::io::stderr().flush();
            next_report += 10.0;
        }
    })?;
    let wall_ms = start.elapsed().as_secs_f64() * 1e3;
    if progress {
        eprint!("\r{:40}\r", "");
    }
    let th = theory::model_response(&solver.model);
    if json {
        println!("{}", sweep_json(&res, cfg, r, th, wall_ms, dir));
    } else {
        print_table(&res, cfg, r, c, th, wall_ms);
    }
    Ok(ExitCode::SUCCESS)
}

fn sweep_json(
    res: &SweepResult,
    cfg: &SimConfig,
    r: f64,
    th: theory::LinearResponse,
    wall_ms: f64,
    dir: [f64; 2],
) -> String {
    let samples: Vec<_> = res
        .samples
        .iter()
        .map(|s| {
            json!({
                "phi_deg": s.phi.to_degrees(),
                "stage_deg": s.obs.stage.map(f64::to_degrees),
                "y0_over_r": s.obs.y0 / r,
                "tau_left": s.obs.stage_torque[0],
                "tau_right": s.obs.stage_torque[1],
                "energy": s.obs.energy.elastic(),
                "negative_eigenvalues": s.negative_eigenvalues,
                "lowest_eigenvalue": s.lowest_eigenvalue,
                "end_twist_fraction": s.obs.end_twist_fraction,
                "end_twist_fractions": s.obs.end_twist_fractions,
                "min_distance_over_w": s.shape.min_distance_over_w,
                "surface_gap_over_h": s.shape.surface_gap_over_h,
                "middle_dip_over_r": s.shape.middle_dip_over_r,
                "omega2_r": s.shape.omega2_r,
                "flip_indicator": s.obs.flip_indicator,
                "m_shape": s.shape.m_shape,
            })
        })
        .collect();
    let snaps: Vec<_> = res
        .snaps
        .iter()
        .map(|s| {
            let j = &s.jump;
            json!({
                "phi_deg": ribbon_actuator::solver::sweep::path_at(j.stage_at_fold, dir).to_degrees(),
                "stage_deg": j.stage_at_fold.map(f64::to_degrees),
                "kind": s.kind,
                "y0_before_over_r": j.before.y0 / r,
                "y0_after_over_r": j.after.y0 / r,
                "energy_released": j.before.energy.elastic() - j.after.energy.elastic(),
            })
        })
        .collect();
    let (used, left_out) = ribbon_actuator::scene::terms(cfg);
    let last = res.samples.last().expect("the base sample at least");
    json!({
        "phi_star_deg": res.phi_star.map(f64::to_degrees),
        "direction": dir,
        "transition": res.transition,
        "y0_slope": res.y0_slope,
        "torque_slope": res.torque_slope,
        "theory": {"y0_slope": th.y0_slope, "torque_slope": th.torque_slope},
        "segments": cfg.segments,
        "ribbon_stretch": cfg.ribbon_stretch.name(),
        "bending_stiffness": cfg.bending_stiffness.name(),
        "wall_ms": wall_ms,
        "snaps": snaps,
        "min_distance_over_w": res.min_distance_over_w,
        "end_twist_fraction": last.obs.end_twist_fraction,
        "end_twist_fractions": last.obs.end_twist_fractions,
        "m_shape": res.m_shape,
        "contact": res.contact.map(|c| json!({
            "phi_deg": c.phi.to_degrees(),
            "surface_gap_over_h": c.surface_gap_over_h,
            "min_distance_over_w": c.min_distance_over_w,
        })),
        "active_terms": used.iter().map(|t| t.name.clone()).collect::<Vec<_>>(),
        "terms_why": used.iter().chain(&left_out).map(|t| json!({
            "term": t.name,
            "in": used.contains(t),
            "why": t.reason,
        })).collect::<Vec<_>>(),
        "samples": samples,
    })
    .to_string()
}

fn print_table(res: &SweepResult, cfg: &SimConfig, r: f64, c: f64, th: theory::LinearResponse, wall_ms: f64) {
    let rb = &cfg.ribbon;
    println!(
        "ribbon (h, w, R) = ({:.3}, {:.3}, {:.1}) mm, E = {:.3e} Pa, nu = {}, N = {}, ribbon stretch: {}",
        rb.thickness * 1e3,
        rb.width * 1e3,
        rb.arch_radius * 1e3,
        rb.young_modulus,
        rb.poisson_ratio,
        cfg.segments,
        cfg.ribbon_stretch.name()
    );
    println!(
        "{:>9} {:>10} {:>12} {:>12} {:>12} {:>4} {:>12}",
        "phi[deg]", "y0/R", "tau_L[N m]", "tau_R[N m]", "E[J]", "neg", "lambda[1/s2]"
    );
    let every = (res.samples.len() / 36).max(1);
    for (k, s) in res.samples.iter().enumerate() {
        let near_jump = res
            .snaps
            .iter()
            .any(|j| (j.jump.stage_at_fold[0] - s.phi).abs() < 0.6_f64.to_radians());
        if k % every == 0 || near_jump || k + 1 == res.samples.len() {
            println!(
                "{:9.2} {:+10.5} {:+12.4e} {:+12.4e} {:12.5e} {:4} {:12.4e}",
                s.phi.to_degrees(),
                s.obs.y0 / r,
                s.obs.stage_torque[0],
                s.obs.stage_torque[1],
                s.obs.energy.elastic(),
                s.negative_eigenvalues,
                s.lowest_eigenvalue
            );
        }
    }
    for s in &res.snaps {
        let j = &s.jump;
        println!(
            "jump at phi = {:.3} deg ({}): y0/R {:+.4} -> {:+.4}, energy released {:.4e} J",
            j.stage_at_fold[0].to_degrees(),
            serde_json::to_value(s.kind)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            j.before.y0 / r,
            j.after.y0 / r,
            j.before.energy.elastic() - j.after.energy.elastic()
        );
    }
    let last = res.samples.last().expect("the base sample at least");
    println!(
        "closest approach of the centerline to itself: {:.3} w; at the end: twist in the outer fifths {:.3}, middle dip {:.4} R{}{}",
        res.min_distance_over_w,
        last.obs.end_twist_fraction,
        last.shape.middle_dip_over_r,
        if res.m_shape { "; M-shape on the path" } else { "" },
        res.contact.map_or(String::new(), |c| format!(
            "; self-contact from phi = {:.1} deg (gap {:.2} h)",
            c.phi.to_degrees(),
            c.surface_gap_over_h
        ))
    );
    let (used, left_out) = ribbon_actuator::scene::terms(cfg);
    for t in &used {
        println!("term in: {} ({})", t.name, t.reason);
    }
    for t in &left_out {
        println!("term out: {} ({})", t.name, t.reason);
    }
    println!(
        "transition: {:?}, phi* = {}",
        res.transition,
        res.phi_star
            .map_or("none".to_string(), |p| format!("{:.3} deg", p.to_degrees()))
    );
    println!(
        "linear response: (dy0/dphi)/R = {:.5} (theory {:.5}), (dtau/dphi) R/C = {:.5} (theory {:.5}); C = {c:.4e} N m^2",
        res.y0_slope, th.y0_slope, res.torque_slope, th.torque_slope
    );
    println!("wall time: {wall_ms:.1} ms");
}

fn run_pareto(out: &std::path::Path) -> Result<ExitCode> {
    use ribbon_actuator::study;
    let t_b = study::scene(50, "bdf2", 1e-4).ribbon.bending_time();
    eprintln!("reference: bdf2, N = 100, dt = t_b/160");
    let reference = study::run(100, "bdf2", t_b / 160.0);
    anyhow::ensure!(reference.failure.is_none(), "reference failed: {:?}", reference.failure);
    // The explicit integrator at N = 100 would take minutes (dt = 0.6 µs): left out.
    let grid = study::grid(&[25, 50, 100], &[5.0, 10.0, 20.0, 40.0, 80.0], &[25, 50]);
    let mut runs = Vec::new();
    let adaptive: Vec<(usize, &str, f64)> = [25, 50, 100]
        .into_iter()
        .flat_map(|n| {
            ["bdf2", "hybrid"]
                .into_iter()
                .flat_map(move |name| [1e-4, 1e-5, 1e-6].map(|tol| (n, name, tol)))
        })
        .collect();
    let total = grid.len() + adaptive.len();
    for (k, (n, name, dt)) in grid.iter().enumerate() {
        eprintln!("[{}/{total}] {name}, N = {n}, dt = {:.3e} s", k + 1, dt);
        runs.push(study::run(*n, name, *dt));
    }
    for (k, (n, name, tol)) in adaptive.iter().enumerate() {
        eprintln!(
            "[{}/{total}] {name} adaptive, N = {n}, tolerance {tol:e}",
            grid.len() + k + 1
        );
        runs.push(study::run_adaptive(*n, name, *tol));
    }
    let scored = study::score(&reference, runs);
    let table = serde_json::json!({
        "scene": {
            "ribbon_mm": [0.2, 8.0, 108.0],
            "model": "Kirchhoff rod (no in-plane stretch), drag 1 N s/m^2",
            "from_deg": study::FROM_DEG,
            "to_deg": study::TO_DEG,
            "rate_deg_per_s": study::RATE_DEG_PER_S,
            "duration_s": study::DURATION,
            "t_b": t_b,
        },
        "reference": {"integrator": reference.integrator, "segments": reference.segments, "dt": reference.dt,
                      "wall": reference.wall, "phi_star_deg": reference.phi_star_deg, "y0_after": reference.y0_after},
        "runs": scored,
    });
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(out.with_extension("json"), serde_json::to_string_pretty(&table)?)?;
    let mut csv = String::from(
        "integrator,segments,dt,dt_over_tb,tolerance,wall_s,phi_star_deg,phi_star_error_deg,y0_after_error,y0_trajectory_error,failure\n",
    );
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.6e}"));
    for s in &scored {
        csv.push_str(&format!(
            "{},{},{:.6e},{:.5},{},{:.6e},{},{},{},{},{}\n",
            s.run.integrator,
            s.run.segments,
            s.run.dt,
            s.run.dt_over_tb,
            opt(s.run.tolerance),
            s.run.wall,
            opt(s.run.phi_star_deg),
            opt(s.phi_star_error),
            opt(s.y0_after_error),
            opt(s.y0_trajectory_error),
            s.run.failure.clone().unwrap_or_default().replace(',', ";")
        ));
    }
    std::fs::write(out.with_extension("csv"), csv)?;
    draw_pareto(out, &scored)?;
    eprintln!("wrote {}, .json, .csv", out.display());
    Ok(ExitCode::SUCCESS)
}

fn draw_pareto(out: &std::path::Path, scored: &[ribbon_actuator::study::Scored]) -> Result<()> {
    use plotters::prelude::*;
    let root = SVGBackend::new(out, (1500, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 3));
    type Metric = fn(&ribbon_actuator::study::Scored) -> Option<f64>;
    let metrics: [(&str, Metric); 3] = [
        ("phi* error (deg)", |s| s.phi_star_error),
        ("post-snap y0 error / R", |s| s.y0_after_error),
        ("y0(t) RMS error / R during the snap", |s| s.y0_trajectory_error),
    ];
    let names = [
        "implicit-euler",
        "bdf2",
        "newmark",
        "symplectic",
        "hybrid",
        "bdf2-adaptive",
        "hybrid-adaptive",
    ];
    let colors = [RED, BLUE, MAGENTA, BLACK, GREEN, CYAN, RGBColor(230, 140, 0)];
    let walls: Vec<f64> = scored.iter().map(|s| s.run.wall).filter(|w| *w > 0.0).collect();
    let (wmin, wmax) = walls
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), w| (a.min(*w), b.max(*w)));
    for (panel, (title, metric)) in panels.iter().zip(metrics) {
        let errors: Vec<f64> = scored.iter().filter_map(metric).filter(|e| *e > 0.0).collect();
        let emax = errors.iter().cloned().fold(f64::MIN_POSITIVE, f64::max);
        let floor = errors.iter().cloned().fold(emax, f64::min) / 3.0;
        let mut chart = ChartBuilder::on(panel)
            .caption(format!("{title}; N = 25 faint, 50, 100 thick"), ("sans-serif", 15))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((wmin * 0.7..wmax * 1.5).log_scale(), (floor..emax * 3.0).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("wall time (s)")
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .x_label_formatter(&|x| format!("{x:.2}"))
            .draw()?;
        for (name, color) in names.iter().zip(colors) {
            for n in [25usize, 50, 100] {
                let mut pts: Vec<(f64, f64)> = scored
                    .iter()
                    .filter(|s| s.run.integrator == *name && s.run.segments == n)
                    .filter_map(|s| metric(s).map(|e| (s.run.wall, e.max(floor))))
                    .collect();
                if pts.is_empty() {
                    continue;
                }
                pts.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
                let style = match n {
                    100 => color.stroke_width(3),
                    50 => color.stroke_width(2),
                    _ => color.mix(0.5).stroke_width(1),
                };
                let series = chart.draw_series(LineSeries::new(pts.clone(), style))?;
                if n == 50
                    || (*name == "newmark"
                        && !scored
                            .iter()
                            .any(|s| s.run.integrator == "newmark" && s.run.segments == 50 && metric(s).is_some()))
                {
                    series
                        .label(name.to_string())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
                }
                chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))?;
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 11))
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// The diagrams of `ribbon-sim phase`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum PhaseArg {
    /// Fig. 2a: flip or fold over w/R and h/R, and the critical width at R = 115 mm.
    FlipFold,
    /// Fig. 3: phi* against eps = w/h - 1.
    PhiEps,
    /// Fig. 4a: phi* against R/l_g.
    Gravity,
}

fn run_phase(kind: PhaseArg, out: Option<&std::path::Path>, json: bool) -> Result<ExitCode> {
    use ribbon_actuator::phase::{self, PhaseKind};
    let kind = match kind {
        PhaseArg::FlipFold => PhaseKind::FlipFold,
        PhaseArg::PhiEps => PhaseKind::PhiEps,
        PhaseArg::Gravity => PhaseKind::Gravity,
    };
    let configs = phase::configs(kind).map_err(anyhow::Error::msg)?;
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let start = std::time::Instant::now();
    let shown = std::io::stderr().is_terminal();
    let progress = |done: usize, total: usize| {
        if shown {
            eprint!("\r  {done}/{total} sweeps");
            let _ = std::io::stderr().flush();
        } else if done == total || done % 10 == 0 {
            eprintln!("  {done}/{total} sweeps");
        }
    };
    let points = phase::run_all(&configs, threads, &progress);
    if shown {
        eprintln!();
    }
    // The critical width at R = 115 mm, h = 0.2 mm, to 0.1 mm, for each in-plane form.
    let mut widths = Vec::new();
    if kind == PhaseKind::FlipFold {
        let forms = ["quartic", "quartic-1mnu", "saturating"];
        let found: Vec<_> = std::thread::scope(|scope| {
            let handles: Vec<_> = forms
                .iter()
                .map(|f| {
                    scope.spawn(move || {
                        let extra = [format!("model.ribbon_stretch={f}")];
                        (*f, phase::critical_width(2e-4, 0.115, 0.006, 0.020, 1e-4, &extra))
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().expect("bracket thread")).collect()
        });
        let sqrt_rh = (0.115f64 * 2e-4).sqrt();
        for (form, bracket) in found {
            match bracket {
                Some((a, b)) => {
                    eprintln!(
                        "critical width ({form}): {:.2}-{:.2} mm, w_c/sqrt(R h) = {:.3} (paper 2.3)",
                        a * 1e3,
                        b * 1e3,
                        0.5 * (a + b) / sqrt_rh
                    );
                    widths.push(json!({"form": form, "flips_mm": a * 1e3, "folds_mm": b * 1e3,
                        "wc_over_sqrt_rh": 0.5 * (a + b) / sqrt_rh}));
                }
                None => {
                    eprintln!("critical width ({form}): no flip/fold boundary between 6 and 20 mm");
                    widths.push(json!({"form": form, "flips_mm": null, "folds_mm": null, "wc_over_sqrt_rh": null}));
                }
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();
    eprintln!("{} sweeps on {threads} threads in {wall:.1} s", points.len());
    for p in points.iter().filter(|p| p.error.is_some()) {
        eprintln!(
            "  failed: (h, w, R) = ({:.3}, {:.3}, {:.1}) mm, R/l_g = {:.3}: {}",
            p.h * 1e3,
            p.w * 1e3,
            p.r * 1e3,
            p.r_over_lg,
            p.error.as_deref().unwrap_or("")
        );
    }
    if let Some(out) = out {
        match kind {
            PhaseKind::FlipFold => draw_flip_fold(out, &points, &widths)?,
            PhaseKind::PhiEps => draw_phi_eps(out, &points)?,
            PhaseKind::Gravity => draw_gravity(out, &points)?,
        }
        eprintln!("chart: {}", out.display());
    }
    if json {
        println!(
            "{}",
            json!({"kind": format!("{kind:?}"), "wall_s": wall, "threads": threads,
                "points": points, "critical_widths": widths})
        );
    } else {
        print_phase(kind, &points);
    }
    Ok(ExitCode::SUCCESS)
}

fn print_phase(kind: ribbon_actuator::phase::PhaseKind, points: &[ribbon_actuator::phase::Point]) {
    println!(
        "{:>7} {:>7} {:>7} {:>7} {:>11} {:>9} {:>7}  snaps",
        "h[mm]", "w[mm]", "R[mm]", "R/l_g", "transition", "phi*[deg]", "min d/w"
    );
    for p in points {
        let snaps: Vec<String> = p.snaps.iter().map(|(a, k)| format!("{a:.1} {k:?}")).collect();
        println!(
            "{:7.3} {:7.3} {:7.1} {:7.3} {:>11} {:>9} {:7.2}  {}",
            p.h * 1e3,
            p.w * 1e3,
            p.r * 1e3,
            p.r_over_lg,
            format!("{:?}", p.transition).to_lowercase(),
            p.phi_star_deg.map_or("-".into(), |x| format!("{x:.2}")),
            p.min_distance_over_w,
            snaps.join(", ")
        );
    }
    let _ = kind;
}

/// A legend key for a line series: a 20 px stroke in `style`.
fn line_key(
    style: impl Into<plotters::style::ShapeStyle>,
) -> impl Fn((i32, i32)) -> plotters::element::PathElement<(i32, i32)> {
    let style = style.into();
    move |(x, y)| plotters::element::PathElement::new(vec![(x, y), (x + 20, y)], style)
}

/// The phase charts' legend box at `position`.
fn draw_legend<'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut plotters::chart::ChartContext<'a, plotters::prelude::SVGBackend<'a>, CT>,
    position: plotters::chart::SeriesLabelPosition,
) -> Result<()> {
    use plotters::prelude::*;
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

fn draw_flip_fold(
    out: &std::path::Path,
    points: &[ribbon_actuator::phase::Point],
    widths: &[serde_json::Value],
) -> Result<()> {
    use plotters::prelude::*;
    use ribbon_actuator::solver::sweep::Transition;
    let root = SVGBackend::new(out, (760, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let xmax = points.iter().map(|p| p.h / p.r).fold(0.0, f64::max) * 1.1;
    let ymax = points.iter().map(|p| p.w / p.r).fold(0.0, f64::max) * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "flip (o) or fold (x) of steel ribbons, R = 100 mm (Fig. 2a)",
            ("sans-serif", 17),
        )
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..xmax, 0.0..ymax)?;
    chart.configure_mesh().x_desc("h / R").y_desc("w / R").draw()?;
    let flips = points
        .iter()
        .filter(|p| matches!(p.transition, Transition::Flip | Transition::Continuous));
    chart
        .draw_series(flips.map(|p| Circle::new((p.h / p.r, p.w / p.r), 5, BLUE.stroke_width(2))))?
        .label("flip")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, BLUE.stroke_width(2)));
    let folds = points.iter().filter(|p| p.transition == Transition::Fold);
    chart
        .draw_series(folds.map(|p| Cross::new((p.h / p.r, p.w / p.r), 5, RED.stroke_width(2))))?
        .label("fold")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(2)));
    let other = points
        .iter()
        .filter(|p| p.transition == Transition::None || p.error.is_some());
    chart.draw_series(other.map(|p| TriangleMarker::new((p.h / p.r, p.w / p.r), 5, BLACK)))?;
    let line = |c: f64| {
        (0..=100).map(move |k| {
            let x = xmax * k as f64 / 100.0;
            (x, c * x.sqrt())
        })
    };
    chart
        .draw_series(LineSeries::new(line(2.3), BLACK.stroke_width(2)))?
        .label("paper: w*/R = 2.3 sqrt(h/R)")
        .legend(line_key(BLACK.stroke_width(2)));
    if let Some(c) = widths
        .iter()
        .find(|w| w["form"] == "saturating")
        .and_then(|w| w["wc_over_sqrt_rh"].as_f64())
    {
        chart
            .draw_series(LineSeries::new(line(c), GREEN.stroke_width(2)))?
            .label(format!("bracketed at R = 115 mm: {c:.2} sqrt(h/R)"))
            .legend(line_key(GREEN.stroke_width(2)));
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present()?;
    Ok(())
}

fn draw_phi_eps(out: &std::path::Path, points: &[ribbon_actuator::phase::Point]) -> Result<()> {
    use plotters::prelude::*;
    let root = SVGBackend::new(out, (760, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let eps: Vec<(f64, f64)> = points
        .iter()
        .filter_map(|p| p.phi_star_deg.map(|phi| (p.w / p.h - 1.0, phi)))
        .collect();
    let xmin = eps.iter().map(|e| e.0).fold(f64::INFINITY, f64::min) * 0.8;
    let xmax = eps.iter().map(|e| e.0).fold(0.0, f64::max) * 1.25;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "phi* against eps = w/h - 1, h = 0.2 mm, R = 108 mm (Fig. 3)",
            ("sans-serif", 17),
        )
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d((xmin..xmax).log_scale(), 80.0..125.0)?;
    chart
        .configure_mesh()
        .x_desc("eps")
        .y_desc("phi* (deg)")
        .x_label_formatter(&|x| format!("{x:.2}"))
        .draw()?;
    chart
        .draw_series(LineSeries::new(eps.clone(), BLUE.stroke_width(2)))?
        .label("this model (default: in-plane stretching auto)")
        .legend(line_key(BLUE.stroke_width(2)));
    chart.draw_series(eps.iter().map(|p| Circle::new(*p, 3, BLUE.filled())))?;
    for (v, label) in [
        (90.0, "paper: 90 deg (eps -> 0)"),
        (115.0, "paper: about 115 deg (thin)"),
    ] {
        chart
            .draw_series(LineSeries::new(
                vec![(xmin, v), (xmax, v)],
                BLACK.mix(0.6).stroke_width(1),
            ))?
            .label(label)
            .legend(line_key(BLACK.mix(0.6)));
    }
    draw_legend(&mut chart, SeriesLabelPosition::LowerRight)?;
    root.present()?;
    Ok(())
}

fn draw_gravity(out: &std::path::Path, points: &[ribbon_actuator::phase::Point]) -> Result<()> {
    use plotters::prelude::*;
    use ribbon_actuator::solver::sweep::SnapKind;
    let root = SVGBackend::new(out, (760, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "phi* against R/l_g, h = 1 mm, L = 240 mm, nu = 0.5, gravity -z (Fig. 4a)",
            ("sans-serif", 16),
        )
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(0.45..1.65, 100.0..185.0)?;
    chart
        .configure_mesh()
        .x_desc("R / l_g,  l_g = (E h^2 / (12 rho g))^(1/3)")
        .y_desc("phi* (deg)")
        .draw()?;
    for (v, label) in [(1.16, "paper: M-shape above 1.16"), (1.43, "paper: no flip above 1.43")] {
        chart
            .draw_series(LineSeries::new(
                vec![(v, 100.0), (v, 185.0)],
                BLACK.mix(0.5).stroke_width(1),
            ))?
            .label(label)
            .legend(line_key(BLACK.mix(0.5)));
    }
    let via_m = |p: &&ribbon_actuator::phase::Point| p.snaps.iter().any(|s| s.1 == SnapKind::MShape);
    let direct: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| !via_m(p))
        .filter_map(|p| p.phi_star_deg.map(|phi| (p.r_over_lg, phi)))
        .collect();
    chart
        .draw_series(direct.iter().map(|p| Circle::new(*p, 4, BLUE.filled())))?
        .label("flip")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, BLUE.filled()));
    let through_m: Vec<(f64, f64)> = points
        .iter()
        .filter(via_m)
        .filter_map(|p| p.phi_star_deg.map(|phi| (p.r_over_lg, phi)))
        .collect();
    chart
        .draw_series(through_m.iter().map(|p| Circle::new(*p, 4, MAGENTA.filled())))?
        .label("flip from an M-shape")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, MAGENTA.filled()));
    let m_onset: Vec<(f64, f64)> = points
        .iter()
        .flat_map(|p| {
            p.snaps
                .iter()
                .filter(|s| s.1 == SnapKind::MShape)
                .map(move |s| (p.r_over_lg, s.0))
        })
        .collect();
    chart
        .draw_series(m_onset.iter().map(|p| Cross::new(*p, 4, MAGENTA.stroke_width(1))))?
        .label("jump into the M-shape")
        .legend(|(x, y)| Cross::new((x + 10, y), 4, MAGENTA.stroke_width(1)));
    let stuck: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.phi_star_deg.is_none())
        .map(|p| (p.r_over_lg, 180.0))
        .collect();
    chart
        .draw_series(stuck.iter().map(|p| TriangleMarker::new(*p, 5, RED.filled())))?
        .label("no flip by 180 deg")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 5, RED.filled()));
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present()?;
    Ok(())
}

fn run_map(
    cfg: &SimConfig,
    rays: usize,
    horizon_deg: f64,
    out: Option<&std::path::Path>,
    json: bool,
) -> Result<ExitCode> {
    use ribbon_actuator::solver::map::fold_map;
    let solver = Solver::new(RodModel::new(cfg)?, cfg.solver);
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let start = std::time::Instant::now();
    let map = fold_map(&solver, rays, horizon_deg.to_radians(), threads)?;
    let wall_s = start.elapsed().as_secs_f64();
    let ray_json = |rs: &[ribbon_actuator::solver::map::RayFold]| -> Vec<serde_json::Value> {
        rs.iter()
            .map(|r| {
                json!({
                    "angle_deg": r.angle.to_degrees(),
                    "direction": r.direction,
                    "fold_deg": r.fold.map(|f| f.map(f64::to_degrees)),
                    "travel_deg": r.travel.map(f64::to_degrees),
                    "kind": r.kind,
                })
            })
            .collect()
    };
    if json {
        println!(
            "{}",
            json!({
                "horizon_deg": horizon_deg,
                "rays": rays,
                "base": ray_json(&map.base),
                "inverted_at_deg": map.inverted_at.map(|s| s.map(f64::to_degrees)),
                "inverted": ray_json(&map.inverted),
                "wall_s": wall_s,
                "threads": threads,
            })
        );
    } else {
        println!(
            "fold curves by continuation along {rays} rays per branch, horizon {horizon_deg} deg, {wall_s:.2} s on {threads} threads"
        );
        println!(
            "{:>10} {:>22} {:>22}",
            "ray[deg]", "base fold (L,R)[deg]", "inverted fold (L,R)[deg]"
        );
        for (k, b) in map.base.iter().enumerate() {
            let f = |r: Option<&ribbon_actuator::solver::map::RayFold>| match r.and_then(|r| r.fold) {
                Some(f) => format!("({:8.3}, {:8.3})", f[0].to_degrees(), f[1].to_degrees()),
                None => "none".into(),
            };
            println!(
                "{:10.1} {:>22} {:>22}",
                b.angle.to_degrees(),
                f(Some(b)),
                f(map.inverted.get(k))
            );
        }
    }
    if let Some(out) = out {
        draw_map(out, cfg, &map)?;
        if !json {
            println!("chart: {}", out.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn draw_map(out: &std::path::Path, cfg: &SimConfig, map: &ribbon_actuator::solver::map::FoldMap) -> Result<()> {
    use plotters::prelude::*;
    // Each branch's region: its fold curve, closed, where a ray has a fold; the horizon
    // where it has none.
    let curve = |rays: &[ribbon_actuator::solver::map::RayFold], centre: [f64; 2]| -> Vec<(f64, f64)> {
        rays.iter()
            .map(|r| {
                let p = r.fold.unwrap_or([
                    centre[0] + r.direction[0] * map.horizon,
                    centre[1] + r.direction[1] * map.horizon,
                ]);
                (p[0].to_degrees(), p[1].to_degrees())
            })
            .collect()
    };
    let base = curve(&map.base, [0.0, 0.0]);
    let inverted = map.inverted_at.map(|c| curve(&map.inverted, c)).unwrap_or_default();
    let all: Vec<&(f64, f64)> = base.iter().chain(&inverted).collect();
    let lo = all.iter().map(|p| p.0.min(p.1)).fold(0.0, f64::min) - 10.0;
    let hi = all.iter().map(|p| p.0.max(p.1)).fold(0.0, f64::max) + 10.0;
    let root = SVGBackend::new(out, (720, 720)).into_drawing_area();
    root.fill(&WHITE)?;
    let rb = &cfg.ribbon;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "snap map, (h, w, R) = ({:.1}, {:.1}, {:.0}) mm: first fold along rays (overlap: bistable)",
                rb.thickness * 1e3,
                rb.width * 1e3,
                rb.arch_radius * 1e3
            ),
            ("sans-serif", 17),
        )
        .margin(14)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(lo..hi, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("phi_left (deg)")
        .y_desc("phi_right (deg)")
        .draw()?;
    let closed = |c: &[(f64, f64)]| c.iter().chain(c.first()).copied().collect::<Vec<_>>();
    chart.draw_series(std::iter::once(Polygon::new(base.clone(), BLUE.mix(0.15))))?;
    chart
        .draw_series(LineSeries::new(closed(&base), BLUE.stroke_width(2)))?
        .label("fold of the base branch (it exists inside)")
        .legend(line_key(BLUE.stroke_width(2)));
    if !inverted.is_empty() {
        chart.draw_series(std::iter::once(Polygon::new(inverted.clone(), RED.mix(0.15))))?;
        chart
            .draw_series(LineSeries::new(closed(&inverted), RED.stroke_width(2)))?
            .label("fold of the inverted branch (it exists inside)")
            .legend(line_key(RED.stroke_width(2)));
    }
    let open: Vec<(f64, f64)> = map
        .base
        .iter()
        .zip(&base)
        .chain(map.inverted.iter().zip(&inverted))
        .filter(|(r, _)| r.fold.is_none())
        .map(|(_, p)| *p)
        .collect();
    if !open.is_empty() {
        chart
            .draw_series(open.iter().map(|p| Cross::new(*p, 4, BLACK.mix(0.5))))?
            .label("no fold within the horizon")
            .legend(|(x, y)| Cross::new((x + 10, y), 4, BLACK.mix(0.5)));
    }
    chart
        .draw_series(LineSeries::new(
            vec![(lo, lo), (hi, hi)],
            BLACK.mix(0.4).stroke_width(1),
        ))?
        .label("phi_left = phi_right, the paper's protocol")
        .legend(line_key(BLACK.mix(0.4)));
    let mut marks = vec![((0.0, 0.0), "base state")];
    if let Some(c) = map.inverted_at {
        marks.push(((c[0].to_degrees(), c[1].to_degrees()), "inverted arch"));
    }
    for (p, label) in marks {
        chart.draw_series(std::iter::once(Circle::new(p, 4, BLACK.filled())))?;
        chart.draw_series(std::iter::once(Text::new(
            label,
            (p.0 + 3.0, p.1 - 3.0),
            ("sans-serif", 13),
        )))?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    root.present()?;
    Ok(())
}
