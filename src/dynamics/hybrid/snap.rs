//! Where a snap is detected and recorded.
//!
//! A snap is the crossing of a fold of the followed equilibrium: a property of the
//! equilibria alone. So the simulation follows the quasi-static equilibrium at the stages'
//! angles alongside the dynamics ([`Tracker`], with a solver of its own), every
//! [`super::TRACK_PERIOD`] of simulated time (or [`super::TRACK_STEPS`] dynamic steps, if
//! longer) and at every reversal of a stage, straight along the stages' path between those
//! points (`Simulation::update_tracker`). Its continuation locates a fold to 0.01 deg and
//! lands on the equilibrium past it:
//! - the onset is the fold (stage angles; the time at which the stages passed it);
//!   `y0_before` and the energy before are the equilibrium's there;
//! - `y0_after` and the energy released are those of the equilibrium the snap lands on, at
//!   the onset: what the ribbon snaps to, whatever the stages do during the transit;
//! - the snap is under way ([`Simulation::snap_in_progress`]) from the onset until its end:
//!   the kinetic energy's envelope has fallen below `SNAP_END_KINETIC` of the elastic
//!   energy and `1e-3` of its peak (settled), or the next fold is crossed, or the run ends
//!   ([`Simulation::finish`]: unfinished);
//! - at a settled end the dynamic state must be near the predicted landing (within
//!   [`LANDED_FRACTION`] of the jump); if it is not, the equilibrium it settled on is found
//!   by descent and the tracker follows that one;
//! - if the stages come back across the fold before the ribbon has left the lost branch
//!   (the lost branch exists again, and the state is nearer to it than to the landing and
//!   within [`LANDED_FRACTION`] of the jump), the event is [`SnapKind::Returned`]: no snap,
//!   and the tracker follows the old branch again.
//!
//! Neither the integrator nor the stage speed enter the onset: a purely dynamic integrator
//! reports its snaps at the same stage angles as the hybrid and the statics.
//!
//! ## The landing off the simulation's thread
//! Landing past a fold is a descent of some 400 Newton steps. With
//! [`Simulation::defer_landings`] it runs on a thread of its own, on a copy of the tracker's
//! solver, so that the step in which the stages cross a saddle-node fold is no longer than
//! any other: the snap begins at once (its onset, the lost state, the dynamics from it), and
//! what depends on the landing waits for it: the tracker's updates (held, with the stages'
//! path, and followed from the landing when it is taken), the return test, the event. The
//! landing is taken when the caller says ([`Simulation::take_landing`], as soon as
//! [`Simulation::landing_ready`]), when something needs it at once (the snap's end, the end
//! of the run), or at the latest [`super::LANDING_DEADLINE`] of simulated time after the
//! onset. The landing is the same whenever it is taken (a function of the fold and the
//! solver's state), and so is everything after it, given the step at which it was taken.
//! Once the landing is taken the tracker catches up on the held path, in straight pieces,
//! at most [`super::CATCH_UP_TRAVEL`] an update while the snap is under way (at once when
//! none is), so that no period pays for the whole of it. A fold crossed meanwhile is met
//! when the tracker reaches it, with the time at which the stages crossed it. A candidate
//! fold whose lowest eigenvalue had not fallen as at a saddle-node lands at once, as without
//! deferral, since its landing decides whether it is a fold at all; one that had, but whose
//! landing proves to lie on the same branch (the fold is then within the locating step
//! beyond), was provisional: the snap stays under way, and the fold met next on the branch
//! takes the onset's place, with the motion recorded since.

use super::beside::{self, Beside};
use super::{
    CATCH_UP_TRAVEL, LANDED_FRACTION, LANDING_DEADLINE, Mode, RETURN_BAND, RETURN_DWELL, Simulation, SnapKind,
};
use crate::Real;
use crate::observe::{Observables, Shape};
use crate::rod::RodState;
use crate::solver::Solver;
use crate::solver::continuation::{ContinuationError, Fold, Jump, KnownLanding, Landing, Tracker, land_among};
use std::sync::{Arc, Mutex, OnceLock};

