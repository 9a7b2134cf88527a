//! The paper's phase diagrams as many sweeps, run in parallel over the machine's cores.
//!
//! - [`PhaseKind::FlipFold`] (Fig. 2a): flip or fold over `w/R` and `h/R` at `R = 100 mm`
//!   (steel, default model), against the paper's line `w*/R = 2.3 sqrt(h/R)`; and the
//!   critical width at `R = 115 mm`, `h = 0.2 mm` bracketed to 0.1 mm for each in-plane
//!   stretching form ([`critical_width`]).
//! - [`PhaseKind::PhiEps`] (Fig. 3): `phi*` against `eps = w/h - 1` at `h = 0.2 mm`,
//!   `R = 108 mm`, from the nearly square section to the thin ribbon.
//! - [`PhaseKind::Gravity`] (Fig. 4a): `phi*` against `R/l_g` for the paper's gravity study
//!   (h = 1 mm, L = 240 mm, nu = 0.5; w = 4 mm, E = 20 MPa, rho = 1100 kg/m³, the bending
//!   plane vertical: gravity along -z), `R/l_g` set through `g`
//!   ([`crate::ribbon::Ribbon::gravito_bending_length`]).

use crate::Real;
use crate::config::SimConfig;
use crate::ribbon::Ribbon;
use crate::rod::RodModel;
use crate::solver::Solver;
use crate::solver::sweep::{SnapKind, SweepOptions, SweepResult, Transition, sweep};

/// Which diagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PhaseKind {
    /// Fig. 2a.
    FlipFold,
    /// Fig. 3.
    PhiEps,
    /// Fig. 4a.
    Gravity,
}

/// One sweep of a diagram: where it is and what it gave.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Point {
    /// Thickness, width, arch radius (m).
    pub h: Real,
    /// Width (m).
    pub w: Real,
    /// Arch radius (m).
    pub r: Real,
    /// `|g|` (m/s²).
    pub g: Real,
    /// `R / l_g` (0 without gravity).
    pub r_over_lg: Real,
    /// Overall outcome.
    pub transition: Transition,
    /// Angle of the flip (deg), if any.
    pub phi_star_deg: Option<Real>,
    /// Every jump: angle (deg) and kind.
    pub snaps: Vec<(Real, SnapKind)>,
    /// An M-shape on the path.
    pub m_shape: bool,
    /// Closest approach of the centerline to itself (over `w`).
    pub min_distance_over_w: Real,
    /// Twist fraction in the outer fifths at the end.
    pub end_twist_fraction: Real,
    /// The error, if the sweep failed.
    pub error: Option<String>,
}

/// `base` with the experiments' steel (`base`'s material) at geometry `(h, w, R)`.
pub fn steel(h: Real, w: Real, r: Real, base: &SimConfig) -> SimConfig {
    base.clone().with_ribbon(Ribbon {
        thickness: h,
        width: w,
        arch_radius: r,
        ..base.ribbon
    })
}

/// `base` with the gravity study's ribbon at `R/l_g = x` (gravity along -z).
pub fn gravity_config(x: Real, base: &SimConfig) -> SimConfig {
    let r = 0.240 / std::f64::consts::PI;
    let (h, e, rho) = (1e-3, 20e6, 1100.0);
    // l_g = (E h² / (12 rho g))^(1/3) = R / x.
    let g = e * h * h / (12.0 * rho * (r / x).powi(3));
    let ribbon = Ribbon {
        thickness: h,
        width: 4e-3,
        arch_radius: r,
        young_modulus: e,
        poisson_ratio: 0.5,
        density: rho,
    };
    base.clone()
        .with_ribbon(ribbon)
        .with_gravity(nalgebra::Vector3::new(0.0, 0.0, -g))
}

