//! Following the stable equilibrium along a stage path, locating the snap, and landing on
//! the post-snap equilibrium.
//!
//! A path is `phi(t) = phi_0 + t dphi` in the plane of the two stage angles. Each step is a
//! tangent predictor (`dq/dt = -H⁻¹ dg/dt` from the factorization of the last equilibrium,
//! with quadratic and cubic terms through the previous two points, or a quadratic one through
//! the previous point when it is the only one) and a shifted Newton corrector bounded in
//! distance and iterations. A failed step is halved; when a step of at most `locate_tol`
//! fails, the followed equilibrium has been lost between the last stable angle and that
//! one: a fold of the branch. The snap angle is the midpoint of that interval, so it is
//! known to `locate_tol / 2`. The post-snap state is the stable minimum reached by a
//! descent from the last stable state, nudged along its softest mode in the direction in
//! which the energy decreases, at the first angle past the fold.
//!
//! A natural-parameter continuation can also step over a fold without failing, onto
//! another stable branch; [`Continuation`] says how that is prevented (the fold's normal
//! form for the step, and a reversibility test of branch identity). Whether a landing is a
//! jump is decided by the same test, not by its size: near the cusp a jump can be
//! arbitrarily small.
//!
//! A lost branch whose descent fails must be a fold to count as one: the lowest
//! eigenvalue just before it must have fallen well below its value on the way; otherwise
//! the step failed for another reason and that is reported as an error.
//!
//! ## References
//! - H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue problems",
//!   1977 (continuation, folds as saddle-nodes).
//! - W. J. F. Govaerts, "Numerical Methods for Bifurcations of Dynamical Equilibria", 2000
//!   (test functions and step control near folds).

use super::{SolveError, Solver, TrackReport};
use crate::Real;
use crate::observe::Observables;
use crate::rod::RodState;
use thiserror::Error;

/// How far a landing descent starts from the lost equilibrium: a nudge along its softest
/// mode, downhill, of this size (relative to R and in rad).
pub const LANDING_NUDGE: Real = 1e-3;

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
    /// How the post-jump equilibrium was found, and its Newton iterations ([`land_among`]).
    pub landing: LandingWork,
    /// The last stable state before the fold.
    #[serde(skip)]
    pub state_before: RodState,
    /// The post-jump equilibrium.
    #[serde(skip)]
    pub state_after: RodState,
}

/// A fold reached, before the landing past it is known: the last stable state, and where a
/// descent past the fold starts. [`land`] finds the landing: a function of the fold and of
/// the solver's state alone, so that it may run on another thread and give the same answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Fold {
    /// Stage angles at the fold (midpoint of the locating interval, rad).
    pub stage_at_fold: [Real; 2],
    /// Stage angles at which the landing is looked for (the end of the failed step, rad).
    pub stage_after: [Real; 2],
    /// Observables of the last stable state before the fold.
    pub before: Observables,
    /// Lowest eigenvalue (1/s²) at the last stable state.
    pub lowest_eigenvalue_before: Real,
    /// The running maximum of the lowest eigenvalue along the branch up to the fold (1/s²).
    pub lowest_eigenvalue_max: Real,
    /// The unit direction (max-norm 1) of the path.
    pub dir: [Real; 2],
    /// The failed step's length (rad, along `dir`).
    pub step: Real,
    /// The last stable state before the fold.
    pub state_before: RodState,
    /// Its softest mode (free DOFs), along which the descent starts downhill.
    mode: Vec<Real>,
}

impl Fold {
    /// Whether the lowest eigenvalue had fallen as at a fold (to at most
    /// [`FOLD_EIGENVALUE_RATIO`] of its running maximum): a saddle-node, past which the
    /// branch does not go on. A corrector that failed with the eigenvalue still high may only
    /// have met a sharp bend of the branch, which its landing decides.
    pub fn is_saddle_node(&self) -> bool {
        self.lowest_eigenvalue_before <= FOLD_EIGENVALUE_RATIO * self.lowest_eigenvalue_max
    }
}

/// How a landing past a fold was found ([`land_among`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LandingPath {
    /// The landing of the same fold met before, polished.
    Known,
    /// The inside-out image of the landing of the fold's image met before, polished.
    Image,
    /// The descent from the fold.
    Descent,
}

