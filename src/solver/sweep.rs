//! A quasi-static ramp of the stages from the base state along a straight path
//! `phi = s (d_left, d_right) / max|d|`, by default the paper's protocol
//! `phi_left = phi_right = phi`, with the snaps located and the transition classified.
//!
//! ## Classification
//! - `flip`: a jump (a fold of the followed branch) takes the ribbon inside out: the
//!   midpoint's width direction `d2(0) · y` changes sign in the jump. `phi*` is the fold.
//! - `continuous`: no jump, but the ribbon passes inside out along the stable branch
//!   (`d2(0) · y` changes sign continuously). `phi*` is where the stage torque returns to
//!   zero (the paper's `T(phi*) = 0`), refined by regula falsi on the branch.
//! - `fold`: no flip by the end of the path, not an M-shape, and the twist gathered near
//!   the clamps: more than [`FOLD_END_TWIST_FRACTION`] of `∫|Omega3|` in the outer fifths
//!   (the linear response has 0.54 there, a flipped ribbon at 180 deg 0.46).
//! - `none`: none of these by the end of the path.

use super::continuation::{Branch, Continuation, ContinuationError, ContinuationOptions, Jump};
use super::{SolveError, Solver};
use crate::Real;
use crate::observe::{Observables, Shape};
use crate::rod::RodState;
use thiserror::Error;

/// End-twist fraction above which an unflipped ribbon counts as folded.
pub const FOLD_END_TWIST_FRACTION: Real = 0.7;

/// The outcome of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Transition {
    /// A snap inside out.
    Flip,
    /// Localized helices near the clamps, no flip.
    Fold,
    /// Inside out without a snap.
    Continuous,
    /// Nothing by the end of the path.
    None,
}

/// What a jump did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SnapKind {
    /// Inside out ([`is_flip`]).
    Flip,
    /// Into an M-shape ([`Shape::m_shape`]).
    MShape,
    /// Into a folded state: not inverted, `y0 < 0`, the twist in the outer fifths.
    Fold,
    /// Anything else.
    Other,
    /// The stages came back across the fold before the ribbon had left the lost branch: it
    /// stayed where it was, no snap (dynamic runs only).
    Returned,
}

impl SnapKind {
    /// The name used in JSON and in `SnapEvent.kind`.
    pub fn name(self) -> &'static str {
        match self {
            SnapKind::Flip => "flip",
            SnapKind::MShape => "m-shape",
            SnapKind::Fold => "fold",
            SnapKind::Other => "other",
            SnapKind::Returned => "returned",
        }
    }
}

/// One jump on the path, classified.
#[derive(Debug, Clone, PartialEq)]
pub struct Snap {
    /// The jump.
    pub jump: Jump,
    /// What it did.
    pub kind: SnapKind,
    /// The shape after it.
    pub shape_after: Shape,
}

/// The first self-contact on the path.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Contact {
    /// Stage angle of the first sample in contact (rad).
    pub phi: Real,
    /// The cross-sections' closest distance there, over `h` (< 1).
    pub surface_gap_over_h: Real,
    /// The centerline's closest distance there, over `w`.
    pub min_distance_over_w: Real,
}

/// One sample of the sweep, at a multiple of the step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Sample {
    /// Path parameter (rad): the travel of the faster stage (the stage angles are in
    /// `obs.stage`).
    pub phi: Real,
    /// Observables.
    pub obs: Observables,
    /// Self-distance, contact, M-shape.
    pub shape: Shape,
    /// Negative eigenvalues of the free-DOF Hessian.
    pub negative_eigenvalues: usize,
    /// Lowest eigenvalue of `H v = lambda M v` (1/s²).
    pub lowest_eigenvalue: Real,
}

/// Settings of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepOptions {
    /// Final angle (rad).
    pub to: Real,
    /// Sampling step (rad).
    pub step: Real,
    /// Largest continuation step (rad; default 4 deg): the samples inside a step longer than
    /// `step` come from the branch's cubic between the step's ends, checked against an
    /// equilibrium at its midpoint; at most `step`, every sample is solved, a step's end.
    pub max_step: Real,
    /// Fold location interval (rad; default 0.01 deg).
    pub locate_tol: Real,
    /// The stage path's direction `(d_left, d_right)`: `phi = s d / max|d|` for `s` from 0
    /// to `to` (default `(1, 1)`, the paper's protocol; `(1, 0)` turns the left stage alone).
    pub direction: [Real; 2],
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            to: std::f64::consts::PI,
            step: 0.5_f64.to_radians(),
            max_step: 4.0_f64.to_radians(),
            locate_tol: 0.01_f64.to_radians(),
            direction: [1.0, 1.0],
        }
    }
}

