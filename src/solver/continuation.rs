//! Following the stable equilibrium along a stage path, locating the snap, and landing on
//! the post-snap equilibrium.
//!
//! A path is `phi(t) = phi_0 + t dphi` for both stages. Each step is a tangent predictor
//! (`dq/dt = -H⁻¹ dg/dt` from the factorization of the last equilibrium) and a plain
//! Newton corrector that must stay positive definite and contract. A failed step is
//! halved; when a step of at most `locate_tol` fails, the followed equilibrium has been
//! lost between the last stable angle and that one: a fold of the branch (the lowest
//! eigenvalue goes to zero like the square root of the distance to it). The snap angle is
//! the midpoint of that interval, so it is known to `locate_tol / 2`. The post-snap state is
//! the stable minimum reached by a descent from the last stable state, nudged along its
//! softest mode in the direction in which the energy decreases, at the first angle past the
//! fold.
//!
//! A loss of the branch must be a fold: the lowest eigenvalue just before it must have
//! fallen well below its value on the way; otherwise the step failed for another reason
//! and that is reported as an error, not as a snap.

use super::{SolveError, Solver};
use crate::Real;
use crate::observe::Observables;
use crate::rod::RodState;
use thiserror::Error;

/// Settings of a continuation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuationOptions {
    /// Largest step of the path parameter (rad of stage angle).
    pub max_step: Real,
    /// Width of the interval that locates a fold (rad; default 0.01 deg).
    pub locate_tol: Real,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        Self {
            max_step: 0.5_f64.to_radians(),
            locate_tol: 0.01_f64.to_radians(),
        }
    }
}

/// A loss of stability of the followed equilibrium and where the state went.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Jump {
    /// Stage angles at the fold (midpoint of the locating interval, rad).
    pub stage_at_fold: [Real; 2],
    /// Last stable stage angles before the fold (rad).
    pub stage_before: [Real; 2],
    /// Stage angles at which the post-jump equilibrium was found (rad).
    pub stage_after: [Real; 2],
    /// Observables of the last stable state before the fold.
    pub before: Observables,
    /// Observables of the post-jump equilibrium.
    pub after: Observables,
    /// Lowest eigenvalue (1/s²) at the last stable state.
    pub lowest_eigenvalue_before: Real,
    /// Largest node displacement of the jump, relative to R.
    pub displacement: Real,
    /// The last stable state before the fold.
    #[serde(skip)]
    pub state_before: RodState,
    /// The post-jump equilibrium.
    #[serde(skip)]
    pub state_after: RodState,
}

/// Why a continuation stopped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ContinuationError {
    /// A step failed far from any fold.
    #[error(
        "continuation failed at phi = {phi_deg:.4} deg, where the lowest eigenvalue is still {ratio:.3} of its running maximum: {source}"
    )]
    StepFailed {
        /// Where (deg).
        phi_deg: Real,
        /// Lowest eigenvalue relative to its running maximum.
        ratio: Real,
        /// The last solver error.
        source: SolveError,
    },
    /// The descent after a fold did not reach a stable equilibrium.
    #[error("no stable equilibrium found after the fold at phi = {phi_deg:.4} deg: {source}")]
    NoLanding {
        /// Where (deg).
        phi_deg: Real,
        /// The solver error.
        source: SolveError,
    },
}

/// A ratio of the lowest eigenvalue to its running maximum below which a lost branch is
/// taken as a fold. Near a fold `lambda ~ sqrt(phi* - phi)`; at 0.01 deg from it this ratio
/// is typically 1e-2.
pub const FOLD_EIGENVALUE_RATIO: Real = 0.1;

/// Largest node displacement (relative to R) of a landing that still counts as the same
/// branch. Close to a fold the corrector's basin shrinks like the lowest eigenvalue, so it
/// can fail a little before the fold; the descent then lands on the same branch, within a
/// few 1e-2 R. A flip moves the nodes by about 0.2 R.
pub const MIN_JUMP: Real = 0.05;

/// Most Newton iterations of a corrector.
pub const CORRECTOR_ITERATIONS: usize = 12;

/// Follows the stable equilibrium of `state` (already solved) along a straight path of the
/// stage angles.
#[derive(Debug)]
pub struct Continuation<'a> {
    /// The solver, whose last factorization belongs to `state`.
    pub solver: &'a mut Solver,
    /// Settings.
    pub options: ContinuationOptions,
    lambda_max: Real,
    lambda: Real,
    step: Real,
    /// The previous equilibrium on the branch (free DOFs) and the path distance to it.
    previous: Option<(Vec<Real>, Real)>,
}

impl<'a> Continuation<'a> {
    /// Starts at `state`, which must be a stable equilibrium.
    pub fn new(solver: &'a mut Solver, state: &mut RodState, options: ContinuationOptions) -> Self {
        let (lambda, _) = solver.lowest_mode(state);
        Self {
            solver,
            options,
            lambda_max: lambda,
            lambda,
            step: options.max_step,
            previous: None,
        }
    }

    /// Lowest eigenvalue (1/s²) at the current state.
    pub fn lowest_eigenvalue(&self) -> Real {
        self.lambda
    }

    fn try_step(&mut self, state: &mut RodState, dir: [Real; 2], t: Real) -> Result<RodState, SolveError> {
        let previous = self.previous.as_ref().map(|(q, tp)| (q.as_slice(), *tp));
        self.solver.track(state, dir, t, previous)
    }

