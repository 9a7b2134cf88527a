//! The followed equilibrium's update at the end of a dynamic step, computed beside the step.
//!
//! During dynamics the tracker is brought to the stages once a control period
//! ([`super::TRACK_PERIOD`]), after the period's dynamic steps: a continuation step of its
//! own, a fifth to a third of the period's work (docs/BENCHMARKS.md). It depends on the
//! stages' path alone, and the stages' angle at the step's end is known before the step
//! begins, so the update can run on another core while the dynamics run on this one: a
//! copy of the tracker, followed to that angle on rayon's pool ([`Beside::start`]). The
//! step's own update then takes the copy's result instead of computing it
//! ([`Beside::take`]), if it asks for exactly that update of the same tracker: the same
//! function of the same inputs, so the same bits as computing it in place. Anything else
//! (another angle, another kind of update, an update of the tracker earlier in the step,
//! the copy not begun by then, or begun and not done by half as long again as the update
//! costs from its start) computes it in place as before, and the copy's work is dropped: a
//! step waits on the other thread only for an update running its expected course.

use super::Real;
use crate::solver::continuation::{ContinuationError, Fold, Jump, Tracker};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, sync_channel};
use std::time::{Duration, Instant};

/// Whether the update that ends a dynamic step is computed beside it
/// ([`super::Simulation::follow_beside`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BesideMode {
    /// In place, after the step.
    Off,
    /// On another thread, if one has begun it by the time the step ends (else in place).
    WhenFree,
    /// On another thread, waited for however late it begins: the copy's result always, for
    /// the tests that hold it the same as the update in place.
    Always,
}

/// What a tracker's update returned: the folds it landed past, and the fold it stopped at
/// to land off the thread (with `defer`).
pub(super) type Followed = Result<(Vec<Jump>, Option<Fold>), ContinuationError>;

/// An update of a copy of the tracker under way on another thread (a copy of the
/// simulation has none: copies are taken between steps, when none is under way).
#[derive(Default)]
pub(super) struct Beside(Option<Update>);

struct Update {
    to: [Real; 2],
    defer: bool,
    wait: bool,
    /// Set by whichever comes first: the thread beginning the update (to the time it
    /// began, [`since_epoch`]), or the step giving it up ([`GIVEN_UP`]: taken in place, or
    /// not needed); the other then leaves it.
    claimed: Arc<AtomicU64>,
    result: Receiver<Option<Done>>,
}

/// The copy brought to the update's angle, what its update returned, and how long it took
/// (wall time).
type Done = (Tracker, Followed, Duration);

/// [`Update::claimed`] of an update the step gave up.
const GIVEN_UP: u64 = u64::MAX;

/// Nanoseconds (at least 1) since the first call in this process.
fn since_epoch() -> u64 {
    static EPOCH: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    let epoch = *EPOCH.get_or_init(Instant::now);
    (epoch.elapsed().as_nanos() as u64).max(1)
}

/// Brings `tracker` to `to` (deferring a saddle-node fold's landing with `defer`).
pub(super) fn follow(tracker: &mut Tracker, to: [Real; 2], defer: bool) -> Followed {
    if defer {
        tracker.follow_deferring(to)
    } else {
        tracker.follow(to).map(|jumps| (jumps, None))
    }
}

impl Beside {
    /// Starts following a copy of `tracker` to `to` on rayon's pool; with `wait` its
    /// result is waited for however late it begins.
    pub(super) fn start(tracker: &Tracker, to: [Real; 2], defer: bool, wait: bool) -> Self {
        let mut copy = tracker.clone();
        let claimed = Arc::new(AtomicU64::new(0));
        let (send, result) = sync_channel(1);
        let mine = Arc::clone(&claimed);
        rayon::spawn(move || {
            let begun = since_epoch();
            if mine
                .compare_exchange(0, begun, Ordering::AcqRel, Ordering::Acquire)
                .is_err()
            {
                return;
            }
            // A panic here is the update's own: the step computes it in place and meets it.
            let done = catch_unwind(AssertUnwindSafe(|| {
                let followed = follow(&mut copy, to, defer);
                (copy, followed, Duration::from_nanos(since_epoch() - begun))
            }));
            let _ = send.send(done.ok());
        });
        Self(Some(Update {
            to,
            defer,
            wait,
            claimed,
            result,
        }))
    }

    /// The tracker brought to `to`, what its update returned and how long it took, if that
    /// is the update under way and it has begun and ends by half as long again as `cost`
    /// (the update's expected wall time) from its start; `None` otherwise, the update then
    /// given up. The caller's tracker must be the one the update started from.
    pub(super) fn take(&mut self, to: [Real; 2], defer: bool, cost: Duration) -> Option<Done> {
        let update = self.0.take()?;
        if update.to != to || update.defer != defer {
            return None;
        }
        if update.wait {
            return update.result.recv().ok().flatten();
        }
        let begun = match update
            .claimed
            .compare_exchange(0, GIVEN_UP, Ordering::AcqRel, Ordering::Acquire)
        {
            Ok(_) => return None,
            Err(at) => at,
        };
        // Polled, not slept on: a thread woken from sleep takes tens of microseconds to run
        // again on a virtual machine, as long as a small model's whole update.
        let deadline = begun.saturating_add(cost.as_nanos() as u64 * 3 / 2);
        loop {
            match update.result.try_recv() {
                Ok(done) => return done,
                Err(TryRecvError::Disconnected) => return None,
                Err(TryRecvError::Empty) if since_epoch() >= deadline => return None,
                Err(TryRecvError::Empty) => std::hint::spin_loop(),
            }
        }
    }

    /// Gives up the update under way, if any.
    pub(super) fn clear(&mut self) {
        if let Some(update) = self.0.take() {
            // (An update already begun runs on; its result is dropped.)
            let _ = update
                .claimed
                .compare_exchange(0, GIVEN_UP, Ordering::AcqRel, Ordering::Acquire);
        }
    }
}

impl Drop for Beside {
    fn drop(&mut self) {
        self.clear();
    }
}

impl Clone for Beside {
    fn clone(&self) -> Self {
        Self(None)
    }
}

impl std::fmt::Debug for Beside {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Beside(under way)"
        } else {
            "Beside"
        })
    }
}