impl SweepOptions {
    /// The path's direction scaled to max-norm 1 (so that the path parameter is the travel
    /// of the faster stage), or `None` for a zero direction.
    pub fn unit_direction(&self) -> Option<[Real; 2]> {
        let d = self.direction;
        let n = d[0].abs().max(d[1].abs());
        (n > 0.0 && n.is_finite()).then(|| [d[0] / n, d[1] / n])
    }
}

/// Result of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepResult {
    /// Samples at `0, step, 2 step, ..., to`.
    pub samples: Vec<Sample>,
    /// Every jump, in order, classified.
    pub snaps: Vec<Snap>,
    /// The closest approach of the centerline to itself on the path (over `w`).
    pub min_distance_over_w: Real,
    /// The first self-contact, if any.
    pub contact: Option<Contact>,
    /// An M-shape on the path (a stable sample or a jump's end).
    pub m_shape: bool,
    /// Overall outcome.
    pub transition: Transition,
    /// The flip angle (rad of path parameter): the fold of a snap or the torque zero (along
    /// the path) of a continuous flip.
    pub phi_star: Option<Real>,
    /// `(dy0/dphi)/R` at `phi = 0` along the path (exact tangent of the discrete model).
    pub y0_slope: Real,
    /// `(dtau_left/dphi) R / C` at `phi = 0` along the path.
    pub torque_slope: Real,
    /// The state at the end of the path.
    pub final_state: RodState,
    /// How the samples were found.
    pub work: SweepWork,
}

/// How a sweep's samples were found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct SweepWork {
    /// Samples from the branch's cubic inside a long continuation step.
    pub interpolated: usize,
    /// Samples at a continuation step's end.
    pub stepped: usize,
    /// Long steps followed again sample by sample (a jump in them, or a cubic too far from
    /// the branch).
    pub redone: usize,
}

