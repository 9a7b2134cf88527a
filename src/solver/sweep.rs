//! A quasi-static ramp of the stages from the base state along a straight path
//! `phi = s (d_left, d_right) / max|d|`, by default the paper's protocol
//! `phi_left = phi_right = phi`, with the snaps located and the transition classified.
//!
//! ## Classification
//! - `flip`: a jump (a fold of the followed branch) takes the ribbon inside out: the
//!   midpoint's width direction `d2(0) · y` changes sign in the jump. `phi*` is the fold.
//! - `continuous`: no jump, but the ribbon passes inside out along the stable branch
//!   (`d2(0) · y` changes sign continuously). `phi*` is where the stage torque returns to
//!   zero (the paper's `T(phi*) = 0`), refined by regula falsi on the branch.
//! - `fold`: no flip by the end of the path, not an M-shape, and the twist gathered near
//!   the clamps: more than [`FOLD_END_TWIST_FRACTION`] of `∫|Omega3|` in the outer fifths
//!   (the linear response has 0.54 there, a flipped ribbon at 180 deg 0.46).
//! - `none`: none of these by the end of the path.

use super::continuation::{Continuation, ContinuationError, ContinuationOptions, Jump};
use super::{SolveError, Solver};
use crate::Real;
use crate::observe::{Observables, Shape};
use crate::rod::RodState;
use thiserror::Error;

/// End-twist fraction above which an unflipped ribbon counts as folded.
pub const FOLD_END_TWIST_FRACTION: Real = 0.7;

/// The outcome of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Transition {
    /// A snap inside out.
    Flip,
    /// Localized helices near the clamps, no flip.
    Fold,
    /// Inside out without a snap.
    Continuous,
    /// Nothing by the end of the path.
    None,
}

/// What a jump did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SnapKind {
    /// Inside out ([`is_flip`]).
    Flip,
    /// Into an M-shape ([`Shape::m_shape`]).
    MShape,
    /// Into a folded state: not inverted, `y0 < 0`, the twist in the outer fifths.
    Fold,
    /// Anything else.
    Other,
    /// The stages came back across the fold before the ribbon had left the lost branch: it
    /// stayed where it was, no snap (dynamic runs only).
    Returned,
}

impl SnapKind {
    /// The name used in JSON and in `SnapEvent.kind`.
    pub fn name(self) -> &'static str {
        match self {
            SnapKind::Flip => "flip",
            SnapKind::MShape => "m-shape",
            SnapKind::Fold => "fold",
            SnapKind::Other => "other",
            SnapKind::Returned => "returned",
        }
    }
}

/// One jump on the path, classified.
#[derive(Debug, Clone, PartialEq)]
pub struct Snap {
    /// The jump.
    pub jump: Jump,
    /// What it did.
    pub kind: SnapKind,
    /// The shape after it.
    pub shape_after: Shape,
}

/// The first self-contact on the path.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Contact {
    /// Stage angle of the first sample in contact (rad).
    pub phi: Real,
    /// The cross-sections' closest distance there, over `h` (< 1).
    pub surface_gap_over_h: Real,
    /// The centerline's closest distance there, over `w`.
    pub min_distance_over_w: Real,
}

/// One sample of the sweep, at a multiple of the step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sample {
    /// Path parameter (rad): the travel of the faster stage (the stage angles are in
    /// `obs.stage`).
    pub phi: Real,
    /// Observables.
    pub obs: Observables,
    /// Self-distance, contact, M-shape.
    pub shape: Shape,
    /// Negative eigenvalues of the free-DOF Hessian.
    pub negative_eigenvalues: usize,
    /// Lowest eigenvalue of `H v = lambda M v` (1/s²).
    pub lowest_eigenvalue: Real,
}

/// Settings of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// Final angle (rad).
    pub to: Real,
    /// Sampling step (rad); also the largest continuation step.
    pub step: Real,
    /// Fold location interval (rad; default 0.01 deg).
    pub locate_tol: Real,
    /// The stage path's direction `(d_left, d_right)`: `phi = s d / max|d|` for `s` from 0
    /// to `to` (default `(1, 1)`, the paper's protocol; `(1, 0)` turns the left stage alone).
    pub direction: [Real; 2],
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            to: std::f64::consts::PI,
            step: 0.5_f64.to_radians(),
            locate_tol: 0.01_f64.to_radians(),
            direction: [1.0, 1.0],
        }
    }
}

impl SweepOptions {
    /// The path's direction scaled to max-norm 1 (so that the path parameter is the travel
    /// of the faster stage), or `None` for a zero direction.
    pub fn unit_direction(&self) -> Option<[Real; 2]> {
        let d = self.direction;
        let n = d[0].abs().max(d[1].abs());
        (n > 0.0 && n.is_finite()).then(|| [d[0] / n, d[1] / n])
    }
}

