//! A fleet of actuators on one machine: K nodes, one per namespace (`/a1` .. `/aK`), on one
//! ROS domain, realtime mode, the default ribbon (N = 50) and the default rates, for K = 1,
//! 2, ... `K_MAX`. For each K, three loads, each `SECONDS` of wall time after discovery:
//! - `rest`: every node at rest at 30 deg, no command (publishing at its rates only);
//! - `hold`: every node held at 30 deg, with a correction of 0.01 deg twice a second (a
//!   tracking actuator near rest, publishing at its rates);
//! - `cycle`: every node's stages driven between 0 and 180 deg at their speed limit, a new
//!   setpoint every 1.5 s (a snap each way: the hardest steady load a controller gives).
//!
//! Measured per node: the control periods that overran (`state.overruns` over the window),
//! the lowest `state.real_time_factor` seen, its CPU (utime + stime from /proc over the
//! window, in % of one core), and the command latency: from publishing a new setpoint to the
//! first `state` that shows it (the state comes at 100 Hz, so up to 10 ms of that is the
//! sampling). Prints a table and writes `OUT_DIR/fleet.json`.
//!
//! `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=41 target/release/examples/fleet
//! [K_MAX] [SECONDS] [OUT_DIR]` (defaults 6, 10, target/fleet), in a network namespace of
//! its own (`ip netns exec`), on a quiet machine. With `RIBBON_BENCH_KEYSTORE=DIR` (made by
//! `config/security/make-keystore DIR`) the nodes and the driver run under DDS Security.

mod common;

use futures::StreamExt;
use ribbon_actuator::ros::args::{domain_id, localhost_only};
use ribbon_actuator::ros::msg;
use ros2_client::{NodeName, NodeOptions};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A node's user + system CPU time so far (s), from /proc.
fn cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // The fields after the command name (which is in parentheses).
    let after = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of stat, 12 and 13 after the name and state.
    (ticks(11) + ticks(12)) / 100.0
}

/// What the driver saw of one node.
#[derive(Default)]
struct Seen {
    last: Option<msg::RibbonState>,
    /// The lowest real-time factor while measuring.
    min_rtf: f64,
    /// The setpoint sent (rad) and when, waiting to be seen in `state`.
    pending: Option<(f64, Instant)>,
    latencies_ms: Vec<f64>,
    measuring: bool,
}

