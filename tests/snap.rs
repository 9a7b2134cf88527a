//! The snap of the paper's protocol: phi*, its independence of R, E and N, the continuous
//! transition of a nearly square section, the inside-out arch at 180 deg, mirror symmetry,
//! the branch past the flip as the base branch mirrored, and the clamps' global balance.

mod common;

use common::{kirchhoff, run_sweep, solver};
use ribbon_actuator::observe::observe;
use ribbon_actuator::rod::energy::Level;
use ribbon_actuator::solver::continuation::{Continuation, ContinuationOptions};
use ribbon_actuator::solver::sweep::{SweepOptions, Transition, is_flip, sweep};

/// phi* (deg) of a thin (w/h = 40) Kirchhoff ribbon, swept to 125 deg (past the snap).
fn thin_phi_star(f: impl FnOnce(&mut ribbon_actuator::config::SimConfig)) -> f64 {
    let cfg = kirchhoff(f);
    let res = run_sweep(&cfg, 125.0);
    assert_eq!(res.transition, Transition::Flip, "{cfg:?}");
    let snap = &res.snaps[0].jump;
    assert!(is_flip(snap));
    // A snap, not a continuous passage: the energy drops by a finite amount and the
    // ribbon moves by a finite distance at one angle.
    let released = snap.before.energy.elastic() - snap.after.energy.elastic();
    assert!(released > 0.1 * snap.before.energy.elastic(), "released {released}");
    assert!(snap.displacement > 0.1, "displacement {}", snap.displacement);
    // The fold: the lowest eigenvalue has gone (nearly) to zero just before it.
    assert!(snap.lowest_eigenvalue_before < 0.02 * res.samples[0].lowest_eigenvalue);
    res.phi_star.unwrap().to_degrees()
}

#[test]
fn thin_ribbon_snaps_near_115_deg_independent_of_r_e_and_n() {
    let base = thin_phi_star(|_| {});
    // The paper's 115 deg includes its in-plane stretching term; the Kirchhoff rod alone
    // (measured: 119.06 deg at N = 50, 118.73 extrapolated) lies within the 5 deg.
    assert!((base - 115.0).abs() < 5.0, "phi* = {base}");
    // R changes only the (huge) axial stiffness relative to bending, a share of order
    // (h/R)²: measured 1.2e-5 and -3.0e-5 deg at R = 65 and 178 mm. E scales every term
    // alike: measured 3e-9 deg (round-off and the solver tolerance). docs/results.md's 1e-4 deg
    // holds both; a length or modulus entering a term wrongly moves phi* by degrees.
    for r in [0.065, 0.178] {
        let p = thin_phi_star(|c| c.ribbon.arch_radius = r);
        assert!((p - base).abs() < 1e-4, "R = {r}: {p} vs {base}");
    }
    let p = thin_phi_star(|c| c.ribbon.young_modulus = 70e9);
    assert!((p - base).abs() < 1e-4, "E: {p} vs {base}");
    // Converged as N⁻² (docs/results.md): with N = 25, 50, 100 the successive differences fall by
    // 4 when N doubles, within 20 % (the next order, N⁻⁴, and the fold's 0.01 deg location
    // at N = 100, 0.04 of the last difference; measured 3.88), and N = 50 lies 0.25 deg from
    // N = 100.
    let p25 = thin_phi_star(|c| c.segments = 25);
    let p = thin_phi_star(|c| c.segments = 100);
    let ratio = (p25 - base) / (base - p);
    eprintln!("phi* at N = 25, 50, 100: {p25:.4}, {base:.4}, {p:.4}; ratio {ratio:.3}");
    assert!((ratio - 4.0).abs() < 0.8, "differences {} and {}", p25 - base, base - p);
    assert!((p - base).abs() < 0.3, "N = 100: {p} vs {base}");
}