/// How a snap's record ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SnapEnd {
    /// The motion settled after it.
    Settled,
    /// The next fold was crossed first (the stages turned back before the ringing died).
    NextSnap,
    /// Still under way when the run ended.
    Unfinished,
}

impl SnapEnd {
    /// The name used in JSON and in `SnapEvent.end`.
    pub fn name(self) -> &'static str {
        match self {
            SnapEnd::Settled => "settled",
            SnapEnd::NextSnap => "next-snap",
            SnapEnd::Unfinished => "unfinished",
        }
    }
}

/// A snap: the loss of a stable equilibrium and the motion to the next one.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SnapEvent {
    /// Time of the onset: when the stages passed the fold (s).
    pub time: Real,
    /// Stage angles at the onset: the fold (rad).
    pub stage_at_onset: [Real; 2],
    /// `y0` of the equilibrium at the fold (m).
    pub y0_before: Real,
    /// `y0` of the equilibrium landed on, at the onset (m).
    pub y0_after: Real,
    /// Elastic energy released, before minus after (J).
    pub energy_released: Real,
    /// Peak kinetic energy during the snap (J).
    pub peak_kinetic_energy: Real,
    /// Onset to end (s).
    pub duration: Real,
    /// `duration / t_b`.
    pub duration_over_tb: Real,
    /// Time from the onset to the first passage of the midpoint's width direction through
    /// the ribbon's plane (`d2(0) · y = 0`), if it passed (s).
    pub transit_time: Option<Real>,
    /// Flip, fold, M-shape, other, or returned.
    pub kind: SnapKind,
    /// How the record ended.
    pub end: SnapEnd,
}

/// A snap in progress.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Pending {
    pub(super) time: Real,
    pub(super) stage: [Real; 2],
    /// The unit direction (max-norm 1) in which the stages crossed the fold.
    pub(super) crossing: [Real; 2],
    pub(super) before: Observables,
    /// Where it lands, once known.
    pub(super) landed: Option<Landed>,
    /// The last stable state of the lost branch.
    pub(super) lost: RodState,
    pub(super) peak_kinetic: Real,
    pub(super) transit: Option<Real>,
    /// Time and midpoint flip indicator after the last dynamic step, to interpolate the
    /// transit's passage between steps.
    pub(super) mid_last: Option<(Real, Real)>,
    /// Whether the ribbon has come nearer to the landing than to the lost branch.
    pub(super) committed: bool,
    /// Whether its fold proved not to be one when its landing, computed off the thread, was
    /// taken: the descent landed on the same branch (the corrector's basin had only shrunk,
    /// within the locating step of the fold). The next fold met on the branch is the snap's
    /// true onset and takes its place; if none is met before the motion settles, there was
    /// no snap, and the record ends as returned.
    pub(super) provisional: bool,
    /// Since when it has been near the lost branch with the stages back across the fold.
    pub(super) near_old_since: Option<Real>,
}

impl Pending {
    fn new(
        time: Real,
        stage: [Real; 2],
        dir: [Real; 2],
        before: &Observables,
        lost: &RodState,
        landed: Option<Landed>,
    ) -> Self {
        let n = dir[0].abs().max(dir[1].abs()).max(Real::MIN_POSITIVE);
        Self {
            time,
            stage,
            crossing: [dir[0] / n, dir[1] / n],
            before: before.clone(),
            landed,
            lost: lost.clone(),
            peak_kinetic: 0.0,
            transit: None,
            mid_last: None,
            committed: false,
            near_old_since: None,
            provisional: false,
        }
    }
}

/// What a snap's landing tells of it.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Landed {
    pub(super) before_shape: Shape,
    pub(super) after: Observables,
    pub(super) after_shape: Shape,
    /// The distance between the equilibria before and after the jump.
    pub(super) size: Real,
}

impl Landed {
    /// A jump from the equilibrium `before` to `after` (whose observables are `after_obs`),
    /// looked at by `solver`: the shapes on both sides and the jump's size.
    fn between(solver: &mut Solver, before: &RodState, after: &RodState, after_obs: Observables) -> Self {
        let before_shape = solver.shape(&mut before.clone());
        let after_shape = solver.shape(&mut after.clone());
        Self {
            before_shape,
            after: after_obs,
            after_shape,
            size: solver.distance(before, after),
        }
    }
}

