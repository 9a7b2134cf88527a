//! Time integration of the rod: implicit Euler, BDF2 (fixed or adaptive, error-controlled
//! steps), Newmark's average-acceleration rule, and symplectic Euler, with drag and
//! Kelvin–Voigt damping and prescribed stage motion.
//!
//! ## Equations
//! `M qddot + D(q) qdot + dE/dq = 0` on the free DOFs, with the lumped mass `M`
//! ([`crate::rod::RodModel::mass_diagonal`]: `rho w h l` per node, `rho (w² + h²) w h l / 12`
//! per edge twist) and the damping `D = gamma l I` (isotropic drag per unit length on the node
//! positions) `+ eta G(q)` (Kelvin–Voigt: `G` the Gauss–Newton part of the elastic Hessian, so
//! that the viscous stress is `eta` times the elastic stiffness times the strain rate;
//! [`crate::rod::energy::viscous_matrix`]). The clamped DOFs follow the stages.
//!
//! ## Integrators
//! The implicit steps are minimizations of an incremental potential, solved by modified
//! Newton on the banded system `W + D' + H` ([`crate::solver::Solver::implicit_newton`]:
//! the factorization kept across iterations and steps while it contracts), with the static
//! solver's shifted Newton ([`crate::solver::Solver::descend_within`]) as the fallback:
//!
//! - implicit Euler (the DisMech baseline):
//!   `min E(q) + |q - q_n - dt v_n|²_M / (2 dt²) + |q - q_n|²_D / (2 dt)`, then
//!   `v = (q - q_n)/dt`. First order, strongly dissipative at large `dt`.
//! - BDF2, the second-order method of choice:
//!   `min E(q) + 9 |q - q̂|²_M / (8 dt²) + 3 |q - c|²_D / (4 dt)` with
//!   `c = (4 q_n - q_{n-1})/3`, `q̂ = c + 2 dt (4 v_n - v_{n-1})/9`, then
//!   `v = (3 q - 4 q_n + q_{n-1})/(2 dt)`. Second order, A-stable, and L-stable: it damps the
//!   unresolved axial and twist modes (periods of microseconds) completely while damping a
//!   resolved mode of angular frequency `omega` only at order `(omega dt)⁴` per step. With
//!   changing steps its coefficients follow the step ratio `w = dt / dt_prev`
//!   (`h v = a0 q + a1 q_n + a2 q_{n-1}`, `a0 = (1 + 2w)/(1 + w)`, `a1 = -(1 + w)`,
//!   `a2 = w²/(1 + w)`, and likewise for the acceleration); a motion's first step, or one
//!   after a growth beyond 2.4, is a BDF1 (implicit Euler) step.
//! - Newmark, `beta = 1/4`, `gamma = 1/2` (the trapezoidal rule):
//!   `min E(q) + 2 |q - q_n - dt v_n - dt² a_n/4|²_M / dt² + |q - q_n|²_D / dt - (D v_n)·q`,
//!   then `a = 4 (q - q_n - dt v_n)/dt² - a_n`, `v = v_n + dt (a_n + a)/2`. Second order and
//!   free of numerical damping (exact energy on linear problems), but it leaves the stiff
//!   unresolved modes undamped, and through a snap the geometric coupling pumps energy
//!   into them until the step fails: kept to show that failure, not for use. (Implicit
//!   midpoint shares it and needs a non-symmetric solve.)
//! - symplectic Euler (the explicit reference, as in explicit Cosserat-rod codes):
//!   `v = v_n + dt M⁻¹ F(q_n, v_n)`, `q = q_n + dt v`. Conditionally stable: beyond its limit
//!   the energy grows without bound, which is detected and reported as an error.
//!
//! The reference frames are moved at every step (time-parallel transport, Bergou et al.
//! 2010). A failed fixed implicit step is retried as two half steps, up to
//! [`MAX_HALVINGS`] times, and every retry is counted.
//!
//! ## Adaptive steps
//! [`Dynamics::advance_adaptive`] chooses each step to keep the local error below
//! [`StepControl::tolerance`]: the error is estimated from the distance to the Taylor
//! predictor, filtered through the step's iteration matrix (Shampine), measured on the node
//! positions ([`error_norm`]); rejected steps are retried shorter, failed ones halved, and
//! the next step follows the usual `(tolerance / error)^(1/(p+1))` rule (docs/dynamics.md, "The
//! dynamics").
//!
//! ## References
//! - E. Hairer and G. Wanner, "Solving Ordinary Differential Equations II", 2nd ed., 1996
//!   (variable-step BDF, error filtering, step control).
//! - M. Bergou et al., "Discrete Viscous Threads", SIGGRAPH 2010.
//! - N. M. Newmark, "A method of computation for structural dynamics", 1959.

pub mod hybrid;
pub mod stage;

