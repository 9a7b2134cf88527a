//! Beyond the narrow ribbon (the paper's Figs. 2a, 3, 4): flip against fold, the critical
//! width, gravity and the M-shape, the bending stiffness of the section, and which terms a
//! scene uses. Every expectation is a paper value with a stated tolerance, or a property that
//! a wrong model would break.

mod common;

use ribbon_actuator::config::{BendingStiffness, SimConfig};
use ribbon_actuator::params::ParamMap;
use ribbon_actuator::phase;
use ribbon_actuator::solver::sweep::{SnapKind, Transition};

fn config(settings: &[&str]) -> SimConfig {
    let mut p = ParamMap::defaults();
    for s in settings {
        p.set_from_str(s, "test").unwrap();
    }
    SimConfig::from_params(&p).unwrap()
}

fn all_finite(res: &ribbon_actuator::solver::sweep::SweepResult) -> bool {
    res.samples.iter().all(|s| {
        let o = &s.obs;
        [
            o.y0,
            o.stage_torque[0],
            o.stage_torque[1],
            o.energy.total(),
            o.end_twist_fraction,
        ]
        .iter()
        .chain(&s.shape.omega2_r)
        .chain(&[s.shape.min_distance_over_w, s.shape.middle_dip_over_r])
        .all(|x| x.is_finite())
    })
}

#[test]
fn the_papers_narrow_ribbon_flips_and_the_wide_one_folds() {
    // (h, w, R) = (0.2, 8, 115) mm: w/w* = 0.73, a flip near 115 deg; (0.2, 15, 115) mm:
    // w/w* = 1.36, a fold: no jump, the twist gathered at the clamps, the ribbon coming close
    // to itself, not inverted in the middle.
    let narrow = common::run_sweep(&config(&["ribbon.width=0.008", "ribbon.arch_radius=0.115"]), 180.0);
    assert_eq!(narrow.transition, Transition::Flip);
    assert_eq!(narrow.snaps.len(), 1);
    assert_eq!(narrow.snaps[0].kind, SnapKind::Flip);
    // No theory gives phi* here; docs/results.md's table quotes this model's 115.7 deg (and the
    // dynamic ramps' 115.72), so that number is held at the digits quoted (0.05: the fold is
    // located to 0.01 deg), and against the paper's "about 90-115 deg": the rod's
    // discretization error at N = 50 is 0.3 deg (tests/snap.rs, N^-2 from N = 25, 50, 100),
    // so the converged value lies within 1 deg of the paper's upper end.
    let phi = narrow.phi_star.unwrap().to_degrees();
    eprintln!("narrow phi* {phi}");
    assert!((phi - 115.72).abs() < 0.05, "{phi}");
    assert!((phi - 0.3 - 115.0).abs() < 1.0, "{phi}");
    assert!(!narrow.m_shape && narrow.contact.is_none());
    assert!(all_finite(&narrow));

    let wide = common::run_sweep(&config(&["ribbon.width=0.015", "ribbon.arch_radius=0.115"]), 180.0);
    assert_eq!(wide.transition, Transition::Fold);
    assert!(
        wide.snaps.is_empty(),
        "{:?}",
        wide.snaps.iter().map(|s| s.kind).collect::<Vec<_>>()
    );
    assert!(wide.phi_star.is_none());
    let end = wide.samples.last().unwrap();
    // Localized helices: > 90 % of the twist in the outer fifths (the uniform linear
    // response has 54 %, the flipped narrow ribbon at 180 deg 46 %).
    assert!(end.obs.end_twist_fraction > 0.9, "{}", end.obs.end_twist_fraction);
    let narrow_end = narrow.samples.last().unwrap();
    assert!(narrow_end.obs.end_twist_fraction < 0.6);
    // The helices bring the ribbon within 2 w of itself (the flipped narrow one stays > 3 w
    // away, the gap excluded being 3 w along the centerline), without touching.
    assert!(wide.min_distance_over_w < 2.0, "{}", wide.min_distance_over_w);
    assert!(narrow.min_distance_over_w > 3.0, "{}", narrow.min_distance_over_w);
    assert!(wide.contact.is_none());
    // Not inverted in the middle along the whole path.
    assert!(wide.samples.iter().all(|s| s.shape.omega2_r[1] > 0.0));
    assert!(all_finite(&wide));
}

