//! `ribbon-sim pareto`, run whole (about a minute of release time): it writes the chart and
//! its tables, and docs/dynamics.md's reading of the chart holds on the numbers it writes. Only the
//! errors are asserted, against the converged reference the command itself computes (BDF2,
//! N = 100, `dt = t_b/160`); the wall times are measurements for docs/, never assertions.

use serde_json::Value;
use std::process::Command;

fn runs<'a>(table: &'a Value, integrator: &str, segments: u64) -> Vec<&'a Value> {
    table["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["integrator"] == integrator && r["segments"] == segments)
        .collect()
}

fn num(r: &Value, key: &str) -> f64 {
    r[key].as_f64().unwrap_or_else(|| panic!("{key} of {r}"))
}

/// The run of `integrator` at `segments` with `dt ≈ t_b/div`.
fn at<'a>(table: &'a Value, integrator: &str, segments: u64, div: f64) -> &'a Value {
    runs(table, integrator, segments)
        .into_iter()
        .find(|r| (num(r, "dt_over_tb") * div - 1.0).abs() < 1e-3)
        .unwrap_or_else(|| panic!("{integrator} N = {segments} at t_b/{div}"))
}

#[test]
fn pareto_writes_its_chart_and_the_readme_reading_of_it_holds() {
    let dir = std::env::temp_dir().join(format!("ribbon-pareto-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("pareto.svg");
    let out = Command::new(env!("CARGO_BIN_EXE_ribbon-sim"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["pareto", "--out", svg.to_str().unwrap()])
        .output()
        .expect("ribbon-sim runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let chart = std::fs::read_to_string(&svg).unwrap();
    assert!(chart.starts_with("<svg") && chart.contains("bdf2-adaptive") && chart.contains("hybrid-adaptive"));
    let table: Value = serde_json::from_str(&std::fs::read_to_string(svg.with_extension("json")).unwrap()).unwrap();
    let csv = std::fs::read_to_string(svg.with_extension("csv")).unwrap();
    let all = table["runs"].as_array().unwrap();
    // The grid (4 integrators x 3 N x 5 dt, the explicit one at 2 N x 2 dt) and the adaptive
    // series (2 x 3 N x 3 tolerances), one csv row each under the header.
    assert_eq!(all.len(), 60 + 4 + 18);
    assert_eq!(csv.lines().count(), all.len() + 1);
    assert!(csv.starts_with("integrator,segments,dt,dt_over_tb,tolerance,wall_s,"));
    let reference = &table["reference"];
    assert_eq!(
        (reference["integrator"].as_str(), reference["segments"].as_u64()),
        (Some("bdf2"), Some(100))
    );
    let ok = |r: &&Value| r["failure"].is_null();

    // "At N = 25 and 50 the error is the rod's spatial discretization, whatever the
    // integrator and dt": every BDF2, implicit Euler and explicit run there has the same phi*
    // error within 5 % (measured spreads 0.9 % at N = 25 and 4.1 % at N = 50, the latter
    // implicit Euler's first-order time error at t_b/5), and the error falls as N^-2 from 25
    // to 50 (the reference's own N = 100 error adds to both: measured ratio 4.6).
    let mut spatial = Vec::new();
    for n in [25, 50] {
        let errs: Vec<f64> = ["bdf2", "implicit-euler", "symplectic"]
            .iter()
            .flat_map(|i| runs(&table, i, n))
            .filter(ok)
            .map(|r| num(r, "phi_star_error"))
            .collect();
        let (lo, hi) = errs.iter().fold((f64::MAX, 0.0f64), |(a, b), &e| (a.min(e), b.max(e)));
        assert!(errs.len() >= 10 && hi / lo < 1.05, "N = {n}: phi* errors {errs:?}");
        spatial.push(hi);
    }
    let ratio = spatial[0] / spatial[1];
    assert!((3.5..5.5).contains(&ratio), "N^-2: phi* errors {spatial:?}");

    // "At N = 100, where the time error shows, BDF2's errors are 6 to 30 times smaller than
    // implicit Euler's for the same wall time": at the same dt (about the same work per
    // step) BDF2's y0(t) error is at least 5 times smaller (measured 6.0-7.6), and implicit
    // Euler's is first order: halving dt halves it, within 20 % (measured 1.75-1.93).
    for div in [5.0, 10.0, 20.0, 40.0, 80.0] {
        let (b, e) = (at(&table, "bdf2", 100, div), at(&table, "implicit-euler", 100, div));
        let (eb, ee) = (num(b, "y0_trajectory_error"), num(e, "y0_trajectory_error"));
        assert!(ee > 5.0 * eb, "t_b/{div}: implicit Euler {ee}, BDF2 {eb}");
        if div < 80.0 {
            let finer = num(at(&table, "implicit-euler", 100, 2.0 * div), "y0_trajectory_error");
            assert!(
                (ee / finer - 2.0).abs() < 0.4,
                "implicit Euler t_b/{div}: {ee} then {finer}"
            );
        }
    }

    // "The hybrid's phi* differs from the fully dynamic reference because its snap starts at
    // the fold itself, where a dynamic ramp lags behind the branch": the direction, at
    // N = 100 where the spatial error is small, for every hybrid run. A ramp through a
    // saddle-node leaves it late (the slow passage's delay grows with the ramp rate as
    // rate^(2/3)), so the hybrid's motion, started at rest at the fold, becomes visible
    // earlier: measured 0.18-0.21 deg at 10 deg/s, held to 0.05-0.5 deg.
    let reference_phi = num(reference, "phi_star_deg");
    for name in ["hybrid", "hybrid-adaptive"] {
        for r in runs(&table, name, 100) {
            let lead = reference_phi - num(r, "phi_star_deg");
            assert!(
                (0.05..0.5).contains(&lead),
                "{name} at N = 100 leads the reference by {lead} deg"
            );
        }
    }

    // "Newmark fails in most runs": measured 14 of 15, each with the step's failure said.
    let newmark: Vec<&Value> = [25, 50, 100].iter().flat_map(|&n| runs(&table, "newmark", n)).collect();
    let failed = newmark.iter().filter(|r| !ok(r)).count();
    assert!(
        failed * 2 > newmark.len(),
        "{failed} of {} Newmark runs failed",
        newmark.len()
    );
    assert!(
        newmark
            .iter()
            .filter(|r| !ok(r))
            .all(|r| r["failure"].as_str().unwrap().contains("time step failed"))
    );

    // The adaptive runs (docs/dynamics.md): at N = 100, BDF2 at tolerance 1e-5 within the y0(t) error
    // of fixed steps at t_b/20 (measured 9.8e-4 R against 1.3e-3 R, and t_b/40's 7.4e-4 R),
    // and at the default 1e-4 within twice t_b/20's (1.2e-3 R; 2.0e-3 R before the reuse
    // backoff and the defect predictor of 2026-12-18, 2.9e-3 R with the backoff alone). A tolerance ten times
    // tighter gives a smaller error. Every adaptive run completes.
    let adaptive = |tol: f64| {
        runs(&table, "bdf2-adaptive", 100)
            .into_iter()
            .find(|r| (num(r, "tolerance") / tol - 1.0).abs() < 1e-9)
            .map(|r| num(r, "y0_trajectory_error"))
            .unwrap()
    };
    let fixed20 = num(at(&table, "bdf2", 100, 20.0), "y0_trajectory_error");
    assert!(adaptive(1e-5) < fixed20, "1e-5: {} vs t_b/20 {fixed20}", adaptive(1e-5));
    assert!(
        adaptive(1e-4) < 2.0 * fixed20,
        "1e-4: {} vs t_b/20 {fixed20}",
        adaptive(1e-4)
    );
    assert!(adaptive(1e-5) < adaptive(1e-4));
    assert!(
        all.iter()
            .filter(|r| r["integrator"].as_str().unwrap().ends_with("-adaptive"))
            .all(|r| ok(&r))
    );
    std::fs::remove_dir_all(&dir).ok();
}
