//! Command-to-state latency of the node over loopback DDS, and its CPU use.
//!
//! `cargo build --release && ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST cargo run --release --example latency`
//!
//! Starts the node binary (realtime clock, `rate.state` and `rate.joint_states` = 1000 Hz,
//! or the rate given as the first argument) on ROS domain 71,
//! publishes a new left-stage setpoint every millisecond for 5 s, and measures for each the
//! time until a `state` message carries it (`setpoint_left`). Prints the median and p99,
//! and the node's CPU use while idle and while the stages move. Loopback only.
//!
//! With `RIBBON_BENCH_KEYSTORE=DIR` (a keystore of `config/security/make-keystore DIR`) the
//! node runs under DDS Security (Enforce, enclave `/ribbon_actuator`) and the probe is
//! `/controller`: the cost of security, against a run without.

mod common;

use futures::StreamExt;
use ribbon_actuator::ros::msg;
use ros2_client::{NodeName, NodeOptions};
use std::collections::HashMap;
use std::time::{Duration, Instant};

/// CPU seconds (user + system) of process `pid`.
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks: f64 = fields.get(11).and_then(|u| u.parse().ok()).unwrap_or(0.0)
        + fields.get(12).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    ticks / 100.0
}

fn main() {
    let domain = 71u16;
    let keystore = common::keystore();
    // The output rate (Hz) of `state` and `joint_states`, the first argument (default 1000).
    let rate: f64 = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1000.0);
    let (state_rate, joints_rate) = (format!("rate.state:={rate:?}"), format!("rate.joint_states:={rate:?}"));
    let mut node = common::spawn_node_with(domain, &["-p", &state_rate, "-p", &joints_rate], keystore.as_deref());
    let pid = node.id();
    let enclave = keystore.as_ref().map(|k| k.join("enclaves").join("controller"));
    let ctx = ribbon_actuator::ros::secure_context(domain, true, enclave.as_deref()).unwrap();
    let mut n = ctx
        .new_node(NodeName::new("/", "latency_probe").unwrap(), NodeOptions::new())
        .unwrap();
    let qos = ribbon_actuator::ros::default_qos();
    let t_state = ribbon_actuator::ros::topic(&n, "/", "state", "ribbon_actuator", "RibbonState", &qos).unwrap();
    let t_left = ribbon_actuator::ros::topic(&n, "/left_stage", "command", "std_msgs", "Float64", &qos).unwrap();
    let state = n.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
    let left = n.create_publisher::<msg::Float64>(&t_left, None).unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let mut states = Box::pin(state.async_stream());
        tokio::time::timeout(Duration::from_secs(20), states.next())
            .await
            .expect("the node answers");
        // Idle CPU over 10 s, after 5 s for the start-up's work to end (the scout's first
        // margins: without this wait, the idle figure depends on how long discovery took).
        tokio::time::sleep(Duration::from_secs(5)).await;
        let c0 = cpu_seconds(pid);
        tokio::time::sleep(Duration::from_secs(10)).await;
        let idle = (cpu_seconds(pid) - c0) / 10.0;
        // 1 kHz of setpoints, each a distinct small angle; read the state stream meanwhile.
        let sent: std::sync::Arc<std::sync::Mutex<HashMap<u64, Instant>>> = Default::default();
        let sent_w = sent.clone();
        let c1 = cpu_seconds(pid);
        let writer = tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_millis(1));
            for k in 1..=5000u64 {
                tick.tick().await;
                let phi = 1e-4 * k as f64;
                sent_w.lock().unwrap().insert(k, Instant::now());
                let _ = left.async_publish(msg::Float64 { data: phi }).await;
            }
        });
        let mut latencies = Vec::new();
        let mut last_seen = 0u64;
        let deadline = Instant::now() + Duration::from_secs(8);
        while Instant::now() < deadline && last_seen < 5000 {
            let Ok(Some(Ok((s, _)))) = tokio::time::timeout(Duration::from_secs(2), states.next()).await else {
                break;
            };
            let k = (s.setpoint_left / 1e-4).round() as u64;
            if k > last_seen {
                let now = Instant::now();
                let map = sent.lock().unwrap();
                // Every setpoint up to k has now been seen (latest wins skips some).
                for j in last_seen + 1..=k {
                    if let Some(t) = map.get(&j) {
                        latencies.push(now.duration_since(*t).as_secs_f64());
                    }
                }
                last_seen = k;
            }
        }
        let _ = writer.await;
        let busy = (cpu_seconds(pid) - c1) / 5.0;
        latencies.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let q = |p: f64| latencies[((latencies.len() as f64 - 1.0) * p).round() as usize] * 1e3;
        println!(
            "command -> state latency over {} setpoints at 1 kHz: median {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            latencies.len(),
            q(0.5),
            q(0.99),
            q(1.0)
        );
        println!(
            "node CPU: idle {:.1} % of one core, while commanded at 1 kHz {:.1} %",
            100.0 * idle,
            100.0 * busy
        );
    });
    let _ = node.kill();
    let _ = node.wait();
}
