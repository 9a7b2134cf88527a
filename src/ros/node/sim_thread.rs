//! The simulation thread: the [`Actuator`] stepped at the control period, paced to the wall
//! clock (realtime) or as fast as it goes, with the latest setpoint, resets and parameters
//! taken from the [`Link`] and its views and snap events left there for the shell. In
//! realtime mode, while the ribbon moves, it runs up to `clock.lead` ahead of the wall clock
//! ([`LEAD`]), a release thread publishing each period at its time, and goes back to its
//! copy of the last period published when news comes first.

use super::Warner;
use super::commands::{Command, fold};
use super::publish::snap_event;
use crate::Real;
use crate::actuator::{Actuator, Notice, View};
use crate::config::SimConfig;
use crate::params::CLOCK_MODES;
use crate::params::ParamMap;
use crate::ros::msg;
use crate::ros::record::Recorder;
use crate::stream::{StatePublisher, StepState};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The control period (s): the node steps its simulation, takes commands and makes a view
/// once per period (1 kHz, a servo loop's rate).
pub const CONTROL_PERIOD: Real = 1e-3;

/// Longest wait of an idle realtime loop (ms); a command, reset or parameter change ends it
/// at once.
pub const IDLE_SLEEP_MS: u64 = 5;

/// Wall time after which a control period's simulation gives way to a stop or a reset asked
/// for meanwhile, and says how long it has taken (once a second of work). A period of the
/// default ribbon takes well under a millisecond; one of a configuration far outside the
/// physical can take seconds (up to `MAX_ADAPTIVE_STEPS` steps per interval).
pub const LONG_PERIOD: Duration = Duration::from_millis(100);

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
    /// Commands refused or limited so far (counted in the period that took them).
    pub rejected: u64,
}

impl Snapshot {
    /// The snapshot after a control period at rest ([`Output::Idle`]): its clock, the count
    /// of rejected commands, and the margins if the scout answered; the rest holds.
    pub fn at_rest(&mut self, time: Real, rejected: u64, margins: Option<[Real; 5]>) {
        self.view.time = time;
        self.rejected = rejected;
        if let Some(m) = margins {
            self.view.margins = m;
        }
    }
}

/// What the simulation thread shares with the ROS shell.
#[derive(Debug, Default)]
pub struct Shared {
    /// The commands not yet taken, as they arrived.
    pub commands: Vec<Command>,
    /// Reset requests, each with its reply channel.
    pub reset: Vec<std::sync::mpsc::Sender<msg::TriggerResponse>>,
    /// The latest snapshot.
    pub snapshot: Option<Snapshot>,
    /// Snapshots of the control periods in which a snap began, published at once.
    pub onsets: Vec<Snapshot>,
    /// Snap events not yet published.
    pub events: Vec<msg::SnapEvent>,
    /// Stop the simulation thread.
    pub stop: bool,
    /// New parameters (they apply at the next reset).
    pub params: Option<ParamMap>,
    /// How the simulation kept time, brought up to date once a second.
    pub health: Health,
}

impl Shared {
    /// Whether there is news for the simulation: a command, a reset, new parameters or the
    /// stop.
    fn has_news(&self) -> bool {
        !self.commands.is_empty() || !self.reset.is_empty() || self.params.is_some() || self.stop
    }
}

/// How the simulation kept time and what it met, for `/diagnostics` (the node's clock, the
/// last full second of wall time unless said otherwise).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Health {
    /// Whether the simulation is paced to the wall clock (`realtime`), not `fast`.
    pub realtime: bool,
    /// Simulated per wall time.
    pub rtf: Real,
    /// Control periods published since the start.
    pub periods: u64,
    /// Control periods published after their end since the start (realtime).
    pub overruns: u64,
    /// Those of `overruns` whose simulation itself ended after the period's end (the work
    /// did not fit); the others were simulated in time and published late (the publishing
    /// thread woke late).
    pub simulated_late: u64,
    /// Control periods in the last second, and those of them that overran.
    pub window_periods: u64,
    /// See `window_periods`.
    pub window_overruns: u64,
    /// One period's work (wall time, s) in the last second: p50, p99, p99.9, max.
    pub work: [Real; 4],
    /// The least the simulation was ahead of the wall clock after a period in the last
    /// second (s; negative: behind), and the most it may be (`clock.lead`).
    pub lead_min: Real,
    /// See `lead_min`.
    pub lead: Real,
    /// Periods simulated ahead and taken back since the start (news came before their time).
    pub taken_back: u64,
    /// Snap onsets so far, and those whose state left the simulation more than
    /// [`ONSET_LATE`] behind the wall clock (realtime).
    pub onsets: u64,
    /// See `onsets`.
    pub late_onsets: u64,
    /// How far behind the wall clock the latest onset's state left the simulation (s), and
    /// the worst of those in the last [`HEALTH_HOLD`].
    pub last_onset_lateness: Option<Real>,
    /// See `last_onset_lateness`.
    pub worst_onset_lateness: Real,
    /// Commands refused or limited since the start, and whether one was in the last
    /// [`HEALTH_HOLD`].
    pub rejected: u64,
    /// See `rejected`.
    pub recent_rejected: bool,
    /// Times the followed equilibrium was lost without a fold since the last reset, and
    /// whether one was in the last [`HEALTH_HOLD`].
    pub tracking_failures: u64,
    /// See `tracking_failures`.
    pub recent_tracking_failure: bool,
    /// Whether the ribbon touches itself (the model does not resolve contact).
    pub self_contact: bool,
}

/// A snap onset whose state leaves the simulation later than this behind the wall clock
/// counts as late (s): the bound for a controller keyed on snaps.
pub const ONSET_LATE: Real = 5e-3;

/// How long an event (a late onset, a refused command, a lost equilibrium) keeps its
/// diagnostic at WARN.
pub const HEALTH_HOLD: Duration = Duration::from_secs(10);

