//! The energy of the rod as a sum of separate terms, each with value, gradient and Hessian.
//!
//! With `l` the rest length of an edge (and of the Voronoi region of a vertex), `n_j` the
//! length of edge `j`, and `(Omega1, Omega2, m)` the integrated strains of a vertex
//! ([`super::stencil`]):
//!
//! | term | energy |
//! |---|---|
//! | stretch | `sum_j E w h (n_j / l - 1)² l / 2` |
//! | bend | `sum_i (A1 Omega1² + A2 Omega2²) / (2 l)` |
//! | twist | `sum_i C m² / (2 l)` |
//! | ribbon stretch, quartic | `sum_i k m⁴ / l³`, `k = E h w⁵ / 1440` (times `1 - nu` for `quartic-1mnu`) |
//! | ribbon stretch, saturating | `sum_i (A2 / 2) m⁴ / (l (l² / zeta² + Omega2²))`, `zeta² = (1 - nu) w⁴ / (60 h²)` |
//! | gravity | `-sum_k m_k g · x_k` |
//!
//! The ribbon stretching terms are the discrete forms of `E h w⁵ tau⁴ / 1440` and
//! `(A2/2) tau⁴ / (zeta⁻² + kappa²)` per unit length with `tau = m / l` and
//! `kappa = Omega2 / l` (docs/conventions.md).
//!
//! Gradients and Hessians are with respect to the degrees of freedom, the reference frames
//! being those transported from the state's stored frames to the evaluated configuration.
//! At the configuration where the stored frames were last updated, the gradient and Hessian
//! are exactly those of that energy function.

use super::frames::Kinematics;
use super::stencil::{Mat8, Vec8, VertexFrames, vertex_strains, vertex_values};
use super::{RodModel, RodState, position_index};
use crate::Real;
use crate::config::RibbonStretchForm;
use crate::linalg::BandMatrix;
use nalgebra::{Matrix3, Vector3};

/// Energy of each term (J).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct TermEnergies {
    /// Axial stretching.
    pub stretch: Real,
    /// Bending.
    pub bend: Real,
    /// Twisting.
    pub twist: Real,
    /// Ribbon in-plane stretching.
    pub ribbon_stretch: Real,
    /// Gravity.
    pub gravity: Real,
}

impl TermEnergies {
    /// Sum of all terms.
    pub fn total(&self) -> Real {
        self.stretch + self.bend + self.twist + self.ribbon_stretch + self.gravity
    }

    /// Elastic part (all but gravity).
    pub fn elastic(&self) -> Real {
        self.total() - self.gravity
    }
}

/// How much of the energy to compute.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Value only.
    Energy,
    /// Value and gradient.
    Gradient,
    /// Value, gradient and Hessian.
    Hessian,
}

/// Value of a vertex energy density and its derivatives in the strains
/// `(Omega1, Omega2, m)`.
#[derive(Debug, Clone, Copy, Default)]
struct LawEval {
    f: Real,
    df: [Real; 3],
    d2f: [[Real; 3]; 3],
}

/// Which vertex term a law belongs to.
#[derive(Debug, Clone, Copy)]
enum VertexTerm {
    Bend,
    Twist,
    RibbonStretch,
}

fn bend_law(model: &RodModel, s: &[Real; 3], l: Real) -> LawEval {
    let (a1, a2) = (model.a1 / l, model.a2 / l);
    LawEval {
        f: 0.5 * (a1 * s[0] * s[0] + a2 * s[1] * s[1]),
        df: [a1 * s[0], a2 * s[1], 0.0],
        d2f: [[a1, 0.0, 0.0], [0.0, a2, 0.0], [0.0, 0.0, 0.0]],
    }
}

fn twist_law(model: &RodModel, s: &[Real; 3], l: Real) -> LawEval {
    let c = model.c / l;
    LawEval {
        f: 0.5 * c * s[2] * s[2],
        df: [0.0, 0.0, c * s[2]],
        d2f: [[0.0; 3], [0.0; 3], [0.0, 0.0, c]],
    }
}

