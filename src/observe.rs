//! Observables of an evaluated state: centerline, material frames, `y0`, stage torques,
//! clamp wrenches, the midpoint frame, where the twist sits.
//!
//! Stage torque: `tau_i = dE/dphi_i = -dE/dtheta_i` for the clamped twist `theta_i = -phi_i`
//! (at equilibrium the total and partial derivatives agree).
//!
//! Clamp wrench: the force and moment that a stage exerts on the ribbon, in the lab frame,
//! about the clamp centre `(∓R, 0, 0)`. With `g = dE/dq` at equilibrium, the stage holds its
//! two nodes with forces `g_x` and its twist with a moment `g_theta` about the clamped
//! tangent `t`: `F = sum g_x`, `M = sum (x - c) × g_x + g_theta t`. The stage torque is the
//! moment about the stage's own positive axis (`-z` left, `+z` right).

use crate::Real;
use crate::rod::energy::{Evaluation, TermEnergies};
use crate::rod::{RodModel, RodState};
use nalgebra::Vector3;

/// Force (N) and moment (N m) in the lab frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Wrench {
    /// Force.
    pub force: [Real; 3],
    /// Moment about the clamp centre.
    pub torque: [Real; 3],
}

/// Observables of one evaluated state.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Observables {
    /// Stage angles `(phi_left, phi_right)` (rad).
    pub stage: [Real; 2],
    /// `y0 = y(s = 0)` (m).
    pub y0: Real,
    /// Stage torques `tau_i = dE/dphi_i` (N m).
    pub stage_torque: [Real; 2],
    /// Wrench of each stage on the ribbon.
    pub wrench: [Wrench; 2],
    /// Energy by term (J).
    pub energy: TermEnergies,
    /// `d2(s = 0) · y`: +1 in the base state, -1 for the arch turned inside out.
    pub flip_indicator: Real,
    /// Fraction of the total `|twist|` in the outer fifths of the arch, both ends together.
    pub end_twist_fraction: Real,
    /// The same for each end alone: the left (`s < -0.3 L`) and the right (`s > 0.3 L`).
    pub end_twist_fractions: [Real; 2],
}

/// The width direction `d2` at the midpoint `s = 0` of an arch of `n` segments, from the
/// edges' `d2`: edge `j` is centred at `s = -L/2 + j L/n`, so for even `n` edge `n/2` is
/// there, and for odd `n` the midpoint lies between edges `(n-1)/2` and `(n+1)/2`.
pub fn mid_width_direction(n: usize, d2: &[Vector3<Real>]) -> Vector3<Real> {
    if n % 2 == 0 {
        d2[n / 2]
    } else {
        (d2[n / 2] + d2[n / 2 + 1]).normalize()
    }
}

/// `y(s = 0)` of the DOF vector `q` of a rod of `n` segments: the midpoint's `y`, or the
/// mean of the two nodes about it. Linear in `q`, so applied to the velocities it gives the
/// midpoint's `y` velocity.
pub fn midpoint_y(n: usize, q: &[Real]) -> Real {
    use crate::rod::frames::node;
    if n % 2 == 0 {
        let e = n / 2;
        0.5 * (node(q, e)[1] + node(q, e + 1)[1])
    } else {
        node(q, n.div_ceil(2))[1]
    }
}

