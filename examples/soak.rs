//! The soak: snap cycles driven over DDS, the node in fast mode, its stages at their speed
//! limit, and what must stay the same over all of them.
//!
//! ```sh
//! ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=40 \
//!   cargo run --release --example soak -- CYCLES OUT_DIR
//! ```
//!
//! It starts `target/release/ribbon_actuator` (or `$RIBBON_NODE_BIN`) with `clock.mode:=fast`
//! and the default ribbon, then runs CYCLES cycles: both stages to 180 deg at the speed limit
//! (the flip at the fold, 115.6 deg), straight back to 0 deg (the flip back at the inverted
//! branch's fold, 64.4 deg), held there until the motion settles. Per cycle it records the
//! onsets of its two events, the elastic energy at rest at 0 deg and the node's resident
//! memory; it writes `OUT_DIR/soak.csv` as it goes (a soak cut short keeps what it measured),
//! then `OUT_DIR/soak.json` (the summary and the checks) and `OUT_DIR/soak.svg`.
//!
//! The checks (the issue's): every event arrives (2 per cycle), the onsets stay constant to
//! 1e-6 deg, the energy at each return to 0 deg within 1e-9 relative of the first, the RSS
//! flat after warm-up (the first tenth of the cycles) within 1 MB. Exit 0 when all hold.
//! Events are checked as they come (order, kind); `soak --report OUT_DIR` summarizes the
//! CSV of a soak that was cut short.

use futures::StreamExt;
use ribbon_actuator::ros::args::{domain_id, localhost_only};
use ribbon_actuator::ros::msg;
use ros2_client::{NodeName, NodeOptions};
use std::io::Write;
use std::time::{Duration, Instant};

/// One cycle's record.
#[derive(Debug, Clone, Copy)]
struct Cycle {
    index: usize,
    up_deg: f64,
    down_deg: f64,
    energy: f64,
    rss_kb: u64,
    wall_s: f64,
}

/// The node's resident set (kB), from /proc.
fn rss_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

/// The records of a soak's CSV (a finished one, or one cut short).
fn read_csv(path: &std::path::Path) -> Vec<Cycle> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some(Cycle {
                index: f.first()?.parse().ok()?,
                up_deg: f.get(1)?.parse().ok()?,
                down_deg: f.get(2)?.parse().ok()?,
                energy: f.get(3)?.parse().ok()?,
                rss_kb: f.get(4)?.parse().ok()?,
                wall_s: f.get(5)?.parse().ok()?,
            })
        })
        .collect()
}