#[test]
fn only_the_saturating_stretch_folds_and_its_critical_width_is_near_the_papers() {
    // The quartic forms stiffen the twist at any curvature and never fold up to 20 mm at
    // R = 115 mm; the saturating one folds above w_c.
    for form in ["quartic", "quartic-1mnu"] {
        let res = common::run_sweep(
            &config(&[
                "ribbon.width=0.020",
                "ribbon.arch_radius=0.115",
                &format!("model.ribbon_stretch={form}"),
            ]),
            180.0,
        );
        assert_eq!(res.transition, Transition::Flip, "{form}");
    }
    // The saturating form's boundary, bracketed to 0.1 mm at h = 0.2 mm (docs/results.md's
    // 10.21-10.27 mm at N = 50, w_c = 2.13 sqrt(R h)) and at h = 0.4 mm: w_c / sqrt(R h)
    // must be the same at both (the sqrt(R h) scaling; the brackets' width, 0.1 mm, is 1 %
    // of w_c at 0.2 mm and 0.7 % at 0.4 mm) and lie within the paper's 2.3 less the 5-10 %
    // that the discretization at N = 50 and the paper's own fit leave (2.10-2.20).
    let base = SimConfig::default().with_ribbon_stretch(Some(ribbon_actuator::config::RibbonStretchForm::Saturating));
    let mut scaled = Vec::new();
    for (h, lo, hi) in [(2e-4, 0.006, 0.020), (4e-4, 0.009, 0.028)] {
        let (a, b) = phase::critical_width(h, 0.115, lo, hi, 1e-4, &base).expect("a boundary");
        let c = 0.5 * (a + b) / (0.115 * h).sqrt();
        eprintln!("h = {h}: w_c in [{a:.5}, {b:.5}] m, {c:.4} sqrt(R h)");
        if h == 2e-4 {
            assert!(a >= 0.01020 && b <= 0.01028, "w_c in [{a}, {b}]");
        }
        assert!((2.10..2.20).contains(&c), "h = {h}: w_c/sqrt(Rh) = {c} ({a}, {b})");
        scaled.push(c);
    }
    assert!((scaled[1] / scaled[0] - 1.0).abs() < 0.01, "w_c/sqrt(Rh): {scaled:?}");
}

