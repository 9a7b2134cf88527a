//! `ribbon-sim phase`: the paper's phase diagrams, many sweeps over the cores.

use anyhow::Result;
use ribbon_actuator::config::SimConfig;
use serde_json::json;
use std::io::{IsTerminal, Write};
use std::process::ExitCode;

/// The diagrams of `ribbon-sim phase`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum PhaseArg {
    /// Fig. 2a: flip or fold over w/R and h/R, and the critical width at R = 115 mm.
    FlipFold,
    /// Fig. 3: phi* against eps = w/h - 1.
    PhiEps,
    /// Fig. 4a: phi* against R/l_g.
    Gravity,
}

pub fn run(kind: PhaseArg, out: Option<&std::path::Path>, json: bool, threads: usize) -> Result<ExitCode> {
    use ribbon_actuator::phase::{self, PhaseKind};
    let kind = match kind {
        PhaseArg::FlipFold => PhaseKind::FlipFold,
        PhaseArg::PhiEps => PhaseKind::PhiEps,
        PhaseArg::Gravity => PhaseKind::Gravity,
    };
    let base = SimConfig::default();
    let configs = phase::configs(kind, &base);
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
                    let base = base
                        .clone()
                        .with_ribbon_stretch(ribbon_actuator::config::RibbonStretchForm::from_name(f));
                    scope.spawn(move || (*f, phase::critical_width(2e-4, 0.115, 0.006, 0.020, 1e-4, &base)))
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
            PhaseKind::FlipFold => crate::charts::flip_fold(out, &points, &widths)?,
            PhaseKind::PhiEps => crate::charts::phi_eps(out, &points)?,
            PhaseKind::Gravity => crate::charts::gravity(out, &points)?,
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
