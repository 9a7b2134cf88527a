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

/// The three strains of a vertex, each with its gradient and Hessian in edge variables.
#[derive(Debug, Clone)]
pub struct VertexStrains {
    /// `(Omega1, Omega2, m_kinematic)`, where the twist slot holds only the part that
    /// depends on positions and angles (`theta_f - theta_e + m_ref`).
    pub value: [Real; 3],
    /// Gradients.
    pub grad: [Vec8; 3],
    /// Hessians (symmetric).
    pub hess: [Mat8; 3],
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
fn put_col(m: &mut Mat8, r: usize, c: usize, v: &Vector3<Real>) {
    m.fixed_view_mut::<3, 1>(r, c).copy_from(v);
    m.fixed_view_mut::<1, 3>(c, r).copy_from(&v.transpose());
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

/// Strains of a vertex with gradients, and Hessians when `hessian` is set.
pub fn vertex_strains(v: &VertexFrames<'_>, hessian: bool) -> VertexStrains {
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

    let mut h1 = Mat8::zeros();
    let mut h2 = Mat8::zeros();
    let mut hm = Mat8::zeros();
    if hessian {
        let id = Matrix3::identity();
        let tt_o_tt = tt * tt.transpose();
        let (ne2, nf2, nef) = (ne * ne, nf * nf, ne * nf);

        // kappa1
        let tf_c_d2t = tf.cross(&td2) * tt.transpose();
        let te_c_d2t = te.cross(&td2) * tt.transpose();
        let kb_o_d2e = kb * m2e.transpose();
        let kb_o_d2f = kb * m2f.transpose();
        let d2k1_de2 = (2.0 * k1 * tt_o_tt - tf_c_d2t - tf_c_d2t.transpose()) / ne2
            - k1 / (chi * ne2) * (id - te * te.transpose())
            + (kb_o_d2e + kb_o_d2e.transpose()) / (4.0 * ne2);
        let d2k1_df2 = (2.0 * k1 * tt_o_tt + te_c_d2t + te_c_d2t.transpose()) / nf2
            - k1 / (chi * nf2) * (id - tf * tf.transpose())
            + (kb_o_d2f + kb_o_d2f.transpose()) / (4.0 * nf2);
        let d2k1_dedf = -k1 / (chi * nef) * (id + te * tf.transpose())
            + (2.0 * k1 * tt_o_tt - tf_c_d2t + te_c_d2t.transpose() - cross_mat(&td2)) / nef;
        put3(&mut h1, 0, 0, &d2k1_de2);
        put3(&mut h1, 3, 3, &d2k1_df2);
        put3(&mut h1, 0, 3, &d2k1_dedf);
        put3(&mut h1, 3, 0, &d2k1_dedf.transpose());
        h1[(6, 6)] = -0.5 * kb.dot(m2e);
        h1[(7, 7)] = -0.5 * kb.dot(m2f);
        put_col(&mut h1, 0, 6, &((0.5 * kb.dot(m1e) * tt - tf.cross(m1e) / chi) / ne));
        put_col(&mut h1, 0, 7, &((0.5 * kb.dot(m1f) * tt - tf.cross(m1f) / chi) / ne));
        put_col(&mut h1, 3, 6, &((0.5 * kb.dot(m1e) * tt + te.cross(m1e) / chi) / nf));
        put_col(&mut h1, 3, 7, &((0.5 * kb.dot(m1f) * tt + te.cross(m1f) / chi) / nf));

        // kappa2
        let tf_c_d1t = tf.cross(&td1) * tt.transpose();
        let te_c_d1t = te.cross(&td1) * tt.transpose();
        let kb_o_d1e = kb * m1e.transpose();
        let kb_o_d1f = kb * m1f.transpose();
        let d2k2_de2 = (2.0 * k2 * tt_o_tt + tf_c_d1t + tf_c_d1t.transpose()) / ne2
            - k2 / (chi * ne2) * (id - te * te.transpose())
            - (kb_o_d1e + kb_o_d1e.transpose()) / (4.0 * ne2);
        let d2k2_df2 = (2.0 * k2 * tt_o_tt - te_c_d1t - te_c_d1t.transpose()) / nf2
            - k2 / (chi * nf2) * (id - tf * tf.transpose())
            - (kb_o_d1f + kb_o_d1f.transpose()) / (4.0 * nf2);
        let d2k2_dedf = -k2 / (chi * nef) * (id + te * tf.transpose())
            + (2.0 * k2 * tt_o_tt + tf_c_d1t - te_c_d1t.transpose() + cross_mat(&td1)) / nef;
        put3(&mut h2, 0, 0, &d2k2_de2);
        put3(&mut h2, 3, 3, &d2k2_df2);
        put3(&mut h2, 0, 3, &d2k2_dedf);
        put3(&mut h2, 3, 0, &d2k2_dedf.transpose());
        h2[(6, 6)] = 0.5 * kb.dot(m1e);
        h2[(7, 7)] = 0.5 * kb.dot(m1f);
        put_col(&mut h2, 0, 6, &((0.5 * kb.dot(m2e) * tt - tf.cross(m2e) / chi) / ne));
        put_col(&mut h2, 0, 7, &((0.5 * kb.dot(m2f) * tt - tf.cross(m2f) / chi) / ne));
        put_col(&mut h2, 3, 6, &((0.5 * kb.dot(m2e) * tt + te.cross(m2e) / chi) / nf));
        put_col(&mut h2, 3, 7, &((0.5 * kb.dot(m2f) * tt + te.cross(m2f) / chi) / nf));

        // twist
        let a = te + tt;
        let b = tf + tt;
        let d2m_de2 = -(kb * a.transpose() + a * kb.transpose()) / (4.0 * ne2);
        let d2m_df2 = -(kb * b.transpose() + b * kb.transpose()) / (4.0 * nf2);
        let d2m_dedf = (2.0 / chi * cross_mat(te) - kb * tt.transpose()) / (2.0 * nef);
        put3(&mut hm, 0, 0, &d2m_de2);
        put3(&mut hm, 3, 3, &d2m_df2);
        put3(&mut hm, 0, 3, &d2m_dedf);
        put3(&mut hm, 3, 0, &d2m_dedf.transpose());
    }
    // Omega1 = -kappa2, Omega2 = kappa1.
    VertexStrains {
        value: [-k2, k1, v.twist],
        grad: [-g2, g1, gm],
        hess: [-h2, h1, hm],
    }
}