/// Why a sweep failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SweepError {
    /// The base state did not converge.
    #[error("base state: {0}")]
    Base(#[from] SolveError),
    /// Continuation failed.
    #[error(transparent)]
    Continuation(#[from] ContinuationError),
}

/// The path parameter of the stage angles `stage` on the path `phi = s dir` (`dir` of
/// max-norm 1): the faster stage's angle over its share.
pub fn path_at(stage: [Real; 2], dir: [Real; 2]) -> Real {
    let i = if dir[0].abs() >= dir[1].abs() { 0 } else { 1 };
    stage[i] / dir[i]
}

/// Whether a jump turns the width direction at the middle over (`d2(0) · y` from > 0 to
/// < 0): inside out when gravity does not move the arch out of its plane.
pub fn is_flip(jump: &Jump) -> bool {
    jump.before.flip_indicator > 0.0 && jump.after.flip_indicator < 0.0
}

/// Runs the stage path of `options` (by default the paper's protocol) from the base state.
/// `progress` is called after each sample.
pub fn sweep(
    solver: &mut Solver,
    options: SweepOptions,
    mut progress: impl FnMut(&Sample),
) -> Result<SweepResult, SweepError> {
    sweep_with_states(solver, options, |s, _| progress(s))
}

/// [`sweep`], handing `progress` each sample's state too (for a picture of it).
pub fn sweep_with_states(
    solver: &mut Solver,
    options: SweepOptions,
    mut progress: impl FnMut(&Sample, &RodState),
) -> Result<SweepResult, SweepError> {
    let model = solver.model.clone();
    let dir = options.unit_direction().unwrap_or([1.0, 1.0]);
    let mut state = model.base_state();
    solver.newton(&mut state)?;
    let (dy0, dtau) = solver.linear_response(&mut state, dir);
    let r = model.ribbon.arch_radius;
    let cont_opts = ContinuationOptions {
        max_step: options.max_step.max(options.step),
        locate_tol: options.locate_tol,
    };
    let mut cont = Continuation::new(solver, &mut state, cont_opts);
    let mut samples = Vec::new();
    let mut jumps = Vec::new();
    let mut sample_here =
        |cont: &mut Continuation<'_>, state: &mut RodState, phi: Real, between: Option<(&Observables, usize, Real)>| {
            let (mut obs, shape) = cont.solver.observe_with_shape(state);
            let (negative_eigenvalues, lowest_eigenvalue) = match between {
                // Inside a long step: the observables that a state off the branch by the cubic's
                // error would get wrong (the stiff stretching's forces) from the branch's cubic;
                // the inertia of the step's end, and the lowest eigenvalue interpolated.
                Some((precise, neg, lambda)) => {
                    obs.y0 = precise.y0;
                    obs.stage_torque = precise.stage_torque;
                    obs.wrench = precise.wrench;
                    obs.energy = precise.energy;
                    (neg, lambda)
                }
                None => (cont.solver.stability(state), cont.lowest_eigenvalue()),
            };
            let s = Sample {
                phi,
                obs,
                shape,
                negative_eigenvalues,
                lowest_eigenvalue,
            };
            progress(&s, state);
            s
        };
    samples.push(sample_here(&mut cont, &mut state, 0.0, None));
    let n_steps = (options.to / options.step - 1e-9).ceil().max(0.0) as usize;
    // Keep the state of each sample, to refine a torque zero from it.
    let mut states = vec![state.clone()];
    let mut at = 0.0;
    let mut k = 0;
    let longest = ((options.max_step / options.step) * (1.0 + 1e-9)).floor().max(1.0) as usize;
    let mut between = Between::new(&state, samples[0].obs.clone());
    let mut work = SweepWork::default();
    // After a long step refused, the path is followed sample by sample up to here.
    let mut short_until = 0;
    // The samples a long step spans, set by the cubic's error on the last one.
    let mut span = longest;
    while k < n_steps {
        let mut m = if k < short_until { 1 } else { span.min(n_steps - k) };
        // A fold ahead is met in steps of one sample: a long step with a jump in it is
        // followed again sample by sample.
        if let Some(d) = cont.branch().predicted_fold_distance() {
            m = m.min(((0.5 * d / options.step) as usize).max(1));
        }
        let target = ((k + m) as Real * options.step).min(options.to);
        if m == 1 {
            let found = cont.advance(&mut state, dir, target - at)?;
            if !found.is_empty() {
                // Past a jump the branch's memory starts again: the long steps grow back
                // from one sample (a cascade of snaps, as on a wide ribbon turned at one
                // stage, has one every few degrees).
                short_until = k + 1;
                span = 1;
            }
            jumps.extend(found);
            at = target;
            k += 1;
            samples.push(sample_here(&mut cont, &mut state, target, None));
            states.push(state.clone());
            work.stepped += 1;
            if k >= short_until {
                span = (2 * span).min(longest);
            }
            continue;
        }
        between.begin(&mut cont, &mut state, dir, at);
        // A fold met in a long step is not landed past (the step is taken again sample by
        // sample, which lands once).
        let (found, fold) = cont.advance_deferring(&mut state, dir, target - at)?;
        let interior: Vec<Real> = (k + 1..k + m).map(|j| j as Real * options.step).collect();
        let fit = if found.is_empty() && fold.is_none() {
            between.interpolate(&mut cont, &mut state, dir, at, target, &interior)
        } else {
            Fit::Jump
        };
        let error = match fit {
            Fit::Within { error } => error,
            refused => {
                // From the step's start again: after a jump (or a midpoint off every
                // branch) sample by sample to the step's end, else with a step the cubic's
                // error allows.
                state.clone_from(&between.start);
                cont.set_branch(&between.branch);
                cont.solver.stability(&mut state);
                match refused {
                    Fit::Beyond { error } if next_span(m, error) > 1 => span = next_span(m, error).min(m - 1),
                    // Where even two samples are too far apart for the cubic, a fold is
                    // likely near (the branch's derivatives grow without bound toward one):
                    // the samples are stepped up to the next jump, or for a while.
                    Fit::Beyond { .. } => short_until = (k + SHORT_SPANS * longest).min(n_steps),
                    // A jump, or a fold crossed: sample by sample to the step's end.
                    Fit::Jump | Fit::Off | Fit::Within { .. } => short_until = k + m,
                }
                work.redone += 1;
                continue;
            }
        };
        let neg = cont.solver.stability(&mut state);
        between.to.lambda = cont.lowest_eigenvalue();
        for (j, &phi) in interior.iter().enumerate() {
            let precise = between.observables_at(phi);
            let lambda = between.lowest_at(j, phi);
            let s = sample_here(&mut cont, &mut between.states[j], phi, Some((&precise, neg, lambda)));
            samples.push(s);
            states.push(between.states[j].clone());
        }
        work.interpolated += m - 1;
        work.stepped += 1;
        samples.push(sample_here(&mut cont, &mut state, target, None));
        states.push(state.clone());
        between.end_is_start();
        at = target;
        k += m;
        span = next_span(m, error).min(longest);
    }

    let snaps: Vec<Snap> = jumps
        .into_iter()
        .map(|jump| {
            let mut before = jump.state_before.clone();
            let shape_before = cont.solver.shape(&mut before);
            let mut after = jump.state_after.clone();
            let shape_after = cont.solver.shape(&mut after);
            let kind = classify(&jump, &shape_before, &shape_after);
            Snap {
                jump,
                kind,
                shape_after,
            }
        })
        .collect();
    let flip = snaps.iter().find(|s| s.kind == SnapKind::Flip).map(|s| &s.jump);
    // Inside out along the stable branch: the middle's easy-axis curvature changes sign
    // (into a state that is not an M-shape, which keeps the middle upright).
    let inside_out = (1..samples.len()).find(|&k| {
        samples[k - 1].shape.omega2_r[1] > 0.0 && samples[k].shape.omega2_r[1] <= 0.0 && !samples[k].shape.m_shape
    });
    let continuous = if flip.is_none() {
        inside_out.and_then(|k| torque_zero(&mut cont, &samples, &states, k, dir))
    } else {
        None
    };
    let (transition, phi_star) = if let Some(j) = flip {
        (Transition::Flip, Some(path_at(j.stage_at_fold, dir)))
    } else if let Some(phi) = continuous {
        (Transition::Continuous, Some(phi))
    } else {
        let last = samples.last().expect("at least the base sample");
        // No flip, no M-shape, the twist gathered at the clamps. (Neither `y0 < 0` nor
        // `d2(0) · y > 0` is a reliable sign here: at 180 deg the folded state can be
        // symmetric, `y0 = 0`, with its nearly straight middle turned either way.)
        if !last.shape.m_shape && last.obs.end_twist_fraction > FOLD_END_TWIST_FRACTION {
            (Transition::Fold, None)
        } else {
            (Transition::None, None)
        }
    };
    let c = model.c;
    let min_distance_over_w = samples
        .iter()
        .map(|s| s.shape.min_distance_over_w)
        .chain(snaps.iter().map(|s| s.shape_after.min_distance_over_w))
        .fold(Real::INFINITY, Real::min);
    let contact = samples
        .iter()
        .find(|s| s.shape.surface_gap_over_h < 1.0)
        .map(|s| Contact {
            phi: s.phi,
            surface_gap_over_h: s.shape.surface_gap_over_h,
            min_distance_over_w: s.shape.min_distance_over_w,
        });
    let m_shape = samples.iter().any(|s| s.shape.m_shape) || snaps.iter().any(|s| s.shape_after.m_shape);
    Ok(SweepResult {
        samples,
        snaps,
        min_distance_over_w,
        contact,
        m_shape,
        transition,
        phi_star,
        y0_slope: dy0 / r,
        torque_slope: dtau * r / c,
        final_state: state,
        work,
    })
}

