//! The snap map: where in the plane of the two stage angles `(phi_left, phi_right)` each
//! stable branch of the ribbon ceases to exist, and how far the stages can go from a given
//! equilibrium before it does.
//!
//! A branch's fold curve is found along rays: from an equilibrium on it, the continuation
//! ([`Continuation::to_fold`]) follows the branch along the straight stage path
//! `phi = phi_0 + t u` (`u` of max-norm 1, so `t` is the travel of the faster stage) until the
//! first fold, located to 0.01 deg. Rays from the base state at `(0, 0)` give the base
//! branch's fold curve; rays from the inverted arch at `(pi, pi)` (reached along the
//! diagonal, the paper's protocol) give the inverted branch's. Where a point of the plane
//! lies inside both curves, the ribbon is bistable there; the crossing of a curve is a snap,
//! whatever the path and the speed.
//!
//! The map follows only the rays that the ribbon's symmetries do not give: the mirrors
//! `x -> -x` and `y -> -y` of the base branch ([`fold_map`]'s base rays), and the turn of every
//! director by pi that takes the base arch to the inverted one (its rays are the base rays
//! moved by `(pi, pi)`).
//!
//! The same ray search, from the equilibrium at hand, answers a controller's question "how
//! far can the stages go before the ribbon snaps" ([`margins`]).

use super::Solver;
use super::continuation::{Continuation, ContinuationError, ContinuationOptions};
use super::sweep::{SnapKind, classify};
use crate::Real;
use crate::rod::RodState;
use std::f64::consts::PI;

/// Where a ray from an equilibrium meets the fold of its branch.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RayFold {
    /// Direction angle of the ray in the stage plane (rad, from the `phi_left` axis).
    pub angle: Real,
    /// Its unit direction (max-norm 1).
    pub direction: [Real; 2],
    /// The fold: stage angles (rad), if one lies within the horizon.
    pub fold: Option<[Real; 2]>,
    /// Stage travel to it (rad, max-norm).
    pub travel: Option<Real>,
    /// What the snap there does.
    pub kind: Option<SnapKind>,
}

/// The unit direction (max-norm 1) of the ray at `angle` (rad).
pub fn ray_direction(angle: Real) -> [Real; 2] {
    let (s, c) = angle.sin_cos();
    let n = c.abs().max(s.abs());
    [c / n, s / n]
}

/// Follows the branch of the stable equilibrium `state` along `direction` (any length) for
/// at most `horizon` (rad, max-norm travel) and returns where it folds.
pub fn fold_along(
    solver: &mut Solver,
    state: &RodState,
    direction: [Real; 2],
    horizon: Real,
) -> Result<RayFold, ContinuationError> {
    let n = direction[0].abs().max(direction[1].abs());
    let u = [direction[0] / n, direction[1] / n];
    let mut st = state.clone();
    let mut cont = Continuation::new(solver, &mut st, ContinuationOptions::default());
    let jump = cont.to_fold(&mut st, u, horizon)?;
    let kind = jump.as_ref().map(|j| {
        let mut before = j.state_before.clone();
        let shape_before = solver.shape(&mut before);
        let mut after = j.state_after.clone();
        let shape_after = solver.shape(&mut after);
        classify(j, &shape_before, &shape_after)
    });
    let fold = jump.map(|j| j.stage_at_fold);
    Ok(RayFold {
        angle: u[1].atan2(u[0]),
        direction: u,
        travel: fold.map(|f| (f[0] - state.stage[0]).abs().max((f[1] - state.stage[1]).abs())),
        fold,
        kind,
    })
}

/// How far the stages can go from the equilibrium `state` before a fold (rad): along
/// `direction`, and each stage alone, the other held, in its positive and negative
/// direction. `None` where no fold lies within `horizon`.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Margins {
    /// Along the given direction (travel of the faster stage).
    pub along: Option<Real>,
    /// The left stage alone: positive, negative direction.
    pub left: [Option<Real>; 2],
    /// The right stage alone: positive, negative direction.
    pub right: [Option<Real>; 2],
}