    /// Moves `state` along `dir` (rad per unit of `t`) by `t_total`, following the stable
    /// branch and jumping at folds. Returns the jumps on the way.
    pub fn advance(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t_total: Real,
    ) -> Result<Vec<Jump>, ContinuationError> {
        let mut jumps = Vec::new();
        let dir_norm = dir[0].abs().max(dir[1].abs());
        if dir_norm == 0.0 || t_total <= 0.0 {
            return Ok(jumps);
        }
        let max_dt = self.options.max_step / dir_norm;
        let tol_dt = self.options.locate_tol / dir_norm;
        let mut done = 0.0;
        let mut dt = self.step.min(max_dt);
        while t_total - done > 1e-9 * max_dt {
            let remaining = t_total - done;
            // Do not leave a sliver of the path for a step of its own.
            let h = if remaining <= 1.05 * dt { remaining } else { dt };
            match self.try_step(state, dir, h) {
                Ok(next) => {
                    let free = self.solver.model.free_range();
                    self.previous = Some((state.q[free].to_vec(), h));
                    *state = next;
                    done += h;
                    let (lambda, _) = self.solver.lowest_mode(state);
                    self.lambda = lambda;
                    self.lambda_max = self.lambda_max.max(lambda);
                    // Grow again after successes, up to the largest step.
                    dt = (2.0 * dt).min(max_dt);
                }
                Err(_) if h > tol_dt => {
                    dt = 0.5 * h;
                }
                Err(err) => {
                    // The corrector fails at the smallest step: a fold (the lowest eigenvalue
                    // has dropped), or, far from one, a branch that bends too sharply for the
                    // predictor (near the flip/fold boundary, where two folds meet). Either
                    // way descend from here: a landing next to the old state continues the
                    // branch; only a failed descent far from a fold stops the path.
                    let ratio = self.lambda / self.lambda_max;
                    let jump = match self.jump(state, dir, h) {
                        Ok(j) => j,
                        Err(_) if ratio > FOLD_EIGENVALUE_RATIO => {
                            return Err(ContinuationError::StepFailed {
                                phi_deg: state.stage[0].to_degrees(),
                                ratio,
                                source: err,
                            });
                        }
                        Err(e) => return Err(e),
                    };
                    done += h;
                    self.previous = None;
                    if jump.displacement > MIN_JUMP {
                        jumps.push(jump);
                        self.lambda_max = self.lambda;
                        dt = max_dt.min(t_total - done).max(tol_dt);
                    } else {
                        // A stable equilibrium next to the old one: the corrector's basin
                        // had only shrunk near the fold. Go on along the same branch.
                        self.lambda_max = self.lambda_max.max(self.lambda);
                        dt = tol_dt;
                    }
                }
            }
        }
        self.step = dt * dir_norm;
        Ok(jumps)
    }

    /// From the last stable `state`, finds the equilibrium at `state.stage + h dir` past the
    /// fold.
    fn jump(&mut self, state: &mut RodState, dir: [Real; 2], h: Real) -> Result<Jump, ContinuationError> {
        let model = self.solver.model.clone();
        let before = self.solver.observe(state);
        let before_state = state.clone();
        let stage_before = state.stage;
        let (_, mode) = self.solver.lowest_mode(state);
        let lambda_before = self.lambda;
        let stage_after = [stage_before[0] + h * dir[0], stage_before[1] + h * dir[1]];
        let mut next = state.clone();
        next.set_stage(&model, stage_after);
        // Nudge along the softest mode, downhill, by 1e-3 R at most.
        self.solver.evaluate(&mut next, crate::rod::energy::Level::Gradient);
        let free = model.free_range();
        let slope: Real = mode.iter().zip(&self.solver.eval.grad[free]).map(|(v, g)| v * g).sum();
        let size = self.solver.size_of(&mode).max(Real::MIN_POSITIVE);
        let amp = -slope.signum() * 1e-3 / size;
        self.solver.advance(&mut next, &mode, amp);
        let landing_error = |source| ContinuationError::NoLanding {
            phi_deg: stage_after[0].to_degrees(),
            source,
        };
        self.solver.descend(&mut next).map_err(landing_error)?;
        // A descent may stop on a saddle of a symmetric subspace: push off it.
        for _ in 0..8 {
            if self.solver.stability(&mut next) == 0 {
                break;
            }
            let (_, v) = self.solver.lowest_mode(&mut next);
            let size = self.solver.size_of(&v).max(Real::MIN_POSITIVE);
            self.solver.advance(&mut next, &v, 1e-2 / size);
            self.solver.descend(&mut next).map_err(landing_error)?;
        }
        let after = self.solver.observe(&mut next);
        let r = model.ribbon.arch_radius;
        let displacement = (0..model.nodes())
            .map(|k| (next.node(k) - state.node(k)).norm() / r)
            .fold(0.0, Real::max);
        let (lambda, _) = self.solver.lowest_mode(&mut next);
        self.lambda = lambda;
        *state = next;
        Ok(Jump {
            state_after: state.clone(),
            stage_at_fold: [stage_before[0] + 0.5 * h * dir[0], stage_before[1] + 0.5 * h * dir[1]],
            stage_before,
            stage_after,
            before,
            after,
            lowest_eigenvalue_before: lambda_before,
            displacement,
            state_before: before_state,
        })
    }
}
