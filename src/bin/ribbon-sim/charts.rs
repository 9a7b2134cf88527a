//! The charts of `ribbon-sim` (SVG, plotters): the speed-accuracy chart, the three phase
//! diagrams and the snap map, each a plain function of the results it draws.

use anyhow::Result;
use ribbon_actuator::config::SimConfig;

pub fn pareto(out: &std::path::Path, scored: &[ribbon_actuator::study::Scored]) -> Result<()> {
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
    let walls: Vec<f64> = scored.iter().map(|s| s.run.cpu).filter(|w| *w > 0.0).collect();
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
            .x_desc("CPU time of the run (s)")
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .x_label_formatter(&|x| format!("{x:.2}"))
            .draw()?;
        for (name, color) in names.iter().zip(colors) {
            for n in [25usize, 50, 100] {
                let mut pts: Vec<(f64, f64)> = scored
                    .iter()
                    .filter(|s| s.run.integrator == *name && s.run.segments == n)
                    .filter_map(|s| metric(s).map(|e| (s.run.cpu, e.max(floor))))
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

pub fn flip_fold(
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

pub fn phi_eps(out: &std::path::Path, points: &[ribbon_actuator::phase::Point]) -> Result<()> {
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

pub fn gravity(out: &std::path::Path, points: &[ribbon_actuator::phase::Point]) -> Result<()> {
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

pub fn snap_map(out: &std::path::Path, cfg: &SimConfig, map: &ribbon_actuator::solver::map::FoldMap) -> Result<()> {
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