#[test]
fn gravity_regimes_of_fig_4a() {
    // The paper's gravity study (h = 1 mm, L = 240 mm, nu = 0.5, bending plane vertical):
    // phi* about 115 deg below R/l_g = 1.16; an M-shape and a jump of phi* above; no flip
    // above 1.43. With l_g = (E h²/(12 rho g))^(1/3) this model has its thresholds at
    // 1.15-1.175 and 1.425-1.45 (docs/results.md): each case here is 0.1 from a threshold.
    let run = |x: f64| common::run_sweep(&phase::gravity_config(x, &SimConfig::default()), 180.0);
    let below = run(1.05);
    assert_eq!(below.transition, Transition::Flip);
    assert_eq!(below.snaps.len(), 1);
    assert!(!below.m_shape);
    // docs/results.md: below the M-shape threshold one jump, the flip, at 115.6-116.6 deg (the
    // range over R/l_g from 0 to 1.15; this model's numbers, no theory): held to that range
    // with the fold's 0.01 deg location (and so within the paper's "about 115").
    let phi = below.phi_star.unwrap().to_degrees();
    eprintln!("below phi* {phi}");
    assert!((115.59..116.61).contains(&phi), "{phi}");

    let between = run(1.3);
    let kinds: Vec<SnapKind> = between.snaps.iter().map(|s| s.kind).collect();
    assert_eq!(kinds, [SnapKind::MShape, SnapKind::Flip]);
    assert!(between.m_shape);
    // The M-shape: middle upright, sides inside out, the middle sagging.
    let m = &between.snaps[0].shape_after;
    assert!(m.omega2_r[1] > 0.0 && m.omega2_r[0] < 0.0 && m.omega2_r[2] < 0.0 && m.middle_dip_over_r > 0.1);
    // phi* jumps: into docs/results.md's 143-170 deg of the range between the thresholds (the
    // flip from the M-shape; the paper's elastomer at 1.3: about 150 deg, 5 deg either way).
    let phi = between.phi_star.unwrap().to_degrees();
    eprintln!("between phi* {phi}");
    assert!((143.0..170.0).contains(&phi) && (phi - 150.0).abs() < 5.0, "{phi}");
    // The M-shape jump itself comes "at the old angle": within the range of the single flip
    // below the threshold (115.6-116.6 deg, as above).
    let onset = between.snaps[0].jump.stage_at_fold[0].to_degrees();
    eprintln!("between m-shape onset {onset}");
    assert!((115.59..116.61).contains(&onset), "{onset}");

    let above = run(1.55);
    assert_eq!(above.transition, Transition::None);
    assert!(above.phi_star.is_none() && above.m_shape);
    assert!(above.snaps.iter().all(|s| s.kind != SnapKind::Flip));
    for r in [&below, &between, &above] {
        assert!(all_finite(r));
    }
}

#[test]
fn the_elastomer_case_needs_the_plate_stiffness() {
    // (1, 4, 76) mm, E = 20 MPa, rho = 1100, nu = 0.5 under gravity: the paper has
    // phi* about 150 deg at R/l_g about 1.3. The plate's stiffness (R/l_g = 1.29 with D)
    // gives docs/results.md's 153.1 deg, the rod's (R/l_g = 1.42) 167.2 deg: held to 0.02 and
    // 0.05 deg (the folds are located to 0.01 deg; docs/results.md quotes them to 0.1), and the
    // paper's pair separates the two by 5 deg either way.
    // On the default ribbon (Searle's parameter 3.0) docs/model.md says rod and plate differ
    // by 0.5 deg in phi* (115.59 -> 116.05) and 0.5 % in the linear slope: measured 0.460
    // deg and 0.474 %; held to the quoted digits.
    let mut p = ParamMap::defaults();
    p.load_file(std::path::Path::new("config/elastomer.yaml")).unwrap();
    let plate_cfg = SimConfig::from_params(&p).unwrap();
    assert_eq!(plate_cfg.bending_stiffness, BendingStiffness::Plate);
    let plate = common::run_sweep(&plate_cfg, 180.0);
    p.set_from_str("model.bending_stiffness=rod", "test").unwrap();
    let rod = common::run_sweep(&SimConfig::from_params(&p).unwrap(), 180.0);
    let (pp, pr) = (plate.phi_star.unwrap().to_degrees(), rod.phi_star.unwrap().to_degrees());
    assert!((pp - 153.10).abs() < 0.02, "plate {pp}");
    assert!((pr - 167.2).abs() < 0.05, "rod {pr}");
    let a = common::run_sweep(&config(&["model.bending_stiffness=rod"]), 180.0);
    let b = common::run_sweep(&config(&["model.bending_stiffness=plate"]), 180.0);
    let (ra, rb) = (a.phi_star.unwrap().to_degrees(), b.phi_star.unwrap().to_degrees());
    assert!(
        (ra - 115.59).abs() < 0.01 && (rb - 116.05).abs() < 0.01,
        "rod {ra}, plate {rb}"
    );
    assert!(
        (1.0 - b.y0_slope / a.y0_slope - 0.005).abs() < 0.0005,
        "{} vs {}",
        b.y0_slope,
        a.y0_slope
    );
    assert!((pp - 150.0).abs() < 5.0, "plate {pp}");
    assert!((pr - 150.0).abs() > 10.0, "rod {pr}");
    assert!(plate.m_shape && rod.m_shape);
}

