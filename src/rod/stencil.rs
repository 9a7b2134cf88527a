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
//! implemented in DisMech; the finite-difference tests in `tests/derivatives.rs` check them.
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
        // Omega1 = -kappa2, Omega2 = kappa1.
        let (w1, w2) = (w_o2, -w_o1);
        let id = Matrix3::identity();
        let tt_o_tt = tt * tt.transpose();
        let (ne2, nf2, nef) = (ne * ne, nf * nf, ne * nf);
        let mut ee = Matrix3::zeros();
        let mut ff = Matrix3::zeros();
        let mut ef = Matrix3::zeros();
        let p_e = id - te * te.transpose();
        let p_f = id - tf * tf.transpose();
        let q_ef = id + te * tf.transpose();

        if w1 != 0.0 {
            // kappa1
            let tf_c_d2t = tf.cross(&td2) * tt.transpose();
            let te_c_d2t = te.cross(&td2) * tt.transpose();
            let kb_o_d2e = kb * m2e.transpose();
            let kb_o_d2f = kb * m2f.transpose();
            ee += w1
                * ((2.0 * k1 * tt_o_tt - tf_c_d2t - tf_c_d2t.transpose()) / ne2 - k1 / (chi * ne2) * p_e
                    + (kb_o_d2e + kb_o_d2e.transpose()) / (4.0 * ne2));
            ff += w1
                * ((2.0 * k1 * tt_o_tt + te_c_d2t + te_c_d2t.transpose()) / nf2 - k1 / (chi * nf2) * p_f
                    + (kb_o_d2f + kb_o_d2f.transpose()) / (4.0 * nf2));
            ef += w1
                * (-k1 / (chi * nef) * q_ef
                    + (2.0 * k1 * tt_o_tt - tf_c_d2t + te_c_d2t.transpose() - cross_mat(&td2)) / nef);
            h[(6, 6)] += w1 * -0.5 * kb.dot(m2e);
            h[(7, 7)] += w1 * -0.5 * kb.dot(m2f);
            add_col(
                &mut h,
                0,
                6,
                &(w1 * (0.5 * kb.dot(m1e) * tt - tf.cross(m1e) / chi) / ne),
            );
            add_col(
                &mut h,
                0,
                7,
                &(w1 * (0.5 * kb.dot(m1f) * tt - tf.cross(m1f) / chi) / ne),
            );
            add_col(
                &mut h,
                3,
                6,
                &(w1 * (0.5 * kb.dot(m1e) * tt + te.cross(m1e) / chi) / nf),
            );
            add_col(
                &mut h,
                3,
                7,
                &(w1 * (0.5 * kb.dot(m1f) * tt + te.cross(m1f) / chi) / nf),
            );
        }
        if w2 != 0.0 {
            // kappa2
            let tf_c_d1t = tf.cross(&td1) * tt.transpose();
            let te_c_d1t = te.cross(&td1) * tt.transpose();
            let kb_o_d1e = kb * m1e.transpose();
            let kb_o_d1f = kb * m1f.transpose();
            ee += w2
                * ((2.0 * k2 * tt_o_tt + tf_c_d1t + tf_c_d1t.transpose()) / ne2
                    - k2 / (chi * ne2) * p_e
                    - (kb_o_d1e + kb_o_d1e.transpose()) / (4.0 * ne2));
            ff += w2
                * ((2.0 * k2 * tt_o_tt - te_c_d1t - te_c_d1t.transpose()) / nf2
                    - k2 / (chi * nf2) * p_f
                    - (kb_o_d1f + kb_o_d1f.transpose()) / (4.0 * nf2));
            ef += w2
                * (-k2 / (chi * nef) * q_ef
                    + (2.0 * k2 * tt_o_tt + tf_c_d1t - te_c_d1t.transpose() + cross_mat(&td1)) / nef);
            h[(6, 6)] += w2 * 0.5 * kb.dot(m1e);
            h[(7, 7)] += w2 * 0.5 * kb.dot(m1f);
            add_col(
                &mut h,
                0,
                6,
                &(w2 * (0.5 * kb.dot(m2e) * tt - tf.cross(m2e) / chi) / ne),
            );
            add_col(
                &mut h,
                0,
                7,
                &(w2 * (0.5 * kb.dot(m2f) * tt - tf.cross(m2f) / chi) / ne),
            );
            add_col(
                &mut h,
                3,
                6,
                &(w2 * (0.5 * kb.dot(m2e) * tt + te.cross(m2e) / chi) / nf),
            );
            add_col(
                &mut h,
                3,
                7,
                &(w2 * (0.5 * kb.dot(m2f) * tt + te.cross(m2f) / chi) / nf),
            );
        }
        if w_m != 0.0 {
            // twist
            let a = te + tt;
            let b = tf + tt;
            ee -= w_m * (kb * a.transpose() + a * kb.transpose()) / (4.0 * ne2);
            ff -= w_m * (kb * b.transpose() + b * kb.transpose()) / (4.0 * nf2);
            ef += w_m * (2.0 / chi * cross_mat(te) - kb * tt.transpose()) / (2.0 * nef);
        }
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
