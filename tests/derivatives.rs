//! Every energy term's gradient and Hessian against finite differences, on random
//! configurations (property tests).
//!
//! The energy is a function of the degrees of freedom once the reference frames are fixed
//! (transported from the stored ones). At the configuration where they were stored, the
//! analytic gradient and Hessian are exactly those of that function, so we compare there:
//! the gradient with central differences of the energy, the Hessian with second central
//! differences of the energy.

use proptest::prelude::*;
use ribbon_actuator::config::{BendingStiffness, RibbonStretchForm, SimConfig};
use ribbon_actuator::rod::energy::{Evaluation, Level, Terms, evaluate_terms};
use ribbon_actuator::rod::{RodModel, RodState};

struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A random, strongly bent and twisted configuration of a short rod, with its reference
/// frames moved to it (so the reference twist is non-zero).
fn random_state(seed: u64, form: RibbonStretchForm, bending: BendingStiffness) -> (RodModel, RodState) {
    let mut cfg = SimConfig::default_config();
    cfg.bending_stiffness = bending;
    cfg.segments = 6;
    cfg.ribbon.width = 2e-3; // A1/A2 = 100: anisotropic, and all terms of similar size
    cfg.ribbon_stretch = form;
    cfg.gravity = nalgebra::Vector3::new(1.0, -2.0, -9.8);
    let model = RodModel::new(&cfg).unwrap();
    let mut state = model.base_state();
    let mut rng = Rng(seed.wrapping_add(12345));
    let l = model.rest_length;
    state.set_stage(&model, [1.5 * rng.uniform(), 1.5 * rng.uniform()]);
    for (k, q) in state.q.iter_mut().enumerate() {
        if k % 4 == 3 {
            *q += 0.8 * rng.uniform();
        } else {
            *q += 0.25 * l * rng.uniform();
        }
    }
    let mut eval = Evaluation::new(&model);
    ribbon_actuator::rod::energy::evaluate(&model, &state, &state.q.clone(), Level::Energy, &mut eval);
    state.update_reference(&eval.kin);
    (model, state)
}

fn energy(model: &RodModel, state: &RodState, q: &[f64], terms: Terms, eval: &mut Evaluation) -> f64 {
    evaluate_terms(model, state, q, Level::Energy, terms, eval);
    eval.energy.total()
}

fn check_term(seed: u64, form: RibbonStretchForm, terms: Terms) {
    check_term_with(seed, form, BendingStiffness::Rod, terms);
}

fn check_term_with(seed: u64, form: RibbonStretchForm, bending: BendingStiffness, terms: Terms) {
    let (model, state) = random_state(seed, form, bending);
    let mut eval = Evaluation::new(&model);
    evaluate_terms(&model, &state, &state.q, Level::Hessian, terms, &mut eval);
    let grad = eval.grad.clone();
    let hess = eval.hess.clone();
    let n = model.dofs();
    let l = model.rest_length;
    let h_of = |k: usize| if k % 4 == 3 { 1.0 } else { l };
    let mut q = state.q.clone();

    // Gradient: central differences, step 1e-6 of the DOF's scale; truncation O(h²) and
    // round-off O(eps/h) are both ~1e-10 of the gradient's scale.
    let gmax = (0..n).fold(0.0f64, |a, k| a.max(grad[k].abs() * h_of(k)));
    let gmax = gmax.max(1e-3 * energy(&model, &state, &state.q, terms, &mut eval).abs());
    let mut worst = (0.0f64, 0);
    for k in 0..n {
        let h = 1e-6 * h_of(k);
        q[k] = state.q[k] + h;
        let ep = energy(&model, &state, &q, terms, &mut eval);
        q[k] = state.q[k] - h;
        let em = energy(&model, &state, &q, terms, &mut eval);
        q[k] = state.q[k];
        let fd = (ep - em) / (2.0 * h);
        let err = ((fd - grad[k]) * h_of(k)).abs();
        if err > worst.0 {
            worst = (err, k);
        }
    }
    assert!(
        worst.0 <= 1e-7 * gmax,
        "{terms:?} gradient: worst {:e} at {} vs scale {gmax:e}",
        worst.0,
        worst.1
    );

    // Hessian: second central differences of the energy, step 1e-4 of the DOF's scale;
    // truncation O(h²) ~ 1e-8 and round-off O(eps/h²) ~ 1e-8 of the Hessian's scale, so a
    // bound of 1e-5 of the largest entry cannot be met by a wrong formula.
    let scaled = |i: usize, j: usize, v: f64| v * h_of(i) * h_of(j);
    let mut hmax = 0.0f64;
    for i in 0..n {
        for j in i.saturating_sub(10)..=i {
            hmax = hmax.max(scaled(i, j, hess.get(i, j)).abs());
        }
    }
    let e0 = energy(&model, &state, &state.q, terms, &mut eval).abs();
    let hmax = hmax.max(1e-2 * e0);
    let mut worst = (0.0f64, 0, 0);
    for i in 0..n {
        for j in i.saturating_sub(12)..=i {
            let (hi, hj) = (1e-4 * h_of(i), 1e-4 * h_of(j));
            let mut e = [0.0; 4];
            for (s, (si, sj)) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)].iter().enumerate() {
                q.copy_from_slice(&state.q);
                q[i] += si * hi;
                q[j] += sj * hj;
                e[s] = energy(&model, &state, &q, terms, &mut eval);
            }
            let fd = (e[0] - e[1] - e[2] + e[3]) / (4.0 * hi * hj);
            let err = scaled(i, j, fd - hess.get(i, j)).abs();
            if err > worst.0 {
                worst = (err, i, j);
            }
        }
    }
    assert!(
        worst.0 <= 1e-5 * hmax,
        "{terms:?} {form:?} Hessian: worst {:e} at ({}, {}) vs scale {hmax:e}",
        worst.0,
        worst.1,
        worst.2
    );
}

fn only(f: impl Fn(&mut Terms)) -> Terms {
    let mut t = Terms::NONE;
    f(&mut t);
    t
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn stretch_derivatives(seed in any::<u64>()) {
        check_term(seed, RibbonStretchForm::Off, only(|t| t.stretch = true));
    }

    #[test]
    fn bend_derivatives(seed in any::<u64>()) {
        check_term(seed, RibbonStretchForm::Off, only(|t| t.bend = true));
    }

    #[test]
    fn twist_derivatives(seed in any::<u64>()) {
        check_term(seed, RibbonStretchForm::Off, only(|t| t.twist = true));
    }

    #[test]
    fn ribbon_stretch_derivatives(seed in any::<u64>()) {
        for form in [RibbonStretchForm::Quartic, RibbonStretchForm::Quartic1MinusNu, RibbonStretchForm::Saturating] {
            check_term(seed, form, only(|t| t.ribbon_stretch = true));
        }
    }

    #[test]
    fn gravity_derivatives(seed in any::<u64>()) {
        check_term(seed, RibbonStretchForm::Off, only(|t| t.gravity = true));
    }

    #[test]
    fn plate_stiffness_derivatives(seed in any::<u64>()) {
        // The plate's A2 enters the bending and the saturating in-plane term.
        check_term_with(seed, RibbonStretchForm::Saturating, BendingStiffness::Plate, Terms::ALL);
    }

    #[test]
    fn all_terms_together(seed in any::<u64>()) {
        check_term(seed, RibbonStretchForm::Saturating, Terms::ALL);
    }
}