/// Computes the observables of `state`, given an evaluation at `state.q` of level
/// [`crate::rod::energy::Level::Gradient`] or more.
pub fn observe(model: &RodModel, state: &RodState, eval: &Evaluation) -> Observables {
    let n = model.segments;
    let [il, ir] = model.clamp_theta_indices();
    let g = &eval.grad;
    let kin = &eval.kin;
    let r = model.ribbon.arch_radius;
    let wrench = |nodes: [usize; 2], theta: usize, edge: usize, c: Vector3<Real>| {
        let mut f = Vector3::zeros();
        let mut m = kin.tangent[edge] * g[theta];
        for k in nodes {
            let gk = Vector3::from_fn(|c, _| g[crate::rod::position_index(k, c)]);
            f += gk;
            m += (state.node(k) - c).cross(&gk);
        }
        Wrench {
            force: f.into(),
            torque: m.into(),
        }
    };
    let y0 = midpoint_y(n, &state.q);
    let mid_d2 = mid_width_direction(n, &kin.d2);
    // Vertex i (1..=N) sits at s = -L_d/2 + (i - 1/2) l; the outer fifths are |s| > 0.3 L_d.
    let (mut ends, mut all) = ([0.0; 2], 0.0);
    for v in 0..n {
        let m = (eval.kin.ref_twist[v] + state.q[crate::rod::twist_index(v + 1)] - state.q[crate::rod::twist_index(v)])
            .abs();
        let s = (v as Real + 0.5) / n as Real - 0.5;
        all += m;
        if s < -0.3 {
            ends[0] += m;
        } else if s > 0.3 {
            ends[1] += m;
        }
    }
    // An arch untwisted to the solver's tolerance (the base state, the inside-out arch at
    // 180 deg) has no twist to share out: its fractions are 0, not a ratio of round-off.
    let share = |x: Real| if all > UNTWISTED { x / all } else { 0.0 };
    Observables {
        stage: state.stage,
        y0,
        stage_torque: [-g[il], -g[ir]],
        wrench: [
            wrench([0, 1], il, 0, Vector3::new(-r, 0.0, 0.0)),
            wrench([n, n + 1], ir, n, Vector3::new(r, 0.0, 0.0)),
        ],
        energy: eval.energy,
        flip_indicator: mid_d2[1],
        end_twist_fraction: share(ends[0] + ends[1]),
        end_twist_fractions: [share(ends[0]), share(ends[1])],
    }
}

/// Total `|twist|` (rad) below which an arch counts as untwisted for the end-twist
/// fractions: the DOFs are converged to 1e-9 rad, so the twists of an untwisted arch sum to
/// at most about N 1e-9 (1e-7 at N = 100), while a stage turned by 0.01 deg twists it by 3e-4 rad.
pub const UNTWISTED: Real = 1e-6;

/// Centerline node positions between the clamp centres, from `s = -L/2` to `s = L/2`:
/// the left clamp centre, nodes `1..=N`, the right clamp centre.
pub fn centerline(model: &RodModel, state: &RodState) -> Vec<Vector3<Real>> {
    let n = model.segments;
    let mut pts = Vec::with_capacity(n + 2);
    pts.push(0.5 * (state.node(0) + state.node(1)));
    for k in 1..=n {
        pts.push(state.node(k));
    }
    pts.push(0.5 * (state.node(n) + state.node(n + 1)));
    pts
}

/// A pose of the centerline: a position (m) and the material frame `(d1, d2, d3)` as a unit
/// quaternion `[x, y, z, w]` (lab frame).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Pose {
    /// Position (m).
    pub position: [Real; 3],
    /// Orientation `[x, y, z, w]`.
    pub orientation: [Real; 4],
}

/// The poses of the centerline: the clamp centres and nodes of [`centerline`], oriented by
/// the material frames of `kin` (evaluated at `state`), averaged over the two edges at a
/// node; a clamp centre takes its clamped edge's frame.
pub fn poses(model: &RodModel, state: &RodState, kin: &crate::rod::frames::Kinematics) -> Vec<Pose> {
    let pts = centerline(model, state);
    let n = model.segments;
    let frame = |d1: Vector3<Real>, d3: Vector3<Real>| {
        let d3 = d3.normalize();
        let d1 = (d1 - d3 * d3.dot(&d1)).normalize();
        let d2 = d3.cross(&d1);
        let rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[d1, d2, d3]));
        let q = nalgebra::UnitQuaternion::from_rotation_matrix(&rotation);
        [q.i, q.j, q.k, q.w]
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
                    kin.tangent.get(e).copied().unwrap_or_else(Vector3::z),
                )
            } else {
                frame(kin.d1[k - 1] + kin.d1[k], kin.tangent[k - 1] + kin.tangent[k])
            };
            let p = pts[k];
            Pose {
                position: [p.x, p.y, p.z],
                orientation,
            }
        })
        .collect()
}

