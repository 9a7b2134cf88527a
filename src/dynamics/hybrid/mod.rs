//! One simulation that uses as little model as the scene needs: quasi-static equilibrium
//! tracking while the stages move slowly and the equilibrium is stable, dynamics through a
//! snap or while the stages move fast, and back once the motion has settled. Snap events
//! are detected and reported the same way whatever the integrator and the stage speed.
//!
//! ## Modes
//! - Quasi-static: every step is a continuation step of the stable equilibrium to the
//!   stages' new angles. Used while `|stage speed| t_b < FAST_STAGE` (the stages move
//!   little during one bending time).
//! - Dynamic: the implicit integrator of [`crate::dynamics::Dynamics`].
//!
//! Quasi-static to dynamic: at a fold of the followed equilibrium (a snap starts; the motion
//! starts from the last stable state at the moment the stages pass the fold), or when the
//! stages become fast (the state starts with the branch's velocity `dq/dphi · phi_dot`, so
//! it does not jump). Dynamic to quasi-static: when no snap is under way, the kinetic
//! energy is below `SETTLED_KINETIC` of the elastic energy, the stages are slow, and the
//! equilibrium reached from the dynamic state is stable and within `SETTLE_DISTANCE` of it.
//!
//! ## Snaps
//! Detected and recorded in [`snap`]: where a fold of the followed equilibrium is crossed,
//! what the event says, when it ends.

use super::stage::StageDrive;
use super::{DynState, Dynamics, DynamicsError, Integrator, StagePath, StepControl, StepStats};
use crate::Real;
use crate::config::{Method, SimConfig};
use crate::observe::Observables;
use crate::ribbon::RangeError;
use crate::rod::{RodModel, RodState};
use crate::solver::continuation::{ContinuationOptions, Tracker};
use crate::solver::{SolveError, Solver};
use thiserror::Error;

mod beside;
pub mod snap;

use beside::Beside;
pub use beside::BesideMode;
use snap::{Deferred, Pending, Piece};
pub use snap::{SnapEnd, SnapEvent};