/// The work of a landing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct LandingWork {
    /// Which way it was found.
    pub path: LandingPath,
    /// Newton iterations (the polish's, or the descent's).
    pub iterations: usize,
}

/// A landing met before: the last stable state before its fold, and where it landed.
#[derive(Debug, Clone, PartialEq)]
pub struct KnownLanding {
    /// The last stable state before the fold.
    pub before: RodState,
    /// The equilibrium the descent from it landed on.
    pub after: RodState,
}

/// Landings a tracker remembers ([`land_among`]), the latest last: a cycle's two snaps and
/// their images, with room for a third path.
pub const KNOWN_LANDINGS: usize = 4;

/// Where a descent past a [`Fold`] landed.
#[derive(Debug, Clone, PartialEq)]
pub struct Landing {
    /// The jump: the fold and the stable equilibrium reached past it.
    pub jump: Jump,
    /// Lowest eigenvalue (1/s²) of the landing.
    pub lowest_eigenvalue: Real,
    /// Whether the landing lies on the fold's own branch (no jump: the corrector's basin
    /// had only shrunk), within [`SAME_BRANCH_DISTANCE`].
    pub same_branch: bool,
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

/// Most Newton iterations of a corrector.
pub const CORRECTOR_ITERATIONS: usize = 12;

/// Largest distance (relative to R, rad) between an equilibrium and the one reached by
/// tracking a neighbour on the same branch back to its stage angles. Both solve the same
/// equations to the Newton tolerance (1e-9 in the step), but within 0.01 deg of a fold the
/// branch is so soft that they differ by up to 1.4e-6 (measured on the default ribbon's
/// folds); two branches at one stage angle differ by far more, even near the cusp where the
/// jump of `y0` vanishes: 0.33 at w/h = 1.6, about 2 beyond (`tests/cusp.rs`).
pub const SAME_BRANCH_DISTANCE: Real = 1e-4;

/// What a continuation remembers of its branch between calls: the lowest eigenvalue and its
/// history (for the fold's normal form), the step, and the previous two points (for the
/// predictor).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Branch {
    lambda_max: Real,
    lambda: Real,
    step: Real,
    /// The unit direction (max-norm 1) of the last step.
    dir: [Real; 2],
    /// The previous equilibrium on the branch (free DOFs), its lowest eigenvalue, and the
    /// stage travel from it (rad, along `dir`).
    previous: Option<(Vec<Real>, Real, Real)>,
    /// The equilibrium before `previous` (free DOFs) and the stage travel from it to
    /// `previous`.
    older: Option<(Vec<Real>, Real)>,
    /// How fast the state moved in the last step, per unit of stage travel.
    speed: Real,
}

impl Branch {
    /// The stage travel (rad, along the last direction) to the fold predicted by the fold's
    /// normal form from the last two points: `lambda²` falls linearly to zero at a fold of
    /// the branch. `None` when the eigenvalue is not falling.
    pub fn predicted_fold_distance(&self) -> Option<Real> {
        let (_, lp, travel) = self.previous.as_ref()?;
        let (l0, l1) = (lp * lp, self.lambda * self.lambda);
        (self.lambda < *lp && *lp > 0.0 && self.lambda > 0.0).then(|| l1 * travel / (l0 - l1))
    }
}

/// Follows the stable equilibrium of `state` (already solved) along a straight path of the
/// stage angles.
///
/// ## Never across a fold unseen
/// A natural-parameter continuation can step over a fold and converge on another stable
/// branch (near the cusp the branches lie close together, within the corrector's reach).
/// Three guards keep it on its branch:
/// - Step control by the fold's normal form: along a path that crosses a fold
///   transversally `lambda² ~ (t* - t)`, so the last two points predict the fold, and no
///   step goes beyond half the predicted distance (but at least the locating resolution).
///   The steps shrink geometrically toward the fold until the corrector fails at the
///   resolution, which locates it.
/// - A step whose lowest eigenvalue rises after falling (the signature of a landing on a
///   branch past the fold, or of a smooth minimum of `lambda`) and whose state moved unlike
///   the branch before it (corrected by more than a tenth of its move, or twice as fast) is
///   halved until it is a locating step: past a fold whose jump is small and whose bistable
///   stretch is shorter than the step, the reversibility test below is fooled.
/// - A reversibility test: such a locating step, a step whose corrector moved it far or
///   whose state sped up (the other signs of a landing past a fold), and every landing after
///   a failed corrector, is tracked back to where it came from. On one branch that returns
///   to the start within [`SAME_BRANCH_DISTANCE`]; from another branch it cannot. A step
///   that fails the test is a failed step, halved like one.
#[derive(Debug)]
pub struct Continuation<'a> {
    /// The solver, whose last factorization belongs to `state`.
    pub solver: &'a mut Solver,
    /// Settings.
    pub options: ContinuationOptions,
    branch: Branch,
    /// Landings met before, which the landings past later folds try first ([`land_among`]).
    known: Vec<KnownLanding>,
}

