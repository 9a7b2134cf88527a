//! `ribbon-sim sweep`: the paper's protocol, quasi-static along a stage path, as a table or
//! one JSON object.

use crate::pictures;
use anyhow::Result;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::rod::RodState;
use ribbon_actuator::solver::Solver;
use ribbon_actuator::solver::sweep::{SweepOptions, SweepResult, sweep_with_states};
use ribbon_actuator::theory;
use serde_json::json;
use std::io::{IsTerminal, Write};
use std::process::ExitCode;

pub fn run(
    cfg: &SimConfig,
    to_deg: f64,
    [step_deg, max_step_deg]: [f64; 2],
    dir: [f64; 2],
    json: bool,
    pics: &pictures::Options,
    at_deg: &[f64],
) -> Result<ExitCode> {
    if pics.any()
        && let Some(a) = at_deg.iter().find(|a| **a < 0.0 || **a > to_deg + 1e-9)
    {
        anyhow::bail!("--at-deg {a} is outside the sweep's 0 to {to_deg} deg");
    }
    let model = RodModel::new(cfg)?;
    let ribbon = model.ribbon;
    let r = ribbon.arch_radius;
    let c = model.c;
    let mut solver = Solver::new(model, cfg.solver);
    let options = SweepOptions {
        to: to_deg.to_radians(),
        step: step_deg.to_radians(),
        max_step: max_step_deg.to_radians(),
        direction: dir,
        ..SweepOptions::default()
    };
    let start = std::time::Instant::now();
    let mut next_report = 10.0;
    let progress = !json && std::io::stderr().is_terminal();
    // For the pictures: the sample nearest to each of `at_deg`, and its state.
    let mut nearest: Vec<Option<(f64, RodState)>> = vec![None; if pics.any() { at_deg.len() } else { 0 }];
    let res = sweep_with_states(&mut solver, options, |s, state| {
        let deg = s.phi.to_degrees();
        for (slot, a) in nearest.iter_mut().zip(at_deg) {
            if slot.as_ref().is_none_or(|(d, _)| (deg - a).abs() < (d - a).abs()) {
                *slot = Some((deg, state.clone()));
            }
        }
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
    if pics.any() {
        let states = nearest
            .into_iter()
            .flatten()
            .map(|(deg, state)| (format!("phi = {deg:.1} deg"), state))
            .collect();
        let frames = pictures::frames(&mut solver, states);
        let title = format!("sweep: {}", pictures::describe(cfg));
        pictures::draw(pics, &frames, &title)?;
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
        "sampling": res.work,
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
    println!(
        "wall time: {wall_ms:.1} ms ({} samples solved, {} from the branch's cubic, {} long steps followed again)",
        res.work.stepped + 1,
        res.work.interpolated,
        res.work.redone
    );
}