/// One load's result at one K.
#[derive(Debug, Clone, serde::Serialize)]
struct Row {
    k: usize,
    load: &'static str,
    overruns: Vec<u64>,
    min_rtf: f64,
    cpu_per_node_pct: Vec<f64>,
    latency_ms_median: f64,
    latency_ms_p95: f64,
    latency_ms_max: f64,
    commands: usize,
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let mut args = std::env::args().skip(1);
    let k_max: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(6);
    let seconds: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(10.0);
    let out = std::path::PathBuf::from(args.next().unwrap_or_else(|| "target/fleet".into()));
    std::fs::create_dir_all(&out).expect("output folder");
    let domain = domain_id().unwrap_or_else(|e| panic!("{e}"));
    assert!(localhost_only(), "set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST");
    let bin = std::env::var("RIBBON_NODE_BIN").unwrap_or_else(|_| "target/release/ribbon_actuator".into());
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    // With RIBBON_BENCH_KEYSTORE every node runs secured (Enforce, enclave /ribbon_actuator)
    // and the driver is /controller.
    let keystore = common::keystore();
    let driver_enclave = keystore.as_ref().map(|k| k.join("enclaves").join("controller"));
    let ctx = ribbon_actuator::ros::secure_context(domain, true, driver_enclave.as_deref()).expect("DDS context");
    let mut rows = Vec::new();
    println!(
        "{:>2} {:>5} {:>9} {:>7} {:>14} {:>9} {:>9} {:>9}",
        "K", "load", "overruns", "min RTF", "CPU/node %", "lat p50", "lat p95", "lat max"
    );
    for k in 1..=k_max {
        let mut procs: Vec<std::process::Child> = (1..=k)
            .map(|i| {
                let log = std::fs::File::create(out.join(format!("node-k{k}-a{i}.log"))).unwrap();
                let mut c = std::process::Command::new(&bin);
                c.args([
                    "--ros-args",
                    "-r",
                    &format!("__ns:=/a{i}"),
                    "--enclave",
                    "/ribbon_actuator",
                ]);
                if let Some(k) = &keystore {
                    common::secure(&mut c, k);
                }
                c.env("ROS_DOMAIN_ID", domain.to_string())
                    .stdout(std::process::Stdio::null())
                    .stderr(log)
                    .spawn()
                    .unwrap_or_else(|e| panic!("{bin}: {e}"))
            })
            .collect();
        let mut node = ctx
            .new_node(
                NodeName::new("/", &format!("fleet_driver_{k}")).unwrap(),
                NodeOptions::new(),
            )
            .expect("node");
        let reliable = ribbon_actuator::ros::default_qos();
        let mut cmds = Vec::new();
        let mut subs = Vec::new();
        for i in 1..=k {
            let ns = format!("/a{i}");
            let t = ribbon_actuator::ros::topic(&node, &ns, "commands", "std_msgs", "Float64MultiArray", &reliable)
                .unwrap();
            cmds.push(node.create_publisher::<msg::Float64MultiArray>(&t, None).unwrap());
            let t =
                ribbon_actuator::ros::topic(&node, &ns, "state", "ribbon_actuator", "RibbonState", &reliable).unwrap();
            subs.push(node.create_subscription::<msg::RibbonState>(&t, None).unwrap());
        }
        let seen: Vec<Arc<Mutex<Seen>>> = (0..k).map(|_| Arc::default()).collect();
        let spinner = node.spinner().unwrap();
        let pids: Vec<u32> = procs.iter().map(|p| p.id()).collect();
        let results = rt.block_on(async {
            let spin = tokio::spawn(spinner.spin());
            let mut readers = Vec::new();
            for (sub, s) in subs.into_iter().zip(&seen) {
                let s = s.clone();
                readers.push(tokio::spawn(async move {
                    let mut stream = Box::pin(sub.async_stream());
                    while let Some(Ok((m, _))) = stream.next().await {
                        let mut s = s.lock().unwrap();
                        if let Some((target, at)) = s.pending
                            && (m.setpoint_left - target).abs() < 1e-12
                        {
                            let ms = at.elapsed().as_secs_f64() * 1e3;
                            if s.measuring {
                                s.latencies_ms.push(ms);
                            }
                            s.pending = None;
                        }
                        if s.measuring {
                            s.min_rtf = s.min_rtf.min(m.real_time_factor);
                        }
                        s.last = Some(m);
                    }
                }));
            }
            // Discovery: every node's state heard and its command reader matched.
            let start = Instant::now();
            loop {
                let heard = seen.iter().all(|s| s.lock().unwrap().last.is_some());
                let matched = cmds.iter().all(|c| c.get_subscription_count(&node) > 0);
                if heard && matched {
                    break;
                }
                assert!(
                    start.elapsed() < Duration::from_secs(60),
                    "the fleet of {k} was not discovered in 60 s"
                );
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            let mut out = Vec::new();
            for load in ["rest", "hold", "cycle"] {
                let send = |i: usize, target: f64, seen: &Arc<Mutex<Seen>>| {
                    seen.lock().unwrap().pending = Some((target, Instant::now()));
                    let _ = cmds[i].publish(msg::Float64MultiArray {
                        layout: Default::default(),
                        data: vec![target, target],
                    });
                };
                // At the load's start and at rest before the window (the previous load may
                // have left the stages anywhere).
                let hold = 30f64.to_radians();
                for (i, s) in seen.iter().enumerate() {
                    send(i, if load == "cycle" { 0.0 } else { hold }, s);
                }
                tokio::time::sleep(Duration::from_secs(3)).await;
                let before: Vec<(u64, f64)> = seen
                    .iter()
                    .zip(&pids)
                    .map(|(s, pid)| {
                        let mut s = s.lock().unwrap();
                        s.measuring = true;
                        s.min_rtf = f64::INFINITY;
                        s.latencies_ms.clear();
                        (s.last.as_ref().map_or(0, |m| m.overruns), cpu_s(*pid))
                    })
                    .collect();
                let window = Instant::now();
                let mut flips = 0usize;
                while window.elapsed().as_secs_f64() < seconds {
                    if load == "rest" {
                        tokio::time::sleep(Duration::from_millis(100)).await;
                        continue;
                    }
                    for (i, s) in seen.iter().enumerate() {
                        let target = match load {
                            // Corrections of 0.01 deg, alternating, twice a second.
                            "hold" => hold + (flips % 2) as f64 * 0.01f64.to_radians(),
                            _ if flips % 2 == 0 => std::f64::consts::PI,
                            _ => 0.0,
                        };
                        send(i, target, s);
                        // Each node a little after the one before: the fleet's snaps spread.
                        if load == "cycle" {
                            tokio::time::sleep(Duration::from_millis(1500 / k as u64 / 4)).await;
                        }
                    }
                    flips += 1;
                    let pause = if load == "hold" { 500 } else { 1500 };
                    tokio::time::sleep(Duration::from_millis(pause)).await;
                }
                let wall = window.elapsed().as_secs_f64();
                let mut overruns = Vec::new();
                let mut cpu = Vec::new();
                let mut lat = Vec::new();
                let mut min_rtf = f64::INFINITY;
                for ((s, pid), (o0, c0)) in seen.iter().zip(&pids).zip(&before) {
                    let mut s = s.lock().unwrap();
                    s.measuring = false;
                    overruns.push(s.last.as_ref().map_or(0, |m| m.overruns) - o0);
                    cpu.push(100.0 * (cpu_s(*pid) - c0) / wall);
                    lat.extend(s.latencies_ms.iter().copied());
                    min_rtf = min_rtf.min(s.min_rtf);
                }
                let row = Row {
                    k,
                    load,
                    overruns,
                    min_rtf,
                    cpu_per_node_pct: cpu,
                    latency_ms_median: percentile(&mut lat, 0.5),
                    latency_ms_p95: percentile(&mut lat, 0.95),
                    latency_ms_max: percentile(&mut lat, 1.0),
                    commands: lat.len(),
                };
                println!(
                    "{:>2} {:>5} {:>9} {:>7.3} {:>14} {:>9.1} {:>9.1} {:>9.1}",
                    k,
                    load,
                    row.overruns.iter().sum::<u64>(),
                    row.min_rtf,
                    row.cpu_per_node_pct
                        .iter()
                        .map(|c| format!("{c:.0}"))
                        .collect::<Vec<_>>()
                        .join(","),
                    row.latency_ms_median,
                    row.latency_ms_p95,
                    row.latency_ms_max
                );
                out.push(row);
            }
            for r in readers {
                r.abort();
            }
            spin.abort();
            out
        });
        rows.extend(results);
        for p in &mut procs {
            let _ = p.kill();
            let _ = p.wait();
        }
        drop(node);
    }
    let json = serde_json::json!({
        "machine": "2 cores, 24 GiB (docs/BENCHMARKS.md)",
        "seconds_per_load": seconds,
        "rows": rows,
    });
    std::fs::write(out.join("fleet.json"), serde_json::to_string_pretty(&json).unwrap()).unwrap();
}