/// What the landing's thread hands back: its solver (a copy of the tracker's, whose
/// factorization is then the landing's), and the landing with what it tells of the snap.
type Worked = (Solver, Result<(Landing, Landed), ContinuationError>);

/// A landing computed off the simulation's thread.
#[derive(Debug, Clone)]
pub(super) struct Deferred {
    /// The landing's thread (or, if none could be started, its result).
    worker: Worker,
    /// The fold it lands past.
    fold: Fold,
    /// When it is taken at the latest (simulated time).
    due: Real,
}

/// A straight piece of the stages' path that the tracker has still to follow: its stretch of
/// the trace (times and stage angles, from the tracker's point on) and where it ends.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Piece {
    trace: Vec<(Real, [Real; 2])>,
    to: [Real; 2],
}

impl Piece {
    /// Whether `next` goes on along the same line, the same way: then the two are one
    /// straight piece, followed in one go.
    fn continued_by(&self, next: &[(Real, [Real; 2])], to: [Real; 2]) -> bool {
        let start = self.trace[0].1;
        let a = [self.to[0] - start[0], self.to[1] - start[1]];
        let from = next[0].1;
        let b = [to[0] - from[0], to[1] - from[1]];
        let cross = a[0] * b[1] - a[1] * b[0];
        let dot = a[0] * b[0] + a[1] * b[1];
        let scale = a[0].abs().max(a[1].abs()) * b[0].abs().max(b[1].abs());
        from == self.to && dot > 0.0 && cross.abs() <= 1e-9 * scale
    }
}

/// The landing's thread, shared by the copies of a simulation ([`Simulation`] is cloned
/// to run ahead of the wall clock and go back when a command comes): whichever copy
/// takes the landing first joins the thread, and the others take a copy of its result.
#[derive(Debug, Clone)]
struct Worker {
    handle: Arc<Mutex<Option<std::thread::JoinHandle<Worked>>>>,
    result: Arc<OnceLock<Option<Worked>>>,
}

/// Lands past `fold` with `solver`, and looks at the shapes before and after.
fn land_with_shapes(mut solver: Solver, fold: &Fold, known: &[KnownLanding]) -> Worked {
    let result = land_among(&mut solver, fold, known).map(|landing| {
        let j = &landing.jump;
        let landed = Landed::between(&mut solver, &j.state_before, &j.state_after, j.after.clone());
        (landing, landed)
    });
    (solver, result)
}

impl Deferred {
    /// Starts landing past `fold` on a thread of its own, with a copy of `solver`, to be
    /// taken at `due` at the latest.
    fn start(tracker: &Tracker, fold: Fold, due: Real) -> Self {
        let solver = &tracker.solver;
        let (copy, job, known) = (solver.clone(), fold.clone(), tracker.known_landings().to_vec());
        let worker = match std::thread::Builder::new().name("landing".into()).spawn(move || {
            crate::background::lower_priority(crate::background::Priority::Below);
            land_with_shapes(copy, &job, &known)
        }) {
            Ok(handle) => Worker {
                handle: Arc::new(Mutex::new(Some(handle))),
                result: Arc::new(OnceLock::new()),
            },
            // No thread to be had: land here and now, as without deferral.
            Err(_) => Worker {
                handle: Arc::new(Mutex::new(None)),
                result: Arc::new(OnceLock::from(Some(land_with_shapes(
                    solver.clone(),
                    &fold,
                    tracker.known_landings(),
                )))),
            },
        };
        Self { worker, fold, due }
    }

    fn ready(&self) -> bool {
        let w = &self.worker;
        w.result.get().is_some() || w.lock_handle().as_ref().is_some_and(|h| h.is_finished())
    }
}

