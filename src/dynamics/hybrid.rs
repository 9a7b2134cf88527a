//! One simulation that uses as little model as the scene needs: quasi-static equilibrium
//! tracking while the stages move slowly and the equilibrium is stable, dynamics through a
//! snap or while the stages move fast, and back once the motion has settled. Snap events
//! are detected and reported.
//!
//! ## Modes
//! - Quasi-static: every step is a continuation step of the stable equilibrium
//!   ([`crate::solver::Solver::track`]) to the stages' new angles. Used while
//!   `|stage speed| t_b < FAST_STAGE` (the stages move little during one bending time).
//! - Dynamic: the implicit integrator of [`crate::dynamics::Dynamics`].
//!
//! Quasi-static to dynamic: when tracking fails for a stage move below the fold-location
//! step (the followed equilibrium is gone: a snap starts), or when the stages become fast.
//! The dynamic state starts from the last equilibrium with the branch's velocity
//! `dq/dphi · phi_dot`, so the state does not jump. Dynamic to quasi-static: when the
//! kinetic energy is below `SETTLED_KINETIC` of the elastic energy, the stages are slow,
//! and the equilibrium reached from the dynamic state is stable and within
//! `SETTLE_DISTANCE` of it.
//!
//! With a purely dynamic integrator (no hybrid), snaps are detected from the kinetic energy:
//! a snap starts when it exceeds `ONSET_KINETIC` of the elastic energy and
//! `RIGID_ONSET_FACTOR` times the kinetic energy of the ribbon turning rigidly with the
//! stages at their recent speed (its running maximum over `KINETIC_MEMORY` bending times: a
//! setpoint ramped in small commands moves the stages in bursts); it ends when the
//! envelope of the kinetic energy falls below `SNAP_END_KINETIC`. This sees the snap some
//! ten bending times after the fold, when the departure from it has become fast.

use super::stage::StageDrive;
use super::{DynState, Dynamics, DynamicsError, Integrator};
use crate::Real;
use crate::observe::Observables;
use crate::params::SimConfig;
use crate::ribbon::RangeError;
use crate::rod::RodModel;
use crate::solver::{SolveError, Solver};
use thiserror::Error;

/// Stage speed times `t_b` (rad) above which the stages count as fast.
pub const FAST_STAGE: Real = 0.02;
/// Kinetic over elastic energy below which the motion counts as settled (for the return
/// to quasi-static tracking).
pub const SETTLED_KINETIC: Real = 1e-6;
/// Kinetic over elastic energy below which a snap counts as over (past its peak): the
/// ribbon then rings about its new equilibrium with amplitudes of about 1 % of its
/// deformation.
pub const SNAP_END_KINETIC: Real = 1e-4;
/// Kinetic over elastic energy above which a dynamic run counts a snap as started (see
/// the module doc for the second condition).
pub const ONSET_KINETIC: Real = 1e-5;
/// Kinetic energy over that of the ribbon turning rigidly at the stages' speed above which a
/// dynamic run counts a snap as started: the quasi-static motion itself stays below 10 times
/// it up to within 0.5 deg of the fold (the narrow ribbon at 10 deg/s).
pub const RIGID_ONSET_FACTOR: Real = 20.0;
/// Memory of the kinetic-energy envelope, in bending times.
pub const KINETIC_MEMORY: Real = 10.0;
/// Largest distance (relative to R, rad) from the dynamic state to the equilibrium for the
/// switch back to quasi-static tracking.
pub const SETTLE_DISTANCE: Real = 1e-3;
/// Largest stage move (rad) of one quasi-static step; a larger move is split.
pub const MAX_QS_STEP: Real = 0.5 * std::f64::consts::PI / 180.0;
/// A tracking failure for a move below this (rad) is a lost equilibrium.
pub const FOLD_STEP: Real = 0.01 * std::f64::consts::PI / 180.0;

/// What the simulation is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Following the stable equilibrium.
    QuasiStatic,
    /// Integrating in time.
    Dynamic,
}

/// The kind of a snap.
/// What a snap did: the sweep's classification ([`crate::solver::sweep::classify_shapes`]).
pub use crate::solver::sweep::SnapKind;

