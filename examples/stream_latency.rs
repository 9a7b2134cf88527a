//! Step-to-receipt latency and sustained state rate of the node, over the zero-copy iceoryx2
//! stream and over loopback DDS, measured in the same runs.
//!
//! `cargo build --release && ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST cargo run --release --example stream_latency`
//!
//! Starts the node binary (N = 50, the default ribbon) on ROS domain 72 with `rate.state` at
//! its ceiling (1000 Hz), and commands a slow back-and-forth twist so that every step
//! computes a new equilibrium. One thread busy-polls the iceoryx2 stream; a ros2-client
//! participant reads `state`. A step's send time is the stream sample's `sent_wall_ns`; a
//! DDS `state` message is matched to the step it copies by its `sim_time`, so both
//! latencies are from the same step's publication to a subscriber's receipt.
//! Run 1: realtime clock (1 kHz of steps). Run 2: fast clock (steps as fast as they go):
//! the largest rate each path delivers. Prints a Markdown table. With `POLL_US=n` the
//! iceoryx2 reader sleeps n us between empty polls instead of yielding.

mod common;

use futures::StreamExt;
use ribbon_actuator::ros::msg;
use ribbon_actuator::stream::{StateSubscriber, service_name, wall_ns};
use ros2_client::{NodeName, NodeOptions};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Key of a step: its sim time in whole microseconds (steps are 1 ms apart).
fn key(t: f64) -> i64 {
    (t * 1e6).round() as i64
}

struct RunResult {
    seconds: f64,
    shm_samples: u64,
    shm_gaps: u64,
    shm_latency_us: Vec<f64>,
    dds_samples: u64,
    dds_latency_us: Vec<f64>,
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(((v.len() as f64 - 1.0) * q).round() as usize)
        .copied()
        .unwrap_or(f64::NAN)
}