#[test]
fn phi_star_is_independent_of_r_and_e_and_converges_as_n_squared_at_nu_0_and_0_5() {
    // The invariances of the nu = 0.3 test above at the ends of the Poisson range: nu sets
    // Gamma = A2/C = (1 + nu)/2 from 0.5 to 0.75, and with it phi*, but not what R, E and N
    // may do. R and E: the same 1e-4 deg (R enters only through the (h/R)² share of the
    // axial stiffness, E scales every term alike). N: the successive differences of N = 25,
    // 50, 100 fall by 4 within 20 %, as at nu = 0.3 (measured 3.95 and 4.05 here, 3.88
    // there). phi* rises with nu (with Gamma): measured 116.88 / 119.06 / 120.26 deg at
    // nu = 0 / 0.3 / 0.5 (N = 50), steps of 2.2 and 1.2 deg, far beyond the fold's 0.01 deg
    // location, so the order is held too.
    let mut at = Vec::new();
    for nu in [0.0, 0.5] {
        let base = thin_phi_star(|c| c.ribbon.poisson_ratio = nu);
        for r in [0.065, 0.178] {
            let p = thin_phi_star(|c| {
                c.ribbon.poisson_ratio = nu;
                c.ribbon.arch_radius = r;
            });
            assert!((p - base).abs() < 1e-4, "nu {nu}, R = {r}: {p} vs {base}");
        }
        let p = thin_phi_star(|c| {
            c.ribbon.poisson_ratio = nu;
            c.ribbon.young_modulus = 70e9;
        });
        assert!((p - base).abs() < 1e-4, "nu {nu}, E: {p} vs {base}");
        let p25 = thin_phi_star(|c| {
            c.ribbon.poisson_ratio = nu;
            c.segments = 25;
        });
        let p100 = thin_phi_star(|c| {
            c.ribbon.poisson_ratio = nu;
            c.segments = 100;
        });
        let ratio = (p25 - base) / (base - p100);
        eprintln!("nu {nu}: phi* at N = 25, 50, 100: {p25:.4}, {base:.4}, {p100:.4}; ratio {ratio:.3}");
        assert!(
            (ratio - 4.0).abs() < 0.8,
            "nu {nu}: differences {} and {}",
            p25 - base,
            base - p100
        );
        at.push(base);
    }
    let mid = thin_phi_star(|_| {});
    assert!(
        at[0] < mid && mid < at[1],
        "phi* at nu = 0, 0.3, 0.5: {} {mid} {}",
        at[0],
        at[1]
    );
}

#[test]
fn after_the_flip_the_arch_is_inside_out_at_180_deg() {
    let cfg = kirchhoff(|_| {});
    let res = run_sweep(&cfg, 180.0);
    let r = cfg.ribbon.arch_radius;
    let first = &res.samples[0];
    let last = res.samples.last().unwrap();
    assert!((last.phi.to_degrees() - 180.0).abs() < 1e-9);
    // At 180 deg the inside-out arch is the base state with its frames turned by pi: the
    // same energy and y0 = 0 up to round-off and the solver tolerance (1e-9 relative to R
    // on the DOFs, which enters the energy squared). Measured 2e-16 R, 2e-16 and a torque of
    // 5e-16 C/R; 1e-9 holds the solver's tolerance.
    assert!(last.obs.y0.abs() < 1e-9 * r, "y0 = {}", last.obs.y0);
    let (e0, e1) = (first.obs.energy.elastic(), last.obs.energy.elastic());
    assert!((e1 / e0 - 1.0).abs() < 1e-9, "energy {e1} vs {e0}");
    // Inside out: the midpoint's width direction is reversed, the torque back to zero.
    assert!(last.obs.flip_indicator < -0.999);
    assert!(last.obs.stage_torque[0].abs() < 1e-9 * cfg.ribbon.twist_stiffness() / r);
    assert_eq!(last.negative_eigenvalues, 0);
    // No twist left, so no share of it at the ends: 0, as at rest, not a ratio of round-off
    // (which read 0.21 or 0.36 by the build before `observe::UNTWISTED`).
    assert_eq!(last.obs.end_twist_fraction, 0.0);
    assert_eq!(last.obs.end_twist_fractions, [0.0, 0.0]);
    assert_eq!(first.obs.end_twist_fraction, 0.0);
}

