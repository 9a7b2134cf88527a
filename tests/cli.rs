//! The `ribbon-sim sweep` command-line contract.

use std::process::Command;

fn sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ribbon-sim"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("ribbon-sim runs")
}

#[test]
fn invalid_input_exits_2_naming_key_and_range() {
    for (args, words) in [
        (vec!["--set", "ribbon.widht=0.01"], vec!["ribbon.widht", "unknown"]),
        (vec!["--set", "ribbon.thickness=0"], vec!["ribbon.thickness", "> 0"]),
        (vec!["--set", "ribbon.thickness=-1e-3"], vec!["ribbon.thickness", "> 0"]),
        (
            vec!["--set", "ribbon.poisson_ratio=0.7"],
            vec!["ribbon.poisson_ratio", "(-1, 0.5]"],
        ),
        (
            vec!["--set", "ribbon.poisson_ratio=-1"],
            vec!["ribbon.poisson_ratio", "(-1, 0.5]"],
        ),
        (vec!["--set", "ribbon.width=.nan"], vec!["ribbon.width", "finite"]),
        (vec!["--set", "ribbon.density=.inf"], vec!["ribbon.density", "finite"]),
        (vec!["--set", "model.segments=3"], vec!["model.segments", "[4,"]),
        (
            vec!["--set", "model.gravity=[0, .nan, 0]"],
            vec!["model.gravity", "finite"],
        ),
        (
            vec!["--set", "model.ribbon_stretch=cubic"],
            vec!["model.ribbon_stretch", "saturating"],
        ),
        (vec!["--to-deg", "NaN"], vec!["--to-deg", "finite"]),
        (vec!["--step-deg", "0"], vec!["--step-deg", "(0, 10]"]),
        (vec!["--max-step-deg", "inf"], vec!["--max-step-deg", "(0, 10]"]),
        (
            vec!["--config", "no/such/file.yaml"],
            vec!["no/such/file.yaml", "cannot read"],
        ),
    ] {
        let mut full = vec!["sweep", "--json"];
        full.extend(args.iter());
        let out = sim(&full);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?} printed on stdout");
        for w in words {
            assert!(err.contains(w), "{args:?}: '{w}' not in: {err}");
        }
    }
}

