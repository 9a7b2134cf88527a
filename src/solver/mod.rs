//! Static equilibrium of the clamped rod, its stability, and its tangent in the stage angles.
//!
//! An equilibrium solves `dE/dq_free = 0` with the clamped degrees of freedom set by the
//! stages. Two Newton variants share the banded `L D Lᵀ` factorization of the free-DOF
//! Hessian ([`crate::linalg`]):
//!
//! - [`Solver::newton`] and the continuation's corrector ([`Solver::descend_within`] with a
//!   bound on the distance travelled): the shifted Newton below from a nearby start, ended
//!   by chord steps with the last factorization; a corrector that travels too far fails,
//!   which is how continuation detects the loss of the followed equilibrium.
//! - [`Solver::descend`]: Levenberg–Marquardt-shifted Newton, `(H + mu M) dq = -g`, with an
//!   energy-decrease test and a trust region: a descent method that finds a stable minimum
//!   from anywhere, used after a snap.
//!
//! Stability is the inertia of the free-DOF Hessian `H`: the number of negative pivots of
//! its factorization. The lowest eigenvalue is that of `H v = lambda M v` with the lumped
//! mass metric `M`, so `lambda` is the squared angular frequency (1/s²) of the softest
//! mode (negative: the growth rate squared), found by shifted inverse iteration.
//!
//! The reference frames are moved to every accepted iterate (time-parallel transport), as
//! in DisMech.

pub mod continuation;
pub mod map;
pub mod sweep;

use crate::Real;
use crate::config::SolverParams;
use crate::linalg::{BandLdlt, BandMatrix};
use crate::observe::{Observables, observe};
use crate::rod::energy::{Evaluation, Level, evaluate};
use crate::rod::{RodModel, RodState};
use crate::scratch::Scratch;
use thiserror::Error;

/// Why an equilibrium solve stopped without an equilibrium.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveError {
    /// The matrix of a Newton step (the Hessian on a followed stable branch, or an implicit
    /// step's iteration matrix) had negative eigenvalues.
    #[error("Hessian indefinite ({negative} negative eigenvalues) at Newton iteration {iteration}")]
    Indefinite {
        /// Negative eigenvalues.
        negative: usize,
        /// Iteration.
        iteration: usize,
    },
    /// The iterates went farther than allowed from the start.
    #[error("left the followed branch at iteration {iteration} (travelled {travel:.3e})")]
    LeftBranch {
        /// Iteration.
        iteration: usize,
        /// Distance from the start (relative to R, rad).
        travel: Real,
    },
    /// No step length decreased the energy.
    #[error("line search found no decrease of the energy")]
    LineSearch,
    /// The iteration limit was reached.
    #[error("no convergence in {iterations} iterations (last step {step:.3e})")]
    MaxIterations {
        /// Iterations done.
        iterations: usize,
        /// Last relative step size.
        step: Real,
    },
    /// A continuation step at the locating resolution that was not attempted: the fold's
    /// normal form puts the fold inside it, where the corrector's basin has shrunk to
    /// nothing.
    #[error("the fold lies within the step, {distance:.3e} rad ahead by its normal form")]
    FoldAhead {
        /// The predicted stage travel to the fold (rad).
        distance: Real,
    },
    /// A non-finite number appeared.
    #[error("non-finite value in the {what}")]
    NonFinite {
        /// Where.
        what: &'static str,
    },
}

/// What an equilibrium solve reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// Newton iterations (Hessian factorizations of the unshifted matrix included).
    pub iterations: usize,
    /// Negative eigenvalues of the free-DOF Hessian at the solution.
    pub negative_eigenvalues: usize,
}

/// What the corrector of one continuation step did ([`Solver::track_with_report`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackReport {
    /// Newton iterations of the corrector.
    pub iterations: usize,
    /// Size of the correction from the predicted state (relative to R, rad).
    pub correction: Real,
    /// Size of the whole move from the start (relative to R, rad).
    pub movement: Real,
}

/// A quadratic added to the energy for implicit time steps (the incremental potential):
/// `Q(q) = ½ (q - a)ᵀ W (q - a) + ½ (q - c)ᵀ (G + B) (q - c) - bᵀ q` over the free DOFs,
/// with `W` and `G` diagonal (inertia, drag) and `B` banded (Kelvin–Voigt viscosity).
#[derive(Debug, Clone, PartialEq)]
pub struct Quadratic {
    /// Diagonal weights `W` of the free DOFs.
    pub weight: Vec<Real>,
    /// Target `a` of the free DOFs.
    pub target: Vec<Real>,
    /// Diagonal damping `G` (free DOFs), possibly all zero.
    pub damping_diagonal: Vec<Real>,
    /// Banded damping `B` over the free DOFs, if any.
    pub damping: Option<BandMatrix>,
    /// Centre `c` of the damping term (free DOFs).
    pub centre: Vec<Real>,
    /// Linear term `b` (free DOFs).
    pub linear: Vec<Real>,
}

impl Quadratic {
    /// `Q(q_free)`, and its gradient added to `grad` when given.
    pub fn value(&self, q: &[Real], grad: Option<&mut [Real]>, work: &mut Vec<Real>) -> Real {
        let n = q.len();
        // work = [q - c | (G + B)(q - c)]
        work.resize(2 * n, 0.0);
        let (dc, dq) = work.split_at_mut(n);
        for k in 0..n {
            dc[k] = q[k] - self.centre[k];
        }
        if let Some(b) = &self.damping {
            b.mul_vec(dc, dq);
        } else {
            dq.fill(0.0);
        }
        let mut v = 0.0;
        for k in 0..n {
            dq[k] += self.damping_diagonal[k] * dc[k];
            let d = q[k] - self.target[k];
            v += 0.5 * self.weight[k] * d * d - self.linear[k] * q[k] + 0.5 * dc[k] * dq[k];
        }
        if let Some(g) = grad {
            for k in 0..n {
                g[k] += self.weight[k] * (q[k] - self.target[k]) - self.linear[k] + dq[k];
            }
        }
        v
    }
}

/// Largest distance (relative to R, rad) between the factorized Hessian's point and a
/// converged state for the factorization to stand for the state's own (tangent, inertia,
/// lowest mode): the soft modes' stiffness changes by about 1e4 times the distance, so this
/// keeps the lowest eigenvalue within about 0.1 % (the continuation's values along the
/// default branch against a fresh solver's on each state: 1.3e-3 at most, N = 50 and 100).
pub const FACTOR_REUSE_DISTANCE: Real = 1e-7;

/// Largest relative change of the quadratic's scales for which [`Solver::implicit_newton`]
/// reuses the iteration matrix of an earlier step.
pub const IMPLICIT_REUSE_SCALE: Real = 0.3;