impl<'a> Continuation<'a> {
    /// Starts at `state`, which must be a stable equilibrium.
    pub fn new(solver: &'a mut Solver, state: &mut RodState, options: ContinuationOptions) -> Self {
        let lambda = solver.lowest_eigenvalue(state);
        let branch = Branch {
            lambda_max: lambda,
            lambda,
            step: options.max_step,
            ..Branch::default()
        };
        Self {
            solver,
            options,
            branch,
            known: Vec::new(),
        }
    }

    /// Continues a branch left by [`Continuation::into_branch`]; `solver` must be the one
    /// used then (its factorization belongs to the branch's last point).
    pub fn resume(solver: &'a mut Solver, branch: Branch, options: ContinuationOptions) -> Self {
        Self {
            solver,
            options,
            branch,
            known: Vec::new(),
        }
    }

    /// What the continuation knows of its branch, to resume it later.
    pub fn into_branch(self) -> Branch {
        self.branch
    }

    /// What the continuation knows of its branch now.
    pub fn branch(&self) -> &Branch {
        &self.branch
    }

    /// Goes back to a branch's memory taken by [`Continuation::branch`] (with the state it
    /// had then; the solver's factorization must be made of that state again).
    pub fn set_branch(&mut self, branch: &Branch) {
        self.branch.clone_from(branch);
    }

    /// Lowest eigenvalue (1/s²) at the current state.
    pub fn lowest_eigenvalue(&self) -> Real {
        self.branch.lambda
    }

    fn try_step(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t: Real,
    ) -> Result<(RodState, TrackReport), SolveError> {
        let previous = self.branch.previous.as_ref().map(|(q, _, tp)| (q.as_slice(), *tp));
        let older = self.branch.older.as_ref().map(|(q, to)| (q.as_slice(), *to));
        self.solver.track_with_report(state, dir, t, previous, older)
    }

    /// Whether the lowest eigenvalue `lambda` of a step's end is above the current point's
    /// after it fell into it: a minimum within the last two steps, or a fold crossed. At the
    /// first step, with no fall to see, it is `unseen`.
    fn eigenvalue_minimum(&self, lambda: Real, unseen: bool) -> bool {
        let falling = self
            .branch
            .previous
            .as_ref()
            .map_or(unseen, |(_, lp, _)| self.branch.lambda < *lp);
        falling && lambda > self.branch.lambda
    }

    /// Whether an accepted step of `h` shows a sign of a landing on another branch, so
    /// that it must pass the reversibility test: the lowest eigenvalue rises after falling;
    /// the corrector's correction exceeded a tenth of the whole move (a predictor within
    /// `O(h²)` of the branch needs a few per cent); or the state moved more than twice as
    /// fast per unit of stage travel as in the previous step (a fold steepens the branch
    /// like `1/sqrt(distance)`, which doubles the rate only within a quarter of the
    /// previous distance, where the step control has already made the steps short). On
    /// the default sweep 4 of its 368 steps are tested; the cusp's jumps show the first or the
    /// last sign (`tests/cusp.rs`).
    fn suspicious(&self, lambda: Real, report: &TrackReport, h: Real) -> bool {
        self.eigenvalue_minimum(lambda, true) || self.moved_apart(report, h)
    }

    /// Whether a step of `h` moved the state unlike the branch so far: the corrector's
    /// correction exceeded a tenth of the whole move, or the state moved more than twice as
    /// fast per unit of stage travel as in the previous step ([`Continuation::suspicious`]).
    fn moved_apart(&self, report: &TrackReport, h: Real) -> bool {
        let faster = self.branch.previous.is_some() && report.movement > 2.0 * self.branch.speed * h;
        report.correction > 0.1 * report.movement || faster
    }

