//! DDS Security over loopback: the node started with SROS2's settings
//! (`ROS_SECURITY_ENABLE=true`, `ROS_SECURITY_STRATEGY=Enforce`, `ROS_SECURITY_KEYSTORE`,
//! `--enclave /ribbon_actuator`) on a keystore from `config/security/make-keystore`, and
//! participants with and without enrolment, each secured by RustDDS's builtin plugins:
//! - the enrolled controller moves the stages and resets the node;
//! - the observer receives `joint_states` and `state`, and may not command;
//! - a plain participant, one with an identity from another CA, and one whose certificate
//!   has expired see nothing and command nothing.
//!
//! Domains 113-114.

mod common;

use common::{call, runtime};
use futures::StreamExt;
use ribbon_actuator::ros::msg;
use ribbon_actuator::ros::{default_qos, secure_context};
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::Duration;

/// A keystore with the test enclaves, made by the repository's script.
fn keystore(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ribbon-keystore-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/config/security/make-keystore");
    let out = Command::new(script)
        .arg(&dir)
        .arg("--test-extras")
        .output()
        .expect("make-keystore runs");
    assert!(
        out.status.success(),
        "make-keystore: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    dir
}

/// The node on `domain`, secured with the enclave /ribbon_actuator of `keystore`, Enforce.
struct SecureNode(Child);

impl SecureNode {
    fn start(domain: u16, keystore: &Path) -> Self {
        let child = Command::new(env!("CARGO_BIN_EXE_ribbon_actuator"))
            .args(["--ros-args", "--enclave", "/ribbon_actuator", "-p", "clock.mode:=fast"])
            .args(["-p", "iceoryx2.enabled:=false"])
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env("ROS_SECURITY_ENABLE", "true")
            .env("ROS_SECURITY_STRATEGY", "Enforce")
            .env("ROS_SECURITY_KEYSTORE", keystore)
            .spawn()
            .expect("the node starts");
        SecureNode(child)
    }
}

impl Drop for SecureNode {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// A participant's node on `domain`: enrolled in `enclave` of `keystore`, or plain.
fn participant(domain: u16, keystore: &Path, enclave: Option<&str>, name: &str) -> Result<ros2_client::Node, String> {
    let dir = enclave.map(|e| keystore.join("enclaves").join(e.trim_start_matches('/')));
    let ctx = secure_context(domain, true, dir.as_deref())?;
    ctx.new_node(
        ros2_client::NodeName::new("/", name).unwrap(),
        ros2_client::NodeOptions::new(),
    )
    .map_err(|e| format!("{e:?}"))
}

fn topic(n: &ros2_client::Node, name: &str, pkg: &str, ty: &str) -> ros2_client::dds::rustdds::Topic {
    ribbon_actuator::ros::topic(n, "/", name, pkg, ty, &default_qos()).unwrap()
}

/// The first `joint_states` of `n` whose stages are at `target` (rad), within `wait`.
async fn stages_at(
    js: &mut (impl futures::Stream<Item = msg::JointState> + Unpin),
    target: f64,
    wait: Duration,
) -> bool {
    tokio::time::timeout(wait, async {
        while let Some(j) = js.next().await {
            if j.position.iter().all(|p| (p - target).abs() < 1e-9) {
                return;
            }
        }
    })
    .await
    .is_ok()
}

fn joint_states(n: &mut ros2_client::Node) -> ros2_client::Subscription<msg::JointState> {
    let t = topic(n, "joint_states", "sensor_msgs", "JointState");
    n.create_subscription::<msg::JointState>(&t, None).unwrap()
}

/// The messages of `sub`, decoding errors skipped.
fn messages(
    sub: &ros2_client::Subscription<msg::JointState>,
) -> impl futures::Stream<Item = msg::JointState> + Unpin + '_ {
    Box::pin(sub.async_stream().filter_map(|r| async move { r.ok().map(|(m, _)| m) }))
}

/// Publishes `[target, target]` on `commands` every 50 ms for `how_long`.
async fn command(p: &ros2_client::Publisher<msg::Float64MultiArray>, target: f64, how_long: Duration) {
    let end = tokio::time::Instant::now() + how_long;
    while tokio::time::Instant::now() < end {
        let _ = p.publish(msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![target, target],
        });
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[test]
fn the_enrolled_controller_commands_and_resets_and_the_observer_only_listens() {
    let domain = 113;
    let ks = keystore("enrolled");
    let _node = SecureNode::start(domain, &ks);
    runtime().block_on(async {
        let mut c = participant(domain, &ks, Some("/controller"), "controller").expect("the controller's participant");
        let cmd = c
            .create_publisher::<msg::Float64MultiArray>(&topic(&c, "commands", "std_msgs", "Float64MultiArray"), None)
            .expect("the controller may publish commands");
        let js_sub = joint_states(&mut c);
        let mut js = messages(&js_sub);
        let reset =
            common::client::<msg::TriggerRequest, msg::TriggerResponse>(&mut c, "/", "reset", "std_srvs", "Trigger");
        tokio::spawn(c.spinner().unwrap().spin());
        // Discovery and authentication take a few seconds: keep commanding until seen.
        let moved = tokio::select! {
            _ = command(&cmd, 0.4, Duration::from_secs(60)) => false,
            seen = stages_at(&mut js, 0.4, Duration::from_secs(60)) => seen,
        };
        assert!(
            moved,
            "the enrolled controller's command did not move the stages in 60 s"
        );
        tokio::time::timeout(Duration::from_secs(60), reset.wait_for_service(&c))
            .await
            .expect("the reset service, within 60 s");
        let r = call(&reset, msg::TriggerRequest::default()).await;
        assert!(r.success, "{r:?}");
        assert!(
            stages_at(&mut js, 0.0, Duration::from_secs(30)).await,
            "the reset did not bring the stages back"
        );

        // The observer: joint_states and state reach it.
        let mut o = participant(domain, &ks, Some("/observer"), "observer").expect("the observer's participant");
        let o_js_sub = joint_states(&mut o);
        let mut o_js = messages(&o_js_sub);
        let st = o
            .create_subscription::<msg::RibbonState>(&topic(&o, "state", "ribbon_actuator", "RibbonState"), None)
            .unwrap();
        // Its permissions do not let it publish commands: the writer is refused.
        let o_cmd =
            o.create_publisher::<msg::Float64MultiArray>(&topic(&o, "commands", "std_msgs", "Float64MultiArray"), None);
        assert!(o_cmd.is_err(), "the observer could create a commands writer");
        tokio::spawn(o.spinner().unwrap().spin());
        let got = tokio::time::timeout(Duration::from_secs(60), o_js.next()).await;
        assert!(
            matches!(got, Ok(Some(_))),
            "the observer received no joint_states in 60 s"
        );
        let mut st = Box::pin(st.async_stream());
        let got = tokio::time::timeout(Duration::from_secs(30), st.next()).await;
        assert!(matches!(got, Ok(Some(Ok(_)))), "the observer received no state in 30 s");
    });
    let _ = std::fs::remove_dir_all(&ks);
}

#[test]
fn unenrolled_participants_see_nothing_and_command_nothing() {
    let domain = 114;
    let ks = keystore("unenrolled");
    let _node = SecureNode::start(domain, &ks);
    runtime().block_on(async {
        // The enrolled controller first: the node is up and answering.
        let mut c = participant(domain, &ks, Some("/controller"), "controller").unwrap();
        let cmd = c
            .create_publisher::<msg::Float64MultiArray>(&topic(&c, "commands", "std_msgs", "Float64MultiArray"), None)
            .unwrap();
        let js_sub = joint_states(&mut c);
        let mut js = messages(&js_sub);
        tokio::spawn(c.spinner().unwrap().spin());
        let moved = tokio::select! {
            _ = command(&cmd, 0.2, Duration::from_secs(60)) => false,
            seen = stages_at(&mut js, 0.2, Duration::from_secs(60)) => seen,
        };
        assert!(
            moved,
            "the enrolled controller's command did not move the stages in 60 s"
        );

        // A plain participant, one from another CA, one with an expired certificate: each
        // commands 0.9 rad for 8 s (the enrolled controller took under that to be heard)
        // and listens; none is heard, none hears.
        for (who, enclave) in [
            ("plain", None),
            ("stranger", Some("/stranger")),
            ("expired", Some("/expired")),
        ] {
            let mut p = match participant(domain, &ks, enclave, who) {
                Ok(p) => p,
                // Refused at once (its own documents do not validate): nothing to check.
                Err(e) => {
                    eprintln!("{who}: refused locally: {e}");
                    continue;
                }
            };
            let p_cmd = p.create_publisher::<msg::Float64MultiArray>(
                &topic(&p, "commands", "std_msgs", "Float64MultiArray"),
                None,
            );
            let p_js_sub = joint_states(&mut p);
            let mut p_js = messages(&p_js_sub);
            tokio::spawn(p.spinner().unwrap().spin());
            if let Ok(p_cmd) = &p_cmd {
                command(p_cmd, 0.9, Duration::from_secs(8)).await;
            } else {
                tokio::time::sleep(Duration::from_secs(8)).await;
            }
            let heard = tokio::time::timeout(Duration::from_millis(500), p_js.next()).await;
            assert!(heard.is_err(), "{who} received joint_states: {heard:?}");
            // The stages are where the controller left them.
            assert!(
                stages_at(&mut js, 0.2, Duration::from_secs(5)).await,
                "{who}'s command moved the stages"
            );
        }
    });
    let _ = std::fs::remove_dir_all(&ks);
}