/// [`Margins`] of `state` (a stable equilibrium) along `direction` (`None`: only the single
/// stages), within `horizon` (rad).
pub fn margins(
    solver: &mut Solver,
    state: &RodState,
    direction: Option<[Real; 2]>,
    horizon: Real,
) -> Result<Margins, ContinuationError> {
    let mut travel = |d: [Real; 2]| fold_along(solver, state, d, horizon).map(|r| r.travel);
    let along = match direction {
        Some(d) if d != [0.0, 0.0] => travel(d)?,
        _ => None,
    };
    Ok(Margins {
        along,
        left: [travel([1.0, 0.0])?, travel([-1.0, 0.0])?],
        right: [travel([0.0, 1.0])?, travel([0.0, -1.0])?],
    })
}

/// How far (relative to R) the inverted arch's nodes may lie from the base state's for its
/// rays to be the base rays moved by (pi, pi) ([`fold_map`]): the two are the same arch to the
/// solver's tolerance (1e-9).
const TURNED_ARCH: Real = 1e-6;

/// The fold curves of the base and the inverted branch.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FoldMap {
    /// Rays from the base state at `(0, 0)`.
    pub base: Vec<RayFold>,
    /// The inverted arch's stage angles (rad), if the diagonal reaches it by a flip.
    pub inverted_at: Option<[Real; 2]>,
    /// Rays from the inverted arch (empty without it).
    pub inverted: Vec<RayFold>,
    /// The horizon of every ray (rad).
    pub horizon: Real,
}

/// The map of `solver`'s model with `rays` rays per branch, evenly spaced in angle, each up
/// to `horizon` (rad), on `threads` threads ([`crate::parallel`]: the same map whatever
/// their number).
pub fn fold_map(solver: &Solver, rays: usize, horizon: Real, threads: usize) -> Result<FoldMap, ContinuationError> {
    let mut s = solver.clone();
    let mut base = s.model.base_state();
    s.newton(&mut base).map_err(|source| ContinuationError::StepFailed {
        phi_deg: 0.0,
        ratio: 1.0,
        source,
    })?;
    // The inverted arch: the diagonal to half a turn, through the flip.
    let mut inverted = base.clone();
    let jumps = Continuation::new(&mut s, &mut inverted, ContinuationOptions::default()).advance(
        &mut inverted,
        [1.0, 1.0],
        PI,
    )?;
    let flipped = jumps.iter().any(|j| {
        let mut a = j.state_before.clone();
        let sa = s.shape(&mut a);
        let mut b = j.state_after.clone();
        let sb = s.shape(&mut b);
        classify(j, &sa, &sb) == SnapKind::Flip
    });
    let angles: Vec<Real> = (0..rays).map(|k| 2.0 * PI * k as Real / rays as Real).collect();
    // Each ray on a fresh copy of the solver: one warmed by the ray before it (its lowest
    // mode's start, its factorization) would make a ray's result depend on which thread
    // ran which rays before it.
    let rays_from = |from: &RodState, angles: &[Real]| -> Result<Vec<RayFold>, ContinuationError> {
        crate::parallel::ordered_map(
            angles,
            threads,
            |&angle| fold_along(&mut solver.clone(), from, ray_direction(angle), horizon),
            &|_, _| {},
        )
        .into_iter()
        .collect()
    };
    let base_rays = base_rays(&s.model, &angles, rays_from, &base)?;
    // The inverted arch at (pi, pi) is the base state with every director turned by pi
    // about the tangent, which adds pi to both stage angles and changes no energy, no shape
    // and no eigenvalue (gravity included: it acts on the centerline alone). So the
    // inverted branch along `(pi, pi) + t u` is the base branch along `t u` so turned: it
    // folds after the same travel, in the same kind of snap, and its rays are the base
    // rays moved by (pi, pi) (tests/map.rs holds them against rays followed from the
    // inverted arch). A diagonal that ended elsewhere, which no ribbon of ours does, has
    // its rays followed.
    let inverted_rays = if !flipped {
        Vec::new()
    } else if s.model.node_distance(&inverted, &base) <= TURNED_ARCH {
        base_rays
            .iter()
            .map(|ray| RayFold {
                fold: ray.fold.map(|f| [f[0] + PI, f[1] + PI]),
                ..*ray
            })
            .collect()
    } else {
        rays_from(&inverted, &angles)?
    };
    Ok(FoldMap {
        base: base_rays,
        inverted_at: flipped.then_some(inverted.stage),
        inverted: inverted_rays,
        horizon,
    })
}

