//! A co-located controller's view of the node: every simulation step's state from the
//! zero-copy iceoryx2 stream, read in place from shared memory.
//!
//! Start the node (README quick start), then:
//! `cargo run --release --example state_stream -- [SERVICE] [SECONDS]`
//! (defaults `/ribbon_actuator/state` and 5 s). Prints a line per 100 ms of sim time and a
//! summary: samples, gaps in the sequence numbers, and send-to-receipt latency.

use ribbon_actuator::stream::{MODE_DYNAMIC, StateSubscriber};
use std::time::{Duration, Instant};

fn main() {
    let mut args = std::env::args().skip(1);
    let service = args.next().unwrap_or_else(|| "/ribbon_actuator/state".into());
    let seconds: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let sub = match StateSubscriber::open(&service) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("state_stream: {e}");
            std::process::exit(1);
        }
    };
    println!("state_stream: reading {service} for {seconds} s");
    let start = Instant::now();
    let (mut count, mut gaps, mut last_seq, mut last_print) = (0u64, 0u64, 0u64, f64::NEG_INFINITY);
    let mut latencies_us = Vec::new();
    while start.elapsed().as_secs_f64() < seconds {
        let Ok(Some(sample)) = sub.receive() else {
            std::thread::sleep(Duration::from_micros(50));
            continue;
        };
        let received = ribbon_actuator::stream::wall_ns();
        let s = sample.payload();
        count += 1;
        if last_seq != 0 && s.sequence != last_seq + 1 {
            gaps += 1;
        }
        last_seq = s.sequence;
        latencies_us.push(received.saturating_sub(s.sent_wall_ns) as f64 * 1e-3);
        if s.sim_time - last_print >= 0.1 {
            last_print = s.sim_time;
            let mid = s.positions[s.pose_count as usize / 2];
            println!(
                "t = {:9.3} s  #{:8}  phi = ({:+.4}, {:+.4}) rad  tau = ({:+.3e}, {:+.3e}) N m  y0 = {:+.5} m  apex z = {:.5} m{}",
                s.sim_time,
                s.sequence,
                s.stage[0],
                s.stage[1],
                s.torque[0],
                s.torque[1],
                s.y0,
                mid[2],
                if s.mode == MODE_DYNAMIC { "  (dynamic)" } else { "" }
            );
        }
    }
    latencies_us.sort_by(f64::total_cmp);
    let pct = |q: f64| {
        latencies_us
            .get(((latencies_us.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    println!(
        "{count} samples, {gaps} gaps; latency send -> receipt (polling every 50 us): median {:.1} us, p99 {:.1} us",
        pct(0.5),
        pct(0.99)
    );
}