/// The branch the flip lands on is the base branch mirrored: turning every director by pi
/// adds 180 deg to both stage angles and changes no energy, and the mirror y -> -y changes
/// their signs, so the equilibrium at phi past the flip is the base branch's at 180 - phi
/// with y reversed: y0(phi) = -y0(180 - phi), the stage torque reversed, the same energy.
/// Both branches come from one sweep (the landing by descent from the fold, then
/// continuation), so this holds the landing and the continuation to an exact symmetry, at
/// N = 50 and 100, with ribbon stretch (the default terms) and without.
#[test]
fn past_the_flip_the_branch_is_the_base_branch_mirrored() {
    for (segments, stretch) in [(50, false), (50, true), (100, false)] {
        let cfg = if stretch {
            let mut cfg = ribbon_actuator::config::SimConfig::default_config();
            cfg.segments = segments;
            cfg
        } else {
            kirchhoff(|c| c.segments = segments)
        };
        // Every sample solved (none from the branch's cubic, which is within 1e-7 of it):
        // the identity holds to the solver's tolerance.
        let options = SweepOptions {
            max_step: SweepOptions::default().step,
            ..SweepOptions::default()
        };
        let res = sweep(&mut solver(&cfg), options, |_| {}).unwrap();
        let (r, c) = (cfg.ribbon.arch_radius, cfg.ribbon.twist_stiffness());
        let phi_star = res.phi_star.unwrap().to_degrees();
        let at = |deg: f64| {
            res.samples
                .iter()
                .find(|s| (s.phi.to_degrees() - deg).abs() < 1e-9)
                .unwrap_or_else(|| panic!("a sample at {deg} deg"))
        };
        let mut checked = 0;
        for after in res.samples.iter().filter(|s| s.phi.to_degrees() > phi_star + 0.5) {
            let deg = after.phi.to_degrees();
            let before = at(180.0 - deg);
            // Both solve the same equations to the Newton tolerance (1e-9 of R on the
            // DOFs): y0 and the torque (1e-9 C/R) to that, the energy, stationary, to its
            // square. Measured at most 1.1e-12 R, 3.1e-12 C/R and 8.9e-16 relative.
            let (a, b) = (&after.obs, &before.obs);
            assert!(
                (a.y0 + b.y0).abs() < 1e-9 * r,
                "N {segments} at {deg}: y0 {} vs {}",
                a.y0,
                b.y0
            );
            for i in 0..2 {
                let (ta, tb) = (a.stage_torque[i], b.stage_torque[i]);
                assert!(
                    (ta + tb).abs() < 1e-9 * c / r,
                    "N {segments} at {deg}: torque {ta} vs {tb}"
                );
            }
            let (ea, eb) = (a.energy.elastic(), b.energy.elastic());
            assert!(
                (ea / eb - 1.0).abs() < 1e-12,
                "N {segments} at {deg}: energy {ea} vs {eb}"
            );
            assert_eq!(after.negative_eigenvalues, 0);
            checked += 1;
        }
        // From past the fold (115.6 deg) to 180 deg at 0.5 deg: about 128 samples.
        assert!(checked > 120, "N {segments}: {checked} samples past the flip");
    }
}

#[test]
fn nearly_square_section_flips_continuously_at_90_deg() {
    // The symmetry argument below holds whatever nu: at nu = 0, 0.3 and 0.5; and for an odd
    // N, whose midpoint lies between two edges.
    for nu in [0.0, 0.3, 0.5] {
        square_section_at_90_deg(nu, 50);
    }
    square_section_at_90_deg(0.3, 51);
}

fn square_section_at_90_deg(nu: f64, segments: usize) {
    let eps = 0.05;
    let cfg = kirchhoff(|c| {
        c.ribbon.width = (1.0 + eps) * c.ribbon.thickness;
        c.ribbon.poisson_ratio = nu;
        c.segments = segments;
    });
    let res = run_sweep(&cfg, 180.0);
    assert_eq!(res.transition, Transition::Continuous);
    assert!(res.snaps.is_empty());
    let p = res.phi_star.unwrap().to_degrees();
    // docs/results.md's 90.00 deg: by the mirror symmetry of the stage path (the state at
    // 180 - phi is the mirror image of the one at phi) the width direction passes through
    // the plane at 90 deg exactly; measured 90.000000000004, the crossing interpolated
    // between samples. 1e-6 deg allows the solver tolerance (1e-9) and fails on any
    // asymmetry of the model.
    assert!((p - 90.0).abs() < 1e-6, "nu {nu}, N = {segments}: phi* = {p}");
    // Every sample stable: a continuous transition.
    assert!(res.samples.iter().all(|s| s.negative_eigenvalues == 0));
}

