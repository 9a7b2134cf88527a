//! The followed equilibrium, whose next update may be computed on a thread of its own while
//! the dynamics step.
//!
//! During dynamics the followed equilibrium is brought to the stages at the end of an
//! interval of dynamic steps (`Simulation::update_tracker`), and the stages' angles there are
//! known before the steps begin: the follow depends on the tracker and that target alone,
//! and the steps do not touch the tracker. So the follow can run on a second core while the
//! steps run on the first ([`Followed::start`]), and the update at the interval's end takes
//! its result ([`Followed::follow`]) instead of computing it. That is the same computation on
//! the same data: the results are those of the follow done in place, to the bit.
//!
//! It is used only if it is that computation: the update must follow to the very target
//! the follow in flight was started for, from the tracker as it was then. Every access to
//! the tracker goes through [`Followed::get`], which, with a follow in flight, takes back
//! the tracker as it was before it (a copy the worker made first) and drops the follow; so
//! an update to another target (a snap's end, a settling, within the interval), or one that
//! never comes (an interrupted or failed step), leaves the tracker exactly as the sequential
//! code would.

use crate::Real;
use crate::solver::continuation::{ContinuationError, Jump, Tracker};
use std::sync::mpsc;
use std::thread::JoinHandle;

/// A follow to hand to the worker: the tracker and the target stage angles (rad).
type Job = (Box<Tracker>, [Real; 2]);
/// A follow done: the tracker after it, a copy of it before, and what the follow returned.
type Done = (Box<Tracker>, Box<Tracker>, Result<Vec<Jump>, ContinuationError>);

/// The thread that runs follows.
struct Worker {
    jobs: Option<mpsc::Sender<Job>>,
    done: mpsc::Receiver<Done>,
    handle: Option<JoinHandle<()>>,
}

impl Worker {
    fn spawn() -> Option<Self> {
        let (jobs, inbox) = mpsc::channel::<Job>();
        let (outbox, done) = mpsc::channel::<Done>();
        let handle = std::thread::Builder::new()
            .name("ribbon-tracker".into())
            .spawn(move || {
                for (mut tracker, to) in inbox {
                    let before = Box::new((*tracker).clone());
                    let result = tracker.follow(to);
                    if outbox.send((tracker, before, result)).is_err() {
                        break;
                    }
                }
            })
            .ok()?;
        Some(Self {
            jobs: Some(jobs),
            done,
            handle: Some(handle),
        })
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the job channel ends the thread's loop.
        self.jobs = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The followed equilibrium ([`Tracker`]), with at most one follow of it in flight.
pub(super) struct Followed {
    /// The tracker; `None` while a follow of it is in flight.
    tracker: Option<Box<Tracker>>,
    /// The target of the follow in flight, and where it started.
    flight: Option<[Real; 2]>,
    flight_from: [Real; 2],
    worker: Option<Worker>,
    /// Whether follows may run on the worker (a machine with more than one core).
    parallel: bool,
    /// Follows whose results were taken, and follows dropped.
    pub(super) taken: u64,
    pub(super) dropped: u64,
}

impl std::fmt::Debug for Followed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Followed")
            .field("tracker", &self.tracker)
            .field("flight", &self.flight)
            .field("parallel", &self.parallel)
            .field("taken", &self.taken)
            .field("dropped", &self.dropped)
            .finish()
    }
}

impl Followed {
    pub(super) fn new(tracker: Tracker) -> Self {
        let parallel = std::thread::available_parallelism().is_ok_and(|n| n.get() > 1);
        Self {
            flight_from: tracker.state.stage,
            tracker: Some(Box::new(tracker)),
            flight: None,
            worker: None,
            parallel,
            taken: 0,
            dropped: 0,
        }
    }

    /// Allows follows on the worker (`on`, where a second core exists) or not.
    pub(super) fn set_parallel(&mut self, on: bool) {
        self.drop_flight();
        self.parallel = on && std::thread::available_parallelism().is_ok_and(|n| n.get() > 1);
    }

    /// The tracker as the sequential code has it: a follow in flight is dropped first.
    pub(super) fn get(&mut self) -> &mut Tracker {
        self.drop_flight();
        self.tracker.as_mut().expect("the tracker is back")
    }

    /// The tracker where no follow of it can be in flight: outside a step, and in an
    /// update after its follow.
    pub(super) fn peek(&self) -> &Tracker {
        self.tracker
            .as_ref()
            .expect("no follow of the tracker is in flight here")
    }

    /// The stage angles of the tracker, or of the one in flight before its follow (rad).
    pub(super) fn stage(&self) -> [Real; 2] {
        match &self.tracker {
            Some(t) => t.state.stage,
            None => self.flight_from,
        }
    }