/// [`Shared`] and the simulation thread's wake-up: an idle simulation waits on it for a
/// command, a reset, new parameters or the stop, at most [`IDLE_SLEEP_MS`].
#[derive(Debug, Default)]
pub struct Link {
    state: Mutex<Shared>,
    wake: std::sync::Condvar,
    /// Wakes the shell's state publisher at once: a snap began, or a control period took
    /// commands (so that its state does not wait for the publisher's next tick).
    pub publish_now: tokio::sync::Notify,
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
        let _ = self.wake.wait_timeout_while(guard, timeout, |s| !s.has_news());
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

/// Logs what a control period reported; restarts at most once a second (a configuration
/// that fails every period would otherwise log a thousand lines a second).
fn tell(notice: &Notice, restarts: &mut Warner) {
    match notice {
        Notice::SelfContact { stage, gap_over_h } => crate::log_line!(
            "ribbon_actuator: self-contact at phi = ({:.2}, {:.2}) deg (cross-sections {:.2} h apart); the model does not resolve contact",
            stage[0].to_degrees(),
            stage[1].to_degrees(),
            gap_over_h
        ),
        Notice::Restarted(why) => restarts.warn(why),
        // Said by the loop, which knows why.
        Notice::Interrupted { .. } => {}
    }
}

/// What one control period takes in: the commands since the last, as they arrived, the
/// number of reset requests, and new parameters.
#[derive(Debug, Default, Clone)]
pub struct Inputs {
    /// Commands, in the order they arrived.
    pub commands: Vec<Command>,
    /// Reset requests (one reset answers them all).
    pub resets: usize,
    /// New parameters (they apply at the next reset).
    pub params: Option<ParamMap>,
    /// Take the landing of a snap computed off the control thread first
    /// ([`Actuator::take_landing`]): the node asks as soon as it is ready.
    pub take_landing: bool,
}

impl Inputs {
    /// Whether there is nothing.
    pub fn is_empty(&self) -> bool {
        self.commands.is_empty() && self.resets == 0 && self.params.is_none() && !self.take_landing
    }
}

/// What one control period gives out.
// Made and taken apart once a period, never stored: boxing the snapshot would only add an
// allocation a period.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum Output {
    /// Nothing changed but the clock, the count of rejected commands and perhaps the
    /// margins (when the scout answered): the last snapshot holds with these.
    Idle {
        /// Simulated time (s).
        time: Real,
        /// Commands refused or limited so far.
        rejected: u64,
        /// New margins, if the scout answered.
        margins: Option<[Real; 5]>,
    },
    /// A new snapshot (its wall-clock fields zero: the caller's clock fills them), and
    /// whether a snap began in this period (also one that ends the snap before it).
    Snapshot(Snapshot, bool),
    /// The interrupt stopped the period at `time` after `steps` dynamic steps
    /// ([`Core::period_with`]): no view, and the period's events wait for the next.
    Interrupted {
        /// Simulated time reached (s).
        time: Real,
        /// Dynamic steps taken.
        steps: usize,
    },
}

/// A control period's results.
#[derive(Debug)]
pub struct Period {
    /// The new snapshot or the clock's news.
    pub output: Output,
    /// Snap events to publish (a snap cut short by a reset first, as unfinished).
    pub events: Vec<msg::SnapEvent>,
    /// The reset's outcome, if one was asked for.
    pub reset: Option<Result<(), String>>,
}

/// The deterministic part of the simulation thread: one control period from its inputs to
/// its snapshot and events, with no clock, lock or I/O. Its results depend on the inputs of
/// each period only, so that a recording's inputs replay it bit for bit
/// (`ribbon-sim replay`); the node's loop around it paces, shares and publishes. A copy goes
/// on from the same state (the loop keeps one to go back to when it ran ahead of the wall
/// clock and a command came).
#[derive(Debug, Clone)]
pub struct Core {
    actuator: Actuator,
    params: std::sync::Arc<ParamMap>,
    last_onset: Option<[Real; 2]>,
    has_snapshot: bool,
    rejected: u64,
    restarts: Warner,
}

impl Core {
    /// The core of `actuator`, built from `params`. In `realtime` mode a snap's landing is
    /// computed off the control thread ([`Actuator::defer_landings`]), so that the period in
    /// which a snap begins is published on time.
    pub fn new(mut actuator: Actuator, params: ParamMap) -> Self {
        actuator.defer_landings(params.choice("clock.mode").is_ok_and(|m| m == CLOCK_MODES[0]));
        Self {
            actuator,
            params: std::sync::Arc::new(params),
            last_onset: None,
            has_snapshot: false,
            rejected: 0,
            restarts: Warner::default(),
        }
    }

    /// The actuator.
    pub fn actuator(&self) -> &Actuator {
        &self.actuator
    }

    /// The parameters (the next reset's).
    pub fn params(&self) -> &ParamMap {
        &self.params
    }

    /// Simulated time (s).
    pub fn time(&self) -> Real {
        self.actuator.time()
    }

    /// One control period: new parameters, then a reset, then the period's commands folded
    /// onto the setpoints, then [`CONTROL_PERIOD`] of simulation and its view. At rest (no
    /// command, no reset, the stages settled, no event) no view is made.
    pub fn period(&mut self, inputs: Inputs) -> Period {
        self.period_with(inputs, &mut |_| {}, &mut |_, _| false)
    }

