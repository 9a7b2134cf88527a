//! `ribbon-sim`: offline runs of the ribbon core, one subcommand per file.
//!
//! - `sweep` ([`sweep`]): the paper's protocol, quasi-static along a stage path;
//! - `run` ([`run`]): a dynamic run with snap events;
//! - `map` ([`map`]): the snap map in the stage plane;
//! - `phase` ([`phase`]): the paper's phase diagrams;
//! - `pareto` ([`pareto`]): speed against accuracy of the integrators;
//! - `replay` (`replay`): a node's recording re-simulated, and checked bit for bit;
//! - [`charts`]: their SVG charts. [`input`]: the checks of what a user types (exit 2).

mod charts;
mod input;
mod map;
mod pareto;
mod phase;
mod pictures;
#[cfg(feature = "middleware")]
mod replay;
mod run;
mod sweep;

use anyhow::Result;
use clap::{Parser, Subcommand};
use input::{Direction, config_of, valid};
use ribbon_actuator::config::Method;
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
        #[arg(long, default_value = "180", value_parser = input::sweep_to_deg)]
        to_deg: f64,
        /// Sampling step (deg).
        #[arg(long, default_value = "0.5", value_parser = input::step_deg)]
        step_deg: f64,
        /// Largest continuation step (deg): the samples inside a longer step come from the
        /// branch's cubic between its ends (docs/cli.md); at most --step-deg, every sample is
        /// solved.
        #[arg(long, default_value = "4", value_parser = input::step_deg)]
        max_step_deg: f64,
        /// The stage path's direction DL,DR: phi_left = DL s, phi_right = DR s for s from 0
        /// to --to-deg, scaled so that the faster stage turns by s (1,0: the left stage alone).
        #[arg(long, default_value = "1,1", value_name = "DL,DR", value_parser = input::direction)]
        direction: Direction,
        /// Print one JSON object on stdout instead of a table.
        #[arg(long)]
        json: bool,
        /// Draw the ribbon at the --at-deg angles to this SVG file.
        #[arg(long, value_name = "FILE.svg")]
        pictures: Option<PathBuf>,
        /// The stage angles of the pictures (deg): the nearest samples are drawn.
        #[arg(long, default_value = "0,60,110,119,150,180", value_parser = input::angles_deg)]
        at_deg: std::vec::Vec<f64>,
        /// The pictures' views: front (x-z), top (x-y), oblique.
        #[arg(long, default_value = "front,top", value_parser = input::views)]
        views: std::vec::Vec<ribbon_actuator::picture::View>,
        /// panels (a grid: a row per view, a column per angle) or overlay (stroboscopic).
        #[arg(long, default_value = "panels", value_parser = input::layout)]
        layout: ribbon_actuator::picture::Layout,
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
        #[arg(long, default_value = "72", value_parser = input::rays)]
        rays: usize,
        /// Longest stage travel along a ray (deg; one stage alone snaps at about 210 deg).
        #[arg(long, default_value = "360", value_parser = input::horizon_deg)]
        horizon_deg: f64,
        /// The chart (SVG).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the map as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Threads (default: the cores there are); the results are the same whatever their
        /// number.
        #[arg(long, value_parser = input::jobs, default_value_t = ribbon_actuator::parallel::default_jobs())]
        jobs: usize,
    },
    /// Speed against accuracy: every integrator over a grid of N and dt on a fixed snap
    /// scene, errors against a converged reference, drawn against each run's CPU time.
    Pareto {
        /// The chart (SVG); the table is written beside it as .json and .csv.
        #[arg(long, default_value = "docs/pareto.svg")]
        out: PathBuf,
        /// Threads (default: the cores there are); the errors are the same whatever their
        /// number, each run timed by its own CPU time.
        #[arg(long, value_parser = input::jobs, default_value_t = ribbon_actuator::parallel::default_jobs())]
        jobs: usize,
    },
    /// The paper's phase diagrams: Fig. 2a (flip-fold), Fig. 3 (phi-eps), Fig. 4a (gravity),
    /// each many sweeps run in parallel over the cores.
    Phase {
        /// Which diagram.
        #[arg(long, value_enum)]
        kind: phase::PhaseArg,
        /// The chart (SVG).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the points as one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Threads (default: the cores there are); the results are the same whatever their
        /// number.
        #[arg(long, value_parser = input::jobs, default_value_t = ribbon_actuator::parallel::default_jobs())]
        jobs: usize,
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
        #[arg(long, value_parser = input::run_to_deg)]
        to_deg: f64,
        /// Ramp rate of the stage setpoints (deg/s); the stages' own limits apply.
        #[arg(long, value_parser = input::rate)]
        rate: f64,
        /// The stage path's direction DL,DR (as for sweep): the setpoints ramp along it.
        #[arg(long, default_value = "1,1", value_name = "DL,DR", value_parser = input::direction)]
        direction: Direction,
        /// implicit-euler | bdf2 | newmark | symplectic | hybrid (default: dynamics.integrator).
        #[arg(long, value_parser = input::method)]
        integrator: Option<Method>,
        /// Time step (s); default dynamics.dt, or 0.9 l/v_s for symplectic.
        #[arg(long, value_parser = input::dt)]
        dt: Option<f64>,
        /// Print one JSON object on stdout instead of a table.
        #[arg(long)]
        json: bool,
        /// Draw the ribbon at chosen times to this SVG file (--frames through the first
        /// snap, or --every S).
        #[arg(long, value_name = "FILE.svg")]
        pictures: Option<PathBuf>,
        /// Frames of the pictures, evenly through the snap of --snap (from its onset to the
        /// end of its transit and as long again), or through the whole run without it.
        #[arg(long, default_value = "8", value_parser = input::frames)]
        frames: usize,
        /// A frame every S seconds of simulated time instead (at most 400).
        #[arg(long, value_name = "S", value_parser = input::every)]
        every: Option<f64>,
        /// An animation of the snap of --snap (SMIL-animated SVG; the whole run without it).
        #[arg(long, value_name = "FILE.svg")]
        animation: Option<PathBuf>,
        /// Frames of the animation.
        #[arg(long, default_value = "32", value_parser = input::frames)]
        animation_frames: usize,
        /// Which snap --frames and --animation show (1, the first).
        #[arg(long, default_value = "1", value_parser = input::frames)]
        snap: usize,
        /// The views: front (x-z), top (x-y), oblique.
        #[arg(long, default_value = "front,top", value_parser = input::views)]
        views: std::vec::Vec<ribbon_actuator::picture::View>,
        /// panels (a grid: a row per view, a column per frame) or overlay (stroboscopic).
        #[arg(long, default_value = "panels", value_parser = input::layout)]
        layout: ribbon_actuator::picture::Layout,
    },
    /// Re-simulates a node's recording (`record.path`, MCAP) from its recorded inputs; with
    /// --check, compares every recorded output bit for bit: exit 0 when identical, 1 naming
    /// the first difference.
    #[cfg(feature = "middleware")]
    Replay {
        /// The recording.
        file: PathBuf,
        /// Compare the recorded outputs with the replay's.
        #[arg(long)]
        check: bool,
        /// Print one JSON object on stdout instead of a table.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("ribbon-sim: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// Runs the subcommand; a configuration that cannot be read or built exits 2.
fn dispatch(cli: Cli) -> Result<ExitCode> {
    let invalid = || Ok(ExitCode::from(2));
    match cli.command {
        Command::Sweep {
            config,
            set,
            to_deg,
            step_deg,
            max_step_deg,
            direction,
            json,
            pictures,
            at_deg,
            views,
            layout,
        } => match valid(config_of(&config, &set)) {
            Some(cfg) => {
                let pics = pictures::Options {
                    pictures,
                    animation: None,
                    views,
                    layout,
                };
                sweep::run(
                    &cfg,
                    to_deg,
                    [step_deg, max_step_deg],
                    direction.0,
                    json,
                    &pics,
                    &at_deg,
                )
            }
            None => invalid(),
        },
        Command::Map {
            config,
            set,
            rays,
            horizon_deg,
            out,
            json,
            jobs,
        } => match valid(config_of(&config, &set)) {
            Some(cfg) => map::run(&cfg, rays, horizon_deg, out.as_deref(), json, jobs),
            None => invalid(),
        },
        Command::Pareto { out, jobs } => pareto::run(&out, jobs),
        Command::Phase { kind, out, json, jobs } => phase::run(kind, out.as_deref(), json, jobs),
        Command::Run {
            config,
            set,
            to_deg,
            rate,
            direction,
            integrator,
            dt,
            json,
            pictures,
            frames,
            every,
            animation,
            animation_frames,
            snap,
            views,
            layout,
        } => {
            let pics = pictures::Options {
                pictures,
                animation,
                views,
                layout,
            };
            let selection = run::Selection {
                every,
                frames,
                animation_frames,
                snap,
            };
            let checked = config_of(&config, &set).and_then(|mut cfg| {
                if let Some(m) = integrator {
                    cfg.integrator = m;
                }
                match dt {
                    Some(dt) => cfg.dt = dt,
                    None if cfg.integrator.is_explicit() => {
                        let model =
                            ribbon_actuator::rod::RodModel::new(&cfg).map_err(|e| input::InputError(e.to_string()))?;
                        cfg.dt = ribbon_actuator::dynamics::EXPLICIT_SHARE
                            * ribbon_actuator::dynamics::explicit_limit(&model);
                    }
                    None => {}
                }
                Ok(cfg)
            });
            match valid(checked) {
                Some(cfg) => run::run(&cfg, to_deg, rate, direction.0, json, &pics, selection),
                None => invalid(),
            }
        }
        #[cfg(feature = "middleware")]
        Command::Replay { file, check, json } => replay::run(&file, check, json),
    }
}