fn ribbon_stretch_law(model: &RodModel, s: &[Real; 3], l: Real) -> LawEval {
    let r = &model.ribbon;
    let m = s[2];
    let quartic = |k: Real| {
        let k = k / l.powi(3);
        LawEval {
            f: k * m.powi(4),
            df: [0.0, 0.0, 4.0 * k * m.powi(3)],
            d2f: [[0.0; 3], [0.0; 3], [0.0, 0.0, 12.0 * k * m * m]],
        }
    };
    let k = r.young_modulus * r.thickness * r.width.powi(5) / 1440.0;
    match model.ribbon_stretch {
        RibbonStretchForm::Off => LawEval::default(),
        RibbonStretchForm::Quartic => quartic(k),
        RibbonStretchForm::Quartic1MinusNu => quartic(k * (1.0 - r.poisson_ratio)),
        RibbonStretchForm::Saturating => {
            // f = a m⁴ / D, D = b + O2², a = A2 / (2 l), b = l² / zeta².
            let zeta2 = (1.0 - r.poisson_ratio) * r.width.powi(4) / (60.0 * r.thickness.powi(2));
            let a = model.a2 / (2.0 * l);
            let b = l * l / zeta2;
            let o = s[1];
            let d = b + o * o;
            let m3 = m.powi(3);
            let m4 = m3 * m;
            LawEval {
                f: a * m4 / d,
                df: [0.0, -2.0 * a * m4 * o / (d * d), 4.0 * a * m3 / d],
                d2f: [
                    [0.0; 3],
                    [
                        0.0,
                        a * m4 * (6.0 * o * o - 2.0 * b) / d.powi(3),
                        -8.0 * a * m3 * o / (d * d),
                    ],
                    [0.0, -8.0 * a * m3 * o / (d * d), 12.0 * a * m * m / d],
                ],
            }
        }
    }
}

/// Result of an evaluation, with its buffers kept for reuse (by default, empty: sized by
/// the first evaluation, which fills the gradient and Hessian only if it asks for them).
#[derive(Debug, Clone, Default)]
pub struct Evaluation {
    /// Energy by term.
    pub energy: TermEnergies,
    /// Gradient over all degrees of freedom (valid for [`Level::Gradient`] and up).
    pub grad: Vec<Real>,
    /// Hessian over all degrees of freedom (valid for [`Level::Hessian`]).
    pub hess: BandMatrix,
    /// Kinematics of the evaluated configuration.
    pub kin: Kinematics,
}

impl Evaluation {
    /// Empty buffers sized for `model`.
    pub fn new(model: &RodModel) -> Self {
        Self {
            energy: TermEnergies::default(),
            grad: vec![0.0; model.dofs()],
            hess: BandMatrix::zeros(model.dofs(), super::BANDWIDTH),
            kin: Kinematics::default(),
        }
    }
}

/// The frames of vertex `v + 1` (edges `v` and `v + 1`) from the kinematics of `q`.
fn vertex_frames<'a>(kin: &'a Kinematics, q: &[Real], v: usize) -> VertexFrames<'a> {
    VertexFrames {
        t: [&kin.tangent[v], &kin.tangent[v + 1]],
        len: [kin.len[v], kin.len[v + 1]],
        d1: [&kin.d1[v], &kin.d1[v + 1]],
        d2: [&kin.d2[v], &kin.d2[v + 1]],
        kb: &kin.kb[v],
        twist: q[super::twist_index(v + 1)] - q[super::twist_index(v)] + kin.ref_twist[v],
    }
}

/// Local degrees of freedom of a vertex stencil in terms of the edge variables
/// `(e, f, theta_e, theta_f)`: for each of the 11 local dofs, up to two (index, sign).
const STENCIL_MAP: [[(usize, Real); 2]; 11] = {
    let mut m = [[(0usize, 0.0); 2]; 11];
    let mut k = 0;
    while k < 3 {
        m[k] = [(k, -1.0), (0, 0.0)];
        m[4 + k] = [(k, 1.0), (3 + k, -1.0)];
        m[8 + k] = [(3 + k, 1.0), (0, 0.0)];
        k += 1;
    }
    m[3] = [(6, 1.0), (0, 0.0)];
    m[7] = [(7, 1.0), (0, 0.0)];
    m
};

/// Which energy terms an evaluation includes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Terms {
    /// Axial stretching.
    pub stretch: bool,
    /// Bending.
    pub bend: bool,
    /// Twisting.
    pub twist: bool,
    /// Ribbon in-plane stretching (when the model has a form other than off).
    pub ribbon_stretch: bool,
    /// Gravity (when the model's gravity is not zero).
    pub gravity: bool,
}

impl Terms {
    /// Every term of the model.
    pub const ALL: Terms = Terms {
        stretch: true,
        bend: true,
        twist: true,
        ribbon_stretch: true,
        gravity: true,
    };
    /// No term.
    pub const NONE: Terms = Terms {
        stretch: false,
        bend: false,
        twist: false,
        ribbon_stretch: false,
        gravity: false,
    };
}

/// Evaluates the energy of `q` (frames transported from `state`) up to `level`, into `out`.
pub fn evaluate(model: &RodModel, state: &RodState, q: &[Real], level: Level, out: &mut Evaluation) {
    evaluate_terms(model, state, q, level, Terms::ALL, out);
}