#[test]
fn nearly_square_section_has_the_small_eps_curvatures() {
    // Eq. 3: Omega1 = sin(phi)/R, Omega2 = cos(phi)/R + O(eps),
    // Omega3 = eps (1 + nu) sin(2 phi) s / (2 R²) + O(eps²). In the frames of docs/conventions.md
    // (d1 = d2 × d3, s from the left clamp) Omega1 and Omega3 carry the opposite sign of
    // the paper's; the magnitudes agree. Measured remainders: 0.73 eps / R for Omega1,2
    // (bound 2 eps / R) and 1.1 eps² / R for Omega3 (bound 3 eps² / R, i.e. 15 % of Omega3,
    // where the wrong sign would miss by 200 %); both scale as stated from eps = 0.05 to 0.2.
    // Held at nu = 0, 0.3 and 0.5: Omega3's factor (1 + nu) then goes from 1 to 1.5, so a
    // nu entering the twist stiffness wrongly misses by far more than the bound.
    for nu in [0.0, 0.3, 0.5] {
        small_eps_curvatures(nu);
    }
}

fn small_eps_curvatures(nu: f64) {
    let eps = 0.05;
    let cfg = kirchhoff(|c| {
        c.ribbon.width = (1.0 + eps) * c.ribbon.thickness;
        c.ribbon.poisson_ratio = nu;
    });
    let r = cfg.ribbon.arch_radius;
    let mut s = solver(&cfg);
    let mut state = s.model.base_state();
    s.newton(&mut state).unwrap();
    let mut cont = Continuation::new(&mut s, &mut state, ContinuationOptions::default());
    let mut phi = 0.0;
    for target in [30.0f64, 60.0, 120.0, 150.0] {
        let t = target.to_radians();
        cont.advance(&mut state, [1.0, 1.0], t - phi).unwrap();
        phi = t;
        let s = &mut *cont.solver;
        s.evaluate(&mut state, Level::Gradient);
        let kin = &s.eval.kin;
        let l = s.model.rest_length;
        for v in 0..s.model.segments {
            let o1 = kin.kb[v].dot(&(0.5 * (kin.d1[v] + kin.d1[v + 1]))) / l;
            let o2 = kin.kb[v].dot(&(0.5 * (kin.d2[v] + kin.d2[v + 1]))) / l;
            assert!(
                (o1 + phi.sin() / r).abs() < 2.0 * eps / r,
                "nu {nu} phi {target} vertex {v}: Omega1 = {o1}"
            );
            assert!(
                (o2 - phi.cos() / r).abs() < 2.0 * eps / r,
                "nu {nu} phi {target} vertex {v}: Omega2 = {o2}"
            );
            let o3 = (kin.ref_twist[v] + state.q[4 * (v + 1) + 3] - state.q[4 * v + 3]) / l;
            let sv = ((v as f64 + 0.5) / s.model.segments as f64 - 0.5) * std::f64::consts::PI * r;
            let paper = eps * (1.0 + cfg.ribbon.poisson_ratio) * (2.0 * phi).sin() * sv / (2.0 * r * r);
            assert!(
                (o3 + paper).abs() < 3.0 * eps * eps / r,
                "nu {nu} phi {target} vertex {v}: Omega3 = {o3} vs {paper}"
            );
        }
    }
}

#[test]
fn mirror_symmetry_holds_along_the_stable_branch() {
    // phi_left = phi_right is symmetric under x -> -x with s -> -s: node k mirrors node
    // N + 1 - k. Newton from the symmetric base state breaks it only by round-off
    // (1e-12 R allows for the 1e-9 convergence tolerance's last, symmetric, step).
    let cfg = kirchhoff(|_| {});
    let mut s = solver(&cfg);
    let n = s.model.segments;
    let r = cfg.ribbon.arch_radius;
    let mut state = s.model.base_state();
    s.newton(&mut state).unwrap();
    let mut cont = Continuation::new(&mut s, &mut state, ContinuationOptions::default());
    let mut phi = 0.0;
    for target in (1..=23).map(|k| 5.0 * k as f64) {
        let t = f64::to_radians(target);
        assert!(cont.advance(&mut state, [1.0, 1.0], t - phi).unwrap().is_empty());
        phi = t;
        let mut worst = 0.0f64;
        for k in 0..=n + 1 {
            let (a, b) = (state.node(k), state.node(n + 1 - k));
            worst = worst
                .max((a.x + b.x).abs())
                .max((a.y - b.y).abs())
                .max((a.z - b.z).abs());
        }
        assert!(worst < 1e-12 * r, "phi = {target}: asymmetry {worst:e}");
        let obs = cont.solver.observe(&mut state);
        let scale = obs.stage_torque[0].abs();
        assert!((obs.stage_torque[0] - obs.stage_torque[1]).abs() < 1e-9 * scale);
    }
}

