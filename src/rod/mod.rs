//! The discrete elastic rod of the clamped arch.
//!
//! ## Discretization
//! The arch between the two clamp centres, of length `L = pi R`, is `N` segments
//! (`model.segments`). There are `N + 1` edges: edge `j` has its midpoint at arc length
//! `s_j = -L/2 + j L_d / N`, so the two end edges are centred on the clamp points and held
//! by the stages, and `N + 2` nodes. Each edge carries a twist angle `theta_j`. The degrees
//! of freedom are interleaved, `q = (x_0, theta_0, x_1, theta_1, ..., x_N, theta_N, x_{N+1})`,
//! `4 N + 7` numbers, which makes the Hessian banded with half-bandwidth 10.
//!
//! The base state is the polygon circumscribing the semicircle of radius `R`: edge midpoints
//! on the circle, every edge of the rest length `l = 2 R tan(pi / (2 N))`, so that the
//! discrete curvature `|kb| / l` is exactly `1 / R` and the base state is an equilibrium
//! with zero stretch. (The discrete length `L_d = N l` exceeds `pi R` by `O(N⁻²)`.)
//!
//! ## Clamps
//! The left stage holds nodes 0, 1 and `theta_0`; the right stage nodes `N`, `N + 1` and
//! `theta_N`. The clamped edges' reference frames are the base material frames (`d1 = +x`,
//! `d2 = +y`, `d3 = +z` at the left; `d1 = -x`, `d2 = +y`, `d3 = -z` at the right), and the
//! stage angles set `theta_0 = -phi_left`, `theta_N = -phi_right` (docs/conventions.md: each clamp's
//! frame is rotated by `-phi` about its `d3`). The free degrees of freedom are the contiguous
//! range [`RodModel::free_range`].

pub mod energy;
pub mod frames;
pub mod stencil;

use crate::Real;
use crate::config::{RibbonStretchForm, SimConfig};
use crate::ribbon::{RangeError, Ribbon};
use nalgebra::Vector3;
use std::f64::consts::PI;

/// Half-bandwidth of the rod's Hessian in the interleaved ordering.
pub const BANDWIDTH: usize = 10;

/// Degrees of freedom per block of the interleaved layout: a node's `x, y, z`, then the twist
/// of the edge that starts at it (the last block, node `N + 1`, has no twist).
pub const DOF_BLOCK: usize = 4;

/// Index of coordinate `c` (0 `x`, 1 `y`, 2 `z`) of node `i`.
pub const fn position_index(i: usize, c: usize) -> usize {
    DOF_BLOCK * i + c
}

/// Index of the twist angle of edge `j`.
pub const fn twist_index(j: usize) -> usize {
    DOF_BLOCK * j + 3
}

/// Whether degree of freedom `k` is a twist angle (the last of its block).
pub const fn is_twist(k: usize) -> bool {
    k % DOF_BLOCK == 3
}

/// The rod model: discretization, stiffnesses, masses and the active energy terms.
#[derive(Debug, Clone, PartialEq)]
pub struct RodModel {
    /// Ribbon geometry and material.
    pub ribbon: Ribbon,
    /// Number `N` of segments between the clamp centres.
    pub segments: usize,
    /// Rest length of every edge (m).
    pub rest_length: Real,
    /// Gravitational acceleration in the lab frame (m/s²).
    pub gravity: Vector3<Real>,
    /// The ribbon in-plane stretching term in use.
    pub ribbon_stretch: RibbonStretchForm,
    /// Stiff bending stiffness `A1` (N m²).
    pub a1: Real,
    /// Easy bending stiffness `A2` (N m²): the rod's or the plate's (`model.bending_stiffness`).
    pub a2: Real,
    /// The bending stiffness in use.
    pub bending_stiffness: crate::config::BendingStiffness,
    /// Twist stiffness `C` (N m²).
    pub c: Real,
    /// Axial stiffness `E w h` (N).
    pub ea: Real,
    /// Lumped node masses (kg); the nodes inside the stages (0 and `N + 1`) carry none.
    pub node_mass: Vec<Real>,
    /// Rotational inertia of each edge about its tangent, `rho (w² + h²) w h l / 12` (kg m²).
    pub edge_inertia: Vec<Real>,
}