fn run(domain: u16, clock: &str, seconds: f64) -> RunResult {
    let name = format!("latency_{clock}_{}", std::process::id());
    let node_arg = format!("__node:={name}");
    let clock_arg = format!("clock.mode:={clock}");
    let mut node = common::spawn_node(
        domain,
        &[
            "-r",
            &node_arg,
            "-p",
            &clock_arg,
            "-p",
            "rate.state:=1000.0",
            "-p",
            "stage.max_speed:=0.5",
        ],
    );

    // The iceoryx2 reader: polls without sleeping, yielding the core between polls (with 2
    // cores, a pure spin would starve the node's DDS threads and inflate the other path).
    let sent: Arc<Mutex<HashMap<i64, u64>>> = Default::default();
    let stop = Arc::new(AtomicBool::new(false));
    let measuring = Arc::new(AtomicBool::new(false));
    let service = service_name("/", &name);
    let shm = {
        let (sent, stop, measuring) = (sent.clone(), stop.clone(), measuring.clone());
        std::thread::spawn(move || {
            let sub = StateSubscriber::open(&service).expect("subscriber");
            let (mut samples, mut gaps, mut last, mut lat) = (0u64, 0u64, 0u64, Vec::new());
            let pause = std::env::var("POLL_US").ok().and_then(|v| v.parse::<u64>().ok());
            while !stop.load(Ordering::Relaxed) {
                let Ok(Some(sample)) = sub.receive() else {
                    if let Some(us) = pause {
                        std::thread::sleep(Duration::from_micros(us));
                        continue;
                    }
                    std::thread::yield_now();
                    continue;
                };
                let now = wall_ns();
                let s = sample.payload();
                if measuring.load(Ordering::Relaxed) {
                    samples += 1;
                    if last != 0 && s.sequence != last + 1 {
                        gaps += 1;
                    }
                    lat.push(now.saturating_sub(s.sent_wall_ns) as f64 * 1e-3);
                }
                last = s.sequence;
                sent.lock().unwrap().insert(key(s.sim_time), s.sent_wall_ns);
            }
            (samples, gaps, lat)
        })
    };

    let ctx = ribbon_actuator::ros::context(domain, true).unwrap();
    let mut n = ctx
        .new_node(NodeName::new("/", "latency_probe").unwrap(), NodeOptions::new())
        .unwrap();
    let qos = ribbon_actuator::ros::default_qos();
    let t_state = ribbon_actuator::ros::topic(&n, "/", "state", "ribbon_actuator", "RibbonState", &qos).unwrap();
    let t_cmd = ribbon_actuator::ros::topic(&n, "/", "commands", "std_msgs", "Float64MultiArray", &qos).unwrap();
    let state = n.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
    let cmd = n.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .unwrap();
    let (dds_samples, dds_received) = rt.block_on(async {
        let mut states = Box::pin(state.async_stream());
        tokio::time::timeout(Duration::from_secs(20), states.next())
            .await
            .expect("the node answers");
        // A slow back-and-forth twist: 0.5 rad/s stages, setpoints +-0.3 rad every 1.2 s.
        let commander = tokio::spawn(async move {
            let mut k = 0;
            loop {
                let phi = if k % 2 == 0 { 0.3 } else { -0.3 };
                let m = msg::Float64MultiArray {
                    layout: Default::default(),
                    data: vec![phi, phi],
                };
                let _ = cmd.async_publish(m).await;
                k += 1;
                tokio::time::sleep(Duration::from_millis(1200)).await;
            }
        });
        // Warm-up, reading (and dropping) what arrives, so no backlog is measured.
        let warm = tokio::time::Instant::now() + Duration::from_millis(500);
        while tokio::time::Instant::now() < warm {
            let _ = tokio::time::timeout(Duration::from_millis(50), states.next()).await;
        }
        measuring.store(true, Ordering::Relaxed);
        let mut received = Vec::new();
        let end = tokio::time::Instant::now() + Duration::from_secs_f64(seconds);
        while tokio::time::Instant::now() < end {
            let Ok(Some(Ok((s, _)))) = tokio::time::timeout(Duration::from_secs(2), states.next()).await else {
                break;
            };
            received.push((key(s.sim_time), wall_ns()));
        }
        measuring.store(false, Ordering::Relaxed);
        commander.abort();
        (received.len() as u64, received)
    });
    stop.store(true, Ordering::Relaxed);
    let (shm_samples, shm_gaps, shm_latency_us) = shm.join().unwrap();
    let _ = node.kill();
    let _ = node.wait();
    let map = sent.lock().unwrap();
    let dds_latency_us = dds_received
        .iter()
        .filter_map(|(k, t)| map.get(k).map(|s| t.saturating_sub(*s) as f64 * 1e-3))
        .collect();
    RunResult {
        seconds,
        shm_samples,
        shm_gaps,
        shm_latency_us,
        dds_samples,
        dds_latency_us,
    }
}

fn main() {
    let seconds = 5.0;
    println!("| clock | path | samples/s | gaps | matched | latency median (us) | p99 (us) | max (us) |");
    println!("|---|---|---:|---:|---:|---:|---:|---:|");
    for (domain, clock) in [(72u16, "realtime"), (73, "fast")] {
        let mut r = run(domain, clock, seconds);
        let n_shm = r.shm_latency_us.len();
        println!(
            "| {clock} | iceoryx2 | {:.0} | {} | {n_shm} | {:.1} | {:.1} | {:.1} |",
            r.shm_samples as f64 / r.seconds,
            r.shm_gaps,
            quantile(&mut r.shm_latency_us, 0.5),
            quantile(&mut r.shm_latency_us, 0.99),
            quantile(&mut r.shm_latency_us, 1.0),
        );
        let n_dds = r.dds_latency_us.len();
        println!(
            "| {clock} | DDS `state` | {:.0} | - | {n_dds} | {:.1} | {:.1} | {:.1} |",
            r.dds_samples as f64 / r.seconds,
            quantile(&mut r.dds_latency_us, 0.5),
            quantile(&mut r.dds_latency_us, 0.99),
            quantile(&mut r.dds_latency_us, 1.0),
        );
    }
}
