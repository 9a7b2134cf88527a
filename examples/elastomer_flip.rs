//! The elastomer's flip under gravity (the paper's Fig. 4d,e): `(h, w, R) = (1, 4, 76)` mm,
//! E = 20 MPa, rho = 1100 kg/m³, nu = 0.5, the bending plane vertical (gravity -z), with the
//! rod or the plate bending stiffness.
//!
//! `cargo run --release --example elastomer_flip -- [rod|plate] [DRAG]` (default plate and
//! the config's drag, 0.1 N s/m²)
//!
//! Ramps both stages at 5 deg/s from 0 with the hybrid simulation, records
//! `y0(t)` every 0.1 ms from the onset of the flip, and prints it against `t / t_b` with the
//! times of its first extrema: the paper finds the first period of `y0(t)` complete at
//! `t ≈ t_b`.

use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::hybrid::{Mode, Simulation, SnapKind};
use ribbon_actuator::params::ParamMap;

fn main() {
    let bending = std::env::args().nth(1).unwrap_or_else(|| "plate".into());
    let mut p = ParamMap::defaults();
    p.load_file(std::path::Path::new("config/elastomer.yaml"))
        .expect("run from the repository root");
    p.set_from_str(&format!("model.bending_stiffness={bending}"), "example")
        .expect("rod or plate");
    p.set_from_str("model.gravity=[0, 0, -9.81]", "example").unwrap();
    if let Some(drag) = std::env::args().nth(2) {
        p.set_from_str(&format!("damping.drag={drag}"), "example")
            .expect("a drag >= 0");
    }
    let cfg = SimConfig::from_params(&p).unwrap();
    let r = cfg.ribbon.arch_radius;
    let mut sim = Simulation::new(&cfg).unwrap();
    let t_b = sim.t_b;
    let rate = 5f64.to_radians();
    let dt = 1e-4;
    let mut trace: Vec<(f64, f64)> = Vec::new();
    let mut onset: Option<f64> = None;
    let mut flips_seen = 0;
    while sim.time() < 60.0 {
        let phi = (rate * (sim.time() + dt)).min(170f64.to_radians());
        sim.command([phi, phi]).unwrap();
        sim.advance(dt).unwrap();
        for e in sim.events.drain(..) {
            println!(
                "snap at phi = {:.2} deg: {:?}, y0/R {:+.3} -> {:+.3}, {:.1} t_b",
                e.stage_at_onset[0].to_degrees(),
                e.kind,
                e.y0_before / r,
                e.y0_after / r,
                e.duration_over_tb
            );
            if e.kind == SnapKind::Flip {
                flips_seen += 1;
                onset = Some(e.time);
            }
        }
        if sim.mode == Mode::Dynamic {
            trace.push((sim.time(), sim.observe().y0 / r));
        } else if flips_seen > 0 {
            break;
        }
    }
    let Some(t0) = onset else {
        println!("no flip by 170 deg");
        return;
    };
    let flip: Vec<(f64, f64)> = trace
        .iter()
        .filter(|(t, _)| *t >= t0)
        .map(|(t, y)| ((t - t0) / t_b, *y))
        .collect();
    println!("t_b = {t_b:.4e} s; y0/R from the flip's onset:");
    for k in 0..=20 {
        let target = 0.25 * k as f64;
        if let Some((t, y)) = flip.iter().find(|(t, _)| *t >= target) {
            println!("  t/t_b = {t:5.2}  y0/R = {y:+.4}");
        }
    }
    // Extrema of y0(t): sign changes of its slope.
    let mut extrema = Vec::new();
    for w in flip.windows(3) {
        let (a, b, c) = (w[0].1, w[1].1, w[2].1);
        if (b - a) * (c - b) < 0.0 {
            extrema.push((w[1].0, b));
        }
        if extrema.len() >= 4 {
            break;
        }
    }
    for (t, y) in &extrema {
        println!("extremum at t/t_b = {t:.3}: y0/R = {y:+.4}");
    }
    // The swing itself, from the departure (y0 off its onset value by 5 % of the swing) to
    // the first extremum past it: the departure from a fold is slow, so the time from the
    // onset depends on where the onset is put.
    let y_start = flip[0].1;
    if let Some(&(t_far, y_far)) = extrema.iter().find(|(_, y)| (y - y_start).abs() > 0.2) {
        if let Some(&(t_dep, _)) = flip
            .iter()
            .find(|(_, y)| (y - y_start).abs() > 0.05 * (y_far - y_start).abs())
        {
            println!(
                "swing: from t/t_b = {t_dep:.2} (5 % of the way) to the extremum at {t_far:.2}: {:.2} t_b",
                t_far - t_dep
            );
        }
    }
}