/// [`evaluate`] restricted to some terms.
pub fn evaluate_terms(
    model: &RodModel,
    state: &RodState,
    q: &[Real],
    level: Level,
    terms: Terms,
    out: &mut Evaluation,
) {
    out.kin.compute(model, state, q);
    let kin = &out.kin;
    let mut en = TermEnergies::default();
    let want_grad = level >= Level::Gradient;
    let want_hess = level >= Level::Hessian;
    if want_grad {
        out.grad.fill(0.0);
    }
    if want_hess {
        out.hess.clear();
    }
    let l = model.rest_length;

    // Stretch.
    for j in (0..model.edges()).filter(|_| terms.stretch) {
        let strain = kin.len[j] / l - 1.0;
        en.stretch += 0.5 * model.ea * strain * strain * l;
        if want_grad {
            let t = &kin.tangent[j];
            let g = t * (model.ea * strain);
            for k in 0..3 {
                out.grad[position_index(j, k)] -= g[k];
                out.grad[position_index(j + 1, k)] += g[k];
            }
            if want_hess {
                let tt = t * t.transpose();
                let h: Matrix3<Real> =
                    tt * (model.ea / l) + (Matrix3::identity() - tt) * (model.ea * strain / kin.len[j]);
                add_edge_block(&mut out.hess, 4 * j, &h);
            }
        }
    }

    // Vertices: bend, twist, ribbon stretch.
    // (Each term with whether it is in use, in this order, without allocating: an evaluation
    // is on the hot path of every Newton iteration.)
    let laws = [
        (VertexTerm::Bend, terms.bend),
        (VertexTerm::Twist, terms.twist),
        (
            VertexTerm::RibbonStretch,
            terms.ribbon_stretch && model.ribbon_stretch != RibbonStretchForm::Off,
        ),
    ];
    let any = laws.iter().any(|&(_, on)| on);
    for v in (0..model.segments).filter(|_| any) {
        let frames = vertex_frames(kin, q, v);
        let values = vertex_values(&frames);
        let mut total = LawEval::default();
        for (term, _) in laws.iter().filter(|&&(_, on)| on) {
            let e = match term {
                VertexTerm::Bend => bend_law(model, &values, l),
                VertexTerm::Twist => twist_law(model, &values, l),
                VertexTerm::RibbonStretch => ribbon_stretch_law(model, &values, l),
            };
            match term {
                VertexTerm::Bend => en.bend += e.f,
                VertexTerm::Twist => en.twist += e.f,
                VertexTerm::RibbonStretch => en.ribbon_stretch += e.f,
            }
            for a in 0..3 {
                total.df[a] += e.df[a];
                for b in 0..3 {
                    total.d2f[a][b] += e.d2f[a][b];
                }
            }
        }
        if !want_grad {
            continue;
        }
        let strains = vertex_strains(&frames, want_hess.then_some(total.df));
        let mut g8 = Vec8::zeros();
        for a in 0..3 {
            if total.df[a] != 0.0 {
                g8 += strains.grad[a] * total.df[a];
            }
        }
        let base = 4 * v;
        for (p, map) in STENCIL_MAP.iter().enumerate() {
            out.grad[base + p] += map[0].1 * g8[map[0].0] + map[1].1 * g8[map[1].0];
        }
        if want_hess {
            // h8 = the strains' weighted Hessians + Gᵀ D G, with G the strains' gradients (its
            // rows) and D = d2f (symmetric): T = D G first, then the lower triangle of Gᵀ T,
            // mirrored.
            let mut h8 = strains.hess;
            let g = &strains.grad;
            let mut t = [Vec8::zeros(); 3];
            for (a, ta) in t.iter_mut().enumerate() {
                for (b, gb) in g.iter().enumerate() {
                    let c = total.d2f[a][b];
                    if c != 0.0 {
                        *ta += gb * c;
                    }
                }
            }
            for j in 0..8 {
                for i in j..8 {
                    let v = g[0][i] * t[0][j] + g[1][i] * t[1][j] + g[2][i] * t[2][j];
                    h8[(i, j)] += v;
                    if i != j {
                        h8[(j, i)] += v;
                    }
                }
            }
            add_vertex_block(&mut out.hess, base, &h8);
        }
    }

    // Gravity.
    if terms.gravity && model.gravity != Vector3::zeros() {
        for (k, &m) in model.node_mass.iter().enumerate() {
            let x = super::frames::node(q, k);
            en.gravity -= m * model.gravity.dot(&x);
            if want_grad {
                for c in 0..3 {
                    out.grad[position_index(k, c)] -= m * model.gravity[c];
                }
            }
        }
    }
    out.energy = en;
}

