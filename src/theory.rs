//! Linearized Kirchhoff theory of the twisted arch, the paper's closed forms, and scales.
//!
//! ## The linear problem
//! The frame is written with Euler angles as `D = R_y(beta) R_x(-theta) R_z(psi)`: `beta`
//! the azimuth in the arch's plane (`beta = pi/2 + s/R` in the base state), `theta` the
//! tilt of the tangent out of the plane (`d3 · y = sin theta`), `psi` the rotation of
//! `(d1, d2)` about `d3`. Then exactly
//!
//! `Omega1 = beta' cos(theta) sin(psi) - theta' cos(psi)`,
//! `Omega2 = beta' cos(theta) cos(psi) + theta' sin(psi)`,
//! `Omega3 = beta' sin(theta) + psi'`,
//!
//! which are the paper's expressions. Expanding `E = ∫ (A1 Omega1² + A2 Omega2² + C Omega3²)/2`
//! to second order about the arch (`beta' = 1/R`, `theta = psi = 0`), the in-plane part
//! decouples and the out-of-plane part is
//!
//! `E2 = ∫ [A1 (psi/R - theta')² + C (theta/R + psi')² - A2 (theta² + psi²)/R²] / 2
//!        + (A2/R) theta' psi ds`,
//!
//! the last two terms coming from the prestress `A2/R` times the second-order part of
//! `Omega2`. The clamps give `theta(±L/2) = 0`, `psi(±L/2) = -phi`, and the clamp positions
//! `∫ sin(theta) ds = 0`, enforced with a multiplier `lambda` (the out-of-plane force).
//! The Euler–Lagrange equations are
//!
//! `A1 theta'' + (A2 - A1 - C) psi'/R + (A2 - C) theta/R² + lambda = 0`,
//! `C psi'' + (C + A1 - A2) theta'/R - (A1 - A2) psi/R² = 0`,
//!
//! solved here as a linear boundary-value problem by the matrix exponential. Then
//! `y0 = ∫_{-L/2}^0 theta ds` and the stage torque `tau = dE/dphi_left = C Omega3(-L/2)
//! = C psi'(-L/2)`.
//!
//! ## Flat-ribbon limit and the paper's equation
//! As `A1 → ∞`, `theta' = psi/R`, and eliminating `theta` gives
//!
//! `psi'''' + (2 - Gamma) psi''/R² + (1 - Gamma) psi/R⁴ = 0`,  `Gamma = A2 / C`.
//!
//! The paper quotes `psi'''' - (Gamma - 2) psi''/R² + psi/R⁴ = 0`: the same at `Gamma = 0`,
//! but its last coefficient lacks the factor `(1 - Gamma)` (a typo; the discrete rod agrees
//! with the derivation here, see `tests/linear_response.rs`). The characteristic roots are
//! `k R = 1` and `k R = sqrt(1 - Gamma)`, so with `k = sqrt(1 - Gamma)`:
//!
//! `y0 / (phi R) = -[k tan(k pi/2) + 1 - sec(k pi/2)] / k²`,
//! `tau R / (C phi) = Gamma tan(k pi/2) / k`,
//!
//! which at `Gamma → 0` become the paper's `y0 = -(1 - 2/pi) phi R` and
//! `tau = 4 C phi / (pi R)` (its `T = -tau`).
//!
//! ## References
//! - T. G. Sano and H. Wada, "Twist-induced snapping in a bent elastic ribbon", PRL (2019).

use crate::Real;
use nalgebra::{Matrix3, SMatrix, Vector3};
use std::f64::consts::PI;

/// Linear response of the midpoint and the stage torque to `phi_left = phi_right = phi`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LinearResponse {
    /// `(dy0/dphi) / R` (1).
    pub y0_slope: Real,
    /// `(dtau_left/dphi) R / C` (1).
    pub torque_slope: Real,
}

