//! What the copies of the simulation cost that the realtime node keeps while it runs ahead
//! (docs/node.md, "Running ahead"): one before a period once the periods since the last
//! copy took `REPLAY_WORK` of work. The bytes a copy allocates, the wall time it takes,
//! the share of periods that keep one, the bytes a full lead (0.25 s) of them holds, against
//! the periods' own work, while both stages turn to 180 deg at the speed limit through the
//! flip and its ringing (3 s). The copies are kept as long as a full lead, the oldest freed,
//! as in the node.
//!
//! `cargo run --release --example core_copy [-- N...]` (default 50 100)

use ribbon_actuator::actuator::Actuator;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::ros::node::sim_thread::{CONTROL_PERIOD, LEAD, REPLAY_WORK};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The system allocator, counting the bytes it hands out.
struct Counting;

static BYTES: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        BYTES.fetch_add(layout.size(), Ordering::Relaxed);
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, passed on.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The `q`-quantile of sorted `v`.
fn quantile(v: &[f64], q: f64) -> f64 {
    v[((v.len() as f64 - 1.0) * q).round() as usize]
}

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let sizes = if sizes.is_empty() { vec![50, 100] } else { sizes };
    let lead = (LEAD / CONTROL_PERIOD) as usize;
    println!(
        "a copy once the periods since the last took {} us of work, kept for {lead} periods; times in us",
        REPLAY_WORK.as_micros()
    );
    println!(
        "{:>4} {:>10} {:>8} {:>8} {:>8} {:>8} {:>12} {:>8} {:>10}",
        "N", "bytes", "mean", "p50", "p99", "max", "period mean", "copied", "lead MB"
    );
    for n in sizes {
        let mut cfg = SimConfig::default_config();
        cfg.segments = n;
        let mut a = Actuator::new(&cfg, 4.0 * std::f64::consts::PI).expect("the default ribbon");
        a.defer_landings(true);
        a.command([std::f64::consts::PI; 2]);
        let mut ring = std::collections::VecDeque::new();
        let (mut copies, mut periods, mut bytes, mut most) = (Vec::new(), Vec::new(), 0, 0);
        let mut since_copy = None;
        for k in 0..3000 {
            if a.landing_ready() {
                a.take_landing();
            }
            if since_copy.is_none_or(|w| w >= REPLAY_WORK) {
                let b0 = BYTES.load(Ordering::Relaxed);
                let t = Instant::now();
                ring.push_back((k, Box::new(a.clone())));
                copies.push(t.elapsed().as_secs_f64() * 1e6);
                bytes = BYTES.load(Ordering::Relaxed) - b0;
                since_copy = Some(std::time::Duration::ZERO);
                while ring.front().is_some_and(|(j, _)| j + lead <= k) {
                    ring.pop_front();
                }
                most = most.max(ring.len() * bytes);
            }
            let t = Instant::now();
            let _ = a.period(CONTROL_PERIOD);
            let _ = a.view();
            let _ = a.take_events();
            since_copy = since_copy.map(|w| w + t.elapsed());
            periods.push(t.elapsed().as_secs_f64() * 1e6);
        }
        let mean = copies.iter().sum::<f64>() / copies.len() as f64;
        copies.sort_by(f64::total_cmp);
        println!(
            "{n:>4} {bytes:>10} {mean:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>12.1} {:>7.0}% {:>10.1}",
            quantile(&copies, 0.5),
            quantile(&copies, 0.99),
            copies[copies.len() - 1],
            periods.iter().sum::<f64>() / periods.len() as f64,
            100.0 * copies.len() as f64 / periods.len() as f64,
            most as f64 / 1e6
        );
    }
}
