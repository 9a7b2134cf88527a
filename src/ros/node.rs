//! The `ribbon_actuator` node: the hybrid simulation on its own thread, and a ROS 2 shell
//! (ros2-client over RustDDS, on tokio) that only moves messages.
//!
//! Commands are latest-wins setpoints shared with the simulation thread; the simulation
//! publishes snapshots that the shell's timers serialize at their own rates, so a slow or
//! absent subscriber never stalls the simulation.
//!
//! Topics (relative to the node's namespace), QoS reliable, volatile, keep-last 10 unless
//! said (the rclpy defaults):
//! - in: `commands` (std_msgs/Float64MultiArray, [phi_left, phi_right] rad),
//!   `left_stage/command`, `right_stage/command` (std_msgs/Float64, rad);
//! - out: `joint_states` (sensor_msgs/JointState), `centerline` (geometry_msgs/PoseArray),
//!   `markers` (visualization_msgs/Marker, the ribbon as a triangle strip),
//!   `left_stage/wrench`, `right_stage/wrench` (geometry_msgs/WrenchStamped), `state`
//!   (ribbon_actuator/RibbonState), `snap_events` (ribbon_actuator/SnapEvent, reliable,
//!   transient local, keep-last 100), `/clock` (rosgraph_msgs/Clock, fast mode only);
//! - service: `reset` (std_srvs/Trigger).

use super::msg::{self, Header};
use crate::Real;
use crate::dynamics::hybrid::{Mode, Simulation};
use crate::params::{CLOCK_MODES, ParamMap, ParamValue, SimConfig, spec};
use crate::rod::RodModel;
use crate::solver::map::{Scout, ScoutRequest};
use crate::solver::sweep::path_at;
use crate::stream::{StatePublisher, StepState};
use futures::StreamExt;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};
use ros2_client::builtin_interfaces::Time;
use ros2_client::{
    MessageTypeName, Name, NodeName, NodeOptions, ParameterValue, QosProfile, ServiceMapping, ServiceTypeName,
};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Settings of the node beyond the simulation's.
#[derive(Debug, Clone)]
pub struct NodeSettings {
    /// Node name.
    pub name: String,
    /// Namespace.
    pub namespace: String,
    /// ROS domain.
    pub domain: u16,
    /// Restrict DDS to 127.0.0.1.
    pub localhost_only: bool,
    /// All parameters.
    pub params: ParamMap,
}

/// What the simulation thread shares with the ROS shell.
#[derive(Debug, Default)]
struct Shared {
    setpoint: Option<[Real; 2]>,
    reset: Vec<std::sync::mpsc::Sender<msg::TriggerResponse>>,
    snapshot: Option<Snapshot>,
    /// Snapshots of the control steps in which a snap began, published at once.
    onsets: Vec<Snapshot>,
    events: Vec<msg::SnapEvent>,
    rejected: u64,
    stop: bool,
    params: Option<ParamMap>,
}

/// [`Shared`] and the simulation thread's wake-up: an idle simulation waits on it for a
/// command, a reset, new parameters or the stop, at most [`IDLE_SLEEP_MS`].
#[derive(Debug, Default)]
struct Link {
    state: Mutex<Shared>,
    wake: std::sync::Condvar,
    /// Wakes the shell's state publisher when a snap begins.
    onset: tokio::sync::Notify,
}

impl Link {
    fn lock(&self) -> std::sync::LockResult<std::sync::MutexGuard<'_, Shared>> {
        self.state.lock()
    }

    /// Wakes the simulation thread if it is waiting.
    fn wake(&self) {
        self.wake.notify_all();
    }

    /// Waits up to `timeout` for news for the simulation thread.
    fn wait_for_news(&self, timeout: Duration) {
        let guard = self.state.lock().unwrap();
        let _ = self.wake.wait_timeout_while(guard, timeout, |s| {
            s.setpoint.is_none() && s.reset.is_empty() && !s.stop && s.params.is_none()
        });
    }
}

/// One published view of the simulation.
#[derive(Debug, Clone, PartialEq)]
struct Snapshot {
    time: Real,
    stage: [Real; 2],
    setpoint: [Real; 2],
    speed: [Real; 2],
    torque: [Real; 2],
    y0: Real,
    energy: crate::rod::energy::TermEnergies,
    kinetic: Real,
    wrench: [crate::observe::Wrench; 2],
    poses: Vec<msg::Pose>,
    negative: i32,
    lowest: Real,
    /// Predicted stage travel to the next fold: along the motion, then each stage alone
    /// (positive, negative), rad, -1 where none or unknown.
    margins: [Real; 5],
    /// The onset of a snap under way (stage angles, rad).
    snapping: Option<[Real; 2]>,
    shape: Option<crate::observe::Shape>,
    mode: Mode,
    active_terms: Vec<String>,
    rtf: Real,
    retries: u64,
    overruns: u64,
}

fn stamp(t: Real) -> Time {
    let t = if t.is_finite() && t > 0.0 { t } else { 0.0 };
    let sec = t.floor();
    Time::new(sec as i32, (((t - sec) * 1e9) as u32).min(999_999_999))
}

/// Every number of `x` finite, or `fallback`.
fn finite_or(x: Real, fallback: Real) -> Real {
    if x.is_finite() { x } else { fallback }
}

/// The `snap_events` message of a snap.
fn snap_event(e: &crate::dynamics::hybrid::SnapEvent, sequence: u32, t_b: Real) -> msg::SnapEvent {
    msg::SnapEvent {
        stamp: stamp(e.time),
        sequence,
        phi_left: finite_or(e.stage_at_onset[0], 0.0),
        phi_right: finite_or(e.stage_at_onset[1], 0.0),
        y0_before: finite_or(e.y0_before, 0.0),
        y0_after: finite_or(e.y0_after, 0.0),
        energy_released: finite_or(e.energy_released, 0.0),
        peak_kinetic_energy: finite_or(e.peak_kinetic_energy, 0.0),
        duration: finite_or(e.duration, 0.0),
        duration_over_tb: finite_or(e.duration / t_b, 0.0),
        transit_time: e.transit_time.map_or(-1.0, |t| finite_or(t, -1.0)),
        kind: e.kind.name().into(),
        end: e.end.name().into(),
    }
}