impl Worker {
    /// The thread's handle, until it is joined.
    fn lock_handle(&self) -> std::sync::MutexGuard<'_, Option<std::thread::JoinHandle<Worked>>> {
        // The lock only guards the handle's hand-over: a panic elsewhere leaves it usable.
        self.handle.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The landing, waited for (by the first of the copies to ask; the others read what it
    /// found); `None` if its thread panicked.
    fn join(&self) -> Option<Worked> {
        self.result
            .get_or_init(|| self.lock_handle().take().and_then(|h| h.join().ok()))
            .clone()
    }
}

impl Simulation {
    /// Whether a landing computed off the thread has finished and waits to be taken.
    pub fn landing_ready(&self) -> bool {
        self.deferred.as_ref().is_some_and(Deferred::ready)
    }

    /// Whether a landing is being computed off the thread ([`Simulation::defer_landings`]).
    pub fn landing_awaited(&self) -> bool {
        self.deferred.is_some()
    }

    /// Takes the landing being computed off the thread, if any, waiting for it if it has
    /// not finished: the tracker lands on it, and its updates from then on follow the
    /// stages' path held since the onset, [`super::CATCH_UP_TRAVEL`] at a time, until it is
    /// up to date (a fold met on the way begins its snap, at the time the stages crossed it).
    pub fn take_landing(&mut self) {
        self.join_landing();
    }

    /// During a snap, after each dynamic step: the peak kinetic energy, and the transit (the
    /// first passage of the midpoint's width direction through the ribbon's plane),
    /// interpolated linearly between the steps around it.
    pub(super) fn record_snap_motion(&mut self) {
        let (kinetic, now) = (self.kinetic, self.state.time);
        let Some(p) = &mut self.pending else { return };
        p.peak_kinetic = p.peak_kinetic.max(kinetic);
        if p.transit.is_none() {
            let mid = mid_flip_indicator(&self.solver);
            if mid * p.before.flip_indicator <= 0.0 {
                let at = match p.mid_last {
                    Some((t, m)) if m != mid && m * mid <= 0.0 => t + (now - t) * m / (m - mid),
                    _ => now,
                };
                p.transit = Some(at - p.time);
            }
            p.mid_last = Some((now, mid));
        }
    }

    /// Brings the followed equilibrium along the stages' path since its last update (a
    /// straight line: the path is cut at every reversal) to their current angles. Each
    /// fold crossed on the way begins a snap; returns the time and stage angles of the
    /// last onset, if any. While a landing is awaited off the thread, and while the tracker
    /// catches up after it, the path is held instead (see the module doc).
    pub(super) fn update_tracker(&mut self) -> Option<(Real, [Real; 2])> {
        self.update_tracker_with(false)
    }

    /// [`Simulation::update_tracker`]; with `force`, a landing awaited off the thread (and
    /// one that begins in this update) is waited for and taken, and the whole path held for
    /// it followed.
    pub(super) fn update_tracker_with(&mut self, force: bool) -> Option<(Real, [Real; 2])> {
        // An update under way beside the step serves the first update after it started, if
        // it is that one; none after (the tracker has moved).
        let mut beside = std::mem::take(&mut self.beside);
        if self.deferred.is_none() && self.held.is_empty() {
            return self.follow_trace(&mut beside);
        }
        self.hold_trace();
        let mut onset = None;
        loop {
            if let Some(d) = &self.deferred {
                if !force && self.state.time < d.due {
                    return onset;
                }
                self.join_landing();
            }
            // With no snap under way there is no period to keep cheap: catch up at once.
            let all = force || self.pending.is_none();
            let budget = if all { Real::INFINITY } else { CATCH_UP_TRAVEL };
            onset = self.follow_held(budget).or(onset);
            if self.deferred.is_none() && (self.held.is_empty() || !all) {
                if self.held.is_empty() && self.pending.is_some() && self.mode == Mode::Dynamic {
                    self.check_return();
                }
                return onset;
            }
        }
    }

    /// Holds the trace since the last update as a piece of the path still to follow (one
    /// piece with the last if it goes on along the same line), and starts the trace anew.
    fn hold_trace(&mut self) {
        let last = *self.trace.last().expect("the trace holds the tracker's point");
        if self.trace.len() > 1 && self.trace[0].1 != last.1 {
            match self.held.last_mut() {
                Some(piece) if piece.continued_by(&self.trace, last.1) => {
                    piece.trace.extend_from_slice(&self.trace[1..]);
                    piece.to = last.1;
                }
                _ => self.held.push(Piece {
                    trace: self.trace.clone(),
                    to: last.1,
                }),
            }
        }
        self.trace.clear();
        self.trace.push(last);
    }