/// Closest distance between centerline nodes more than `gap` nodes apart, relative to `w`.
pub fn min_distance_over_width(model: &RodModel, state: &RodState, gap: usize) -> Real {
    let n = model.segments;
    let mut best = Real::INFINITY;
    for i in 1..=n {
        for j in (i + gap + 1)..=n {
            best = best.min((state.node(i) - state.node(j)).norm());
        }
    }
    best / model.ribbon.width
}

/// The shape of the ribbon beyond the observables: how close it comes to itself, whether it
/// touches itself, and whether it is in the M-shape.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Shape {
    /// Closest distance between edge midpoints more than [`SELF_DISTANCE_GAP_WIDTHS`] `w`
    /// apart along the centerline, over `w`.
    pub min_distance_over_w: Real,
    /// Closest distance between the cross-sections (segments of length `w` along `d2`) of
    /// those edges, over `h`: the ribbon touches itself where it is below 1.
    pub surface_gap_over_h: Real,
    /// `(max z - z(s = 0)) / R`: how far the middle sags below the highest point (0 for an
    /// arch with its apex in the middle).
    pub middle_dip_over_r: Real,
    /// The easy-axis curvature `Omega2` (curvature binormal · d2, 1/m) at `s = -L/4, 0, L/4`,
    /// times `R`: +1 in the base arch, -1 where the ribbon is inside out. Its sign tells
    /// local inversion whatever the gravity does to the centerline.
    pub omega2_r: [Real; 3],
    /// The M-shape: the middle not inverted while the sides at `s = ±L/4` are (`Omega2(0)`
    /// of the opposite sign to both sides'; from the base state, `Omega2(0) > 0` and the
    /// sides' < 0), and the middle dipped by more than [`M_SHAPE_DIP`] R below the highest
    /// point.
    pub m_shape: bool,
}

/// Parts of the centerline closer than this many widths along it count as neighbours.
pub const SELF_DISTANCE_GAP_WIDTHS: Real = 3.0;

/// Sag of the middle (relative to `R`) that an M-shape needs.
pub const M_SHAPE_DIP: Real = 0.02;

/// Closest distance between the segments `p + a u` and `q + b v`, `|a|, |b| <= half`
/// (`u`, `v` unit).
fn segment_distance(p: Vector3<Real>, u: Vector3<Real>, q: Vector3<Real>, v: Vector3<Real>, half: Real) -> Real {
    let d = p - q;
    let (uv, du, dv) = (u.dot(&v), d.dot(&u), d.dot(&v));
    let den = 1.0 - uv * uv;
    // Unconstrained minimizer, then clamp one parameter and re-solve the other (twice
    // suffices for two segments).
    let mut a = if den > 1e-12 { (uv * dv - du) / den } else { 0.0 };
    a = a.clamp(-half, half);
    let mut b = (dv + a * uv).clamp(-half, half);
    a = (b * uv - du).clamp(-half, half);
    b = (dv + a * uv).clamp(-half, half);
    (d + a * u - b * v).norm()
}

/// The easy-axis curvature `Omega2` (1/m) at vertex `v` (1..=N, joining edges `v - 1` and
/// `v`): the curvature binormal along the vertex's mean width direction, over the rest
/// length. `1/R` in the base arch, negative where the ribbon is inside out.
pub fn vertex_omega2(model: &RodModel, kin: &crate::rod::frames::Kinematics, v: usize) -> Real {
    let d2 = kin.d2[v - 1] + kin.d2[v];
    kin.kb[v - 1].dot(&d2) / (d2.norm() * model.rest_length)
}