/// The simulation's snaps so far as `snap_events` messages, numbered on from `sequence`.
fn drain_events(sim: &mut Simulation, sequence: &mut u32, t_b: Real) -> Vec<msg::SnapEvent> {
    sim.events
        .drain(..)
        .map(|e| {
            *sequence += 1;
            snap_event(&e, *sequence, t_b)
        })
        .collect()
}

/// The `state` message of a snapshot.
fn ribbon_state(s: &Snapshot, rejected: u64) -> msg::RibbonState {
    let e = &s.energy;
    msg::RibbonState {
        stamp: stamp(s.time),
        phi_left: finite_or(s.stage[0], 0.0),
        phi_right: finite_or(s.stage[1], 0.0),
        setpoint_left: finite_or(s.setpoint[0], 0.0),
        setpoint_right: finite_or(s.setpoint[1], 0.0),
        speed_left: finite_or(s.speed[0], 0.0),
        speed_right: finite_or(s.speed[1], 0.0),
        torque_left: finite_or(s.torque[0], 0.0),
        torque_right: finite_or(s.torque[1], 0.0),
        y0: finite_or(s.y0, 0.0),
        elastic_energy: finite_or(e.elastic(), 0.0),
        stretch_energy: finite_or(e.stretch, 0.0),
        bend_energy: finite_or(e.bend, 0.0),
        twist_energy: finite_or(e.twist, 0.0),
        ribbon_stretch_energy: finite_or(e.ribbon_stretch, 0.0),
        gravity_energy: finite_or(e.gravity, 0.0),
        kinetic_energy: finite_or(s.kinetic, 0.0),
        negative_eigenvalues: s.negative,
        lowest_eigenvalue: finite_or(s.lowest, 0.0),
        snapping: s.snapping.is_some(),
        snap_onset_left: s.snapping.map_or(0.0, |p| finite_or(p[0], 0.0)),
        snap_onset_right: s.snapping.map_or(0.0, |p| finite_or(p[1], 0.0)),
        distance_to_snap: finite_or(s.margins[0], -1.0),
        margin_left_positive: finite_or(s.margins[1], -1.0),
        margin_left_negative: finite_or(s.margins[2], -1.0),
        margin_right_positive: finite_or(s.margins[3], -1.0),
        margin_right_negative: finite_or(s.margins[4], -1.0),
        min_distance_over_w: s.shape.map_or(-1.0, |x| finite_or(x.min_distance_over_w, -1.0)),
        self_contact: s.shape.is_some_and(|x| x.surface_gap_over_h < 1.0),
        mode: match s.mode {
            Mode::QuasiStatic => "quasi-static".into(),
            Mode::Dynamic => "dynamic".into(),
        },
        active_terms: s.active_terms.clone(),
        sim_time: finite_or(s.time, 0.0),
        real_time_factor: finite_or(s.rtf, 0.0),
        rejected_commands: rejected,
        solver_retries: s.retries,
        overruns: s.overruns,
    }
}

/// Poses of the centerline: the clamp centres and nodes, oriented by the material frames
/// (averaged over the two edges at a node).
fn poses(sim: &Simulation) -> Vec<msg::Pose> {
    let kin = &sim.solver.eval.kin;
    let model = &sim.solver.model;
    let pts = crate::observe::centerline(model, &sim.state.rod);
    let n = model.segments;
    let frame = |d1: nalgebra::Vector3<Real>, d3: nalgebra::Vector3<Real>| {
        let d3 = d3.normalize();
        let d1 = (d1 - d3 * d3.dot(&d1)).normalize();
        let d2 = d3.cross(&d1);
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            d1, d2, d3,
        ])));
        msg::Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }
    };
    (0..pts.len())
        .map(|k| {
            let orientation = if k == 0 || k == n + 1 || kin.d1.len() <= n {
                let e = if k == 0 {
                    0
                } else {
                    n.min(kin.d1.len().saturating_sub(1))
                };
                frame(
                    kin.d1.get(e).copied().unwrap_or_default(),
                    kin.tangent.get(e).copied().unwrap_or_else(nalgebra::Vector3::z),
                )
            } else {
                frame(kin.d1[k - 1] + kin.d1[k], kin.tangent[k - 1] + kin.tangent[k])
            };
            let p = pts[k];
            msg::Pose {
                position: msg::Point { x: p.x, y: p.y, z: p.z },
                orientation,
            }
        })
        .collect()
}

/// Stage travel to the next fold, kept up to date by a [`Scout`] thread: along the line
/// from the stage angles to the setpoints (at rest: along the last motion), and for each
/// stage alone. The fold along a line is a fixed point of the stage plane, so the remaining
/// travel to it is exact as long as the stages keep to that line and the ribbon to its
/// branch; a new question is asked when either changes, and when the stages have moved
/// [`FORESIGHT_REFRESH`] from where the last one was asked and its answer is
/// [`FORESIGHT_PAUSE`] old (the single-stage margins are those of that point).
struct Foresight {
    scout: Scout,
    /// The last questions, the latest last.
    history: std::collections::VecDeque<Question>,
    next_id: u64,
    last_direction: Option<[Real; 2]>,
    snaps: usize,
    /// The tag of the answer last read, and when it was first read.
    shown: u64,
    answered_at: Instant,
}

/// A question put to the scout.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Question {
    /// Its tag.
    id: u64,
    /// The line of motion.
    direction: Option<[Real; 2]>,
    /// The branch: snaps so far.
    snaps: usize,
    /// Where it was asked (rad).
    origin: [Real; 2],
}

/// Stage travel (rad) after which the single-stage margins are asked for again.
const FORESIGHT_REFRESH: Real = 2.0 * std::f64::consts::PI / 180.0;

/// Wall time after an answer before the scout is asked again only because the stages moved.
const FORESIGHT_PAUSE: Duration = Duration::from_secs(1);

/// How far ahead the scout looks (rad): a full turn (one stage alone snaps at about 210 deg).
const FORESIGHT_HORIZON: Real = 2.0 * std::f64::consts::PI;

impl Foresight {
    fn new(sim: &Simulation) -> Self {
        Self {
            scout: Scout::start(sim.solver.clone(), FORESIGHT_HORIZON),
            history: std::collections::VecDeque::new(),
            next_id: 0,
            last_direction: None,
            snaps: 0,
            shown: 0,
            answered_at: Instant::now(),
        }
    }

    /// Whether the scout has answered since the margins were last read.
    fn has_news(&self) -> bool {
        self.scout.answer().is_some_and(|a| a.id != self.shown)
    }