#[test]
fn clamp_wrenches_balance_and_stage_torque_is_the_axial_moment() {
    // Global equilibrium: the two stage wrenches and the weight sum to zero (about any
    // point); the stage torque tau_i = dE/dphi_i is the wrench moment about the stage's
    // own positive axis (-z left, +z right). Bounds: 1e-8 of the force and moment scales,
    // far above the equilibrium residual and far below any missing term.
    let cfg = kirchhoff(|c| c.gravity = nalgebra::Vector3::new(0.3, -1.0, -9.81));
    let mut s = solver(&cfg);
    let mut state = s.model.base_state();
    s.newton(&mut state).unwrap();
    let mut cont = Continuation::new(&mut s, &mut state, ContinuationOptions::default());
    // An unequal command pair, as a user may send.
    cont.advance(&mut state, [0.7, 0.4], 1.0).unwrap();
    let s = &mut *cont.solver;
    s.evaluate(&mut state, Level::Gradient);
    let obs = observe(&s.model, &state, &s.eval);
    let r = cfg.ribbon.arch_radius;
    let weight: f64 = s.model.node_mass.iter().sum::<f64>();
    let g = cfg.gravity;
    let [wl, wr] = obs.wrench;
    let fl = nalgebra::Vector3::from(wl.force);
    let fr = nalgebra::Vector3::from(wr.force);
    let f_scale = s.model.c / (r * r);
    let total_force = fl + fr + g * weight;
    assert!(total_force.norm() < 1e-8 * f_scale, "force balance {total_force:?}");
    // Moments about the left clamp: M_l + M_r + (c_r - c_l) × F_r + moment of the weight.
    let cl = nalgebra::Vector3::new(-r, 0.0, 0.0);
    let cr = nalgebra::Vector3::new(r, 0.0, 0.0);
    let mut m = nalgebra::Vector3::from(wl.torque) + nalgebra::Vector3::from(wr.torque) + (cr - cl).cross(&fr);
    for (k, &mk) in s.model.node_mass.iter().enumerate() {
        m += (state.node(k) - cl).cross(&(g * mk));
    }
    assert!(m.norm() < 1e-8 * f_scale * r, "moment balance {m:?}");
    assert!((-wl.torque[2] - obs.stage_torque[0]).abs() < 1e-10 * f_scale * r);
    assert!((wr.torque[2] - obs.stage_torque[1]).abs() < 1e-10 * f_scale * r);
    assert!(obs.stage_torque[0] > 0.0 && obs.stage_torque[1] > 0.0);
}