    /// Replaces the tracker.
    pub(super) fn replace(&mut self, tracker: Tracker) {
        self.drop_flight();
        self.tracker = Some(Box::new(tracker));
    }

    /// Starts following to `to` on the worker, if none is in flight and there is a second
    /// core; otherwise nothing (the update will follow in place).
    pub(super) fn start(&mut self, to: [Real; 2]) {
        if !self.parallel || self.flight.is_some() {
            return;
        }
        if self.worker.is_none() {
            self.worker = Worker::spawn();
            if self.worker.is_none() {
                self.parallel = false;
                return;
            }
        }
        let (Some(worker), Some(tracker)) = (&self.worker, self.tracker.take()) else {
            return;
        };
        self.flight_from = tracker.state.stage;
        let sent = worker.jobs.as_ref().map(|jobs| jobs.send((tracker, to)));
        match sent {
            Some(Ok(())) => self.flight = Some(to),
            Some(Err(mpsc::SendError((tracker, _)))) => {
                // The worker is gone: follow in place from now on.
                self.tracker = Some(tracker);
                self.worker = None;
                self.parallel = false;
            }
            None => unreachable!("the job channel is open while the worker lives"),
        }
    }

    /// Brings the tracker to `to`, as [`Tracker::follow`] does: by the follow in flight if
    /// it was started for `to`, else in place.
    pub(super) fn follow(&mut self, to: [Real; 2]) -> Result<Vec<Jump>, ContinuationError> {
        if self.flight == Some(to) {
            let (after, _, result) = self.receive();
            self.tracker = Some(after);
            self.taken += 1;
            return result;
        }
        self.get().follow(to)
    }

    /// Drops the follow in flight, if any: the tracker is again as it was before it.
    pub(super) fn drop_flight(&mut self) {
        if self.flight.is_some() {
            let (_, before, _) = self.receive();
            self.tracker = Some(before);
            self.dropped += 1;
        }
    }

    fn receive(&mut self) -> Done {
        self.flight = None;
        let worker = self.worker.as_ref().expect("a follow in flight has a worker");
        match worker.done.recv() {
            Ok(done) => done,
            // The follow panicked on the worker, as it would have in place.
            Err(_) => panic!("the followed equilibrium's follow panicked on its thread"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SimConfig;
    use crate::rod::RodModel;
    use crate::solver::Solver;
    use crate::solver::continuation::ContinuationOptions;

    fn tracker() -> Tracker {
        let cfg = SimConfig::default_config();
        let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
        let mut state = solver.model.base_state();
        solver.newton(&mut state).unwrap();
        let options = ContinuationOptions {
            max_step: 0.5f64.to_radians(),
            locate_tol: 0.01f64.to_radians(),
        };
        Tracker::new(solver, state, options)
    }

    /// The whole tracker, every cache and counter of its solver included, as text: floats
    /// print in the shortest form that reads back to the same bits, so equal texts are equal
    /// trackers.
    fn text(t: &Tracker) -> String {
        format!("{t:?}")
    }

    /// A follow run on the worker gives what the follow in place gives, to the bit: over a
    /// stretch of the branch and across the fold (a jump, its descent to the landing
    /// included); an update to another target than the one in flight, and any access
    /// between, find the tracker as it was before the follow in flight.
    #[test]
    fn a_follow_on_the_worker_is_the_follow_in_place() {
        let near = [1.0, 1.0];
        let past_the_fold = [2.1, 2.1];
        let mut sequential = tracker();
        let mut followed = Followed::new(sequential.clone());
        followed.parallel = true;

        followed.start(near);
        assert!(followed.flight.is_some(), "the follow did not start");
        assert_eq!(followed.stage(), [0.0, 0.0]);
        let got = followed.follow(near).unwrap();
        let want = sequential.follow(near).unwrap();
        assert_eq!((got, text(followed.peek())), (want, text(&sequential)));
        assert_eq!((followed.taken, followed.dropped), (1, 0));

        followed.start(past_the_fold);
        let got = followed.follow(past_the_fold).unwrap();
        let want = sequential.follow(past_the_fold).unwrap();
        assert_eq!(want.len(), 1, "a fold lies on the way");
        assert_eq!((got, text(followed.peek())), (want, text(&sequential)));

        // Started for one target, asked for another: dropped, then followed in place.
        let back = [1.9, 1.9];
        followed.start([1.5, 1.5]);
        let got = followed.follow(back).unwrap();
        let want = sequential.follow(back).unwrap();
        assert_eq!((got, text(followed.peek())), (want, text(&sequential)));
        // Started, then the tracker asked for: as before the follow.
        followed.start([1.5, 1.5]);
        assert_eq!(text(followed.get()), text(&sequential));
        assert_eq!((followed.taken, followed.dropped), (2, 2));
    }
}