/// Slowest contraction per iteration (the ratio of successive Newton steps) for which
/// [`Solver::implicit_newton`] keeps a factorization: a gradient and a solve cost about a
/// third of a Hessian and its factorization (`docs/BENCHMARKS.md`), so a chord iteration
/// at this rate gains as much per unit of work as a fresh Newton iteration.
pub const IMPLICIT_RATE: Real = 0.3;
/// The most implicit steps that start with a fresh factorization after a factorization
/// carried over from an earlier step contracted too slowly (the backoff doubles with each
/// such failure, from 1, and a carried factorization that converges resets it): through
/// the ringing after a snap the Hessian changes too much between steps for reuse to pay,
/// and a failed reuse costs a gradient and a solve on top of the factorization it ends up
/// needing anyway (`examples/node_budget -- 100 3 adaptive`: 16 gives 12 % fewer Newton
/// iterations than 8 and as many as never reusing after a failure; docs/BENCHMARKS.md).
pub const REUSE_BACKOFF_MAX: u32 = 16;

/// Armijo's sufficient decrease: a step is accepted when the energy falls by at least this
/// fraction of the linear model's decrease (the usual 1e-4: almost any decrease).
const ARMIJO: Real = 1e-4;

/// Halvings of the step the line search tries before it gives up (2^-30: below round-off).
const LINE_SEARCH_HALVINGS: usize = 30;

/// Room for round-off in the energy near convergence, relative to the energy (or its scale):
/// a few hundred ulps of a sum of some 10^3 terms.
const ENERGY_ROUNDOFF: Real = 1e-13;

/// The first Levenberg–Marquardt shift, relative to `A2 / (rho A R⁴)` (the arch's bending
/// stiffness per unit mass, the scale of the mass-weighted Hessian's soft end).
const SHIFT_SCALE: Real = 1e-2;

/// Factor by which the shift grows after a failed factorization, step or search, and
/// shrinks after a successful one.
const SHIFT_FACTOR: Real = 4.0;

/// A shift this many times its first value (or 1) means nothing can be factorized.
const SHIFT_GIVE_UP: Real = 1e30;

/// The trust region: the largest Newton step (relative to `R`, rad), a tenth of the arch.
const TRUST_STEP: Real = 0.1;

/// An unshifted Newton step shorter than this (relative to `R`, rad) is taken whole, without
/// a line search: the quadratic model is exact to 1e-2 of itself there (the soft modes
/// change by ~1e4 times the distance).
const EXACT_STEP: Real = 1e-6;

/// A full unshifted Newton step shorter than this (relative to `R`, rad) is followed by
/// chord steps ([`Solver::finish_with_chords`]).
const CHORD_START: Real = 1e-3;

/// The shortest extrapolation of a full step worth an energy evaluation: the parabola's
/// minimum must lie beyond 1.5 steps.
const EXTRAPOLATE_MIN: Real = 1.5;

/// Chord steps continue while each is below this fraction of the one before (a quarter:
/// fast enough that a gradient and a solve beat a fresh Hessian).
const CHORD_CONTRACTION: Real = 0.25;

/// Most chord steps after one Newton step (0.25^6 ≈ 2e-4: from `CHORD_START` to the
/// default tolerance).
const CHORD_STEPS: usize = 6;

/// Relative change of the lowest eigenvalue's estimate between inverse iterations that
/// ends them ([`Solver::lowest_mode`]).
const LOWEST_MODE_TOLERANCE: Real = 1e-6;

/// Most inverse iterations of [`Solver::lowest_mode`] (a warm start needs a few).
const LOWEST_MODE_ITERATIONS: usize = 30;

/// What [`Solver::implicit_newton`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ImplicitReport {
    /// Iterations (steps taken).
    pub iterations: usize,
    /// Factorizations of the iteration matrix.
    pub factorizations: usize,
}

/// Work counters of a [`Solver`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolverStats {
    /// Evaluations with the Hessian.
    pub hessians: usize,
    /// Evaluations with the gradient only.
    pub gradients: usize,
    /// Evaluations of the energy only (line searches).
    pub energies: usize,
    /// Banded factorizations.
    pub factorizations: usize,
    /// Banded solves.
    pub solves: usize,
}

/// The equilibrium solver of one rod model, with its scratch buffers.
#[derive(Debug, Clone)]
pub struct Solver {
    /// The rod.
    pub model: RodModel,
    /// Settings.
    pub params: SolverParams,
    /// The last evaluation (its kinematics match the last state evaluated).
    pub eval: Evaluation,
    /// Work done so far.
    pub stats: SolverStats,
    /// A quadratic added to the energy (implicit time steps); `None` for statics. Set it
    /// with [`Solver::set_quadratic`].
    quadratic: Option<Quadratic>,
    /// Value of [`Solver::quadratic`] at the last evaluation.
    quadratic_value: Real,
    qwork: Scratch<Vec<Real>>,
    /// The energy at a trial point of a line search (its gradient and Hessian are never
    /// asked for).
    trial: Scratch<Evaluation>,
    block: Scratch<BandMatrix>,
    ldlt: BandLdlt,
    mass: Vec<Real>,
    mass_free: Vec<Real>,
    step: Vec<Real>,
    eigvec: Vec<Real>,
    /// The lowest mode's second vector ([`Solver::lowest_mode`]): the last call's second
    /// Ritz vector, at first a seed of its own, `sin(0.37 k + 1)`.
    eigvec2: Vec<Real>,
    /// The start of the lowest mode's inverse iteration, `1 + 0.1 sin(0.7 k)` over the free
    /// DOFs `k`, and its norm in the mass metric ([`Solver::lowest_mode`]).
    seed: Vec<Real>,
    seed_norm: Real,
    work: Vec<Real>,
    work2: Vec<Real>,
    trial_q: Scratch<Vec<Real>>,
    /// Whether `ldlt` holds the unshifted free-DOF Hessian of the state `factored_q`.
    factor_current: bool,
    factored_q: Vec<Real>,
    /// Columns of the clamped twists in that Hessian, `H[f][theta_0]`, `H[f][theta_N]` for
    /// the free rows `f`, and `H[theta_0][theta_0]`.
    clamp_columns: Vec<[Real; 2]>,
    clamp_diagonal: Real,
    /// Whether `ldlt` holds the Hessian of a point within a converged Newton step of the
    /// state `approx_q`: good enough for a predictor, not for the inertia.
    approx_valid: bool,
    approx_q: Vec<Real>,
    /// The scales `(inertia, damping)` of the quadratic whose iteration matrix `ldlt` holds,
    /// while it holds one ([`Solver::implicit_newton`]).
    implicit_factor: Option<(Real, Real)>,
    /// Implicit steps still to start with a fresh factorization, and the current backoff
    /// ([`REUSE_BACKOFF_MAX`]).
    reuse_skip: u32,
    reuse_backoff: u32,
    /// Buffers of a continuation step (`track_with_report`), kept so that it allocates
    /// nothing: the predictor's tangent, the predicted DOFs, the descent's start, and a
    /// state to hold the next trial (handed back by [`Solver::recycle`]).
    tangent_buf: Scratch<Vec<Real>>,
    predicted_q: Scratch<Vec<Real>>,
    descend_start: Scratch<Vec<Real>>,
    spare: Scratch<Option<RodState>>,
    /// The factorization set aside by [`Solver::probe`], with what the solver knows of it.
    kept: Scratch<Option<Kept>>,
}