/// A Newton step at a long step's cubic midpoint (with a Hessian of its own, relative to R and
/// in rad) larger than this says that the cubic between the step's ends does not lie on one
/// branch: a fold crossed unseen, whose jump is at least
/// [`super::continuation::SAME_BRANCH_DISTANCE`] away from the cusp, and half of it lies
/// between the cubic and either branch. The step is then followed again sample by sample.
/// On one branch the cubic's error peaked at 1e-5 on 2 deg steps 2 deg before the default
/// ribbon's fold (such steps are refused for their error first, [`INTERPOLATION_TOLERANCE`]).
pub const INTERPOLATION_REJECT: Real = 1e-5;

/// The path parameter's offset (rad) of the central differences that give the observables'
/// rates along the branch at a long step's ends: their error, `O(EPS²)` relative, is below
/// 1e-8, and the round-off `O(1e-16 / EPS)`.
const RATE_EPS: Real = 1e-4;

/// The observables a sample inside a long step takes from the branch's cubic (the others
/// come from its state): `y0`, the stage torques, the wrenches, the energies.
const PRECISE: usize = 1 + 2 + 12 + 5;

fn precise_fields(o: &Observables) -> [Real; PRECISE] {
    let mut f = [0.0; PRECISE];
    f[0] = o.y0;
    f[1..3].copy_from_slice(&o.stage_torque);
    for (end, w) in o.wrench.iter().enumerate() {
        let b = 3 + 6 * end;
        f[b..b + 3].copy_from_slice(&w.force);
        f[b + 3..b + 6].copy_from_slice(&w.torque);
    }
    let e = &o.energy;
    f[15..].copy_from_slice(&[e.stretch, e.bend, e.twist, e.ribbon_stretch, e.gravity]);
    f
}