use crate::Real;
use crate::config::DampingParams;
use crate::linalg::BandMatrix;
use crate::rod::energy::{Level, viscous_matrix};
use crate::rod::{RodModel, RodState};
use crate::scratch::Scratch;
use crate::solver::{Quadratic, SolveError, Solver};
use thiserror::Error;

/// Newton tolerance of an implicit step (relative to R, rad).
pub const IMPLICIT_TOLERANCE: Real = 1e-13;

/// Most Newton iterations of one implicit step.
pub const IMPLICIT_ITERATIONS: usize = 60;

/// How many times a failing implicit step is halved before the step fails.
pub const MAX_HALVINGS: usize = 8;

pub use crate::config::Integrator;

/// The explicit integrator's stability limit on `model`: the time sound takes along one
/// segment, `l / v_s` (s).
pub fn explicit_limit(model: &RodModel) -> Real {
    model.rest_length / model.ribbon.sound_speed()
}

/// The share of [`explicit_limit`] the explicit integrator steps at when no step is given
/// (10 % below the limit: the limit itself is the edge of stability).
pub const EXPLICIT_SHARE: Real = 0.9;

/// The dynamic state: the rod, velocities and accelerations of all DOFs, time.
#[derive(Debug, Clone, PartialEq)]
pub struct DynState {
    /// Configuration and reference frames.
    pub rod: RodState,
    /// Velocities (m/s, rad/s), interleaved like the DOFs.
    pub v: Vec<Real>,
    /// Accelerations (m/s², rad/s²); Newmark's memory.
    pub a: Vec<Real>,
    /// Time (s).
    pub time: Real,
    /// The free DOFs and velocities one step back, and that step (BDF2's memory).
    pub previous: Option<Previous>,
}

/// One step of history for BDF2.
#[derive(Debug, Clone, PartialEq)]
pub struct Previous {
    /// Free DOFs.
    pub q: Vec<Real>,
    /// Free velocities.
    pub v: Vec<Real>,
    /// The step from there (s).
    pub dt: Real,
    /// That step's solution minus its Taylor predictor, `C h³ q⁽³⁾` to leading order:
    /// scaled by the cube of the step ratio it corrects the next step's predictor.
    pub defect: Vec<Real>,
}

impl DynState {
    /// `rod` at rest at time `time`.
    pub fn at_rest(rod: RodState, time: Real) -> Self {
        let n = rod.q.len();
        Self {
            rod,
            v: vec![0.0; n],
            a: vec![0.0; n],
            time,
            previous: None,
        }
    }

    /// Kinetic energy of the free DOFs (J), with the mass metric `mass` of all DOFs
    /// ([`crate::solver::Solver::mass`]).
    pub fn kinetic_energy_with(&self, model: &RodModel, mass: &[Real]) -> Real {
        model.free_range().map(|k| 0.5 * mass[k] * self.v[k] * self.v[k]).sum()
    }

    /// Kinetic energy of the free DOFs (J).
    pub fn kinetic_energy(&self, model: &RodModel) -> Real {
        self.kinetic_energy_with(model, &model.mass_diagonal())
    }
}

/// Why a time step failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DynamicsError {
    /// An implicit step did not converge even after halving.
    #[error("time step failed at t = {time:.6e} s after {retries} halvings (dt down to {dt:.3e} s): {source}")]
    StepFailed {
        /// Time at the start of the step (s).
        time: Real,
        /// The smallest step tried (s).
        dt: Real,
        /// Halvings tried.
        retries: usize,
        /// The last solver error.
        source: SolveError,
    },
    /// The explicit integrator's energy grew beyond its bound: `dt` is above the
    /// stability limit.
    #[error(
        "explicit integration unstable at t = {time:.6e} s with dt = {dt:.3e} s: energy {energy:.4e} J exceeds its bound {bound:.4e} J (dt above the stability limit)"
    )]
    Unstable {
        /// Time (s).
        time: Real,
        /// Time step (s).
        dt: Real,
        /// Total energy (J).
        energy: Real,
        /// Initial energy plus the stages' work plus the allowance (J).
        bound: Real,
    },
    /// A non-finite number appeared in the state.
    #[error("non-finite state at t = {time:.6e} s")]
    NonFinite {
        /// Time (s).
        time: Real,
    },
}

/// Work of one step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    /// Newton iterations (implicit) over all attempts.
    pub newton_iterations: usize,
    /// Factorizations of the iteration matrix over all attempts.
    pub factorizations: usize,
    /// Attempts whose Newton iteration failed, retried with half the step.
    pub retries: usize,
    /// Attempts whose error estimate exceeded the tolerance, retried shorter (adaptive).
    pub rejected: usize,
    /// Length of the accepted step (s).
    pub dt: Real,
}

/// The step-size control of the implicit integrators (`dynamics.adaptive`,
/// `dynamics.tolerance`, `dynamics.dt`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepControl {
    /// Whether steps adapt to the estimated local error; otherwise each is `max_dt`.
    pub adaptive: bool,
    /// The local error allowed per step, relative to R: the largest error of a node
    /// position after one step ([`error_norm`]).
    pub tolerance: Real,
    /// The longest step (s).
    pub max_dt: Real,
}