/// A snap: the loss of a stable equilibrium and the motion to the next one.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SnapEvent {
    /// Time of the onset (s).
    pub time: Real,
    /// Stage angles at the onset (rad).
    pub stage_at_onset: [Real; 2],
    /// `y0` before (m).
    pub y0_before: Real,
    /// `y0` after, at settling (m).
    pub y0_after: Real,
    /// Elastic energy released, before minus after (J).
    pub energy_released: Real,
    /// Peak kinetic energy during the snap (J).
    pub peak_kinetic_energy: Real,
    /// Onset to settling (s).
    pub duration: Real,
    /// `duration / t_b`.
    pub duration_over_tb: Real,
    /// Time from the onset to the first passage of the midpoint's width direction through
    /// the ribbon's plane (`d2(0) · y = 0`), if it passed (s).
    pub transit_time: Option<Real>,
    /// Flip or fold.
    pub kind: SnapKind,
}

/// Work counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SimCounters {
    /// Time steps (dynamic) and updates (quasi-static).
    pub steps: usize,
    /// Quasi-static updates.
    pub quasi_static_updates: usize,
    /// Newton iterations of the dynamic steps.
    pub newton_iterations: usize,
    /// Halvings of failed dynamic steps.
    pub retries: usize,
    /// Switches between the modes.
    pub mode_switches: usize,
}

/// Why the simulation stopped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] RangeError),
    /// The base state did not converge.
    #[error("base state: {0}")]
    Base(SolveError),
    /// A time step failed.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    /// A command was not finite.
    #[error("stage command {0:?} is not finite")]
    NonFiniteCommand([Real; 2]),
}

/// A snap in progress.
#[derive(Debug, Clone, PartialEq)]
struct Pending {
    time: Real,
    stage: [Real; 2],
    y0: Real,
    elastic: Real,
    flip_indicator: Real,
    shape: crate::observe::Shape,
    peak_kinetic: Real,
    transit: Option<Real>,
}

/// The simulation: rod, stages, integrator, mode, events.
#[derive(Debug)]
pub struct Simulation {
    /// The static solver (owns the model).
    pub solver: Solver,
    /// The time integrator.
    pub dynamics: Dynamics,
    /// The state.
    pub state: DynState,
    /// The stages.
    pub drive: StageDrive,
    /// Current mode.
    pub mode: Mode,
    /// Whether the simulation switches modes (`hybrid`) or is always dynamic.
    pub hybrid: bool,
    /// Time step of the dynamics (s).
    pub dt: Real,
    /// Bending time `t_b` (s).
    pub t_b: Real,
    /// Snaps so far.
    pub events: Vec<SnapEvent>,
    /// Work counters.
    pub counters: SimCounters,
    pending: Option<Pending>,
    requested_time: Real,
    kinetic: Real,
    kinetic_envelope: Real,
    /// Running maximum of the stage speed over the same memory (rad/s): a setpoint ramped
    /// in small commands moves the stages in bursts, and the onset test must not see the
    /// pauses between them.
    speed_envelope: Real,
    ringing: bool,
    elastic: Real,
    observed: Option<Observables>,
}

impl Simulation {
    /// A simulation of `cfg` from the base state at rest. `dynamics.integrator = hybrid`
    /// uses BDF2 for its dynamic phases.
    pub fn new(cfg: &SimConfig) -> Result<Self, SimError> {
        let model = RodModel::new(cfg)?;
        let rod = model.base_state();
        Self::from_equilibrium(cfg, rod)
    }

    /// A simulation of `cfg` starting at rest from the equilibrium reached from `rod`
    /// (solved again here), with the stages at rest at `rod.stage`.
    pub fn from_equilibrium(cfg: &SimConfig, mut rod: crate::rod::RodState) -> Result<Self, SimError> {
        let model = RodModel::new(cfg)?;
        let t_b = model.ribbon.bending_time();
        let mut solver = Solver::new(model, cfg.solver);
        solver.newton(&mut rod).map_err(SimError::Base)?;
        let stage = rod.stage;
        let (integrator, hybrid) = match Integrator::from_name(&cfg.integrator) {
            Some(i) => (i, false),
            None => (Integrator::Bdf2, true),
        };
        let elastic = solver.eval.energy.elastic();
        Ok(Self {
            dynamics: Dynamics::new(integrator, cfg.damping),
            state: DynState::at_rest(rod.clone(), 0.0),
            drive: StageDrive::at_rest(stage, cfg.stage),
            mode: if hybrid { Mode::QuasiStatic } else { Mode::Dynamic },
            hybrid,
            dt: cfg.dt,
            t_b,
            events: Vec::new(),
            counters: SimCounters::default(),
            pending: None,
            requested_time: 0.0,
            kinetic: 0.0,
            kinetic_envelope: 0.0,
            speed_envelope: 0.0,
            ringing: false,
            elastic,
            observed: None,
            solver,
        })
    }

