//! Dynamics: natural frequencies against the generalized eigenproblem, energy behaviour of
//! each integrator, the explicit integrator's stability limit, implicit steps at t_b/5
//! through a snap, and the bending-time scaling of the snap.

mod common;

use common::{kirchhoff, run_sweep, solver};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::dynamics::{DynState, Dynamics, DynamicsError, Integrator};
use ribbon_actuator::rod::RodState;
use ribbon_actuator::rod::energy::Level;
use ribbon_actuator::solver::Solver;

/// An undamped ribbon at equilibrium at phi = 0.3 rad, with its solver.
fn twisted(n: usize) -> (SimConfig, Solver, RodState) {
    let cfg = kirchhoff(|c| {
        c.segments = n;
        c.damping.drag = 0.0;
    });
    let mut s = solver(&cfg);
    let mut st = s.model.base_state();
    st.set_stage(&s.model, [0.3, 0.3]);
    s.newton(&mut st).unwrap();
    (cfg, s, st)
}

/// The two lowest generalized eigenpairs `H v = lambda M v` of the free DOFs (dense).
fn dense_modes(s: &mut Solver, st: &mut RodState) -> Vec<(f64, Vec<f64>)> {
    let mut modes = common::generalized_modes(s, st);
    modes.truncate(2);
    modes
}

/// Total energy (elastic + kinetic) of a dynamic state (J).
fn total_energy(s: &mut Solver, d: &mut DynState) -> f64 {
    s.evaluate(&mut d.rod, Level::Energy);
    s.eval.energy.total() + d.kinetic_energy(&s.model)
}

/// Starts at `st` displaced along `mode` by `amp` (relative size).
fn displaced(s: &Solver, st: &RodState, mode: &[f64], amp: f64) -> DynState {
    let mut d = DynState::at_rest(st.clone(), 0.0);
    s.advance(&mut d.rod, mode, amp / s.size_of(mode));
    d
}

#[test]
fn small_oscillations_match_the_generalized_eigenproblem() {
    // Lowest two modes at N = 20: the period from upward zero crossings of the modal
    // coordinate over five periods, at dt = T/200. Newmark's period error is
    // (omega dt)²/12 = 8e-5 and BDF2's is of the same order; the 1 % bound leaves room for
    // the 1e-5 amplitude's nonlinearity and fails for a wrong mass or stiffness.
    let (_, mut s, mut st) = twisted(20);
    let modes = dense_modes(&mut s, &mut st);
    // The solver's own estimate of the lowest eigenvalue agrees with the dense one.
    let (lambda, _) = s.lowest_mode(&mut st);
    assert!((lambda / modes[0].0 - 1.0).abs() < 1e-4, "{lambda} vs {}", modes[0].0);
    let free = s.model.free_range();
    for integrator in [Integrator::Bdf2, Integrator::Newmark] {
        for (lambda, mode) in &modes {
            let period = 2.0 * std::f64::consts::PI / lambda.sqrt();
            let dt = period / 200.0;
            let mut d = displaced(&s, &st, mode, 1e-5);
            let mass = s.mass_free().to_vec();
            let proj = |q: &[f64]| -> f64 {
                (0..mode.len())
                    .map(|k| (q[free.start + k] - st.q[free.start + k]) * mass[k] * mode[k])
                    .sum()
            };
            let mut dy = Dynamics::new(integrator, SimConfig::default_config().damping);
            dy.damping.drag = 0.0;
            let mut last = proj(&d.rod.q);
            let mut crossings = Vec::new();
            for _ in 0..1100 {
                dy.step(&mut s, &mut d, st.stage, dt).unwrap();
                let p = proj(&d.rod.q);
                if last < 0.0 && p >= 0.0 {
                    crossings.push(d.time - dt * p / (p - last));
                }
                last = p;
            }
            let n = crossings.len();
            assert!(n >= 5, "{integrator:?}: {n} crossings");
            let measured = (crossings[n - 1] - crossings[0]) / (n - 1) as f64;
            assert!(
                (measured / period - 1.0).abs() < 0.01,
                "{integrator:?}: period {measured} vs {period}"
            );
        }
    }
}

