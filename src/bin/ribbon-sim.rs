//! `ribbon-sim`: offline runs of the ribbon core.
//!
//! `ribbon-sim sweep [--config FILE] [--set KEY=VALUE]... [--to-deg DEG] [--step-deg DEG] [--json]`
//! ramps `phi_left = phi_right = phi` quasi-statically from 0 and reports the snap.

use anyhow::Result;
use clap::{Parser, Subcommand};
use ribbon_actuator::params::{ParamMap, SimConfig};
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, SweepResult, is_flip, sweep};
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
            json,
        } => {
            let checked = config_of(&config, &set).and_then(|cfg| {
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
                Ok(cfg)
            });
            let cfg = match checked {
                Ok(cfg) => cfg,
                Err(InputError(msg)) => {
                    eprintln!("ribbon-sim: invalid input: {msg}");
                    return Ok(ExitCode::from(2));
                }
            };
            run_sweep(&cfg, to_deg, step_deg, json)
        }
    }
}

fn run_sweep(cfg: &SimConfig, to_deg: f64, step_deg: f64, json: bool) -> Result<ExitCode> {
    let model = RodModel::new(cfg)?;
    let ribbon = model.ribbon;
    let r = ribbon.arch_radius;
    let c = model.c;
    let mut solver = Solver::new(model, cfg.solver);
    let options = SweepOptions {
        to: to_deg.to_radians(),
        step: step_deg.to_radians(),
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
    let th = theory::ribbon_response(&ribbon);
    if json {
        println!("{}", sweep_json(&res, cfg, r, th, wall_ms));
    } else {
        print_table(&res, cfg, r, c, th, wall_ms);
    }
    Ok(ExitCode::SUCCESS)
}

fn sweep_json(res: &SweepResult, cfg: &SimConfig, r: f64, th: theory::LinearResponse, wall_ms: f64) -> String {
    let samples: Vec<_> = res
        .samples
        .iter()
        .map(|s| {
            json!({
                "phi_deg": s.phi.to_degrees(),
                "y0_over_r": s.obs.y0 / r,
                "tau_left": s.obs.stage_torque[0],
                "tau_right": s.obs.stage_torque[1],
                "energy": s.obs.energy.elastic(),
                "negative_eigenvalues": s.negative_eigenvalues,
                "lowest_eigenvalue": s.lowest_eigenvalue,
                "end_twist_fraction": s.obs.end_twist_fraction,
            })
        })
        .collect();
    let snaps: Vec<_> = res
        .jumps
        .iter()
        .map(|j| json!({"phi_deg": j.stage_at_fold[0].to_degrees(), "kind": if is_flip(j) { "flip" } else { "other" }}))
        .collect();
    json!({
        "phi_star_deg": res.phi_star.map(f64::to_degrees),
        "transition": res.transition,
        "y0_slope": res.y0_slope,
        "torque_slope": res.torque_slope,
        "theory": {"y0_slope": th.y0_slope, "torque_slope": th.torque_slope},
        "segments": cfg.segments,
        "ribbon_stretch": cfg.ribbon_stretch.name(),
        "wall_ms": wall_ms,
        "snaps": snaps,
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
            .jumps
            .iter()
            .any(|j| (j.stage_at_fold[0] - s.phi).abs() < 0.6_f64.to_radians());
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
    for j in &res.jumps {
        println!(
            "jump at phi = {:.3} deg ({}): y0/R {:+.4} -> {:+.4}, energy released {:.4e} J",
            j.stage_at_fold[0].to_degrees(),
            if is_flip(j) { "flip" } else { "other" },
            j.before.y0 / r,
            j.after.y0 / r,
            j.before.energy.elastic() - j.after.energy.elastic()
        );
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