/// The ribbon as a strip of width `w` along `d2`: what a picture of a state needs (the
/// centerline, the width direction, and which face is on the outside of the bend).
///
/// Vertex `v` (1..=N) owns the piece of the strip between the cross-sections at the middles
/// of its two edges (`sections[v - 1]` and `sections[v]`; the first and the last are the
/// clamp centres), so the N pieces tile the arch from clamp to clamp, and a change of the sign
/// of `Omega2` between two vertices falls on the cross-section between their pieces.
#[derive(Debug, Clone, PartialEq)]
pub struct Strip {
    /// The ribbon's width `w` (m).
    pub width: Real,
    /// The arch radius `R` (m).
    pub arch_radius: Real,
    /// The N + 1 cross-sections at the edges' middles: centre and unit width direction `d2`.
    pub sections: Vec<(Vector3<Real>, Vector3<Real>)>,
    /// The N vertices: position, unit mean width direction, `Omega2` (1/m).
    pub vertices: Vec<(Vector3<Real>, Vector3<Real>, Real)>,
}

/// Computes the [`Strip`] of `state`, given an evaluation at `state.q` (its kinematics).
pub fn strip(model: &RodModel, state: &RodState, eval: &Evaluation) -> Strip {
    let kin = &eval.kin;
    let n = model.segments;
    let sections = (0..=n)
        .map(|j| (0.5 * (state.node(j) + state.node(j + 1)), kin.d2[j].normalize()))
        .collect();
    let vertices = (1..=n)
        .map(|v| {
            let d2 = (kin.d2[v - 1] + kin.d2[v]).normalize();
            (state.node(v), d2, vertex_omega2(model, kin, v))
        })
        .collect();
    Strip {
        width: model.ribbon.width,
        arch_radius: model.ribbon.arch_radius,
        sections,
        vertices,
    }
}