/// A symmetry of the base branch in the stage plane: the stage angles swapped (the mirror
/// `x -> -x`, which exchanges the clamps), negated (the mirror `y -> -y`, which turns each
/// stage the other way), or both.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Mirror {
    swap: bool,
    negate: bool,
}

impl Mirror {
    /// The fold of the mirrored ray (stage angles, rad).
    fn fold(self, f: [Real; 2]) -> [Real; 2] {
        let f = if self.swap { [f[1], f[0]] } else { f };
        if self.negate { [-f[0], -f[1]] } else { f }
    }

    /// The index of the mirror image of ray `k` of `n` evenly spaced ones (angle `2 pi k / n`
    /// goes to `pi/2 - angle` when swapped, to `angle + pi` when negated).
    fn ray(self, k: usize, n: usize) -> usize {
        let k = if self.swap { (n / 4 + n - k % n) % n } else { k };
        if self.negate { (k + n / 2) % n } else { k }
    }
}

/// The base branch's rays at `angles` (the `n` evenly spaced ones of [`fold_map`]): each
/// followed by `rays_from` from the base state, or, where a mirror of the model's maps it to
/// one that is, that ray mirrored. The base state lies in the plane `y = 0` and is symmetric
/// under `x -> -x`, and every energy term keeps both mirrors, gravity too when it has no
/// component along the mirror's axis: the branch along the ray at `a` is then the mirror
/// image of the branch along the ray at `pi/2 - a` (`x -> -x`, `g_x = 0`) or at `a + pi`
/// (`y -> -y`, `g_y = 0`), and meets its fold after the same travel, in the same kind of snap
/// (the classification counts a change of sign of the middle's curvature, and the share of
/// the twist at the ends, which both mirrors keep). With both, a quarter of the rays are
/// followed. (tests/map.rs holds mirrored rays against followed ones.)
fn base_rays(
    model: &crate::rod::RodModel,
    angles: &[Real],
    rays_from: impl Fn(&RodState, &[Real]) -> Result<Vec<RayFold>, ContinuationError>,
    base: &RodState,
) -> Result<Vec<RayFold>, ContinuationError> {
    let n = angles.len();
    let mut mirrors = vec![Mirror {
        swap: false,
        negate: false,
    }];
    let swap = model.gravity.x == 0.0 && n % 4 == 0;
    let negate = model.gravity.y == 0.0 && n % 2 == 0;
    for (sw, ng) in [(true, false), (false, true), (true, true)] {
        if (swap || !sw) && (negate || !ng) {
            mirrors.push(Mirror { swap: sw, negate: ng });
        }
    }
    // Each ray's representative: the lowest index its mirrors reach, and the mirror that
    // takes the representative to it (each mirror is its own inverse).
    let source: Vec<(usize, Mirror)> = (0..n)
        .map(|k| {
            mirrors
                .iter()
                .map(|&m| (m.ray(k, n), m))
                .min_by_key(|&(r, _)| r)
                .expect("the identity")
        })
        .collect();
    let followed: Vec<usize> = (0..n).filter(|&k| source[k].0 == k).collect();
    let followed_angles: Vec<Real> = followed.iter().map(|&k| angles[k]).collect();
    let results = rays_from(base, &followed_angles)?;
    let at = |k: usize| &results[followed.binary_search(&k).expect("a followed ray")];
    Ok((0..n)
        .map(|k| {
            let (r, m) = source[k];
            let u = ray_direction(angles[k]);
            RayFold {
                angle: u[1].atan2(u[0]),
                direction: u,
                fold: at(r).fold.map(|f| m.fold(f)),
                ..*at(r)
            }
        })
        .collect())
}

