//! `--pictures` and `--animation` of `sweep` and `run`: which states to draw, and where; the
//! drawing itself is `ribbon_actuator::picture` (plain functions of the states' strips, in
//! the library so that the tests and the benchmarks reach them).

use anyhow::{Context, Result};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::picture::{self, Frame, Layout, View};
use ribbon_actuator::rod::RodState;
use ribbon_actuator::solver::Solver;

/// What to draw and where.
#[derive(Debug, Clone)]
pub struct Options {
    /// The picture (SVG).
    pub pictures: Option<std::path::PathBuf>,
    /// The animation (SMIL-animated SVG); `run` only.
    pub animation: Option<std::path::PathBuf>,
    pub views: Vec<View>,
    pub layout: Layout,
}

impl Options {
    /// Whether anything is drawn (and the states must be kept).
    pub fn any(&self) -> bool {
        self.pictures.is_some() || self.animation.is_some()
    }
}

/// The ribbon's description for a picture's title.
pub fn describe(cfg: &SimConfig) -> String {
    let r = &cfg.ribbon;
    format!(
        "w = {:.1} mm, h = {:.2} mm, R = {:.0} mm (w/sqrt(Rh) = {:.2}), N = {}",
        r.width * 1e3,
        r.thickness * 1e3,
        r.arch_radius * 1e3,
        r.width / (r.arch_radius * r.thickness).sqrt(),
        cfg.segments
    )
}

/// The frames of `states` (labelled), their strips from `solver`.
pub fn frames(solver: &mut Solver, states: Vec<(String, RodState)>) -> Vec<Frame> {
    states
        .into_iter()
        .map(|(label, mut state)| Frame {
            label,
            strip: solver.strip(&mut state),
        })
        .collect()
}

/// Writes `svg` to `path`, saying so on stderr.
pub fn write(path: &std::path::Path, svg: &str, what: &str) -> Result<()> {
    std::fs::write(path, svg).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("ribbon-sim: {what} written to {}", path.display());
    Ok(())
}

/// The picture of `frames` to `options.pictures`, if asked.
pub fn draw(options: &Options, frames: &[Frame], title: &str) -> Result<()> {
    if let Some(path) = &options.pictures {
        let svg = picture::picture(frames, &options.views, options.layout, title);
        write(path, &svg, "pictures")?;
    }
    Ok(())
}