impl StepControl {
    /// Every step `dt` (s).
    pub fn fixed(dt: Real) -> Self {
        Self {
            adaptive: false,
            tolerance: DEFAULT_TOLERANCE,
            max_dt: dt,
        }
    }
}

/// The default `dynamics.tolerance`.
pub const DEFAULT_TOLERANCE: Real = 1e-4;

/// Share of the local-error tolerance to which an adaptive step's Newton iteration is
/// converged: its error then adds at most a tenth to the step's (a hundredth cost 20 % more
/// Newton iterations in `ribbon-sim run --to-deg 150 --rate 180`, for nothing measurable).
pub const NEWTON_SHARE: Real = 1e-1;

/// Safety factor of the step-size controller.
const SAFETY: Real = 0.9;
/// Most growth of the step from one step to the next (variable-step BDF2 is zero-stable
/// for ratios below 1 + sqrt 2).
const MAX_GROWTH: Real = 2.0;
/// Least shrinking factor after a rejected step.
const MIN_SHRINK: Real = 0.2;
/// A proposed growth below this keeps the step (its factorization stays reusable).
const KEEP_BAND: Real = 1.2;
/// The first step of a motion, relative to the longest step.
const FIRST_STEP: Real = 1.0 / 16.0;
/// Shortest adaptive step relative to the longest, below which the step fails.
const MIN_STEP: Real = 1e-7;

/// The size of a free-DOF error vector: the largest error of a node position, relative
/// to R. The twists are left out: their modes are the stiffest per unit of inertia (the
/// highest twist mode's period is about 0.3 ms at N = 50, a fortieth of t_b), a snap sets
/// them ringing, and resolving that ringing would hold the steps to microseconds for the
/// rest of the motion, while the centerline does not see it. BDF2 damps the unresolved
/// ones to their slaved values, as every fixed step beyond their period does.
pub fn error_norm(model: &RodModel, e: &[Real]) -> Real {
    let lo = model.free_range().start;
    e.iter()
        .enumerate()
        .filter(|(k, _)| !crate::rod::is_twist(lo + k))
        .map(|(_, x)| x.abs())
        .fold(0.0, Real::max)
        / model.ribbon.arch_radius
}

/// Where the stages are during a stretch of time: linear from `from` at `t0` to `to` at
/// `t1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StagePath {
    /// Start time (s).
    pub t0: Real,
    /// End time (s).
    pub t1: Real,
    /// Stage angles at `t0` (rad).
    pub from: [Real; 2],
    /// Stage angles at `t1` (rad).
    pub to: [Real; 2],
}

impl StagePath {
    /// The stage angles at `t` (clamped to the path's ends).
    pub fn at(&self, t: Real) -> [Real; 2] {
        if t >= self.t1 || self.t1 <= self.t0 {
            return self.to;
        }
        let f = ((t - self.t0) / (self.t1 - self.t0)).max(0.0);
        [
            self.from[0] + f * (self.to[0] - self.from[0]),
            self.from[1] + f * (self.to[1] - self.from[1]),
        ]
    }
}

/// The rule of one implicit step, as `min E(q) + ½ w |q - target|²_M + ½ d |q - centre|²_D
/// - linear · q`, with how the velocity and acceleration follow from `q`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rule {
    /// Implicit Euler (BDF1).
    Bdf1,
    /// Variable-step BDF2 with the step ratio `omega = dt / dt_previous`.
    Bdf2 { omega: Real },
    /// Newmark's average acceleration.
    Newmark,
}

impl Rule {
    /// BDF coefficients `(alpha0, alpha1, alpha2)` of
    /// `h q'(t_{n+1}) ~ alpha0 q_{n+1} + alpha1 q_n + alpha2 q_{n-1}`.
    fn alphas(self) -> (Real, Real, Real) {
        match self {
            Rule::Bdf2 { omega: w } => ((1.0 + 2.0 * w) / (1.0 + w), -(1.0 + w), w * w / (1.0 + w)),
            _ => (1.0, -1.0, 0.0),
        }
    }

    /// The order of the method.
    fn order(self) -> i32 {
        match self {
            Rule::Bdf1 => 1,
            _ => 2,
        }
    }

    /// The local error over the distance between the solution and the Taylor predictor
    /// `q_n + h v_n + h² a_n / 2`, whose own error is `h³ q⁽³⁾ / 6`:
    /// - BDF2: error `C h³ q⁽³⁾`, `C = (1 + w)² / (6 w (1 + 2 w))` (2/9 at constant steps);
    /// - implicit Euler: error `h² q'' / 2`, the distance itself to leading order;
    /// - Newmark (beta = 1/4): error `h³ q⁽³⁾ / 12`, a third of the distance
    ///   `h² |a_{n+1} - a_n| / 4` (Zienkiewicz and Xie's estimate).
    fn error_share(self) -> Real {
        match self {
            Rule::Bdf1 => 1.0,
            Rule::Bdf2 { omega: w } => {
                let c = (1.0 + w) * (1.0 + w) / (6.0 * w * (1.0 + 2.0 * w));
                c / (c + 1.0 / 6.0)
            }
            Rule::Newmark => 1.0 / 3.0,
        }
    }
}