/// A factorization set aside ([`Solver::probe`]).
#[derive(Debug, Default)]
struct Kept {
    ldlt: BandLdlt,
    factored_q: Vec<Real>,
    approx_q: Vec<Real>,
    clamp_columns: Vec<[Real; 2]>,
}

/// What [`Solver::probe`] found of a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    /// The Newton step's size (positions relative to R, twists in rad).
    pub distance: Real,
    /// Negative eigenvalues of the free-DOF Hessian.
    pub negative: usize,
    /// The lowest eigenvalue of `H v = lambda M v` (1/s²), where none is negative.
    pub lowest: Option<Real>,
}

/// `sqrt(vᵀ M v)` for the diagonal mass metric `m`.
fn mass_norm(v: &[Real], m: &[Real]) -> Real {
    v.iter().zip(m).map(|(x, m)| x * x * m).sum::<Real>().sqrt()
}

/// `aᵀ M b` for the diagonal mass metric `m`.
fn mass_dot(a: &[Real], b: &[Real], m: &[Real]) -> Real {
    a.iter().zip(m).zip(b).map(|((x, m), y)| x * m * y).sum()
}

impl Solver {
    /// A solver for `model`.
    pub fn new(model: RodModel, params: SolverParams) -> Self {
        let mass = model.mass_diagonal();
        let free = model.free_range();
        let nf = free.len();
        let seed: Vec<Real> = (0..nf).map(|k| 1.0 + 0.1 * (k as Real * 0.7).sin()).collect();
        let seed_norm = mass_norm(&seed, &mass[free.clone()]);
        Self {
            eval: Evaluation::new(&model),
            stats: SolverStats::default(),
            quadratic: None,
            quadratic_value: 0.0,
            qwork: Scratch::default(),
            trial: Scratch::default(),
            block: Scratch::default(),
            ldlt: BandLdlt::new(),
            mass_free: mass[free].to_vec(),
            mass,
            step: vec![0.0; nf],
            eigvec: Vec::new(),
            eigvec2: (0..nf).map(|k| (k as Real * 0.37 + 1.0).sin()).collect(),
            seed,
            seed_norm,
            work: vec![0.0; nf],
            work2: vec![0.0; nf],
            trial_q: Scratch::default(),
            factor_current: false,
            factored_q: Vec::new(),
            clamp_columns: Vec::new(),
            clamp_diagonal: 0.0,
            approx_valid: false,
            approx_q: Vec::new(),
            implicit_factor: None,
            reuse_skip: 0,
            reuse_backoff: 0,
            tangent_buf: Scratch::default(),
            predicted_q: Scratch::default(),
            descend_start: Scratch::default(),
            spare: Scratch::default(),
            kept: Scratch::default(),
            model,
            params,
        }
    }

    /// Evaluates `state` to `level`, moving its reference frames to it.
    pub fn evaluate(&mut self, state: &mut RodState, level: Level) {
        match level {
            Level::Hessian => self.stats.hessians += 1,
            Level::Gradient => self.stats.gradients += 1,
            Level::Energy => self.stats.energies += 1,
        }
        evaluate(&self.model, state, &state.q, level, &mut self.eval);
        state.update_reference(&self.eval.kin);
        self.quadratic_value = 0.0;
        if let Some(quad) = &self.quadratic {
            let free = self.model.free_range();
            let grad = (level >= Level::Gradient).then(|| &mut self.eval.grad[free.clone()]);
            self.quadratic_value = quad.value(&state.q[free.clone()], grad, &mut self.qwork);
            if level >= Level::Hessian {
                let lo = free.start;
                for (k, (w, g)) in quad.weight.iter().zip(&quad.damping_diagonal).enumerate() {
                    self.eval.hess.add_lower(lo + k, lo + k, w + g);
                }
                if let Some(d) = &quad.damping {
                    let bw = d.bandwidth();
                    for i in 0..d.dim() {
                        for j in i.saturating_sub(bw)..=i {
                            self.eval.hess.add_lower(lo + i, lo + j, d.get(i, j));
                        }
                    }
                }
            }
        }
    }

    /// Sets (or clears) the quadratic added to the energy; the factorization at hand no
    /// longer belongs to any state.
    pub fn set_quadratic(&mut self, quadratic: Option<Quadratic>) {
        self.quadratic = quadratic;
        self.factor_current = false;
    }

    /// Removes the quadratic added to the energy and hands it back (to reuse its buffers).
    pub fn take_quadratic(&mut self) -> Option<Quadratic> {
        self.factor_current = false;
        self.quadratic.take()
    }

    /// The objective at the last evaluation: the energy plus the quadratic, if any (J).
    pub fn objective(&self) -> Real {
        self.eval.energy.total() + self.quadratic_value
    }

    /// The objective at `q` with the reference frames of `state`, into the trial buffers.
    fn trial_objective(&mut self, state: &RodState) -> Real {
        self.stats.energies += 1;
        evaluate(&self.model, state, &self.trial_q, Level::Energy, &mut self.trial);
        let mut e = self.trial.energy.total();
        if let Some(quad) = &self.quadratic {
            e += quad.value(&self.trial_q[self.model.free_range()], None, &mut self.qwork);
        }
        e
    }

    /// The objective at `alpha` along `self.step` from `state` ([`Solver::trial_objective`]
    /// of that point, left in `self.trial_q`).
    fn objective_along(&mut self, state: &RodState, alpha: Real) -> Real {
        let free = self.model.free_range();
        (*self.trial_q).clone_from(&state.q);
        for (q, s) in self.trial_q[free].iter_mut().zip(&self.step) {
            *q += alpha * s;
        }
        self.trial_objective(state)
    }

    /// Observables of `state` (evaluates its gradient).
    pub fn observe(&mut self, state: &mut RodState) -> Observables {
        self.evaluate(state, Level::Gradient);
        observe(&self.model, state, &self.eval)
    }

    /// The shape of `state`: self-distance, self-contact, the M-shape.
    pub fn shape(&mut self, state: &mut RodState) -> crate::observe::Shape {
        self.evaluate(state, Level::Gradient);
        crate::observe::shape(&self.model, state, &self.eval)
    }

    /// The strip of `state`, for a picture of it (evaluates its gradient).
    pub fn strip(&mut self, state: &mut RodState) -> crate::observe::Strip {
        self.evaluate(state, Level::Gradient);
        crate::observe::strip(&self.model, state, &self.eval)
    }