    /// [`Core::period`], telling `answer` the reset's outcome as soon as it is known (before
    /// the period is simulated: a reset's requester does not wait for a long period), and
    /// with `interrupt` asked before each dynamic step (with the steps taken so far in the
    /// period and the simulated time): if it says yes the period ends there
    /// ([`Output::Interrupted`]). Keyed on the count of steps, the same interrupt stops a
    /// replay of the period at the same state.
    pub fn period_with(
        &mut self,
        inputs: Inputs,
        answer: &mut dyn FnMut(&Result<(), String>),
        interrupt: &mut dyn FnMut(usize, Real) -> bool,
    ) -> Period {
        if let Some(p) = inputs.params {
            self.params = std::sync::Arc::new(p);
        }
        let mut events = Vec::new();
        let t_b = self.actuator.t_b();
        let reset_result = (inputs.resets > 0).then(|| match reset(&mut self.actuator, &self.params) {
            Ok(unfinished) => {
                // A snap under way is reported, as unfinished, before the ribbon goes.
                events.extend(unfinished.iter().map(|e| snap_event(&e.event, e.sequence, t_b)));
                Ok(())
            }
            Err(why) => {
                crate::log_line!("ribbon_actuator: reset refused: {why}");
                Err(why)
            }
        });
        if let Some(r) = &reset_result {
            answer(r);
        }
        let (setpoint, refused) = fold(self.actuator.setpoint(), &inputs.commands);
        self.rejected += refused;
        let idle = self.actuator.at_rest() && setpoint.is_none() && reset_result.is_none() && self.has_snapshot;
        if let Some(sp) = setpoint
            && self.actuator.command(sp)
        {
            self.rejected += 1;
        }
        if inputs.take_landing {
            self.actuator.take_landing();
        }
        match self.actuator.period_with(CONTROL_PERIOD, interrupt) {
            Some(Notice::Interrupted { steps }) => {
                return Period {
                    output: Output::Interrupted {
                        time: self.actuator.time(),
                        steps,
                    },
                    events,
                    reset: reset_result,
                };
            }
            Some(notice) => tell(&notice, &mut self.restarts),
            None => {}
        }
        if idle && !self.actuator.has_events() {
            return Period {
                output: Output::Idle {
                    time: self.actuator.time(),
                    rejected: self.rejected,
                    margins: self.actuator.fresh_margins(),
                },
                events,
                reset: reset_result,
            };
        }
        let (view, notice) = self.actuator.view();
        if let Some(notice) = notice {
            tell(&notice, &mut self.restarts);
        }
        let t_b = self.actuator.t_b();
        events.extend(
            self.actuator
                .take_events()
                .iter()
                .map(|e| snap_event(&e.event, e.sequence, t_b)),
        );
        let began = view.snapping.is_some() && view.snapping != self.last_onset;
        self.last_onset = view.snapping;
        self.has_snapshot = true;
        let snapshot = Snapshot {
            view,
            rtf: 0.0,
            overruns: 0,
            rejected: self.rejected,
        };
        Period {
            output: Output::Snapshot(snapshot, began),
            events,
            reset: reset_result,
        }
    }
}

/// The answer to a reset request.
pub fn reset_reply(result: &Result<(), String>) -> msg::TriggerResponse {
    match result {
        Ok(()) => msg::TriggerResponse {
            success: true,
            message: "reset to the base state; the current parameters apply".into(),
        },
        Err(_) => msg::TriggerResponse {
            success: false,
            message: "the current parameters cannot be simulated; kept the old ribbon".into(),
        },
    }
}

/// How far ahead of the wall clock the realtime loop simulates while the ribbon moves (s),
/// unless `clock.lead` says otherwise. The periods simulated ahead wait for their time to be
/// published (by a thread of their own), and a command, a reset or new
/// parameters send the simulation back to the last period published or that took news, so
/// that what a controller sees is what a loop that never ran ahead would show it. The lead
/// absorbs the bursts of work that a loop on time publishes late: the ringing after each
/// flip at the speed limit, some 35 ms of simulated time whose periods take 2-10 ms of work
/// each (at N = 100 one such burst used 120 ms of the lead).
pub const LEAD: Real = 0.25;

/// A control period simulated, waiting for its time to be published.
#[derive(Debug)]
struct Ahead {
    /// Whether it was simulated ahead of its time (and is taken back if news comes first).
    ahead: bool,
    /// The core before this period, kept for a period ahead when those since the last copy
    /// took [`REPLAY_WORK`] (and for the first after one that stays), to go back to.
    before: Option<Box<Core>>,
    /// Whether it took the landing computed off the thread, to be recorded when it is
    /// published (a period that took news recorded its inputs when it took them).
    record_landing: bool,
    /// Simulated time at its start and its end (s).
    start: Real,
    end: Real,
    /// Its results.
    period: Period,
    /// Whether it took commands (its state is published at once).
    took_commands: bool,
    /// Whether its simulation ended after its end on the wall clock (realtime).
    simulated_late: bool,
    /// The actuator's event count and lost equilibria after it, and its segments.
    events_so_far: u32,
    tracking_failures: u64,
    segments: usize,
}

/// The periods simulated and not yet published, in order, between the simulation thread
/// and the release thread.
#[derive(Debug, Default)]
struct Pipe {
    state: Mutex<PipeState>,
    wake: std::sync::Condvar,
}

#[derive(Debug, Default)]
struct PipeState {
    queue: std::collections::VecDeque<Ahead>,
    /// The copy of the core kept by the last period ahead published that had one, and the
    /// landings taken by it and by the periods ahead published since (to simulate them
    /// again from the copy, to the last published).
    base: Option<(Box<Core>, Vec<bool>)>,
    stop: bool,
}

impl Pipe {
    fn lock(&self) -> std::sync::MutexGuard<'_, PipeState> {
        // Plain data: a panic elsewhere leaves it usable.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Adds a period at the end.
    fn push(&self, a: Ahead) {
        self.lock().queue.push_back(a);
        self.wake.notify_all();
    }

    /// Takes back the periods simulated ahead that are not published yet (to `trash`, to be
    /// freed a few at a time), and returns the copy of the core to go back to with the
    /// landings of the periods to simulate again from it: the copy kept before the first
    /// of them, or the last published one's.
    fn take_back(&self, trash: &mut Vec<Ahead>) -> Option<(Box<Core>, Vec<bool>)> {
        let mut s = self.lock();
        let i = s.queue.iter().position(|a| a.ahead)?;
        // The first period ahead has a copy of its own unless the period before it was
        // ahead too and is published: then the last published copy leads to it.
        let back = match s.queue[i].before.take() {
            Some(core) => Some((core, Vec::new())),
            None => s.base.take(),
        };
        trash.extend(s.queue.drain(i..));
        back
    }