/// Result of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepResult {
    /// Samples at `0, step, 2 step, ..., to`.
    pub samples: Vec<Sample>,
    /// Every jump, in order, classified.
    pub snaps: Vec<Snap>,
    /// The closest approach of the centerline to itself on the path (over `w`).
    pub min_distance_over_w: Real,
    /// The first self-contact, if any.
    pub contact: Option<Contact>,
    /// An M-shape on the path (a stable sample or a jump's end).
    pub m_shape: bool,
    /// Overall outcome.
    pub transition: Transition,
    /// The flip angle (rad of path parameter): the fold of a snap or the torque zero (along
    /// the path) of a continuous flip.
    pub phi_star: Option<Real>,
    /// `(dy0/dphi)/R` at `phi = 0` along the path (exact tangent of the discrete model).
    pub y0_slope: Real,
    /// `(dtau_left/dphi) R / C` at `phi = 0` along the path.
    pub torque_slope: Real,
    /// The state at the end of the path.
    pub final_state: RodState,
}

/// Why a sweep failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SweepError {
    /// The base state did not converge.
    #[error("base state: {0}")]
    Base(#[from] SolveError),
    /// Continuation failed.
    #[error(transparent)]
    Continuation(#[from] ContinuationError),
}

/// The path parameter of the stage angles `stage` on the path `phi = s dir` (`dir` of
/// max-norm 1): the faster stage's angle over its share.
pub fn path_at(stage: [Real; 2], dir: [Real; 2]) -> Real {
    let i = if dir[0].abs() >= dir[1].abs() { 0 } else { 1 };
    stage[i] / dir[i]
}

/// Whether a jump turns the width direction at the middle over (`d2(0) · y` from > 0 to
/// < 0): inside out when gravity does not move the arch out of its plane.
pub fn is_flip(jump: &Jump) -> bool {
    jump.before.flip_indicator > 0.0 && jump.after.flip_indicator < 0.0
}

/// Runs the stage path of `options` (by default the paper's protocol) from the base state.
/// `progress` is called after each sample.
pub fn sweep(
    solver: &mut Solver,
    options: SweepOptions,
    mut progress: impl FnMut(&Sample),
) -> Result<SweepResult, SweepError> {
    sweep_with_states(solver, options, |s, _| progress(s))
}

/// [`sweep`], handing `progress` each sample's state too (for a picture of it).
pub fn sweep_with_states(
    solver: &mut Solver,
    options: SweepOptions,
    mut progress: impl FnMut(&Sample, &RodState),
) -> Result<SweepResult, SweepError> {
    let model = solver.model.clone();
    let dir = options.unit_direction().unwrap_or([1.0, 1.0]);
    let mut state = model.base_state();
    solver.newton(&mut state)?;
    let (dy0, dtau) = solver.linear_response(&mut state, dir);
    let r = model.ribbon.arch_radius;
    let cont_opts = ContinuationOptions {
        max_step: options.step,
        locate_tol: options.locate_tol,
    };
    let mut cont = Continuation::new(solver, &mut state, cont_opts);
    let mut samples = Vec::new();
    let mut jumps = Vec::new();
    let mut sample_here = |cont: &mut Continuation<'_>, state: &mut RodState, phi: Real| {
        let (obs, shape) = cont.solver.observe_with_shape(state);
        let neg = cont.solver.stability(state);
        let s = Sample {
            phi,
            obs,
            shape,
            negative_eigenvalues: neg,
            lowest_eigenvalue: cont.lowest_eigenvalue(),
        };
        progress(&s, state);
        s
    };
    samples.push(sample_here(&mut cont, &mut state, 0.0));
    let n_steps = (options.to / options.step - 1e-9).ceil().max(0.0) as usize;
    // Keep the state before each sample, to refine a torque zero from it.
    let mut states = vec![state.clone()];
    let mut at = 0.0;
    for k in 1..=n_steps {
        let target = (k as Real * options.step).min(options.to);
        jumps.extend(cont.advance(&mut state, dir, target - at)?);
        at = target;
        samples.push(sample_here(&mut cont, &mut state, target));
        states.push(state.clone());
    }

    let snaps: Vec<Snap> = jumps
        .into_iter()
        .map(|jump| {
            let mut before = jump.state_before.clone();
            let shape_before = cont.solver.shape(&mut before);
            let mut after = jump.state_after.clone();
            let shape_after = cont.solver.shape(&mut after);
            let kind = classify(&jump, &shape_before, &shape_after);
            Snap {
                jump,
                kind,
                shape_after,
            }
        })
        .collect();
    let flip = snaps.iter().find(|s| s.kind == SnapKind::Flip).map(|s| &s.jump);
    // Inside out along the stable branch: the middle's easy-axis curvature changes sign
    // (into a state that is not an M-shape, which keeps the middle upright).
    let inside_out = (1..samples.len()).find(|&k| {
        samples[k - 1].shape.omega2_r[1] > 0.0 && samples[k].shape.omega2_r[1] <= 0.0 && !samples[k].shape.m_shape
    });
    let continuous = if flip.is_none() {
        inside_out.and_then(|k| torque_zero(&mut cont, &samples, &states, k, dir))
    } else {
        None
    };
    let (transition, phi_star) = if let Some(j) = flip {
        (Transition::Flip, Some(path_at(j.stage_at_fold, dir)))
    } else if let Some(phi) = continuous {
        (Transition::Continuous, Some(phi))
    } else {
        let last = samples.last().expect("at least the base sample");
        // No flip, no M-shape, the twist gathered at the clamps. (Neither `y0 < 0` nor
        // `d2(0) · y > 0` is a reliable sign here: at 180 deg the folded state can be
        // symmetric, `y0 = 0`, with its nearly straight middle turned either way.)
        if !last.shape.m_shape && last.obs.end_twist_fraction > FOLD_END_TWIST_FRACTION {
            (Transition::Fold, None)
        } else {
            (Transition::None, None)
        }
    };
    let c = model.c;
    let min_distance_over_w = samples
        .iter()
        .map(|s| s.shape.min_distance_over_w)
        .chain(snaps.iter().map(|s| s.shape_after.min_distance_over_w))
        .fold(Real::INFINITY, Real::min);
    let contact = samples
        .iter()
        .find(|s| s.shape.surface_gap_over_h < 1.0)
        .map(|s| Contact {
            phi: s.phi,
            surface_gap_over_h: s.shape.surface_gap_over_h,
            min_distance_over_w: s.shape.min_distance_over_w,
        });
    let m_shape = samples.iter().any(|s| s.shape.m_shape) || snaps.iter().any(|s| s.shape_after.m_shape);
    Ok(SweepResult {
        samples,
        snaps,
        min_distance_over_w,
        contact,
        m_shape,
        transition,
        phi_star,
        y0_slope: dy0 / r,
        torque_slope: dtau * r / c,
        final_state: state,
    })
}

