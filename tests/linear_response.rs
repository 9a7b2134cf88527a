//! Linear response of the discrete rod at small phi against the linearized Kirchhoff
//! theory (general Gamma, finite A1) and the paper's Gamma = 0 closed forms.
//!
//! The discrete response is the exact tangent of the discrete equilibrium at phi = 0
//! (`Solver::linear_response`), i.e. the small-phi limit of the sweep's slopes.

mod common;

use common::{kirchhoff, solver};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::theory::{LinearResponse, gamma_zero_response, linear_response, ribbon_response};

/// Slopes of the discrete model, optionally with modified stiffnesses.
fn discrete(
    cfg: &SimConfig,
    stiff: impl FnOnce(&mut ribbon_actuator::rod::RodModel),
) -> (LinearResponse, LinearResponse) {
    let mut s = solver(cfg);
    stiff(&mut s.model);
    let th = linear_response(s.model.a1, s.model.a2, s.model.c, s.model.ribbon.arch_radius);
    let (r, c) = (s.model.ribbon.arch_radius, s.model.c);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    let (dy0, dtau) = s.linear_response(&mut st, [1.0, 1.0]);
    (
        LinearResponse {
            y0_slope: dy0 / r,
            torque_slope: dtau * r / c,
        },
        th,
    )
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn matches_general_theory_at_n100_for_thin_and_thick_sections() {
    // At nu = 0, 0.3 and 0.5 (nu sets C = E J / (2 (1 + nu)) against A2, so Gamma = A2/C
    // spans 0.54-0.81 for the thin section): the discretization error at N = 100 is O(N⁻²),
    // measured 2.6-2.7e-4 (y0) and 3e-6-3.7e-5 (torque) over these nu and sections, the
    // docs/model.md's 0.03 % and 0.004 %. The bounds, 4e-4 and 1e-4, hold those figures (the
    // computation is deterministic: no noise to allow for); the paper's quoted equation (last
    // coefficient 1 instead of 1 - Gamma) would be 1.7 % off in y0 and 4 % in the torque at
    // nu = 0.3, and a wrong nu in C moves both by several per cent.
    for nu in [0.0, 0.3, 0.5] {
        for w_over_h in [40.0, 5.0] {
            let cfg = kirchhoff(|c| {
                c.segments = 100;
                c.ribbon.width = w_over_h * c.ribbon.thickness;
                c.ribbon.poisson_ratio = nu;
            });
            let (d, th) = discrete(&cfg, |_| {});
            assert_eq!(th, ribbon_response(&cfg.ribbon));
            let (ey, et) = (rel(d.y0_slope, th.y0_slope), rel(d.torque_slope, th.torque_slope));
            eprintln!("nu {nu}, w/h {w_over_h}: y0 {ey:.2e}, torque {et:.2e}");
            assert!(ey < 4e-4, "nu {nu}, w/h {w_over_h}: {d:?} vs {th:?}");
            assert!(et < 1e-4, "nu {nu}, w/h {w_over_h}: {d:?} vs {th:?}");
            // Signs of docs/conventions.md: y0 < 0 and tau > 0 for small phi > 0.
            assert!(d.y0_slope < 0.0 && d.torque_slope > 0.0);
        }
    }
}

#[test]
fn approaches_theory_as_n_grows() {
    // Even N only: y0 is then the midpoint of the middle edge, the same estimator at each N.
    for w_over_h in [40.0, 5.0] {
        let errors: Vec<(f64, f64)> = [50, 100, 200]
            .iter()
            .map(|&n| {
                let cfg = kirchhoff(|c| {
                    c.segments = n;
                    c.ribbon.width = w_over_h * c.ribbon.thickness;
                });
                let (d, th) = discrete(&cfg, |_| {});
                (rel(d.y0_slope, th.y0_slope), rel(d.torque_slope, th.torque_slope))
            })
            .collect();
        for k in 1..errors.len() {
            // A second-order method divides the error by ~4 when N doubles; ask for 2.
            assert!(
                errors[k].0 < 0.5 * errors[k - 1].0,
                "w/h {w_over_h} y0 errors {errors:?}"
            );
            assert!(
                errors[k].1 < 0.5 * errors[k - 1].1,
                "w/h {w_over_h} torque errors {errors:?}"
            );
        }
    }
}

#[test]
fn approaches_paper_closed_forms_as_gamma_goes_to_zero() {
    // Gamma = A2/C -> 0 with A1 = 1e4 C (the flat-ribbon limit): the discrete rod must
    // follow the general theory at each Gamma and tend to y0 = -(1 - 2/pi) phi R,
    // tau = 4 C phi / (pi R).
    let g0 = gamma_zero_response();
    let mut last = (f64::INFINITY, f64::INFINITY);
    for gamma in [0.3, 0.1, 0.03, 0.01] {
        let cfg = kirchhoff(|c| c.segments = 100);
        let (d, th) = discrete(&cfg, |m| {
            m.c = m.a2 / gamma;
            m.a1 = 1e4 * m.c;
        });
        // Against the general theory at this Gamma: the N = 100 discretization error.
        assert!(rel(d.y0_slope, th.y0_slope) < 1e-3, "Gamma {gamma}: {d:?} vs {th:?}");
        assert!(
            rel(d.torque_slope, th.torque_slope) < 1e-3,
            "Gamma {gamma}: {d:?} vs {th:?}"
        );
        let err = (rel(d.y0_slope, g0.y0_slope), rel(d.torque_slope, g0.torque_slope));
        assert!(
            err.0 < last.0 && err.1 < last.1,
            "Gamma {gamma}: {err:?} after {last:?}"
        );
        last = err;
    }
    // At Gamma = 0.01 the O(Gamma) and O(C/A1) terms leave about 0.1 %.
    assert!(last.0 < 5e-3 && last.1 < 5e-3, "{last:?}");
}