#[test]
fn the_plate_stiffness_is_the_rods_over_one_minus_nu_squared() {
    let rod = config(&["model.bending_stiffness=rod"]);
    let plate = config(&["model.bending_stiffness=plate"]);
    let (mr, mp) = (
        ribbon_actuator::rod::RodModel::new(&rod).unwrap(),
        ribbon_actuator::rod::RodModel::new(&plate).unwrap(),
    );
    let nu: f64 = 0.3;
    assert!((mp.a2 / mr.a2 - 1.0 / (1.0 - nu * nu)).abs() < 1e-14);
    assert_eq!((mp.a1, mp.c), (mr.a1, mr.c));
    // The base arch's bending energy scales with A2 exactly.
    let mut sr = common::solver(&rod);
    let mut sp = common::solver(&plate);
    let (mut qr, mut qp) = (mr.base_state(), mp.base_state());
    sr.newton(&mut qr).unwrap();
    sp.newton(&mut qp).unwrap();
    let (er, ep) = (sr.observe(&mut qr).energy.bend, sp.observe(&mut qp).energy.bend);
    assert!((ep / er - 1.0 / (1.0 - nu * nu)).abs() < 1e-9, "{ep} {er}");
    // auto: rod for the narrow default (w²/(R h) = 3), plate for a wide thin strip (> 10).
    assert_eq!(config(&[]).bending_stiffness, BendingStiffness::Rod);
    let wide = config(&["ribbon.width=0.016", "ribbon.thickness=0.0001"]);
    assert_eq!(wide.bending_stiffness, BendingStiffness::Plate);
    // ... but not when nu is so small that the plate changes A2 by < 5 %.
    let low_nu = config(&[
        "ribbon.width=0.016",
        "ribbon.thickness=0.0001",
        "ribbon.poisson_ratio=0.1",
    ]);
    assert_eq!(low_nu.bending_stiffness, BendingStiffness::Rod);
}

#[test]
fn each_scene_reports_its_terms_and_why() {
    use ribbon_actuator::scene::terms;
    let names = |cfg: &SimConfig| terms(cfg).0.into_iter().map(|t| t.name).collect::<Vec<_>>();
    // Narrow steel: the in-plane share is 9.5 % (> 1 %), no gravity.
    assert_eq!(
        names(&config(&[])),
        ["stretch", "bend", "twist", "ribbon_stretch:saturating"]
    );
    // A ribbon four times thicker: share 0.6 %, left out, with the number in the reason.
    let thick = config(&["ribbon.thickness=0.0008"]);
    assert_eq!(names(&thick), ["stretch", "bend", "twist"]);
    let (_, out) = terms(&thick);
    assert!(
        out.iter()
            .any(|t| t.name == "ribbon_stretch" && t.reason.contains("0.59 %")),
        "{out:?}"
    );
    // Gravity on the steel ribbon (R/l_g = 0.53): in; a microgravity of 1e-6 g: left out.
    assert!(names(&config(&["model.gravity=[0, 0, -9.81]"])).contains(&"gravity".to_string()));
    let micro = config(&["model.gravity=[0, 0, -9.81e-6]"]);
    assert!(micro.gravity.norm() == 0.0 && !names(&micro).contains(&"gravity".to_string()));
}