impl RodModel {
    /// Builds the model of a validated configuration.
    pub fn new(cfg: &SimConfig) -> Result<Self, RangeError> {
        cfg.ribbon.validate()?;
        if cfg.segments < 4 {
            return Err(RangeError {
                name: "model.segments",
                value: cfg.segments.to_string(),
                range: "an integer >= 4",
            });
        }
        if !cfg.gravity.iter().all(|g| g.is_finite()) {
            return Err(RangeError {
                name: "model.gravity",
                value: format!("{:?}", cfg.gravity.as_slice()),
                range: "three finite numbers",
            });
        }
        let r = cfg.ribbon;
        let n = cfg.segments;
        let rest_length = 2.0 * r.arch_radius * (PI / (2.0 * n as Real)).tan();
        let node_m = r.density * r.area() * rest_length;
        let mut node_mass = vec![node_m; n + 2];
        node_mass[0] = 0.0;
        node_mass[n + 1] = 0.0;
        let edge_inertia =
            vec![r.density * (r.width.powi(2) + r.thickness.powi(2)) * r.area() * rest_length / 12.0; n + 1];
        Ok(Self {
            ribbon: r,
            segments: n,
            rest_length,
            gravity: cfg.gravity,
            ribbon_stretch: cfg.ribbon_stretch,
            bending_stiffness: cfg.bending_stiffness,
            a1: r.a1(),
            a2: r.a2() * cfg.bending_stiffness.factor(&r),
            c: r.twist_stiffness(),
            ea: r.axial_stiffness(),
            node_mass,
            edge_inertia,
        })
    }

    /// Number of edges, `N + 1`.
    pub fn edges(&self) -> usize {
        self.segments + 1
    }

    /// Number of nodes, `N + 2`.
    pub fn nodes(&self) -> usize {
        self.segments + 2
    }

    /// Number of degrees of freedom, `4 N + 7`.
    pub fn dofs(&self) -> usize {
        DOF_BLOCK * self.edges() + 3
    }

    /// Index of the twist angle of edge `j`.
    pub fn theta_index(&self, j: usize) -> usize {
        twist_index(j)
    }

    /// The contiguous range of free degrees of freedom: nodes `2..=N-1`, twists `1..=N-1`.
    pub fn free_range(&self) -> std::ops::Range<usize> {
        7..self.dofs() - 7
    }

    /// Indices of the clamped twist angles `(theta_0, theta_N)`.
    pub fn clamp_theta_indices(&self) -> [usize; 2] {
        [3, self.theta_index(self.segments)]
    }

    /// Energy scale `A2 L / R²` (J): the bending energy of the base arch, times 2.
    pub fn energy_scale(&self) -> Real {
        self.a2 * self.ribbon.length() / self.ribbon.arch_radius.powi(2)
    }

    /// Lumped mass metric of the degrees of freedom: node masses for positions, edge
    /// inertias for twists (floored away from zero for the massless clamp nodes).
    pub fn mass_diagonal(&self) -> Vec<Real> {
        let mut m = vec![0.0; self.dofs()];
        let floor = self.node_mass[1];
        for i in 0..self.nodes() {
            for k in 0..3 {
                m[position_index(i, k)] = self.node_mass[i].max(floor);
            }
        }
        for j in 0..self.edges() {
            m[twist_index(j)] = self.edge_inertia[j];
        }
        m
    }

    /// Whether [`RodState::inside_out`] maps the model's equilibria to equilibria: every
    /// energy term keeps the mirror `y -> -y` but gravity, which keeps it when it lies in the
    /// bending plane.
    pub fn keeps_inside_out_symmetry(&self) -> bool {
        self.gravity.y == 0.0
    }

    /// The largest node displacement between two states of this model, relative to R. (Their
    /// twists are measured against reference frames of their own, so only the centerlines
    /// compare.)
    pub fn node_distance(&self, a: &RodState, b: &RodState) -> Real {
        let r = self.ribbon.arch_radius;
        (0..self.nodes())
            .map(|k| (a.node(k) - b.node(k)).norm() / r)
            .fold(0.0, Real::max)
    }

    /// The base state: the planar arch, untwisted, stage angles zero.
    pub fn base_state(&self) -> RodState {
        let n = self.segments;
        let r = self.ribbon.arch_radius;
        let mut q = vec![0.0; self.dofs()];
        let rv = r / (PI / (2.0 * n as Real)).cos();
        let half = 0.5 * self.rest_length;
        let point = |beta: Real, radius: Real| Vector3::new(-radius * beta.cos(), 0.0, radius * beta.sin());
        let mut set = |i: usize, p: Vector3<Real>| {
            let k = position_index(i, 0);
            q[k..k + 3].copy_from_slice(p.as_slice())
        };
        set(0, Vector3::new(-r, 0.0, -half));
        set(n + 1, Vector3::new(r, 0.0, -half));
        for k in 1..=n {
            set(k, point((k as Real - 0.5) * PI / n as Real, rv));
        }
        let mut ref_tangent = Vec::with_capacity(n + 1);
        let mut ref_d1 = Vec::with_capacity(n + 1);
        for j in 0..=n {
            let e = frames::node(&q, j + 1) - frames::node(&q, j);
            let t = e.normalize();
            ref_tangent.push(t);
            // d1 = d2 × d3 with d2 = +y.
            ref_d1.push(Vector3::y().cross(&t));
        }
        // The clamped edges are exactly vertical.
        ref_tangent[0] = Vector3::z();
        ref_d1[0] = Vector3::x();
        ref_tangent[n] = -Vector3::z();
        ref_d1[n] = -Vector3::x();
        RodState {
            q,
            ref_d1,
            ref_tangent,
            ref_twist: vec![0.0; n],
            stage: [0.0, 0.0],
        }
    }
}