    /// The periods due (their start reached on `clock`; with `all`, every one), in order,
    /// and the copies of the core that they replace as the one to go back to (to be freed
    /// outside the lock).
    fn take_due(&self, clock: &Mutex<Timekeeper>, all: bool) -> (Vec<Ahead>, Vec<Box<Core>>) {
        let mut s = self.lock();
        let n = {
            let clock = lock(clock);
            s.queue.iter().take_while(|a| all || clock.due(a.start)).count()
        };
        let mut due: Vec<Ahead> = s.queue.drain(..n).collect();
        let mut old = Vec::new();
        for a in &mut due {
            let previous = if !a.ahead {
                s.base.take()
            } else if let Some(core) = a.before.take() {
                s.base.replace((core, vec![a.record_landing]))
            } else {
                if let Some(b) = s.base.as_mut() {
                    b.1.push(a.record_landing);
                }
                None
            };
            old.extend(previous.map(|b| b.0));
        }
        (due, old)
    }
}

/// Wall time after news (a command, a reset, parameters) that follows other news within
/// [`STREAM_GAP`] before the simulation runs ahead again: a controller that streams
/// commands would take back every period simulated ahead before its time came (at 1 kHz,
/// running ahead at once, the node worked 1.4 cores instead of 0.8-1.0 and its command ->
/// state median rose by 0.2-0.3 ms), so one that commands every 5 ms or more often is
/// served as by a loop on time. After a lone command, such as a reversal, the simulation
/// runs ahead at once: the periods after it are those of a ribbon still ringing, and a
/// loop on time, with no lead to absorb them, published them late.
pub const QUIET: Duration = Duration::from_millis(5);

/// News within this wall time of the news before is a stream ([`QUIET`]).
pub const STREAM_GAP: Duration = Duration::from_millis(20);

/// The most work the simulation does again when news takes back the periods ahead: it keeps
/// a copy of its core before a period ahead once the periods ahead since the last copy
/// took this much work, and going back to the last period published simulates again from
/// that copy the periods after it, which took less. A copy costs a median of 22 us at
/// N = 50 and 36 us at N = 100, a mean of 43 and 54 us, and is kept before 37 % and 61 % of
/// the periods through a flip and its ringing, 40 and 88 MB for a full lead of them
/// (`examples/core_copy.rs`). A copy every fourth period made the news of a reversal
/// simulate up to three periods again: 1-2 ms of work at N = 50, with no lead left, and the
/// periods after it late.
pub const REPLAY_WORK: Duration = Duration::from_micros(200);

/// When the realtime loop may run ahead after news ([`QUIET`], [`STREAM_GAP`]) and before
/// which periods ahead it keeps a copy of its core to go back to ([`REPLAY_WORK`]).
#[derive(Debug, Default)]
struct Pace {
    /// When news came last, and whether it came within [`STREAM_GAP`] of the news before.
    last_news: Option<Instant>,
    streaming: bool,
    /// The work of the periods ahead since the last copy (`None` after a period that
    /// stays: the first period ahead after it keeps one).
    since_copy: Option<Duration>,
}

impl Pace {
    /// News came at `now`.
    fn news(&mut self, now: Instant) {
        self.streaming = self.last_news.is_some_and(|t| now.duration_since(t) < STREAM_GAP);
        self.last_news = Some(now);
    }

    /// How long from `now` the loop does not run ahead (zero: it may).
    fn quiet_left(&self, now: Instant) -> Duration {
        match self.last_news {
            Some(t) if self.streaming => QUIET.saturating_sub(now.duration_since(t)),
            _ => Duration::ZERO,
        }
    }

    /// Whether the next period, ahead of its time if `ahead`, keeps a copy of the core first.
    fn keeps_copy(&self, ahead: bool) -> bool {
        ahead && self.since_copy.is_none_or(|w| w >= REPLAY_WORK)
    }

    /// A period was simulated, ahead of its time if `ahead`, after a copy if `kept`, with
    /// `work`.
    fn simulated(&mut self, ahead: bool, kept: bool, work: Duration) {
        self.since_copy = match (kept, ahead) {
            (true, _) => Some(work),
            (false, true) => self.since_copy.map(|w| w + work),
            (false, false) => None,
        };
    }
}

/// Periods taken back that the simulation's thread frees after each period: many hold a
/// copy of the core (0.16 MB at N = 50), and freeing a whole lead's at once took some 4 ms,
/// right after the command that took them back (measured with a copy of 0.29 MB in every
/// period, 250 of them). (Freed on a thread of their own, they held the allocator's lock
/// against the simulation's copies, for as long.)
const FREED_PER_PERIOD: usize = 2;

/// Locks the clock (plain data: a panic elsewhere leaves it usable).
fn lock(clock: &Mutex<Timekeeper>) -> std::sync::MutexGuard<'_, Timekeeper> {
    clock.lock().unwrap_or_else(|e| e.into_inner())
}