/// How one implicit step is solved.
#[derive(Debug, Clone, Copy)]
struct Attempt {
    /// Newton's tolerance (relative to R, rad).
    newton_tol: Real,
    /// Whether to estimate the local error.
    estimate: bool,
    /// Whether a failed Newton iteration may be finished by the shifted descent.
    descend: bool,
}

/// Buffers of the implicit steps, kept so that a step allocates nothing. Each step fills
/// them before it reads them, so a copy of the dynamics starts them empty
/// ([`Scratch`]: the realtime node's copies of its simulation need not carry them).
#[derive(Debug, Default)]
struct StepWork {
    qn: Vec<Real>,
    vn: Vec<Real>,
    an: Vec<Real>,
    pred: Vec<Real>,
    defect: Vec<Real>,
    trial: Option<RodState>,
    quadratic: Option<Quadratic>,
}

/// Energy bookkeeping of the explicit integrator, to detect instability.
#[derive(Debug, Clone, Copy, PartialEq)]
struct EnergyBudget {
    /// Total energy at the start (J).
    initial: Real,
    /// Work done on the ribbon by the stages since (J), by the trapezoidal rule.
    work: Real,
    /// The last step's stage increments and the stage torques at its start, whose work is
    /// completed with the torques at its end.
    last: Option<([Real; 2], [Real; 2])>,
}

/// Integrates the rod in time.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// The integrator.
    pub integrator: Integrator,
    /// Damping.
    pub damping: DampingParams,
    /// Step-size control of the implicit integrators.
    pub control: StepControl,
    /// The step the controller proposes next (adaptive).
    next_dt: Option<Real>,
    budget: Option<EnergyBudget>,
    damping_matrix: BandMatrix,
    damping_free: BandMatrix,
    drag_free: Vec<Real>,
    work: Scratch<StepWork>,
}

impl Dynamics {
    /// An integrator with damping, at fixed steps (each the `dt` given to [`Dynamics::step`]).
    pub fn new(integrator: Integrator, damping: DampingParams) -> Self {
        Self::with_control(integrator, damping, StepControl::fixed(Real::INFINITY))
    }

    /// An integrator with damping and step-size control.
    pub fn with_control(integrator: Integrator, damping: DampingParams, control: StepControl) -> Self {
        Self {
            integrator,
            damping,
            control,
            next_dt: None,
            budget: None,
            damping_matrix: BandMatrix::zeros(0, 0),
            damping_free: BandMatrix::zeros(0, 0),
            drag_free: Vec::new(),
            work: Scratch::default(),
        }
    }

    /// Whether [`Dynamics::advance_adaptive`] adapts the step: adaptive control and an
    /// implicit integrator (the explicit one is bound by its stability limit instead).
    pub fn adaptive(&self) -> bool {
        self.control.adaptive && self.integrator != Integrator::Symplectic
    }

    /// The step the controller proposes next (s), or `None` before the first step of a
    /// motion.
    pub fn proposed_dt(&self) -> Option<Real> {
        self.next_dt
    }

    /// Forgets the explicit integrator's energy reference and the step size (after the
    /// state was replaced: a new motion starts).
    pub fn reset_budget(&mut self) {
        self.budget = None;
        self.next_dt = None;
    }

    /// Advances `state` by `dt` (s) with the stages moving linearly to `stage_end`.
    pub fn step(
        &mut self,
        solver: &mut Solver,
        state: &mut DynState,
        stage_end: [Real; 2],
        dt: Real,
    ) -> Result<StepStats, DynamicsError> {
        let mut stats = StepStats {
            dt,
            ..StepStats::default()
        };
        match self.integrator {
            Integrator::Symplectic => self.explicit_step(solver, state, stage_end, dt)?,
            _ => self.implicit_with_retries(solver, state, stage_end, dt, 0, &mut stats)?,
        }
        if state.rod.q.iter().chain(&state.v).any(|x| !x.is_finite()) {
            return Err(DynamicsError::NonFinite { time: state.time });
        }
        Ok(stats)
    }

