//! The simulation thread: the [`Actuator`] stepped at the control period, paced to the wall
//! clock (realtime) or as fast as it goes, with the latest setpoint, resets and parameters
//! taken from the [`Link`] and its views and snap events left there for the shell.

use super::Warner;
use super::publish::snap_event;
use crate::Real;
use crate::actuator::{Actuator, Notice, View};
use crate::config::SimConfig;
use crate::params::ParamMap;
use crate::ros::msg;
use crate::stream::{StatePublisher, StepState};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The control period (s): the node steps its simulation, takes commands and makes a view
/// once per period (1 kHz, a servo loop's rate).
pub const CONTROL_PERIOD: Real = 1e-3;

/// Longest wait of an idle realtime loop (ms); a command, reset or parameter change ends it
/// at once.
pub const IDLE_SLEEP_MS: u64 = 5;

/// Most the realtime simulation may fall behind the wall clock (s) before it gives up the
/// backlog: past this it re-anchors its clock (simulated time then runs slower than wall
/// time, and says so) instead of racing to catch up.
const MAX_LAG: Real = 0.25;

/// A published view: the actuator's, with the node's clock.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The actuator's view.
    pub view: View,
    /// Simulated per wall time over the last second.
    pub rtf: Real,
    /// Control periods that overran so far.
    pub overruns: u64,
}

/// What the simulation thread shares with the ROS shell.
#[derive(Debug, Default)]
pub struct Shared {
    /// The latest accepted setpoint not yet applied.
    pub setpoint: Option<[Real; 2]>,
    /// Reset requests, each with its reply channel.
    pub reset: Vec<std::sync::mpsc::Sender<msg::TriggerResponse>>,
    /// The latest snapshot.
    pub snapshot: Option<Snapshot>,
    /// Snapshots of the control periods in which a snap began, published at once.
    pub onsets: Vec<Snapshot>,
    /// Snap events not yet published.
    pub events: Vec<msg::SnapEvent>,
    /// Commands refused or limited so far.
    pub rejected: u64,
    /// Stop the simulation thread.
    pub stop: bool,
    /// New parameters (they apply at the next reset).
    pub params: Option<ParamMap>,
}

/// [`Shared`] and the simulation thread's wake-up: an idle simulation waits on it for a
/// command, a reset, new parameters or the stop, at most [`IDLE_SLEEP_MS`].
#[derive(Debug, Default)]
pub struct Link {
    state: Mutex<Shared>,
    wake: std::sync::Condvar,
    /// Wakes the shell's state publisher when a snap begins.
    pub onset: tokio::sync::Notify,
}

impl Link {
    /// The shared state.
    pub fn lock(&self) -> std::sync::MutexGuard<'_, Shared> {
        // A panic on another thread while holding the lock leaves plain data, still usable.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Wakes the simulation thread if it is waiting.
    pub fn wake(&self) {
        self.wake.notify_all();
    }

    /// Waits up to `timeout` for news for the simulation thread.
    fn wait_for_news(&self, timeout: Duration) {
        let guard = self.lock();
        let _ = self.wake.wait_timeout_while(guard, timeout, |s| {
            s.setpoint.is_none() && s.reset.is_empty() && !s.stop && s.params.is_none()
        });
    }

    /// The latest snapshot.
    pub fn snapshot(&self) -> Option<Snapshot> {
        self.lock().snapshot.clone()
    }
}

/// Resets `actuator` to the base state of `params` (setpoint limit included); on failure it
/// is left as it was.
fn reset(actuator: &mut Actuator, params: &ParamMap) -> Result<Vec<crate::actuator::NumberedEvent>, String> {
    let cfg = SimConfig::from_params(params).map_err(|e| e.to_string())?;
    let max_angle = params.double("command.max_angle").map_err(|e| e.to_string())?;
    actuator.reset(&cfg, max_angle).map_err(|e| e.to_string())
}

/// The snap events since the last call, as messages.
fn take_events(actuator: &mut Actuator) -> Vec<msg::SnapEvent> {
    let t_b = actuator.t_b();
    actuator
        .take_events()
        .iter()
        .map(|e| snap_event(&e.event, e.sequence, t_b))
        .collect()
}

/// Logs what a control period reported; restarts at most once a second (a configuration
/// that fails every period would otherwise log a thousand lines a second).
fn tell(notice: &Notice, restarts: &mut Warner) {
    match notice {
        Notice::SelfContact { stage, gap_over_h } => eprintln!(
            "ribbon_actuator: self-contact at phi = ({:.2}, {:.2}) deg (cross-sections {:.2} h apart); the model does not resolve contact",
            stage[0].to_degrees(),
            stage[1].to_degrees(),
            gap_over_h
        ),
        Notice::Restarted(why) => restarts.warn(why),
    }
}