#[test]
fn energy_over_ten_thousand_steps() {
    // Lowest mode, amplitude 1e-4, dt = T/100 (omega dt = 0.063), 1e4 steps (100 periods),
    // no damping.
    let (_, mut s, mut st) = twisted(50);
    let (lambda, mode) = s.lowest_mode(&mut st);
    let h = 2.0 * std::f64::consts::PI / 100.0;
    let dt = h / lambda.sqrt();
    let e_eq = {
        s.evaluate(&mut st, Level::Energy);
        s.eval.energy.total()
    };
    let run = |s: &mut Solver, integrator: Integrator, dt: f64, steps: usize| -> (f64, f64) {
        let mut d = displaced(s, &st, &mode, 1e-4);
        let e0 = total_energy(s, &mut d) - e_eq;
        let mut dy = Dynamics::new(integrator, SimConfig::default_config().damping);
        dy.damping.drag = 0.0;
        let mut worst = 0.0f64;
        for _ in 0..steps {
            dy.step(s, &mut d, st.stage, dt).unwrap();
            worst = worst.max(((total_energy(s, &mut d) - e_eq) / e0 - 1.0).abs());
        }
        (worst, (total_energy(s, &mut d) - e_eq) / e0)
    };
    // Symplectic Euler below its limit (dt = 0.9 l/v_s, 1e4 steps): a bounded oscillation
    // of the energy, O(omega_max dt) on the stiff modes' share; measured 2e-4.
    let l_over_vs = s.model.rest_length / s.model.ribbon.sound_speed();
    let (worst, _) = run(&mut s, Integrator::Symplectic, 0.9 * l_over_vs, 10_000);
    assert!(worst < 2e-3, "symplectic energy error {worst}");
    // BDF2: each step multiplies the mode's energy by 1 - (omega dt)⁴/2, so after n steps
    // it is exp(-n (omega dt)⁴ / 2) = 0.925 here (measured 0.919); within a tenth of the
    // loss. That is its only drift: the energy never grows.
    let (_, ratio) = run(&mut s, Integrator::Bdf2, dt, 10_000);
    let predicted = (-1e4 * h.powi(4) / 2.0).exp();
    assert!(
        ((1.0 - ratio) / (1.0 - predicted) - 1.0).abs() < 0.15,
        "BDF2 {ratio} vs {predicted}"
    );
    // Newmark: no numerical damping; the drift left is the nonlinearity (measured 0.3 %).
    let (worst, _) = run(&mut s, Integrator::Newmark, dt, 10_000);
    assert!(worst < 1e-2, "Newmark energy error {worst}");
    // Implicit Euler dissipates: per step the energy falls by 1/(1 + (omega dt)²), so after
    // one period (100 steps) to 0.675; the 1e4 steps leave nothing.
    let (_, ratio) = run(&mut s, Integrator::ImplicitEuler, dt, 100);
    let predicted = (1.0 + h * h).powi(-100);
    assert!(
        (ratio / predicted - 1.0).abs() < 0.05,
        "implicit Euler {ratio} vs {predicted}"
    );
}

#[test]
fn explicit_integrator_is_stable_below_its_limit_and_detected_above() {
    // The axial wave sets the limit: dt_c = l / v_s (the lumped chain's 2/omega_max);
    // the bending estimate l² sqrt(rho h w / A2) is 100 times larger. Measured: stable at
    // 1.0 l/v_s, unstable and detected at 1.1 l/v_s: docs/dynamics.md's bracket, tested as it
    // says (the lumped chain's exact limit, 2/omega_max, lies between).
    let (cfg, mut s, mut st) = twisted(50);
    let (_, mode) = s.lowest_mode(&mut st);
    let l = s.model.rest_length;
    let axial = l / cfg.ribbon.sound_speed();
    let bending = l * l * (cfg.ribbon.density * cfg.ribbon.area() / s.model.a2).sqrt();
    assert!(bending > 50.0 * axial);
    for (factor, stable) in [(1.0, true), (1.1, false), (3.0, false)] {
        let mut d = displaced(&s, &st, &mode, 1e-3);
        let mut dy = Dynamics::new(Integrator::Symplectic, cfg.damping);
        let mut outcome = Ok(());
        for _ in 0..20_000 {
            match dy.step(&mut s, &mut d, st.stage, factor * axial) {
                Ok(_) => {}
                Err(e) => {
                    outcome = Err(e);
                    break;
                }
            }
            assert!(d.rod.q.iter().chain(&d.v).all(|x| x.is_finite()));
        }
        match (stable, outcome) {
            (true, Ok(())) => {}
            (false, Err(DynamicsError::Unstable { .. })) => {}
            (s, o) => panic!("dt = {factor} l/v_s: expected stable = {s}, got {o:?}"),
        }
    }
}

