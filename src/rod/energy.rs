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
//! `kappa = Omega2 / l` (PHYSICS.md).
//!
//! Gradients and Hessians are with respect to the degrees of freedom, the reference frames
//! being those transported from the state's stored frames to the evaluated configuration.
//! At the configuration where the stored frames were last updated, the gradient and Hessian
//! are exactly those of that energy function.

use super::frames::Kinematics;
use super::stencil::{Mat8, Vec8, VertexFrames, vertex_strains};
use super::{RodModel, RodState};
use crate::Real;
use crate::linalg::BandMatrix;
use crate::params::RibbonStretchForm;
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

/// Result of an evaluation, with its buffers kept for reuse.
#[derive(Debug, Clone)]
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
                out.grad[4 * j + k] -= g[k];
                out.grad[4 * j + 4 + k] += g[k];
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
    let mut laws = Vec::with_capacity(3);
    if terms.bend {
        laws.push(VertexTerm::Bend);
    }
    if terms.twist {
        laws.push(VertexTerm::Twist);
    }
    if terms.ribbon_stretch && model.ribbon_stretch != RibbonStretchForm::Off {
        laws.push(VertexTerm::RibbonStretch);
    }
    for v in (0..model.segments).filter(|_| !laws.is_empty()) {
        let twist = q[4 * (v + 1) + 3] - q[4 * v + 3] + kin.ref_twist[v];
        let frames = VertexFrames {
            t: [&kin.tangent[v], &kin.tangent[v + 1]],
            len: [kin.len[v], kin.len[v + 1]],
            d1: [&kin.d1[v], &kin.d1[v + 1]],
            d2: [&kin.d2[v], &kin.d2[v + 1]],
            kb: &kin.kb[v],
            twist,
        };
        let strains = if want_grad {
            vertex_strains(&frames, want_hess)
        } else {
            let k1 = 0.5 * frames.kb.dot(&(frames.d2[0] + frames.d2[1]));
            let k2 = -0.5 * frames.kb.dot(&(frames.d1[0] + frames.d1[1]));
            super::stencil::VertexStrains {
                value: [-k2, k1, twist],
                grad: [Vec8::zeros(); 3],
                hess: [Mat8::zeros(); 3],
            }
        };
        let mut total = LawEval::default();
        for term in &laws {
            let e = match term {
                VertexTerm::Bend => bend_law(model, &strains.value, l),
                VertexTerm::Twist => twist_law(model, &strains.value, l),
                VertexTerm::RibbonStretch => ribbon_stretch_law(model, &strains.value, l),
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
            let mut h8 = Mat8::zeros();
            for a in 0..3 {
                if total.df[a] != 0.0 {
                    h8 += strains.hess[a] * total.df[a];
                }
                for b in 0..3 {
                    let c = total.d2f[a][b];
                    if c != 0.0 {
                        h8 += (strains.grad[a] * strains.grad[b].transpose()) * c;
                    }
                }
            }
            for (p, mp) in STENCIL_MAP.iter().enumerate() {
                for (qq, mq) in STENCIL_MAP.iter().enumerate().take(p + 1) {
                    let mut s = 0.0;
                    for &(ip, sp) in mp {
                        for &(iq, sq) in mq {
                            s += sp * sq * h8[(ip, iq)];
                        }
                    }
                    if s != 0.0 {
                        out.hess.add_lower(base + p, base + qq, s);
                    }
                }
            }
        }
    }

    // Gravity.
    if terms.gravity && model.gravity != Vector3::zeros() {
        for (k, &m) in model.node_mass.iter().enumerate() {
            let x = super::frames::node(q, k);
            en.gravity -= m * model.gravity.dot(&x);
            if want_grad {
                for c in 0..3 {
                    out.grad[4 * k + c] -= m * model.gravity[c];
                }
            }
        }
    }
    out.energy = en;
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