    /// Asks what is needed and returns the margins: along the motion, then left +, left -,
    /// right +, right - (rad; -1 where none or not yet known).
    fn update(&mut self, sim: &Simulation) -> [Real; 5] {
        let stage = sim.drive.angle;
        let d = [sim.drive.target[0] - stage[0], sim.drive.target[1] - stage[1]];
        let n = d[0].abs().max(d[1].abs());
        if n > 1e-9 {
            self.last_direction = Some([d[0] / n, d[1] / n]);
        }
        self.snaps += sim.events.len();
        let direction = self.last_direction;
        let tracked = &sim.tracker().state;
        // A new line or branch: ask at once (the fold along the line must be that line's).
        // Only moved on: ask when the last answer is in and at least FORESIGHT_PAUSE old, so
        // that the scout, about 0.4 s of a core per answer at N = 50, takes at most a third
        // of the other core while the stages keep moving.
        let answered = self.scout.answer().map(|a| a.id);
        let stale = self.history.back().is_none_or(|q| {
            let moved = (tracked.stage[0] - q.origin[0])
                .abs()
                .max((tracked.stage[1] - q.origin[1]).abs())
                > FORESIGHT_REFRESH;
            q.direction != direction
                || q.snaps != self.snaps
                || (moved && answered == Some(q.id) && self.answered_at.elapsed() >= FORESIGHT_PAUSE)
        });
        if stale && sim.snap_in_progress().is_none() {
            self.next_id += 1;
            if self.history.len() == 16 {
                self.history.pop_front();
            }
            self.history.push_back(Question {
                id: self.next_id,
                direction,
                snaps: self.snaps,
                origin: tracked.stage,
            });
            self.scout.ask(ScoutRequest {
                id: self.next_id,
                state: tracked.clone(),
                direction,
            });
        }
        let mut out = [-1.0; 5];
        let Some(answer) = self.scout.answer() else { return out };
        if answer.id != self.shown {
            self.answered_at = Instant::now();
        }
        self.shown = answer.id;
        // An answer to an older question still holds if it was asked on the same branch
        // (the single-stage margins are those of its origin), and for the fold along the
        // line if on the same line.
        let Some(q) = self.history.iter().find(|q| q.id == answer.id) else {
            return out;
        };
        if q.snaps != self.snaps {
            return out;
        }
        if let (Some(f), Some(u), true) = (answer.fold_along, q.direction, q.direction == direction) {
            let remaining = path_at([f[0] - stage[0], f[1] - stage[1]], u);
            if remaining >= 0.0 {
                out[0] = remaining;
            }
        }
        let m = answer.margins;
        for (k, v) in [m.left[0], m.left[1], m.right[0], m.right[1]].into_iter().enumerate() {
            out[k + 1] = v.unwrap_or(-1.0);
        }
        out
    }
}