/// Steps `actuator` (built from `params` by the shell, before any DDS traffic) at the
/// control period through a [`Core`], applies each period's commands, resets on request,
/// and leaves snapshots and snap events in `link`, until told to stop; records each
/// period's inputs to `recorder` if there is one. In realtime mode, while the ribbon moves,
/// it simulates up to `clock.lead` ([`LEAD`]) ahead of the wall clock, and a thread of its
/// own publishes each period at its time; at rest it simulates each period
/// when due.
pub fn run(
    link: &Link,
    actuator: Actuator,
    params: ParamMap,
    fast: bool,
    stream_name: Option<String>,
    recorder: Option<Recorder>,
) {
    let clock = Mutex::new(Timekeeper::new(CONTROL_PERIOD, fast, actuator.time()));
    let pipe = Pipe::default();
    if let Some(r) = &recorder {
        r.parameters(actuator.time(), None, &params);
    }
    std::thread::scope(|scope| {
        let released = {
            let (clock, pipe, recorder, name) = (&clock, &pipe, recorder.clone(), stream_name.clone());
            std::thread::Builder::new()
                .name("ribbon-release".into())
                .spawn_scoped(scope, move || release(pipe, clock, Outlet::open(link, name, recorder)))
        };
        let inline = match released {
            Ok(_) => None,
            Err(e) => {
                crate::log_line!(
                    "ribbon_actuator: no thread to publish the periods at their time ({e}); the simulation publishes them itself and does not run ahead"
                );
                Some(Outlet::open(link, stream_name, recorder.clone()))
            }
        };
        simulate(link, &pipe, &clock, actuator, params, fast, recorder, inline);
        pipe.lock().stop = true;
        pipe.wake.notify_all();
    });
}

/// The simulation thread's loop ([`run`]): `inline`, if the release thread could not be
/// started, publishes each period as soon as it is simulated, without running ahead.
#[allow(clippy::too_many_arguments)]
fn simulate(
    link: &Link,
    pipe: &Pipe,
    clock: &Mutex<Timekeeper>,
    actuator: Actuator,
    params: ParamMap,
    fast: bool,
    recorder: Option<Recorder>,
    mut inline: Option<Outlet>,
) {
    let lead = if fast || inline.is_some() {
        0.0
    } else {
        params.double("clock.lead").unwrap_or(LEAD)
    };
    lock(clock).health.lead = lead;
    let mut core = Core::new(actuator, params);
    let mut idle = false;
    let mut trash = Vec::new();
    let mut pace = Pace::default();
    loop {
        // At rest the loop sleeps up to IDLE_SLEEP_MS and falls behind the wall clock by
        // design: it catches up (cheaply) before it takes news, so that a command applies
        // from the period of its arrival, not one in the past.
        let catching_up = idle && lock(clock).ahead(core.time()) < 0.0;
        let (mut inputs, replies, stop) = {
            let mut s = link.lock();
            if catching_up {
                (Inputs::default(), Vec::new(), s.stop)
            } else {
                let replies = std::mem::take(&mut s.reset);
                let inputs = Inputs {
                    commands: std::mem::take(&mut s.commands),
                    resets: replies.len(),
                    params: s.params.take(),
                    take_landing: false,
                };
                (inputs, replies, s.stop)
            }
        };
        if stop {
            break;
        }
        let news = !inputs.is_empty();
        for _ in 0..FREED_PER_PERIOD.min(trash.len()) {
            drop(trash.pop());
        }
        if news {
            let held = trash.len();
            if let Some((before, landings)) = pipe.take_back(&mut trash) {
                // What was simulated ahead assumed no news: back to the last period that
                // stays, from the copy before it (the same inputs give the same periods).
                core = *before;
                for take_landing in landings {
                    let _ = core.period(Inputs {
                        take_landing,
                        ..Inputs::default()
                    });
                }
                lock(clock).taken_back(trash.len() - held);
            }
        }
        let (ahead, due) = {
            let c = lock(clock);
            (c.ahead(core.time()), c.due(core.time()))
        };
        if news {
            pace.news(Instant::now());
        }
        let quiet = !pace.quiet_left(Instant::now()).is_zero();
        let speculate = !news && !due && ahead < lead && !idle && !quiet;
        if news || due || speculate {
            inputs.take_landing = core.actuator().landing_ready();
            let keep = pace.keeps_copy(speculate);
            let before = keep.then(|| Box::new(core.clone()));
            let t = core.time();
            if let Some(r) = recorder.as_ref().filter(|_| news) {
                r.inputs(t, &inputs, core.params());
            }
            let record_landing = !news && inputs.take_landing;
            let took_commands = !inputs.commands.is_empty();
            let work = Instant::now();
            let mut reported = 0;
            let mut replies = Some(replies);
            let period = core.period_with(
                inputs,
                &mut |result| {
                    let reply = reset_reply(result);
                    if let Some(r) = &recorder {
                        r.reset_reply(t, &reply);
                    }
                    for r in replies.take().into_iter().flatten() {
                        let _ = r.send(reply.clone());
                    }
                },
                &mut |steps, sim_time| {
                    // A period ahead gives way to any news at once: it would be taken back.
                    (speculate && link.lock().has_news())
                        || long_period(link, clock, work, &mut reported, steps, sim_time)
                },
            );
            lock(clock).work(work.elapsed(), core.time());
            let before = match (before, &period.output) {
                (Some(b), Output::Interrupted { .. }) => {
                    // Given way to news before its time: as if never simulated.
                    core = *b;
                    continue;
                }
                // Without a copy of its own, the news it gave way to takes it back with the
                // periods ahead before it (to the copy before them).
                (None, Output::Interrupted { .. }) if speculate => continue,
                (before, _) => before,
            };
            pace.simulated(speculate, keep, work.elapsed());
            if period.reset.as_ref().is_some_and(|r| r.is_ok()) {
                lock(clock).restart(core.time());
            }
            idle = matches!(period.output, Output::Idle { .. });
            let a = core.actuator();
            let simulated_late = lock(clock).ahead(core.time()) < 0.0;
            pipe.push(Ahead {
                ahead: speculate,
                before,
                record_landing,
                start: t,
                end: core.time(),
                period,
                took_commands,
                simulated_late,
                events_so_far: a.events_so_far(),
                tracking_failures: a.simulation().counters.tracking_failures as u64,
                segments: a.segments(),
            });
            if let Some(out) = inline.as_mut() {
                // Nothing is ahead: each period is published once simulated, as before.
                for a in pipe.take_due(clock, true).0 {
                    out.publish(a, clock);
                }
            }
        }
        let next = lock(clock).ahead(core.time());
        let quiet = pace.quiet_left(Instant::now());
        if fast {
            std::thread::yield_now();
        } else if next > 0.0 {
            // Nothing due: at rest, wake less often (the simulation catches up, cheaply,
            // afterwards); ahead by the whole lead, wait until it has shrunk; soon after
            // news, until the next period is due or the quiet time is over; else run ahead.
            let wait = if idle {
                Some(Duration::from_millis(IDLE_SLEEP_MS))
            } else if next >= lead {
                Some(Duration::from_secs_f64(next - lead).max(Duration::from_micros(100)))
            } else if !quiet.is_zero() {
                Some(Duration::from_secs_f64(next).min(quiet))
            } else {
                None
            };
            if let Some(w) = wait {
                link.wait_for_news(w.min(Duration::from_millis(IDLE_SLEEP_MS)));
            }
        }
    }
}