    /// Follows the held path for at most `budget` of stage travel (rad, of the faster
    /// stage), or up to a fold that begins a landing off the thread. Returns the last onset.
    fn follow_held(&mut self, budget: Real) -> Option<(Real, [Real; 2])> {
        let mut onset = None;
        let mut left = budget;
        while self.deferred.is_none() && left > 0.0 && !self.held.is_empty() {
            let piece = self.held.remove(0);
            let from = self.tracker.state.stage;
            let d = [piece.to[0] - from[0], piece.to[1] - from[1]];
            let length = d[0].abs().max(d[1].abs());
            let whole = length <= left;
            let to = if whole {
                piece.to
            } else {
                let f = left / length;
                [from[0] + f * d[0], from[1] + f * d[1]]
            };
            left -= length.min(left);
            onset = self.follow_to(to, &piece.trace, &mut Beside::default()).or(onset);
            // The rest of a piece cut by the budget or by a fold waits.
            if !whole || self.deferred.is_some() {
                self.held.insert(0, piece);
            }
        }
        onset
    }

    /// Takes the landing awaited off the thread (waiting for it) and lands the tracker on it;
    /// the path held meanwhile is followed from there.
    fn join_landing(&mut self) {
        let Some(Deferred { worker, fold, .. }) = self.deferred.take() else {
            return;
        };
        match worker.join() {
            Some((solver, Ok((landing, landed)))) => {
                self.tracker.land_on(solver, &fold, &landing);
                if landing.same_branch {
                    // The corrector's basin had only shrunk: the tracker goes on along the
                    // branch, and the next fold on it is the snap's true onset.
                    if let Some(p) = self.pending.as_mut() {
                        p.provisional = true;
                    }
                } else if let Some(p) = self.pending.as_mut() {
                    p.landed = Some(landed);
                }
            }
            failed => {
                // No landing (a failed descent, or its thread died): as a tracker lost
                // without a fold in dynamics, follow the equilibrium nearest to the motion.
                self.counters.tracking_failures += 1;
                if let Some((solver, _)) = failed {
                    self.tracker.solver = solver;
                }
                let mut eq = self.state.rod.clone();
                eq.set_stage(&self.tracker.solver.model, fold.stage_after);
                let landed = if self.tracker.solver.descend(&mut eq).is_ok() {
                    self.tracker.reseat(eq.clone());
                    eq
                } else {
                    fold.state_before.clone()
                };
                let solver = &mut self.tracker.solver;
                let mut after = landed;
                let obs = solver.observe(&mut after);
                let landed = Landed::between(solver, &fold.state_before, &after, obs);
                if let Some(p) = self.pending.as_mut() {
                    p.landed = Some(landed);
                }
            }
        }
    }

    /// Follows the trace to its last point (the body of [`Simulation::update_tracker`] when
    /// nothing is held); the trace then starts anew there.
    fn follow_trace(&mut self, beside: &mut Beside) -> Option<(Real, [Real; 2])> {
        let &(_, to) = self.trace.last().expect("the trace holds the tracker's point");
        let trace = std::mem::take(&mut self.trace);
        let onset = self.follow_to(to, &trace, beside);
        self.trace = trace;
        if self.deferred.is_some() {
            // A fold began a landing off the thread: the rest of the path waits for it.
            self.hold_trace();
            return onset;
        }
        let last = *self.trace.last().expect("non-empty");
        self.trace.clear();
        self.trace.push(last);
        if self.pending.is_some() && self.mode == Mode::Dynamic {
            self.check_return();
        }
        onset
    }

    /// Whether the tracker's next update lands past a saddle-node fold off this thread. (A
    /// fold met while a snap is under way that the ribbon has not committed to may be of a
    /// branch it never reached, which the landing decides at once.)
    pub(super) fn defers_next_fold(&self) -> bool {
        self.defer_landings && self.pending.as_ref().is_none_or(|p| p.committed || p.provisional)
    }