/// A stage motion: from `from` to `to` (deg) over `ramp` seconds, then held for `hold`.
#[derive(Clone, Copy)]
struct Ramp {
    from: f64,
    to: f64,
    ramp: f64,
    hold: f64,
}

/// Runs `integrator` at `dt` from `start` along `ramp`; checks every step is finite and the
/// total energy stays below the initial energy plus the stages' work (with a 1 %
/// allowance for the energy the work estimate misses).
fn bounded_run(s: &mut Solver, start: &RodState, integrator: Integrator, dt: f64, ramp: &Ramp) -> DynState {
    let Ramp { from, to, ramp, hold } = *ramp;
    let mut d = DynState::at_rest(start.clone(), 0.0);
    let mut dy = Dynamics::new(integrator, SimConfig::default_config().damping);
    let e0 = total_energy(s, &mut d);
    let mut work = 0.0;
    let steps = ((ramp + hold) / dt).ceil() as usize;
    for k in 1..=steps {
        let t = k as f64 * dt;
        let phi = (from + (to - from) * (t / ramp).min(1.0)).to_radians();
        s.evaluate(&mut d.rod, Level::Gradient);
        let [il, ir] = s.model.clamp_theta_indices();
        work += -s.eval.grad[il] * (phi - d.rod.stage[0]) - s.eval.grad[ir] * (phi - d.rod.stage[1]);
        dy.step(s, &mut d, [phi, phi], dt)
            .unwrap_or_else(|e| panic!("{integrator:?} at t = {t}: {e}"));
        assert!(d.rod.q.iter().chain(&d.v).all(|x| x.is_finite()));
        let e = total_energy(s, &mut d);
        assert!(
            e <= e0 + work + 0.01 * e0.abs(),
            "{integrator:?} t = {t}: energy {e} > {e0} + {work}"
        );
    }
    d
}

#[test]
fn implicit_integrators_stay_bounded_at_a_fifth_of_t_b_through_a_snap() {
    // Thin ribbon (w/h = 40, A1/A2 = 1600): from just before the fold, the stages go 2 deg
    // past it in one t_b and hold for 30 t_b, at dt = t_b/5. Nearly square (w/h = 1.05):
    // the same through its continuous flip at 90 deg.
    for (w_over_h, phi0) in [(40.0f64, 118.5f64), (1.05, 80.0)] {
        let cfg = kirchhoff(|c| c.ribbon.width = w_over_h * c.ribbon.thickness);
        let t_b = cfg.ribbon.bending_time();
        let mut s = solver(&cfg);
        let mut st = s.model.base_state();
        s.newton(&mut st).unwrap();
        let mut cont = ribbon_actuator::solver::continuation::Continuation::new(&mut s, &mut st, Default::default());
        cont.advance(&mut st, [1.0, 1.0], phi0.to_radians()).unwrap();
        let to = if w_over_h > 10.0 { 121.0 } else { 100.0 };
        for integrator in [Integrator::ImplicitEuler, Integrator::Bdf2] {
            let ramp = Ramp {
                from: phi0,
                to,
                ramp: t_b,
                hold: 30.0 * t_b,
            };
            let d = bounded_run(&mut s, &st, integrator, t_b / 5.0, &ramp);
            if w_over_h > 10.0 {
                // It snapped: the midpoint's width direction is reversed.
                let obs = s.observe(&mut d.rod.clone());
                assert!(
                    obs.flip_indicator < 0.0,
                    "{integrator:?}: not flipped ({})",
                    obs.flip_indicator
                );
            }
        }
    }
}