/// Steps `actuator` (built from `params` by the shell, before any DDS traffic) at the
/// control period, applies the latest setpoint, resets on request, and leaves snapshots and
/// snap events in `link`, until told to stop.
pub fn run(link: &Link, mut actuator: Actuator, mut params: ParamMap, fast: bool, stream_name: Option<String>) {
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
    let mut clock = Timekeeper::new(CONTROL_PERIOD, fast, actuator.time());
    let mut restarts = Warner::default();
    let mut last_onset: Option<[Real; 2]> = None;
    let mut has_snapshot = false;
    loop {
        let (setpoint, resets, stop, new_params) = {
            let mut s = link.lock();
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
            let t_b = actuator.t_b();
            let reply = match reset(&mut actuator, &params) {
                Ok(unfinished) => {
                    // A snap under way is reported, as unfinished, before the ribbon goes.
                    let unfinished = unfinished.iter().map(|e| snap_event(&e.event, e.sequence, t_b));
                    link.lock().events.extend(unfinished);
                    clock.restart(actuator.time());
                    msg::TriggerResponse {
                        success: true,
                        message: "reset to the base state; the current parameters apply".into(),
                    }
                }
                Err(why) => {
                    eprintln!("ribbon_actuator: reset refused: {why}");
                    msg::TriggerResponse {
                        success: false,
                        message: "the current parameters cannot be simulated; kept the old ribbon".into(),
                    }
                }
            };
            for r in resets {
                let _ = r.send(reply.clone());
            }
        }
        // At rest (tracking, stages settled, no new command or reset) nothing changes but
        // the clock: keep the last snapshot and skip the observables.
        let idle = actuator.at_rest() && setpoint.is_none() && !reset_done && has_snapshot;
        if let Some(sp) = setpoint
            && actuator.command(sp)
        {
            link.lock().rejected += 1;
        }
        let work = Instant::now();
        if let Some(notice) = actuator.period(CONTROL_PERIOD) {
            tell(&notice, &mut restarts);
        }
        if idle && !actuator.has_events() {
            clock.tick(actuator.time(), work.elapsed());
            if let Some(snap) = link.lock().snapshot.as_mut() {
                snap.view.time = actuator.time();
                snap.rtf = clock.real_time_factor();
                snap.overruns = clock.overruns;
            }
            step_state.sim_time = actuator.time();
            publish_step(&mut stream, &step_state, &mut stream_failures);
            // At rest, wake less often: the simulation catches up (cheaply) afterwards.
            if !fast && clock.ahead(actuator.time()) >= 0.0 {
                link.wait_for_news(Duration::from_millis(IDLE_SLEEP_MS));
            }
            clock.pace(actuator.time());
            continue;
        }
        let (view, notice) = actuator.view();
        if let Some(notice) = notice {
            tell(&notice, &mut restarts);
        }
        let events = take_events(&mut actuator);
        let snapshot = Snapshot {
            view,
            rtf: clock.real_time_factor(),
            overruns: clock.overruns,
        };
        if stream.is_some() {
            step_state.fill(&snapshot.view, actuator.segments(), actuator.events_so_far());
            publish_step(&mut stream, &step_state, &mut stream_failures);
        }
        // A new onset (also one that ends the snap before it).
        let began = snapshot.view.snapping.is_some() && snapshot.view.snapping != last_onset;
        last_onset = snapshot.view.snapping;
        {
            let mut s = link.lock();
            if began {
                s.onsets.push(snapshot.clone());
            }
            s.snapshot = Some(snapshot);
            s.events.extend(events);
        }
        if began {
            link.onset.notify_one();
        }
        has_snapshot = true;
        clock.tick(actuator.time(), work.elapsed());
        clock.pace(actuator.time());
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

/// The node's honest clock: the real-time factor over the last second, the control periods
/// that overran, and at most one log line a second while the simulation falls behind; in
/// realtime mode it also paces the loop to the wall clock.
#[derive(Debug)]
struct Timekeeper {
    period: Real,
    fast: bool,
    /// The realtime anchor: simulated time `sim_origin` is due at wall time `wall_origin`.
    sim_origin: Real,
    wall_origin: Instant,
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
            sim_origin: sim_time,
            wall_origin: now,
            window: (now, sim_time),
            rtf: None,
            latest: sim_time,
            overruns: 0,
            warner: Warner::default(),
        }
    }

    /// Anchors the realtime clock anew at `sim_time` (after a reset).
    fn restart(&mut self, sim_time: Real) {
        self.sim_origin = sim_time;
        self.wall_origin = Instant::now();
    }

    /// How far the simulation at `sim_time` is ahead of the wall clock (s).
    fn ahead(&self, sim_time: Real) -> Real {
        (sim_time - self.sim_origin) - self.wall_origin.elapsed().as_secs_f64()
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
    /// realtime clock past [`MAX_LAG`].
    fn tick(&mut self, sim_time: Real, work: Duration) {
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
        let lag = -self.ahead(sim_time);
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
            self.restart(sim_time);
        }
    }

    /// Realtime: sleeps until the wall clock catches up with the simulation; fast: yields.
    fn pace(&self, sim_time: Real) {
        if self.fast {
            std::thread::yield_now();
        } else {
            let ahead = self.ahead(sim_time);
            if ahead > 0.0 {
                std::thread::sleep(Duration::from_secs_f64(ahead));
            }
        }
    }
}
