//! Strains of one vertex and their first and second derivatives.
//!
//! Vertex `i` joins edges `e = x_i - x_{i-1}` and `f = x_{i+1} - x_i`. Its strains are the
//! integrated (dimensionless) material curvatures and the integrated twist,
//!
//! - `Omega1 = kb · (d1_e + d1_f) / 2`, `Omega2 = kb · (d2_e + d2_f) / 2`,
//! - `m = theta_f - theta_e + m_ref`,
//!
//! with `kb = 2 e × f / (|e||f| + e·f)` the curvature binormal. (In the notation of Bergou et
//! al. and of DisMech, `kappa1 = Omega2` and `kappa2 = -Omega1`.) Derivatives are taken in
//! the edge variables `(e, f, theta_e, theta_f)` with the material frames varied by
//! parallel transport, following the formulas of Jawed, Novelia & O'Reilly (2018) as
//! implemented in DisMech; the weighted sum of the Hessians that an energy needs is formed
//! as one (the two curvatures' Hessians have one structure, so their weighted sum is that
//! structure with weighted vectors), at 40 % fewer instructions than summing the three
//! (docs/BENCHMARKS.md, "The vertex Hessian formed once"). The finite-difference tests in
//! `tests/derivatives.rs` check them.
//!
//! ## References
//! - M. Bergou et al., "Discrete Elastic Rods", SIGGRAPH 2008; "Discrete Viscous Threads",
//!   SIGGRAPH 2010.
//! - M. K. Jawed, A. Novelia, O. M. O'Reilly, "A Primer on the Kinematics of Discrete
//!   Elastic Rods", Springer (2018).

use crate::Real;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Vectors and matrices over the 8 edge variables `(e, f, theta_e, theta_f)`.
pub type Vec8 = SVector<Real, 8>;
/// See [`Vec8`].
pub type Mat8 = SMatrix<Real, 8, 8>;

/// The three strains of a vertex with their gradients in edge variables, and a weighted
/// sum of their Hessians.
#[derive(Debug, Clone)]
pub struct VertexStrains {
    /// `(Omega1, Omega2, m)`.
    pub value: [Real; 3],
    /// Gradients.
    pub grad: [Vec8; 3],
    /// `sum_a w_a d²(strain_a)` for the weights given to [`vertex_strains`] (symmetric).
    pub hess: Mat8,
}

/// The strains `(Omega1, Omega2, m)` of a vertex, without derivatives.
pub fn vertex_values(v: &VertexFrames<'_>) -> [Real; 3] {
    let k1 = 0.5 * v.kb.dot(&(v.d2[0] + v.d2[1]));
    let k2 = -0.5 * v.kb.dot(&(v.d1[0] + v.d1[1]));
    [-k2, k1, v.twist]
}

#[inline]
fn cross_mat(a: &Vector3<Real>) -> Matrix3<Real> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

#[inline]
fn put3(m: &mut Mat8, r: usize, c: usize, b: &Matrix3<Real>) {
    m.fixed_view_mut::<3, 3>(r, c).copy_from(b);
}

#[inline]
fn add_col(m: &mut Mat8, r: usize, c: usize, v: &Vector3<Real>) {
    for k in 0..3 {
        m[(r + k, c)] += v[k];
        m[(c, r + k)] += v[k];
    }
}