#[test]
fn snap_time_scales_with_the_bending_time() {
    // Steel, w = 8 mm, R in {65, 108, 178} mm, h in {0.2, 0.4} mm: t_b = R²/(h v_s) spans
    // 11x. Each starts at rest at its own last stable state before the fold, with the
    // stages moved 0.2 deg past the fold, undamped, BDF2 at dt = t_b/50; the snap time is
    // the time until the midpoint's width direction passes through the plane. Its ratio
    // to t_b must agree within docs/dynamics.md's 2 % across the six (measured 12.50-12.70 t_b:
    // 1.6 %, the thicker ribbons 1.4 % faster, their twist-to-bend ratio being different),
    // and lie in docs/dynamics.md's 12.5-12.7 t_b (detected at the step after the passage: t_b/50,
    // 0.16 %, late at most). A time scale off by any other combination of R, h and E than
    // R²/(h v_s) spreads the six by their 11x.
    let mut ratios = Vec::new();
    for r in [0.065, 0.108, 0.178] {
        for h in [0.2e-3, 0.4e-3] {
            let cfg = kirchhoff(|c| {
                c.ribbon.arch_radius = r;
                c.ribbon.thickness = h;
                c.damping.drag = 0.0;
            });
            let res = run_sweep(&cfg, 125.0);
            let jump = &res.snaps[0].jump;
            let t_b = cfg.ribbon.bending_time();
            let mut s = solver(&cfg);
            let mut d = DynState::at_rest(jump.state_before.clone(), 0.0);
            let phi = jump.stage_at_fold[0] + 0.2f64.to_radians();
            let mut dy = Dynamics::new(Integrator::Bdf2, cfg.damping);
            let dt = t_b / 50.0;
            let mut passed = None;
            for _ in 0..5000 {
                dy.step(&mut s, &mut d, [phi, phi], dt).unwrap();
                if s.observe(&mut d.rod.clone()).flip_indicator < 0.0 {
                    passed = Some(d.time);
                    break;
                }
            }
            let t = passed.unwrap_or_else(|| panic!("R {r} h {h}: no flip in 100 t_b"));
            ratios.push(t / t_b);
        }
    }
    let lo = ratios.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = ratios.iter().cloned().fold(0.0, f64::max);
    eprintln!("snap time / t_b: {ratios:?}");
    assert!(hi / lo < 1.02, "snap time / t_b: {ratios:?}");
    assert!(lo > 12.5 - 0.03 && hi < 12.7 + 0.03, "snap time / t_b: {ratios:?}");
}

#[test]
fn drag_and_kelvin_voigt_dissipate_at_their_modal_rates() {
    // For a mode v oscillating at omega, the dissipation -qdot·D qdot averages to
    // -kappa <2 KE> = -kappa E with kappa = vᵀ D v / vᵀ M v, so E(t) = E0 exp(-kappa t).
    // Drag: D = gamma l on the positions; Kelvin–Voigt: D = eta G with G the Gauss–Newton
    // stiffness (≈ the Hessian for this mode). BDF2 at T/100 adds its own (omega dt)⁴/2
    // per step (0.4 % over the 5 periods run here). Bound: 5 % of the predicted loss.
    let (cfg, mut s, mut st) = twisted(30);
    let (lambda, mode) = s.lowest_mode(&mut st);
    let period = 2.0 * std::f64::consts::PI / lambda.sqrt();
    let dt = period / 100.0;
    let free = s.model.free_range();
    let mass = s.mass_free().to_vec();
    let vmv: f64 = mode.iter().zip(&mass).map(|(v, m)| v * v * m).sum();
    let e_eq = {
        s.evaluate(&mut st, Level::Energy);
        s.eval.energy.total()
    };
    // G along the mode, from the viscous matrix with eta = 1.
    let mut g = ribbon_actuator::linalg::BandMatrix::zeros(s.model.dofs(), 10);
    let mut kin = Default::default();
    ribbon_actuator::rod::energy::viscous_matrix(&s.model, &st, &st.q, 1.0, &mut kin, &mut g);
    let mut full = vec![0.0; s.model.dofs()];
    full[free.clone()].copy_from_slice(&mode);
    let mut gv = vec![0.0; full.len()];
    g.mul_vec(&full, &mut gv);
    let vgv: f64 = full.iter().zip(&gv).map(|(a, b)| a * b).sum();
    let vdv_drag: f64 = free
        .clone()
        .enumerate()
        .filter(|(_, f)| f % 4 != 3)
        .map(|(k, _)| mode[k] * mode[k] * s.model.rest_length)
        .sum();
    for (drag, eta) in [(0.1, 0.0), (0.0, 1e-4)] {
        let kappa = (drag * vdv_drag + eta * vgv) / vmv;
        let mut damping = cfg.damping;
        damping.drag = drag;
        damping.kelvin_voigt = eta;
        let mut d = displaced(&s, &st, &mode, 1e-5);
        let e0 = total_energy(&mut s, &mut d) - e_eq;
        let mut dy = Dynamics::new(Integrator::Bdf2, damping);
        for _ in 0..500 {
            dy.step(&mut s, &mut d, st.stage, dt).unwrap();
        }
        let ratio = (total_energy(&mut s, &mut d) - e_eq) / e0;
        let h = 2.0 * std::f64::consts::PI / 100.0;
        let predicted = (-kappa * 500.0 * dt - 500.0 * h.powi(4) / 2.0).exp();
        assert!(predicted < 0.9, "the test must see real damping ({predicted})");
        assert!(
            ((1.0 - ratio) / (1.0 - predicted) - 1.0).abs() < 0.05,
            "drag {drag} eta {eta}: {ratio} vs {predicted}"
        );
    }
}