#[test]
fn gravity_at_its_threshold_moves_the_response_by_less_than_the_readme_says() {
    // Gravity is left out below the share rho g w h R³/A2 = 1e-3. What it would do there,
    // applied anyway (the configuration's threshold bypassed): docs/model.md says the default
    // ribbon's linear slope changes by 1e-5 (relative) and phi* by less than 0.01 deg. Both
    // are measured against the same ribbon without gravity, on the same discretization, so
    // the difference is gravity's alone (the sweep's solver tolerance, 1e-9, is 1e4 times
    // below the slope change; the fold is located to 0.01 deg by bisection, so phi* can
    // only be bounded to that). Twice the threshold must change the slope twice as much
    // (the response is linear in a small load), which a wrongly zeroed or wrongly scaled
    // gravity fails.
    use ribbon_actuator::scene::{GRAVITY_MIN_SHARE, gravity_share};
    let none = config(&[]);
    let g_threshold = GRAVITY_MIN_SHARE / gravity_share(&none.ribbon, 1.0);
    assert!((g_threshold - 0.067).abs() < 0.001, "g at the threshold {g_threshold}");
    let with = |g: f64| {
        let mut cfg = none.clone();
        cfg.gravity = nalgebra::Vector3::new(0.0, 0.0, -g);
        common::run_sweep(&cfg, 180.0)
    };
    let base = common::run_sweep(&none, 180.0);
    let at = with(g_threshold);
    let twice = with(2.0 * g_threshold);
    let slope = |r: &ribbon_actuator::solver::sweep::SweepResult| r.y0_slope;
    let change = (slope(&at) / slope(&base) - 1.0).abs();
    let change2 = (slope(&twice) / slope(&base) - 1.0).abs();
    let phi = |r: &ribbon_actuator::solver::sweep::SweepResult| r.phi_star.unwrap().to_degrees();
    eprintln!(
        "slope change at the threshold {change:.3e}, at twice {change2:.3e}; phi* {:.4} -> {:.4} deg",
        phi(&base),
        phi(&at)
    );
    assert!(change > 0.0 && change < 2e-5, "slope change {change:e}");
    assert!((change2 / change - 2.0).abs() < 0.1, "{change:e} then {change2:e}");
    assert!((phi(&at) - phi(&base)).abs() < 0.011, "{} vs {}", phi(&at), phi(&base));
}

#[test]
fn gravity_acts_in_any_direction_and_its_direction_matters() {
    // The bending plane horizontal (gravity along y, the arch's out-of-plane direction), at
    // R/l_g = 0.8: for phi > 0 the midpoint first moves to -y. With gravity along -y it moves
    // downwards and gravity impedes the flip (phi* up); twisted the other way round (gravity
    // along +y) gravity assists it (phi* down) — the paper's text before Fig. 4. The no-gravity
    // phi* lies between; the difference (about 3 deg each way) is far above the 0.01 deg fold
    // location.
    let sweep_with = |g: [f64; 3]| {
        let rod = SimConfig::default().with_bending_stiffness(Some(ribbon_actuator::config::BendingStiffness::Rod));
        let mut cfg = phase::gravity_config(0.8, &rod);
        let norm = cfg.gravity.norm();
        cfg.gravity = nalgebra::Vector3::new(g[0], g[1], g[2]) * norm;
        common::run_sweep(&cfg, 180.0)
    };
    let phi = |r: &ribbon_actuator::solver::sweep::SweepResult| r.phi_star.unwrap().to_degrees();
    let down_first = sweep_with([0.0, -1.0, 0.0]);
    let none = sweep_with([0.0, 0.0, 0.0]);
    let up_first = sweep_with([0.0, 1.0, 0.0]);
    assert!(
        phi(&down_first) > phi(&none) + 1.0,
        "{} {}",
        phi(&down_first),
        phi(&none)
    );
    assert!(phi(&up_first) < phi(&none) - 1.0, "{} {}", phi(&up_first), phi(&none));
    // The base state sags along gravity: y0 < 0 under -y at phi = 0, > 0 under +y.
    assert!(down_first.samples[0].obs.y0 < 0.0 && up_first.samples[0].obs.y0 > 0.0);
    for r in [&down_first, &none, &up_first] {
        assert_eq!(r.transition, Transition::Flip);
        assert!(all_finite(r));
    }
}

