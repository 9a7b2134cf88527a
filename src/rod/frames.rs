//! Frames along the rod: parallel transport, signed angles, and the kinematics of a
//! configuration (edges, tangents, reference and material frames, curvature binormals,
//! reference twist).
//!
//! Reference frames are carried by *time*-parallel transport (Bergou et al. 2010): each
//! edge's reference director `a1` is the parallel transport of its stored value from the
//! stored tangent to the current one. The reference twist of a vertex is the angle, about
//! the second edge's tangent, from the space-parallel transport of the first edge's `a1` to
//! the second edge's `a1`, tracked incrementally so that it may exceed a full turn.

use super::{RodModel, RodState};
use crate::Real;
use nalgebra::Vector3;

/// Parallel transport of `v` from unit tangent `t0` to unit tangent `t1`: the rotation about
/// `t0 × t1` that takes `t0` to `t1` (Rodrigues' formula without normalising the axis).
#[inline]
pub fn transport(t0: &Vector3<Real>, t1: &Vector3<Real>, v: &Vector3<Real>) -> Vector3<Real> {
    let b = t0.cross(t1);
    let c = t0.dot(t1);
    if 1.0 + c < 1e-14 {
        // Antiparallel tangents: no unique transport. A half turn about any axis normal to
        // t0 is one; the solvers never step that far between two reference updates.
        let axis = if v.cross(t0).norm_squared() > 0.0 {
            v.cross(t0).normalize()
        } else {
            *v
        };
        return rotate(v, &axis, std::f64::consts::PI);
    }
    v * c + b.cross(v) + b * (b.dot(v) / (1.0 + c))
}

/// Rotation of `v` by `angle` about the unit `axis` (right-handed).
#[inline]
pub fn rotate(v: &Vector3<Real>, axis: &Vector3<Real>, angle: Real) -> Vector3<Real> {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * (axis.dot(v) * (1.0 - c))
}

/// Signed angle from `u` to `v` about the unit `axis` (both normal to it), in (-pi, pi].
#[inline]
pub fn signed_angle(u: &Vector3<Real>, v: &Vector3<Real>, axis: &Vector3<Real>) -> Real {
    u.cross(v).dot(axis).atan2(u.dot(v))
}

/// `a` wrapped into (-pi, pi].
#[inline]
fn wrap_angle(a: Real) -> Real {
    use std::f64::consts::{PI, TAU};
    let w = a - TAU * (a / TAU).round();
    if w <= -PI { w + TAU } else { w }
}

/// The kinematic quantities of one configuration, kept as reusable buffers.
#[derive(Debug, Clone, Default)]
pub struct Kinematics {
    /// Edge vectors `e_j = x_{j+1} - x_j`.
    pub edge: Vec<Vector3<Real>>,
    /// Edge lengths.
    pub len: Vec<Real>,
    /// Unit tangents.
    pub tangent: Vec<Vector3<Real>>,
    /// Reference directors `a1`, transported to the current tangents.
    pub ref_d1: Vec<Vector3<Real>>,
    /// Material directors `d1` (face normal).
    pub d1: Vec<Vector3<Real>>,
    /// Material directors `d2` (width direction).
    pub d2: Vec<Vector3<Real>>,
    /// Curvature binormal `kb_i = 2 e_{i-1} × e_i / (|e_{i-1}| |e_i| + e_{i-1}·e_i)` at
    /// vertex `i`, stored at `i - 1`.
    pub kb: Vec<Vector3<Real>>,
    /// Reference twist at vertex `i`, stored at `i - 1`.
    pub ref_twist: Vec<Real>,
}

impl Kinematics {
    /// Computes every quantity for the degrees of freedom `q`, with reference frames
    /// transported from those stored in `state`.
    pub fn compute(&mut self, model: &RodModel, state: &RodState, q: &[Real]) {
        let ne = model.edges();
        let nv = model.segments;
        self.edge.resize(ne, Vector3::zeros());
        self.len.resize(ne, 0.0);
        self.tangent.resize(ne, Vector3::zeros());
        self.ref_d1.resize(ne, Vector3::zeros());
        self.d1.resize(ne, Vector3::zeros());
        self.d2.resize(ne, Vector3::zeros());
        self.kb.resize(nv, Vector3::zeros());
        self.ref_twist.resize(nv, 0.0);
        for j in 0..ne {
            let x0 = node(q, j);
            let x1 = node(q, j + 1);
            let e = x1 - x0;
            let n = e.norm();
            let t = e / n;
            let a1 = transport(&state.ref_tangent[j], &t, &state.ref_d1[j]);
            // Re-orthonormalise against round-off accumulated over many updates.
            let a1 = (a1 - t * t.dot(&a1)).normalize();
            let a2 = t.cross(&a1);
            let (s, c) = q[super::twist_index(j)].sin_cos();
            self.edge[j] = e;
            self.len[j] = n;
            self.tangent[j] = t;
            self.ref_d1[j] = a1;
            self.d1[j] = a1 * c + a2 * s;
            self.d2[j] = a2 * c - a1 * s;
        }
        for v in 0..nv {
            let (te, tf) = (&self.tangent[v], &self.tangent[v + 1]);
            self.kb[v] = te.cross(tf) * (2.0 / (1.0 + te.dot(tf)));
            // The stored twist plus the change of angle, about tf, from the transported a1 of
            // edge v to the a1 of edge v + 1, taken in (-pi, pi]: the angle from the
            // transported a1 turned by the stored twist, without turning it.
            let ut = transport(te, tf, &self.ref_d1[v]);
            let rt = state.ref_twist[v];
            self.ref_twist[v] = rt + wrap_angle(signed_angle(&ut, &self.ref_d1[v + 1], tf) - rt);
        }
    }
}

/// Position of node `i` in the interleaved degrees of freedom.
#[inline]
pub fn node(q: &[Real], i: usize) -> Vector3<Real> {
    let k = super::position_index(i, 0);
    Vector3::new(q[k], q[k + 1], q[k + 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_lands_in_the_half_open_turn() {
        use std::f64::consts::{PI, TAU};
        for (a, w) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (3.0 * PI, PI),
            (TAU + 0.5, 0.5),
            (-TAU - 0.5, -0.5),
        ] {
            let got = wrap_angle(a);
            assert!((got - w).abs() < 1e-12 && got > -PI && got <= PI, "{a}: {got}");
        }
    }

    /// The reference twist's update without the rotation is the one with it: over stored
    /// twists of up to three turns and directors all round the tangent, within 1e-13 rad
    /// (round-off of angles of that size; the update's own tolerance is far above).
    #[test]
    fn the_reference_twist_without_the_rotation_is_the_rotated_ones() {
        let tf = Vector3::new(0.3, -0.4, 0.866).normalize();
        let u = (Vector3::new(1.0, 0.2, 0.0) - tf * tf.dot(&Vector3::new(1.0, 0.2, 0.0))).normalize();
        for i in 0..200 {
            let rt = -20.0 + 0.2 * i as Real;
            let v = rotate(&u, &tf, 0.37 * i as Real);
            let rotated = rt + signed_angle(&rotate(&u, &tf, rt), &v, &tf);
            let direct = rt + wrap_angle(signed_angle(&u, &v, &tf) - rt);
            assert!((rotated - direct).abs() < 1e-13, "rt {rt}: {rotated} against {direct}");
        }
    }
}