/// The actual local error of each of `steps` accepted adaptive BDF2 steps from `d` (stages
/// held at `stage`), over the tolerance: each step's end state against a reference from the
/// same start over the same interval, 256 Newmark steps (second order from its first step,
/// with the start's acceleration; its error over the interval is about 256⁻² of one
/// step's, far below the tolerance).
fn local_error_ratios(s: &mut Solver, mut d: DynState, stage: [f64; 2], tolerance: f64, steps: usize) -> Vec<f64> {
    use ribbon_actuator::dynamics::{StagePath, StepControl, error_norm};
    let control = StepControl {
        adaptive: true,
        tolerance,
        max_dt: 2e-3,
    };
    let mut dy = Dynamics::with_control(Integrator::Bdf2, SimConfig::default_config().damping, control);
    dy.damping.drag = 0.1;
    let mut fine = Dynamics::new(Integrator::Newmark, dy.damping);
    let free = s.model.free_range();
    let path = StagePath {
        t0: 0.0,
        t1: 1.0,
        from: stage,
        to: stage,
    };
    let mut ratios = Vec::new();
    for _ in 0..steps {
        let start = d.clone();
        let stats = dy.advance_adaptive(s, &mut d, &path, 1.0).unwrap();
        // The first steps of a motion start BDF2 at first order from rest: judged too.
        let mut r = start;
        r.previous = None;
        for _ in 0..256 {
            fine.step(s, &mut r, stage, stats.dt / 256.0).unwrap();
        }
        let e: Vec<f64> = free.clone().map(|k| d.rod.q[k] - r.rod.q[k]).collect();
        ratios.push(error_norm(&s.model, &e) / tolerance);
    }
    ratios
}