/// The lowest eigenvalue is the lowest, whatever the inverse iteration starts from: the two
/// lowest modes of the arch lie within 0.04–3 % of each other over most of the stable branch
/// (11094.6 and 11099.0 1/s² at 64°, N = 50), where a single vector's inverse iteration
/// contracts by their ratio and its estimates stop moving long before they reach the lowest.
/// Along the branch, every degree from 1° to the fold, a solver that follows it (its
/// iteration warm from the last degree's mode) and a fresh one (from its seed) on the same
/// state, each with its own exact factorization there, agree to 1e-6 of the value (the
/// iteration's stopping test; measured 3.8e-8 at N = 50 and 7.4e-8 at N = 100, the latter
/// next to the fold, where the value itself falls towards zero). The former single-vector
/// iteration fails it (first at 33° at N = 50: 4.6e-6); with the continuation's own warm
/// start it and a fresh one differed by up to 2.3e-2 (37°).
#[test]
fn the_lowest_eigenvalue_is_the_lowest_whatever_the_iteration_starts_from() {
    for segments in [50, 100] {
        let cfg = ribbon_actuator::config::SimConfig {
            segments,
            ..ribbon_actuator::config::SimConfig::default_config()
        };
        let fold = run_sweep(&cfg, 180.0).phi_star.unwrap().to_degrees();
        let mut s = solver(&cfg);
        let mut st = s.model.base_state();
        s.newton(&mut st).unwrap();
        let mut cont = Continuation::new(&mut s, &mut st, ContinuationOptions::default());
        let mut follower = solver(&cfg);
        let mut worst: (f64, f64) = (0.0, 0.0);
        let mut checked = 0;
        for deg in 1..fold.floor() as usize {
            cont.advance(&mut st, [1.0, 1.0], 1f64.to_radians()).unwrap();
            let (warm, _) = follower.lowest_mode(&mut st.clone());
            let (fresh, _) = solver(&cfg).lowest_mode(&mut st.clone());
            let rel = (warm / fresh - 1.0).abs();
            assert!(rel < 1e-6, "N {segments} at {deg} deg: warm {warm} vs fresh {fresh}");
            if rel > worst.0 {
                worst = (rel, deg as f64);
            }
            checked += 1;
        }
        eprintln!(
            "N {segments}: worst {:.2e} at {} deg over {checked} states",
            worst.0, worst.1
        );
        assert!(checked > 100);
    }
}

/// The inside-out image ([`RodState::inside_out`]) of an equilibrium is an equilibrium at the
/// image's stage angles, with the same energies, `y0` and the torques reversed, and as stable:
/// on the default ribbon (its in-plane stretching term included) off the diagonal, where no
/// other symmetry holds, and with gravity in the bending plane. Bounds: the image's gradient
/// within 1e-6 of the original's largest force scale `C/R` on the free DOFs (the original's
/// own residual is at the solver's 1e-9 tolerance, and the map is exact up to round-off, so a
/// wrong sign of a twist or a reference director leaves forces of order `C/R`); the energies
/// within 1e-12 relative (round-off).
#[test]
fn the_inside_out_image_of_an_equilibrium_is_an_equilibrium_at_pi_minus_phi() {
    for gravity in [[0.0, 0.0, 0.0], [2.0, 0.0, -9.81]] {
        let mut cfg = ribbon_actuator::config::SimConfig::default_config();
        cfg.gravity = nalgebra::Vector3::from(gravity);
        let mut s = solver(&cfg);
        assert!(s.model.keeps_inside_out_symmetry());
        let mut state = s.model.base_state();
        s.newton(&mut state).unwrap();
        let mut cont = Continuation::new(&mut s, &mut state, ContinuationOptions::default());
        assert!(cont.advance(&mut state, [1.0, 0.4], 1.1).unwrap().is_empty());
        let s = &mut *cont.solver;
        let before = s.observe(&mut state);
        let mut image = state.inside_out();
        let pi = std::f64::consts::PI;
        assert_eq!(image.stage, [pi - state.stage[0], pi - state.stage[1]]);
        let after = s.observe(&mut image);
        s.evaluate(&mut image, Level::Gradient);
        let r = cfg.ribbon.arch_radius;
        let scale = s.model.c / r;
        let free = s.model.free_range();
        let worst = s.eval.grad[free].iter().fold(0.0f64, |m, g| m.max(g.abs()));
        assert!(
            worst < 1e-6 * scale,
            "g = {gravity:?}: residual {worst:e} of C/R {scale:e}"
        );
        let (e0, e1) = (before.energy.elastic(), after.energy.elastic());
        assert!((e1 / e0 - 1.0).abs() < 1e-12, "energy {e1} vs {e0}");
        assert!(
            (after.y0 + before.y0).abs() < 1e-12 * r,
            "y0 {} vs {}",
            after.y0,
            before.y0
        );
        for k in 0..2 {
            assert!(
                (after.stage_torque[k] + before.stage_torque[k]).abs() < 1e-6 * scale,
                "torque {k}: {} vs {}",
                after.stage_torque[k],
                before.stage_torque[k]
            );
        }
        assert_eq!(s.stability(&mut image), 0);
        // Newton has nothing left to do.
        let report = s.newton(&mut image).unwrap();
        assert!(report.iterations <= 1, "{report:?}");
    }
}
