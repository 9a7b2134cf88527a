//! A small controller that drives the `ribbon_actuator` node over DDS to snap the ribbon
//! periodically, the soft-robotics use case, and logs each snap's timing.
//!
//! Start the node, then this, on the same ROS domain and host:
//!
//! ```sh
//! ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST cargo run --release --bin ribbon_actuator
//! ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST cargo run --release --example cyclic_snapper -- 30 5
//! ```
//!
//! Arguments: the stage rate (deg/s, default 30) and the number of snaps to wait for
//! (default 5). Both stages turn together at that rate of wall-clock time (run the node in
//! its default realtime mode); the ribbon flips every 180 deg.

use futures::StreamExt;
use ribbon_actuator::ros::args::{domain_id, localhost_only};
use ribbon_actuator::ros::msg;
use ros2_client::{NodeName, NodeOptions};
use std::time::Duration;

fn main() {
    let mut args = std::env::args().skip(1);
    let rate: f64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(30.0);
    let wanted: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(5);
    let domain = domain_id().unwrap_or_else(|e| panic!("{e}"));
    let ctx = ribbon_actuator::ros::context(domain, localhost_only()).expect("DDS context");
    let mut node = ctx
        .new_node(NodeName::new("/", "cyclic_snapper").unwrap(), NodeOptions::new())
        .expect("node");
    let reliable = ribbon_actuator::ros::default_qos();
    let latched = ribbon_actuator::ros::latched_qos();
    let t_cmd =
        ribbon_actuator::ros::topic(&node, "/", "commands", "std_msgs", "Float64MultiArray", &reliable).unwrap();
    let t_state =
        ribbon_actuator::ros::topic(&node, "/", "state", "ribbon_actuator", "RibbonState", &reliable).unwrap();
    let t_snaps =
        ribbon_actuator::ros::topic(&node, "/", "snap_events", "ribbon_actuator", "SnapEvent", &latched).unwrap();
    let cmd = node.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
    let state = node.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
    let snaps = node.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let mut states = Box::pin(state.async_stream());
        let mut events = Box::pin(snaps.async_stream());
        println!("waiting for the node on ROS domain {domain} ...");
        let first = tokio::time::timeout(Duration::from_secs(30), states.next()).await;
        let Ok(Some(Ok((s, _)))) = first else {
            eprintln!("no node answered within 30 s");
            return;
        };
        let (start, phi0) = (std::time::Instant::now(), s.setpoint_left);
        println!("turning both stages at {rate} deg/s from {:.1} deg", phi0.to_degrees());
        let mut last: Option<f64> = None;
        let mut seen = 0;
        let mut latest: Option<msg::RibbonState> = None;
        let mut tick = tokio::time::interval(Duration::from_millis(10));
        while seen < wanted {
            tokio::select! {
                _ = tick.tick() => {
                    let phi = phi0 + rate.to_radians() * start.elapsed().as_secs_f64();
                    let _ = cmd.async_publish(msg::Float64MultiArray { layout: Default::default(), data: vec![phi, phi] }).await;
                }
                e = events.next() => {
                    let Some(Ok((e, _))) = e else { break };
                    let t = e.stamp.to_nanos() as f64 * 1e-9;
                    let interval = last.map_or(String::new(), |l| format!(", {:.3} s after the previous", t - l));
                    println!(
                        "snap {} ({}) at t = {t:.3} s, phi = {:.2} deg, released {:.3e} J, over in {:.1} t_b{interval}",
                        e.sequence, e.kind, e.phi_left.to_degrees(), e.energy_released, e.duration_over_tb
                    );
                    last = Some(t);
                    seen += 1;
                }
                s = states.next() => {
                    if let Some(Ok((s, _))) = s {
                        latest = Some(s);
                    }
                }
            }
        }
        // How the node kept time meanwhile (realtime mode).
        if let Some(s) = latest {
            println!(
                "node: real-time factor {:.3} over the last second, {} overrun control periods, sim time {:.3} s after {:.3} s of wall time",
                s.real_time_factor,
                s.overruns,
                s.sim_time,
                start.elapsed().as_secs_f64()
            );
        }
    });
}
