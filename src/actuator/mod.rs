//! The virtual actuator: the hybrid simulation as a controller sees it, one control period
//! at a time. It owns what the node shows beyond the simulation's own state: the commanded
//! range, the numbering of snap events, the distance to the next snap ([`foresight`]), the
//! shape and stability at their own cadences, and the recovery from a failed step. The
//! node (`crate::ros`) only moves its [`View`]s and events to and from the middleware.

pub mod foresight;

use crate::Real;
use crate::config::SimConfig;
use crate::dynamics::hybrid::{BesideMode, Mode, SimError, Simulation, SnapEvent};
use crate::observe::{Pose, Shape, Wrench};
use crate::rod::energy::TermEnergies;
use foresight::Foresight;

/// Simulated time between two looks at the shape (self-distance, self-contact: about 1300
/// pairs of cross-sections at N = 50), s.
pub const SHAPE_PERIOD: Real = 1e-2;

/// Simulated time between two stability checks at rest (inverse iteration costs a few
/// solves), s.
pub const STABILITY_PERIOD: Real = 1e-2;

/// One view of the actuator: what the node publishes of a control period.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Simulated time (s).
    pub time: Real,
    /// Stage angles (rad).
    pub stage: [Real; 2],
    /// Setpoints (rad).
    pub setpoint: [Real; 2],
    /// Stage speeds (rad/s).
    pub speed: [Real; 2],
    /// Stage torques `dE/dphi` (N m).
    pub torque: [Real; 2],
    /// `y0` (m).
    pub y0: Real,
    /// Energy by term (J).
    pub energy: TermEnergies,
    /// Kinetic energy (J).
    pub kinetic: Real,
    /// Each stage's wrench on the ribbon.
    pub wrench: [Wrench; 2],
    /// The centerline's poses, clamp centre to clamp centre.
    pub poses: Vec<Pose>,
    /// Negative eigenvalues of the Hessian at rest (-1 during dynamics).
    pub negative: i32,
    /// Lowest eigenvalue at rest (0 during dynamics).
    pub lowest: Real,
    /// Predicted stage travel to the next fold: along the motion, then each stage alone
    /// (positive, negative), rad, -1 where none or unknown.
    pub margins: [Real; 5],
    /// The onset of a snap under way (stage angles, rad).
    pub snapping: Option<[Real; 2]>,
    /// The shape as of the last look ([`SHAPE_PERIOD`]).
    pub shape: Option<Shape>,
    /// Quasi-static or dynamic.
    pub mode: Mode,
    /// The energy terms of the scene.
    pub active_terms: Vec<String>,
    /// Steps retried smaller so far.
    pub retries: u64,
}

/// A snap event and its number (from 1 since the last reset).
#[derive(Debug, Clone, PartialEq)]
pub struct NumberedEvent {
    /// The number.
    pub sequence: u32,
    /// The event.
    pub event: SnapEvent,
}

/// What a control period did that its caller should tell the user.
#[derive(Debug, Clone, PartialEq)]
pub enum Notice {
    /// The ribbon began to touch itself (reported once per episode; the model does not
    /// resolve contact).
    SelfContact {
        /// Stage angles (rad).
        stage: [Real; 2],
        /// The closest cross-sections' gap over the thickness.
        gap_over_h: Real,
    },
    /// A step failed; the actuator restarted from the equilibrium at the stage angles.
    Restarted(String),
    /// The caller's interrupt stopped the period after this many dynamic steps
    /// ([`Actuator::period_with`]).
    Interrupted {
        /// Dynamic steps taken in the period.
        steps: usize,
    },
}

/// The hybrid simulation with its observers, stepped by [`Actuator::period`]. A copy goes on
/// from the same state, and shares the scout and a landing under way with the original (what
/// a loop that runs ahead of the wall clock keeps, to go back to when a command comes).
#[derive(Debug, Clone)]
pub struct Actuator {
    sim: Simulation,
    cfg: SimConfig,
    terms: Vec<String>,
    max_angle: Real,
    sequence: u32,
    foresight: Foresight,
    last_shape: Real,
    shape: Option<Shape>,
    in_contact: bool,
    last_stability: Real,
    stability: (i32, Real),
    defer_landings: bool,
}

