//! `ribbon-sim run`: a dynamic run of the stages ramped together, its snaps and its cost.

use anyhow::Result;
use ribbon_actuator::config::SimConfig;
use serde_json::json;
use std::io::IsTerminal;
use std::process::ExitCode;

pub fn run(cfg: &SimConfig, to_deg: f64, rate_deg: f64, dir: [f64; 2], json: bool) -> Result<ExitCode> {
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