fn set_precise_fields(o: &mut Observables, f: &[Real; PRECISE]) {
    o.y0 = f[0];
    o.stage_torque = [f[1], f[2]];
    for (end, w) in o.wrench.iter_mut().enumerate() {
        let b = 3 + 6 * end;
        w.force = [f[b], f[b + 1], f[b + 2]];
        w.torque = [f[b + 3], f[b + 4], f[b + 5]];
    }
    let e = &mut o.energy;
    [e.stretch, e.bend, e.twist, e.ribbon_stretch, e.gravity] = [f[15], f[16], f[17], f[18], f[19]];
}

/// A long step's samples: the cubic's midpoint within this of the equilibrium there (its
/// Newton step, relative to R and in rad). The cubic's error peaks near the middle; the
/// samples' observables, from cubics of their own, were within 1e-6 of solved equilibria
/// wherever the midpoint was within 1e-7 (`tests/sampling.rs`).
pub const INTERPOLATION_TOLERANCE: Real = 1e-7;

/// The samples of the next long step after one of `m` samples whose midpoint was `error` from
/// the branch: the cubic's error goes like the step's fourth power; at most twice as many,
/// with a margin of 0.8 on the step.
fn next_span(m: usize, error: Real) -> usize {
    let ratio = if error > 0.0 {
        0.8 * (INTERPOLATION_TOLERANCE / error).powf(0.25)
    } else {
        2.0
    };
    ((m as Real * ratio.min(2.0)) as usize).max(1)
}

/// The overlap `|v_a · M v_b|` of two M-normalised lowest modes above which they are one
/// mode followed along the branch (a step of a few degrees turns it by a few per cent; two
/// modes are M-orthogonal).
const SAME_MODE_OVERLAP: Real = 0.9;

/// After a long step of two samples refused for the cubic's error, the samples are stepped
/// one by one for this many of the longest steps, or up to the next jump.
const SHORT_SPANS: usize = 8;

/// How a long step's cubic fits its branch.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fit {
    /// Its midpoint within [`INTERPOLATION_TOLERANCE`] of the branch (`error`).
    Within { error: Real },
    /// Its midpoint `error` from an equilibrium, above the tolerance but below
    /// [`INTERPOLATION_REJECT`].
    Beyond { error: Real },
    /// Its midpoint off every branch (farther than [`INTERPOLATION_REJECT`], or where the
    /// energy is not convex): a fold crossed unseen.
    Off,
    /// A jump in the step.
    Jump,
}

/// A long step's ends: an equilibrium, its tangent `dq/dt`, its observables and their rates
/// along the branch.
#[derive(Debug, Clone)]
struct End {
    phi: Real,
    tangent: Vec<Real>,
    fields: [Real; PRECISE],
    rates: [Real; PRECISE],
    /// The observables, whose other fields the samples take from their states.
    obs: Observables,
    /// The lowest eigenvalue (1/s²) and its mode (M-normalised).
    lambda: Real,
    mode: Vec<Real>,
}

impl End {
    /// An end not yet filled (its path parameter NaN, which no start has).
    fn new(obs: Observables) -> Self {
        Self {
            phi: Real::NAN,
            tangent: Vec::new(),
            fields: [0.0; PRECISE],
            rates: [0.0; PRECISE],
            obs,
            lambda: 0.0,
            mode: Vec::new(),
        }
    }

    /// Fills the end from `state` (solved, at path parameter `phi`, its lowest eigenvalue the
    /// solver's last), factorizing its Hessian afresh ([`Solver::factor_at`]): the tangent's
    /// stiff components, and through them the forces' rates, need the Hessian of the point
    /// itself.
    fn fill(&mut self, solver: &mut Solver, state: &mut RodState, dir: [Real; 2], phi: Real, probe: &mut RodState) {
        self.phi = phi;
        self.mode.clear();
        self.mode.extend_from_slice(solver.last_lowest_mode());
        solver.factor_at(state);
        solver.tangent_into(state, dir, &mut self.tangent);
        self.obs = solver.observe(state);
        self.fields = precise_fields(&self.obs);
        let mut at = |sign: Real, probe: &mut RodState| {
            probe.clone_from(state);
            solver.advance(probe, &self.tangent, sign * RATE_EPS);
            let stage = [
                probe.stage[0] + sign * RATE_EPS * dir[0],
                probe.stage[1] + sign * RATE_EPS * dir[1],
            ];
            probe.set_stage(&solver.model, stage);
            precise_fields(&solver.observe(probe))
        };
        let plus = at(1.0, probe);
        let minus = at(-1.0, probe);
        for ((r, p), m) in self.rates.iter_mut().zip(plus).zip(minus) {
            *r = (p - m) / (2.0 * RATE_EPS);
        }
    }
}

