//! Distance to the next snap: the stage travel to the next fold, along the motion and for
//! each stage alone, kept up to date by a [`Scout`] thread without stalling the control loop.

use crate::Real;
use crate::dynamics::hybrid::Simulation;
use crate::solver::map::{Scout, ScoutRequest};
use crate::solver::sweep::path_at;
use std::time::{Duration, Instant};

/// Stage travel to the next fold, kept up to date by a [`Scout`] thread: along the line
/// from the stage angles to the setpoints (at rest: along the last motion), and for each
/// stage alone. The fold along a line is a fixed point of the stage plane, so the remaining
/// travel to it is exact as long as the stages keep to that line and the ribbon to its
/// branch; a new question is asked when either changes, and when the stages have moved
/// [`FORESIGHT_REFRESH`] from where the last one was asked and its answer is
/// [`FORESIGHT_PAUSE`] old (the single-stage margins are those of that point). Its copies
/// share the scout.
#[derive(Debug, Clone)]
pub struct Foresight {
    scout: std::sync::Arc<Scout>,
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
pub const FORESIGHT_REFRESH: Real = 2.0 * std::f64::consts::PI / 180.0;

/// Wall time after an answer before the scout is asked again only because the stages moved.
pub const FORESIGHT_PAUSE: Duration = Duration::from_secs(1);

/// How far ahead the scout looks (rad): a full turn (one stage alone snaps at about 210 deg).
pub const FORESIGHT_HORIZON: Real = 2.0 * std::f64::consts::PI;

impl Foresight {
    /// Starts a scout on a copy of `sim`'s solver.
    pub fn new(sim: &Simulation) -> Self {
        Self {
            scout: std::sync::Arc::new(Scout::start(sim.solver.clone(), FORESIGHT_HORIZON)),
            history: std::collections::VecDeque::new(),
            next_id: 0,
            last_direction: None,
            snaps: 0,
            shown: 0,
            answered_at: Instant::now(),
        }
    }

    /// Lowers the scout's priority below a loop paced to the wall clock
    /// ([`crate::background`]).
    pub fn beside_realtime_loop(&self) {
        self.scout.lower_priority(crate::background::Priority::Idle);
    }

    /// Whether the scout has answered since the margins were last read.
    pub fn has_news(&self) -> bool {
        self.scout.answer().is_some_and(|a| a.id != self.shown)
    }

    /// Asks what is needed and returns the margins: along the motion, then left +, left -,
    /// right +, right - (rad; -1 where none or not yet known).
    pub fn update(&mut self, sim: &Simulation) -> [Real; 5] {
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