/// The simulation thread: steps the simulation at the control period, applies the latest
/// setpoint, resets on request, and leaves snapshots and snap events in `shared`.
fn simulation_thread(shared: Arc<Link>, mut params: ParamMap, fast: bool, stream_name: Option<String>) {
    let period: Real = 1e-3;
    // The zero-copy stream: opened here (iceoryx2 ports stay on their thread). If it cannot
    // be opened the node goes on without it, and says why.
    let mut stream = stream_name.and_then(|name| match StatePublisher::open(&name) {
        Ok(p) => Some(p),
        Err(e) => {
            eprintln!("ribbon_actuator: {e}; the zero-copy state stream is off");
            None
        }
    });
    let mut stream_failures = Warner::default();
    let mut step_state = Box::<StepState>::default();
    // The simulation and the names of its energy terms (they change only with a reset).
    let build = |p: &ParamMap| -> Option<(Simulation, Vec<String>)> {
        let cfg = SimConfig::from_params(p).ok()?;
        let terms = crate::scene::terms(&cfg).0.into_iter().map(|t| t.name).collect();
        Some((Simulation::new(&cfg).ok()?, terms))
    };
    let Some((mut sim, mut terms)) = build(&params) else {
        eprintln!("ribbon_actuator: the configuration cannot be simulated");
        shared.lock().unwrap().stop = true;
        return;
    };
    let mut max_angle = params.double("command.max_angle").unwrap_or(1e3);
    let mut t_b = sim.t_b;
    let mut clock = Timekeeper::new(period, fast, sim.time());
    let mut wall_origin = Instant::now();
    let mut sim_origin = 0.0;
    let mut sequence = 0u32;
    let mut last_stability = -1.0f64;
    let mut stability = (-1i32, 0.0f64);
    let mut foresight = Foresight::new(&sim);
    let mut last_onset: Option<[Real; 2]> = None;
    let mut has_snapshot = false;
    let mut last_shape = -1.0f64;
    let mut shape: Option<crate::observe::Shape> = None;
    let mut in_contact = false;
    loop {
        let (setpoint, resets, stop, new_params) = {
            let mut s = shared.lock().unwrap();
            (s.setpoint.take(), std::mem::take(&mut s.reset), s.stop, s.params.take())
        };
        if stop {
            break;
        }
        if let Some(p) = new_params {
            params = p;
        }
        let reset_done = !resets.is_empty();
        if reset_done {
            let reply = match build(&params) {
                Some((mut s, new_terms)) => {
                    // A snap under way is reported, as unfinished, before the ribbon goes.
                    sim.finish();
                    let unfinished = drain_events(&mut sim, &mut sequence, t_b);
                    shared.lock().unwrap().events.extend(unfinished);
                    terms = new_terms;
                    // The clock goes on: stamps stay monotonic across a reset.
                    s.shift_clock(sim.state.time);
                    sim = s;
                    t_b = sim.t_b;
                    max_angle = params.double("command.max_angle").unwrap_or(1e3);
                    sequence = 0;
                    wall_origin = Instant::now();
                    sim_origin = sim.time();
                    foresight = Foresight::new(&sim);
                    last_shape = -1.0;
                    in_contact = false;
                    msg::TriggerResponse {
                        success: true,
                        message: "reset to the base state; the current parameters apply".into(),
                    }
                }
                None => msg::TriggerResponse {
                    success: false,
                    message: "the current parameters cannot be simulated; kept the old ribbon".into(),
                },
            };
            for r in resets {
                let _ = r.send(reply.clone());
            }
        }
        // At rest (tracking, stages settled, no new command or reset) nothing changes but
        // the clock: keep the last snapshot and skip the observables.
        let idle = sim.mode == Mode::QuasiStatic
            && sim.drive.settled()
            && setpoint.is_none()
            && !reset_done
            && has_snapshot
            && !foresight.has_news();
        if let Some(mut sp) = setpoint {
            let mut clamped = false;
            for p in &mut sp {
                if p.abs() > max_angle {
                    *p = p.signum() * max_angle;
                    clamped = true;
                }
            }
            if clamped {
                shared.lock().unwrap().rejected += 1;
            }
            let _ = sim.command(sp);
        }
        // (Then the followed equilibrium is brought to the stages: a snap begun in this
        // control step is in this step's snapshot.)
        let work = Instant::now();
        if let Err(e) = sim.advance(period).map(|()| sim.catch_up()) {
            // Never stop on a failed step: start again from the equilibrium at the current
            // stage angles, and say so.
            eprintln!("ribbon_actuator: {e}; restarting from the equilibrium at the current stage angles");
            let stage = sim.state.rod.stage;
            let time = sim.time();
            if let Some((mut s, _)) = build(&params) {
                s.shift_clock(time);
                let _ = s.command(stage);
                sim = s;
            }
        }
        if idle && sim.events.is_empty() {
            clock.tick(sim.time(), work.elapsed(), &mut sim_origin, &mut wall_origin);
            if let Some(snap) = shared.lock().unwrap().snapshot.as_mut() {
                snap.time = sim.time();
                snap.rtf = clock.real_time_factor();
                snap.overruns = clock.overruns;
            }
            step_state.sim_time = sim.time();
            publish_step(&mut stream, &step_state, &mut stream_failures);
            // At rest, wake less often: the simulation catches up (cheaply) afterwards.
            if !fast && sim.time() - sim_origin >= wall_origin.elapsed().as_secs_f64() {
                shared.wait_for_news(Duration::from_millis(IDLE_SLEEP_MS));
            }
            pace(&sim, sim_origin, wall_origin, fast);
            continue;
        }
        // The shape (self-distance, self-contact) every 10 ms of sim time: 1300 pairs of
        // cross-sections. Contact is reported, once per episode, not resolved.
        if sim.time() - last_shape >= 1e-2 {
            last_shape = sim.time();
            let s = sim.solver.shape(&mut sim.state.rod);
            let touching = s.surface_gap_over_h < 1.0;
            if touching && !in_contact {
                eprintln!(
                    "ribbon_actuator: self-contact at phi = ({:.2}, {:.2}) deg (cross-sections {:.2} h apart); the model does not resolve contact",
                    sim.state.rod.stage[0].to_degrees(),
                    sim.state.rod.stage[1].to_degrees(),
                    s.surface_gap_over_h
                );
            }
            in_contact = touching;
            shape = Some(s);
        }
        // Stability at most every 10 ms (inverse iteration costs a few solves).
        if sim.mode == Mode::QuasiStatic && sim.time() - last_stability >= 1e-2 {
            let neg = sim.solver.stability(&mut sim.state.rod) as i32;
            let (lambda, _) = sim.solver.lowest_mode(&mut sim.state.rod);
            stability = (neg, lambda);
            last_stability = sim.time();
        } else if sim.mode == Mode::Dynamic {
            stability = (-1, 0.0);
        }
        let margins = foresight.update(&sim);
        let snapping = sim.snap_in_progress().map(|(stage, _)| stage);
        let obs = sim.observe();
        let events = drain_events(&mut sim, &mut sequence, t_b);
        let snapshot = Snapshot {
            time: sim.time(),
            stage: obs.stage,
            setpoint: sim.drive.target,
            speed: sim.drive.speed,
            torque: obs.stage_torque,
            y0: obs.y0,
            energy: obs.energy,
            kinetic: sim.kinetic_energy(),
            wrench: obs.wrench,
            poses: poses(&sim),
            negative: stability.0,
            lowest: stability.1,
            margins,
            snapping,
            shape,
            mode: sim.mode,
            active_terms: terms.clone(),
            rtf: clock.real_time_factor(),
            retries: sim.counters.retries as u64,
            overruns: clock.overruns,
        };
        if stream.is_some() {
            fill_step_state(&mut step_state, &snapshot, sim.solver.model.segments, sequence);
            publish_step(&mut stream, &step_state, &mut stream_failures);
        }
        // A new onset (also one that ends the snap before it).
        let began = snapshot.snapping.is_some() && snapshot.snapping != last_onset;
        last_onset = snapshot.snapping;
        {
            let mut s = shared.lock().unwrap();
            if began {
                s.onsets.push(snapshot.clone());
            }
            s.snapshot = Some(snapshot);
            s.events.extend(events);
        }
        if began {
            shared.onset.notify_one();
        }
        has_snapshot = true;
        clock.tick(sim.time(), work.elapsed(), &mut sim_origin, &mut wall_origin);
        pace(&sim, sim_origin, wall_origin, fast);
    }
}

/// The stream's copy of a snapshot (the sequence number and send time are the publisher's).
fn fill_step_state(out: &mut StepState, snap: &Snapshot, segments: usize, snaps: u32) {
    out.sim_time = snap.time;
    out.stage = snap.stage;
    out.setpoint = snap.setpoint;
    out.speed = snap.speed;
    out.torque = snap.torque;
    out.y0 = snap.y0;
    out.elastic_energy = snap.energy.elastic();
    out.kinetic_energy = snap.kinetic;
    out.mode = match snap.mode {
        Mode::QuasiStatic => crate::stream::MODE_QUASI_STATIC,
        Mode::Dynamic => crate::stream::MODE_DYNAMIC,
    };
    out.snaps = snaps;
    out.snapping = u32::from(snap.snapping.is_some());
    out.snap_onset = snap.snapping.map_or([0.0; 2], |p| p.map(|x| finite_or(x, 0.0)));
    out.segments = segments as u32;
    let count = snap.poses.len().min(crate::stream::MAX_POSES);
    out.pose_count = count as u32;
    for (k, p) in snap.poses.iter().take(count).enumerate() {
        out.positions[k] = [p.position.x, p.position.y, p.position.z];
        out.orientations[k] = [p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w];
    }
}