/// The samples inside a long continuation step, from the cubic Hermite of its two ends: the
/// states for the shapes, the pictures and the torque zero's search, and the observables,
/// each from its own cubic with the rates at the ends.
#[derive(Debug)]
struct Between {
    /// The step's start.
    start: RodState,
    /// The branch's memory there.
    branch: Branch,
    /// The start's end (filled when its path parameter is the start's: the end of the long
    /// step before, or a step taken again from there).
    from: End,
    to: End,
    /// The interior samples' states.
    states: Vec<RodState>,
    probe: RodState,
    /// The end's free DOFs and tangent with its twists in the start's frames
    /// ([`twists_in_frames_of`]).
    end_q: Vec<Real>,
    end_rate: Vec<Real>,
    /// The cubic's midpoint and the lowest eigenvalue there (path parameter, 1/s²).
    mid: (Real, Real),
    /// Whether the lowest mode changes inside the step, and then the samples' lowest
    /// eigenvalues, solved.
    crossing: bool,
    lambdas: Vec<Real>,
}

impl Between {
    fn new(state: &RodState, obs: Observables) -> Self {
        Self {
            start: state.clone(),
            branch: Branch::default(),
            from: End::new(obs.clone()),
            to: End::new(obs),
            states: Vec::new(),
            probe: state.clone(),
            end_q: Vec::new(),
            end_rate: Vec::new(),
            mid: (0.0, 0.0),
            crossing: false,
            lambdas: Vec::new(),
        }
    }

    /// Takes `state` (solved at path parameter `at`, the solver's factorization of it at
    /// hand) as a long step's start.
    fn begin(&mut self, cont: &mut Continuation<'_>, state: &mut RodState, dir: [Real; 2], at: Real) {
        self.start.clone_from(state);
        self.branch.clone_from(cont.branch());
        if self.from.phi != at {
            self.from.fill(cont.solver, state, dir, at, &mut self.probe);
            self.from.lambda = cont.lowest_eigenvalue();
        }
    }

    /// The end of the step just taken starts the next.
    fn end_is_start(&mut self) {
        std::mem::swap(&mut self.from, &mut self.to);
    }

