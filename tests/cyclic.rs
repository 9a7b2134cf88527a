//! `examples/cyclic_snapper.rs`, the soft-robotics use case, run against the node over
//! loopback DDS: it turns both stages on and must see the ribbon flip at every half turn.

mod common;

use common::NodeProcess;
use std::io::Read;
use std::time::{Duration, Instant};

/// The example's binary, built by `cargo test` beside this test's.
fn example(name: &str) -> std::path::PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().join("examples").join(name)
}

#[test]
fn the_cyclic_snapper_sees_a_flip_every_half_turn() {
    // The node in fast mode (simulated time runs ahead of the wall clock, so the stages,
    // commanded at 180 deg/s of wall time, move slowly for the simulation: quasi-static to
    // each fold), the example waiting for three snaps. Each must be a flip at the default
    // ribbon's fold plus a multiple of 180 deg (the arch inside out is the base state
    // turned by pi): phi* from the static sweep, within 0.05 deg (the fold located to 0.01
    // deg, and the events' agreement with the statics in tests/events.rs). Bounded: the
    // example is killed after 120 s.
    let phi_star = {
        let cfg = ribbon_actuator::config::SimConfig::default_config();
        common::run_sweep(&cfg, 180.0).phi_star.unwrap().to_degrees()
    };
    let domain = 98;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast"]);
    let mut child = std::process::Command::new(example("cyclic_snapper"))
        .args(["180", "3"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("the example runs (cargo test builds it)");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("cyclic_snapper did not finish in 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut out = String::new();
    child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
    assert!(status.success(), "{out}");
    let snaps: Vec<&str> = out.lines().filter(|l| l.starts_with("snap ")).collect();
    assert_eq!(snaps.len(), 3, "{out}");
    for (k, line) in snaps.iter().enumerate() {
        assert!(line.contains("(flip)"), "{line}");
        let phi: f64 = line
            .split("phi = ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no angle in {line}"));
        let expected = phi_star + 180.0 * k as f64;
        assert!(
            (phi - expected).abs() < 0.05,
            "snap {k} at {phi} deg, expected {expected}: {out}"
        );
    }
    assert!(out.contains("node: real-time factor"), "{out}");
}