/// A simulation that serves a loop paced to the wall clock, or not: its landings off the
/// thread, and the followed equilibrium's update at the end of each period beside the period's
/// dynamics ([`Simulation::follow_beside`]).
fn serve_realtime(sim: &mut Simulation, on: bool) {
    sim.defer_landings(on);
    sim.follow_beside(if on { BesideMode::WhenFree } else { BesideMode::Off });
}

impl Actuator {
    /// Builds the actuator of `cfg`, its setpoints limited to `±max_angle` (rad).
    pub fn new(cfg: &SimConfig, max_angle: Real) -> Result<Self, SimError> {
        let sim = Simulation::new(cfg)?;
        let terms = crate::scene::terms(cfg).0.into_iter().map(|t| t.name).collect();
        Ok(Self {
            foresight: Foresight::new(&sim),
            sim,
            cfg: cfg.clone(),
            terms,
            max_angle,
            sequence: 0,
            last_shape: -1.0,
            shape: None,
            in_contact: false,
            last_stability: -1.0,
            stability: (-1, 0.0),
            defer_landings: false,
        })
    }

    /// Whether the actuator serves a loop paced to the wall clock, from now on and after
    /// every reset: the landing past each fold is then computed off the control thread
    /// ([`Simulation::defer_landings`]), so that a control period in which a snap begins is
    /// no longer than another (the landing is taken by [`Actuator::take_landing`], or when
    /// the simulation needs it), the followed equilibrium's update that ends each period
    /// runs beside the period's dynamics when a core is free ([`Simulation::follow_beside`]),
    /// and the scout runs below the loop's priority ([`crate::background`]).
    pub fn defer_landings(&mut self, on: bool) {
        self.defer_landings = on;
        serve_realtime(&mut self.sim, on);
        if on {
            self.foresight.beside_realtime_loop();
        }
    }

    /// Whether a landing computed off the thread has finished and waits to be taken.
    pub fn landing_ready(&self) -> bool {
        self.sim.landing_ready()
    }

    /// Takes the landing computed off the thread (waiting for it if need be), so that the
    /// followed equilibrium is up to date.
    pub fn take_landing(&mut self) {
        self.sim.take_landing();
    }

    /// Replaces the ribbon by the base state of `cfg` (the clock goes on, so stamps stay
    /// monotonic). A snap under way is returned first, as unfinished; the numbering of
    /// events starts again.
    pub fn reset(&mut self, cfg: &SimConfig, max_angle: Real) -> Result<Vec<NumberedEvent>, SimError> {
        let mut next = Self::new(cfg, max_angle)?;
        next.defer_landings(self.defer_landings);
        self.sim.finish();
        let unfinished = self.take_events();
        next.sim.shift_clock(self.sim.time());
        *self = next;
        Ok(unfinished)
    }

    /// Simulated time (s).
    pub fn time(&self) -> Real {
        self.sim.time()
    }

    /// The bending time scale `t_b` (s).
    pub fn t_b(&self) -> Real {
        self.sim.t_b
    }

    /// The rod's segments.
    pub fn segments(&self) -> usize {
        self.sim.solver.model.segments
    }

    /// The simulation.
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// Nothing will change but the clock until a command: the equilibrium is followed and
    /// the stages are settled. (The scout's answers, which come on the wall clock, only
    /// change the margins: [`Actuator::fresh_margins`].)
    pub fn at_rest(&self) -> bool {
        self.sim.mode == Mode::QuasiStatic && self.sim.drive.settled()
    }

    /// The margins of the distance to snap, if the scout has answered since they were last
    /// read (at rest the rest of a [`View`] holds).
    pub fn fresh_margins(&mut self) -> Option<[Real; 5]> {
        self.foresight.has_news().then(|| self.foresight.update(&self.sim))
    }

    /// The setpoints (rad), as limited.
    pub fn setpoint(&self) -> [Real; 2] {
        self.sim.drive.target
    }

    /// Whether snap events wait to be taken.
    pub fn has_events(&self) -> bool {
        !self.sim.events.is_empty()
    }

    /// Sets the setpoints, each limited to `±max_angle`; returns whether one was limited.
    pub fn command(&mut self, mut setpoint: [Real; 2]) -> bool {
        let mut clamped = false;
        for p in &mut setpoint {
            if p.abs() > self.max_angle {
                *p = p.signum() * self.max_angle;
                clamped = true;
            }
        }
        let _ = self.sim.command(setpoint);
        clamped
    }

