//! Two hosts over standard DDS discovery, inside this machine: two network namespaces of
//! the test's own joined by a veth pair, each with loopback and one private address
//! (10.231.0.1/24, 10.231.0.2/24) and nothing else, so no packet can leave the machine. The
//! node runs on one, a controller on the other, both with `ROS_AUTOMATIC_DISCOVERY_RANGE
//! =SUBNET` and the same `ROS_DOMAIN_ID`: the controller commands the stages and sees
//! `joint_states` follow, with no code change. With `LOCALHOST` on both, the same pair does
//! not find each other.
//!
//! Needs root and iproute2 (`ip netns`), as the CI machines have. Domain 111.

mod common;

use common::runtime;
use futures::StreamExt;
use ribbon_actuator::ros::msg;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Turns [`controller_on_the_other_host`] into the controller, with the target (rad).
const CONTROLLER: &str = "RIBBON_HOSTS_CONTROLLER";

/// `ip ARGS`, which must succeed.
fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().expect("iproute2's ip");
    assert!(
        out.status.success(),
        "ip {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Two namespaces joined by a veth pair; deleted (with the pair) when dropped.
struct Hosts {
    names: [String; 2],
}

impl Hosts {
    fn new() -> Self {
        let id = std::process::id() % 100_000;
        let names = [format!("ra-h1-{id}"), format!("ra-h2-{id}")];
        let veth = [format!("rh1-{id}"), format!("rh2-{id}")];
        let hosts = Hosts { names: names.clone() };
        for n in &names {
            ip(&["netns", "add", n]);
            ip(&["-n", n, "link", "set", "lo", "up"]);
        }
        ip(&[
            "link", "add", &veth[0], "netns", &names[0], "type", "veth", "peer", "name", &veth[1], "netns", &names[1],
        ]);
        for (k, (n, v)) in names.iter().zip(&veth).enumerate() {
            ip(&["-n", n, "addr", "add", &format!("10.231.0.{}/24", k + 1), "dev", v]);
            ip(&["-n", n, "link", "set", v, "up"]);
            // DDS discovery is multicast (SPDP): its group reaches the peer over the pair.
            ip(&["-n", n, "route", "add", "224.0.0.0/4", "dev", v]);
        }
        hosts
    }

    /// `program args` in host `k` (0 or 1) with `env`.
    fn run(&self, k: usize, program: &str, args: &[&str], env: &[(&str, String)]) -> Child {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.names[k], program]).args(args);
        for (key, v) in env {
            c.env(key, v);
        }
        c.stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("ip netns exec")
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        for n in &self.names {
            let _ = Command::new("ip").args(["netns", "del", n]).status();
        }
    }
}

/// Not a test: the controller on the second host, run by re-running this binary there. It
/// commands both stages to the target and exits once `joint_states` shows them there, or
/// panics after 60 s.
#[test]
#[ignore = "a child process of the two-host test, not a test"]
fn controller_on_the_other_host() {
    let Ok(target) = std::env::var(CONTROLLER) else { return };
    let target: f64 = target.parse().unwrap();
    let domain = ribbon_actuator::ros::args::domain_id().unwrap();
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").ok();
    let (localhost, _) = ribbon_actuator::ros::args::discovery(range.as_deref(), None).unwrap();
    let ctx = ribbon_actuator::ros::context(domain, localhost).unwrap();
    let mut c = ctx
        .new_node(
            ros2_client::NodeName::new("/", "remote_controller").unwrap(),
            ros2_client::NodeOptions::new(),
        )
        .unwrap();
    let q = ribbon_actuator::ros::default_qos();
    let t = ribbon_actuator::ros::topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &q).unwrap();
    let cmd = c.create_publisher::<msg::Float64MultiArray>(&t, None).unwrap();
    let t = ribbon_actuator::ros::topic(&c, "/", "joint_states", "sensor_msgs", "JointState", &q).unwrap();
    let js = c.create_subscription::<msg::JointState>(&t, None).unwrap();
    runtime().block_on(async {
        tokio::spawn(c.spinner().unwrap().spin());
        let mut js = Box::pin(js.async_stream());
        let reached = tokio::time::timeout(Duration::from_secs(60), async {
            loop {
                let _ = cmd.publish(msg::Float64MultiArray {
                    layout: Default::default(),
                    data: vec![target, target],
                });
                let seen = tokio::time::timeout(Duration::from_millis(100), async {
                    while let Some(Ok((j, _))) = js.next().await {
                        if j.position.iter().all(|p| (p - target).abs() < 1e-9) {
                            return;
                        }
                    }
                })
                .await;
                if seen.is_ok() {
                    return;
                }
            }
        })
        .await;
        assert!(reached.is_ok(), "the stages did not reach {target} rad within 60 s");
    });
    println!("reached {target}");
}

/// The controller on host 1 against a node on host 0, both with discovery `range`: whether
/// the controller got the stages there, and the node's log.
fn across(hosts: &Hosts, range: &str, timeout: Duration) -> (bool, String) {
    let env = |extra: Vec<(&'static str, String)>| {
        let mut e = vec![
            ("ROS_DOMAIN_ID", "111".to_string()),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", range.to_string()),
        ];
        e.extend(extra);
        e
    };
    let mut node = hosts.run(
        0,
        env!("CARGO_BIN_EXE_ribbon_actuator"),
        &["--ros-args", "-p", "clock.mode:=fast", "-p", "iceoryx2.enabled:=false"],
        &env(vec![]),
    );
    let exe = std::env::current_exe().unwrap();
    let mut controller = hosts.run(
        1,
        exe.to_str().unwrap(),
        &[
            "controller_on_the_other_host",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ],
        &env(vec![(CONTROLLER, "0.3".into())]),
    );
    let start = std::time::Instant::now();
    let reached = loop {
        if let Some(status) = controller.try_wait().unwrap() {
            break status.success();
        }
        if start.elapsed() > timeout {
            let _ = controller.kill();
            let _ = controller.wait();
            break false;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let _ = node.kill();
    let out = node.wait_with_output().unwrap();
    (reached, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_controller_on_another_host_commands_the_node_over_subnet_discovery() {
    let hosts = Hosts::new();
    let (reached, log) = across(&hosts, "SUBNET", Duration::from_secs(90));
    assert!(
        reached,
        "no command across the hosts with SUBNET discovery; the node said:\n{log}"
    );
    assert!(!log.contains("loopback only"), "{log}");
    // LOCALHOST: each stays on its own loopback, and the pair does not find each other.
    let (reached, log) = across(&hosts, "LOCALHOST", Duration::from_secs(10));
    assert!(
        !reached,
        "LOCALHOST discovery reached the other host; the node said:\n{log}"
    );
    assert!(log.contains("loopback only"), "{log}");
}