    /// [`Solver::observe`] and [`Solver::shape`] from one evaluation.
    pub fn observe_with_shape(&mut self, state: &mut RodState) -> (Observables, crate::observe::Shape) {
        self.evaluate(state, Level::Gradient);
        (
            observe(&self.model, state, &self.eval),
            crate::observe::shape(&self.model, state, &self.eval),
        )
    }

    /// Largest component of a free-DOF step: positions relative to `R`, twists in rad
    /// times `twist_weight`.
    fn weighted_size(&self, dq: &[Real], twist_weight: Real) -> Real {
        let r = self.model.ribbon.arch_radius;
        let lo = self.model.free_range().start;
        dq.iter()
            .enumerate()
            .map(|(k, d)| {
                if crate::rod::is_twist(lo + k) {
                    d.abs() * twist_weight
                } else {
                    d.abs() / r
                }
            })
            .fold(0.0, Real::max)
    }

    /// Largest component of a free-DOF step: positions relative to `R`, twists in rad.
    fn step_size(&self, dq: &[Real]) -> Real {
        self.weighted_size(dq, 1.0)
    }

    /// The distance between the free DOFs of two states, measured like a step
    /// ([`Solver::size_of`]: positions relative to `R`, twists in rad).
    pub fn distance(&self, a: &RodState, b: &RodState) -> Real {
        self.distance_q(&a.q, &b.q)
    }

    /// [`Solver::distance`] of two vectors of all DOFs.
    fn distance_q(&self, a: &[Real], b: &[Real]) -> Real {
        let r = self.model.ribbon.arch_radius;
        self.model
            .free_range()
            .map(|k| {
                let d = (a[k] - b[k]).abs();
                if crate::rod::is_twist(k) { d } else { d / r }
            })
            .fold(0.0, Real::max)
    }

    /// Takes back a state the caller is done with, to hold the next continuation step's
    /// trial without allocating.
    pub fn recycle(&mut self, state: RodState) {
        *self.spare = Some(state);
    }

    /// Records that the unshifted factorization belongs to `state` (within one converged
    /// Newton step of it).
    fn mark_factored(&mut self, state: &RodState) {
        self.factor_current = true;
        self.factored_q.clone_from(&state.q);
        self.mark_approximate(state);
    }

    /// Records that the factorization is of a point within one converged Newton step of
    /// `state`, for the predictor of the next continuation step.
    fn mark_approximate(&mut self, state: &RodState) {
        self.approx_valid = true;
        self.approx_q.clone_from(&state.q);
        let [il, ir] = self.model.clamp_theta_indices();
        let h = &self.eval.hess;
        self.clamp_columns.clear();
        self.clamp_columns
            .extend(self.model.free_range().map(|f| [h.get(f, il), h.get(f, ir)]));
        self.clamp_diagonal = h.get(il, il);
    }

    /// Factorizes the free block of the current Hessian plus `mu M`.
    fn factor(&mut self, mu: Real) -> usize {
        let free = self.model.free_range();
        self.eval
            .hess
            .principal_block_into(free.start, free.end, &mut self.block);
        if mu != 0.0 {
            self.block.add_diagonal(&self.mass_free, mu);
        }
        self.ldlt.factor(&self.block);
        self.stats.factorizations += 1;
        self.factor_current = false;
        self.approx_valid = false;
        self.implicit_factor = None;
        self.ldlt.negative_pivots()
    }

    /// Newton step `-(H + mu M)⁻¹ g` on the free DOFs into `self.step`.
    fn newton_step(&mut self) {
        let free = self.model.free_range();
        for (s, g) in self.step.iter_mut().zip(&self.eval.grad[free]) {
            *s = -g;
        }
        self.ldlt.solve_in_place(&mut self.step);
        self.stats.solves += 1;
    }

    /// Factorizes the Hessian at `state` itself, and returns its negative eigenvalues. A
    /// converged Newton step keeps the factorization of a point up to
    /// [`FACTOR_REUSE_DISTANCE`] away, close enough for a predictor and the inertia, not for
    /// a tangent whose stiff components (the stretching's) must be right to 1e-9: the stage
    /// forces' rates along the branch, from it, were off by 3 % with the reused one.
    pub fn factor_at(&mut self, state: &mut RodState) -> usize {
        self.evaluate(state, Level::Hessian);
        let negative = self.factor(0.0);
        self.mark_factored(state);
        negative
    }

    /// How far `state` lies from an equilibrium, and how stable it is there, from a Hessian
    /// and a factorization of its own: the size of the Newton step (positions relative to R,
    /// twists in rad; the distance to second order), the negative eigenvalues of the Hessian,
    /// and, where there are none, its lowest eigenvalue ([`Solver::lowest_eigenvalue`]).
    /// `state` is not moved, and the solver's factorization, with what it knows of it, is
    /// kept as it was (set aside meanwhile).
    pub fn probe(&mut self, state: &mut RodState) -> Probe {
        let mut kept = self.kept.take().unwrap_or_default();
        std::mem::swap(&mut kept.ldlt, &mut self.ldlt);
        kept.factored_q.clone_from(&self.factored_q);
        kept.approx_q.clone_from(&self.approx_q);
        kept.clamp_columns.clone_from(&self.clamp_columns);
        let flags = (
            self.factor_current,
            self.approx_valid,
            self.implicit_factor,
            self.clamp_diagonal,
        );
        self.evaluate(state, Level::Hessian);
        let negative = self.factor(0.0);
        self.newton_step();
        let distance = self.step_size(&self.step);
        // The lowest eigenvalue one Newton step on: the soft modes' stiffness moves with the
        // tension, which a distance far below the tolerance moves (the axial stiffness is
        // some 1e6 times the bending's).
        let lowest = (negative == 0 && distance.is_finite()).then(|| {
            let mut on = state.clone();
            self.advance(&mut on, &self.step, 1.0);
            self.evaluate(&mut on, Level::Hessian);
            self.factor(0.0);
            self.mark_factored(&on);
            self.lowest_eigenvalue(&mut on)
        });
        std::mem::swap(&mut kept.ldlt, &mut self.ldlt);
        std::mem::swap(&mut kept.factored_q, &mut self.factored_q);
        std::mem::swap(&mut kept.approx_q, &mut self.approx_q);
        std::mem::swap(&mut kept.clamp_columns, &mut self.clamp_columns);
        (
            self.factor_current,
            self.approx_valid,
            self.implicit_factor,
            self.clamp_diagonal,
        ) = flags;
        *self.kept = Some(kept);
        Probe {
            distance,
            negative,
            lowest,
        }
    }

    /// Newton to a stable equilibrium from `state` ([`Solver::descend_within`] without a
    /// bound on the distance).
    pub fn newton(&mut self, state: &mut RodState) -> Result<SolveReport, SolveError> {
        self.descend_within(state, Real::INFINITY, self.params.max_iterations)
    }