#[test]
fn the_in_plane_stretching_forms_give_the_readmes_angles() {
    // docs/results.md's table at R = 115 mm (N = 50, the default bending stiffness): each form's
    // phi* at w = 8 and 15 mm, quoted to 0.1 deg; the folds are located to 0.01 deg, so each
    // must lie within 0.06 deg of the quoted value (0.05 of rounding, 0.01 of location).
    // The forms differ by 1-15 deg, so a coefficient off by a factor (1 - nu, w⁵, 1440) shows.
    let cases = [
        ("off", 0.008, Some(119.1)),
        ("off", 0.015, Some(119.1)),
        ("quartic", 0.008, Some(113.3)),
        ("quartic", 0.015, Some(103.9)),
        ("quartic-1mnu", 0.008, Some(114.4)),
        ("quartic-1mnu", 0.015, Some(105.2)),
        ("saturating", 0.008, Some(115.7)),
        ("saturating", 0.015, None),
    ];
    for (form, w, expected) in cases {
        let cfg = config(&[
            "ribbon.arch_radius=0.115",
            &format!("ribbon.width={w}"),
            &format!("model.ribbon_stretch={form}"),
        ]);
        let res = common::run_sweep(&cfg, 180.0);
        match expected {
            Some(phi) => {
                assert_eq!(res.transition, Transition::Flip, "{form}, w = {w}");
                let p = res.phi_star.unwrap().to_degrees();
                assert!((p - phi).abs() < 0.06, "{form}, w = {w}: {p} vs {phi}");
            }
            None => assert_eq!(res.transition, Transition::Fold, "{form}, w = {w}"),
        }
    }
}

#[test]
fn the_gravity_thresholds_lie_in_the_readmes_brackets() {
    // docs/results.md's brackets: at N = 50 the M-shape appears between R/l_g = 1.15 and 1.175
    // (the paper: 1.16) and the flip by 180 deg is lost between 1.425 and 1.45 (the paper:
    // 1.43); at N = 100 the same M-shape bracket, and no flip from 1.40-1.425. Each end of
    // each bracket is checked, so a threshold that moved by more than the bracket's 0.025
    // fails, at two resolutions.
    let flips = |r: &ribbon_actuator::solver::sweep::SweepResult| r.snaps.iter().any(|s| s.kind == SnapKind::Flip);
    for (n, lost) in [(50, (1.425, 1.45)), (100, (1.40, 1.425))] {
        let run = |x: f64| {
            let base = SimConfig {
                segments: n,
                ..SimConfig::default()
            };
            common::run_sweep(&phase::gravity_config(x, &base), 180.0)
        };
        let a = run(1.15);
        assert!(!a.m_shape && a.snaps.len() == 1, "N = {n}, 1.15: {:?}", a.transition);
        assert!(run(1.175).m_shape, "N = {n}, 1.175: no M-shape");
        assert!(flips(&run(lost.0)), "N = {n}, {}: no flip", lost.0);
        assert!(!flips(&run(lost.1)), "N = {n}, {}: a flip", lost.1);
    }
}

