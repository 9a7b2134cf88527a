//! `ribbon-sim pareto`: every integrator over a grid of N and dt on one snap scene, scored
//! against a converged reference; the table as JSON and CSV beside the chart.

use anyhow::Result;
use std::process::ExitCode;

pub fn run(out: &std::path::Path, jobs: usize) -> Result<ExitCode> {
    use ribbon_actuator::study;
    let t_b = study::scene(50, "bdf2", 1e-4).ribbon.bending_time();
    eprintln!("reference: bdf2, N = 100, dt = t_b/160");
    let reference = study::run(100, "bdf2", t_b / 160.0);
    anyhow::ensure!(reference.failure.is_none(), "reference failed: {:?}", reference.failure);
    // The explicit integrator at N = 100 would take minutes (dt = 0.6 µs): left out.
    let grid = study::grid(&[25, 50, 100], &[5.0, 10.0, 20.0, 40.0, 80.0], &[25, 50]);
    let adaptive: Vec<(usize, &str, f64)> = [25, 50, 100]
        .into_iter()
        .flat_map(|n| {
            ["bdf2", "hybrid"]
                .into_iter()
                .flat_map(move |name| [1e-4, 1e-5, 1e-6].map(|tol| (n, name, tol)))
        })
        .collect();
    // Every run on `jobs` threads, timed by its own CPU time (`Run::cpu`): the same table
    // whatever their number, but for the wall times.
    let runs_to_do: Vec<(usize, &str, f64, bool)> = grid
        .iter()
        .map(|(n, name, dt)| (*n, name.as_str(), *dt, false))
        .chain(adaptive.iter().map(|&(n, name, tol)| (n, name, tol, true)))
        .collect();
    eprintln!("{} runs on {jobs} threads", runs_to_do.len());
    let runs = ribbon_actuator::parallel::ordered_map(
        &runs_to_do,
        jobs,
        |&(n, name, x, adaptive)| {
            let run = if adaptive {
                study::run_adaptive(n, name, x)
            } else {
                study::run(n, name, x)
            };
            let what = if adaptive { "adaptive, tolerance" } else { "dt" };
            eprintln!("  {name}, N = {n}, {what} {x:.3e}: {:.2} s of CPU", run.cpu);
            run
        },
        &|_, _| {},
    );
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
                      "wall": reference.wall, "cpu": reference.cpu, "phi_star_deg": reference.phi_star_deg, "y0_after": reference.y0_after},
        "runs": scored,
    });
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(out.with_extension("json"), serde_json::to_string_pretty(&table)?)?;
    let mut csv = String::from(
        "integrator,segments,dt,dt_over_tb,tolerance,wall_s,cpu_s,phi_star_deg,phi_star_error_deg,y0_after_error,y0_trajectory_error,failure\n",
    );
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:.6e}"));
    for s in &scored {
        csv.push_str(&format!(
            "{},{},{:.6e},{:.5},{},{:.6e},{:.6e},{},{},{},{},{}\n",
            s.run.integrator,
            s.run.segments,
            s.run.dt,
            s.run.dt_over_tb,
            opt(s.run.tolerance),
            s.run.wall,
            s.run.cpu,
            opt(s.run.phi_star_deg),
            opt(s.phi_star_error),
            opt(s.y0_after_error),
            opt(s.y0_trajectory_error),
            s.run.failure.clone().unwrap_or_default().replace(',', ";")
        ));
    }
    std::fs::write(out.with_extension("csv"), csv)?;
    crate::charts::pareto(out, &scored)?;
    eprintln!("wrote {}, .json, .csv", out.display());
    Ok(ExitCode::SUCCESS)
}