    /// Sets the stages' setpoints (rad). A non-finite command is refused and changes
    /// nothing.
    pub fn command(&mut self, phi: [Real; 2]) -> Result<(), SimError> {
        if !phi.iter().all(|p| p.is_finite()) {
            return Err(SimError::NonFiniteCommand(phi));
        }
        self.drive.target = phi;
        Ok(())
    }

    /// Moves the clock to `time` (s), keeping the state: for a simulation that continues
    /// another one's timeline.
    pub fn shift_clock(&mut self, time: Real) {
        self.state.time = time;
        self.requested_time = time;
    }

    /// Simulation time (s).
    pub fn time(&self) -> Real {
        self.state.time
    }

    /// Whether the motion has settled: no snap in progress, and quasi-static (hybrid) or
    /// a kinetic-energy envelope below [`SETTLED_KINETIC`] of the elastic energy.
    pub fn settled(&self) -> bool {
        self.pending.is_none()
            && (self.mode == Mode::QuasiStatic || self.kinetic_envelope < SETTLED_KINETIC * self.elastic.abs())
    }

    /// The onset (stage angles, time) of a snap in progress, if any.
    pub fn snap_in_progress(&self) -> Option<([Real; 2], Real)> {
        self.pending.as_ref().map(|p| (p.stage, p.time))
    }

    /// Kinetic energy at the last step (J).
    pub fn kinetic_energy(&self) -> Real {
        self.kinetic
    }

    /// Observables of the current state.
    pub fn observe(&mut self) -> Observables {
        if let Some(o) = &self.observed {
            return o.clone();
        }
        let o = self.solver.observe(&mut self.state.rod);
        self.observed = Some(o.clone());
        o
    }

    /// Advances the simulation by `duration` (s). Quasi-static updates take any length;
    /// dynamic steps are always `dt` (a varying step costs BDF2 its order and can make the
    /// explicit integrator unstable near its limit), so the simulation clock stays within
    /// one `dt` behind the requested time and catches up at the next call.
    pub fn advance(&mut self, duration: Real) -> Result<(), SimError> {
        self.requested_time += duration;
        loop {
            let remaining = self.requested_time - self.state.time;
            let h = match self.mode {
                Mode::QuasiStatic if remaining > 1e-9 * self.dt => remaining.min(10.0 * self.dt),
                Mode::Dynamic if remaining >= self.dt * (1.0 - 1e-9) => self.dt,
                _ => break,
            };
            self.step(h)?;
        }
        Ok(())
    }

    fn stages_fast(&self) -> bool {
        self.drive.speed.iter().any(|v| v.abs() * self.t_b > FAST_STAGE)
    }

    /// One step of `h` (s).
    fn step(&mut self, h: Real) -> Result<(), SimError> {
        self.observed = None;
        self.counters.steps += 1;
        let end = self.drive.advance(h);
        if self.mode == Mode::QuasiStatic && self.stages_fast() {
            self.switch_to_dynamic(None);
        }
        if self.mode == Mode::QuasiStatic {
            match self.quasi_static(end, h) {
                Ok(()) => return Ok(()),
                Err(onset_stage) => self.switch_to_dynamic(Some(onset_stage)),
            }
        }
        // Dynamic sub-steps of equal length, at most dt, over h, the stages moving linearly.
        let t_start = self.state.time;
        let start = self.state.rod.stage;
        let count = (h / self.dt * (1.0 - 1e-9)).ceil().max(1.0) as usize;
        let sub = h / count as Real;
        for k in 1..=count {
            let f = k as Real / count as Real;
            let stage = [start[0] + f * (end[0] - start[0]), start[1] + f * (end[1] - start[1])];
            let stats = self.dynamics.step(&mut self.solver, &mut self.state, stage, sub)?;
            self.counters.newton_iterations += stats.newton_iterations;
            self.counters.retries += stats.retries;
            self.after_dynamic_step()?;
            if self.mode == Mode::QuasiStatic {
                // Settled within this step: track the rest quasi-statically.
                let rest = t_start + h - self.state.time;
                if rest > 1e-9 * self.dt {
                    let _ = self.quasi_static(end, rest);
                }
                break;
            }
        }
        Ok(())
    }