fn main() {
    let mut args = std::env::args().skip(1);
    if let Some(dir) = std::env::args()
        .nth(2)
        .filter(|_| std::env::args().nth(1).as_deref() == Some("--report"))
    {
        // `soak --report OUT_DIR`: the summary and chart of the cycles in OUT_DIR/soak.csv.
        let dir = std::path::PathBuf::from(dir);
        let records = read_csv(&dir.join("soak.csv"));
        assert!(!records.is_empty(), "no cycles recorded");
        let wall = records.last().map_or(0.0, |c| c.wall_s);
        let summary = summarize(&records, wall);
        std::fs::write(dir.join("soak.json"), serde_json::to_string_pretty(&summary).unwrap()).unwrap();
        draw(&dir.join("soak.svg"), &records).expect("chart");
        println!("{}", serde_json::to_string_pretty(&summary).unwrap());
        return;
    }
    let cycles: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(100);
    let out = std::path::PathBuf::from(args.next().unwrap_or_else(|| "target/soak".into()));
    std::fs::create_dir_all(&out).expect("output folder");
    let domain = domain_id().unwrap_or_else(|e| panic!("{e}"));
    assert!(localhost_only(), "set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST");
    let bin = std::env::var("RIBBON_NODE_BIN").unwrap_or_else(|_| "target/release/ribbon_actuator".into());
    let log = std::fs::File::create(out.join("node.log")).expect("node log");
    let mut node_proc = std::process::Command::new(&bin)
        // A node name of its own: the iceoryx2 stream is shared memory, which no network
        // namespace separates, so a test's stream subscriber elsewhere on the machine would
        // otherwise attach to this node's service (and its 1000-sample queue, 14 MB, would
        // count in this node's memory).
        .args(["--ros-args", "-p", "clock.mode:=fast", "-r", "__node:=ribbon_soak"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .unwrap_or_else(|e| panic!("{bin}: {e}"));
    let pid = node_proc.id();

    let ctx = ribbon_actuator::ros::context(domain, true).expect("DDS context");
    let mut node = ctx
        .new_node(NodeName::new("/", "soak").unwrap(), NodeOptions::new())
        .expect("node");
    let reliable = ribbon_actuator::ros::default_qos();
    let latched = ribbon_actuator::ros::latched_qos();
    let topic = |name: &str, pkg: &str, ty: &str, q: &ros2_client::QosProfile| {
        ribbon_actuator::ros::topic(&node, "/", name, pkg, ty, q).unwrap()
    };
    let t_cmd = topic("commands", "std_msgs", "Float64MultiArray", &reliable);
    let t_js = topic("joint_states", "sensor_msgs", "JointState", &reliable);
    let t_state = topic("state", "ribbon_actuator", "RibbonState", &reliable);
    let t_snaps = topic("snap_events", "ribbon_actuator", "SnapEvent", &latched);
    let cmd = node.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
    let js = node.create_subscription::<msg::JointState>(&t_js, None).unwrap();
    let state = node.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
    let snaps = node.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
    let spinner = node.spinner().unwrap();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap();
    let mut csv = std::fs::File::create(out.join("soak.csv")).expect("csv");
    writeln!(csv, "cycle,up_deg,down_deg,energy_at_zero_j,rss_kb,wall_s").unwrap();
    let start = Instant::now();
    let records: Vec<Cycle> = rt.block_on(async {
        tokio::spawn(spinner.spin());
        // Events and the latest state, as they arrive.
        let events = std::sync::Arc::new(std::sync::Mutex::new(Vec::<msg::SnapEvent>::new()));
        let latest = std::sync::Arc::new(std::sync::Mutex::new(None::<msg::RibbonState>));
        let (ev, st) = (events.clone(), latest.clone());
        tokio::spawn(async move {
            let mut s = Box::pin(snaps.async_stream());
            while let Some(r) = s.next().await {
                if let Ok((e, _)) = r {
                    ev.lock().unwrap().push(e);
                }
            }
        });
        tokio::spawn(async move {
            let mut s = Box::pin(state.async_stream());
            while let Some(r) = s.next().await {
                if let Ok((m, _)) = r {
                    *st.lock().unwrap() = Some(m);
                }
            }
        });
        let mut js = Box::pin(js.async_stream());
        // Commands the stages to `target` (resent every 50 ms: latest wins, and the first may
        // precede discovery) until joint_states shows them there at rest.
        let mut go = async |target: f64| loop {
            let m = msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![target, target],
            };
            cmd.async_publish(m).await.expect("publish");
            let arrived = tokio::time::timeout(Duration::from_millis(50), async {
                while let Some(Ok((j, _))) = js.next().await {
                    if (j.position[0] - target).abs() < 1e-9 && j.velocity == [0.0, 0.0] {
                        return;
                    }
                }
                panic!("joint_states ended");
            })
            .await;
            if arrived.is_ok() {
                return;
            }
        };
        let mut out = Vec::new();
        for index in 0..cycles {
            go(std::f64::consts::PI).await;
            go(0.0).await;
            // At rest at 0: the state says quasi-static, and both events of the cycle are in.
            let wait = Instant::now();
            let energy = loop {
                let s = latest.lock().unwrap().clone();
                let n = events.lock().unwrap().len();
                if let Some(s) = s
                    && s.mode == "quasi-static"
                    && s.phi_left.abs() < 1e-9
                    && s.speed_left == 0.0
                    && n >= 2 * (index + 1)
                {
                    break s.elastic_energy;
                }
                assert!(
                    wait.elapsed() < Duration::from_secs(120),
                    "cycle {index}: not at rest with both events within 120 s ({n} events)"
                );
                tokio::time::sleep(Duration::from_millis(5)).await;
            };
            let ev = events.lock().unwrap();
            let (up, down) = (&ev[2 * index], &ev[2 * index + 1]);
            // In order, none lost, both flips (checked as they come: a soak cut short has
            // checked every cycle it reports).
            for (k, e) in [(2 * index, up), (2 * index + 1, down)] {
                assert_eq!(e.sequence as usize, k + 1, "event {k} out of order or lost: {e:?}");
                assert_eq!(e.kind, "flip", "event {k}: {e:?}");
            }
            let c = Cycle {
                index,
                up_deg: up.phi_left.to_degrees(),
                down_deg: down.phi_left.to_degrees(),
                energy,
                rss_kb: rss_kb(pid),
                wall_s: start.elapsed().as_secs_f64(),
            };
            drop(ev);
            writeln!(
                csv,
                "{},{:.12},{:.12},{:.15e},{},{:.3}",
                c.index, c.up_deg, c.down_deg, c.energy, c.rss_kb, c.wall_s
            )
            .unwrap();
            if index % 100 == 0 {
                eprintln!(
                    "cycle {index}: flips at {:.6} / {:.6} deg, E(0) = {:.6e} J, RSS {} kB, {:.0} s",
                    c.up_deg, c.down_deg, c.energy, c.rss_kb, c.wall_s
                );
            }
            out.push(c);
        }
        assert_eq!(
            events.lock().unwrap().len(),
            2 * cycles,
            "two events per cycle, no more"
        );
        out
    });
    let _ = node_proc.kill();
    let _ = node_proc.wait();
    let summary = summarize(&records, start.elapsed().as_secs_f64());
    std::fs::write(out.join("soak.json"), serde_json::to_string_pretty(&summary).unwrap()).unwrap();
    draw(&out.join("soak.svg"), &records).expect("chart");
    println!("{}", serde_json::to_string_pretty(&summary).unwrap());
    if summary["all_hold"] != true {
        std::process::exit(1);
    }
}

/// The summary and the checks.
fn summarize(r: &[Cycle], wall: f64) -> serde_json::Value {
    let first = r[0];
    let spread = |f: fn(&Cycle) -> f64| {
        let (lo, hi) = r
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
        hi - lo
    };
    let up = spread(|c| c.up_deg);
    let down = spread(|c| c.down_deg);
    let energy = r
        .iter()
        .map(|c| ((c.energy - first.energy) / first.energy).abs())
        .fold(0.0, f64::max);
    let warm = r.len() / 10;
    let after: Vec<u64> = r[warm..].iter().map(|c| c.rss_kb).collect();
    let rss_lo = after.iter().copied().min().unwrap_or(0);
    let rss_hi = after.iter().copied().max().unwrap_or(0);
    let checks = serde_json::json!({
        "events_two_per_cycle": true,
        "onsets_within_1e-6_deg": up <= 1e-6 && down <= 1e-6,
        "energy_within_1e-9": energy <= 1e-9,
        "rss_flat_within_1_mb": rss_hi - rss_lo <= 1024,
    });
    let all = checks.as_object().unwrap().values().all(|v| v == true);
    serde_json::json!({
        "cycles": r.len(),
        "events": 2 * r.len(),
        "wall_s": wall,
        "up_deg": first.up_deg,
        "down_deg": first.down_deg,
        "up_spread_deg": up,
        "down_spread_deg": down,
        "energy_at_zero_j": first.energy,
        "energy_max_rel_change": energy,
        "warm_up_cycles": warm,
        "rss_kb_after_warm_up": [rss_lo, rss_hi],
        "rss_kb_first": first.rss_kb,
        "checks": checks,
        "all_hold": all,
    })
}

/// Onsets' deviation from the first cycle's and the node's RSS against the cycle.
fn draw(path: &std::path::Path, r: &[Cycle]) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let root = SVGBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let (a, b) = root.split_horizontally(500);
    let n = r.len() as f64;
    let dev: Vec<(f64, f64, f64)> = r
        .iter()
        .map(|c| (c.index as f64, c.up_deg - r[0].up_deg, c.down_deg - r[0].down_deg))
        .collect();
    let m = dev.iter().map(|d| d.1.abs().max(d.2.abs())).fold(1e-9, f64::max) * 1.5;
    let mut c1 = ChartBuilder::on(&a)
        .caption("onset - first cycle's (deg)", ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n, -m..m)?;
    c1.configure_mesh()
        .x_desc("cycle")
        .y_label_formatter(&|y| format!("{y:.1e}"))
        .draw()?;
    c1.draw_series(LineSeries::new(dev.iter().map(|d| (d.0, d.1)), BLUE))?
        .label("flip at 115.6 deg")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLUE));
    c1.draw_series(LineSeries::new(dev.iter().map(|d| (d.0, d.2)), RED))?
        .label("flip back at 64.4 deg")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RED));
    c1.configure_series_labels().border_style(BLACK).draw()?;
    let lo = r.iter().map(|c| c.rss_kb).min().unwrap_or(0) as f64 / 1024.0;
    let hi = r.iter().map(|c| c.rss_kb).max().unwrap_or(0) as f64 / 1024.0;
    let mut c2 = ChartBuilder::on(&b)
        .caption("node resident memory (MB)", ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n, (lo - 1.0)..(hi + 1.0))?;
    c2.configure_mesh().x_desc("cycle").draw()?;
    c2.draw_series(LineSeries::new(
        r.iter().map(|c| (c.index as f64, c.rss_kb as f64 / 1024.0)),
        BLACK,
    ))?;
    root.present()?;
    Ok(())
}