    /// Chord steps from `state` with the current factorization, while each is below a
    /// quarter of the previous one (`last` the Newton step just taken); true when one fell
    /// below the tolerance (`self.eval` is then of the state one such step before). `state`
    /// keeps the steps taken either way, each of which lowered the gradient's norm in the
    /// metric of the factorized matrix.
    fn finish_with_chords(&mut self, state: &mut RodState, mut last: Real) -> bool {
        let free = self.model.free_range();
        for _ in 0..CHORD_STEPS {
            self.evaluate(state, Level::Gradient);
            self.newton_step();
            let size = self.step_size(&self.step);
            // (NaN fails this test too.)
            if size.is_nan() || size >= CHORD_CONTRACTION * last {
                return false;
            }
            for (q, s) in state.q[free.clone()].iter_mut().zip(&self.step) {
                *q += s;
            }
            if size < self.params.tolerance {
                // The last evaluation is one step of below the tolerance behind `state`:
                // close enough for the energies; observers evaluate afresh.
                return true;
            }
            last = size;
        }
        false
    }

    /// Backtracking (Armijo) along `self.step` from `state`; returns the accepted fraction.
    fn line_search(&mut self, state: &RodState, max_alpha: Real) -> Result<Real, SolveError> {
        let free = self.model.free_range();
        let e0 = self.objective();
        let slope: Real = self
            .step
            .iter()
            .zip(&self.eval.grad[free.clone()])
            .map(|(s, g)| s * g)
            .sum();
        // Room for round-off in the energy near convergence.
        let slack = ENERGY_ROUNDOFF * e0.abs().max(self.model.energy_scale());
        let mut alpha = 1.0;
        for _ in 0..LINE_SEARCH_HALVINGS {
            let e1 = self.objective_along(state, alpha);
            if e1.is_finite() && e1 <= e0 + ARMIJO * alpha * slope + slack {
                if alpha == 1.0 && max_alpha > 1.0 {
                    return Ok(self.extrapolate(state, e0, slope, e1, max_alpha));
                }
                return Ok(alpha);
            }
            alpha *= 0.5;
        }
        Err(SolveError::LineSearch)
    }

    /// After a full step was accepted (objective `e0` and slope `slope` at `state`, `e1` at
    /// the full step), a longer one, up to `max_alpha`: on a long descent (a snap) the
    /// quadratic model's reach is short. Where the objective curves up along the step, one
    /// trial at the minimum of the parabola through `e0`, `slope` and `e1`, taken if it is
    /// lower (one energy where doubling took two to four; the landing descent then takes 32 %
    /// fewer energies and 28 % fewer factorizations: `examples/descent_work`); where it does
    /// not, doubling while the objective keeps falling.
    fn extrapolate(&mut self, state: &RodState, e0: Real, slope: Real, e1: Real, max_alpha: Real) -> Real {
        let curvature = e1 - e0 - slope;
        if curvature > 0.0 {
            let a = (-slope / (2.0 * curvature)).min(max_alpha);
            if a <= EXTRAPOLATE_MIN {
                return 1.0;
            }
            let e = self.objective_along(state, a);
            return if e.is_finite() && e < e1 { a } else { 1.0 };
        }
        let mut e_best = e1;
        let mut alpha = 1.0;
        while 2.0 * alpha <= max_alpha {
            let e = self.objective_along(state, 2.0 * alpha);
            if !(e.is_finite() && e < e_best) {
                break;
            }
            e_best = e;
            alpha *= 2.0;
        }
        alpha
    }

    /// Shifted Newton descent to a stable minimum from `state`, with no bound on the
    /// distance: used to land after a snap.
    pub fn descend(&mut self, state: &mut RodState) -> Result<SolveReport, SolveError> {
        // A snap moves the ribbon by O(R) and its twists by O(pi): allow many steps.
        self.descend_within(state, Real::INFINITY, 20 * self.params.max_iterations)
    }

    /// Shifted Newton descent, `(H + mu M) dq = -g` with `mu` raised until the matrix is
    /// positive definite and the step within the trust region, then an Armijo line search
    /// on the energy. Converges only where the unshifted Hessian is positive definite, so
    /// it ends on a stable equilibrium. Fails when the iterates travel farther than
    /// `max_travel` (relative to `R` and in rad) from the start: the continuation's sign
    /// that the followed equilibrium is gone.
    pub fn descend_within(
        &mut self,
        state: &mut RodState,
        max_travel: Real,
        max_iterations: usize,
    ) -> Result<SolveReport, SolveError> {
        let mut start = std::mem::take(&mut *self.descend_start);
        start.clone_from(&state.q);
        let result = self.descend_from(state, max_travel, max_iterations, &start);
        *self.descend_start = start;
        result
    }

    /// [`Solver::descend_within`] from `start` (the DOFs of `state`).
    fn descend_from(
        &mut self,
        state: &mut RodState,
        max_travel: Real,
        max_iterations: usize,
        start: &[Real],
    ) -> Result<SolveReport, SolveError> {
        let free = self.model.free_range();
        let r = &self.model.ribbon;
        let mu0 = SHIFT_SCALE * self.model.a2 / (r.density * r.area() * r.arch_radius.powi(4));
        let max_step = TRUST_STEP;
        let mut mu = 0.0;
        let mut last = Real::INFINITY;
        for it in 0..max_iterations {
            self.evaluate(state, Level::Hessian);
            if !self.objective().is_finite() {
                return Err(SolveError::NonFinite { what: "energy" });
            }
            loop {
                if mu > SHIFT_GIVE_UP * mu0.max(1.0) {
                    return Err(SolveError::LineSearch);
                }
                if self.factor(mu) > 0 {
                    mu = (SHIFT_FACTOR * mu).max(mu0);
                    continue;
                }
                self.newton_step();
                let size = self.step_size(&self.step);
                if !size.is_finite() {
                    return Err(SolveError::NonFinite { what: "Newton step" });
                }
                if size > max_step {
                    mu = (SHIFT_FACTOR * mu).max(mu0);
                    continue;
                }
                if mu == 0.0 && size < self.params.tolerance {
                    for (q, s) in state.q[free.clone()].iter_mut().zip(&self.step) {
                        *q += s;
                    }
                    // The factorization is within one converged step of the state: keep
                    // it for the inertia count and the tangent.
                    self.evaluate(state, Level::Gradient);
                    self.mark_factored(state);
                    return Ok(SolveReport {
                        iterations: it + 1,
                        negative_eigenvalues: 0,
                    });
                }
                // Extrapolate only on unbounded descents, and within the trust region. A
                // tiny unshifted Newton step lies where the quadratic model is exact to
                // 1e-2 of itself (the soft modes change by ~1e4 times the distance): take it
                // without a line search.
                let max_alpha = if max_travel.is_finite() { 1.0 } else { max_step / size };
                let searched = if mu == 0.0 && size < EXACT_STEP {
                    Ok(1.0)
                } else {
                    self.line_search(state, max_alpha)
                };
                match searched {
                    Ok(alpha) => {
                        for (q, s) in state.q[free.clone()].iter_mut().zip(&self.step) {
                            *q += alpha * s;
                        }
                        last = size * alpha;
                        // After a full, unshifted Newton step, finish with chord steps (the
                        // factorization at hand, gradients only) while they contract fast:
                        // a gradient costs a fraction of a Hessian and its factorization.
                        if mu == 0.0 && alpha == 1.0 && size < CHORD_START && self.finish_with_chords(state, size) {
                            // The factorization is of a point one Newton step away. Keep it
                            // for the tangent and the inertia only when that step was tiny:
                            // the soft modes' stiffness changes by O(C d) over a distance d,
                            // with C ~ E w h l² / A2 ~ 1e4 here.
                            if size < FACTOR_REUSE_DISTANCE {
                                self.mark_factored(state);
                            } else {
                                self.mark_approximate(state);
                            }
                            return Ok(SolveReport {
                                iterations: it + 1,
                                negative_eigenvalues: 0,
                            });
                        }
                        mu = if alpha < 1.0 || mu >= 2.0 * mu0 {
                            mu / SHIFT_FACTOR
                        } else {
                            0.0
                        };
                        if mu < mu0 && alpha == 1.0 {
                            mu = 0.0;
                        }
                        break;
                    }
                    Err(_) => mu = (SHIFT_FACTOR * mu).max(mu0),
                }
            }
            if max_travel.is_finite() {
                let travel = self.distance_q(&state.q, start);
                if travel > max_travel {
                    return Err(SolveError::LeftBranch { iteration: it, travel });
                }
            }
        }
        Err(SolveError::MaxIterations {
            iterations: max_iterations,
            step: last,
        })
    }