#[test]
fn adaptive_steps_keep_their_local_error_within_the_tolerance() {
    // Two scenes where a step-size controller is tested: the lowest mode ringing at an
    // amplitude of 1e-2 R (smooth: the steps grow to the largest the error allows), and
    // the snap (from the last stable state at the fold, the stages 0.2 deg past it: the
    // motion grows from rest, accelerates through the flip and swings). The controller
    // accepts a step whose estimated error is below the tolerance; the estimate is the
    // leading term of the error, so the actual error may exceed it by the next order's
    // share: at most 2x the tolerance (measured 1.4-1.7), and the median inside it. An
    // error constant a third of the right one fails this (measured 5x), and so does a first
    // step from a displaced state without its consistent acceleration (8.7x).
    let (_, mut s, mut st) = twisted(50);
    let (_, mode) = s.lowest_mode(&mut st);
    for tolerance in [1e-5, 1e-6] {
        let d = displaced(&s, &st, &mode, 1e-2);
        let ratios = local_error_ratios(&mut s, d, st.stage, tolerance, 60);
        let worst = ratios.iter().cloned().fold(0.0, f64::max);
        let mut sorted = ratios.clone();
        sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
        eprintln!(
            "ringing, tolerance {tolerance:e}: worst {worst:.2}, median {:.2}",
            sorted[30]
        );
        assert!(worst < 2.0, "ringing, tolerance {tolerance:e}: {ratios:?}");
        assert!(sorted[30] < 1.0, "ringing, tolerance {tolerance:e}: {ratios:?}");
    }
    let cfg = kirchhoff(|c| c.damping.drag = 0.1);
    let res = run_sweep(&cfg, 125.0);
    let jump = &res.snaps[0].jump;
    let mut s = solver(&cfg);
    let phi = jump.stage_at_fold[0] + 0.2f64.to_radians();
    let d = DynState::at_rest(jump.state_before.clone(), 0.0);
    let ratios = local_error_ratios(&mut s, d, [phi, phi], 1e-5, 400);
    let worst = ratios.iter().cloned().fold(0.0, f64::max);
    let mut sorted = ratios.clone();
    sorted.sort_by(|a, b| a.partial_cmp(b).unwrap());
    eprintln!("snap: worst {worst:.2}, median {:.2}", sorted[200]);
    assert!(worst < 2.0, "snap: {ratios:?}");
    assert!(sorted[200] < 1.0, "snap: {ratios:?}");
}

#[test]
fn variable_step_bdf2_is_second_order_with_changing_steps() {
    // The lowest mode ringing at 1e-4 R, undamped, over one period with steps alternating
    // between h and h/2 (step ratios 2 and 1/2, the controller's largest growth): the error
    // at the end against a run at T/3200 falls by 4 when h halves if the variable-step
    // coefficients are right; with constant-step coefficients at changing steps the method is
    // first order at best (a factor 2). 3 separates the two.
    let (_, mut s, mut st) = twisted(20);
    let (lambda, mode) = s.lowest_mode(&mut st);
    let period = 2.0 * std::f64::consts::PI / lambda.sqrt();
    let free = s.model.free_range();
    let end = |s: &mut Solver, steps: usize, alternate: bool| -> Vec<f64> {
        let mut d = displaced(s, &st, &mode, 1e-4);
        let mut dy = Dynamics::new(Integrator::Bdf2, SimConfig::default_config().damping);
        dy.damping.drag = 0.0;
        // steps / 2 pairs of (h, h/2) cover the period: h = T / (0.75 steps).
        let h = period / (0.75 * steps as f64);
        let mut t = 0.0;
        let mut k = 0;
        while t < period - 1e-12 * period {
            let dt = if alternate && k % 2 == 1 {
                0.5 * h
            } else if alternate {
                h
            } else {
                period / steps as f64
            };
            let dt = dt.min(period - t);
            dy.step(s, &mut d, st.stage, dt).unwrap();
            t += dt;
            k += 1;
        }
        free.clone().map(|f| d.rod.q[f]).collect()
    };
    let reference = end(&mut s, 3200, false);
    let error = |q: &[f64]| q.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let coarse = error(&end(&mut s, 100, true));
    let fine = error(&end(&mut s, 200, true));
    eprintln!(
        "alternating steps: error {coarse:.3e} -> {fine:.3e}, ratio {:.2}",
        coarse / fine
    );
    assert!(coarse / fine > 3.0, "error {coarse:.3e} -> {fine:.3e}");
}