    /// Brings the tracker to `to` along the straight line from where it is, the stages'
    /// times along it in `trace`; begins a snap at each fold crossed. Returns the last onset.
    /// The update is taken from `beside` if that one is under way there.
    fn follow_to(
        &mut self,
        to: [Real; 2],
        trace: &[(Real, [Real; 2])],
        beside: &mut Beside,
    ) -> Option<(Real, [Real; 2])> {
        let from = self.tracker.state.stage;
        let mut onset = None;
        if to != from {
            if self.mode == Mode::Dynamic {
                self.counters.tracking_updates += 1;
            }
            let defer = self.defers_next_fold();
            let followed = match beside.take(to, defer, self.update_cost) {
                Some((tracker, followed, took)) => {
                    self.counters.tracking_beside += 1;
                    self.tracker = tracker;
                    self.update_cost = took;
                    followed
                }
                None => {
                    let begun = std::time::Instant::now();
                    let followed = beside::follow(&mut self.tracker, to, defer);
                    self.update_cost = begun.elapsed();
                    followed
                }
            };
            match followed {
                Ok((jumps, fold)) => {
                    for jump in jumps {
                        if self.not_on_folded_branch(&jump) {
                            // The stages crossed back over both folds before the ribbon
                            // left the first branch (the bistable strip near the cusp is
                            // narrow): the snap under way returned, and this fold is of a
                            // branch the ribbon never reached.
                            let mut eq = jump.state_after.clone();
                            let obs = self.solver.observe(&mut eq);
                            let now = self.state.time;
                            self.emit(SnapKind::Returned, &obs, SnapEnd::Settled, now);
                            // No snap under way any more: an onset begun earlier in this
                            // update is over (tests/fuzz.rs found the caller expecting one).
                            onset = None;
                            continue;
                        }
                        let t_on = time_at(trace, from, to, jump.stage_at_fold, self.state.time);
                        self.begin_snap(&jump, t_on, [to[0] - from[0], to[1] - from[1]]);
                        onset = Some((t_on, jump.stage_at_fold));
                    }
                    if let Some(fold) = fold {
                        let t_on = time_at(trace, from, to, fold.stage_at_fold, self.state.time);
                        onset = Some((t_on, fold.stage_at_fold));
                        self.begin_deferred_snap(fold, t_on, [to[0] - from[0], to[1] - from[1]]);
                    }
                }
                Err(_) => {
                    // Lost without a fold (a failed corrector far from one). In dynamics:
                    // follow the equilibrium nearest to the motion. In quasi-static tracking
                    // the state is the lost equilibrium itself: the step hands the motion to
                    // the dynamics, whose settling re-seats the tracker.
                    self.counters.tracking_failures += 1;
                    if self.mode == Mode::Dynamic {
                        let mut eq = self.state.rod.clone();
                        eq.set_stage(&self.solver.model, to);
                        if self.solver.descend(&mut eq).is_ok() {
                            self.tracker.reseat(eq);
                        }
                    } else {
                        self.tracker_lost = true;
                    }
                }
            }
        }
        onset
    }

    /// Whether a fold of the followed branch, crossed while a snap is under way that the
    /// ribbon has not yet committed to, is of a branch the ribbon is not on: it is nearer
    /// to where the jump lands than to where it starts.
    fn not_on_folded_branch(&self, jump: &Jump) -> bool {
        if self.pending.as_ref().is_none_or(|p| p.committed || p.provisional) {
            return false;
        }
        let rod = &self.state.rod;
        self.tracker.distance(rod, &jump.state_after) < self.tracker.distance(rod, &jump.state_before)
    }

    /// Begins a snap at the fold of `jump`, passed at time `time` going along `dir`.
    fn begin_snap(&mut self, jump: &Jump, time: Real, dir: [Real; 2]) {
        let provisional = self.take_provisional();
        self.close_snap(SnapEnd::NextSnap, time);
        let landed = Landed::between(
            &mut self.tracker.solver,
            &jump.state_before,
            &jump.state_after,
            jump.after.clone(),
        );
        self.pending = Some(Pending::new(
            time,
            jump.stage_at_fold,
            dir,
            &jump.before,
            &jump.state_before,
            Some(landed),
        ));
        self.carry_motion(provisional);
        self.lost = None;
    }