    /// Tracks the equilibrium to `end`; on a lost equilibrium returns the stage angles at
    /// the onset, with the state left at the last equilibrium.
    fn quasi_static(&mut self, end: [Real; 2], h: Real) -> Result<(), [Real; 2]> {
        self.counters.quasi_static_updates += 1;
        let model = self.solver.model.clone();
        let t0 = self.state.time;
        loop {
            let from = self.state.rod.stage;
            let d = [end[0] - from[0], end[1] - from[1]];
            let dist = d[0].abs().max(d[1].abs());
            if dist == 0.0 {
                break;
            }
            let mut t = (MAX_QS_STEP / dist).min(1.0);
            let done = loop {
                match self.solver.track(&mut self.state.rod, d, t, None) {
                    Ok(next) => {
                        self.state.rod = next;
                        break t;
                    }
                    Err(_) if t * dist > FOLD_STEP => t *= 0.5,
                    Err(_) => return Err(from),
                }
            };
            if done >= 1.0 {
                break;
            }
        }
        // Quasi-static velocities: the stage rate along the branch (for the energy report).
        self.state.v.iter_mut().for_each(|v| *v = 0.0);
        self.state.a.iter_mut().for_each(|a| *a = 0.0);
        let [il, ir] = model.clamp_theta_indices();
        self.state.v[il] = -self.drive.speed[0];
        self.state.v[ir] = -self.drive.speed[1];
        self.state.time = t0 + h;
        self.kinetic = 0.0;
        self.elastic = self.solver.eval.energy.elastic();
        Ok(())
    }

    /// Switches to dynamics from the current equilibrium. `onset` is the stage angle of a
    /// lost equilibrium (a snap starting), `None` for fast stages.
    fn switch_to_dynamic(&mut self, onset: Option<[Real; 2]>) {
        self.counters.mode_switches += 1;
        self.mode = Mode::Dynamic;
        self.dynamics.reset_budget();
        let model = self.solver.model.clone();
        // The branch's velocity, so that the state does not jump.
        let rate = self.drive.speed;
        if rate != [0.0, 0.0] && onset.is_none() {
            let dq = self.solver.tangent(&mut self.state.rod, rate);
            for (k, f) in model.free_range().enumerate() {
                self.state.v[f] = dq[k];
            }
        }
        if let Some(stage) = onset {
            let (obs, shape) = self.solver.observe_with_shape(&mut self.state.rod);
            self.pending = Some(Pending {
                time: self.state.time,
                stage,
                y0: obs.y0,
                elastic: obs.energy.elastic(),
                flip_indicator: obs.flip_indicator,
                shape,
                peak_kinetic: 0.0,
                transit: None,
            });
        }
    }