#[test]
fn an_adaptive_snap_keeps_its_transit_time_and_its_swing_to_the_readmes_precision() {
    // docs/dynamics.md's snap table (`examples/adaptive_snap.rs`, N = 50): BDF2 from 0.5 deg below
    // the fold, the stages sent 0.3 deg past it; the transit (onset to the midpoint's passage,
    // interpolated between steps) against fixed steps of t_b/160 (whose transit agrees with
    // t_b/320's to 1e-5 relative). docs/dynamics.md says within 1 % at every tolerance: measured -0.013 % at the
    // default 1e-4 (+0.5 % before the reuse backoff and the defect predictor) and -0.03 % at
    // 1e-6, so the bounds are 1 % and 0.1 %; a wrong error
    // constant or a step allowed to grow through the departure from the fold shows here.
    // The swing: y0 over the ten t_b after each run's own passage, against the reference's
    // (t_b/160 and t_b/320 agree to 6e-5 R there), within the 1e-3 R at tolerance
    // 1e-6 (measured 3.1e-4 R; 4.0e-3 R at 1e-5 and 1.9e-2 R at the default 1e-4 fail it,
    // as docs/dynamics.md says).
    use ribbon_actuator::dynamics::hybrid::Simulation;
    use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
    use ribbon_actuator::study::trace_y0;
    let base = kirchhoff(|c| c.damping.drag = 0.1);
    let t_b = base.ribbon.bending_time();
    let mut s = solver(&base);
    let fold = run_sweep(&base, 180.0).phi_star.unwrap();
    let mut start = s.model.base_state();
    s.newton(&mut start).unwrap();
    Continuation::new(&mut s, &mut start, ContinuationOptions::default())
        .advance(&mut start, [1.0, 1.0], fold - 0.5f64.to_radians())
        .unwrap();
    // The transit (s), the passage (t_b) and y0 (R, with its rate per t_b, every t_b / 5).
    let run = |adaptive: bool, dt: f64, tolerance: f64| {
        let mut cfg = base.clone();
        cfg.integrator = "bdf2".parse().unwrap();
        (cfg.adaptive, cfg.dt, cfg.tolerance) = (adaptive, dt, tolerance);
        let mut sim = Simulation::from_equilibrium(&cfg, start.clone()).unwrap();
        sim.command([fold + 0.3f64.to_radians(); 2]).unwrap();
        let y0 = trace_y0(&mut sim, t_b / 5.0, 25.0 * t_b).unwrap();
        sim.finish();
        let event = &sim.events[0];
        let transit = event.transit_time.expect("the passage within 25 t_b");
        (transit, (event.time + transit) / t_b, y0)
    };
    let (reference, passage, y0) = run(false, t_b / 160.0, 1e-4);
    let default = SimConfig::default_config();
    for (tolerance, bound) in [(default.tolerance, 1e-2), (1e-6, 1e-3)] {
        let (t, p, trace) = run(true, default.dt, tolerance);
        let error = t / reference - 1.0;
        let swing = trace.largest_difference_after(p, &y0, passage, 10.0, 40);
        eprintln!("tolerance {tolerance:e}: transit error {error:+.4e}, swing error {swing:.3e} R");
        assert!(error.abs() < bound, "tolerance {tolerance:e}: {t} vs {reference}");
        if tolerance == 1e-6 {
            assert!(swing < 1e-3, "tolerance 1e-6: swing error {swing:e} R");
        }
    }
}

#[test]
fn the_traced_rate_of_y0_is_the_derivative_of_its_values() {
    // `study::trace_y0` samples `y0 / R` and its rate per `t_b` from the velocities, and the
    // Hermite interpolation of the swing's comparison above reads both; the comparison of
    // two traces sampled at nearly the same phase cannot see a wrong rate, so it is held
    // here, through a snap's transit, against the central difference of the values. Fixed
    // BDF2 steps of t_b/400 and samples every t_b/40: the difference's own error, from the
    // higher modes the snap sets ringing (`(w h)²/6` of their share, `w` up to some 30/t_b)
    // and the small jumps of a settling ribbon onto its equilibrium, reaches 6.5e-4 of the
    // peak rate (at samples every t_b/80, 1.9e-3: it is not the difference's truncation),
    // so the bound is 1e-2 of the peak; a rate off by any factor beyond 1 % fails it.
    use ribbon_actuator::dynamics::hybrid::Simulation;
    use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
    use ribbon_actuator::study::trace_y0;
    let mut cfg = kirchhoff(|c| c.damping.drag = 0.1);
    let t_b = cfg.ribbon.bending_time();
    let fold = run_sweep(&cfg, 180.0).phi_star.unwrap();
    let mut s = solver(&cfg);
    let mut start = s.model.base_state();
    s.newton(&mut start).unwrap();
    Continuation::new(&mut s, &mut start, ContinuationOptions::default())
        .advance(&mut start, [1.0, 1.0], fold - 0.5f64.to_radians())
        .unwrap();
    cfg.integrator = "bdf2".parse().unwrap();
    (cfg.adaptive, cfg.dt) = (false, t_b / 400.0);
    let mut sim = Simulation::from_equilibrium(&cfg, start).unwrap();
    sim.command([fold + 0.3f64.to_radians(); 2]).unwrap();
    let h = 1.0 / 40.0;
    let trace = trace_y0(&mut sim, h * t_b, 25.0 * t_b).unwrap();
    let s = &trace.samples;
    let peak = s.iter().map(|p| p.2.abs()).fold(0.0, f64::max);
    assert!(peak > 0.1, "no transit in the trace: peak rate {peak} R/t_b");
    let worst = (1..s.len() - 1)
        .map(|k| {
            let dt = s[k + 1].0 - s[k - 1].0;
            (s[k].2 - (s[k + 1].1 - s[k - 1].1) / dt).abs()
        })
        .fold(0.0, f64::max);
    eprintln!("peak rate {peak:.3} R/t_b, worst difference {worst:.2e}");
    assert!(
        worst < 1e-2 * peak,
        "rate against the difference: {worst} of a peak {peak}"
    );
}

