//! `ribbon-sim run`: a dynamic run of the stages ramped together, its snaps and its cost.

use crate::pictures;
use anyhow::Result;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::Simulation;
use ribbon_actuator::rod::RodState;
use serde_json::json;
use std::io::IsTerminal;
use std::process::ExitCode;

/// Which states `--pictures` and `--animation` draw.
#[derive(Debug, Clone, Copy)]
pub struct Selection {
    /// `--every S`: a frame every S seconds of simulated time, from 0.
    pub every: Option<f64>,
    /// `--frames K`: K frames through the first snap (or the whole run without one).
    pub frames: usize,
    /// `--animation-frames K`: the animation's frames through the snap (or the run).
    pub animation_frames: usize,
    /// `--snap K`: the snap that `--frames` and `--animation` show (1, the first).
    pub snap: usize,
}

pub fn run(
    cfg: &SimConfig,
    to_deg: f64,
    rate_deg: f64,
    dir: [f64; 2],
    json: bool,
    pics: &pictures::Options,
    selection: Selection,
) -> Result<ExitCode> {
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
    // For the pictures: the time, the left stage (deg), the kinetic energy and the state, at
    // the start and at the end of every control period.
    let mut kept: Vec<Kept> = Vec::new();
    if pics.any() {
        kept.push((0.0, 0.0, 0.0, sim.state.rod.clone()));
    }
    loop {
        let t = sim.time() + period;
        let phi = to.signum() * (rate * t).min(to.abs());
        sim.command([phi * dir[0], phi * dir[1]])?;
        sim.advance(period)?;
        let o = sim.observe();
        if pics.any() {
            kept.push((
                sim.time(),
                o.stage[0].to_degrees(),
                sim.kinetic_energy(),
                sim.state.rod.clone(),
            ));
        }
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
    if pics.any() {
        draw(&mut sim, cfg, kept, pics, selection)?;
    }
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

/// What the pictures keep of a control period: time, left stage (deg), kinetic energy, state.
type Kept = (f64, f64, f64, RodState);

/// The interval that `--frames` and `--animation` show: snap `k` (1, the first), from its
/// onset to twice the time its kinetic energy took to peak (the motion through the snap;
/// its ringing can last many `t_b` more), within its duration; the whole run without that
/// snap (said on stderr).
fn snap_interval(sim: &Simulation, kept: &[Kept], k: usize) -> (f64, f64) {
    let end = kept.last().map_or(0.0, |k| k.0);
    match sim.events.get(k.saturating_sub(1)) {
        Some(e) => {
            let peak = kept
                .iter()
                .filter(|k| k.0 >= e.time && k.0 <= e.time + e.duration)
                .max_by(|a, b| a.2.total_cmp(&b.2))
                .map_or(e.time + e.duration, |k| k.0);
            let shown = (2.0 * (peak - e.time)).min(e.duration).max(0.0);
            (e.time, e.time + shown)
        }
        None => {
            eprintln!(
                "ribbon-sim: the run has {} snaps, not a snap {k}: the pictures span the whole run",
                sim.events.len()
            );
            (0.0, end)
        }
    }
}

/// Draws `--pictures` and `--animation` from the states kept of each control period.
fn draw(
    sim: &mut Simulation,
    cfg: &SimConfig,
    kept: Vec<Kept>,
    pics: &pictures::Options,
    selection: Selection,
) -> Result<()> {
    use ribbon_actuator::picture;
    let times: Vec<f64> = kept.iter().map(|k| k.0).collect();
    let end = times.last().copied().unwrap_or(0.0);
    let (from, to) = snap_interval(sim, &kept, selection.snap);
    let label = |k: &Kept| format!("t = {:.2} ms, phi = {:.1} deg", k.0 * 1e3, k.1);
    let pick = |indices: Vec<usize>| -> Vec<(String, RodState)> {
        indices
            .into_iter()
            .map(|i| (label(&kept[i]), kept[i].3.clone()))
            .collect()
    };
    let about = pictures::describe(cfg);
    if pics.pictures.is_some() {
        let indices = match selection.every {
            Some(dt) => {
                let count = (end / dt).floor() as usize + 1;
                let mut v: Vec<usize> = (0..count.min(400))
                    .map(|i| picture::nearest(&times, i as f64 * dt))
                    .collect();
                v.dedup();
                v
            }
            None => picture::evenly(&times, from, to, selection.frames),
        };
        let frames = pictures::frames(&mut sim.solver, pick(indices));
        let title = format!("run: {about}");
        pictures::draw(pics, &frames, &title)?;
    }
    if let Some(path) = &pics.animation {
        let indices = picture::evenly(&times, from, to, selection.animation_frames);
        let frames = pictures::frames(&mut sim.solver, pick(indices));
        let title = format!("run: {about}; {:.2} ms of simulated time in 4 s", (to - from) * 1e3);
        let svg = picture::animation(&frames, &pics.views, 4.0, &title);
        pictures::write(path, &svg, "animation")?;
    }
    Ok(())
}