/// Stage speed times `t_b` (rad) above which the stages count as fast.
pub const FAST_STAGE: Real = 0.02;
/// Kinetic over elastic energy below which the motion counts as settled (for the return
/// to quasi-static tracking).
pub const SETTLED_KINETIC: Real = 1e-6;
/// Kinetic over elastic energy below which a snap counts as over (past its peak): the
/// ribbon then rings about its new equilibrium with amplitudes of about 1 % of its
/// deformation.
pub const SNAP_END_KINETIC: Real = 1e-4;
/// Memory of the kinetic-energy envelope, in bending times.
pub const KINETIC_MEMORY: Real = 10.0;
/// Largest distance (relative to R, rad) from the dynamic state to the equilibrium for the
/// switch back to quasi-static tracking.
pub const SETTLE_DISTANCE: Real = 1e-3;
/// Largest stage move (rad) of one continuation step of the followed equilibrium.
pub const MAX_QS_STEP: Real = 0.5 * std::f64::consts::PI / 180.0;
/// Resolution (rad) to which a fold is located: 0.01 deg.
pub const FOLD_STEP: Real = 0.01 * std::f64::consts::PI / 180.0;
/// Longest simulated time (s) between two updates of the followed equilibrium during
/// dynamics: the node's control period, so that a controller learns of a snap within one.
pub const TRACK_PERIOD: Real = 1e-3;
/// With long dynamic steps, the followed equilibrium is updated every this many of them
/// instead: one update costs about one step (`docs/BENCHMARKS.md`), so this bounds its cost
/// to a fifth of the dynamics. (At the default `dt = 1e-4` s the period rules: every 10.)
pub const TRACK_STEPS: Real = 5.0;
/// Share of a jump's size (the distance between the equilibria before and after it) within
/// which the dynamic state counts as at one of them.
pub const LANDED_FRACTION: Real = 0.5;
/// Share of a jump's size within which a ribbon counts as still on the lost branch.
pub const RETURN_BAND: Real = 0.1;
/// Bending times a ribbon must stay near the lost branch to count as returned (the arch's
/// slowest mode has a period of about 4.5 t_b).
pub const RETURN_DWELL: Real = 6.0;
/// Share of a snap's peak kinetic energy below which it counts as past its peak (with
/// [`SNAP_END_KINETIC`]).
pub const SNAP_END_PEAK: Real = 1e-3;
/// Longest quasi-static step, in `dt`: tracking costs little per step, and the stages move
/// slowly there.
pub const QS_STEP_DTS: Real = 10.0;
/// Most adaptive steps in one interval of the dynamics (at most [`TRACK_PERIOD`] long):
/// an average step of 1e-7 s over a millisecond, 250 times below the shortest steps of the
/// default ribbon's most violent motion (25 µs, docs/BENCHMARKS.md). A configuration whose
/// motion needs more (a stiffness or damping far outside the physical, say) stops with
/// [`SimError::StepBudget`] instead of running on for hours.
pub const MAX_ADAPTIVE_STEPS: usize = 10_000;
/// Longest simulated time (s) from a snap's onset to the taking of its landing when the
/// landing is computed off the simulation's thread ([`Simulation::defer_landings`]): a
/// caller that keeps up takes it as soon as it is ready (some 20-45 ms of a core at N = 50 to
/// 100); this bounds how late a fold of the landed branch can be met, and the wait of a
/// caller that never takes it. The snap's own record needs the landing far later: its return
/// test after [`RETURN_DWELL`] bending times, its end after the ringing has decayed.
pub const LANDING_DEADLINE: Real = 0.2;
/// Most stage travel (rad, of the faster stage) that one update of the followed equilibrium
/// catches up on the path held while a landing was computed off the thread: one continuation
/// step's worth (about two Hessians), so that catching up costs each control period little
/// more than an update; at the stages' speed limit (0.18 deg a period) a tracker 25 deg behind
/// catches up in some 80 updates.
pub const CATCH_UP_TRAVEL: Real = MAX_QS_STEP;
/// Round-off allowance of the simulation clock, relative to `dt`: a remaining time below
/// it is no time at all.
const CLOCK_SLACK: Real = 1e-9;

/// What the simulation is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Following the stable equilibrium.
    QuasiStatic,
    /// Integrating in time.
    Dynamic,
}

/// What a snap did: the sweep's classification ([`crate::solver::sweep::classify_shapes`]),
/// or [`SnapKind::Returned`].
pub use crate::solver::sweep::SnapKind;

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
    /// Dynamic steps taken.
    pub dynamic_steps: usize,
    /// Adaptive steps rejected by the error test and retried shorter.
    pub rejected_steps: usize,
    /// Factorizations of the implicit steps' iteration matrix.
    pub factorizations: usize,
    /// Switches between the modes.
    pub mode_switches: usize,
    /// Updates of the followed equilibrium during dynamics.
    pub tracking_updates: usize,
    /// Times the followed equilibrium was lost without a fold and found again by descent
    /// from the dynamic state.
    pub tracking_failures: usize,
    /// Updates of the followed equilibrium during dynamics computed beside the dynamic
    /// steps, on another thread ([`Simulation::follow_beside`]).
    pub tracking_beside: usize,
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
    /// The adaptive steps of one interval exceeded [`MAX_ADAPTIVE_STEPS`].
    #[error(
        "at t = {time:.6e} s the motion needed more than {steps} adaptive steps in {interval:.3e} s: the configuration is too stiff to simulate in useful time"
    )]
    StepBudget {
        /// Simulated time (s).
        time: Real,
        /// Steps taken in the interval.
        steps: usize,
        /// The interval (s).
        interval: Real,
    },
    /// The caller's interrupt stopped an interval of the dynamics before its end
    /// ([`Simulation::advance_with`]); the simulation is consistent at `time` and goes on
    /// from there.
    #[error("interrupted at t = {time:.6e} s after {steps} dynamic steps of this advance")]
    Interrupted {
        /// Simulated time reached (s).
        time: Real,
        /// Dynamic steps taken in this advance before the interrupt.
        steps: usize,
    },
    /// A command was not finite.
    #[error("stage command {0:?} is not finite")]
    NonFiniteCommand([Real; 2]),
    /// The base state's energy or observables are not finite: the configuration lies
    /// outside what the rod model can represent in floating point.
    #[error(
        "base state not finite (elastic energy {energy:e} J, y0 {y0:e} m) for (w, h, R) = ({w:e}, {h:e}, {r:e}) m: outside what the rod model represents"
    )]
    NonFiniteBase {
        /// The elastic energy.
        energy: Real,
        /// `y0`.
        y0: Real,
        /// Width (m).
        w: Real,
        /// Thickness (m).
        h: Real,
        /// Arch radius (m).
        r: Real,
    },
}

