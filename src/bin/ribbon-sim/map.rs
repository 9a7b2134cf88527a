//! `ribbon-sim map`: the snap map, the fold curves of both branches in the stage plane.

use anyhow::Result;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::rod::RodModel;
use ribbon_actuator::solver::Solver;
use serde_json::json;
use std::process::ExitCode;

pub fn run(
    cfg: &SimConfig,
    rays: usize,
    horizon_deg: f64,
    out: Option<&std::path::Path>,
    json: bool,
    threads: usize,
) -> Result<ExitCode> {
    use ribbon_actuator::solver::map::fold_map;
    let solver = Solver::new(RodModel::new(cfg)?, cfg.solver);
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
        crate::charts::snap_map(out, cfg, &map)?;
        if !json {
            println!("chart: {}", out.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