    /// Moves `state` along `dir` (rad per unit of `t`) by `t_total`, following the stable
    /// branch and jumping at folds. Returns the jumps on the way.
    pub fn advance(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t_total: Real,
    ) -> Result<Vec<Jump>, ContinuationError> {
        self.advance_until(state, dir, t_total, false)
    }

    /// [`Continuation::advance`] up to the first fold only: its jump, with `state` on the
    /// branch it lands on, or `None` with `state` at the end of the path.
    pub fn to_fold(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t_total: Real,
    ) -> Result<Option<Jump>, ContinuationError> {
        Ok(self.advance_until(state, dir, t_total, true)?.pop())
    }

    fn advance_until(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t_total: Real,
        first_only: bool,
    ) -> Result<Vec<Jump>, ContinuationError> {
        self.advance_or_defer(state, dir, t_total, first_only, false)
            .map(|(jumps, _)| jumps)
    }

    /// [`Continuation::advance`], except that the first fold that is a saddle-node
    /// ([`Fold::is_saddle_node`]) stops it without a landing: it is returned, `state` is the
    /// last stable state before it, and the caller lands past it with [`land`] (elsewhere, or
    /// later) and goes on from the landing.
    pub fn advance_deferring(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t_total: Real,
    ) -> Result<(Vec<Jump>, Option<Fold>), ContinuationError> {
        self.advance_or_defer(state, dir, t_total, false, true)
    }