/// Solves the linear boundary-value problem for stiffnesses `A1`, `A2`, `C` (any units,
/// only their ratios matter) and the arch radius `r`.
pub fn linear_response(a1: Real, a2: Real, c: Real, r: Real) -> LinearResponse {
    // With the in-plane moment mu = A1 (psi/R - theta') as unknown instead of theta', the
    // system stays well conditioned as A1 → ∞ (theta' - psi/R = -mu/A1 is never formed by
    // cancellation). State u = (theta, psi, psi', mu, lambda, Y = ∫ theta):
    //   theta' = psi/R - mu/A1
    //   psi''  = -psi/R² + mu (1 + (C - A2)/A1) / (C R)
    //   mu'    = (A2 - C)(psi'/R + theta/R²) + lambda
    let mut m = SMatrix::<Real, 6, 6>::zeros();
    m[(0, 1)] = 1.0 / r;
    m[(0, 3)] = -1.0 / a1;
    m[(1, 2)] = 1.0;
    m[(2, 1)] = -1.0 / (r * r);
    m[(2, 3)] = (1.0 + (c - a2) / a1) / (c * r);
    m[(3, 2)] = (a2 - c) / r;
    m[(3, 0)] = (a2 - c) / (r * r);
    m[(3, 4)] = 1.0;
    m[(5, 0)] = 1.0;
    let l = PI * r;
    let full = (m * l).exp();
    let half = (m * (0.5 * l)).exp();
    // phi = 1. Unknowns q = psi'(-L/2), mu(-L/2), lambda:
    // u0 = (0, -1, q, mu, lambda, 0); conditions theta(L/2) = 0, psi(L/2) = -1, Y(L/2) = 0.
    let rows = [0usize, 1, 5];
    let unknown_cols = [2usize, 3, 4];
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (i, &row) in rows.iter().enumerate() {
        for (j, &col) in unknown_cols.iter().enumerate() {
            a[(i, j)] = full[(row, col)];
        }
        let target = if row == 1 { -1.0 } else { 0.0 };
        b[i] = target + full[(row, 1)];
    }
    let x = a.lu().solve(&b).expect("the linear boundary-value problem is regular");
    let mut u0 = nalgebra::SVector::<Real, 6>::zeros();
    u0[1] = -1.0;
    u0[2] = x[0];
    u0[3] = x[1];
    u0[4] = x[2];
    let mid = half * u0;
    LinearResponse {
        y0_slope: mid[5] / r,
        // tau = C (theta/R + psi')(-L/2) = C q.
        torque_slope: x[0] * r,
    }
}

/// The flat-ribbon (`A1 → ∞`) closed form for general `Gamma` in `[0, 1)`.
pub fn flat_ribbon_response(gamma: Real) -> LinearResponse {
    if gamma.abs() < 1e-12 {
        return gamma_zero_response();
    }
    let k = (1.0 - gamma).sqrt();
    let x = 0.5 * PI * k;
    LinearResponse {
        y0_slope: -(k * x.tan() + 1.0 - 1.0 / x.cos()) / (k * k),
        torque_slope: gamma * x.tan() / k,
    }
}

/// The paper's `Gamma = 0` closed forms: `y0 = -(1 - 2/pi) phi R`, `tau = 4 C phi/(pi R)`.
pub fn gamma_zero_response() -> LinearResponse {
    LinearResponse {
        y0_slope: -(1.0 - 2.0 / PI),
        torque_slope: 4.0 / PI,
    }
}

/// Linear response of a ribbon (its `A1`, `A2`, `C`, `R`), with the rod's `A2`.
pub fn ribbon_response(r: &crate::ribbon::Ribbon) -> LinearResponse {
    linear_response(r.a1(), r.a2(), r.twist_stiffness(), r.arch_radius)
}

/// Linear response of a model's stiffnesses (the plate's `A2` where it uses it).
pub fn model_response(m: &crate::rod::RodModel) -> LinearResponse {
    linear_response(m.a1, m.a2, m.c, m.ribbon.arch_radius)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn general_solution_reduces_to_the_closed_forms() {
        // A1 = 1e6 C leaves an O(C/A1) correction; Gamma = 1e-6 an O(Gamma) one.
        let g0 = gamma_zero_response();
        let lr = linear_response(1e12, 1.0, 1e6, 0.1);
        assert!((lr.y0_slope / g0.y0_slope - 1.0).abs() < 1e-5, "{lr:?}");
        assert!((lr.torque_slope / g0.torque_slope - 1.0).abs() < 1e-5, "{lr:?}");
        for gamma in [0.05, 0.3, 0.65, 0.75] {
            let flat = flat_ribbon_response(gamma);
            let lr = linear_response(1e8, gamma, 1.0, 0.2);
            assert!(
                (lr.y0_slope / flat.y0_slope - 1.0).abs() < 1e-5,
                "{gamma}: {lr:?} {flat:?}"
            );
            assert!(
                (lr.torque_slope / flat.torque_slope - 1.0).abs() < 1e-5,
                "{gamma}: {lr:?} {flat:?}"
            );
        }
        // At Gamma = 0 itself the general form is 0 x infinity (tan(pi/2)); the paper's forms
        // hold there, exactly.
        assert_eq!(flat_ribbon_response(0.0), g0);
        // The closed form is continuous at Gamma = 0.
        let small = flat_ribbon_response(1e-7);
        assert!((small.y0_slope / g0.y0_slope - 1.0).abs() < 1e-5);
        assert!((small.torque_slope / g0.torque_slope - 1.0).abs() < 1e-5);
    }

    #[test]
    fn radius_only_scales() {
        let a = linear_response(40.0, 1.0, 1.5, 0.065);
        let b = linear_response(40.0, 1.0, 1.5, 0.178);
        assert!((a.y0_slope - b.y0_slope).abs() < 1e-10 && (a.torque_slope - b.torque_slope).abs() < 1e-10);
    }
}