/// Sends one step on the stream; a failure is logged (rate limited) and the step goes on.
fn publish_step(stream: &mut Option<StatePublisher>, state: &StepState, log: &mut Warner) {
    if let Some(p) = stream.as_mut()
        && let Err(e) = p.publish(state)
    {
        log.warn(&e.to_string());
    }
}

/// How often a publishing task with no subscriber looks again: a new subscriber's first
/// message follows the node's discovery of it by at most this plus one publishing period
/// (the README's 0.1 s with room: 25 + 33 ms at the centerline's 30 Hz). A look is a count
/// of matched readers, nothing serialized.
const UNHEARD_TOPIC_CHECK: Duration = Duration::from_millis(25);

/// Longest wait of an idle realtime loop (ms); a command, reset or parameter change ends it
/// at once.
const IDLE_SLEEP_MS: u64 = 5;

/// Most the realtime simulation may fall behind the wall clock (s) before it gives up the
/// backlog: past this it re-anchors its clock (simulated time then runs slower than wall
/// time, and says so) instead of racing to catch up.
const MAX_LAG: Real = 0.25;

/// The node's honest clock: the real-time factor over the last second, the control periods
/// that overran, and at most one log line a second while the simulation falls behind.
#[derive(Debug)]
struct Timekeeper {
    period: Real,
    fast: bool,
    /// The start of the current window (wall, sim time), the last window's factor, and the
    /// latest simulated time.
    window: (Instant, Real),
    rtf: Option<Real>,
    latest: Real,
    /// Control periods whose simulation took longer than the period (realtime mode).
    overruns: u64,
    warner: Warner,
}

impl Timekeeper {
    fn new(period: Real, fast: bool, sim_time: Real) -> Self {
        let now = Instant::now();
        Self {
            period,
            fast,
            window: (now, sim_time),
            rtf: None,
            latest: sim_time,
            overruns: 0,
            warner: Warner::default(),
        }
    }

    /// Simulated per wall time over the last full second (over the first window so far,
    /// before one has passed).
    fn real_time_factor(&self) -> Real {
        self.rtf.unwrap_or_else(|| {
            let wall = self.window.0.elapsed().as_secs_f64();
            if wall > 0.0 {
                (self.latest - self.window.1) / wall
            } else {
                0.0
            }
        })
    }

    /// After a control period whose simulation took `work` of wall time, at simulated time
    /// `sim_time`: counts an overrun, says when the simulation is behind, and re-anchors the
    /// realtime clock (`sim_origin`, `wall_origin`) past [`MAX_LAG`].
    fn tick(&mut self, sim_time: Real, work: Duration, sim_origin: &mut Real, wall_origin: &mut Instant) {
        let now = Instant::now();
        self.latest = sim_time;
        let span = now.duration_since(self.window.0).as_secs_f64();
        if span >= 1.0 {
            self.rtf = Some((sim_time - self.window.1) / span);
            self.window = (now, sim_time);
        } else if sim_time < self.window.1 {
            // A reset moved nothing back (the clock goes on), but be safe.
            self.window = (now, sim_time);
        }
        if self.fast {
            return;
        }
        if work.as_secs_f64() > self.period {
            self.overruns += 1;
        }
        let lag = wall_origin.elapsed().as_secs_f64() - (sim_time - *sim_origin);
        // (An idle loop lets the simulation fall up to IDLE_SLEEP_MS behind, by design.)
        if lag > 10.0 * self.period + IDLE_SLEEP_MS as Real * 1e-3 {
            self.warner.warn(&format!(
                "realtime: the simulation is {:.1} ms behind the wall clock (real-time factor {:.2} over the last second, {} overrun control periods so far); fewer model.segments or a larger dynamics.tolerance would keep up",
                lag * 1e3,
                self.real_time_factor(),
                self.overruns
            ));
        }
        if lag > MAX_LAG {
            *sim_origin = sim_time;
            *wall_origin = now;
        }
    }
}

/// Realtime: sleeps until the wall clock catches up with the simulation; fast: yields.
fn pace(sim: &Simulation, sim_origin: Real, wall_origin: Instant, fast: bool) {
    if fast {
        std::thread::yield_now();
    } else {
        let ahead = (sim.time() - sim_origin) - wall_origin.elapsed().as_secs_f64();
        if ahead > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(ahead));
        }
    }
}

/// Converts a parameter value between ros2-client and this crate.
fn to_ros(v: &ParamValue) -> ParameterValue {
    match v {
        ParamValue::Bool(b) => ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ParameterValue::Integer(*i),
        ParamValue::Double(x) => ParameterValue::Double(*x),
        ParamValue::String(s) => ParameterValue::String(s.clone()),
        ParamValue::DoubleArray(a) => ParameterValue::DoubleArray(a.clone()),
    }
}

fn from_ros(v: &ParameterValue) -> Option<ParamValue> {
    Some(match v {
        ParameterValue::Boolean(b) => ParamValue::Bool(*b),
        ParameterValue::Integer(i) => ParamValue::Integer(*i),
        ParameterValue::Double(x) => ParamValue::Double(*x),
        ParameterValue::String(s) => ParamValue::String(s.clone()),
        ParameterValue::DoubleArray(a) => ParamValue::DoubleArray(a.clone()),
        _ => return None,
    })
}

/// A rate-limited warning: at most one line per second per kind, with a count.
#[derive(Debug, Default)]
struct Warner {
    last: Option<Instant>,
    suppressed: u64,
}

impl Warner {
    fn warn(&mut self, what: &str) {
        let now = Instant::now();
        if self
            .last
            .is_none_or(|t| now.duration_since(t) >= Duration::from_secs(1))
        {
            if self.suppressed > 0 {
                eprintln!("ribbon_actuator: {what} (and {} more like it)", self.suppressed);
            } else {
                eprintln!("ribbon_actuator: {what}");
            }
            self.last = Some(now);
            self.suppressed = 0;
        } else {
            self.suppressed += 1;
        }
    }
}

/// Takes a setpoint update (applied to the current setpoints) if its check passed.
type Accept = dyn Fn(&dyn Fn(&mut [Real; 2]), Result<(), String>);

/// Errors that stop the node at start-up.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The parameters are invalid.
    #[error(transparent)]
    Config(#[from] crate::params::ConfigError),
    /// DDS or ROS entities could not be created.
    #[error("ROS 2: {0}")]
    Ros(String),
}