    fn after_dynamic_step(&mut self) -> Result<(), SimError> {
        let model = &self.solver.model;
        self.kinetic = self.state.kinetic_energy_with(model, self.solver.mass());
        // The kinetic energy swings between zero and its peak twice a period: decide on its
        // envelope, a running maximum that decays over KINETIC_MEMORY bending times
        // (longer than the lowest mode's period, about 4.5 t_b for the arch).
        let h = self.state.previous.as_ref().map_or(self.dt, |p| p.dt);
        self.kinetic_envelope = self
            .kinetic
            .max(self.kinetic_envelope * (-h / (KINETIC_MEMORY * self.t_b)).exp());
        let envelope = self.kinetic_envelope;
        self.elastic = self.solver.eval.energy.elastic();
        let elastic = self.elastic.abs().max(1e-12 * model.energy_scale());
        // Without quasi-static tracking the fold is not seen: a snap starts when
        // the kinetic energy exceeds both a small share of the elastic energy and
        // RIGID_ONSET_FACTOR times that of the ribbon turning rigidly at the stages' recent
        // speed (so that a ramp's own motion does not count).
        // (In the hybrid this catches a snap during a fast stage move, when the fold is not
        // tracked either.)
        let decay = (-h / (KINETIC_MEMORY * self.t_b)).exp();
        self.speed_envelope =
            (self.drive.speed[0].abs().max(self.drive.speed[1].abs())).max(self.speed_envelope * decay);
        let rate = self.speed_envelope;
        let mass: Real = self.solver.model.node_mass.iter().sum();
        let rigid = 0.5 * rate * rate * mass * self.solver.model.ribbon.arch_radius.powi(2);
        if self.pending.is_none()
            && !self.ringing
            && self.kinetic > (ONSET_KINETIC * elastic).max(RIGID_ONSET_FACTOR * rigid)
        {
            let (obs, shape) = self.solver.observe_with_shape(&mut self.state.rod);
            self.pending = Some(Pending {
                time: self.state.time,
                stage: self.state.rod.stage,
                y0: obs.y0,
                elastic: obs.energy.elastic(),
                flip_indicator: obs.flip_indicator,
                shape,
                peak_kinetic: self.kinetic,
                transit: None,
            });
        }
        if let Some(p) = &mut self.pending {
            p.peak_kinetic = p.peak_kinetic.max(self.kinetic);
            if p.transit.is_none() {
                let mid = mid_flip_indicator(&self.solver);
                if mid * p.flip_indicator <= 0.0 {
                    p.transit = Some(self.state.time - p.time);
                }
            }
        }
        // A snap is over once well past its peak (at its onset the kinetic energy is small
        // too) and the ringing is small.
        let snap_over = self
            .pending
            .as_ref()
            .is_some_and(|p| envelope < 1e-3 * p.peak_kinetic && envelope < SNAP_END_KINETIC * elastic);
        if snap_over {
            self.finish_snap();
        }
        // After a snap the ringing must die down before a new onset can count.
        // (With moving stages the ribbon's own quasi-static motion, a few times `rigid`,
        // sets the floor of both tests.)
        if self.ringing && envelope < 0.1 * (ONSET_KINETIC * elastic).max(RIGID_ONSET_FACTOR * rigid) {
            self.ringing = false;
        }
        let settled =
            self.pending.is_none() && envelope < SETTLED_KINETIC * elastic + 4.0 * rigid && !self.stages_fast();
        if settled && self.hybrid {
            let mut eq = self.state.rod.clone();
            let ok =
                self.solver.descend_within(&mut eq, SETTLE_DISTANCE, 50).is_ok() && self.solver.stability(&mut eq) == 0;
            if ok {
                self.state.rod = eq;
                self.state.v.iter_mut().for_each(|v| *v = 0.0);
                self.state.a.iter_mut().for_each(|a| *a = 0.0);
                self.state.previous = None;
                self.mode = Mode::QuasiStatic;
                self.counters.mode_switches += 1;
                self.kinetic = 0.0;
                self.kinetic_envelope = 0.0;
                self.ringing = false;
            }
        }
        Ok(())
    }

    fn finish_snap(&mut self) {
        let Some(p) = self.pending.take() else { return };
        self.ringing = true;
        let (obs, shape) = self.solver.observe_with_shape(&mut self.state.rod);
        let duration = self.state.time - p.time;
        self.events.push(SnapEvent {
            time: p.time,
            stage_at_onset: p.stage,
            y0_before: p.y0,
            y0_after: obs.y0,
            energy_released: p.elastic - obs.energy.elastic(),
            peak_kinetic_energy: p.peak_kinetic,
            duration,
            duration_over_tb: duration / self.t_b,
            transit_time: p.transit,
            kind: crate::solver::sweep::classify_shapes(&p.shape, &shape, &obs),
        });
    }
}

/// `d2(s = 0) · y` from the kinematics of the solver's last evaluation.
fn mid_flip_indicator(solver: &Solver) -> Real {
    let n = solver.model.segments;
    let kin = &solver.eval.kin;
    if n % 2 == 0 {
        kin.d2[n / 2][1]
    } else {
        (kin.d2[n / 2] + kin.d2[n / 2 + 1]).normalize()[1]
    }
}
