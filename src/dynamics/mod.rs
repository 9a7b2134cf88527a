//! Time integration of the rod: implicit Euler, Newmark's average-acceleration rule, and
//! symplectic Euler, with drag and Kelvin–Voigt damping and prescribed stage motion.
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
//! The implicit steps are minimizations of an incremental potential, solved with the
//! static solver's shifted Newton ([`crate::solver::Solver::descend_within`]) on the banded
//! system `W + D' + H`:
//!
//! - implicit Euler (the DisMech baseline):
//!   `min E(q) + |q - q_n - dt v_n|²_M / (2 dt²) + |q - q_n|²_D / (2 dt)`, then
//!   `v = (q - q_n)/dt`. First order, strongly dissipative at large `dt`.
//! - BDF2, the second-order method of choice:
//!   `min E(q) + 9 |q - q̂|²_M / (8 dt²) + 3 |q - c|²_D / (4 dt)` with
//!   `c = (4 q_n - q_{n-1})/3`, `q̂ = c + 2 dt (4 v_n - v_{n-1})/9`, then
//!   `v = (3 q - 4 q_n + q_{n-1})/(2 dt)`. Second order, A-stable, and L-stable: it damps the
//!   unresolved axial and twist modes (periods of microseconds) completely while damping a
//!   resolved mode of angular frequency `omega` only at order `(omega dt)⁴` per step. A step
//!   after a change of `dt` is a BDF1 (implicit Euler) step.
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
//! 2010). A failed implicit step is retried as two half steps, up to [`MAX_HALVINGS`]
//! times, and every retry is counted.
//!
//! ## References
//! - M. Bergou et al., "Discrete Viscous Threads", SIGGRAPH 2010.
//! - N. M. Newmark, "A method of computation for structural dynamics", 1959.

pub mod hybrid;
pub mod stage;

use crate::Real;
use crate::linalg::BandMatrix;
use crate::params::DampingParams;
use crate::rod::energy::{Level, viscous_matrix};
use crate::rod::{RodModel, RodState};
use crate::solver::{Quadratic, SolveError, Solver};
use thiserror::Error;

/// Newton tolerance of an implicit step (relative to R, rad).
pub const IMPLICIT_TOLERANCE: Real = 1e-13;

/// Most Newton iterations of one implicit step.
pub const IMPLICIT_ITERATIONS: usize = 60;

/// How many times a failing implicit step is halved before the step fails.
pub const MAX_HALVINGS: usize = 8;

/// A time integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Backward Euler.
    ImplicitEuler,
    /// Second-order backward differences.
    Bdf2,
    /// Newmark average acceleration (trapezoidal).
    Newmark,
    /// Symplectic (semi-implicit) Euler, explicit.
    Symplectic,
}

impl Integrator {
    /// Parses a `dynamics.integrator` value other than `hybrid`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "implicit-euler" => Some(Self::ImplicitEuler),
            "bdf2" => Some(Self::Bdf2),
            "newmark" => Some(Self::Newmark),
            "symplectic" => Some(Self::Symplectic),
            _ => None,
        }
    }

    /// The parameter value naming this integrator.
    pub fn name(self) -> &'static str {
        match self {
            Self::ImplicitEuler => "implicit-euler",
            Self::Bdf2 => "bdf2",
            Self::Newmark => "newmark",
            Self::Symplectic => "symplectic",
        }
    }
}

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
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepStats {
    /// Newton iterations (implicit) over all sub-steps.
    pub newton_iterations: usize,
    /// Halvings of a failed step.
    pub retries: usize,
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
    budget: Option<EnergyBudget>,
    damping_matrix: BandMatrix,
    damping_free: BandMatrix,
    drag_free: Vec<Real>,
}

impl Dynamics {
    /// An integrator with damping.
    pub fn new(integrator: Integrator, damping: DampingParams) -> Self {
        Self {
            integrator,
            damping,
            budget: None,
            damping_matrix: BandMatrix::zeros(0, 0),
            damping_free: BandMatrix::zeros(0, 0),
            drag_free: Vec::new(),
        }
    }

    /// Forgets the explicit integrator's energy reference (after the state was replaced).
    pub fn reset_budget(&mut self) {
        self.budget = None;
    }