    /// One accepted adaptive step along `path`, ending at `t_end` at the latest (s): the
    /// controller's step, shortened to land on `t_end` (or split in two equal steps when
    /// it would leave a sliver). A step whose error estimate exceeds the tolerance is
    /// retried shorter, one whose Newton iteration fails is retried with half the step;
    /// both are counted. The next step is proposed from the accepted one's error:
    /// `h (tolerance / error)^(1/(p+1))`, with a safety factor, at most doubled, and kept
    /// when the growth would be small (its factorization stays reusable). With fixed steps
    /// or the explicit integrator this is one step of `min(dt, t_end - t)`.
    pub fn advance_adaptive(
        &mut self,
        solver: &mut Solver,
        state: &mut DynState,
        path: &StagePath,
        t_end: Real,
    ) -> Result<StepStats, DynamicsError> {
        let max_dt = self.control.max_dt;
        let remaining = t_end - state.time;
        if !self.adaptive() {
            let h = remaining.min(max_dt);
            return self.step(solver, state, path.at(state.time + h), h);
        }
        if self.next_dt.is_none() && state.previous.is_none() {
            self.consistent_acceleration(solver, state);
        }
        let proposed = self.next_dt.unwrap_or(FIRST_STEP * max_dt).min(max_dt);
        let mut h = if remaining <= proposed * (1.0 + 1e-9) {
            remaining
        } else if remaining < 2.0 * proposed {
            0.5 * remaining
        } else {
            proposed
        };
        let clipped = h < proposed;
        let tolerance = self.control.tolerance;
        let newton_tol = (NEWTON_SHARE * tolerance).max(IMPLICIT_TOLERANCE);
        let mut stats = StepStats::default();
        loop {
            let stage = path.at(state.time + h);
            // After three failed Newton iterations in a row the shifted descent may finish the
            // step instead (it finds a minimum of the incremental potential from anywhere).
            let descend = stats.retries >= 3;
            match self.implicit_attempt(
                solver,
                state,
                stage,
                h,
                Attempt {
                    newton_tol,
                    estimate: true,
                    descend,
                },
            ) {
                Ok((iterations, factorizations, error, rule)) => {
                    stats.newton_iterations += iterations;
                    stats.factorizations += factorizations;
                    let ratio = error / tolerance;
                    let grow = SAFETY * ratio.max(1e-10).powf(-1.0 / (rule.order() + 1) as Real);
                    if ratio <= 1.0 {
                        self.commit(solver, state, stage, h, rule);
                        let factor = if grow < 1.0 {
                            grow.max(MIN_SHRINK)
                        } else if grow < KEEP_BAND {
                            1.0
                        } else {
                            grow.min(MAX_GROWTH)
                        };
                        // After a rejection or a failed Newton iteration the step does not grow
                        // (Hairer and Wanner's rule: it would only fail again); a step cut
                        // short to land on t_end says nothing against the longer one proposed
                        // before it.
                        let base = if stats.rejected + stats.retries > 0 {
                            h * factor.min(1.0)
                        } else if clipped && factor >= 1.0 {
                            proposed.max(h * factor)
                        } else {
                            h * factor
                        };
                        self.next_dt = Some(base.min(max_dt).min(MAX_GROWTH * h));
                        stats.dt = h;
                        break;
                    }
                    stats.rejected += 1;
                    h *= grow.clamp(MIN_SHRINK, SAFETY);
                }
                Err(_) => {
                    stats.retries += 1;
                    h *= 0.5;
                }
            }
            if h < MIN_STEP * max_dt {
                return Err(DynamicsError::StepFailed {
                    time: state.time,
                    dt: h,
                    retries: stats.retries + stats.rejected,
                    source: SolveError::MaxIterations {
                        iterations: stats.newton_iterations,
                        step: h,
                    },
                });
            }
        }
        if state.rod.q.iter().chain(&state.v).any(|x| !x.is_finite()) {
            return Err(DynamicsError::NonFinite { time: state.time });
        }
        Ok(stats)
    }

    /// Sets the free accelerations of `state` to those of its forces,
    /// `M⁻¹ (-dE/dq - D v)`: a motion's first step (implicit Euler, without history) and its
    /// error estimate start from them (a state "at rest" off its equilibrium has them
    /// nonzero).
    fn consistent_acceleration(&mut self, solver: &mut Solver, state: &mut DynState) {
        let free = solver.model.free_range();
        let viscous = self.assemble_damping(solver, &state.rod);
        solver.evaluate(&mut state.rod, Level::Gradient);
        let mut w = std::mem::take(&mut *self.work);
        w.vn.clear();
        w.vn.extend_from_slice(&state.v[free.clone()]);
        w.an.clear();
        w.an.resize(w.vn.len(), 0.0);
        if viscous {
            self.damping_free.mul_vec(&w.vn, &mut w.an);
        }
        let mass = solver.mass_free();
        for (k, f) in free.enumerate() {
            let force = -solver.eval.grad[f] - w.an[k] - self.drag_free[k] * w.vn[k];
            state.a[f] = force / mass[k];
        }
        *self.work = w;
    }