    /// Modified Newton on the incremental potential of an implicit time step (the quadratic
    /// set with [`Solver::set_quadratic`], whose inertia and damping scales are `scales`),
    /// from `state`. The iteration matrix `H + W + D` is factorized only when needed: the
    /// factorization of an earlier step is reused while the quadratic's scales are within
    /// [`IMPLICIT_REUSE_SCALE`] of its own (except for the steps of the backoff after such
    /// a reuse failed, [`REUSE_BACKOFF_MAX`]), and every factorization is kept while the steps
    /// contract by at least [`IMPLICIT_RATE`] per iteration; a slower contraction
    /// refactorizes at the current iterate. Converged when a step, or the error it leaves at
    /// the measured rate, is below `tolerance` (positions relative to R, twists in rad times
    /// `twist_weight`). Fails on an indefinite
    /// iteration matrix (the step is too long for the snap's instability; the caller
    /// descends instead) or when `max_iterations` pass.
    pub fn implicit_newton(
        &mut self,
        state: &mut RodState,
        scales: (Real, Real),
        tolerance: Real,
        twist_weight: Real,
        max_iterations: usize,
    ) -> Result<ImplicitReport, SolveError> {
        let free = self.model.free_range();
        let close = |a: Real, b: Real| (a / b - 1.0).abs() <= IMPLICIT_REUSE_SCALE;
        let mut factored = self
            .implicit_factor
            .is_some_and(|(w, d)| close(w, scales.0) && (d == scales.1 || close(d, scales.1)));
        if factored && self.reuse_skip > 0 {
            self.reuse_skip -= 1;
            factored = false;
        }
        // Whether the factorization in use is one carried over from an earlier step.
        let mut carried = factored;
        let mut report = ImplicitReport::default();
        let mut last = Real::INFINITY;
        for it in 0..max_iterations {
            if factored {
                self.evaluate(state, Level::Gradient);
            } else {
                self.evaluate(state, Level::Hessian);
                let negative = self.factor(0.0);
                if negative > 0 {
                    return Err(SolveError::Indefinite {
                        negative,
                        iteration: it,
                    });
                }
                self.implicit_factor = Some(scales);
                factored = true;
                report.factorizations += 1;
                last = Real::INFINITY;
            }
            if !self.objective().is_finite() {
                return Err(SolveError::NonFinite { what: "energy" });
            }
            self.newton_step();
            let size = self.weighted_size(&self.step, twist_weight);
            if !size.is_finite() {
                return Err(SolveError::NonFinite { what: "Newton step" });
            }
            let rate = size / last;
            if rate > IMPLICIT_RATE {
                // Too slow a contraction for this factorization: a fresh one here.
                factored = false;
                if carried {
                    self.reuse_backoff = (2 * self.reuse_backoff).clamp(1, REUSE_BACKOFF_MAX);
                    self.reuse_skip = self.reuse_backoff;
                    carried = false;
                }
                continue;
            }
            for (q, s) in state.q[free.clone()].iter_mut().zip(&self.step) {
                *q += s;
            }
            report.iterations = it + 1;
            // (rate is 0 at a factorization's first step: no measured rate yet.)
            if size < tolerance || (rate > 0.0 && rate < 1.0 && size * rate / (1.0 - rate) < tolerance) {
                if carried {
                    self.reuse_backoff = 0;
                }
                return Ok(report);
            }
            last = size;
        }
        Err(SolveError::MaxIterations {
            iterations: max_iterations,
            step: last,
        })
    }

    /// `(H + W + D)⁻¹ W e` for a free-DOF vector `e`, with the factorization at hand (of an
    /// implicit step's iteration matrix) and the weights `W` of the quadratic set; `e`
    /// unchanged without a quadratic.
    pub fn filter_error(&mut self, e: &mut [Real]) {
        let Some(quad) = &self.quadratic else {
            return;
        };
        for (x, w) in e.iter_mut().zip(&quad.weight) {
            *x *= w;
        }
        self.ldlt.solve_in_place(e);
        self.stats.solves += 1;
    }

    /// Ensures the factorization is the unshifted free Hessian of `state`; returns the
    /// number of negative eigenvalues.
    pub fn stability(&mut self, state: &mut RodState) -> usize {
        if !self.factor_current || self.factored_q != state.q {
            self.evaluate(state, Level::Hessian);
            self.factor(0.0);
            self.mark_factored(state);
        }
        self.ldlt.negative_pivots()
    }

    /// The lowest eigenvalue `lambda` (1/s²) of `H v = lambda M v` on the free DOFs at
    /// `state`, and its eigenvector (M-normalised), by shifted inverse iteration.
    pub fn lowest_mode(&mut self, state: &mut RodState) -> (Real, Vec<Real>) {
        let lambda = self.lowest_eigenvalue(state);
        (lambda, self.eigvec.clone())
    }

    /// The mode of the last [`Solver::lowest_eigenvalue`] (M-normalised, free DOFs).
    pub fn last_lowest_mode(&self) -> &[Real] {
        &self.eigvec
    }