/// The release thread ([`run`]): publishes each period through `out` once the wall clock
/// reaches its start (a loop on time publishes a period as soon as it is simulated, before
/// its end), until the simulation stops.
fn release(pipe: &Pipe, clock: &Mutex<Timekeeper>, mut out: Outlet) {
    if let Err(why) = crate::background::raise_to_realtime() {
        crate::log_line!(
            "ribbon_actuator: the thread that publishes each control period at its time runs at normal priority (SCHED_FIFO refused: {why}); on a busy machine the scheduler may publish periods late (counted as overruns)"
        );
    }
    loop {
        let (due, old) = pipe.take_due(clock, false);
        for a in due {
            out.publish(a, clock);
        }
        drop(old);
        let s = pipe.lock();
        if s.stop {
            return;
        }
        // Until the next period is due, or one is added.
        let wait = s.queue.front().map_or(Duration::from_millis(IDLE_SLEEP_MS), |a| {
            Duration::from_secs_f64(lock(clock).ahead(a.start).clamp(0.0, 1.0))
        });
        if !wait.is_zero() {
            let _ = pipe.wake.wait_timeout(s, wait);
        }
    }
}

/// Where the periods go when they are published: the shell's [`Link`], the zero-copy
/// stream (whose ports stay on the thread that opened it), the recording.
struct Outlet<'a> {
    link: &'a Link,
    stream: Option<StatePublisher>,
    stream_failures: Warner,
    step_state: Box<StepState>,
    recorder: Option<Recorder>,
}

impl<'a> Outlet<'a> {
    /// The outlet to `link`, with the zero-copy stream `name` if there is one and it opens
    /// (if it cannot be opened the node goes on without it, and says why).
    fn open(link: &'a Link, name: Option<String>, recorder: Option<Recorder>) -> Self {
        let stream = name.and_then(|name| match StatePublisher::open(&name) {
            Ok(p) => Some(p),
            Err(e) => {
                crate::log_line!("ribbon_actuator: {e}; the zero-copy state stream is off");
                None
            }
        });
        Self {
            link,
            stream,
            stream_failures: Warner::default(),
            step_state: Box::<StepState>::default(),
            recorder,
        }
    }

    /// Publishes a period: its snapshot or the clock's news, its events, the landing it
    /// took to the recording; `clock` judges whether it is late.
    fn publish(&mut self, a: Ahead, clock: &Mutex<Timekeeper>) {
        let Ahead {
            record_landing,
            start,
            end,
            period,
            took_commands,
            simulated_late,
            events_so_far,
            tracking_failures,
            segments,
            ..
        } = a;
        let link = self.link;
        let mut clock = lock(clock);
        if let (Some(r), true) = (&self.recorder, record_landing) {
            r.landing_taken(start);
        }
        // Late: published after the period's end, which a loop on time publishes before it.
        let late = clock.ahead(end) < 0.0;
        match period.output {
            Output::Idle {
                time,
                rejected,
                margins,
            } => {
                clock.tick(time, false, false);
                let (rtf, overruns) = (clock.real_time_factor(), clock.overruns);
                let health = clock.health(rejected, tracking_failures, false);
                drop(clock);
                {
                    let mut s = link.lock();
                    if let Some(snap) = s.snapshot.as_mut() {
                        snap.at_rest(time, rejected, margins);
                        snap.rtf = rtf;
                        snap.overruns = overruns;
                    }
                    s.events.extend(period.events);
                    if let Some(mut h) = health {
                        // At rest the shape holds: so does its contact.
                        h.self_contact = s
                            .snapshot
                            .as_ref()
                            .and_then(|x| x.view.shape)
                            .is_some_and(|x| x.surface_gap_over_h < 1.0);
                        s.health = h;
                    }
                }
                self.step_state.sim_time = time;
                publish_step(&mut self.stream, &self.step_state, &mut self.stream_failures);
            }
            Output::Snapshot(mut snapshot, began) => {
                let time = snapshot.view.time;
                clock.tick(time, late, simulated_late);
                snapshot.rtf = clock.real_time_factor();
                snapshot.overruns = clock.overruns;
                if began {
                    clock.onset(time);
                }
                let contact = snapshot.view.shape.is_some_and(|x| x.surface_gap_over_h < 1.0);
                let health = clock.health(snapshot.rejected, tracking_failures, contact);
                drop(clock);
                {
                    let mut s = link.lock();
                    if began {
                        s.onsets.push(snapshot.clone());
                    }
                    if self.stream.is_some() {
                        self.step_state.fill(&snapshot.view, segments, events_so_far);
                    }
                    s.snapshot = Some(snapshot);
                    s.events.extend(period.events);
                    if let Some(h) = health {
                        s.health = h;
                    }
                }
                if began || took_commands {
                    link.publish_now.notify_one();
                }
                if self.stream.is_some() {
                    publish_step(&mut self.stream, &self.step_state, &mut self.stream_failures);
                }
            }
            Output::Interrupted { time, steps } => {
                clock.tick(time, late, simulated_late);
                let (rtf, overruns) = (clock.real_time_factor(), clock.overruns);
                drop(clock);
                let why = if link.lock().stop { "the stop" } else { "a reset" };
                crate::log_line!(
                    "ribbon_actuator: the control period at t = {start:.6} s gave way to {why} (its work to t = {time:.6} s, {steps} dynamic steps)"
                );
                if let Some(r) = &self.recorder {
                    r.interrupted(start, steps);
                }
                let mut s = link.lock();
                if let Some(snap) = s.snapshot.as_mut() {
                    snap.rtf = rtf;
                    snap.overruns = overruns;
                }
                s.events.extend(period.events);
            }
        }
    }
}

