//! DDS Security over loopback: the node started with SROS2's settings
//! (`ROS_SECURITY_ENABLE=true`, `ROS_SECURITY_STRATEGY=Enforce`, `ROS_SECURITY_KEYSTORE`,
//! `--enclave /ribbon_actuator`) on a keystore from `config/security/make-keystore`, and
//! participants with and without enrolment, each secured by RustDDS's builtin plugins:
//! - the enrolled controller moves the stages and resets the node;
//! - the observer receives `joint_states` and `state`, and may not command;
//! - a plain participant, one with an identity from another CA, and one whose certificate
//!   has expired see nothing and command nothing.
//!
//! - with the governance's ENCRYPT, a capture of the loopback traffic (a raw socket in a
//!   network namespace of the test's own) holds no plaintext of a command value, where
//!   the same exchange without security does.
//!
//! - a start-up that cannot be secured names the file and what is wrong with it.
//!
//! Domains 113-116, 118, 119.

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

/// The node binary on `domain` (fast clock, no stream), secured with `enclave` of
/// `keystore` under `strategy`.
fn node_command(domain: u16, keystore: &Path, enclave: &str, strategy: &str) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ribbon_actuator"));
    c.args(["--ros-args", "--enclave", enclave, "-p", "clock.mode:=fast"])
        .args(["-p", "iceoryx2.enabled:=false"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", strategy)
        .env("ROS_SECURITY_KEYSTORE", keystore);
    c
}

impl SecureNode {
    fn start(domain: u16, keystore: &Path) -> Self {
        let child = node_command(domain, keystore, "/ribbon_actuator", "Enforce")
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
        // A command of the loop above can still be on its way and land after the reset (a
        // reset and a command in one control period: the reset first), putting the stages
        // back at 0.4; publishing has stopped, so a second reset cannot meet one. Three tries.
        let mut back = false;
        for _ in 0..3 {
            let r = call(&reset, msg::TriggerRequest::default()).await;
            assert!(r.success, "{r:?}");
            if stages_at(&mut js, 0.0, Duration::from_secs(20)).await {
                back = true;
                break;
            }
        }
        assert!(back, "the reset did not bring the stages back");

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

/// Turns [`commander_in_the_namespace`] into a commander: `domain,value,enclave_dir` (an
/// empty `enclave_dir` for a plain participant).
const COMMANDER: &str = "RIBBON_SECURITY_COMMANDER";

/// Not a test: a controller run inside the capture's network namespace by re-running this
/// test binary. It publishes `[value, value]` on `commands` every 20 ms until joint_states
/// shows the stages there, then exits (panics after 60 s).
#[test]
#[ignore = "a child process of the capture test, not a test"]
fn commander_in_the_namespace() {
    let Ok(spec) = std::env::var(COMMANDER) else { return };
    let mut parts = spec.splitn(3, ',');
    let domain: u16 = parts.next().unwrap().parse().unwrap();
    let value: f64 = parts.next().unwrap().parse().unwrap();
    let enclave = parts.next().filter(|e| !e.is_empty()).map(PathBuf::from);
    let ctx = secure_context(domain, true, enclave.as_deref()).unwrap();
    let mut c = ctx
        .new_node(
            ros2_client::NodeName::new("/", "controller").unwrap(),
            ros2_client::NodeOptions::new(),
        )
        .unwrap();
    let cmd = c
        .create_publisher::<msg::Float64MultiArray>(&topic(&c, "commands", "std_msgs", "Float64MultiArray"), None)
        .unwrap();
    let js_sub = joint_states(&mut c);
    runtime().block_on(async {
        let mut js = messages(&js_sub);
        tokio::spawn(c.spinner().unwrap().spin());
        let moved = tokio::select! {
            _ = command(&cmd, value, Duration::from_secs(60)) => false,
            seen = stages_at(&mut js, value, Duration::from_secs(60)) => seen,
        };
        assert!(moved, "the command did not move the stages in 60 s");
        // A little more traffic with the value in it, for the capture.
        command(&cmd, value, Duration::from_millis(500)).await;
    });
}

/// Runs the node and a commander of `value` in a fresh network namespace (loopback only),
/// secured with `keystore` or plain, capturing every UDP datagram on its loopback with a raw
/// socket; the captured payloads.
fn capture(domain: u16, keystore: Option<&Path>, value: f64) -> Vec<u8> {
    let ns = format!("ra-sec-{}-{domain}", std::process::id() % 100_000);
    let ip = |args: &[&str]| {
        let ok = Command::new("ip").args(args).status().is_ok_and(|s| s.success());
        assert!(ok, "ip {}", args.join(" "));
    };
    ip(&["netns", "add", &ns]);
    ip(&["-n", &ns, "link", "set", "lo", "up"]);
    let out = std::env::temp_dir().join(format!("{ns}.bin"));
    // The sniffer: every frame on lo for 40 s at most, UDP payloads appended to `out`.
    let sniffer = format!(
        "import socket, time\n\
         s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(3))\n\
         s.bind(('lo', 0)); s.settimeout(0.2)\n\
         f = open({out:?}, 'wb'); end = time.time() + 40\n\
         print('capturing', flush=True)\n\
         while time.time() < end:\n\
         \x20   try: frame = s.recv(65535)\n\
         \x20   except socket.timeout: continue\n\
         \x20   if len(frame) > 42 and frame[23] == 17: f.write(frame[42:]); f.flush()\n"
    );
    let in_ns = |program: &str| {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &ns, program]);
        c
    };
    let mut sniff = in_ns("python3")
        .args(["-c", &sniffer])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("python3");
    // The node starts only once the sniffer's socket is bound (it says so).
    let mut said = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(sniff.stdout.take().unwrap()), &mut said).unwrap();
    assert_eq!(said.trim(), "capturing", "the sniffer did not start");
    let mut node = in_ns(env!("CARGO_BIN_EXE_ribbon_actuator"));
    node.args([
        "--ros-args",
        "--enclave",
        "/ribbon_actuator",
        "-p",
        "clock.mode:=fast",
        "-p",
        "iceoryx2.enabled:=false",
    ])
    .env("ROS_DOMAIN_ID", domain.to_string())
    .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    .stderr(std::process::Stdio::null());
    if let Some(ks) = keystore {
        node.env("ROS_SECURITY_ENABLE", "true")
            .env("ROS_SECURITY_STRATEGY", "Enforce")
            .env("ROS_SECURITY_KEYSTORE", ks);
    }
    let mut node = node.spawn().expect("the node");
    let enclave = keystore.map_or(String::new(), |k| k.join("enclaves/controller").display().to_string());
    let exe = std::env::current_exe().unwrap();
    let commander = in_ns(exe.to_str().unwrap())
        .args(["commander_in_the_namespace", "--exact", "--ignored", "--test-threads=1"])
        .env(COMMANDER, format!("{domain},{value},{enclave}"))
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .status();
    let _ = node.kill();
    let _ = node.wait();
    let _ = sniff.kill();
    let _ = sniff.wait();
    let _ = Command::new("ip").args(["netns", "del", &ns]).status();
    assert!(commander.is_ok_and(|s| s.success()), "the commander failed");
    let bytes = std::fs::read(&out).unwrap_or_default();
    let _ = std::fs::remove_file(&out);
    bytes
}