    /// The lowest eigenvalue of [`Solver::lowest_mode`] alone (its mode stays with the
    /// solver as the next call's start): without allocating.
    pub fn lowest_eigenvalue(&mut self, state: &mut RodState) -> Real {
        let neg = self.stability(state);
        let nf = self.mass_free.len();
        let scale = self.model.a2
            / (self.model.ribbon.density * self.model.ribbon.area() * self.model.ribbon.arch_radius.powi(4));
        // Shift below the lowest eigenvalue when the matrix is indefinite.
        let mut sigma = 0.0;
        if neg > 0 {
            self.evaluate(state, Level::Hessian);
            sigma = -scale;
            while self.factor(-sigma) > 0 {
                sigma *= 4.0;
            }
        }
        // A start with a component along every mode. The warm start from the last call
        // alone will not do: along a mirror-symmetric stage path the Hessian commutes with
        // the mirror, its modes are even or odd, and inverse iteration keeps the parity of
        // its start, so a mode of the other parity that becomes the softest (the fold near
        // the cusp) would never be found. A seed of both parities, at 1e-2 of the warm
        // start, grows by the eigenvalue ratio per iteration once it is the softest, and its
        // share changes the Rayleigh quotient by 1e-4 relative, well above the stopping test.
        if self.eigvec.len() != nf {
            self.eigvec.clone_from(&self.seed);
        } else {
            let scale = 1e-2 * mass_norm(&self.eigvec, &self.mass_free) / self.seed_norm;
            for (x, s) in self.eigvec.iter_mut().zip(&self.seed) {
                *x += scale * s;
            }
        }
        let mut v = std::mem::take(&mut self.eigvec);
        let mut w = std::mem::take(&mut self.eigvec2);
        let mut y = std::mem::take(&mut self.work);
        let mut z = std::mem::take(&mut self.work2);
        y.resize(nf, 0.0);
        z.resize(nf, 0.0);
        let mut lambda = 0.0;
        // Subspace iteration on two vectors with a Rayleigh–Ritz step: the two lowest modes of
        // the arch lie within 0.04–3 % of each other over much of the stable branch, where a
        // single vector's inverse iteration contracts by their ratio (0.9996 at 64°) and its
        // successive estimates stop moving long before they reach the lowest (they stopped on
        // either mode, by the warm start: 2.3–2.7 % apart at 37°, `tests/snap.rs`). A block of two
        // contracts by the third mode's ratio instead. The Rayleigh quotient's error is the
        // square of the vector's: LOWEST_MODE_TOLERANCE is ample for an estimate.
        for it in 0..LOWEST_MODE_ITERATIONS {
            // X = [v w], M-orthonormal.
            let nv = mass_norm(&v, &self.mass_free);
            if !nv.is_finite() || nv == 0.0 {
                break;
            }
            v.iter_mut().for_each(|x| *x /= nv);
            let c = mass_dot(&v, &w, &self.mass_free);
            for k in 0..nf {
                w[k] -= c * v[k];
            }
            let nw = mass_norm(&w, &self.mass_free);
            let two = nw.is_finite() && nw > 1e-12;
            if two {
                w.iter_mut().for_each(|x| *x /= nw);
            }
            // Y = (H - sigma M)⁻¹ M X.
            for k in 0..nf {
                y[k] = self.mass_free[k] * v[k];
                z[k] = self.mass_free[k] * w[k];
            }
            if two {
                self.ldlt.solve_pair_in_place(&mut y, &mut z);
                self.stats.solves += 2;
            } else {
                self.ldlt.solve_in_place(&mut y);
                self.stats.solves += 1;
            }
            let g11 = mass_dot(&v, &y, &self.mass_free);
            // Rayleigh–Ritz for the inverse, Xᵀ M (H - sigma M)⁻¹ M X = Xᵀ M Y: its largest
            // eigenvalue mu is the lowest Ritz value's 1 / (lambda - sigma), from below, so
            // lambda from above.
            let (mu, cs, sn) = if two {
                let g12 = mass_dot(&v, &z, &self.mass_free);
                let g22 = mass_dot(&w, &z, &self.mass_free);
                let half = 0.5 * (g11 - g22);
                let root = half.hypot(g12);
                let mu = 0.5 * (g11 + g22) + root;
                let (p, q) = if root == 0.0 {
                    (1.0, 0.0)
                } else if half >= 0.0 {
                    (mu - g22, g12)
                } else {
                    (g12, mu - g11)
                };
                let n = p.hypot(q);
                (mu, p / n, q / n)
            } else {
                (g11, 1.0, 0.0)
            };
            if !(mu.is_finite() && mu != 0.0) {
                break;
            }
            for k in 0..nf {
                v[k] = cs * y[k] + sn * z[k];
                w[k] = -sn * y[k] + cs * z[k];
            }
            let new = sigma + 1.0 / mu;
            let done =
                it > 1 && (new - lambda).abs() <= LOWEST_MODE_TOLERANCE * new.abs().max(LOWEST_MODE_TOLERANCE * scale);
            lambda = new;
            if done {
                break;
            }
        }
        // The returned mode M-normalised.
        let nv = mass_norm(&v, &self.mass_free);
        if nv.is_finite() && nv > 0.0 {
            v.iter_mut().for_each(|x| *x /= nv);
        }
        if neg > 0 {
            // Restore the unshifted factorization.
            self.factor(0.0);
            self.mark_factored(state);
        }
        self.eigvec = v;
        self.eigvec2 = w;
        self.work = y;
        self.work2 = z;
        lambda
    }

    /// The tangent `dq_free / dt` of the equilibrium branch when the stage angles move by
    /// `dphi` per unit of `t`, from the current factorization (`state` must be solved).
    pub fn tangent(&mut self, state: &mut RodState, dphi: [Real; 2]) -> Vec<Real> {
        let mut dq = Vec::new();
        self.tangent_into(state, dphi, &mut dq);
        dq
    }

    /// [`Solver::tangent`] into `out` (without allocating once it has the size).
    pub fn tangent_into(&mut self, state: &mut RodState, dphi: [Real; 2], out: &mut Vec<Real>) {
        self.stability(state);
        self.tangent_from_factorization(dphi, out);
    }

    /// The tangent for a predictor, into `out`: from the factorization at hand when it is of
    /// a point within one converged Newton step of `state`, else as [`Solver::tangent`].
    fn predictor_tangent_into(&mut self, state: &mut RodState, dphi: [Real; 2], out: &mut Vec<Real>) {
        let usable =
            (self.factor_current && self.factored_q == state.q) || (self.approx_valid && self.approx_q == state.q);
        if !usable {
            self.stability(state);
        }
        self.tangent_from_factorization(dphi, out);
    }

    /// The tangent from the factorization at hand, into `rhs`.
    fn tangent_from_factorization(&mut self, dphi: [Real; 2], rhs: &mut Vec<Real>) {
        // theta_i = -phi_i, so dg_free = H_fc dtheta_c = -H_fc dphi.
        rhs.clear();
        rhs.extend(self.clamp_columns.iter().map(|c| c[0] * dphi[0] + c[1] * dphi[1]));
        self.ldlt.solve_in_place(rhs);
        self.stats.solves += 1;
    }