    fn advance_or_defer(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t_total: Real,
        first_only: bool,
        defer: bool,
    ) -> Result<(Vec<Jump>, Option<Fold>), ContinuationError> {
        let mut jumps = Vec::new();
        let dir_norm = dir[0].abs().max(dir[1].abs());
        if dir_norm == 0.0 || t_total <= 0.0 {
            return Ok((jumps, None));
        }
        // Work in stage travel along a unit direction, so that the branch's memory means
        // the same from one call to the next; a new direction forgets the previous point.
        let unit = [dir[0] / dir_norm, dir[1] / dir_norm];
        let t_total = t_total * dir_norm;
        if unit != self.branch.dir {
            self.branch.previous = None;
            self.branch.older = None;
            self.branch.dir = unit;
        }
        let max_dt = self.options.max_step;
        let tol_dt = self.options.locate_tol;
        let mut done = 0.0;
        let mut dt = self.branch.step.clamp(tol_dt, max_dt);
        // After a failed step, the next is the halved one: the rule against slivers must
        // not stretch it back over the failed length.
        let mut retrying = false;
        while t_total - done > 1e-9 * max_dt {
            let remaining = t_total - done;
            // Do not leave a sliver of the path for a step of its own.
            let mut h = if remaining <= 1.05 * dt && !retrying {
                remaining
            } else {
                dt.min(remaining)
            };
            let predicted = self.branch.predicted_fold_distance();
            if let Some(d) = predicted {
                h = h.min((0.5 * d).max(tol_dt));
            }
            // A locating step that the normal form says crosses the fold is not tried: there
            // the corrector slides along the vanishing valley for all its iterations before it
            // fails (13 Hessians on the default ribbon's fold, a third of the onset's control
            // period), and the fold is where that failure would put it, in this step.
            let fold_ahead = predicted.filter(|d| h <= tol_dt * (1.0 + 1e-9) && *d < h);
            let attempt = match fold_ahead {
                Some(distance) => Err(SolveError::FoldAhead { distance }),
                None => self.try_step(state, unit, h),
            };
            let stepped = match attempt {
                Ok((mut next, report)) => {
                    let lambda = self.solver.lowest_eigenvalue(&mut next);
                    // A lowest eigenvalue that rises after falling, in a step that moved the
                    // state unlike the branch before it, may have passed through zero within
                    // the step: a fold stepped over onto the branch past it. Where that jump is
                    // small and the bistable stretch shorter than the step, the reversibility
                    // test is fooled (the branch past the fold does not reach back to the
                    // step's start, and the descent it then makes lands on the branch left),
                    // so such a step is refused, and halved, until it is a locating step: a
                    // fold is then met as one. (The wide ribbon's ray at 102.5 deg stepped over
                    // a fold at 42.5 deg whose jump is 0.005 R. A smooth minimum of the
                    // eigenvalue, where the state moves on as before, goes to the test.)
                    let minimum = self.eigenvalue_minimum(lambda, false)
                        && self.moved_apart(&report, h)
                        && h > tol_dt * (1.0 + 1e-9);
                    if minimum
                        || (self.suspicious(lambda, &report, h) && !same_branch(self.solver, state, &next, unit, h))
                    {
                        // Landed past a fold on another branch: refused, like a failed step.
                        self.solver.recycle(next);
                        Err(SolveError::LeftBranch {
                            iteration: report.iterations,
                            travel: report.movement,
                        })
                    } else {
                        Ok((next, lambda, report.movement / h))
                    }
                }
                Err(e) => Err(e),
            };
            match stepped {
                Ok((next, lambda, speed)) => {
                    retrying = false;
                    self.branch.speed = speed;
                    let free = self.solver.model.free_range();
                    // (The oldest point's buffer holds the newest: no allocation.)
                    let mut point = self.branch.older.take().map(|(q, _)| q).unwrap_or_default();
                    point.clear();
                    point.extend_from_slice(&state.q[free]);
                    self.branch.older = self.branch.previous.take().map(|(q, _, tp)| (q, tp));
                    self.branch.previous = Some((point, self.branch.lambda, h));
                    let left = std::mem::replace(state, next);
                    self.solver.recycle(left);
                    done += h;
                    self.branch.lambda = lambda;
                    self.branch.lambda_max = self.branch.lambda_max.max(lambda);
                    // Grow again after successes, up to the largest step.
                    dt = (2.0 * h).min(max_dt);
                }
                Err(_) if h > tol_dt * (1.0 + 1e-9) => {
                    dt = (0.5 * h).max(tol_dt);
                    retrying = true;
                }
                Err(err) => {
                    // The corrector fails at the smallest step (or the normal form puts the
                    // fold within it): a fold (the lowest eigenvalue has dropped), or, far from
                    // one, a branch that bends too sharply for the predictor (near the
                    // flip/fold boundary, where two folds meet). Either
                    // way descend from here: a landing on the same branch continues it; only
                    // a failed descent far from a fold stops the path.
                    let ratio = self.branch.lambda / self.branch.lambda_max;
                    let fold = self.fold_at(state, unit, h);
                    if defer && fold.is_saddle_node() {
                        self.branch.step = dt;
                        return Ok((jumps, Some(fold)));
                    }
                    let landing = match land_among(self.solver, &fold, &self.known) {
                        Ok(l) => l,
                        Err(_) if ratio > FOLD_EIGENVALUE_RATIO => {
                            return Err(ContinuationError::StepFailed {
                                phi_deg: state.stage[0].to_degrees(),
                                ratio,
                                source: err,
                            });
                        }
                        Err(e) => return Err(e),
                    };
                    self.branch.lambda = landing.lowest_eigenvalue;
                    state.clone_from(&landing.jump.state_after);
                    let jump = landing.jump;
                    done += h;
                    self.branch.previous = None;
                    self.branch.older = None;
                    if landing.same_branch {
                        // A stable equilibrium of the same branch: the corrector's basin
                        // had only shrunk near the fold. Go on along it.
                        self.branch.lambda_max = self.branch.lambda_max.max(self.branch.lambda);
                        dt = tol_dt;
                    } else {
                        remember(&mut self.known, &jump);
                        jumps.push(jump);
                        if first_only {
                            break;
                        }
                        self.branch.lambda_max = self.branch.lambda;
                        dt = max_dt.min(t_total - done).max(tol_dt);
                    }
                }
            }
        }
        self.branch.step = dt;
        Ok((jumps, None))
    }

    /// The fold between the last stable `state` and `state.stage + h dir`, where the
    /// corrector failed at the smallest step.
    fn fold_at(&mut self, state: &mut RodState, dir: [Real; 2], h: Real) -> Fold {
        let before = self.solver.observe(state);
        let stage_before = state.stage;
        let (_, mode) = self.solver.lowest_mode(state);
        Fold {
            stage_at_fold: [stage_before[0] + 0.5 * h * dir[0], stage_before[1] + 0.5 * h * dir[1]],
            stage_after: [stage_before[0] + h * dir[0], stage_before[1] + h * dir[1]],
            before,
            lowest_eigenvalue_before: self.branch.lambda,
            lowest_eigenvalue_max: self.branch.lambda_max,
            dir,
            step: h,
            state_before: state.clone(),
            mode,
        }
    }
}