fn ros_err(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Ros(format!("{e:?}"))
}

/// Runs the node until `shutdown` completes.
pub async fn run(settings: NodeSettings, shutdown: impl std::future::Future<Output = ()>) -> Result<(), NodeError> {
    let cfg = SimConfig::from_params(&settings.params)?;
    RodModel::new(&cfg).map_err(|e| {
        NodeError::Config(crate::params::ConfigError::Invalid {
            origin: "parameters".into(),
            key: e.name.into(),
            value: e.value,
            expected: e.range.into(),
        })
    })?;
    let fast = settings.params.choice("clock.mode")? == CLOCK_MODES[1];
    let frame_id = settings.params.text("frame_id")?.to_string();
    let rate_js = settings.params.double("rate.joint_states")?;
    let rate_state = settings.params.double("rate.state")?;
    let rate_center = settings.params.double("rate.centerline")?;

    let stream_name = settings
        .params
        .boolean("iceoryx2.enabled")?
        .then(|| crate::stream::service_name(&settings.namespace, &settings.name));

    let context = super::context(settings.domain, settings.localhost_only).map_err(NodeError::Ros)?;

    let shared = Arc::new(Link::default());
    let params_now = Arc::new(Mutex::new(settings.params.clone()));
    let mut options = NodeOptions::new().enable_rosout(true).start_parameter_services(true);
    for (name, value, _) in settings.params.iter() {
        options = options.declare_parameter(name, to_ros(value));
    }
    let validator_params = params_now.clone();
    options = options.parameter_validator(Box::new(move |name, value| {
        if spec(name).is_none() {
            return Err(format!("unknown parameter '{name}'"));
        }
        let v = from_ros(value).ok_or(format!("{name}: unsupported parameter type"))?;
        let mut trial = validator_params.lock().unwrap().clone();
        trial.set(name, v, "set_parameters").map_err(|e| e.to_string())?;
        trial.check(name).map_err(|e| e.to_string())?;
        SimConfig::from_params(&trial).map_err(|e| e.to_string())?;
        Ok(())
    }));
    let action_params = params_now.clone();
    let action_shared = shared.clone();
    // The declarations themselves go through the set action: only later sets are news.
    let started = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let action_started = started.clone();
    options = options.parameter_set_action(Box::new(move |name, value| {
        let v = from_ros(value).ok_or(format!("{name}: unsupported parameter type"))?;
        let mut p = action_params.lock().unwrap();
        p.set(name, v, "set_parameters").map_err(|e| e.to_string())?;
        if action_started.load(std::sync::atomic::Ordering::SeqCst) {
            action_shared.lock().unwrap().params = Some(p.clone());
            action_shared.wake();
            eprintln!("ribbon_actuator: parameter {name} set; it applies at the next reset");
        }
        Ok(())
    }));
    let node_name = NodeName::new(&settings.namespace, &settings.name).map_err(ros_err)?;
    let mut node = context.new_node(node_name, options).map_err(ros_err)?;
    started.store(true, std::sync::atomic::Ordering::SeqCst);
    let spinner = node.spinner().map_err(ros_err)?;

    let reliable = super::default_qos();
    let latched = super::latched_qos();
    // Names are resolved here against the namespace and passed as absolute ones
    // (ros2-client turns a relative name in the root namespace into "rt//name").
    let ns = settings.namespace.clone();
    let resolve = move |name: &str| -> Result<Name, NodeError> {
        let full = if name.starts_with('/') {
            name.to_string()
        } else if ns == "/" {
            format!("/{name}")
        } else {
            format!("{}/{name}", ns.trim_end_matches('/'))
        };
        let (parent, base) = full.rsplit_once('/').expect("absolute");
        Name::new(if parent.is_empty() { "/" } else { parent }, base).map_err(ros_err)
    };
    let topic = |name: &str, pkg: &str, ty: &str, qos: &QosProfile| {
        node.create_topic(&resolve(name)?, MessageTypeName::new(pkg, ty), qos)
            .map_err(ros_err)
    };
    let t_commands = topic("commands", "std_msgs", "Float64MultiArray", &reliable)?;
    let t_left = topic("left_stage/command", "std_msgs", "Float64", &reliable)?;
    let t_right = topic("right_stage/command", "std_msgs", "Float64", &reliable)?;
    let t_js = topic("joint_states", "sensor_msgs", "JointState", &reliable)?;
    let t_center = topic("centerline", "geometry_msgs", "PoseArray", &reliable)?;
    let t_wl = topic("left_stage/wrench", "geometry_msgs", "WrenchStamped", &reliable)?;
    let t_wr = topic("right_stage/wrench", "geometry_msgs", "WrenchStamped", &reliable)?;
    let t_state = topic("state", "ribbon_actuator", "RibbonState", &reliable)?;
    let t_snaps = topic("snap_events", "ribbon_actuator", "SnapEvent", &latched)?;
    let t_clock = topic("/clock", "rosgraph_msgs", "Clock", &reliable)?;
    let t_markers = topic("markers", "visualization_msgs", "Marker", &reliable)?;

    let sub_commands = node
        .create_subscription::<msg::Float64MultiArray>(&t_commands, None)
        .map_err(ros_err)?;
    let sub_left = node
        .create_subscription::<msg::Float64>(&t_left, None)
        .map_err(ros_err)?;
    let sub_right = node
        .create_subscription::<msg::Float64>(&t_right, None)
        .map_err(ros_err)?;
    let pub_js = node.create_publisher::<msg::JointState>(&t_js, None).map_err(ros_err)?;
    let pub_center = node
        .create_publisher::<msg::PoseArray>(&t_center, None)
        .map_err(ros_err)?;
    let pub_wl = node
        .create_publisher::<msg::WrenchStamped>(&t_wl, None)
        .map_err(ros_err)?;
    let pub_wr = node
        .create_publisher::<msg::WrenchStamped>(&t_wr, None)
        .map_err(ros_err)?;
    let pub_state = node
        .create_publisher::<msg::RibbonState>(&t_state, None)
        .map_err(ros_err)?;
    let pub_snaps = node
        .create_publisher::<msg::SnapEvent>(&t_snaps, None)
        .map_err(ros_err)?;
    let pub_clock = node.create_publisher::<msg::Clock>(&t_clock, None).map_err(ros_err)?;
    let pub_markers = node
        .create_publisher::<msg::Marker>(&t_markers, None)
        .map_err(ros_err)?;
    let half_width = cfg.ribbon.width / 2.0;
    let reset_name = resolve("reset")?;
    let server = node
        .create_server::<msg::TriggerRequest, msg::TriggerResponse>(
            ServiceMapping::Enhanced,
            &reset_name,
            &ServiceTypeName::new("std_srvs", "Trigger"),
            reliable.clone(),
            reliable.clone(),
        )
        .map_err(ros_err)?;

    eprintln!(
        "ribbon_actuator: node {} on ROS domain {}{}, clock {}; publishing joint_states, centerline, left_stage/wrench, right_stage/wrench, state, snap_events{}; commands on commands, left_stage/command, right_stage/command; service reset",
        node.fully_qualified_name(),
        settings.domain,
        if settings.localhost_only {
            " (loopback only)"
        } else {
            ""
        },
        if fast { "fast" } else { "realtime" },
        if fast { ", /clock" } else { "" }
    );
    let (used, left_out) = crate::scene::terms(&cfg);
    for t in &used {
        eprintln!("ribbon_actuator: term in: {} ({})", t.name, t.reason);
    }
    for t in &left_out {
        eprintln!("ribbon_actuator: term out: {} ({})", t.name, t.reason);
    }
    if let Some(name) = &stream_name {
        eprintln!("ribbon_actuator: the full state of every step on the iceoryx2 service {name}");
    }

    let sim_shared = shared.clone();
    let sim_params = settings.params.clone();
    let stream_name = stream_name.clone();
    let sim_thread = std::thread::Builder::new()
        .name("ribbon-sim".into())
        .spawn(move || simulation_thread(sim_shared, sim_params, fast, stream_name))
        .map_err(|e| NodeError::Ros(e.to_string()))?;

    // Commands: validated here, latest wins.
    let warner = Arc::new(Mutex::new(Warner::default()));
    let accept = {
        let shared = shared.clone();
        let warner = warner.clone();
        move |update: &dyn Fn(&mut [Real; 2]), valid: Result<(), String>| {
            let mut s = shared.lock().unwrap();
            match valid {
                Ok(()) => {
                    let base = s
                        .setpoint
                        .or(s.snapshot.as_ref().map(|x| x.setpoint))
                        .unwrap_or([0.0; 2]);
                    let mut sp = base;
                    update(&mut sp);
                    s.setpoint = Some(sp);
                    drop(s);
                    shared.wake();
                }
                Err(why) => {
                    s.rejected += 1;
                    drop(s);
                    warner.lock().unwrap().warn(&why);
                }
            }
        }
    };
    let accept_a = accept.clone();
    let commands_task = async move {
        let mut stream = Box::pin(sub_commands.async_stream());
        while let Some(r) = stream.next().await {
            let Ok((m, _)) = r else { continue };
            let valid = if m.data.len() != 2 {
                Err(format!(
                    "commands: expected 2 values [phi_left, phi_right], got {}",
                    m.data.len()
                ))
            } else if !m.data.iter().all(|x| x.is_finite()) {
                Err(format!("commands: non-finite value in {:?}", m.data))
            } else {
                Ok(())
            };
            let d = m.data.clone();
            accept_a(&move |sp: &mut [Real; 2]| *sp = [d[0], d[1]], valid);
        }
    };
    let stage_task = |sub: ros2_client::Subscription<msg::Float64>, index: usize, accept: _| async move {
        let mut stream = Box::pin(sub.async_stream());
        while let Some(r) = stream.next().await {
            let Ok((m, _)) = r else { continue };
            let which = if index == 0 { "left" } else { "right" };
            let valid = if m.data.is_finite() {
                Ok(())
            } else {
                Err(format!("{which}_stage/command: non-finite value {}", m.data))
            };
            let accept: &Accept = &accept;
            accept(&move |sp: &mut [Real; 2]| sp[index] = m.data, valid);
        }
    };
    let left_task = stage_task(sub_left, 0, accept.clone());
    let right_task = stage_task(sub_right, 1, accept.clone());

    let reset_shared = shared.clone();
    let reset_task = async move {
        let mut requests = Box::pin(server.receive_request_stream());
        while let Some(r) = requests.next().await {
            let Ok((id, _)) = r else { continue };
            let (tx, rx) = std::sync::mpsc::channel();
            reset_shared.lock().unwrap().reset.push(tx);
            reset_shared.wake();
            let reply = tokio::task::spawn_blocking(move || rx.recv_timeout(Duration::from_secs(10)))
                .await
                .ok()
                .and_then(|r| r.ok())
                .unwrap_or(msg::TriggerResponse {
                    success: false,
                    message: "the simulation did not answer".into(),
                });
            let _ = server.async_send_response(id, reply).await;
        }
    };

    // Realtime: stamps on the system clock (the simulation is paced to it from the start);
    // fast: simulated time, which /clock publishes.
    let epoch = if fast {
        0.0
    } else {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64())
    };
    let stamp = move |t: Real| stamp(epoch + t);
    let header = |t: Real| Header {
        stamp: stamp(t),
        frame_id: frame_id.clone(),
    };
    let snapshot = |s: &Arc<Link>| s.lock().unwrap().snapshot.clone();
    let names = vec!["left_stage".to_string(), "right_stage".to_string()];
    let js_shared = shared.clone();
    let js_task = async {
        let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_js));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        // /clock only moves forward: a tick that finds the simulation where the last one
        // left it (a starved simulation thread on a loaded machine) publishes no clock.
        let mut last_clock = Real::NEG_INFINITY;
        loop {
            tick.tick().await;
            // Nothing is serialized for a topic nobody subscribes to (the spinner keeps the
            // counts; a new subscriber gets the next message).
            let js_live = pub_js.get_subscription_count(&node) > 0;
            let clock_live = fast && pub_clock.get_subscription_count(&node) > 0;
            if !(js_live || clock_live) {
                tokio::time::sleep(UNHEARD_TOPIC_CHECK).await;
                continue;
            }
            if let Some(s) = snapshot(&js_shared) {
                let m = msg::JointState {
                    header: header(s.time),
                    name: names.clone(),
                    position: s.stage.iter().map(|x| finite_or(*x, 0.0)).collect(),
                    velocity: s.speed.iter().map(|x| finite_or(*x, 0.0)).collect(),
                    effort: s.torque.iter().map(|x| finite_or(*x, 0.0)).collect(),
                };
                if js_live {
                    let _ = pub_js.async_publish(m).await;
                }
                if clock_live && s.time > last_clock {
                    last_clock = s.time;
                    let _ = pub_clock.async_publish(msg::Clock { clock: stamp(s.time) }).await;
                }
            }
        }
    };
    let state_shared = shared.clone();
    let state_task = async {
        let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_state));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        loop {
            tokio::select! {
                _ = tick.tick() => {}
                _ = state_shared.onset.notified() => {}
            }
            // The state of the control step in which a snap began, at once: a controller
            // learns of the snap within a control period of its onset.
            let onsets = std::mem::take(&mut state_shared.lock().unwrap().onsets);
            if pub_state.get_subscription_count(&node) > 0 {
                let rejected = state_shared.lock().unwrap().rejected;
                for o in &onsets {
                    let _ = pub_state.async_publish(ribbon_state(o, rejected)).await;
                }
            }
            // Snap events always (transient local: late joiners get them); the rest only
            // for topics someone subscribes to.
            let state_live = pub_state.get_subscription_count(&node) > 0;
            let wrench_live = [&pub_wl, &pub_wr].map(|p| p.get_subscription_count(&node) > 0);
            let snaps_live = pub_snaps.get_subscription_count(&node) > 0;
            if !(state_live || snaps_live || wrench_live.contains(&true))
                && state_shared.lock().unwrap().events.is_empty()
            {
                tokio::time::sleep(UNHEARD_TOPIC_CHECK).await;
                continue;
            }
            let (snap, rejected, events) = {
                let mut s = state_shared.lock().unwrap();
                let snap = (state_live || wrench_live.contains(&true))
                    .then(|| s.snapshot.clone())
                    .flatten();
                (snap, s.rejected, std::mem::take(&mut s.events))
            };
            for mut e in events {
                // The simulation stamps in simulated time; the node's clock may differ.
                e.stamp = stamp(e.stamp.to_nanos() as Real * 1e-9);
                let _ = pub_snaps.async_publish(e).await;
            }
            let Some(s) = snap else { continue };
            let w = |k: usize| msg::WrenchStamped {
                header: header(s.time),
                wrench: msg::Wrench {
                    force: v3(s.wrench[k].force),
                    torque: v3(s.wrench[k].torque),
                },
            };
            if wrench_live[0] {
                let _ = pub_wl.async_publish(w(0)).await;
            }
            if wrench_live[1] {
                let _ = pub_wr.async_publish(w(1)).await;
            }
            if !state_live {
                continue;
            }
            let _ = pub_state.async_publish(ribbon_state(&s, rejected)).await;
        }
    };
    let center_shared = shared.clone();
    let center_task = async {
        let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_center));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        loop {
            tick.tick().await;
            let markers_live = pub_markers.get_subscription_count(&node) > 0;
            let center_live = pub_center.get_subscription_count(&node) > 0;
            if !(markers_live || center_live) {
                tokio::time::sleep(UNHEARD_TOPIC_CHECK).await;
                continue;
            }
            if let Some(s) = snapshot(&center_shared) {
                let poses: Vec<msg::Pose> = s
                    .poses
                    .iter()
                    .filter(|p| {
                        [
                            p.position.x,
                            p.position.y,
                            p.position.z,
                            p.orientation.x,
                            p.orientation.w,
                        ]
                        .iter()
                        .all(|x| x.is_finite())
                    })
                    .copied()
                    .collect();
                if markers_live {
                    let marker = ribbon_marker(header(s.time), &poses, half_width);
                    let _ = pub_markers.async_publish(marker).await;
                }
                if center_live {
                    let _ = pub_center
                        .async_publish(msg::PoseArray {
                            header: header(s.time),
                            poses,
                        })
                        .await;
                }
            }
        }
    };

    tokio::select! {
        _ = spinner.spin() => {}
        _ = commands_task => {}
        _ = left_task => {}
        _ = right_task => {}
        _ = reset_task => {}
        _ = js_task => {}
        _ = state_task => {}
        _ = center_task => {}
        _ = shutdown => {}
    }
    shared.lock().unwrap().stop = true;
    shared.wake();
    let _ = sim_thread.join();
    Ok(())
}