/// The Kelvin–Voigt viscosity matrix `eta * G` over all DOFs into `out`, where `G` is the
/// Gauss–Newton part of the stretch, bend and twist Hessians at `q`:
/// `sum_edges (E w h / l) t tᵀ` and `sum_vertices sum_a (K_a / l) grad(s_a) grad(s_a)ᵀ` with
/// `K = (A1, A2, C)` and `s = (Omega1, Omega2, m)`. The viscous force `-eta G qdot` is then the
/// stress `eta K d(strain)/dt` of each term, as in a Kelvin–Voigt material whose relaxation
/// time is `eta` (s).
pub fn viscous_matrix(
    model: &RodModel,
    state: &RodState,
    q: &[Real],
    eta: Real,
    kin: &mut Kinematics,
    out: &mut BandMatrix,
) {
    kin.compute(model, state, q);
    out.clear();
    let l = model.rest_length;
    for j in 0..model.edges() {
        let t = &kin.tangent[j];
        add_edge_block(out, 4 * j, &(t * t.transpose() * (eta * model.ea / l)));
    }
    let k = [model.a1 / l, model.a2 / l, model.c / l];
    for v in 0..model.segments {
        let frames = vertex_frames(kin, q, v);
        let strains = vertex_strains(&frames, None);
        let mut h8 = Mat8::zeros();
        for a in 0..3 {
            h8 += (strains.grad[a] * strains.grad[a].transpose()) * (eta * k[a]);
        }
        add_vertex_block(out, 4 * v, &h8);
    }
}

/// Adds the Hessian `Bᵀ h8 B` of a vertex whose first local DOF is `base`, where `B` maps
/// the 11 node DOFs `(x_{i-1}, theta_{i-1}, x_i, theta_i, x_{i+1})` to the edge variables
/// `(e, f, theta_e, theta_f)` with `e = x_i - x_{i-1}`, `f = x_{i+1} - x_i`.
fn add_vertex_block(hess: &mut BandMatrix, base: usize, h8: &Mat8) {
    // Node position blocks of the local Hessian (lower part, by node pairs):
    // (0,0) = Hee, (1,0) = Hfe - Hee, (1,1) = Hee - Hef - Hfe + Hff, (2,0) = -Hfe,
    // (2,1) = Hfe - Hff, (2,2) = Hff, with Hee = h8[e,e], Hfe = h8[f,e], ...
    // (Read from h8 entry by entry, without the blocks as temporaries.)
    let off = [base, base + 4, base + 8];
    for r in 0..3 {
        for c in 0..3 {
            let (hee, hff, hfe, hef) = (h8[(r, c)], h8[(3 + r, 3 + c)], h8[(3 + r, c)], h8[(3 + c, r)]);
            if c <= r {
                hess.add_lower(off[0] + r, off[0] + c, hee);
                hess.add_lower(off[1] + r, off[1] + c, hee - hef - hfe + hff);
                hess.add_lower(off[2] + r, off[2] + c, hff);
            }
            hess.add_lower(off[1] + r, off[0] + c, hfe - hee);
            hess.add_lower(off[2] + r, off[0] + c, -hfe);
            hess.add_lower(off[2] + r, off[1] + c, hfe - hff);
        }
    }
    // Twist rows: theta_e at base + 3, theta_f at base + 7; their coupling to the nodes is
    // (x_{i-1}: -h_e, x_i: h_e - h_f, x_{i+1}: h_f) with h_e = h8[e, theta], h_f = h8[f, theta].
    for (t, local) in [(6usize, base + 3), (7, base + 7)] {
        let he = Vector3::new(h8[(0, t)], h8[(1, t)], h8[(2, t)]);
        let hf = Vector3::new(h8[(3, t)], h8[(4, t)], h8[(5, t)]);
        let node_coupling = [-he, he - hf, hf];
        for (k, v) in node_coupling.iter().enumerate() {
            for r in 0..3 {
                let dof = off[k] + r;
                if dof > local {
                    hess.add_lower(dof, local, v[r]);
                } else {
                    hess.add_lower(local, dof, v[r]);
                }
            }
        }
    }
    hess.add_lower(base + 3, base + 3, h8[(6, 6)]);
    hess.add_lower(base + 7, base + 7, h8[(7, 7)]);
    hess.add_lower(base + 7, base + 3, h8[(7, 6)]);
}

/// Adds the stretching Hessian `[[h, -h], [-h, h]]` of the edge whose first node's
/// position starts at `i0`.
fn add_edge_block(hess: &mut BandMatrix, i0: usize, h: &Matrix3<Real>) {
    let j0 = i0 + 4;
    for a in 0..3 {
        for b in 0..=a {
            hess.add_lower(i0 + a, i0 + b, h[(a, b)]);
            hess.add_lower(j0 + a, j0 + b, h[(a, b)]);
        }
        for b in 0..3 {
            hess.add_lower(j0 + a, i0 + b, -h[(a, b)]);
        }
    }
}