#[test]
fn the_self_contact_detector_fires_where_the_ribbon_touches_itself() {
    // No scene of the suite reaches contact, so one is forced: the middle of the default arch
    // (nodes 22-28) laid over nodes 5-11, displaced by half a thickness along the face normal
    // there. Those cross-sections are far apart along the centerline and 0.5 h apart in
    // space: the detector must report a gap below h (self-contact) and a self-distance far
    // below a width; the untouched arch is 4 w clear of itself.
    let cfg = config(&[]);
    let mut s = ribbon_actuator::solver::Solver::new(ribbon_actuator::rod::RodModel::new(&cfg).unwrap(), cfg.solver);
    let mut st = s.model.base_state();
    s.newton(&mut st).unwrap();
    let clear = s.shape(&mut st);
    assert!(
        clear.min_distance_over_w > 3.0 && clear.surface_gap_over_h > 1.0,
        "{clear:?}"
    );
    s.evaluate(&mut st, ribbon_actuator::rod::energy::Level::Gradient);
    let normal = s.eval.kin.d1[8];
    let h = cfg.ribbon.thickness;
    let mut touching = st.clone();
    for k in 22..=28 {
        for c in 0..3 {
            touching.q[4 * k + c] = st.q[4 * (k - 17) + c] + 0.5 * h * normal[c];
        }
    }
    let shape = s.shape(&mut touching);
    assert!(shape.surface_gap_over_h < 1.0, "no contact detected: {shape:?}");
    assert!(shape.min_distance_over_w < 0.1, "{shape:?}");
}

#[test]
fn the_elastomers_lowest_mode_periods() {
    // docs/results.md: the elastomer arch's lowest mode (2 pi / sqrt(lowest eigenvalue)) has a
    // period of 5.0 t_b at rest and 4.5 t_b at the first sample past the flip (measured
    // 4.528 at N = 50; the single-vector inverse iteration had stalled on the second mode
    // there and said 4.388), rising to 4.8 t_b by 164 deg. No closed form holds for a gravity-loaded twisted arch, so the
    // reference is the converged one: the rod's error falls as N^-2, so N = 50 and 100
    // differ by 3/4 of N = 50's error; measured 4.9818 / 4.9868 at rest (0.1 %), so each is
    // within 0.1 % of the limit and docs/results.md's two digits hold at either N (held to 0.03
    // t_b, under half the last digit, with the N = 50 / 100 difference under 0.2 %).
    let mut p = ParamMap::defaults();
    p.load_file(std::path::Path::new("config/elastomer.yaml")).unwrap();
    let mut at_rest = Vec::new();
    let mut past = Vec::new();
    for n in [50, 100] {
        p.set_from_str(&format!("model.segments={n}"), "test").unwrap();
        let cfg = SimConfig::from_params(&p).unwrap();
        let t_b = cfg.ribbon.bending_time();
        let r = common::run_sweep(&cfg, 180.0);
        let phi_star = r.phi_star.unwrap();
        let period =
            |s: &ribbon_actuator::solver::sweep::Sample| 2.0 * std::f64::consts::PI / s.lowest_eigenvalue.sqrt() / t_b;
        let rest = period(&r.samples[0]);
        assert!((rest - 5.0).abs() < 0.03, "N = {n}: at rest {rest} t_b");
        at_rest.push(rest);
        let after: Vec<_> = r.samples.iter().filter(|s| s.phi > phi_star).collect();
        let first = period(after[0]);
        assert!((first - 4.5).abs() < 0.03, "N = {n}: past the flip {first} t_b");
        let late = after
            .iter()
            .find(|s| s.phi.to_degrees() > 163.99)
            .map(|s| period(s))
            .unwrap();
        assert!((late - 4.8).abs() < 0.03, "N = {n}: at 164 deg {late} t_b");
        eprintln!("N = {n}: periods {rest:.4}, {first:.4}, {late:.4} t_b");
        past.push(first);
        // Stiffening from the landing on: the periods fall no more than round-off.
        assert!(
            after
                .windows(2)
                .all(|w| period(w[1]) > period(w[0]) - 1e-9 || w[1].phi.to_degrees() > 164.0)
        );
    }
    assert!((at_rest[0] / at_rest[1] - 1.0).abs() < 2e-3, "{at_rest:?}");
    // Past the flip N = 50 and 100 differ by 0.27 % (4.528 / 4.516), so N = 50 is within
    // 4/3 of that, 0.016 t_b, of the limit: the docs' 4.5 holds; 4e-3 bounds the difference.
    assert!((past[0] / past[1] - 1.0).abs() < 4e-3, "{past:?}");
}