#[test]
fn the_explicit_integrator_keeps_its_fixed_step_with_adaptive_control_on() {
    // docs/dynamics.md: adaptive steps are for the implicit integrators; the symplectic one keeps
    // its fixed step, bound by its stability limit (an error controller would lengthen it
    // past the limit). With `adaptive` on and the explicit integrator, `advance_adaptive`
    // takes exactly one step of `dt` per call: the same steps as with adaptive control off,
    // to the bit.
    use ribbon_actuator::dynamics::{StagePath, StepControl};
    let (cfg, mut s, mut st) = twisted(20);
    let (_, mode) = s.lowest_mode(&mut st);
    let dt = 0.9 * s.model.rest_length / cfg.ribbon.sound_speed();
    let control = |adaptive| StepControl {
        adaptive,
        tolerance: 1e-4,
        max_dt: dt,
    };
    let path = StagePath {
        t0: 0.0,
        t1: 1.0,
        from: st.stage,
        to: st.stage,
    };
    let mut runs = Vec::new();
    for adaptive in [true, false] {
        let mut dy = Dynamics::with_control(Integrator::Symplectic, cfg.damping, control(adaptive));
        assert!(!dy.adaptive());
        let mut d = displaced(&s, &st, &mode, 1e-3);
        let mut steps = Vec::new();
        for _ in 0..200 {
            steps.push(dy.advance_adaptive(&mut s, &mut d, &path, 1.0).unwrap().dt);
        }
        assert!(steps.iter().all(|&h| h == dt), "steps {:?}", &steps[..5]);
        runs.push(d.rod.q);
    }
    assert_eq!(runs[0], runs[1]);
}

#[test]
fn the_clamped_twists_move_with_the_stages() {
    // theta = -phi at each clamp (docs/conventions.md), so the clamped twist rates are minus the stage
    // speeds: after adaptive BDF2 steps along a linear stage path, the state's velocities of
    // the two clamped twists are -dphi/dt of each stage, to round-off (1e-9 relative).
    use ribbon_actuator::dynamics::{StagePath, StepControl};
    let (cfg, mut s, st) = twisted(20);
    let control = StepControl {
        adaptive: true,
        tolerance: 1e-4,
        max_dt: 2e-3,
    };
    let mut dy = Dynamics::with_control(Integrator::Bdf2, cfg.damping, control);
    let mut d = DynState::at_rest(st.clone(), 0.0);
    let (t1, turn) = (0.02, [0.01, -0.02]);
    let path = StagePath {
        t0: 0.0,
        t1,
        from: st.stage,
        to: [st.stage[0] + turn[0], st.stage[1] + turn[1]],
    };
    while d.time < 0.5 * t1 {
        dy.advance_adaptive(&mut s, &mut d, &path, 0.5 * t1).unwrap();
    }
    let [il, ir] = s.model.clamp_theta_indices();
    for (k, i) in [il, ir].into_iter().enumerate() {
        let rate = turn[k] / t1;
        assert!(
            (d.v[i] + rate).abs() < 1e-9 * rate.abs(),
            "clamp {k}: {} vs {}",
            d.v[i],
            -rate
        );
    }
}