/// A question for a [`Scout`]: the followed equilibrium and the direction of motion.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoutRequest {
    /// The asker's tag, returned with the answer.
    pub id: u64,
    /// A stable equilibrium of the scout's model.
    pub state: RodState,
    /// The direction the stages move in, if they move.
    pub direction: Option<[Real; 2]>,
}

/// A [`Scout`]'s answer.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoutAnswer {
    /// The request's tag.
    pub id: u64,
    /// The stage angles it was computed at (rad).
    pub origin: [Real; 2],
    /// The fold along the request's direction (stage angles, rad), if within the horizon.
    pub fold_along: Option<[Real; 2]>,
    /// Travel of each stage alone to a fold (rad).
    pub margins: Margins,
}

#[derive(Debug, Default)]
struct ScoutSlot {
    request: Option<ScoutRequest>,
    answer: Option<ScoutAnswer>,
    stop: bool,
    /// A priority for the thread to lower itself to, before its next answer.
    priority: Option<crate::background::Priority>,
}

/// Answers "how far to the next fold" on a thread of its own, latest request first, so that
/// a simulation loop never waits for the continuation it takes.
#[derive(Debug)]
pub struct Scout {
    slot: std::sync::Arc<(std::sync::Mutex<ScoutSlot>, std::sync::Condvar)>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Scout {
    /// Starts the thread for `solver`'s model, looking up to `horizon` (rad) ahead.
    pub fn start(solver: Solver, horizon: Real) -> Self {
        let slot = std::sync::Arc::new((std::sync::Mutex::new(ScoutSlot::default()), std::sync::Condvar::new()));
        let shared = slot.clone();
        let thread = std::thread::Builder::new()
            .name("snap-scout".into())
            .spawn(move || {
                let mut solver = solver;
                loop {
                    let (request, priority) = {
                        let (lock, wake) = &*shared;
                        let mut s = lock.lock().expect("no panic holds the lock");
                        while s.request.is_none() && !s.stop {
                            s = wake.wait(s).expect("no panic holds the lock");
                        }
                        if s.stop {
                            return;
                        }
                        (s.request.take().expect("checked above"), s.priority.take())
                    };
                    if let Some(p) = priority {
                        crate::background::lower_priority(p);
                    }
                    let answer = Self::compute(&mut solver, &request, horizon);
                    if let Some(a) = answer {
                        shared.0.lock().expect("no panic holds the lock").answer = Some(a);
                    }
                }
            })
            .expect("a thread starts");
        Self {
            slot,
            thread: Some(thread),
        }
    }

    fn compute(solver: &mut Solver, request: &ScoutRequest, horizon: Real) -> Option<ScoutAnswer> {
        let fold_along = match request.direction {
            Some(d) => fold_along(solver, &request.state, d, horizon).ok()?.fold,
            None => None,
        };
        let margins = margins(solver, &request.state, None, horizon).ok()?;
        Some(ScoutAnswer {
            id: request.id,
            origin: request.state.stage,
            fold_along,
            margins,
        })
    }

    /// Lowers the thread's scheduling priority, from its next answer on (beside a loop paced
    /// to the wall clock: [`crate::background`]).
    pub fn lower_priority(&self, priority: crate::background::Priority) {
        self.slot.0.lock().expect("no panic holds the lock").priority = Some(priority);
    }

    /// Asks (replacing a request not yet taken up).
    pub fn ask(&self, request: ScoutRequest) {
        let (lock, wake) = &*self.slot;
        lock.lock().expect("no panic holds the lock").request = Some(request);
        wake.notify_all();
    }

    /// The latest answer, if any.
    pub fn answer(&self) -> Option<ScoutAnswer> {
        self.slot.0.lock().expect("no panic holds the lock").answer.clone()
    }
}

impl Drop for Scout {
    /// Tells the thread to stop, without waiting for it: an answer under way (up to about
    /// 0.4 s at N = 50) must not stall the caller (the node rebuilds its scout at a reset).
    fn drop(&mut self) {
        if let Ok(mut s) = self.slot.0.lock() {
            s.stop = true;
        }
        self.slot.1.notify_all();
        drop(self.thread.take());
    }
}
