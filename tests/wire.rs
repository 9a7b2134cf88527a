//! The custom messages' wire layout against an independent CDR implementation: Eclipse
//! Cyclone DDS's Python binding builds each type from its `.msg` file at run time and
//! serializes the same values (`tests/wire/cdr_reference.py`); the bytes must equal what
//! the Rust mirrors put on the wire.
//!
//! The Python comes from `RIBBON_PYTHON` (set by `tests/run-all`, which installs
//! cyclonedds into a virtual environment and runs these tests with `--include-ignored`).
//! A plain `cargo test` lists them as ignored, with the reason; run without `RIBBON_PYTHON`
//! they fail.

use ribbon_actuator::ros::msg::{RibbonState, SnapEvent};
use ros2_client::builtin_interfaces::Time;
use serde::Serialize;
use std::io::Write;
use std::process::{Command, Stdio};

fn python() -> String {
    match std::env::var("RIBBON_PYTHON") {
        Ok(p) if !p.is_empty() => p,
        _ => panic!("RIBBON_PYTHON is not set: run tests/run-all, which installs cyclonedds and sets it"),
    }
}

fn check<T: Serialize>(msg_file: &str, value: &T) {
    let py = python();
    let ours = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(value).unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let mut child = Command::new(py)
        .arg(format!("{root}/tests/wire/cdr_reference.py"))
        .arg(format!("{root}/msg/{msg_file}"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python runs");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(serde_json::to_string(value).unwrap().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "cdr_reference.py failed");
    let theirs = String::from_utf8(out.stdout).unwrap();
    let ours_hex: String = ours.iter().map(|b| format!("{b:02x}")).collect();
    assert_eq!(ours_hex, theirs.trim(), "{msg_file}: Rust vs Cyclone DDS");
}

#[test]
#[ignore = "needs RIBBON_PYTHON with cyclonedds: tests/run-all runs it"]
fn snap_event_matches_cyclone_dds() {
    check(
        "SnapEvent.msg",
        &SnapEvent {
            stamp: Time::new(3, 5),
            sequence: 7,
            phi_left: 2.07,
            phi_right: -2.07,
            y0_before: 0.017,
            y0_after: 0.033,
            energy_released: 0.09,
            peak_kinetic_energy: 0.04,
            duration: 1.3,
            duration_over_tb: 117.0,
            transit_time: -1.0,
            kind: "fold".into(),
            end: "next-snap".into(),
        },
    );
}

#[test]
#[ignore = "needs RIBBON_PYTHON with cyclonedds: tests/run-all runs it"]
fn ribbon_state_matches_cyclone_dds() {
    check(
        "RibbonState.msg",
        &RibbonState {
            stamp: Time::new(1_700_000_000, 999_999_999),
            phi_left: 0.1,
            phi_right: 0.2,
            setpoint_left: 0.3,
            setpoint_right: 0.4,
            speed_left: 0.5,
            speed_right: 0.6,
            torque_left: 0.7,
            torque_right: 0.8,
            y0: -0.01,
            elastic_energy: 0.02,
            stretch_energy: 1e-9,
            bend_energy: 0.015,
            twist_energy: 0.005,
            ribbon_stretch_energy: 0.0,
            gravity_energy: -1e-4,
            kinetic_energy: 1e-6,
            negative_eigenvalues: -1,
            lowest_eigenvalue: 1.2e4,
            snapping: true,
            snap_onset_left: 2.0,
            snap_onset_right: 2.01,
            distance_to_snap: -1.0,
            margin_left_positive: 0.3,
            margin_left_negative: -1.0,
            margin_right_positive: 0.4,
            margin_right_negative: 1.5,
            min_distance_over_w: 1.25,
            self_contact: true,
            mode: "dynamic".into(),
            active_terms: vec!["stretch".into(), "bend".into(), "twist".into()],
            sim_time: 12.5,
            real_time_factor: 3.25,
            rejected_commands: 42,
            solver_retries: 3,
            overruns: 7,
        },
    );
}
