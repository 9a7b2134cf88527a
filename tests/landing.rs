//! The landing past a fold met before: a tracker that remembers its landings lands past the
//! same fold (or its inside-out image) from the landing it found there, polished, in a few
//! Newton iterations; one that forgets them descends from the fold every time. Through cycles
//! of the stages both meet the same folds and land on the same equilibria, on the scenes of
//! the events matrix: both stages together (N = 50 and 100), one stage alone, the
//! antisymmetric path, and the elastomer, whose forward leg snaps twice.

mod common;

use common::{config_file, solver};
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::solver::continuation::{ContinuationOptions, Jump, LandingPath, Tracker, land_by_descent};

/// The jumps of a tracker brought along `cycles` cycles from the base state to `end` and
/// back, in updates of 0.5 deg of the faster stage; with `remember` false it forgets its
/// landings after every update.
fn cycle(cfg: &SimConfig, end: [f64; 2], cycles: usize, remember: bool) -> Vec<Jump> {
    let mut s = solver(cfg);
    let mut state = s.model.base_state();
    s.newton(&mut state).unwrap();
    let mut tracker = Tracker::new(s, state, ContinuationOptions::default());
    let steps = (end[0].abs().max(end[1].abs()).to_degrees() / 0.5).ceil() as usize;
    let mut jumps = Vec::new();
    for _ in 0..cycles {
        for leg in [(0..=steps).collect::<Vec<_>>(), (0..=steps).rev().collect()] {
            for k in leg {
                let f = k as f64 / steps as f64;
                jumps.extend(tracker.follow([f * end[0], f * end[1]]).unwrap());
                if !remember {
                    tracker.forget_landings();
                }
            }
        }
    }
    jumps
}

/// Both trackers meet the same folds, and every landing taken from one met before is the
/// descent's from the same fold. The folds agree within one locating step (0.01 deg; a landing
/// differs from the descent's by round-off, and the located fold after it may fall one step
/// of the locating interval the other way); each landing is checked against the descent from
/// its own fold, recomputed: the nodes within 1e-7 R and the energy within 1e-9 relative (both
/// are equilibria converged to the solver's 1e-9 tolerance on the DOFs, which the energy sees
/// squared). Returns the remembering tracker's jumps.
fn same_landings(cfg: &SimConfig, end: [f64; 2], cycles: usize) -> Vec<Jump> {
    let known = cycle(cfg, end, cycles, true);
    let descended = cycle(cfg, end, cycles, false);
    assert_eq!(known.len(), descended.len(), "jumps");
    assert!(!known.is_empty());
    let r = cfg.ribbon.arch_radius;
    let step = 0.0101f64.to_radians();
    for (k, (a, b)) in known.iter().zip(&descended).enumerate() {
        assert_eq!(b.landing.path, LandingPath::Descent);
        for i in 0..2 {
            assert!(
                (a.stage_at_fold[i] - b.stage_at_fold[i]).abs() < step,
                "jump {k}: fold {:?} vs {:?}",
                a.stage_at_fold,
                b.stage_at_fold
            );
        }
        let check = land_by_descent(&mut solver(cfg), a).unwrap().jump;
        // On a path that keeps a mirror of the ribbon (the antisymmetric one keeps x -> -x
        // with y -> -y) a fold whose softest mode breaks it lands on one of two mirror images,
        // chosen by round-off in the nudge's direction: either is the descent's.
        let n = a.state_after.q.len() / 4;
        let apart = |image: bool| {
            (0..=n)
                .map(|i| {
                    let p = a.state_after.node(i);
                    let q = if image {
                        let m = check.state_after.node(n - i);
                        nalgebra::Vector3::new(-m.x, -m.y, m.z)
                    } else {
                        check.state_after.node(i)
                    };
                    (p - q).norm() / r
                })
                .fold(0.0f64, f64::max)
        };
        let nodes = if end[0] == -end[1] {
            apart(false).min(apart(true))
        } else {
            apart(false)
        };
        assert!(
            nodes < 1e-7,
            "jump {k} ({:?}): {nodes:e} R from the descent's",
            a.landing
        );
        let (ea, eb) = (a.after.energy.total(), check.after.energy.total());
        assert!((ea / eb - 1.0).abs() < 1e-9, "jump {k}: energy {ea} vs {eb}");
    }
    known
}

/// Every landing after the first of each fold and its image came from a landing met before,
/// in at most 20 Newton iterations (issue 30's bound; measured 1-2), where the descent takes
/// some 400.
fn shortcuts_after(jumps: &[Jump], descents: usize) {
    for (k, j) in jumps.iter().enumerate() {
        if k < descents {
            assert_eq!(j.landing.path, LandingPath::Descent, "jump {k}");
        } else {
            assert_ne!(j.landing.path, LandingPath::Descent, "jump {k}");
            assert!(j.landing.iterations <= 20, "jump {k}: {:?}", j.landing);
        }
    }
}

#[test]
fn both_stages_cycled_land_from_the_image_of_the_last_snap() {
    let pi = std::f64::consts::PI;
    for segments in [50, 100] {
        let cfg = SimConfig {
            segments,
            ..SimConfig::default_config()
        };
        let jumps = same_landings(&cfg, [pi, pi], 2);
        // A flip on each of the four legs; the first alone descends: the return leg's fold
        // is the image of the forward leg's.
        assert_eq!(jumps.len(), 4, "N = {segments}");
        shortcuts_after(&jumps, 1);
        assert_eq!(jumps[1].landing.path, LandingPath::Image);
    }
}

#[test]
fn one_stage_alone_and_the_antisymmetric_path_land_from_the_last_cycle() {
    let (a, b) = (240f64.to_radians(), 150f64.to_radians());
    for end in [[a, 0.0], [0.0, a], [b, -b]] {
        let cfg = SimConfig::default_config();
        let jumps = same_landings(&cfg, end, 2);
        // The image of a fold off the diagonal lies off the path: each leg's first fold
        // descends, and the second cycle lands from the first.
        let first = jumps.len() / 2;
        assert!(first >= 1, "{end:?}: {} jumps", jumps.len());
        shortcuts_after(&jumps, first);
        assert!(jumps[first..].iter().all(|j| j.landing.path == LandingPath::Known));
    }
}

#[test]
fn the_elastomers_two_snaps_land_from_those_met_before() {
    let cfg = config_file("elastomer.yaml");
    let pi = std::f64::consts::PI;
    let jumps = same_landings(&cfg, [pi, pi], 2);
    assert!(jumps.len() >= 3, "{} jumps", jumps.len());
    assert!(jumps.iter().skip(2).all(|j| j.landing.path != LandingPath::Descent));
}