/// The state of the rod: degrees of freedom, reference frames and stage angles. Plain data.
#[derive(Debug, PartialEq)]
pub struct RodState {
    /// Interleaved degrees of freedom (m and rad).
    pub q: Vec<Real>,
    /// Reference director `a1` of each edge, valid at [`RodState::ref_tangent`].
    pub ref_d1: Vec<Vector3<Real>>,
    /// The tangent of each edge at which `ref_d1` was last updated.
    pub ref_tangent: Vec<Vector3<Real>>,
    /// Reference twist of each vertex `i = 1..=N`, stored at `i - 1` (rad).
    pub ref_twist: Vec<Real>,
    /// Stage angles `(phi_left, phi_right)` (rad), docs/conventions.md.
    pub stage: [Real; 2],
}

impl Clone for RodState {
    fn clone(&self) -> Self {
        Self {
            q: self.q.clone(),
            ref_d1: self.ref_d1.clone(),
            ref_tangent: self.ref_tangent.clone(),
            ref_twist: self.ref_twist.clone(),
            stage: self.stage,
        }
    }

    /// Field by field, so that a state of the same size is copied without allocating.
    fn clone_from(&mut self, source: &Self) {
        self.q.clone_from(&source.q);
        self.ref_d1.clone_from(&source.ref_d1);
        self.ref_tangent.clone_from(&source.ref_tangent);
        self.ref_twist.clone_from(&source.ref_twist);
        self.stage = source.stage;
    }
}

impl RodState {
    /// Sets the stage angles and the clamped twists that they prescribe.
    pub fn set_stage(&mut self, model: &RodModel, phi: [Real; 2]) {
        let [l, r] = model.clamp_theta_indices();
        self.q[l] = -phi[0];
        self.q[r] = -phi[1];
        self.stage = phi;
    }

    /// Moves the reference frames to the current configuration (time-parallel transport).
    pub fn update_reference(&mut self, kin: &frames::Kinematics) {
        // The clamped edges do not move, so for them this is the identity.
        self.ref_d1.copy_from_slice(&kin.ref_d1);
        self.ref_tangent.copy_from_slice(&kin.tangent);
        self.ref_twist.copy_from_slice(&kin.ref_twist);
    }

    /// Position of node `i`.
    pub fn node(&self, i: usize) -> Vector3<Real> {
        frames::node(&self.q, i)
    }

    /// The state turned inside out: the mirror image `y -> -y` with every director turned by
    /// pi about the tangent, at the stage angles `(pi - phi_left, pi - phi_right)`. Turning
    /// the directors by pi adds pi to both stage angles and changes no energy (the section is
    /// symmetric under it); the mirror changes the stage angles' signs, reverses the twist and
    /// keeps every energy term, since none has a handedness. So the image of an equilibrium
    /// at `phi` is an equilibrium, as stable, at `pi - phi`, and the inverted branch past a
    /// flip at `phi` is the base branch's image at `pi - phi` (a tracker lands past a fold
    /// from the image of a landing met before: [`crate::solver::continuation::land_among`]).
    /// Gravity keeps the symmetry when it lies in the bending plane (`g_y = 0`), which
    /// [`RodModel::keeps_inside_out_symmetry`] says.
    ///
    /// In the DOFs: a node `(x, y, z)` goes to `(x, -y, z)`; with the mirrored reference
    /// director `a1' = P a1` (`P` the mirror) the second reference director is `a2' = -P a2`,
    /// so the mirrored material director `P d1 = cos(theta) a1' - sin(theta) a2'` has the angle
    /// `-theta`, and turned by pi, `-theta - pi`; the reference twist changes sign. At the
    /// clamps (`a1` in the bending plane, left unmoved by the mirror) that is `theta = -phi`
    /// again at the new stage angles.
    pub fn inside_out(&self) -> RodState {
        let mirror = |v: &Vector3<Real>| Vector3::new(v.x, -v.y, v.z);
        let q = self
            .q
            .iter()
            .enumerate()
            .map(|(k, &x)| {
                if is_twist(k) {
                    -x - PI
                } else if k % DOF_BLOCK == 1 {
                    -x
                } else {
                    x
                }
            })
            .collect();
        RodState {
            q,
            ref_d1: self.ref_d1.iter().map(mirror).collect(),
            ref_tangent: self.ref_tangent.iter().map(mirror).collect(),
            ref_twist: self.ref_twist.iter().map(|t| -t).collect(),
            stage: [PI - self.stage[0], PI - self.stage[1]],
        }
    }
}