/// What a jump did, from the shapes before and after it: a flip turns the middle over
/// (`Omega2(0)` changes sign: inside out, or back from a previous flip) into a state that is
/// not an M-shape; a jump into an
/// M-shape is `m-shape`; a fold ends not inverted in the middle, with the twist gathered at
/// the clamps.
pub fn classify(jump: &Jump, before: &Shape, after: &Shape) -> SnapKind {
    classify_shapes(before, after, &jump.after)
}

/// [`classify`] from the shapes and the observables after the jump (also used for dynamic
/// snaps).
pub fn classify_shapes(before: &Shape, after: &Shape, after_obs: &Observables) -> SnapKind {
    if after.m_shape && !before.m_shape {
        SnapKind::MShape
    } else if before.omega2_r[1] * after.omega2_r[1] < 0.0 {
        SnapKind::Flip
    } else if after.m_shape {
        SnapKind::MShape
    } else if before.omega2_r[1] * after.omega2_r[1] > 0.0 && after_obs.end_twist_fraction > FOLD_END_TWIST_FRACTION {
        SnapKind::Fold
    } else {
        SnapKind::Other
    }
}

/// The path parameter where the stage torque along the path (`tau · dir`, the work per
/// unit of path) returns to zero, searched from the sample before the one where the ribbon
/// was first found inside out, by regula falsi on the branch.
fn torque_zero(
    cont: &mut Continuation<'_>,
    samples: &[Sample],
    states: &[RodState],
    k: usize,
    dir: [Real; 2],
) -> Option<Real> {
    // Find the bracket: the last sample with tau > 0 at or before k, the first after with tau <= 0.
    let along = |t: [Real; 2]| t[0] * dir[0] + t[1] * dir[1];
    let tau = |s: &Sample| along(s.obs.stage_torque);
    let a = (0..=k).rev().find(|&i| tau(&samples[i]) > 0.0)?;
    let b = (a + 1..samples.len()).find(|&i| tau(&samples[i]) <= 0.0)?;
    let (mut pa, mut ta) = (samples[a].phi, tau(&samples[a]));
    let (mut pb, mut tb) = (samples[b].phi, tau(&samples[b]));
    let start = states[a].clone();
    let pa0 = pa;
    let mut best = pa - ta * (pb - pa) / (tb - ta);
    for _ in 0..40 {
        if (pb - pa).abs() < 1e-7 {
            break;
        }
        let p = pa - ta * (pb - pa) / (tb - ta);
        let mut s = start.clone();
        cont.advance(&mut s, dir, p - pa0).ok()?;
        let t = along(cont.solver.observe(&mut s).stage_torque);
        best = p;
        if t > 0.0 {
            (pa, ta) = (p, t);
        } else {
            (pb, tb) = (p, t);
        }
    }
    Some(best)
}
