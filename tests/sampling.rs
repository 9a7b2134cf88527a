//! The sweep's samples inside its long continuation steps (from the branch's cubic, with the
//! observables from cubics of their own) against the same sweep with every sample solved
//! (`max_step` = the sampling step, each sample a continuation step's end): on the default,
//! wide and elastomer ribbons along the paper's protocol, and on one stage alone.
//!
//! Tolerances: the README's precision of a sample, 1e-6 R in `y0` and 1e-6 of the path's
//! largest value in the stage torques, the stage forces and the energies (the solved samples
//! themselves lie within the solver's tolerance, 1e-9, of their equilibria; the step control
//! keeps the cubic's midpoint within 1e-7, and the observables measured within 1.6e-7). The
//! lowest eigenvalue within 1e-2 relative: the estimate itself (a block inverse iteration that
//! stops when its value changes by less than 1e-6 an iteration) depends on its warm start where
//! the two lowest modes lie close: the solved samples' spread by 1.3e-3 around 80 deg, and a
//! step's end reached by a 2 deg step was 5.1e-3 above the solved sample at 180 deg (the
//! interpolated values, the quadratic through three such estimates or solved where the lowest
//! mode changes within the step, add less). The same snaps, of the same kinds, `phi*` within
//! 1e-6 deg (both locate the fold to 0.01 deg by the same steps near it).

mod common;

use ribbon_actuator::Real;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::solver::sweep::{SweepOptions, SweepResult, sweep};

fn both(cfg: &SimConfig, to_deg: Real, direction: [Real; 2]) -> (SweepResult, SweepResult) {
    let options = SweepOptions {
        to: to_deg.to_radians(),
        direction,
        ..SweepOptions::default()
    };
    let stepped = SweepOptions {
        max_step: options.step,
        ..options
    };
    let mut s = common::solver(cfg);
    let interpolated = sweep(&mut s, options, |_| {}).expect("the sweep succeeds");
    let mut s = common::solver(cfg);
    let solved = sweep(&mut s, stepped, |_| {}).expect("the sweep succeeds");
    (interpolated, solved)
}

/// `most`: whether most samples must come from the cubics, three in five (on the paper's
/// protocol 66-70 % do, and 70 % with the left stage alone; a wide ribbon turned at one stage
/// snaps every few degrees past 45 deg, and 30 % do).
fn check(name: &str, cfg: &SimConfig, to_deg: Real, direction: [Real; 2], most: bool) {
    let (a, b) = both(cfg, to_deg, direction);
    assert_eq!(b.work.interpolated, 0, "{name}");
    assert!(
        !most || a.work.interpolated * 5 > 3 * a.samples.len(),
        "{name}: only {:?} of {}",
        a.work,
        a.samples.len()
    );
    eprintln!("{name}: {:?}", a.work);
    assert_eq!(a.samples.len(), b.samples.len(), "{name}");
    let r = cfg.ribbon.arch_radius;
    let largest = |f: &dyn Fn(&ribbon_actuator::solver::sweep::Sample) -> Real| {
        b.samples.iter().map(|s| f(s).abs()).fold(0.0, Real::max)
    };
    let torque = largest(&|s| s.obs.stage_torque[0].abs().max(s.obs.stage_torque[1].abs()));
    let force = largest(&|s| {
        s.obs
            .wrench
            .iter()
            .flat_map(|w| w.force)
            .fold(0.0, |m: Real, f| m.max(f.abs()))
    });
    let energy = largest(&|s| s.obs.energy.total());
    for (x, y) in a.samples.iter().zip(&b.samples) {
        let at = format!("{name} at {:.2} deg", x.phi.to_degrees());
        assert!((x.phi - y.phi).abs() < 1e-12, "{at}");
        assert!(
            (x.obs.y0 - y.obs.y0).abs() < 1e-6 * r,
            "{at}: y0 {} vs {}",
            x.obs.y0,
            y.obs.y0
        );
        for i in 0..2 {
            let d = (x.obs.stage_torque[i] - y.obs.stage_torque[i]).abs();
            assert!(d < 1e-6 * torque, "{at}: torque {i} off by {:.2e}", d / torque);
            for c in 0..3 {
                let d = (x.obs.wrench[i].force[c] - y.obs.wrench[i].force[c]).abs();
                assert!(d < 1e-6 * force, "{at}: force {i}.{c} off by {:.2e}", d / force);
            }
        }
        let d = (x.obs.energy.total() - y.obs.energy.total()).abs();
        assert!(d < 1e-6 * energy, "{at}: energy off by {:.2e}", d / energy);
        let d = (x.lowest_eigenvalue / y.lowest_eigenvalue - 1.0).abs();
        assert!(d < 1e-2, "{at}: lowest eigenvalue off by {d:.2e}");
        assert_eq!(x.negative_eigenvalues, y.negative_eigenvalues, "{at}");
        assert_eq!(x.shape.m_shape, y.shape.m_shape, "{at}");
        assert_eq!(x.obs.flip_indicator.signum(), y.obs.flip_indicator.signum(), "{at}");
    }
    let kinds = |r: &SweepResult| r.snaps.iter().map(|s| s.kind).collect::<Vec<_>>();
    assert_eq!(kinds(&a), kinds(&b), "{name}");
    assert_eq!(a.transition, b.transition, "{name}");
    match (a.phi_star, b.phi_star) {
        (Some(x), Some(y)) => assert!((x - y).abs().to_degrees() < 1e-6, "{name}: phi* {x} vs {y}"),
        (x, y) => assert_eq!(x.is_some(), y.is_some(), "{name}"),
    }
}

#[test]
fn interpolated_samples_match_solved_ones_on_the_papers_protocol() {
    for name in ["default.yaml", "wide.yaml", "elastomer.yaml"] {
        check(name, &common::config_file(name), 180.0, [1.0, 1.0], true);
    }
}

#[test]
fn interpolated_samples_match_solved_ones_with_one_stage_alone() {
    check(
        "default.yaml, left stage",
        &common::config_file("default.yaml"),
        260.0,
        [1.0, 0.0],
        true,
    );
    check(
        "wide.yaml, right stage",
        &common::config_file("wide.yaml"),
        240.0,
        [0.0, 1.0],
        false,
    );
}

#[test]
fn interpolated_samples_match_solved_ones_at_n_100() {
    let mut cfg = common::config_file("default.yaml");
    cfg.segments = 100;
    check("default.yaml, N = 100", &cfg, 180.0, [1.0, 1.0], true);
}