/// The ribbon as a strip of triangles: at each centerline pose the two edges at `±w/2`
/// along the width direction `d2` (the pose's second axis).
fn ribbon_marker(header: Header, poses: &[msg::Pose], half_width: Real) -> msg::Marker {
    let edges: Vec<[msg::Point; 2]> = poses
        .iter()
        .map(|p| {
            let o = p.orientation;
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z));
            let d2 = q * nalgebra::Vector3::y() * half_width;
            let c = nalgebra::Vector3::new(p.position.x, p.position.y, p.position.z);
            let pt = |v: nalgebra::Vector3<Real>| msg::Point { x: v.x, y: v.y, z: v.z };
            [pt(c - d2), pt(c + d2)]
        })
        .collect();
    let mut points = Vec::with_capacity(6 * edges.len());
    for w in edges.windows(2) {
        let ([a0, a1], [b0, b1]) = (w[0], w[1]);
        points.extend([a0, a1, b0, a1, b1, b0]);
    }
    msg::Marker {
        header: header.clone(),
        ns: "ribbon".into(),
        id: 0,
        kind: 11,
        action: 0,
        pose: msg::Pose {
            position: msg::Point::default(),
            orientation: msg::Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
        scale: msg::Vector3 { x: 1.0, y: 1.0, z: 1.0 },
        color: msg::ColorRGBA {
            r: 0.85,
            g: 0.55,
            b: 0.2,
            a: 1.0,
        },
        lifetime: msg::Duration::default(),
        frame_locked: false,
        points,
        colors: Vec::new(),
        texture_resource: String::new(),
        texture: msg::CompressedImage {
            header,
            format: String::new(),
            data: Vec::new(),
        },
        uv_coordinates: Vec::new(),
        text: String::new(),
        mesh_resource: String::new(),
        mesh_file: msg::MeshFile::default(),
        mesh_use_embedded_materials: false,
    }
}

fn v3(a: [Real; 3]) -> msg::Vector3 {
    msg::Vector3 {
        x: finite_or(a[0], 0.0),
        y: finite_or(a[1], 0.0),
        z: finite_or(a[2], 0.0),
    }
}