#[test]
fn encrypted_traffic_shows_no_plaintext_command() {
    // A value whose 8 bytes (little-endian f64, as CDR carries it) are unlikely by chance.
    let value = 0.123_456_789_012_345_6_f64;
    let needle = value.to_le_bytes();
    let contains = |hay: &[u8]| hay.windows(8).any(|w| w == needle);
    // The control: without security the capture holds the value (the capture works).
    let plain = capture(115, None, value);
    assert!(
        contains(&plain),
        "the plain capture ({} bytes) lacks the command value",
        plain.len()
    );
    // With the keystore's governance (ENCRYPT): the same exchange, no plaintext of it.
    let ks = keystore("capture");
    let secured = capture(116, Some(&ks), value);
    assert!(secured.len() > 10_000, "too little captured ({} bytes)", secured.len());
    assert!(
        !contains(&secured),
        "the encrypted capture carries the command value in plaintext"
    );
    let _ = std::fs::remove_dir_all(&ks);
}

/// The node's exit status and standard error when started on `keystore` with `enclave` and
/// `strategy`, within 60 s (a start that does not end is stopped and reported as running).
fn start_up(domain: u16, keystore: &Path, enclave: &str, strategy: &str) -> (Option<i32>, String) {
    let mut child = node_command(domain, keystore, enclave, strategy)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the node starts");
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    (code, err)
}

