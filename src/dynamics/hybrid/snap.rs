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

use super::{LANDED_FRACTION, Mode, RETURN_BAND, RETURN_DWELL, Simulation, SnapKind};
use crate::Real;
use crate::observe::{Observables, Shape};
use crate::rod::RodState;
use crate::solver::Solver;
use crate::solver::continuation::{Jump, Tracker};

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
    pub(super) before_shape: Shape,
    pub(super) after: Observables,
    pub(super) after_shape: Shape,
    /// The last stable state of the lost branch.
    pub(super) lost: RodState,
    /// The distance between the equilibria before and after the jump.
    pub(super) size: Real,
    pub(super) peak_kinetic: Real,
    pub(super) transit: Option<Real>,
    /// Time and midpoint flip indicator after the last dynamic step, to interpolate the
    /// transit's passage between steps.
    pub(super) mid_last: Option<(Real, Real)>,
    /// Whether the ribbon has come nearer to the landing than to the lost branch.
    pub(super) committed: bool,
    /// Since when it has been near the lost branch with the stages back across the fold.
    pub(super) near_old_since: Option<Real>,
}

impl Simulation {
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
    /// last onset, if any.
    pub(super) fn update_tracker(&mut self) -> Option<(Real, [Real; 2])> {
        let &(_, to) = self.trace.last().expect("the trace holds the tracker's point");
        let from = self.tracker.state.stage;
        let mut onset = None;
        if to != from {
            if self.mode == Mode::Dynamic {
                self.counters.tracking_updates += 1;
            }
            match self.tracker.follow(to) {
                Ok(jumps) => {
                    for jump in jumps {
                        if self.not_on_folded_branch(&jump) {
                            // The stages crossed back over both folds before the ribbon
                            // left the first branch (the bistable strip near the cusp is
                            // narrow): the snap under way returned, and this fold is of a
                            // branch the ribbon never reached.
                            let mut eq = jump.state_after.clone();
                            let obs = self.solver.observe(&mut eq);
                            self.emit(SnapKind::Returned, &obs, SnapEnd::Settled);
                            // No snap under way any more: an onset begun earlier in this
                            // update is over (tests/fuzz.rs found the caller expecting one).
                            onset = None;
                            continue;
                        }
                        let t_on = self.time_at(from, to, jump.stage_at_fold);
                        self.begin_snap(&jump, t_on, [to[0] - from[0], to[1] - from[1]]);
                        onset = Some((t_on, jump.stage_at_fold));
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
        let last = *self.trace.last().expect("non-empty");
        self.trace.clear();
        self.trace.push(last);
        if self.pending.is_some() && self.mode == Mode::Dynamic {
            self.check_return();
        }
        onset
    }

    /// Whether a fold of the followed branch, crossed while a snap is under way that the
    /// ribbon has not yet committed to, is of a branch the ribbon is not on: it is nearer
    /// to where the jump lands than to where it starts.
    fn not_on_folded_branch(&self, jump: &Jump) -> bool {
        if self.pending.as_ref().is_none_or(|p| p.committed) {
            return false;
        }
        let rod = &self.state.rod;
        self.tracker.distance(rod, &jump.state_after) < self.tracker.distance(rod, &jump.state_before)
    }

    /// When the stages passed `stage` on the way from `from` to `to` (by the trace).
    fn time_at(&self, from: [Real; 2], to: [Real; 2], stage: [Real; 2]) -> Real {
        // The axis that moved most measures the progress along the path.
        let i = if (to[0] - from[0]).abs() >= (to[1] - from[1]).abs() {
            0
        } else {
            1
        };
        let target = stage[i];
        for w in self.trace.windows(2) {
            let ((ta, sa), (tb, sb)) = (w[0], w[1]);
            if (sa[i] - target) * (sb[i] - target) <= 0.0 && sa[i] != sb[i] {
                return ta + (target - sa[i]) / (sb[i] - sa[i]) * (tb - ta);
            }
        }
        self.trace.last().map_or(self.state.time, |p| p.0)
    }

    /// Begins a snap at the fold of `jump`, passed at time `time` going along `dir`.
    fn begin_snap(&mut self, jump: &Jump, time: Real, dir: [Real; 2]) {
        self.close_snap(SnapEnd::NextSnap);
        let solver = &mut self.tracker.solver;
        let mut before = jump.state_before.clone();
        let before_shape = solver.shape(&mut before);
        let mut after = jump.state_after.clone();
        let after_shape = solver.shape(&mut after);
        let size = self.tracker.distance(&jump.state_before, &jump.state_after);
        let n = dir[0].abs().max(dir[1].abs()).max(Real::MIN_POSITIVE);
        self.lost = None;
        self.pending = Some(Pending {
            time,
            stage: jump.stage_at_fold,
            crossing: [dir[0] / n, dir[1] / n],
            before: jump.before.clone(),
            before_shape,
            after: jump.after.clone(),
            after_shape,
            lost: jump.state_before.clone(),
            size,
            peak_kinetic: 0.0,
            transit: None,
            mid_last: None,
            committed: false,
            near_old_since: None,
        });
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
        let stage = self.tracker.state.stage;
        let back = (stage[0] - p.stage[0]) * p.crossing[0] + (stage[1] - p.stage[1]) * p.crossing[1] < 0.0;
        let d_new = self.tracker.distance(&self.state.rod, &self.tracker.state);
        let (lost_state, size) = (p.lost.clone(), p.size);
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
            self.emit(SnapKind::Returned, &obs, SnapEnd::Settled);
        }
    }

    /// Ends the snap under way, if any. It landed where predicted unless the motion
    /// settled farther than [`LANDED_FRACTION`] of the jump from there; then the equilibrium
    /// it settled on, found by descent, is where it landed, and the tracker follows that.
    pub(super) fn close_snap(&mut self, end: SnapEnd) {
        let Some(p) = &self.pending else { return };
        let elsewhere = end == SnapEnd::Settled
            && self.tracker.distance(&self.state.rod, &self.tracker.state) > LANDED_FRACTION * p.size;
        let settled_on = elsewhere
            .then(|| {
                let mut eq = self.state.rod.clone();
                self.solver.descend(&mut eq).is_ok().then_some(eq)
            })
            .flatten();
        let Some(mut eq) = settled_on else {
            let kind = crate::solver::sweep::classify_shapes(&p.before_shape, &p.after_shape, &p.after);
            let after = p.after.clone();
            self.emit(kind, &after, end);
            return;
        };
        let returned = self
            .lost
            .as_ref()
            .is_some_and(|l| l.distance(&eq, &l.state) <= LANDED_FRACTION * p.size);
        let (obs, shape) = self.solver.observe_with_shape(&mut eq);
        let kind = if returned {
            SnapKind::Returned
        } else {
            crate::solver::sweep::classify_shapes(&p.before_shape, &shape, &obs)
        };
        self.tracker.reseat(eq);
        self.emit(kind, &obs, end);
    }

    /// Records the snap under way as an event landing on `after`, and clears it.
    pub(super) fn emit(&mut self, kind: SnapKind, after: &Observables, end: SnapEnd) {
        let Some(p) = self.pending.take() else { return };
        self.lost = None;
        let duration = self.state.time - p.time;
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

/// `d2(s = 0) · y` from the kinematics of the solver's last evaluation (the observables'
/// flip indicator without the rest of them).
fn mid_flip_indicator(solver: &Solver) -> Real {
    crate::observe::mid_width_direction(solver.model.segments, &solver.eval.kin.d2)[1]
}
