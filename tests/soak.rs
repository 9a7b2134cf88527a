//! The soak's bounded run in the suite: `examples/soak.rs` for 20 cycles (both stages to
//! 180 deg and back at their speed limit, over loopback DDS, the node in fast mode). Every
//! check of the long soak must hold on them: two events a cycle, in order; the onsets
//! constant to 1e-6 deg; the elastic energy at each return to 0 within 1e-9 relative; the
//! node's RSS flat within 1 MB after the warm-up (the first 2 cycles). The long campaigns'
//! figures are in docs/RELIABILITY.md ("Soak"). Domain 112.

use std::time::{Duration, Instant};

/// The example's binary, built by `cargo test` beside this test's.
fn example(name: &str) -> std::path::PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().join("examples").join(name)
}

#[test]
fn twenty_soak_cycles_keep_every_check() {
    let dir = std::env::temp_dir().join(format!("ribbon-soak-{}", std::process::id()));
    let mut child = std::process::Command::new(example("soak"))
        .args(["20", dir.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", "112")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("RIBBON_NODE_BIN", env!("CARGO_BIN_EXE_ribbon_actuator"))
        .stdout(std::process::Stdio::null())
        .spawn()
        .expect("the soak example runs (cargo test builds it)");
    // Bounded: 20 cycles take about 20 s on a quiet machine; killed after 10 min.
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(600) {
            let _ = child.kill();
            panic!("the soak did not finish 20 cycles in 10 min");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("soak.json")).expect("the soak's summary")).unwrap();
    assert!(status.success(), "the soak failed: {summary}");
    assert_eq!(summary["events"], 40, "{summary}");
    for check in [
        "events_two_per_cycle",
        "onsets_within_1e-6_deg",
        "energy_within_1e-9",
        "rss_flat_within_1_mb",
    ] {
        assert_eq!(summary["checks"][check], true, "{check}: {summary}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