    /// Linear response at `state`: `(dy0/dt, dtau_left/dt)` along the tangent for `dphi`.
    pub fn linear_response(&mut self, state: &mut RodState, dphi: [Real; 2]) -> (Real, Real) {
        let dq = self.tangent(state, dphi);
        let lo = self.model.free_range().start;
        let n = self.model.segments;
        let y_of = |k: usize| dq[crate::rod::position_index(k, 1) - lo];
        let dy0 = if n % 2 == 0 {
            0.5 * (y_of(n / 2) + y_of(n / 2 + 1))
        } else {
            y_of(n.div_ceil(2))
        };
        // tau_left = -g[theta_0]; d tau = -(H[theta_0, free] dq + H[theta_0, theta_0] dtheta_0).
        let mut dg = -self.clamp_diagonal * dphi[0];
        for (c, d) in self.clamp_columns.iter().zip(&dq) {
            dg += c[0] * d;
        }
        (dy0, -dg)
    }

    /// One continuation step from the equilibrium `state` to stage angles
    /// `state.stage + t dir`: a tangent predictor, with a quadratic term fitted to
    /// `previous` (the free DOFs of the equilibrium a path distance before, if known), and a
    /// shifted Newton corrector bounded in distance and iterations, so that it stays on the
    /// followed branch. The result is a stable equilibrium.
    pub fn track(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t: Real,
        previous: Option<(&[Real], Real)>,
    ) -> Result<RodState, SolveError> {
        self.track_with_report(state, dir, t, previous, None).map(|(s, _)| s)
    }

    /// [`Solver::track`], with what the corrector did, and besides `previous` the
    /// equilibrium before it, if known (`older`: its free DOFs and the path distance from it
    /// to `previous`): the predictor is then the cubic tangent at `state` through both, whose
    /// error is `O(t⁴)` where the quadratic's is `O(t³)`. Along the default sweep (0.5°
    /// steps) its corrections stay below [`FACTOR_REUSE_DISTANCE`] more often, so that the
    /// corrector's one factorization serves the step's inertia and lowest mode too: 1.72
    /// Hessians a step against 2.15 (`examples/descent_work`).
    pub fn track_with_report(
        &mut self,
        state: &mut RodState,
        dir: [Real; 2],
        t: Real,
        previous: Option<(&[Real], Real)>,
        older: Option<(&[Real], Real)>,
    ) -> Result<(RodState, TrackReport), SolveError> {
        let mut tangent = std::mem::take(&mut *self.tangent_buf);
        self.predictor_tangent_into(state, dir, &mut tangent);
        let mut trial = match self.spare.take() {
            Some(mut spare) => {
                spare.clone_from(state);
                spare
            }
            None => state.clone(),
        };
        self.advance(&mut trial, &tangent, t);
        let free = self.model.free_range();
        // Extrapolating far beyond the previous step would amplify its error.
        if let Some((q_prev, a)) = previous.filter(|(_, tp)| t <= 4.0 * tp) {
            let q = &mut trial.q[free.clone()];
            let start = state.q[free.clone()].iter().zip(&tangent);
            // The cubic only on intervals of comparable length: through two points much
            // closer together than the previous step (a sliver of a stage stop), its terms
            // would be a difference quotient amplifying their errors.
            match older.filter(|(_, to)| 4.0 * to >= a) {
                Some((q_old, to)) => {
                    // q(s) = q + s q' + c2 s² + c3 s³ through q(-a) = q_prev, q(-b) = q_old.
                    let b = a + to;
                    let det = a * a * b * b * (a - b);
                    for ((q, (qp, qo)), (q0, d)) in q.iter_mut().zip(q_prev.iter().zip(q_old)).zip(start) {
                        let (ra, rb) = (qp - q0 + a * d, qo - q0 + b * d);
                        let c2 = (a * a * a * rb - b * b * b * ra) / det;
                        let c3 = (a * a * rb - b * b * ra) / det;
                        *q += c2 * t * t + c3 * t * t * t;
                    }
                }
                None => {
                    // q(s) = q + s q' + c s², with q(-a) = q_prev.
                    let scale = (t / a).powi(2);
                    for ((q, qp), (q0, d)) in q.iter_mut().zip(q_prev).zip(start) {
                        *q += scale * (qp - q0 + a * d);
                    }
                }
            }
        }
        let stage = [state.stage[0] + t * dir[0], state.stage[1] + t * dir[1]];
        trial.set_stage(&self.model, stage);
        // The corrector fixes an O(t³) (the cubic's: O(t⁴)) error of the predictor; a jump
        // to another branch moves O(1). Allow a few predictor steps, and at least 1e-2. A
        // correction converges in a few Newton steps; sliding along a valley for more means
        // the followed equilibrium is gone.
        let max_travel = (4.0 * self.size_of(&tangent) * t).max(1e-2);
        *self.tangent_buf = tangent;
        let mut predicted = std::mem::take(&mut *self.predicted_q);
        predicted.clone_from(&trial.q);
        let result = self.descend_within(&mut trial, max_travel, continuation::CORRECTOR_ITERATIONS);
        let report = match result {
            Ok(report) => TrackReport {
                iterations: report.iterations,
                correction: self.distance_q(&trial.q, &predicted),
                movement: self.distance(&trial, state),
            },
            Err(e) => {
                *self.predicted_q = predicted;
                *self.spare = Some(trial);
                return Err(e);
            }
        };
        *self.predicted_q = predicted;
        Ok((trial, report))
    }

    /// Moves `state` along `mode` by `distance` (its largest component, relative to R and in
    /// rad), in the direction in which the energy falls at `state`.
    pub fn nudge_downhill(&mut self, state: &mut RodState, mode: &[Real], distance: Real) {
        self.evaluate(state, Level::Gradient);
        let free = self.model.free_range();
        let slope: Real = mode.iter().zip(&self.eval.grad[free]).map(|(v, g)| v * g).sum();
        let size = self.size_of(mode).max(Real::MIN_POSITIVE);
        self.advance(state, mode, -slope.signum() * distance / size);
    }

    /// Moves the free DOFs of `state` by `t * dq`.
    pub fn advance(&self, state: &mut RodState, dq: &[Real], t: Real) {
        let free = self.model.free_range();
        for (q, d) in state.q[free].iter_mut().zip(dq) {
            *q += t * d;
        }
    }

    /// Relative size of a free-DOF vector (positions over `R`, twists in rad).
    pub fn size_of(&self, dq: &[Real]) -> Real {
        self.step_size(dq)
    }

    /// The free-DOF mass metric.
    pub fn mass_free(&self) -> &[Real] {
        &self.mass_free
    }

    /// The full mass metric.
    pub fn mass(&self) -> &[Real] {
        &self.mass
    }
}