    fn implicit_with_retries(
        &mut self,
        solver: &mut Solver,
        state: &mut DynState,
        stage_end: [Real; 2],
        dt: Real,
        depth: usize,
        stats: &mut StepStats,
    ) -> Result<(), DynamicsError> {
        match self.implicit_attempt(
            solver,
            state,
            stage_end,
            dt,
            Attempt {
                newton_tol: IMPLICIT_TOLERANCE,
                estimate: false,
                descend: true,
            },
        ) {
            Ok((iterations, factorizations, _, rule)) => {
                stats.newton_iterations += iterations;
                stats.factorizations += factorizations;
                self.commit(solver, state, stage_end, dt, rule);
                Ok(())
            }
            Err(source) if depth >= MAX_HALVINGS => Err(DynamicsError::StepFailed {
                time: state.time,
                dt,
                retries: stats.retries,
                source,
            }),
            Err(_) => {
                stats.retries += 1;
                let start = state.rod.stage;
                let mid = [0.5 * (start[0] + stage_end[0]), 0.5 * (start[1] + stage_end[1])];
                self.implicit_with_retries(solver, state, mid, 0.5 * dt, depth + 1, stats)?;
                self.implicit_with_retries(solver, state, stage_end, 0.5 * dt, depth + 1, stats)
            }
        }
    }

    /// The damping at `state` over the free DOFs: the drag into `self.drag_free` (diagonal)
    /// and the Kelvin–Voigt matrix into `self.damping_free`; returns whether there is the
    /// latter.
    fn assemble_damping(&mut self, solver: &mut Solver, state: &RodState) -> bool {
        let model = &solver.model;
        let free = model.free_range();
        let nf = free.len();
        let (gamma, eta) = (self.damping.drag, self.damping.kelvin_voigt);
        self.drag_free.clear();
        self.drag_free.extend(free.clone().map(|k| {
            if crate::rod::is_twist(k) {
                0.0
            } else {
                gamma * model.rest_length
            }
        }));
        if eta == 0.0 {
            return false;
        }
        if self.damping_free.dim() != nf {
            self.damping_free = BandMatrix::zeros(nf, crate::rod::BANDWIDTH);
        }
        if self.damping_matrix.dim() != model.dofs() {
            self.damping_matrix = BandMatrix::zeros(model.dofs(), crate::rod::BANDWIDTH);
        }
        let mut kin = std::mem::take(&mut solver.eval.kin);
        viscous_matrix(model, state, &state.q, eta, &mut kin, &mut self.damping_matrix);
        solver.eval.kin = kin;
        self.damping_matrix
            .principal_block_into(free.start, free.end, &mut self.damping_free);
        true
    }

    /// The rule of a step of `dt` from `state`: BDF2 with the step ratio to the previous
    /// step when there is one (and the ratio keeps it zero-stable), else its first-order
    /// start; Newmark; implicit Euler.
    fn rule(&self, state: &DynState, dt: Real) -> Rule {
        match (self.integrator, &state.previous) {
            (Integrator::Newmark, _) => Rule::Newmark,
            (Integrator::Bdf2, Some(p)) if dt <= 2.4 * p.dt => Rule::Bdf2 { omega: dt / p.dt },
            _ => Rule::Bdf1,
        }
    }