/// The simulation: rod, stages, integrator, mode, events. A copy goes on from the same
/// state as the original, and shares a landing being computed off the thread with it.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The solver of the dynamics (owns the model).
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
    /// Snaps so far (the caller drains them).
    pub events: Vec<SnapEvent>,
    /// Work counters.
    pub counters: SimCounters,
    /// The quasi-static equilibrium at the stages' angles (as of the last update).
    tracker: Tracker,
    /// The lost branch followed while the stages are back across its fold during a snap.
    lost: Option<Tracker>,
    /// The tracker failed without a fold during quasi-static tracking.
    tracker_lost: bool,
    /// Times and stage angles of the dynamic steps since the last update of the tracker,
    /// from the tracker's point on.
    trace: Vec<(Real, [Real; 2])>,
    pending: Option<Pending>,
    /// Whether saddle-node folds land off this thread ([`Simulation::defer_landings`]).
    defer_landings: bool,
    /// The landing being computed off this thread, with the tracker's updates held for it.
    deferred: Option<Deferred>,
    /// The stages' path that the tracker has still to follow (held while a landing was
    /// computed off this thread), in straight pieces.
    held: Vec<Piece>,
    /// Whether the tracker's update at the end of a dynamic step is computed beside it
    /// ([`Simulation::follow_beside`]).
    follow_beside: BesideMode,
    /// That update, under way.
    beside: Beside,
    /// Whether a catch-up follows the advance under way.
    catching_up: bool,
    /// The wall time the last update of the tracker took: how long a step waits for the
    /// update beside it once begun before it computes it in place.
    update_cost: std::time::Duration,
    requested_time: Real,
    /// The clock's origin: [`Simulation::time`] is `epoch + state.time`. The simulation runs
    /// on the time since its last rest ([`Simulation::rebase`]), so that its arithmetic
    /// does not lose resolution as the clock grows (an absolute `f64` clock moved the
    /// onsets by 4e-6 deg after 12 days: `examples/clock_offset`).
    epoch: Real,
    /// Dynamic steps since the current advance began (what an interrupt is keyed on).
    advance_steps: usize,
    kinetic: Real,
    kinetic_envelope: Real,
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
    pub fn from_equilibrium(cfg: &SimConfig, mut rod: RodState) -> Result<Self, SimError> {
        let model = RodModel::new(cfg)?;
        let t_b = model.ribbon.bending_time();
        let mut solver = Solver::new(model, cfg.solver);
        solver.newton(&mut rod).map_err(SimError::Base)?;
        // A configuration whose equilibrium overflows or loses itself in round-off (a
        // radius of 1e-10 m under an 8 mm wide ribbon, say) is refused here, at start-up,
        // rather than simulated into NaN.
        let base = solver.observe(&mut rod);
        let numbers = [
            base.y0,
            base.energy.elastic(),
            base.stage_torque[0],
            base.stage_torque[1],
        ];
        if !numbers.iter().all(|x| x.is_finite()) {
            let r = &solver.model.ribbon;
            return Err(SimError::NonFiniteBase {
                energy: base.energy.elastic(),
                y0: base.y0,
                w: r.width,
                h: r.thickness,
                r: r.arch_radius,
            });
        }
        let stage = rod.stage;
        let (integrator, hybrid) = match cfg.integrator {
            Method::Integrator(i) => (i, false),
            Method::Hybrid => (Integrator::Bdf2, true),
        };
        let elastic = solver.eval.energy.elastic();
        let options = ContinuationOptions {
            max_step: MAX_QS_STEP,
            locate_tol: FOLD_STEP,
        };
        let tracker = Tracker::new(solver.clone(), rod.clone(), options);
        Ok(Self {
            dynamics: Dynamics::with_control(
                integrator,
                cfg.damping,
                StepControl {
                    adaptive: cfg.adaptive,
                    tolerance: cfg.tolerance,
                    max_dt: cfg.dt,
                },
            ),
            state: DynState::at_rest(rod.clone(), 0.0),
            drive: StageDrive::at_rest(stage, cfg.stage),
            mode: if hybrid { Mode::QuasiStatic } else { Mode::Dynamic },
            hybrid,
            dt: cfg.dt,
            t_b,
            events: Vec::new(),
            counters: SimCounters::default(),
            tracker,
            lost: None,
            tracker_lost: false,
            trace: vec![(0.0, stage)],
            pending: None,
            defer_landings: false,
            deferred: None,
            held: Vec::new(),
            follow_beside: BesideMode::Off,
            beside: Beside::default(),
            catching_up: false,
            update_cost: std::time::Duration::ZERO,
            requested_time: 0.0,
            epoch: 0.0,
            advance_steps: 0,
            kinetic: 0.0,
            kinetic_envelope: 0.0,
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

    /// From now on, whether the landing past each saddle-node fold is computed on a thread
    /// of its own (see [`snap`]): the step in which the stages cross a fold then costs no
    /// more than another, and the landing is taken later ([`Simulation::take_landing`], at
    /// the latest [`LANDING_DEADLINE`] after the onset). Off (the default), it is computed in
    /// that step. The onsets, and the events' contents, are the same either way; with it on,
    /// a fold of the landed branch crossed before the landing is taken is met when it is.
    pub fn defer_landings(&mut self, on: bool) {
        self.defer_landings = on;
    }

    /// Whether the update of the followed equilibrium that ends a dynamic step runs on
    /// another thread during the step ([`BesideMode::Off`] by default: a caller that times
    /// its runs by its thread's CPU time, as `ribbon-sim pareto` does, counts the whole of
    /// the work; the realtime node's actuator turns it on): the stage
    /// angles at the step's end are known before it begins, so a copy of the tracker is
    /// brought there on rayon's pool while the step runs, and the step takes its result if
    /// the update it makes is that one. The same results to the bit whatever the mode, and a
    /// step shorter by the update's work (a fifth to a third of a period's at the stages'
    /// speed limit) when a core is free.
    pub fn follow_beside(&mut self, mode: BesideMode) {
        self.follow_beside = mode;
    }

    /// Moves the clock to `time` (s), keeping the state: for a simulation that continues
    /// another one's timeline.
    pub fn shift_clock(&mut self, time: Real) {
        self.epoch = time;
        self.state.time = 0.0;
        self.requested_time = 0.0;
        for p in &mut self.trace {
            p.0 = 0.0;
        }
    }

    /// Simulation time (s).
    pub fn time(&self) -> Real {
        self.epoch + self.state.time
    }

    /// At rest (tracking, the stages settled, no snap under way), moves the clock's origin
    /// to now: the internal times start again from 0, [`Simulation::time`] is unchanged.
    /// Nothing of the motion depends on the times then (one trace point, no step history).
    fn rebase(&mut self) {
        let t = self.state.time;
        if t == 0.0
            || self.mode != Mode::QuasiStatic
            || !self.drive.settled()
            || self.pending.is_some()
            || self.lost.is_some()
        {
            return;
        }
        self.epoch += t;
        self.state.time = 0.0;
        self.requested_time -= t;
        for p in &mut self.trace {
            p.0 -= t;
        }
    }

    /// Whether the motion has settled: no snap in progress, and quasi-static (hybrid) or
    /// a kinetic-energy envelope below [`SETTLED_KINETIC`] of the elastic energy.
    pub fn settled(&self) -> bool {
        self.pending.is_none()
            && (self.mode == Mode::QuasiStatic || self.kinetic_envelope < SETTLED_KINETIC * self.elastic.abs())
    }

    /// The onset (stage angles, time) of a snap in progress, if any.
    pub fn snap_in_progress(&self) -> Option<([Real; 2], Real)> {
        self.pending.as_ref().map(|p| (p.stage, self.epoch + p.time))
    }

    /// The followed quasi-static equilibrium (at the stages' angles as of its last update).
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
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

    /// Advances the simulation by `duration` (s). Quasi-static updates take any length.
    /// Adaptive dynamic steps (`dynamics.adaptive`, implicit integrators) land on the
    /// requested time. Fixed dynamic steps are always `dt` (the explicit integrator is
    /// unstable beyond its limit), so the simulation clock stays within one `dt` behind
    /// the requested time and catches up at the next call. The followed
    /// equilibrium is brought up to date at every quasi-static step, and during dynamics
    /// every [`TRACK_PERIOD`] of simulated time (or [`TRACK_STEPS`] steps) and at each stage
    /// reversal, however the caller slices the time.
    pub fn advance(&mut self, duration: Real) -> Result<(), SimError> {
        self.advance_with(duration, &mut |_, _| false)
    }

    /// [`Simulation::advance`], asking `interrupt` before each dynamic step whether to stop
    /// (its arguments: the dynamic steps this advance has taken so far and the simulated
    /// time). When it says yes the advance ends with [`SimError::Interrupted`]: the state,
    /// the stages and the clock are consistent at the time reached, and a later advance goes
    /// on from there. The steps before an interrupt depend on the inputs alone, so an
    /// interrupt keyed on their count (`|k, _| k == steps`) stops a re-run at the same state
    /// bit for bit: how a replay reproduces a run that the wall clock interrupted.
    pub fn advance_with(
        &mut self,
        duration: Real,
        interrupt: &mut dyn FnMut(usize, Real) -> bool,
    ) -> Result<(), SimError> {
        self.rebase();
        self.requested_time += duration;
        self.advance_steps = 0;
        loop {
            let remaining = self.requested_time - self.state.time;
            let h = match self.mode {
                Mode::QuasiStatic if remaining > CLOCK_SLACK * self.dt => remaining.min(QS_STEP_DTS * self.dt),
                Mode::Dynamic if self.dynamics.adaptive() && remaining > CLOCK_SLACK * self.dt => {
                    remaining.min(self.track_period())
                }
                Mode::Dynamic if remaining >= self.dt * (1.0 - CLOCK_SLACK) => self.dt,
                _ => break,
            };
            self.step(h, interrupt)?;
        }
        Ok(())
    }

    /// Brings the followed equilibrium to the stages now, so that a fold crossed since its
    /// last update begins its snap at once: a caller that must learn of a snap within its own
    /// control period calls this after each [`Simulation::advance`] (the node does, through
    /// [`Simulation::advance_and_catch_up_with`]).
    pub fn catch_up(&mut self) {
        self.update_tracker();
    }

    /// [`Simulation::advance_with`], then [`Simulation::catch_up`]: the same, with the
    /// catch-up's update computed beside the advance's last dynamic step
    /// ([`Simulation::follow_beside`]).
    pub fn advance_and_catch_up_with(
        &mut self,
        duration: Real,
        interrupt: &mut dyn FnMut(usize, Real) -> bool,
    ) -> Result<(), SimError> {
        self.catching_up = true;
        let advanced = self.advance_with(duration, interrupt);
        self.catching_up = false;
        if advanced.is_ok() {
            self.catch_up();
        }
        self.beside.clear();
        advanced
    }

    /// Reports a snap still under way as unfinished (at the end of a run).
    pub fn finish(&mut self) {
        self.update_tracker_with(true);
        let now = self.state.time;
        self.close_snap(SnapEnd::Unfinished, now);
    }

    /// The simulated time between two updates of the followed equilibrium during
    /// dynamics: [`TRACK_PERIOD`], or [`TRACK_STEPS`] steps if longer.
    fn track_period(&self) -> Real {
        let h = if self.dynamics.adaptive() {
            self.dynamics.proposed_dt().unwrap_or(self.dt).min(self.dt)
        } else {
            self.dt
        };
        TRACK_PERIOD.max(TRACK_STEPS * h)
    }

    fn stages_fast(&self) -> bool {
        self.drive.speed.iter().any(|v| v.abs() * self.t_b > FAST_STAGE)
    }

    /// One step of `h` (s). An interrupt leaves the stages where they are at the time
    /// reached.
    fn step(&mut self, h: Real, interrupt: &mut dyn FnMut(usize, Real) -> bool) -> Result<(), SimError> {
        let drive_before = self.drive;
        let t0 = self.state.time;
        let result = self.step_inner(h, interrupt);
        if let Err(SimError::Interrupted { .. }) = result {
            self.drive = drive_before;
            self.drive.advance(self.state.time - t0);
        }
        result
    }

    fn step_inner(&mut self, h: Real, interrupt: &mut dyn FnMut(usize, Real) -> bool) -> Result<(), SimError> {
        self.observed = None;
        self.counters.steps += 1;
        let t0 = self.state.time;
        let start = self.state.rod.stage;
        let speed_before = self.drive.speed;
        let end = self.drive.advance(h);
        if self.mode == Mode::QuasiStatic && self.stages_fast() {
            self.switch_to_dynamic();
        }
        if self.mode == Mode::QuasiStatic {
            self.counters.quasi_static_updates += 1;
            self.trace.push((t0 + h, end));
            return match self.update_tracker() {
                Some((t_on, fold)) => self.snap_from_rest(t_on, fold, end, t0 + h, interrupt),
                None if self.tracker_lost => {
                    // The followed equilibrium was lost without a fold: the dynamics decides
                    // where the ribbon goes (a settled state re-seats the tracker).
                    self.tracker_lost = false;
                    self.switch_to_dynamic();
                    self.dynamic_steps(start, end, h, interrupt)
                }
                None => {
                    // Still on the branch: the state is the followed equilibrium.
                    self.state.rod.clone_from(&self.tracker.state);
                    self.set_quasi_static_rates(t0 + h);
                    Ok(())
                }
            };
        }
        // A stage that reversed or stopped: bring the followed equilibrium to the turning
        // point, so that it follows the stages' path, not its chord.
        let v = self.drive.speed;
        let reversed = (0..2).any(|i| speed_before[i] * v[i] < 0.0 || (speed_before[i] != 0.0 && v[i] == 0.0));
        let due = |sim: &Self, time: Real| time - sim.trace[0].0 >= sim.track_period() * (1.0 - CLOCK_SLACK);
        // (The caller's catch-up follows the advance's last step.)
        let last = self.catching_up && self.requested_time - (t0 + h) <= CLOCK_SLACK * self.dt;
        if reversed || last || due(self, t0 + h) {
            self.start_beside(end);
        }
        let stepped = self.dynamic_steps(start, end, h, interrupt);
        if stepped.is_ok() && (reversed || due(self, self.state.time)) {
            self.update_tracker();
        }
        if stepped.is_err() || !last {
            self.beside.clear();
        }
        stepped
    }

    /// Starts the tracker's update to the stage angles `end` beside the dynamic step that
    /// ends there, if it will be the step's plain update: nothing held for a landing, and a
    /// tracker not already there.
    fn start_beside(&mut self, end: [Real; 2]) {
        let wanted = self.follow_beside != BesideMode::Off;
        if wanted && self.deferred.is_none() && self.held.is_empty() && self.tracker.state.stage != end {
            let wait = self.follow_beside == BesideMode::Always;
            self.beside = Beside::start(&self.tracker, end, self.defers_next_fold(), wait);
        }
    }

    /// A snap that began during quasi-static tracking: the motion starts from the last
    /// stable state at the moment `t_on` the stages passed the fold `fold`, and runs to
    /// `t_end` with the stages moving on linearly to `end`.
    fn snap_from_rest(
        &mut self,
        t_on: Real,
        fold: [Real; 2],
        end: [Real; 2],
        t_end: Real,
        interrupt: &mut dyn FnMut(usize, Real) -> bool,
    ) -> Result<(), SimError> {
        let lost = self.pending.as_ref().map(|p| p.lost.clone()).expect("a snap began");
        self.state = DynState::at_rest(lost, t_on);
        self.mode = Mode::Dynamic;
        self.counters.mode_switches += 1;
        self.dynamics.reset_budget();
        self.kinetic_envelope = 0.0;
        let rest = t_end - t_on;
        if rest > CLOCK_SLACK * self.dt {
            self.dynamic_steps(fold, end, rest, interrupt)
        } else {
            self.state.time = t_end;
            Ok(())
        }
    }

    /// Dynamic steps over `h`, the stages moving linearly from `start` to `end`: adaptive
    /// ones landing on its end, or sub-steps of equal length, at most `dt`; `interrupt` is
    /// asked before each.
    fn dynamic_steps(
        &mut self,
        start: [Real; 2],
        end: [Real; 2],
        h: Real,
        interrupt: &mut dyn FnMut(usize, Real) -> bool,
    ) -> Result<(), SimError> {
        let t_start = self.state.time;
        let path = StagePath {
            t0: t_start,
            t1: t_start + h,
            from: start,
            to: end,
        };
        // Fixed steps: `count` equal sub-steps of at most dt; adaptive ones to the path's end.
        let fixed = (!self.dynamics.adaptive()).then(|| (h / self.dt * (1.0 - CLOCK_SLACK)).ceil().max(1.0) as usize);
        let mut k = 0;
        let mut adaptive_steps = 0usize;
        loop {
            let finished = match fixed {
                Some(count) => k == count,
                None => path.t1 - self.state.time <= 1e-12 * self.dt,
            };
            if finished {
                break;
            }
            if interrupt(self.advance_steps, self.time()) {
                return Err(SimError::Interrupted {
                    time: self.time(),
                    steps: self.advance_steps,
                });
            }
            let stats = match fixed {
                Some(count) => {
                    k += 1;
                    let sub = h / count as Real;
                    let stage = path.at(t_start + k as Real * sub);
                    self.dynamics.step(&mut self.solver, &mut self.state, stage, sub)?
                }
                None if adaptive_steps == MAX_ADAPTIVE_STEPS => {
                    return Err(SimError::StepBudget {
                        time: self.time(),
                        steps: adaptive_steps,
                        interval: h,
                    });
                }
                None => {
                    adaptive_steps += 1;
                    self.dynamics
                        .advance_adaptive(&mut self.solver, &mut self.state, &path, path.t1)?
                }
            };
            self.advance_steps += 1;
            self.count(&stats);
            let stage = self.state.rod.stage;
            if self.trace.last().is_some_and(|p| p.1 != stage) {
                self.trace.push((self.state.time, stage));
            }
            self.after_dynamic_step();
            if self.mode == Mode::QuasiStatic {
                // Settled within this step: track the rest quasi-statically.
                let rest = t_start + h - self.state.time;
                if rest > CLOCK_SLACK * self.dt {
                    self.trace.push((t_start + h, end));
                    match self.update_tracker() {
                        None => {
                            self.state.rod.clone_from(&self.tracker.state);
                            self.set_quasi_static_rates(t_start + h);
                        }
                        Some((t_on, fold)) => return self.snap_from_rest(t_on, fold, end, t_start + h, interrupt),
                    }
                }
                break;
            }
        }
        Ok(())
    }

    fn count(&mut self, stats: &StepStats) {
        let c = &mut self.counters;
        c.dynamic_steps += 1;
        c.newton_iterations += stats.newton_iterations;
        c.retries += stats.retries;
        c.rejected_steps += stats.rejected;
        c.factorizations += stats.factorizations;
    }

    /// Velocities of the quasi-static motion (the stage rate along the branch, for the
    /// energy report), at time `time`.
    fn set_quasi_static_rates(&mut self, time: Real) {
        let [il, ir] = self.solver.model.clamp_theta_indices();
        self.state.v.iter_mut().for_each(|v| *v = 0.0);
        self.state.a.iter_mut().for_each(|a| *a = 0.0);
        self.state.v[il] = -self.drive.speed[0];
        self.state.v[ir] = -self.drive.speed[1];
        self.state.time = time;
        self.state.previous = None;
        self.kinetic = 0.0;
    }

    /// Switches to dynamics from the current equilibrium because the stages are fast.
    fn switch_to_dynamic(&mut self) {
        self.counters.mode_switches += 1;
        self.mode = Mode::Dynamic;
        self.dynamics.reset_budget();
        let model = self.solver.model.clone();
        // The branch's velocity, so that the state does not jump.
        let rate = self.drive.speed;
        if rate != [0.0, 0.0] {
            let dq = self.solver.tangent(&mut self.state.rod, rate);
            for (k, f) in model.free_range().enumerate() {
                self.state.v[f] = dq[k];
            }
        }
    }

    fn after_dynamic_step(&mut self) {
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
        let mass: Real = model.node_mass.iter().sum();
        let rate = self.drive.speed[0].abs().max(self.drive.speed[1].abs());
        // The kinetic energy of the ribbon turning rigidly with the stages: the floor of the
        // quasi-static motion's own.
        let rigid = 0.5 * rate * rate * mass * model.ribbon.arch_radius.powi(2);
        self.record_snap_motion();
        // A snap is over once well past its peak (at its onset the kinetic energy is small
        // too) and the ringing is small.
        let snap_over = self
            .pending
            .as_ref()
            .is_some_and(|p| envelope < SNAP_END_PEAK * p.peak_kinetic && envelope < SNAP_END_KINETIC * elastic);
        // (The followed equilibrium is first brought to the stages: a fold crossed since its
        // last update begins the next snap instead.)
        if snap_over && self.update_tracker_with(true).is_none() {
            let now = self.state.time;
            self.close_snap(SnapEnd::Settled, now);
        }
        let settled =
            self.pending.is_none() && envelope < SETTLED_KINETIC * elastic + 4.0 * rigid && !self.stages_fast();
        if settled && self.hybrid {
            let mut eq = self.state.rod.clone();
            let ok = self.solver.descend_within(&mut eq, SETTLE_DISTANCE, 50).is_ok()
                && self.solver.stability(&mut eq) == 0
                && self.update_tracker_with(true).is_none();
            if ok {
                if self.tracker.distance(&eq, &self.tracker.state) > SETTLE_DISTANCE {
                    self.tracker.reseat(eq.clone());
                }
                self.state.rod = eq;
                self.state.v.iter_mut().for_each(|v| *v = 0.0);
                self.state.a.iter_mut().for_each(|a| *a = 0.0);
                self.state.previous = None;
                self.mode = Mode::QuasiStatic;
                self.counters.mode_switches += 1;
                self.kinetic = 0.0;
                self.kinetic_envelope = 0.0;
            }
        }
    }
}