/// The interrupt of a control period begun at wall time `started`, asked before each of its
/// dynamic steps: past [`LONG_PERIOD`] it gives way to a stop or a reset waiting in `link`,
/// and once a second of work it says so and brings the published real-time factor up to
/// date (the period's partial progress counts).
fn long_period(
    link: &Link,
    clock: &Mutex<Timekeeper>,
    started: Instant,
    reported: &mut u64,
    steps: usize,
    sim_time: Real,
) -> bool {
    let work = started.elapsed();
    if work < LONG_PERIOD {
        return false;
    }
    let report = work.as_secs() > *reported;
    let mut progress = None;
    if report {
        *reported = work.as_secs();
        let mut c = lock(clock);
        c.progress(sim_time);
        // This period, still running, is over already.
        progress = Some((c.real_time_factor(), c.overruns + u64::from(!c.fast)));
        drop(c);
        crate::log_line!(
            "ribbon_actuator: one control period has taken {} s of work so far (simulated time {sim_time:.6} s, {steps} dynamic steps); a stop or a reset interrupts it",
            *reported
        );
    }
    // One lock for the snapshot's update and the question.
    let mut s = link.lock();
    if let (Some((rtf, overruns)), Some(snap)) = (progress, s.snapshot.as_mut()) {
        snap.rtf = rtf;
        snap.overruns = overruns;
    }
    s.stop || !s.reset.is_empty()
}

/// Sends one step on the stream; a failure is logged (rate limited) and the step goes on.
fn publish_step(stream: &mut Option<StatePublisher>, state: &StepState, log: &mut Warner) {
    if let Some(p) = stream.as_mut()
        && let Err(e) = p.publish(state)
    {
        log.warn(&e.to_string());
    }
}

