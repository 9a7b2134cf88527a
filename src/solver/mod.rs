//! Static equilibrium of the clamped rod, its stability, and its tangent in the stage angles.
//!
//! An equilibrium solves `dE/dq_free = 0` with the clamped degrees of freedom set by the
//! stages. Two Newton variants share the banded `L D Lᵀ` factorization of the free-DOF
//! Hessian ([`crate::linalg`]):
//!
//! - [`Solver::newton`] (corrector): plain Newton steps, which must stay on a stable branch
//!   (positive definite Hessian) and contract; it fails fast otherwise, which is how
//!   continuation detects the loss of the followed equilibrium.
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

use crate::Real;
use crate::linalg::{BandLdlt, BandMatrix};
use crate::observe::{Observables, observe};
use crate::params::SolverParams;
use crate::rod::energy::{Evaluation, Level, evaluate};
use crate::rod::{RodModel, RodState};
use thiserror::Error;

/// Why an equilibrium solve stopped without an equilibrium.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SolveError {
    /// The Hessian had negative eigenvalues where a stable branch was followed.
    #[error("Hessian indefinite ({negative} negative eigenvalues) at Newton iteration {iteration}")]
    Indefinite {
        /// Negative eigenvalues.
        negative: usize,
        /// Iteration.
        iteration: usize,
    },
    /// Newton steps stopped contracting.
    #[error("Newton steps stopped contracting at iteration {iteration} (step {step:.3e})")]
    NotContracting {
        /// Iteration.
        iteration: usize,
        /// Relative step size.
        step: Real,
    },
    /// The iteration limit was reached.
    #[error("no convergence in {iterations} iterations (last step {step:.3e})")]
    MaxIterations {
        /// Iterations done.
        iterations: usize,
        /// Last relative step size.
        step: Real,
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

/// The equilibrium solver of one rod model, with its scratch buffers.
#[derive(Debug, Clone)]
pub struct Solver {
    /// The rod.
    pub model: RodModel,
    /// Settings.
    pub params: SolverParams,
    /// The last evaluation (its kinematics match the last state evaluated).
    pub eval: Evaluation,
    trial: Evaluation,
    block: BandMatrix,
    ldlt: BandLdlt,
    mass: Vec<Real>,
    mass_free: Vec<Real>,
    step: Vec<Real>,
    eigvec: Vec<Real>,
    work: Vec<Real>,
    trial_q: Vec<Real>,
    /// Whether `ldlt` holds the unshifted free-DOF Hessian of the current state.
    factor_current: bool,
}

impl Solver {
    /// A solver for `model`.
    pub fn new(model: RodModel, params: SolverParams) -> Self {
        let mass = model.mass_diagonal();
        let free = model.free_range();
        let nf = free.len();
        Self {
            eval: Evaluation::new(&model),
            trial: Evaluation::new(&model),
            block: BandMatrix::zeros(nf, crate::rod::BANDWIDTH),
            ldlt: BandLdlt::new(),
            mass_free: mass[free].to_vec(),
            mass,
            step: vec![0.0; nf],
            eigvec: Vec::new(),
            work: vec![0.0; nf],
            trial_q: Vec::new(),
            factor_current: false,
            model,
            params,
        }
    }

    /// Evaluates `state` to `level`, moving its reference frames to it.
    pub fn evaluate(&mut self, state: &mut RodState, level: Level) {
        evaluate(&self.model, state, &state.q, level, &mut self.eval);
        state.update_reference(&self.eval.kin);
        self.factor_current = false;
    }

    /// Observables of `state` (evaluates its gradient).
    pub fn observe(&mut self, state: &mut RodState) -> Observables {
        self.evaluate(state, Level::Gradient);
        observe(&self.model, state, &self.eval)
    }

    /// Largest component of a free-DOF step: positions relative to `R`, twists in rad.
    fn step_size(&self, dq: &[Real]) -> Real {
        let r = self.model.ribbon.arch_radius;
        let lo = self.model.free_range().start;
        dq.iter()
            .enumerate()
            .map(|(k, d)| if (lo + k) % 4 == 3 { d.abs() } else { d.abs() / r })
            .fold(0.0, Real::max)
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
        self.factor_current = mu == 0.0;
        self.ldlt.negative_pivots()
    }

    /// Newton step `-(H + mu M)⁻¹ g` on the free DOFs into `self.step`.
    fn newton_step(&mut self) {
        let free = self.model.free_range();
        for (s, g) in self.step.iter_mut().zip(&self.eval.grad[free]) {
            *s = -g;
        }
        self.ldlt.solve_in_place(&mut self.step);
    }

    /// Plain Newton from `state` on a stable branch. Fails on an indefinite Hessian, on
    /// steps that stop contracting, or at the iteration limit.
    pub fn newton(&mut self, state: &mut RodState) -> Result<SolveReport, SolveError> {
        let free = self.model.free_range();
        let mut last = Real::INFINITY;
        for it in 0..self.params.max_iterations {
            self.evaluate(state, Level::Hessian);
            let neg = self.factor(0.0);
            if neg > 0 {
                return Err(SolveError::Indefinite {
                    negative: neg,
                    iteration: it,
                });
            }
            self.newton_step();
            let size = self.step_size(&self.step);
            if !size.is_finite() {
                return Err(SolveError::NonFinite { what: "Newton step" });
            }
            // Quadratic convergence shrinks steps fast; a step that is not below half the
            // previous one (and not already at round-off) means we are outside the basin.
            if it > 0 && size > 0.5 * last && size > 1e3 * self.params.tolerance {
                return Err(SolveError::NotContracting {
                    iteration: it,
                    step: size,
                });
            }
            for (q, s) in state.q[free.clone()].iter_mut().zip(&self.step) {
                *q += s;
            }
            // The factorization no longer matches the state, but it is within one tiny
            // step of it: keep it for the inertia count and the tangent.
            if size < self.params.tolerance {
                self.evaluate(state, Level::Gradient);
                self.factor_current = true;
                return Ok(SolveReport {
                    iterations: it + 1,
                    negative_eigenvalues: 0,
                });
            }
            last = size;
        }
        Err(SolveError::MaxIterations {
            iterations: self.params.max_iterations,
            step: last,
        })
    }

    /// Shifted Newton descent to a stable minimum from `state`.
    pub fn descend(&mut self, state: &mut RodState) -> Result<SolveReport, SolveError> {
        let free = self.model.free_range();
        let mu0 = 1e-2 * self.model.a2
            / (self.model.ribbon.density * self.model.ribbon.area() * self.model.ribbon.arch_radius.powi(4));
        // Trust region: the largest step, relative to R and in rad.
        let max_step = 0.05;
        let mut mu = 0.0;
        let mut last = Real::INFINITY;
        for it in 0..self.params.max_iterations {
            self.evaluate(state, Level::Hessian);
            let e0 = self.eval.energy.total();
            if !e0.is_finite() {
                return Err(SolveError::NonFinite { what: "energy" });
            }
            let mut tries = 0;
            loop {
                tries += 1;
                if tries > 60 {
                    return Err(SolveError::MaxIterations {
                        iterations: it,
                        step: last,
                    });
                }
                let neg = self.factor(mu);
                if neg > 0 {
                    mu = (4.0 * mu).max(mu0);
                    continue;
                }
                self.newton_step();
                let size = self.step_size(&self.step);
                if !size.is_finite() {
                    return Err(SolveError::NonFinite { what: "Newton step" });
                }
                if size > max_step {
                    mu = (4.0 * mu).max(mu0);
                    continue;
                }
                if mu == 0.0 && size < self.params.tolerance {
                    for (q, s) in state.q[free.clone()].iter_mut().zip(&self.step) {
                        *q += s;
                    }
                    self.evaluate(state, Level::Gradient);
                    self.factor_current = true;
                    return Ok(SolveReport {
                        iterations: it + 1,
                        negative_eigenvalues: 0,
                    });
                }
                self.trial_q.clone_from(&state.q);
                for (q, s) in self.trial_q[free.clone()].iter_mut().zip(&self.step) {
                    *q += s;
                }
                evaluate(&self.model, state, &self.trial_q, Level::Energy, &mut self.trial);
                let e1 = self.trial.energy.total();
                let slope: Real = self
                    .step
                    .iter()
                    .zip(&self.eval.grad[free.clone()])
                    .map(|(s, g)| s * g)
                    .sum();
                // Armijo, with room for round-off in the energy near convergence.
                let slack = 1e-13 * e0.abs().max(self.model.energy_scale());
                if e1.is_finite() && e1 <= e0 + 1e-4 * slope + slack {
                    std::mem::swap(&mut state.q, &mut self.trial_q);
                    last = size;
                    mu = if mu < 2.0 * mu0 { 0.0 } else { mu / 4.0 };
                    break;
                }
                mu = (4.0 * mu).max(mu0);
            }
        }
        Err(SolveError::MaxIterations {
            iterations: self.params.max_iterations,
            step: last,
        })
    }

    /// Ensures the factorization is the unshifted free Hessian of `state`; returns the
    /// number of negative eigenvalues.
    pub fn stability(&mut self, state: &mut RodState) -> usize {
        if !self.factor_current {
            self.evaluate(state, Level::Hessian);
            self.factor(0.0);
        }
        self.ldlt.negative_pivots()
    }

    /// The lowest eigenvalue `lambda` (1/s²) of `H v = lambda M v` on the free DOFs at
    /// `state`, and its eigenvector (M-normalised), by shifted inverse iteration.
    pub fn lowest_mode(&mut self, state: &mut RodState) -> (Real, Vec<Real>) {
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
        if self.eigvec.len() != nf {
            self.eigvec = (0..nf).map(|k| 1.0 + 0.1 * (k as Real * 0.7).sin()).collect();
        }
        let mut v = std::mem::take(&mut self.eigvec);
        let mut lambda = 0.0;
        for it in 0..40 {
            // y = (H - sigma M)⁻¹ M v
            for k in 0..nf {
                self.work[k] = self.mass_free[k] * v[k];
            }
            self.ldlt.solve_in_place(&mut self.work);
            let norm = self
                .work
                .iter()
                .zip(&self.mass_free)
                .map(|(y, m)| y * y * m)
                .sum::<Real>()
                .sqrt();
            if !norm.is_finite() || norm == 0.0 {
                break;
            }
            // Rayleigh quotient in the shifted problem: v·M v / v·M y.
            let vmy: Real = (0..nf).map(|k| v[k] * self.mass_free[k] * self.work[k]).sum();
            let vmv: Real = (0..nf).map(|k| v[k] * self.mass_free[k] * v[k]).sum();
            let new = sigma + vmv / vmy;
            for k in 0..nf {
                v[k] = self.work[k] / norm;
            }
            let done = it > 2 && (new - lambda).abs() <= 1e-9 * new.abs().max(1e-6 * scale);
            lambda = new;
            if done {
                break;
            }
        }
        if neg > 0 {
            // Restore the unshifted factorization.
            self.factor(0.0);
        }
        self.eigvec.clone_from(&v);
        (lambda, v)
    }

    /// The tangent `dq_free / dt` of the equilibrium branch when the stage angles move by
    /// `dphi` per unit of `t`, from the current factorization (`state` must be solved).
    pub fn tangent(&mut self, state: &mut RodState, dphi: [Real; 2]) -> Vec<Real> {
        self.stability(state);
        let free = self.model.free_range();
        let [il, ir] = self.model.clamp_theta_indices();
        let h = &self.eval.hess;
        // theta_i = -phi_i, so dg_free = H_fc dtheta_c = -H_fc dphi.
        let mut rhs: Vec<Real> = free
            .clone()
            .map(|f| h.get(f, il) * dphi[0] + h.get(f, ir) * dphi[1])
            .collect();
        self.ldlt.solve_in_place(&mut rhs);
        rhs
    }

    /// Linear response at `state`: `(dy0/dt, dtau_left/dt)` along the tangent for `dphi`.
    pub fn linear_response(&mut self, state: &mut RodState, dphi: [Real; 2]) -> (Real, Real) {
        let dq = self.tangent(state, dphi);
        let free = self.model.free_range();
        let n = self.model.segments;
        let y_of = |k: usize| dq[4 * k + 1 - free.start];
        let dy0 = if n % 2 == 0 {
            0.5 * (y_of(n / 2) + y_of(n / 2 + 1))
        } else {
            y_of(n.div_ceil(2))
        };
        let [il, _] = self.model.clamp_theta_indices();
        let h = &self.eval.hess;
        // tau_left = -g[il]; d tau = -(H[il, free] dq + H[il, il] dtheta_l).
        let mut dg = -h.get(il, il) * dphi[0];
        for (k, f) in free.enumerate() {
            dg += h.get(il, f) * dq[k];
        }
        (dy0, -dg)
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