/// Lands past `fold`: the stable minimum reached by a descent from its last stable state,
/// nudged along the softest mode downhill, at the stage angles past the fold; and whether
/// that minimum lies on the fold's own branch (tracked back, it returns to the last stable
/// state). It is `solver`'s work alone: a copy of the solver that followed the branch gives
/// the same landing on any thread, and its factorization is then the landing's, as the
/// continuation's is after a landing of its own.
pub fn land(solver: &mut Solver, fold: &Fold) -> Result<Landing, ContinuationError> {
    land_among(solver, fold, &[])
}

/// [`land`], which first looks among the landings met before (`known`, the latest last) for
/// the same fold: one whose last stable state lies within [`SAME_FOLD_DISTANCE`] of this
/// fold's and within [`SAME_FOLD_STAGE`] in stage angles (met again along the same path, a
/// fold's last stable state is found again to round-off), or, where the model keeps the
/// symmetry, the inside-out image of one ([`RodState::inside_out`]: the return leg's fold of
/// a cycle is the image of its forward leg's). The descent from the same fold lands where it
/// landed before (it starts along the same softest mode, downhill, and runs down the same
/// valley), so that landing, or its image, polished by Newton at this landing's stage angles
/// (at most [`SHORTCUT_ITERATIONS`], within [`SHORTCUT_TRAVEL`]), is this one's. Otherwise,
/// or if the polish fails, the descent lands. The jump says which ([`Jump::landing`]);
/// tests/landing.rs holds the two against each other.
pub fn land_among(solver: &mut Solver, fold: &Fold, known: &[KnownLanding]) -> Result<Landing, ContinuationError> {
    let model = solver.model.clone();
    let state = &fold.state_before;
    let stage_after = fold.stage_after;
    let landing_error = |source| ContinuationError::NoLanding {
        phi_deg: stage_after[0].to_degrees(),
        source,
    };
    let (mut next, mut iterations, path) = match known_landing(solver, fold, known) {
        Some(found) => found,
        None => {
            let mut next = state.clone();
            next.set_stage(&model, stage_after);
            solver.nudge_downhill(&mut next, &fold.mode, LANDING_NUDGE);
            let iterations = solver.descend(&mut next).map_err(landing_error)?.iterations;
            (next, iterations, LandingPath::Descent)
        }
    };
    // A descent may stop on a saddle of a symmetric subspace: push off it. (A polish
    // converges only on a stable equilibrium.)
    for _ in 0..8 {
        if solver.stability(&mut next) == 0 {
            break;
        }
        let (_, v) = solver.lowest_mode(&mut next);
        let size = solver.size_of(&v).max(Real::MIN_POSITIVE);
        solver.advance(&mut next, &v, 1e-2 / size);
        iterations += solver.descend(&mut next).map_err(landing_error)?.iterations;
    }
    let after = solver.observe(&mut next);
    let displacement = model.node_distance(&next, state);
    let lowest_eigenvalue = solver.lowest_eigenvalue(&mut next);
    let jump = Jump {
        stage_at_fold: fold.stage_at_fold,
        stage_before: state.stage,
        stage_after,
        before: fold.before.clone(),
        after,
        lowest_eigenvalue_before: fold.lowest_eigenvalue_before,
        displacement,
        landing: LandingWork { path, iterations },
        state_before: state.clone(),
        state_after: next,
    };
    // A known landing was a jump off its fold's branch.
    let same_branch =
        path == LandingPath::Descent && same_branch(solver, &jump.state_before, &jump.state_after, fold.dir, fold.step);
    Ok(Landing {
        jump,
        lowest_eigenvalue,
        same_branch,
    })
}