/// Whether `count` grew within the last [`HEALTH_HOLD`], remembering in `last` the count and
/// when it last grew (a count that fell, as some do at a reset, starts again without growing).
fn grew_recently(last: &mut Option<(u64, Option<Instant>)>, count: u64, now: Instant) -> bool {
    let when = match *last {
        Some((c, _)) if count > c => Some(now),
        Some((c, w)) if count == c => w,
        Some(_) => None,
        None => (count > 0).then_some(now),
    };
    *last = Some((count, when));
    when.is_some_and(|t| now.duration_since(t) < HEALTH_HOLD)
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
    /// Control periods published after their end (realtime mode).
    overruns: u64,
    warner: Warner,
    /// Control periods so far.
    periods: u64,
    /// The work of each period of the current window (s), and its overruns.
    works: Vec<Real>,
    /// The least lead of the current window (s).
    window_lead: Real,
    window_overruns: u64,
    /// Whether a window has ended since [`Timekeeper::health`] was last asked.
    rolled: bool,
    /// The onsets of the last [`HEALTH_HOLD`]: when, and how late (s).
    recent_onsets: std::collections::VecDeque<(Instant, Real)>,
    /// The last counts of refused commands and lost equilibria, and when they last grew.
    last_rejected: Option<(u64, Option<Instant>)>,
    last_tracking_failures: Option<(u64, Option<Instant>)>,
    health: Health,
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
            periods: 0,
            // A second of periods; a longer window (a machine faster than real time in
            // fast mode) keeps the first second's worth.
            works: Vec::with_capacity(4096),
            window_lead: Real::INFINITY,
            window_overruns: 0,
            rolled: false,
            recent_onsets: std::collections::VecDeque::new(),
            last_rejected: None,
            last_tracking_failures: None,
            health: Health::default(),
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

    /// A control period's simulation took `work` of wall time (one published or not: a
    /// period simulated ahead and gone back on was work too).
    fn work(&mut self, work: Duration, reached: Real) {
        if self.works.len() < self.works.capacity() {
            self.works.push(work.as_secs_f64());
        }
        if !self.fast {
            self.window_lead = self.window_lead.min(self.ahead(reached));
        }
    }

    /// `n` periods simulated ahead were taken back.
    fn taken_back(&mut self, n: usize) {
        self.health.taken_back += n as u64;
    }

    /// A control period ending at simulated time `sim_time` was published, `late` if after
    /// its end (a loop on time publishes it before), `simulated_late` if its simulation
    /// ended after it too: counts an overrun, says when the simulation is behind, and
    /// re-anchors the realtime clock past [`MAX_LAG`].
    fn tick(&mut self, sim_time: Real, late: bool, simulated_late: bool) {
        self.periods += 1;
        let overran = !self.fast && late;
        self.window_overruns += u64::from(overran);
        self.progress(sim_time);
        if self.fast {
            return;
        }
        if overran {
            self.overruns += 1;
            self.health.simulated_late += u64::from(simulated_late);
        }
        let lag = -self.ahead(sim_time);
        // (An idle loop lets the simulation fall up to IDLE_SLEEP_MS behind, by design.)
        if lag > 10.0 * self.period + IDLE_SLEEP_MS as Real * 1e-3 {
            self.warner.warn(&format!(
                "realtime: the simulation is {:.1} ms behind the wall clock (real-time factor {:.2} over the last second, {} overrun control periods so far, {} of {} snap onsets left more than {:.0} ms late); fewer model.segments or a larger dynamics.tolerance would keep up",
                lag * 1e3,
                self.real_time_factor(),
                self.overruns,
                self.health.late_onsets,
                self.health.onsets,
                ONSET_LATE * 1e3
            ));
        }
        if lag > MAX_LAG {
            self.restart(sim_time);
        }
    }

    /// Takes in the simulated time `sim_time` reached: the real-time factor's window.
    fn progress(&mut self, sim_time: Real) {
        let now = Instant::now();
        self.latest = sim_time;
        let span = now.duration_since(self.window.0).as_secs_f64();
        if span >= 1.0 {
            self.rtf = Some((sim_time - self.window.1) / span);
            self.window = (now, sim_time);
            self.close_window();
        } else if sim_time < self.window.1 {
            // A reset moved nothing back (the clock goes on), but be safe.
            self.window = (now, sim_time);
        }
    }

    /// The work of the window just ended: its percentiles and overruns into [`Health`].
    fn close_window(&mut self) {
        let w = &mut self.works;
        w.sort_by(|a, b| a.total_cmp(b));
        let at = |q: Real| {
            w.get(((w.len() as Real - 1.0) * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        let h = &mut self.health;
        h.work = [at(0.5), at(0.99), at(0.999), w.last().copied().unwrap_or(0.0)];
        h.window_periods = w.len() as u64;
        h.window_overruns = std::mem::take(&mut self.window_overruns);
        let lead = std::mem::replace(&mut self.window_lead, Real::INFINITY);
        h.lead_min = if lead.is_finite() { lead } else { 0.0 };
        w.clear();
        self.rolled = true;
    }

    /// A snap's onset left the simulation at `sim_time`: how late, against the wall clock.
    fn onset(&mut self, sim_time: Real) {
        let late = if self.fast {
            0.0
        } else {
            (-self.ahead(sim_time)).max(0.0)
        };
        let h = &mut self.health;
        h.onsets += 1;
        h.late_onsets += u64::from(late > ONSET_LATE);
        h.last_onset_lateness = Some(late);
        let now = Instant::now();
        self.recent_onsets.retain(|(t, _)| now.duration_since(*t) < HEALTH_HOLD);
        self.recent_onsets.push_back((now, late));
    }

    /// The health as of the last full second (the onsets' as of now), if a second has
    /// ended since the last call.
    fn health(&mut self, rejected: u64, tracking_failures: u64, self_contact: bool) -> Option<Health> {
        if !std::mem::take(&mut self.rolled) {
            return None;
        }
        let now = Instant::now();
        let recent_rejected = grew_recently(&mut self.last_rejected, rejected, now);
        let recent_tracking_failure = grew_recently(&mut self.last_tracking_failures, tracking_failures, now);
        self.recent_onsets.retain(|(t, _)| now.duration_since(*t) < HEALTH_HOLD);
        let mut h = self.health.clone();
        h.realtime = !self.fast;
        h.rtf = self.real_time_factor();
        h.periods = self.periods;
        h.overruns = self.overruns;
        h.worst_onset_lateness = self.recent_onsets.iter().map(|o| o.1).fold(0.0, Real::max);
        h.rejected = rejected;
        h.recent_rejected = recent_rejected;
        h.tracking_failures = tracking_failures;
        h.recent_tracking_failure = recent_tracking_failure;
        h.self_contact = self_contact;
        Some(h)
    }

    /// Whether the period starting at simulated time `sim_time` is due: in realtime mode
    /// once the wall clock has reached its start, in fast mode at once.
    fn due(&self, sim_time: Real) -> bool {
        self.fast || self.ahead(sim_time) <= 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    #[test]
    fn a_lone_command_runs_ahead_at_once_and_a_stream_waits_the_quiet_time() {
        let t0 = Instant::now();
        let mut pace = Pace::default();
        // A reversal, the first news: no quiet time.
        pace.news(t0);
        assert_eq!(pace.quiet_left(t0), Duration::ZERO);
        // Another a second later: still lone.
        pace.news(t0 + 1000 * MS);
        assert_eq!(pace.quiet_left(t0 + 1000 * MS), Duration::ZERO);
        // A command every millisecond: quiet for QUIET after each, then free again.
        pace.news(t0 + 1001 * MS);
        assert_eq!(pace.quiet_left(t0 + 1001 * MS), QUIET);
        assert_eq!(pace.quiet_left(t0 + 1003 * MS), QUIET - 2 * MS);
        assert_eq!(pace.quiet_left(t0 + 1001 * MS + QUIET), Duration::ZERO);
        // News STREAM_GAP after the last is lone again.
        pace.news(t0 + 1001 * MS + STREAM_GAP);
        assert_eq!(pace.quiet_left(t0 + 1001 * MS + STREAM_GAP), Duration::ZERO);
    }

    #[test]
    fn a_copy_is_kept_once_the_work_since_the_last_reaches_the_replay_bound() {
        let mut pace = Pace::default();
        // A period on time keeps none; the first period ahead after it keeps one.
        assert!(!pace.keeps_copy(false));
        pace.simulated(false, false, MS);
        assert!(pace.keeps_copy(true));
        pace.simulated(true, true, REPLAY_WORK / 4);
        // Then none until the periods since have done REPLAY_WORK: going back to it redoes
        // less than that.
        let mut kept = Vec::new();
        for _ in 0..12 {
            let keep = pace.keeps_copy(true);
            kept.push(keep);
            pace.simulated(true, keep, REPLAY_WORK / 4);
        }
        assert_eq!(
            kept,
            [
                false, false, false, true, false, false, false, true, false, false, false, true
            ]
        );
        // After a period that takes longer than the bound, the next keeps one.
        for _ in 0..3 {
            let keep = pace.keeps_copy(true);
            assert!(keep || pace.since_copy.is_some_and(|w| w < REPLAY_WORK));
            pace.simulated(true, keep, 2 * REPLAY_WORK);
            assert!(
                pace.keeps_copy(true),
                "a period of more than the bound calls for a copy after it"
            );
        }
        // A period on time forgets the count: the next ahead keeps one again.
        pace.simulated(true, false, REPLAY_WORK / 4);
        pace.simulated(false, false, MS);
        assert!(pace.keeps_copy(true));
    }
}