#[test]
fn malformed_config_file_is_named() {
    let dir = std::env::temp_dir().join(format!("ribbon-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.yaml");
    std::fs::write(
        &path,
        "ribbon_actuator:\n  ros__parameters:\n    ribbon: {width: [1, 2}\n",
    )
    .unwrap();
    let out = sim(&["sweep", "--config", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.yaml"));
    std::fs::write(
        &path,
        "ribbon_actuator:\n  ros__parameters:\n    model: {segmnts: 40}\n",
    )
    .unwrap();
    let out = sim(&["sweep", "--config", path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(err.contains("bad.yaml") && err.contains("model.segmnts"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn json_sweep_follows_the_contract() {
    let out = sim(&[
        "sweep",
        "--config",
        "config/default.yaml",
        "--to-deg",
        "130",
        "--step-deg",
        "1",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");
    assert_eq!(v["transition"], "flip");
    let phi = v["phi_star_deg"].as_f64().unwrap();
    assert!((110.0..125.0).contains(&phi), "{phi}");
    assert_eq!(v["segments"], 50);
    for key in ["y0_slope", "torque_slope", "wall_ms"] {
        assert!(v[key].as_f64().unwrap().is_finite(), "{key}");
    }
    // Signed slopes, against the theory within the N = 50 discretization error (0.2 %).
    let (y, t) = (v["y0_slope"].as_f64().unwrap(), v["torque_slope"].as_f64().unwrap());
    let (yt, tt) = (
        v["theory"]["y0_slope"].as_f64().unwrap(),
        v["theory"]["torque_slope"].as_f64().unwrap(),
    );
    assert!(y < 0.0 && t > 0.0);
    assert!(
        (y / yt - 1.0).abs() < 2e-3 && (t / tt - 1.0).abs() < 2e-3,
        "{y} {yt} {t} {tt}"
    );
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 131);
    for s in samples {
        for key in ["phi_deg", "y0_over_r", "tau_left", "tau_right", "energy"] {
            assert!(s[key].as_f64().unwrap().is_finite(), "{key}");
        }
        assert_eq!(s["negative_eigenvalues"].as_u64(), Some(0));
    }
    assert_eq!(samples[130]["phi_deg"].as_f64(), Some(130.0));
    // Every sample counted once: the base state solved, the rest either solved or from the
    // branch's cubic inside a long step (at 1 deg samples and steps of at most 4, 52 are).
    let count = |k: &str| v["sampling"][k].as_u64().unwrap();
    assert_eq!(count("interpolated") + count("stepped") + 1, 131);
    assert!(count("interpolated") >= 40, "{}", v["sampling"]);
}

#[test]
fn config_files_give_the_papers_outcomes() {
    // (0.2, 8, 108) mm flips, (0.2, 15, 108) mm folds (Fig. 2a), each with its default model.
    for (file, transition) in [("config/default.yaml", "flip"), ("config/wide.yaml", "fold")] {
        let out = sim(&["sweep", "--config", file, "--json"]);
        assert!(out.status.success(), "{file}");
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["transition"], transition, "{file}");
    }
    let out = sim(&["sweep", "--config", "config/elastomer.yaml", "--to-deg", "10", "--json"]);
    assert!(out.status.success());
}

#[test]
fn table_output_is_readable() {
    let out = sim(&["sweep", "--to-deg", "20"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("phi[deg]") && text.contains("transition: None"), "{text}");
}

#[test]
fn json_run_follows_the_contract() {
    // A hybrid run through the snap: 20 deg/s from 0 to 125 deg.
    let out = sim(&[
        "run",
        "--to-deg",
        "125",
        "--rate",
        "40",
        "--set",
        "model.ribbon_stretch=off",
        "--set",
        "damping.drag=2",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let snaps = v["snaps"].as_array().unwrap();
    assert_eq!(snaps.len(), 1, "{snaps:?}");
    let s = &snaps[0];
    // The event against the static sweep of the same ribbon (`ribbon-sim sweep`, the
    // equilibria alone): both locate the fold to 0.01 deg, so the onsets agree within 0.02
    // deg; the landing and the energy released (the equilibrium at the fold less the one it
    // lands on) change by their slopes times that, measured 1e-4 relative: 1e-3 allows it and
    // fails on a wrong landing or a kinetic-energy-based release. (y0 before is the last
    // stable state's, on the branch's square-root tip: 0.01 deg moves it by 5 %, so it is
    // only bounded by the landing.)
    let st = sim(&[
        "sweep",
        "--to-deg",
        "125",
        "--set",
        "model.ribbon_stretch=off",
        "--json",
    ]);
    let sw: serde_json::Value = serde_json::from_slice(&st.stdout).expect("the sweep's JSON");
    let fold = &sw["snaps"][0];
    let num = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    assert!((num(s, "phi_deg") - num(fold, "phi_deg")).abs() < 0.02, "{s} vs {fold}");
    // And docs/cli.md's quoted Kirchhoff value (the sweep's), within the fold's 0.01 deg
    // location.
    assert!((num(s, "phi_deg") - 119.06).abs() < 0.01, "{s}");
    for key in ["y0_after_over_r", "energy_released"] {
        assert!(
            (num(s, key) / num(fold, key) - 1.0).abs() < 1e-3,
            "{key}: {s} vs {fold}"
        );
    }
    assert!(num(s, "y0_before_over_r") > 0.0 && num(s, "y0_before_over_r") < num(s, "y0_after_over_r"));
    // The event's clock: the setpoints ramp at 40 deg/s from t = 0 and the stages follow
    // within their acceleration limit (0.011 s to reach 40 deg/s, a lag of 0.006 s) and a
    // control period (1 ms here), so the fold is passed within 0.02 s of phi* / 40 (measured
    // 0.0055 s late); the transit after it takes a few t_b.
    let t_on = num(s, "time");
    assert!((t_on - num(s, "phi_deg") / 40.0).abs() < 0.02, "onset at {t_on} s");
    let t_b = num(&v, "t_b");
    assert!((1.0..30.0).contains(&(num(s, "transit_time") / t_b)), "{s}");
    assert!((num(s, "duration_over_tb") - num(s, "duration") / t_b).abs() < 1e-9 * num(s, "duration_over_tb"));
    for key in ["steps", "newton_iterations"] {
        assert!(v[key].as_u64().unwrap() > 0, "{key}");
    }
    for key in ["wall_ms", "sim_time", "real_time_factor"] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}");
    }
    assert!(!v["samples"].as_array().unwrap().is_empty());
}

#[test]
fn run_rejects_bad_arguments() {
    for (args, word) in [
        (vec!["--to-deg", "90", "--rate", "0"], "--rate"),
        (vec!["--to-deg", "inf", "--rate", "10"], "--to-deg"),
        (
            vec!["--to-deg", "90", "--rate", "10", "--integrator", "rk4"],
            "--integrator",
        ),
        (vec!["--to-deg", "90", "--rate", "10", "--dt=-1"], "--dt"),
        (
            vec!["--to-deg", "90", "--rate", "10", "--set", "damping.drag=-1"],
            "damping.drag",
        ),
        (
            vec!["--to-deg", "90", "--rate", "10", "--direction", "0,0"],
            "--direction",
        ),
        (
            vec!["--to-deg", "90", "--rate", "10", "--direction", "1,nan"],
            "--direction",
        ),
        (
            vec!["--to-deg", "90", "--rate", "10", "--direction", "1"],
            "--direction",
        ),
    ] {
        let mut full = vec!["run", "--json"];
        full.extend(args.iter());
        let out = sim(&full);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(word), "{args:?}");
    }
}

#[test]
fn node_refuses_bad_start_up_input() {
    // Exit 2 at once, before any DDS traffic, naming the file, the key and what is wrong.
    let dir = std::env::temp_dir().join(format!("ribbon-node-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("node.yaml");
    std::fs::write(
        &bad,
        "ribbon_actuator:\n  ros__parameters:\n    ribbon: {widht: 0.01}\n",
    )
    .unwrap();
    let bad = bad.to_str().unwrap().to_string();
    for (args, words) in [
        (
            vec!["--ros-args", "--params-file", bad.as_str()],
            vec![bad.as_str(), "ribbon.widht"],
        ),
        (
            vec!["--ros-args", "-p", "ribbon.thickness:=-1"],
            vec!["ribbon.thickness", "> 0"],
        ),
        (vec!["--ros-args", "-p", "clock.mode:=slow"], vec!["clock.mode", "fast"]),
        // Within every declared range, but a radius the rod model cannot represent under an
        // 8 mm wide ribbon (found by tests/fuzz.rs): refused at start-up, with the geometry.
        (
            vec!["--ros-args", "-p", "ribbon.arch_radius:=1e-10"],
            vec!["cannot be simulated", "base state not finite", "1e-10"],
        ),
        (
            vec!["--ros-args", "-p", "dynamics.dt:=1e-9"],
            vec!["dynamics.dt", "[1e-8, 1]"],
        ),
        (
            vec!["--ros-args", "-p", "dynamics.tolerance:=1e-12"],
            vec!["dynamics.tolerance", "[1e-10, 0.1]"],
        ),
        (vec!["--ros-args", "-r", "chatter:=talk"], vec!["__ns", "__node"]),
        (vec!["stray"], vec!["stray", "--ros-args"]),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_ribbon_actuator"))
            .args(&args)
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env("ROS_DOMAIN_ID", "90")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        for w in words {
            assert!(err.contains(w), "{args:?}: '{w}' not in {err}");
        }
    }
    let out = Command::new(env!("CARGO_BIN_EXE_ribbon_actuator"))
        .env("ROS_DOMAIN_ID", "999")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn json_sweep_reports_snaps_shape_and_terms() {
    // The fields beyond the snap angle (docs/cli.md, `ribbon-sim sweep`): every jump with its kind,
    // the closest approach, the end's twist fraction, the M-shape, the terms in use and why.
    let out = sim(&["sweep", "--config", "config/wide.yaml", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["transition"], "fold");
    assert!(v["phi_star_deg"].is_null());
    assert_eq!(v["snaps"].as_array().map(Vec::len), Some(0));
    assert!(v["min_distance_over_w"].as_f64().unwrap() < 2.0);
    assert!(v["end_twist_fraction"].as_f64().unwrap() > 0.9);
    // Each end carries its half: the protocol is mirror-symmetric (to 1e-12 R, tests/snap.rs),
    // so the two ends agree to round-off; 1e-6 leaves room for the solver tolerance.
    let ends: Vec<f64> = v["end_twist_fractions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let total = v["end_twist_fraction"].as_f64().unwrap();
    assert!(
        (ends[0] - ends[1]).abs() < 1e-6 && (ends[0] + ends[1] - total).abs() < 1e-12,
        "{ends:?}"
    );
    assert_eq!(v["m_shape"], false);
    assert!(v["contact"].is_null());
    let terms: Vec<&str> = v["active_terms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    assert_eq!(
        terms,
        ["stretch", "bend", "twist", "ribbon_stretch:saturating", "bending:plate"]
    );
    let why = v["terms_why"].as_array().unwrap();
    assert!(why.iter().all(|t| !t["why"].as_str().unwrap().is_empty()));

    // Gravity at R/l_g = 1.3: an M-shape jump, then the flip; phi* is the flip's.
    let g = 20e6 * 1e-6 / (12.0 * 1100.0 * (0.240 / std::f64::consts::PI / 1.3f64).powi(3));
    let grav = format!("model.gravity=[0, 0, {}]", -g);
    let out = sim(&[
        "sweep",
        "--config",
        "config/elastomer.yaml",
        "--set",
        "model.bending_stiffness=rod",
        "--set",
        "ribbon.arch_radius=0.0763944",
        "--set",
        &grav,
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let kinds: Vec<&str> = v["snaps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["m-shape", "flip"]);
    assert_eq!(v["m_shape"], true);
    let flip = v["snaps"][1]["phi_deg"].as_f64().unwrap();
    assert_eq!(v["phi_star_deg"].as_f64(), Some(flip));
    assert!(v["active_terms"].as_array().unwrap().iter().any(|t| t == "gravity"));
}

#[test]
fn phase_prints_json_points_and_draws_the_chart() {
    let dir = std::env::temp_dir().join(format!("ribbon-phase-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("phi-eps.svg");
    let out = sim(&["phase", "--kind", "phi-eps", "--json", "--out", svg.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let points = v["points"].as_array().unwrap();
    assert_eq!(points.len(), 25);
    // Fig. 3's ends: the nearly square section flips continuously at 90 deg (the small-eps
    // limit, T(phi*) = 0 located to 1e-7 rad), the thin ribbon snaps near 115 deg.
    assert_eq!(points[0]["transition"], "continuous");
    assert!((points[0]["phi_star_deg"].as_f64().unwrap() - 90.0).abs() < 0.01);
    let thin = points.iter().rev().find(|p| p["transition"] == "flip").unwrap();
    assert!((thin["phi_star_deg"].as_f64().unwrap() - 115.0).abs() < 3.0);
    assert!(points.iter().all(|p| p["error"].is_null()));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("phi*"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn one_sided_sweep_and_run_report_both_stage_angles_of_the_onset() {
    // The left stage alone: the fold at about 209.65 deg with the right stage at 0; the run
    // (hybrid, setpoints ramped at 30 deg/s) puts its onset on the same fold (both locate it
    // to 0.005 deg).
    let out = sim(&["sweep", "--json", "--direction", "1,0", "--to-deg", "230"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["direction"], serde_json::json!([1.0, 0.0]));
    let snap = &v["snaps"][0];
    let stage = snap["stage_deg"].as_array().unwrap();
    let fold = stage[0].as_f64().unwrap();
    assert_eq!(stage[1].as_f64(), Some(0.0));
    assert_eq!(snap["phi_deg"].as_f64(), Some(fold));
    let out = sim(&["run", "--json", "--direction", "1,0", "--to-deg", "215", "--rate", "30"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let snaps = v["snaps"].as_array().unwrap();
    assert_eq!(snaps.len(), 1, "{snaps:?}");
    let onset = snaps[0]["stage_deg"].as_array().unwrap();
    assert!((onset[0].as_f64().unwrap() - fold).abs() <= 0.01, "{onset:?} vs {fold}");
    assert_eq!(onset[1].as_f64(), Some(0.0));
    assert_eq!(snaps[0]["kind"], "flip");
}

#[test]
fn map_prints_json_rays_and_draws_the_chart() {
    let dir = std::env::temp_dir().join(format!("ribbon-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("map.svg");
    let out = sim(&[
        "map",
        "--json",
        "--rays",
        "8",
        "--horizon-deg",
        "360",
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let base = v["base"].as_array().unwrap();
    assert_eq!(base.len(), 8);
    assert_eq!(v["inverted"].as_array().unwrap().len(), 8);
    // The diagonal ray (45 deg): the paper's snap, as a flip at equal stage angles.
    let diag = &base[1];
    assert!((diag["angle_deg"].as_f64().unwrap() - 45.0).abs() < 1e-9);
    assert_eq!(diag["kind"], "flip");
    let f = diag["fold_deg"].as_array().unwrap();
    assert_eq!(f[0], f[1]);
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    for bad in [
        vec!["map", "--rays", "2"],
        vec!["map", "--horizon-deg", "0"],
        vec!["map", "--jobs", "0"],
        vec!["phase", "--kind", "gravity", "--jobs=-1"],
        vec!["pareto", "--jobs", "2.5"],
    ] {
        let out = sim(&bad);
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        if bad.iter().any(|a| a.starts_with("--jobs")) {
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(err.contains("--jobs") && err.contains("[1, 1024]"), "{bad:?}: {err}");
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_wide_ribbon_turned_to_400_deg_stays_clear_of_itself() {
    // docs/node.md: turned to 400 deg the wide ribbon's centerline stays 1.3 w from itself
    // (its non-neighbouring parts; measured 1.326 w), so no contact is reported. 1.3-1.35
    // holds the quoted figure; a detector that measured neighbours, or a wrong width, fails.
    let out = sim(&["sweep", "--config", "config/wide.yaml", "--to-deg", "400", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let d = v["min_distance_over_w"].as_f64().unwrap();
    assert!((1.3..1.35).contains(&d), "min distance {d} w");
    assert!(v["contact"].is_null(), "{}", v["contact"]);
}

#[test]
fn the_wide_ribbon_follows_its_fold_in_a_slow_dynamic_ramp() {
    // docs/results.md: w = 15 mm at R = 115 mm folds instead of snapping; a slow damped ramp
    // (2 deg/s to 180 deg, drag 1) tracks the fold without a snap to the state the statics
    // reach (y0 = -0.1772 R both; measured 1.5e-12 R apart: held to 1e-8, ten times the
    // solver tolerance, as the run ends tracking the equilibrium). A
    // spurious snap, or a landing on another branch (the flipped arch has y0 > 0), fails.
    let geometry = ["--set", "ribbon.arch_radius=0.115", "--set", "ribbon.width=0.015"];
    let mut run_args = vec![
        "run",
        "--to-deg",
        "180",
        "--rate",
        "2",
        "--set",
        "damping.drag=1.0",
        "--json",
    ];
    run_args.extend(geometry);
    let run = sim(&run_args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let r: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let mut sweep_args = vec!["sweep", "--to-deg", "180", "--json"];
    sweep_args.extend(geometry);
    let sw: serde_json::Value = serde_json::from_slice(&sim(&sweep_args).stdout).unwrap();
    assert_eq!(sw["transition"], "fold");
    assert!(r["snaps"].as_array().unwrap().is_empty(), "{}", r["snaps"]);
    let end = r["samples"].as_array().unwrap().last().unwrap().clone();
    let static_end = sw["samples"].as_array().unwrap().last().unwrap().clone();
    assert_eq!(end["phi_deg"].as_f64(), Some(180.0));
    let (y, ys) = (
        end["y0_over_r"].as_f64().unwrap(),
        static_end["y0_over_r"].as_f64().unwrap(),
    );
    assert!((y - ys).abs() < 1e-8 && (ys + 0.1772).abs() < 5e-5, "{y} vs {ys}");
}