    /// Solves one implicit step of `dt` from `state` to the stages at `stage_end` into
    /// `self.work.trial`, without changing `state`; returns the Newton iterations, the
    /// factorizations, the local-error estimate (relative to R, [`error_norm`]) and the rule
    /// used.
    fn implicit_attempt(
        &mut self,
        solver: &mut Solver,
        state: &DynState,
        stage_end: [Real; 2],
        dt: Real,
        how: Attempt,
    ) -> Result<(usize, usize, Real, Rule), SolveError> {
        let Attempt {
            newton_tol,
            estimate,
            descend,
        } = how;
        // Adaptive steps converge the twists as the material displacement they make (the
        // section's radius of gyration times the angle, relative to R), like the positions;
        // fixed steps keep the stricter radians.
        let twist_weight = if estimate {
            let r = &solver.model.ribbon;
            ((r.width * r.width + r.thickness * r.thickness) / 12.0).sqrt() / r.arch_radius
        } else {
            1.0
        };
        let free = solver.model.free_range();
        let viscous = self.assemble_damping(solver, &state.rod);
        let rule = self.rule(state, dt);
        let mut w = std::mem::take(&mut *self.work);
        w.qn.clear();
        w.qn.extend_from_slice(&state.rod.q[free.clone()]);
        w.vn.clear();
        w.vn.extend_from_slice(&state.v[free.clone()]);
        w.an.clear();
        w.an.extend_from_slice(&state.a[free.clone()]);
        let n = w.qn.len();
        let mut quad = w.quadratic.take().unwrap_or_else(|| Quadratic {
            weight: Vec::new(),
            target: Vec::new(),
            damping_diagonal: Vec::new(),
            damping: None,
            centre: Vec::new(),
            linear: Vec::new(),
        });
        for v in [
            &mut quad.weight,
            &mut quad.target,
            &mut quad.damping_diagonal,
            &mut quad.centre,
            &mut quad.linear,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        let (qn, vn, an) = (&w.qn, &w.vn, &w.an);
        let (wscale, dscale) = match rule {
            Rule::Newmark => {
                if viscous {
                    self.damping_free.mul_vec(vn, &mut quad.linear);
                }
                for k in 0..n {
                    quad.linear[k] += self.drag_free[k] * vn[k];
                    quad.target[k] = qn[k] + dt * vn[k] + 0.25 * dt * dt * an[k];
                    quad.centre[k] = qn[k];
                }
                (4.0 / (dt * dt), 2.0 / dt)
            }
            Rule::Bdf1 | Rule::Bdf2 { .. } => {
                // v = (a0 q + a1 q_n + a2 q_{n-1}) / h = a0 (q - centre) / h, and likewise
                // a = (a0 v + a1 v_n + a2 v_{n-1}) / h = a0² (q - target) / h².
                let (a0, a1, a2) = rule.alphas();
                let history = match rule {
                    Rule::Bdf2 { .. } => state.previous.as_ref(),
                    _ => None,
                };
                for k in 0..n {
                    let (qm, vm) = history.map_or((0.0, 0.0), |p| (p.q[k], p.v[k]));
                    let c = -(a1 * qn[k] + a2 * qm) / a0;
                    quad.centre[k] = c;
                    quad.target[k] = c - dt * (a1 * vn[k] + a2 * vm) / (a0 * a0);
                }
                (a0 * a0 / (dt * dt), a0 / dt)
            }
        };
        let mass = solver.mass_free();
        for k in 0..n {
            quad.weight[k] = mass[k] * wscale;
            quad.damping_diagonal[k] = self.drag_free[k] * dscale;
        }
        quad.damping = if viscous {
            let mut d = quad.damping.take().unwrap_or_else(|| BandMatrix::zeros(0, 0));
            d.clone_from(&self.damping_free);
            d.scale(dscale);
            Some(d)
        } else {
            None
        };
        // Newton starts from the Taylor predictor, the error estimate's reference too.
        w.pred.clear();
        w.pred
            .extend((0..n).map(|k| qn[k] + dt * vn[k] + 0.5 * dt * dt * an[k]));
        let mut trial = w.trial.take().unwrap_or_else(|| state.rod.clone());
        trial.clone_from(&state.rod);
        trial.set_stage(&solver.model, stage_end);
        trial.q[free.clone()].copy_from_slice(&w.pred);
        if let (Rule::Bdf2 { omega }, Some(p)) = (rule, &state.previous)
            && p.defect.len() == n
        {
            let c = omega * omega * omega;
            for (q, d) in trial.q[free.clone()].iter_mut().zip(&p.defect) {
                *q += c * d;
            }
        }
        solver.set_quadratic(Some(quad));
        let mut result = solver
            .implicit_newton(
                &mut trial,
                (wscale, dscale),
                newton_tol,
                twist_weight,
                IMPLICIT_ITERATIONS,
            )
            .map(|r| (r.iterations, r.factorizations));
        // A step across the snap's instability, or too nonlinear for plain Newton: the
        // shifted descent of the incremental potential, from the predictor again. Fixed steps
        // descend at once; an adaptive step retries shorter first (an indefinite iteration
        // matrix means the step is too long to resolve the growth of an instability, whose
        // rate exceeds about a0 / h: the local error's business, not the solver's).
        if result.is_err() && descend {
            trial.clone_from(&state.rod);
            trial.set_stage(&solver.model, stage_end);
            trial.q[free.clone()].copy_from_slice(&w.pred);
            let tolerance = solver.params.tolerance;
            solver.params.tolerance = tolerance.min(newton_tol);
            let before = solver.stats.factorizations;
            result = solver
                .descend_within(&mut trial, Real::INFINITY, IMPLICIT_ITERATIONS)
                .map(|r| (r.iterations, solver.stats.factorizations - before));
            solver.params.tolerance = tolerance;
        }
        // The estimate, filtered through the iteration matrix (Shampine's filter, as in
        // Hairer and Wanner's RADAU5): `(W + D + H)⁻¹ W e` keeps the error of the resolved
        // modes (H small against the inertia W = M a0² / h²) and suppresses that of the stiff
        // axial and twist modes, which the L-stable BDF2 damps to their slaved values
        // whatever the step; unfiltered, the twists' share would hold the step to
        // microseconds through a snap.
        w.defect.clear();
        w.defect
            .extend(free.clone().enumerate().map(|(k, f)| trial.q[f] - w.pred[k]));
        let error = if estimate {
            w.pred.clone_from(&w.defect);
            solver.filter_error(&mut w.pred);
            rule.error_share() * error_norm(&solver.model, &w.pred)
        } else {
            0.0
        };
        w.quadratic = solver.take_quadratic();
        w.trial = Some(trial);
        *self.work = w;
        let (iterations, factorizations) = result?;
        if !error.is_finite() {
            return Err(SolveError::NonFinite { what: "implicit step" });
        }
        Ok((iterations, factorizations, error, rule))
    }

    /// Makes the solved attempt (`self.work.trial`) the new state: velocities and
    /// accelerations by `rule`, the history for BDF2, time.
    fn commit(&mut self, solver: &Solver, state: &mut DynState, stage_end: [Real; 2], dt: Real, rule: Rule) {
        let free = solver.model.free_range();
        let w = &mut *self.work;
        let trial = w.trial.as_mut().expect("an attempt was solved");
        let (qn, vn, an) = (&w.qn, &w.vn, &w.an);
        let (a0, a1, a2) = rule.alphas();
        let history = match rule {
            Rule::Bdf2 { .. } => state.previous.as_ref(),
            _ => None,
        };
        for (k, f) in free.clone().enumerate() {
            let q = trial.q[f];
            let (v, a) = match (rule, history) {
                (Rule::Newmark, _) => {
                    let a = 4.0 / (dt * dt) * (q - qn[k] - dt * vn[k]) - an[k];
                    (vn[k] + 0.5 * dt * (an[k] + a), a)
                }
                (_, Some(p)) => {
                    let v = (a0 * q + a1 * qn[k] + a2 * p.q[k]) / dt;
                    (v, (a0 * v + a1 * vn[k] + a2 * p.v[k]) / dt)
                }
                _ => {
                    let v = (q - qn[k]) / dt;
                    (v, (v - vn[k]) / dt)
                }
            };
            state.v[f] = v;
            state.a[f] = a;
        }
        // The history is the state just left, kept in the buffers of the one before.
        let mut previous = state.previous.take().unwrap_or(Previous {
            q: Vec::new(),
            v: Vec::new(),
            dt,
            defect: Vec::new(),
        });
        previous.q.clone_from(qn);
        previous.v.clone_from(vn);
        previous.dt = dt;
        previous.defect.clone_from(&w.defect);
        state.previous = Some(previous);
        // The clamped twists move with the stages (theta = -phi).
        let [il, ir] = solver.model.clamp_theta_indices();
        let stage_start = state.rod.stage;
        state.v[il] = -(stage_end[0] - stage_start[0]) / dt;
        state.v[ir] = -(stage_end[1] - stage_start[1]) / dt;
        std::mem::swap(&mut state.rod, trial);
        state.time += dt;
    }

    fn explicit_step(
        &mut self,
        solver: &mut Solver,
        state: &mut DynState,
        stage_end: [Real; 2],
        dt: Real,
    ) -> Result<(), DynamicsError> {
        let free = solver.model.free_range();
        let viscous = self.assemble_damping(solver, &state.rod);
        solver.evaluate(&mut state.rod, Level::Gradient);
        let kinetic = state.kinetic_energy_with(&solver.model, solver.mass());
        let energy = solver.eval.energy.total() + kinetic;
        let [il, ir] = solver.model.clamp_theta_indices();
        let stage_start = state.rod.stage;
        // Work of the stages: tau_i dphi_i with tau_i = -dE/dtheta_i averaged over each
        // step (the torque at a step's end is the next step's start).
        let tau = [-solver.eval.grad[il], -solver.eval.grad[ir]];
        let budget = self.budget.get_or_insert(EnergyBudget {
            initial: energy,
            work: 0.0,
            last: None,
        });
        if let Some((dphi, tau0)) = budget.last.take() {
            budget.work += 0.5 * ((tau0[0] + tau[0]) * dphi[0] + (tau0[1] + tau[1]) * dphi[1]);
        }
        // Damping and a stable integrator's O(dt²) energy error stay far inside this
        // allowance; an unstable one leaves it within a few steps of exponential growth.
        let bound = budget.initial
            + budget.work
            + 0.05 * (budget.initial.abs() + budget.work.abs())
            + 1e-6 * solver.model.energy_scale();
        // A NaN energy fails this test too.
        if energy.is_nan() || energy > bound {
            return Err(DynamicsError::Unstable {
                time: state.time,
                dt,
                energy,
                bound,
            });
        }
        budget.last = Some(([stage_end[0] - stage_start[0], stage_end[1] - stage_start[1]], tau));
        let mass = solver.mass_free();
        let vfree = state.v[free.clone()].to_vec();
        let mut damp = vec![0.0; vfree.len()];
        if viscous {
            self.damping_free.mul_vec(&vfree, &mut damp);
        }
        for (d, (g, v)) in damp.iter_mut().zip(self.drag_free.iter().zip(&vfree)) {
            *d += g * v;
        }
        for (k, f) in free.clone().enumerate() {
            let force = -solver.eval.grad[f] - damp[k];
            let a = force / mass[k];
            state.a[f] = a;
            state.v[f] += dt * a;
            state.rod.q[f] += dt * state.v[f];
        }
        state.rod.set_stage(&solver.model, stage_end);
        state.v[il] = -(stage_end[0] - stage_start[0]) / dt;
        state.v[ir] = -(stage_end[1] - stage_start[1]) / dt;
        state.time += dt;
        Ok(())
    }
}