    /// Advances by one control period of `period` (s), then brings the followed
    /// equilibrium to the stages, so that a snap begun in this period is in this period's
    /// [`View`]. A failed step never stops the actuator: it starts again from the
    /// equilibrium at the current stage angles (same configuration), and says so.
    pub fn period(&mut self, period: Real) -> Option<Notice> {
        self.period_with(period, &mut |_, _| false)
    }

    /// [`Actuator::period`], with an interrupt asked before each dynamic step
    /// ([`Simulation::advance_with`]): an interrupted period stops where it is, consistent,
    /// and says after how many steps ([`Notice::Interrupted`]); the next period goes on from
    /// there.
    pub fn period_with(&mut self, period: Real, interrupt: &mut dyn FnMut(usize, Real) -> bool) -> Option<Notice> {
        let e = self.sim.advance_and_catch_up_with(period, interrupt).err()?;
        if let SimError::Interrupted { steps, .. } = e {
            return Some(Notice::Interrupted { steps });
        }
        let stage = self.sim.state.rod.stage;
        let time = self.sim.time();
        if let Ok(mut s) = Simulation::new(&self.cfg) {
            s.shift_clock(time);
            serve_realtime(&mut s, self.defer_landings);
            let _ = s.command(stage);
            self.sim = s;
        }
        Some(Notice::Restarted(format!(
            "{e}; restarting from the equilibrium at the current stage angles"
        )))
    }

    /// The view of the current state: the shape every [`SHAPE_PERIOD`], the stability at
    /// rest every [`STABILITY_PERIOD`], the distance to snap as the scout knows it. Returns
    /// a self-contact that began, if any.
    pub fn view(&mut self) -> (View, Option<Notice>) {
        let sim = &mut self.sim;
        let mut notice = None;
        if sim.time() - self.last_shape >= SHAPE_PERIOD {
            self.last_shape = sim.time();
            let s = sim.solver.shape(&mut sim.state.rod);
            let touching = s.surface_gap_over_h < 1.0;
            if touching && !self.in_contact {
                notice = Some(Notice::SelfContact {
                    stage: sim.state.rod.stage,
                    gap_over_h: s.surface_gap_over_h,
                });
            }
            self.in_contact = touching;
            self.shape = Some(s);
        }
        if sim.mode == Mode::QuasiStatic && sim.time() - self.last_stability >= STABILITY_PERIOD {
            let neg = sim.solver.stability(&mut sim.state.rod) as i32;
            let lambda = sim.solver.lowest_eigenvalue(&mut sim.state.rod);
            self.stability = (neg, lambda);
            self.last_stability = sim.time();
        } else if sim.mode == Mode::Dynamic {
            self.stability = (-1, 0.0);
        }
        let margins = self.foresight.update(sim);
        let snapping = sim.snap_in_progress().map(|(stage, _)| stage);
        let obs = sim.observe();
        let poses = crate::observe::poses(&sim.solver.model, &sim.state.rod, &sim.solver.eval.kin);
        let view = View {
            time: sim.time(),
            stage: obs.stage,
            setpoint: sim.drive.target,
            speed: sim.drive.speed,
            torque: obs.stage_torque,
            y0: obs.y0,
            energy: obs.energy,
            kinetic: sim.kinetic_energy(),
            wrench: obs.wrench,
            poses,
            negative: self.stability.0,
            lowest: self.stability.1,
            margins,
            snapping,
            shape: self.shape,
            mode: sim.mode,
            active_terms: self.terms.clone(),
            retries: sim.counters.retries as u64,
        };
        (view, notice)
    }

    /// The snap events since the last call, numbered on.
    pub fn take_events(&mut self) -> Vec<NumberedEvent> {
        let sequence = &mut self.sequence;
        self.sim
            .events
            .drain(..)
            .map(|event| {
                *sequence += 1;
                NumberedEvent {
                    sequence: *sequence,
                    event,
                }
            })
            .collect()
    }

    /// Events numbered so far since the last reset.
    pub fn events_so_far(&self) -> u32 {
        self.sequence
    }
}