    /// Fills `states` with the cubic's states at the path parameters `interior` between the
    /// start (at `from`) and `end` (solved, at `to`, with the solver's factorization of it),
    /// and the end's rates; false when the cubic's midpoint is not on one branch with the
    /// ends ([`INTERPOLATION_REJECT`]).
    fn interpolate(
        &mut self,
        cont: &mut Continuation<'_>,
        end: &mut RodState,
        dir: [Real; 2],
        from: Real,
        to: Real,
        interior: &[Real],
    ) -> Fit {
        let solver = &mut *cont.solver;
        self.to.fill(solver, end, dir, to, &mut self.probe);
        twists_in_frames_of(
            &solver.model,
            &self.start,
            end,
            &self.to.tangent,
            &mut self.end_q,
            &mut self.end_rate,
        );
        let h = to - from;
        let cubic = |state: &mut RodState, this: &Self, phi: Real, solver: &Solver| {
            let free = solver.model.free_range();
            state.clone_from(&this.start);
            let [h00, h10, h01, h11] = hermite((phi - from) / h);
            for (((q, qa), (ta, qb)), tb) in state.q[free.clone()]
                .iter_mut()
                .zip(&this.start.q[free.clone()])
                .zip(this.from.tangent.iter().zip(&this.end_q))
                .zip(&this.end_rate)
            {
                *q = h00 * qa + h10 * h * ta + h01 * qb + h11 * h * tb;
            }
            state.set_stage(&solver.model, [phi * dir[0], phi * dir[1]]);
        };
        // The check: the midpoint one chord step from the branch.
        let mut probe = std::mem::replace(&mut self.probe, self.start.clone());
        cubic(&mut probe, self, 0.5 * (from + to), solver);
        let found = solver.probe(&mut probe);
        self.probe = probe;
        let error = found.distance;
        // (NaN is off too.)
        // Where the two lowest modes cross, the lowest eigenvalue has a kink that no
        // polynomial follows: the samples then have theirs solved one by one.
        let same_mode = |a: &[Real], b: &[Real]| {
            let m = solver.mass_free();
            let dot: Real = a.iter().zip(b).zip(m).map(|((x, y), m)| x * m * y).sum();
            a.len() == b.len() && dot.abs() >= SAME_MODE_OVERLAP
        };
        self.crossing = !(same_mode(&self.from.mode, solver.last_lowest_mode())
            && same_mode(solver.last_lowest_mode(), &self.to.mode));
        let fit = match found.lowest {
            Some(lambda) if error <= INTERPOLATION_TOLERANCE => {
                self.mid = (0.5 * (from + to), lambda);
                Fit::Within { error }
            }
            Some(_) if error <= INTERPOLATION_REJECT => Fit::Beyond { error },
            _ => Fit::Off,
        };
        if !matches!(fit, Fit::Within { .. }) {
            return fit;
        }
        while self.states.len() < interior.len() {
            self.states.push(self.start.clone());
        }
        let mut states = std::mem::take(&mut self.states);
        for (state, &phi) in states.iter_mut().zip(interior) {
            cubic(state, self, phi, solver);
        }
        self.states = states;
        if self.crossing {
            self.lambdas.clear();
            for state in self.states.iter_mut().take(interior.len()) {
                let mut at = state.clone();
                let lambda = solver.probe(&mut at).lowest;
                self.lambdas.push(lambda.unwrap_or(Real::NAN));
            }
            if self.lambdas.iter().any(|l| l.is_nan()) {
                return Fit::Off;
            }
        }
        fit
    }

    /// The lowest eigenvalue at `phi` inside the step: the quadratic through its values at
    /// the ends and at the midpoint.
    fn lowest_at(&self, j: usize, phi: Real) -> Real {
        if self.crossing {
            return self.lambdas[j];
        }
        let (x0, y0) = (self.from.phi, self.from.lambda);
        let (x1, y1) = self.mid;
        let (x2, y2) = (self.to.phi, self.to.lambda);
        let d01 = (y1 - y0) / (x1 - x0);
        let d12 = (y2 - y1) / (x2 - x1);
        y0 + d01 * (phi - x0) + (d12 - d01) / (x2 - x0) * (phi - x0) * (phi - x1)
    }

    /// The observables of `precise_fields` at `phi` inside the step, from their cubics.
    fn observables_at(&self, phi: Real) -> Observables {
        let h = self.to.phi - self.from.phi;
        let [h00, h10, h01, h11] = hermite((phi - self.from.phi) / h);
        let mut f = [0.0; PRECISE];
        for (i, x) in f.iter_mut().enumerate() {
            *x = h00 * self.from.fields[i]
                + h10 * h * self.from.rates[i]
                + h01 * self.to.fields[i]
                + h11 * h * self.to.rates[i];
        }
        let mut o = self.to.obs.clone();
        set_precise_fields(&mut o, &f);
        o
    }
}

/// The free DOFs of `end` and its tangent `rate` (`dq/dt`, free DOFs) with the twists measured
/// in the reference frames of `start` carried straight to `end`'s tangents, into `q` and
/// `q_rate`: the frames in which a state cloned from `start` measures its twists when it is
/// evaluated. `end`'s own frames were carried along the corrector's path; the two differ by
/// an angle `delta` about each tangent (the holonomy of the paths), and so do the twists
/// (`theta_start = theta_end + delta`). Their rates differ by `d delta / dt` along the branch,
/// here by a central difference of the tangents moved along `rate`.
fn twists_in_frames_of(
    model: &crate::rod::RodModel,
    start: &RodState,
    end: &RodState,
    rate: &[Real],
    q: &mut Vec<Real>,
    q_rate: &mut Vec<Real>,
) {
    use crate::rod::frames::{signed_angle, transport};
    let free = model.free_range();
    q.clear();
    q.extend_from_slice(&end.q[free.clone()]);
    q_rate.clear();
    q_rate.extend_from_slice(rate);
    let carried = |from_t: &nalgebra::Vector3<Real>, from_d1: &nalgebra::Vector3<Real>, t: &nalgebra::Vector3<Real>| {
        let a = transport(from_t, t, from_d1);
        (a - t * t.dot(&a)).normalize()
    };
    // Node `i` of `end` moved by `eps` along the rate (clamped nodes do not move).
    let node_at = |i: usize, eps: Real| {
        let k = crate::rod::position_index(i, 0);
        nalgebra::Vector3::from_fn(|c, _| {
            let d = if free.contains(&(k + c)) {
                rate[k + c - free.start]
            } else {
                0.0
            };
            end.q[k + c] + eps * d
        })
    };
    let delta = |j: usize, t: &nalgebra::Vector3<Real>| {
        let a = carried(&start.ref_tangent[j], &start.ref_d1[j], t);
        let b = carried(&end.ref_tangent[j], &end.ref_d1[j], t);
        signed_angle(&a, &b, t)
    };
    for j in 0..model.edges() {
        let k = crate::rod::twist_index(j);
        if !free.contains(&k) {
            continue;
        }
        let t = end.ref_tangent[j];
        q[k - free.start] += delta(j, &t);
        let moved = |eps: Real| (node_at(j + 1, eps) - node_at(j, eps)).normalize();
        let (tp, tm) = (moved(RATE_EPS), moved(-RATE_EPS));
        q_rate[k - free.start] += (delta(j, &tp) - delta(j, &tm)) / (2.0 * RATE_EPS);
    }
}