/// The landing the descent finds past the fold of `jump`, whatever landing `jump` took: its
/// last stable state nudged along its softest mode downhill at its landing's stage angles, as
/// [`land`] does. It checks a landing taken from one met before ([`land_among`]).
pub fn land_by_descent(solver: &mut Solver, jump: &Jump) -> Result<Landing, ContinuationError> {
    let mut state_before = jump.state_before.clone();
    let (lambda, mode) = solver.lowest_mode(&mut state_before);
    let d = [
        jump.stage_after[0] - jump.stage_before[0],
        jump.stage_after[1] - jump.stage_before[1],
    ];
    let step = d[0].abs().max(d[1].abs());
    let fold = Fold {
        stage_at_fold: jump.stage_at_fold,
        stage_after: jump.stage_after,
        before: jump.before.clone(),
        lowest_eigenvalue_before: lambda,
        lowest_eigenvalue_max: lambda,
        dir: [d[0] / step, d[1] / step],
        step,
        state_before,
        mode,
    };
    land(solver, &fold)
}

/// Keeps `jump`'s fold and landing among `known`, the oldest dropped past
/// [`KNOWN_LANDINGS`].
fn remember(known: &mut Vec<KnownLanding>, jump: &Jump) {
    if known.len() == KNOWN_LANDINGS {
        known.remove(0);
    }
    known.push(KnownLanding {
        before: jump.state_before.clone(),
        after: jump.state_after.clone(),
    });
}

/// Largest node distance (relative to R) between the last stable states of two meetings of
/// the same fold. Met along the same path, a fold's last stable state is found again to
/// 1e-8 R (the continuation's steps toward it are set by the fold's normal form); a fold
/// met one locating step short of where it was met before (a corrector that fails 0.01 deg
/// short of the fold, whose descent returns to the branch) lies some 1e-2 R away, and must
/// not pass for it.
pub const SAME_FOLD_DISTANCE: Real = 1e-6;

/// Largest stage distance (rad, max-norm) between the last stable states of two meetings of
/// the same fold (found again to 1e-10 deg along the same path).
pub const SAME_FOLD_STAGE: Real = 1e-6;

/// Newton iterations allowed to polish a known landing at the new stage angles (the same
/// fold's, within [`SAME_FOLD_STAGE`] of where it was found: 1 measured, `tests/landing.rs`).
pub const SHORTCUT_ITERATIONS: usize = 12;

/// How far a known landing may move while it is polished (relative to R and in rad): farther,
/// it was not this fold's landing after all, and the descent decides.
pub const SHORTCUT_TRAVEL: Real = 0.05;

/// The landing of the same fold among `known` (the latest first), or of its image, polished
/// at `fold`'s landing stage angles; with its Newton iterations and which it was.
fn known_landing(solver: &mut Solver, fold: &Fold, known: &[KnownLanding]) -> Option<(RodState, usize, LandingPath)> {
    let model = solver.model.clone();
    let here = &fold.state_before;
    let same = |before: &RodState| {
        let stage = (before.stage[0] - here.stage[0])
            .abs()
            .max((before.stage[1] - here.stage[1]).abs());
        stage <= SAME_FOLD_STAGE && model.node_distance(before, here) <= SAME_FOLD_DISTANCE
    };
    let symmetric = model.keeps_inside_out_symmetry();
    for k in known.iter().rev() {
        let candidate = if same(&k.before) {
            Some((k.after.clone(), LandingPath::Known))
        } else if symmetric && same(&k.before.inside_out()) {
            Some((k.after.inside_out(), LandingPath::Image))
        } else {
            None
        };
        let Some((mut next, path)) = candidate else {
            continue;
        };
        next.set_stage(&model, fold.stage_after);
        if let Ok(report) = solver.descend_within(&mut next, SHORTCUT_TRAVEL, SHORTCUT_ITERATIONS) {
            return Some((next, report.iterations, path));
        }
    }
    None
}

/// Whether the equilibrium `other`, at `h` along `dir` from the equilibrium `state`, lies on
/// the branch of `state`: tracked back by `-h` it returns to `state`. Right at a fold the
/// branch is too steep for the tracking's predictor; then a descent from `other` at the
/// stage angles of `state` decides (it finds `state` if `other` lies in its basin, the other
/// branch's equilibrium there if not).
fn same_branch(solver: &mut Solver, state: &RodState, other: &RodState, dir: [Real; 2], h: Real) -> bool {
    let mut from = other.clone();
    let back = match solver.track(&mut from, dir, -h, None) {
        Ok(back) => back,
        Err(_) => {
            let mut back = other.clone();
            back.set_stage(&solver.model, state.stage);
            if solver.descend(&mut back).is_err() {
                return false;
            }
            back
        }
    };
    solver.distance(&back, state) <= SAME_BRANCH_DISTANCE
}