#[test]
fn a_start_up_that_cannot_be_secured_names_the_file_and_what_is_wrong() {
    // docs/node.md, Security: before DDS Security uses the enclave, the node looks at its
    // documents (src/ros/enclave.rs) so that a failure says which file is wrong and how. With
    // Enforce it does not start (exit 2); with Permissive it warns with the same reason and
    // runs without security. Each case is one file of the good enclave changed.
    let ks = keystore("failures");
    let enclaves = ks.join("enclaves");
    let good = enclaves.join("ribbon_actuator");
    let variant = |name: &str, change: &dyn Fn(&Path)| {
        let dir = enclaves.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        for f in ribbon_actuator::ros::args::ENCLAVE_FILES {
            std::fs::copy(good.join(f), dir.join(f)).unwrap();
        }
        change(&dir);
        format!("/{name}")
    };
    // One byte of a signed document's content changed (a space in its first tag).
    let tamper = |file: &'static str, tag: &'static str| {
        move |dir: &Path| {
            let p = dir.join(file);
            let text = std::fs::read_to_string(&p).unwrap();
            assert!(text.contains(tag), "{file} has {tag}");
            std::fs::write(&p, text.replacen(tag, &format!("{} >", &tag[..tag.len() - 1]), 1)).unwrap();
        }
    };
    let cases = [
        (
            variant("changed_permissions", &tamper("permissions.p7s", "<permissions>")),
            "permissions.p7s: its signature does not verify",
        ),
        (
            variant("changed_governance", &tamper("governance.p7s", "<domain_access_rules>")),
            "governance.p7s: its signature does not verify",
        ),
        (
            // The identity of another CA, under the node's CA certificate.
            variant("foreign_identity", &|dir: &Path| {
                for f in ["cert.pem", "key.pem"] {
                    std::fs::copy(enclaves.join("stranger").join(f), dir.join(f)).unwrap();
                }
            }),
            "cert.pem: the certificate of CN=/stranger is not signed by the identity CA",
        ),
        (
            variant("wrong_key", &|dir: &Path| {
                std::fs::copy(enclaves.join("controller").join("key.pem"), dir.join("key.pem")).unwrap();
            }),
            "key.pem: not the private key of cert.pem",
        ),
        (
            "/expired".to_string(),
            "cert.pem: the certificate of CN=/expired expired on",
        ),
    ];
    for (enclave, reason) in &cases {
        let (code, err) = start_up(119, &ks, enclave, "Enforce");
        assert_eq!(code, Some(2), "{enclave}: {err}");
        assert!(
            err.contains(reason) && err.contains("Enforce: not starting unsecured"),
            "{enclave}: {err}"
        );
    }
    // Permissive: the same reason, then the node runs, unsecured: a plain participant sees its
    // joint_states.
    let mut node = node_command(118, &ks, &cases[0].0, "Permissive")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the node starts");
    // Its log read on a thread of its own (a pipe nobody reads would fill and block it).
    let (tx, rx) = std::sync::mpsc::channel();
    let err = node.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufRead::lines(std::io::BufReader::new(err)).map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let warning = rx
        .iter()
        .take(5)
        .find(|l| l.contains("Permissive"))
        .expect("the Permissive warning");
    assert!(
        warning.contains(cases[0].1) && warning.contains("Permissive: running WITHOUT security"),
        "{warning}"
    );
    runtime().block_on(async {
        let mut plain = participant(118, &ks, None, "plain_observer").unwrap();
        let spinner = plain.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let js = joint_states(&mut plain);
        let got = tokio::time::timeout(Duration::from_secs(60), messages(&js).next()).await;
        assert!(got.is_ok(), "the Permissive node runs unsecured");
    });
    let _ = node.kill();
    let _ = node.wait();
    let _ = std::fs::remove_dir_all(&ks);
}