/// The cubic Hermite basis at `s` in [0, 1]: the weights of the start's value and slope, the
/// end's value and slope.
fn hermite(s: Real) -> [Real; 4] {
    let (s2, s3) = (s * s, s * s * s);
    [
        2.0 * s3 - 3.0 * s2 + 1.0,
        s3 - 2.0 * s2 + s,
        3.0 * s2 - 2.0 * s3,
        s3 - s2,
    ]
}

/// What a jump did, from the shapes before and after it: a flip turns the middle over
/// (`Omega2(0)` changes sign: inside out, or back from a previous flip) into a state that is
/// not an M-shape; a jump into an
/// M-shape is `m-shape`; a fold ends not inverted in the middle, with the twist gathered at
/// the clamps.
pub fn classify(jump: &Jump, before: &Shape, after: &Shape) -> SnapKind {
    classify_shapes(before, after, &jump.after)
}

/// [`classify`] from the shapes and the observables after the jump (also used for dynamic
/// snaps).
pub fn classify_shapes(before: &Shape, after: &Shape, after_obs: &Observables) -> SnapKind {
    if after.m_shape && !before.m_shape {
        SnapKind::MShape
    } else if before.omega2_r[1] * after.omega2_r[1] < 0.0 {
        SnapKind::Flip
    } else if after.m_shape {
        SnapKind::MShape
    } else if before.omega2_r[1] * after.omega2_r[1] > 0.0 && after_obs.end_twist_fraction > FOLD_END_TWIST_FRACTION {
        SnapKind::Fold
    } else {
        SnapKind::Other
    }
}

/// The path parameter where the stage torque along the path (`tau · dir`, the work per
/// unit of path) returns to zero, searched from the sample before the one where the ribbon
/// was first found inside out, by regula falsi on the branch.
fn torque_zero(
    cont: &mut Continuation<'_>,
    samples: &[Sample],
    states: &[RodState],
    k: usize,
    dir: [Real; 2],
) -> Option<Real> {
    // Find the bracket: the last sample with tau > 0 at or before k, the first after with tau <= 0.
    let along = |t: [Real; 2]| t[0] * dir[0] + t[1] * dir[1];
    let tau = |s: &Sample| along(s.obs.stage_torque);
    let a = (0..=k).rev().find(|&i| tau(&samples[i]) > 0.0)?;
    let b = (a + 1..samples.len()).find(|&i| tau(&samples[i]) <= 0.0)?;
    let (mut pa, mut ta) = (samples[a].phi, tau(&samples[a]));
    let (mut pb, mut tb) = (samples[b].phi, tau(&samples[b]));
    let start = states[a].clone();
    let pa0 = pa;
    let mut best = pa - ta * (pb - pa) / (tb - ta);
    for _ in 0..40 {
        if (pb - pa).abs() < 1e-7 {
            break;
        }
        let p = pa - ta * (pb - pa) / (tb - ta);
        let mut s = start.clone();
        cont.advance(&mut s, dir, p - pa0).ok()?;
        let t = along(cont.solver.observe(&mut s).stage_torque);
        best = p;
        if t > 0.0 {
            (pa, ta) = (p, t);
        } else {
            (pb, tb) = (p, t);
        }
    }
    Some(best)
}