/// Input of [`vertex_strains`]: the two edges of a vertex and their material frames.
#[derive(Debug, Clone, Copy)]
pub struct VertexFrames<'a> {
    /// Unit tangents of `e` and `f`.
    pub t: [&'a Vector3<Real>; 2],
    /// Lengths of `e` and `f`.
    pub len: [Real; 2],
    /// Material `d1` of `e` and `f`.
    pub d1: [&'a Vector3<Real>; 2],
    /// Material `d2` of `e` and `f`.
    pub d2: [&'a Vector3<Real>; 2],
    /// Curvature binormal.
    pub kb: &'a Vector3<Real>,
    /// `theta_f - theta_e + m_ref`.
    pub twist: Real,
}

/// Strains of a vertex with gradients, and, for `weights = Some(w)`, the weighted sum of
/// their Hessians `sum_a w_a d²(strain_a)` (a vertex energy's `df/dstrain`).
pub fn vertex_strains(v: &VertexFrames<'_>, weights: Option<[Real; 3]>) -> VertexStrains {
    let [te, tf] = v.t;
    let [ne, nf] = v.len;
    let [m1e, m1f] = v.d1;
    let [m2e, m2f] = v.d2;
    let kb = v.kb;
    let chi = 1.0 + te.dot(tf);
    let tt = (te + tf) / chi;
    let td1 = (m1e + m1f) / chi;
    let td2 = (m2e + m2f) / chi;
    // DER curvatures.
    let k1 = 0.5 * kb.dot(&(m2e + m2f));
    let k2 = -0.5 * kb.dot(&(m1e + m1f));

    let mut g1 = Vec8::zeros(); // d kappa1
    let mut g2 = Vec8::zeros(); // d kappa2
    let mut gm = Vec8::zeros(); // d m
    g1.fixed_rows_mut::<3>(0).copy_from(&((-k1 * tt + tf.cross(&td2)) / ne));
    g1.fixed_rows_mut::<3>(3).copy_from(&((-k1 * tt - te.cross(&td2)) / nf));
    g1[6] = -0.5 * kb.dot(m1e);
    g1[7] = -0.5 * kb.dot(m1f);
    g2.fixed_rows_mut::<3>(0).copy_from(&((-k2 * tt - tf.cross(&td1)) / ne));
    g2.fixed_rows_mut::<3>(3).copy_from(&((-k2 * tt + te.cross(&td1)) / nf));
    g2[6] = -0.5 * kb.dot(m2e);
    g2[7] = -0.5 * kb.dot(m2f);
    gm.fixed_rows_mut::<3>(0).copy_from(&(kb / (2.0 * ne)));
    gm.fixed_rows_mut::<3>(3).copy_from(&(kb / (2.0 * nf)));
    gm[6] = -1.0;
    gm[7] = 1.0;

    let mut h = Mat8::zeros();
    if let Some([w_o1, w_o2, w_m]) = weights {
        // Omega1 = -kappa2, Omega2 = kappa1: the weights of kappa1, kappa2 and m.
        let (w1, w2) = (w_o2, -w_o1);
        // The Hessians of kappa1 and kappa2 (Jawed et al.) share their structure, with
        // (k1, d2) for kappa1 where kappa2 has (k2, -d1): their weighted sum is one such
        // Hessian, of the weighted curvature `kk` and the weighted frame vectors below; the
        // twist's is added to the same outer products.
        let kk = w1 * k1 + w2 * k2;
        let td = w1 * td2 - w2 * td1;
        let me = w1 * m2e - w2 * m1e;
        let mf = w1 * m2f - w2 * m1f;
        let ue = tf.cross(&td);
        let uf = te.cross(&td);
        let pe = 0.25 * (me - w_m * (te + tt));
        let pf = 0.25 * (mf - w_m * (tf + tt));
        let sym = |a: &Vector3<Real>, b: &Vector3<Real>| a * b.transpose() + b * a.transpose();
        let id = Matrix3::identity();
        let tt_o_tt = tt * tt.transpose();
        let c = kk / chi;
        let ee =
            (2.0 * kk * tt_o_tt - sym(&ue, &tt) - c * (id - te * te.transpose()) + sym(kb, &pe)) * (1.0 / (ne * ne));
        let ff =
            (2.0 * kk * tt_o_tt + sym(&uf, &tt) - c * (id - tf * tf.transpose()) + sym(kb, &pf)) * (1.0 / (nf * nf));
        let ef = (2.0 * kk * tt_o_tt - c * (id + te * tf.transpose()) - (ue + 0.5 * w_m * kb) * tt.transpose()
            + tt * uf.transpose()
            + cross_mat(&((w_m / chi) * te - td)))
            * (1.0 / (ne * nf));
        h[(6, 6)] = -0.5 * kb.dot(&me);
        h[(7, 7)] = -0.5 * kb.dot(&mf);
        // The twist columns: kappa1's with d1, kappa2's with d2.
        let ve = w1 * m1e + w2 * m2e;
        let vf = w1 * m1f + w2 * m2f;
        let (ke, kf) = (0.5 * kb.dot(&ve), 0.5 * kb.dot(&vf));
        let (ie, i_f, ic) = (1.0 / ne, 1.0 / nf, 1.0 / chi);
        add_col(&mut h, 0, 6, &((ke * tt - ic * tf.cross(&ve)) * ie));
        add_col(&mut h, 0, 7, &((kf * tt - ic * tf.cross(&vf)) * ie));
        add_col(&mut h, 3, 6, &((ke * tt + ic * te.cross(&ve)) * i_f));
        add_col(&mut h, 3, 7, &((kf * tt + ic * te.cross(&vf)) * i_f));
        put3(&mut h, 0, 0, &ee);
        put3(&mut h, 3, 3, &ff);
        put3(&mut h, 0, 3, &ef);
        put3(&mut h, 3, 0, &ef.transpose());
    }
    // Omega1 = -kappa2, Omega2 = kappa1.
    VertexStrains {
        value: [-k2, k1, v.twist],
        grad: [-g2, g1, gm],
        hess: h,
    }
}