    /// Advances `state` by `dt` (s) with the stages moving linearly to `stage_end`.
    pub fn step(
        &mut self,
        solver: &mut Solver,
        state: &mut DynState,
        stage_end: [Real; 2],
        dt: Real,
    ) -> Result<StepStats, DynamicsError> {
        let mut stats = StepStats::default();
        match self.integrator {
            Integrator::Symplectic => self.explicit_step(solver, state, stage_end, dt)?,
            _ => self.implicit_with_retries(solver, state, stage_end, dt, 0, &mut stats)?,
        }
        if state.rod.q.iter().chain(&state.v).any(|x| !x.is_finite()) {
            return Err(DynamicsError::NonFinite { time: state.time });
        }
        Ok(stats)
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
        match self.implicit_step(solver, state, stage_end, dt) {
            Ok(iterations) => {
                stats.newton_iterations += iterations;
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
        self.drag_free.extend(
            free.clone()
                .map(|k| if k % 4 == 3 { 0.0 } else { gamma * model.rest_length }),
        );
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

    fn implicit_step(
        &mut self,
        solver: &mut Solver,
        state: &mut DynState,
        stage_end: [Real; 2],
        dt: Real,
    ) -> Result<usize, SolveError> {
        let free = solver.model.free_range();
        let mass = solver.mass_free().to_vec();
        let qn = state.rod.q[free.clone()].to_vec();
        let vn = state.v[free.clone()].to_vec();
        let an = state.a[free.clone()].to_vec();
        let viscous = self.assemble_damping(solver, &state.rod);
        let n = qn.len();
        // BDF2 needs the previous step at the same dt; otherwise it takes a BDF1 step.
        let bdf2_history = state
            .previous
            .as_ref()
            .filter(|p| self.integrator == Integrator::Bdf2 && (p.dt - dt).abs() <= 1e-12 * dt);
        // Each rule as min E(q) + ½ w |q - target|²_M + ½ d |q - centre|²_D - linear · q.
        let (wscale, dscale, target, centre, linear): (Real, Real, Vec<Real>, Vec<Real>, Vec<Real>) =
            match (self.integrator, bdf2_history) {
                (Integrator::Newmark, _) => {
                    let mut lin = vec![0.0; n];
                    if viscous {
                        self.damping_free.mul_vec(&vn, &mut lin);
                    }
                    for k in 0..n {
                        lin[k] += self.drag_free[k] * vn[k];
                    }
                    let target = (0..n).map(|k| qn[k] + dt * vn[k] + 0.25 * dt * dt * an[k]).collect();
                    (4.0 / (dt * dt), 2.0 / dt, target, qn.clone(), lin)
                }
                (Integrator::Bdf2, Some(p)) => {
                    let qm = &p.q;
                    let vm = &p.v;
                    let centre: Vec<Real> = (0..n).map(|k| (4.0 * qn[k] - qm[k]) / 3.0).collect();
                    let target = (0..n)
                        .map(|k| centre[k] + 2.0 * dt / 9.0 * (4.0 * vn[k] - vm[k]))
                        .collect();
                    (9.0 / (4.0 * dt * dt), 1.5 / dt, target, centre, vec![0.0; n])
                }
                _ => {
                    let target = (0..n).map(|k| qn[k] + dt * vn[k]).collect();
                    (1.0 / (dt * dt), 1.0 / dt, target, qn.clone(), vec![0.0; n])
                }
            };
        let damping = viscous.then(|| {
            let mut d = self.damping_free.clone();
            d.scale(dscale);
            d
        });
        solver.set_quadratic(Some(Quadratic {
            weight: mass.iter().map(|m| m * wscale).collect(),
            target: target.clone(),
            damping_diagonal: self.drag_free.iter().map(|g| g * dscale).collect(),
            damping,
            centre: centre.clone(),
            linear,
        }));
        let mut trial = state.rod.clone();
        trial.set_stage(&solver.model, stage_end);
        trial.q[free.clone()].copy_from_slice(&target);
        // Solve each step far below its own motion: an error of the solve acts like a
        // spurious force, and over 1e4 steps a loose tolerance shows as energy drift.
        let tolerance = solver.params.tolerance;
        solver.params.tolerance = tolerance.min(IMPLICIT_TOLERANCE);
        let result = solver.descend_within(&mut trial, Real::INFINITY, IMPLICIT_ITERATIONS);
        solver.params.tolerance = tolerance;
        solver.set_quadratic(None);
        let report = result?;
        let [il, ir] = solver.model.clamp_theta_indices();
        let stage_start = state.rod.stage;
        let history = Previous {
            q: qn.clone(),
            v: vn.clone(),
            dt,
        };
        for (k, f) in free.clone().enumerate() {
            let q = trial.q[f];
            let (v, a) = match (self.integrator, bdf2_history) {
                (Integrator::Newmark, _) => {
                    let a = 4.0 / (dt * dt) * (q - qn[k] - dt * vn[k]) - an[k];
                    (vn[k] + 0.5 * dt * (an[k] + a), a)
                }
                (Integrator::Bdf2, Some(p)) => {
                    let v = (3.0 * q - 4.0 * qn[k] + p.q[k]) / (2.0 * dt);
                    (v, (3.0 * v - 4.0 * vn[k] + p.v[k]) / (2.0 * dt))
                }
                _ => {
                    let v = (q - qn[k]) / dt;
                    (v, (v - vn[k]) / dt)
                }
            };
            state.v[f] = v;
            state.a[f] = a;
        }
        state.previous = Some(history);
        // The clamped twists move with the stages (theta = -phi).
        state.v[il] = -(stage_end[0] - stage_start[0]) / dt;
        state.v[ir] = -(stage_end[1] - stage_start[1]) / dt;
        state.rod = trial;
        state.time += dt;
        Ok(report.iterations)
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