/// Computes the [`Shape`] of `state`, given an evaluation at `state.q` (its kinematics).
pub fn shape(model: &RodModel, state: &RodState, eval: &Evaluation) -> Shape {
    let kin = &eval.kin;
    let r = model.ribbon;
    let edges = model.edges();
    let mid: Vec<Vector3<Real>> = (0..edges).map(|j| 0.5 * (state.node(j) + state.node(j + 1))).collect();
    let gap = (SELF_DISTANCE_GAP_WIDTHS * r.width / model.rest_length).ceil() as usize;
    let (mut centre, mut surface) = (Real::INFINITY, Real::INFINITY);
    for i in 0..edges {
        for j in (i + gap + 1)..edges {
            let d = (mid[i] - mid[j]).norm();
            centre = centre.min(d);
            // Two cross-sections of half-width w/2 whose centres are d apart are at least
            // d - w apart: such a pair cannot lower the minimum (the margin covers the
            // rounding of the unit width directions), so the pairs' distances are skipped.
            if d - r.width > surface * (1.0 + 1e-9) {
                continue;
            }
            surface = surface.min(segment_distance(mid[i], kin.d2[i], mid[j], kin.d2[j], 0.5 * r.width));
        }
    }
    // (min s) / h is min (s / h) to the bit: the division rounds monotonically.
    let surface = surface / r.thickness;
    let pts = centerline(model, state);
    let n = model.segments;
    let z_mid = if n % 2 == 0 {
        0.5 * (pts[n / 2][2] + pts[n / 2 + 1][2])
    } else {
        pts[n.div_ceil(2)][2]
    };
    let z_max = pts.iter().map(|p| p[2]).fold(Real::NEG_INFINITY, Real::max);
    let dip = (z_max - z_mid) / r.arch_radius;
    // Vertex v (1..=N) joins edges v - 1 and v, at s = ((v - 1/2)/N - 1/2) L_d, so the
    // fraction `frac` of the arch lies at the vertex position x = frac N + 1/2: the mean of
    // three vertices about each vertex, interpolated linearly to x. That keeps the mirror
    // x -> -x (vertex v to N + 1 - v, x to N + 1 - x): the middle of an even N lies between
    // two vertices, and the rounding to one of them that this replaced read the two mirror
    // images of a ribbon whose middle is nearly straight differently (twelve of the 144 rays
    // of the default ribbon's map had their snap's kind changed by the mirror, 2026-12-22).
    let omega2 = |v: usize| vertex_omega2(model, kin, v);
    let smoothed = |v: usize| (omega2(v - 1) + omega2(v) + omega2(v + 1)) / 3.0;
    let at = |frac: Real| {
        let x = (frac * n as Real + 0.5).clamp(2.0, (n - 1) as Real);
        let (lo, f) = (x.floor() as usize, x.fract());
        let value = if f == 0.0 {
            smoothed(lo)
        } else {
            (1.0 - f) * smoothed(lo) + f * smoothed(lo + 1)
        };
        value * r.arch_radius
    };
    let omega2_r = [at(0.25), at(0.5), at(0.75)];
    Shape {
        min_distance_over_w: centre / r.width,
        surface_gap_over_h: surface,
        middle_dip_over_r: dip,
        omega2_r,
        m_shape: dip > M_SHAPE_DIP && omega2_r[1] * omega2_r[0] < 0.0 && omega2_r[1] * omega2_r[2] < 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SimConfig;
    use crate::rod::energy::Level;
    use crate::solver::Solver;

    /// The surface gap of [`shape`], which skips the pairs whose centres are too far apart
    /// to lower it, is the minimum over every pair to the bit: on the arch at rest, twisted
    /// to 100 deg, with its middle laid over its side at 0.3 h (self-contact), and with its
    /// middle laid beside its side in the plane of the strip, edge to edge, nearest at the
    /// last of those pairs (where the bound `d - w` is tight: a looser skip, `d - w/10`,
    /// misses it).
    #[test]
    fn the_surface_gap_skips_no_pair_that_could_lower_it() {
        let cfg = SimConfig::default_config();
        let mut solver = Solver::new(RodModel::new(&cfg).unwrap(), cfg.solver);
        let mut rest = solver.model.base_state();
        solver.newton(&mut rest).unwrap();
        let mut twisted = rest.clone();
        twisted.set_stage(&solver.model, [100f64.to_radians(); 2]);
        solver.newton(&mut twisted).unwrap();
        let mut touching = rest.clone();
        solver.evaluate(&mut touching, Level::Gradient);
        let normal = solver.eval.kin.d1[8];
        for k in 22..=28 {
            for c in 0..3 {
                touching.q[4 * k + c] = rest.q[4 * (k - 17) + c] + 0.3 * cfg.ribbon.thickness * normal[c];
            }
        }
        let width = solver.eval.kin.d2[8];
        let mut beside = rest.clone();
        for k in 22..=28 {
            let offset = (1.25 - 0.02 * (k - 22) as Real) * cfg.ribbon.width;
            for c in 0..3 {
                beside.q[4 * k + c] = rest.q[4 * (k - 17) + c] + offset * width[c];
            }
        }
        let states = [
            ("rest", rest),
            ("twisted", twisted),
            ("touching", touching),
            ("beside", beside),
        ];
        for (name, mut state) in states {
            solver.evaluate(&mut state, Level::Gradient);
            let (model, kin, r) = (&solver.model, &solver.eval.kin, solver.model.ribbon);
            let edges = model.edges();
            let mid: Vec<Vector3<Real>> = (0..edges).map(|j| 0.5 * (state.node(j) + state.node(j + 1))).collect();
            let gap = (SELF_DISTANCE_GAP_WIDTHS * r.width / model.rest_length).ceil() as usize;
            let mut every = Real::INFINITY;
            for i in 0..edges {
                for j in (i + gap + 1)..edges {
                    let s = segment_distance(mid[i], kin.d2[i], mid[j], kin.d2[j], 0.5 * r.width);
                    every = every.min(s / r.thickness);
                }
            }
            let got = shape(model, &state, &solver.eval).surface_gap_over_h;
            assert_eq!(got, every, "{name}");
        }
    }
}