    /// The snap under way if its fold proved not to be one (taken out: the fold about to
    /// begin is its true onset).
    fn take_provisional(&mut self) -> Option<Pending> {
        self.pending.take_if(|p| p.provisional)
    }

    /// What the motion did since a provisional onset belongs to the snap that replaces it:
    /// its peak kinetic energy, and its transit, from the new onset.
    fn carry_motion(&mut self, provisional: Option<Pending>) {
        let (Some(old), Some(p)) = (provisional, self.pending.as_mut()) else {
            return;
        };
        p.peak_kinetic = p.peak_kinetic.max(old.peak_kinetic);
        p.transit = old.transit.map(|t| t + old.time - p.time);
        p.mid_last = old.mid_last;
    }

    /// Begins a snap at `fold`, passed at time `time` going along `dir`, whose landing is
    /// computed off the thread, with the rest of the trace held for it.
    fn begin_deferred_snap(&mut self, fold: Fold, time: Real, dir: [Real; 2]) {
        let provisional = self.take_provisional();
        self.close_snap(SnapEnd::NextSnap, time);
        self.pending = Some(Pending::new(
            time,
            fold.stage_at_fold,
            dir,
            &fold.before,
            &fold.state_before,
            None,
        ));
        self.carry_motion(provisional);
        self.lost = None;
        self.deferred = Some(Deferred::start(&self.tracker, fold, time + LANDING_DEADLINE));
    }

    /// During a snap, at each update of the followed equilibrium: whether the ribbon has
    /// left the lost branch (it came nearer to the landing than to the lost branch: from
    /// then on it is committed), and, with the stages back across the fold, whether it has
    /// stayed on the lost branch, which then exists again: within [`RETURN_BAND`] of the
    /// jump from it for [`RETURN_DWELL`] bending times, longer than the slowest mode's
    /// period (a departure from a fold runs away monotonically along its critical mode; a
    /// ribbon that rings about the old equilibrium for a whole period stays). Then the snap
    /// ends as [`SnapKind::Returned`].
    fn check_return(&mut self) {
        let Some(p) = &self.pending else { return };
        let Some(size) = p.landed.as_ref().map(|l| l.size) else {
            return;
        };
        if p.committed {
            // Nothing of the lost branch decides anything once the ribbon has left it (a
            // committed snap cannot return): following it back across its fold, where the
            // branch's correctors are slowest, would cost milliseconds of a control period
            // for nothing.
            self.lost = None;
            return;
        }
        let stage = self.tracker.state.stage;
        let back = (stage[0] - p.stage[0]) * p.crossing[0] + (stage[1] - p.stage[1]) * p.crossing[1] < 0.0;
        let d_new = self.tracker.distance(&self.state.rod, &self.tracker.state);
        let lost_state = p.lost.clone();
        let mut d_old = self.tracker.distance(&self.state.rod, &lost_state);
        if back {
            let options = self.tracker.options;
            let lost = self
                .lost
                .get_or_insert_with(|| Tracker::new(self.tracker.solver.clone(), lost_state, options));
            match lost.follow(stage) {
                Ok(jumps) if jumps.is_empty() => d_old = lost.distance(&self.state.rod, &lost.state),
                _ => self.lost = None,
            }
        } else {
            self.lost = None;
        }
        let now = self.state.time;
        let t_b = self.t_b;
        let p = self.pending.as_mut().expect("checked above");
        if d_new < d_old {
            p.committed = true;
        }
        let near_old = !p.committed && self.lost.is_some() && d_old < RETURN_BAND * size;
        if !near_old {
            p.near_old_since = None;
            return;
        }
        let since = *p.near_old_since.get_or_insert(now);
        if now - since >= RETURN_DWELL * t_b {
            let lost = self.lost.take().expect("followed above");
            let mut eq = lost.state.clone();
            let obs = self.solver.observe(&mut eq);
            self.tracker = lost;
            self.emit(SnapKind::Returned, &obs, SnapEnd::Settled, now);
        }
    }