/// A stable equilibrium followed along any stage path, one piece at a time: the branch of
/// the quasi-static problem that a moving ribbon is on, with a solver of its own (its
/// factorization stays that of the followed point between calls) and the continuation's
/// memory of the branch.
#[derive(Debug, Clone)]
pub struct Tracker {
    /// The solver of the followed branch.
    pub solver: Solver,
    /// The followed equilibrium, at the stage angles it was last brought to.
    pub state: RodState,
    /// Settings.
    pub options: ContinuationOptions,
    branch: Branch,
    /// The landings met so far ([`land_among`]).
    known: Vec<KnownLanding>,
}

impl Tracker {
    /// Follows the branch of `state`, a stable equilibrium of `solver`'s model.
    pub fn new(mut solver: Solver, mut state: RodState, options: ContinuationOptions) -> Self {
        let branch = Continuation::new(&mut solver, &mut state, options).into_branch();
        Self {
            solver,
            state,
            options,
            branch,
            known: Vec::new(),
        }
    }

    /// The landings met so far, the latest last: a landing computed elsewhere for this
    /// tracker ([`Tracker::follow_deferring`]) looks among them first ([`land_among`]).
    pub fn known_landings(&self) -> &[KnownLanding] {
        &self.known
    }

    /// Forgets the landings met so far: the next fold lands by the descent.
    pub fn forget_landings(&mut self) {
        self.known.clear();
    }

    /// Brings the followed equilibrium to the stage angles `to` along the straight line from
    /// where it is, and returns the folds crossed on the way (the state is then on the
    /// branch each one lands on).
    pub fn follow(&mut self, to: [Real; 2]) -> Result<Vec<Jump>, ContinuationError> {
        self.follow_with(to, false).map(|(jumps, _)| jumps)
    }

    /// [`Tracker::follow`], except that it stops at the first saddle-node fold without
    /// landing ([`Continuation::advance_deferring`]): the state is then the last stable one
    /// before it, and the branch goes on once [`Tracker::land_on`] is given the landing.
    pub fn follow_deferring(&mut self, to: [Real; 2]) -> Result<(Vec<Jump>, Option<Fold>), ContinuationError> {
        self.follow_with(to, true)
    }

    fn follow_with(&mut self, to: [Real; 2], defer: bool) -> Result<(Vec<Jump>, Option<Fold>), ContinuationError> {
        let from = self.state.stage;
        let d = [to[0] - from[0], to[1] - from[1]];
        let mut cont = Continuation::resume(&mut self.solver, std::mem::take(&mut self.branch), self.options);
        cont.known = std::mem::take(&mut self.known);
        let result = cont.advance_or_defer(&mut self.state, d, 1.0, false, defer);
        self.known = std::mem::take(&mut cont.known);
        self.branch = cont.into_branch();
        result
    }

    /// Goes on from the landing past the fold at which [`Tracker::follow_deferring`]
    /// stopped, found by [`land`] with `solver` (a copy of this tracker's solver as it was
    /// then, whose factorization is now the landing's): as the continuation goes on after a
    /// landing of its own.
    pub fn land_on(&mut self, solver: Solver, fold: &Fold, landing: &Landing) {
        self.solver = solver;
        self.state.clone_from(&landing.jump.state_after);
        if !landing.same_branch {
            remember(&mut self.known, &landing.jump);
        }
        let lambda = landing.lowest_eigenvalue;
        let (lambda_max, step) = if landing.same_branch {
            // The same branch: on along it, carefully.
            (fold.lowest_eigenvalue_max.max(lambda), self.options.locate_tol)
        } else {
            (lambda, self.options.max_step)
        };
        self.branch = Branch {
            lambda_max,
            lambda,
            step,
            dir: fold.dir,
            previous: None,
            older: None,
            speed: self.branch.speed,
        };
    }

    /// Follows another equilibrium from now on (the dynamics settled somewhere else than
    /// the followed branch predicted).
    pub fn reseat(&mut self, mut state: RodState) {
        self.branch = Continuation::new(&mut self.solver, &mut state, self.options).into_branch();
        self.state = state;
    }

    /// Distance between the free DOFs of two states of this model ([`Solver::distance`]).
    pub fn distance(&self, a: &RodState, b: &RodState) -> Real {
        self.solver.distance(a, b)
    }
}