/// Runs the paper's protocol on `cfg` (0 to 180 deg, 0.5 deg samples).
pub fn run_sweep(cfg: &SimConfig) -> Result<SweepResult, String> {
    let model = RodModel::new(cfg).map_err(|e| e.to_string())?;
    let mut solver = Solver::new(model, cfg.solver);
    sweep(&mut solver, SweepOptions::default(), |_| {}).map_err(|e| e.to_string())
}

fn point(cfg: &SimConfig, res: Result<SweepResult, String>) -> Point {
    let r = cfg.ribbon;
    let g = cfg.gravity.norm();
    let base = Point {
        h: r.thickness,
        w: r.width,
        r: r.arch_radius,
        g,
        r_over_lg: if g > 0.0 {
            crate::ribbon::gravity_ratio(&r, g)
        } else {
            0.0
        },
        transition: Transition::None,
        phi_star_deg: None,
        snaps: vec![],
        m_shape: false,
        min_distance_over_w: Real::NAN,
        end_twist_fraction: Real::NAN,
        error: None,
    };
    match res {
        Ok(s) => Point {
            transition: s.transition,
            phi_star_deg: s.phi_star.map(Real::to_degrees),
            snaps: s
                .snaps
                .iter()
                .map(|x| (x.jump.stage_at_fold[0].to_degrees(), x.kind))
                .collect(),
            m_shape: s.m_shape,
            min_distance_over_w: s.min_distance_over_w,
            end_twist_fraction: s.samples.last().map_or(Real::NAN, |x| x.obs.end_twist_fraction),
            ..base
        },
        Err(e) => Point { error: Some(e), ..base },
    }
}

/// Sweeps every configuration on `jobs` threads ([`crate::parallel`]); `progress(done,
/// total)` after each. Results in the order of `configs`, the same whatever `jobs`.
pub fn run_all(configs: &[SimConfig], jobs: usize, progress: &(dyn Fn(usize, usize) + Sync)) -> Vec<Point> {
    crate::parallel::ordered_map(configs, jobs, |cfg| point(cfg, run_sweep(cfg)), progress)
}

/// The configurations of a diagram, each `base` with the diagram's ribbon.
pub fn configs(kind: PhaseKind, base: &SimConfig) -> Vec<SimConfig> {
    match kind {
        PhaseKind::FlipFold => {
            let r = 0.1;
            let mut v = Vec::new();
            for k in 0..7 {
                let h = (1.0 + 0.5 * k as Real) * 1e-4;
                for j in 0..15 {
                    let w = (4.0 + j as Real) * 1e-3;
                    v.push(steel(h, w, r, base));
                }
            }
            v
        }
        PhaseKind::PhiEps => {
            // eps from 0.02 to 80, log-spaced.
            let h = 2e-4;
            (0..25)
                .map(|k| {
                    let eps = 0.02 * (4000.0 as Real).powf(k as Real / 24.0);
                    steel(h, h * (1.0 + eps), 0.108, base)
                })
                .collect()
        }
        PhaseKind::Gravity => (0..=44)
            .map(|k| gravity_config(0.5 + 0.025 * k as Real, base))
            .collect(),
    }
}

/// The flip/fold boundary in width at `(h, R)` of [`steel`] on `base`: the widest width found
/// to flip and the narrowest found to fold, bisected from `[lo, hi]` to `tol` (m). `None` if
/// the ends do not bracket a boundary.
pub fn critical_width(h: Real, r: Real, lo: Real, hi: Real, tol: Real, base: &SimConfig) -> Option<(Real, Real)> {
    let flips = |w: Real| -> Option<bool> {
        let cfg = steel(h, w, r, base);
        match run_sweep(&cfg).ok()?.transition {
            Transition::Flip | Transition::Continuous => Some(true),
            Transition::Fold => Some(false),
            Transition::None => None,
        }
    };
    let (mut a, mut b) = (lo, hi);
    if !flips(a)? || flips(b)? {
        return None;
    }
    while b - a > tol {
        let m = 0.5 * (a + b);
        if flips(m)? {
            a = m;
        } else {
            b = m;
        }
    }
    Some((a, b))
}