    /// Ends the snap under way, if any. It landed where predicted unless the motion
    /// settled farther than [`LANDED_FRACTION`] of the jump from there; then the equilibrium
    /// it settled on, found by descent, is where it landed, and the tracker follows that.
    /// The snap's record ends at `at` (simulated time: now, or the next onset). Its landing
    /// must be known (the callers take it first).
    pub(super) fn close_snap(&mut self, end: SnapEnd, at: Real) {
        let Some(p) = &self.pending else { return };
        let Some(landed) = &p.landed else {
            // A provisional onset whose true fold never came (the stages turned back within
            // a locating step of it): no snap; the record says so, as a return.
            // (A snap whose landing is awaited is not closed: its callers take it first.)
            let before = p.before.clone();
            self.emit(SnapKind::Returned, &before, end, at);
            return;
        };
        let elsewhere = end == SnapEnd::Settled
            && self.tracker.distance(&self.state.rod, &self.tracker.state) > LANDED_FRACTION * landed.size;
        let settled_on = elsewhere
            .then(|| {
                let mut eq = self.state.rod.clone();
                self.solver.descend(&mut eq).is_ok().then_some(eq)
            })
            .flatten();
        let (size, before_shape) = (landed.size, landed.before_shape);
        let Some(mut eq) = settled_on else {
            let kind = crate::solver::sweep::classify_shapes(&before_shape, &landed.after_shape, &landed.after);
            let after = landed.after.clone();
            self.emit(kind, &after, end, at);
            return;
        };
        let returned = self
            .lost
            .as_ref()
            .is_some_and(|l| l.distance(&eq, &l.state) <= LANDED_FRACTION * size);
        let (obs, shape) = self.solver.observe_with_shape(&mut eq);
        let kind = if returned {
            SnapKind::Returned
        } else {
            crate::solver::sweep::classify_shapes(&before_shape, &shape, &obs)
        };
        self.tracker.reseat(eq);
        self.emit(kind, &obs, end, at);
    }

    /// Records the snap under way as an event landing on `after`, its record ended at `at`
    /// (simulated time), and clears it.
    pub(super) fn emit(&mut self, kind: SnapKind, after: &Observables, end: SnapEnd, at: Real) {
        let Some(p) = self.pending.take() else { return };
        self.lost = None;
        let duration = at - p.time;
        self.events.push(SnapEvent {
            time: self.epoch + p.time,
            stage_at_onset: p.stage,
            y0_before: p.before.y0,
            y0_after: after.y0,
            energy_released: p.before.energy.elastic() - after.energy.elastic(),
            peak_kinetic_energy: p.peak_kinetic,
            duration,
            duration_over_tb: duration / self.t_b,
            transit_time: p.transit,
            kind,
            end,
        });
    }
}

/// When the stages passed `stage` on the way from `from` to `to`, by `trace` (or `now` if
/// the trace does not say).
fn time_at(trace: &[(Real, [Real; 2])], from: [Real; 2], to: [Real; 2], stage: [Real; 2], now: Real) -> Real {
    // The axis that moved most measures the progress along the path.
    let i = if (to[0] - from[0]).abs() >= (to[1] - from[1]).abs() {
        0
    } else {
        1
    };
    let target = stage[i];
    for w in trace.windows(2) {
        let ((ta, sa), (tb, sb)) = (w[0], w[1]);
        if (sa[i] - target) * (sb[i] - target) <= 0.0 && sa[i] != sb[i] {
            return ta + (target - sa[i]) / (sb[i] - sa[i]) * (tb - ta);
        }
    }
    trace.last().map_or(now, |p| p.0)
}

/// `d2(s = 0) · y` from the kinematics of the solver's last evaluation (the observables'
/// flip indicator without the rest of them).
fn mid_flip_indicator(solver: &Solver) -> Real {
    crate::observe::mid_width_direction(solver.model.segments, &solver.eval.kin.d2)[1]
}
