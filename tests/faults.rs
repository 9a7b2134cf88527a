//! Faults the node must ride out, over loopback DDS, losing nothing it promised
//! (docs/RELIABILITY.md says what "lost" means for each topic):
//! - a controller SIGKILLed mid-command and another started;
//! - the node SIGKILLed under load and restarted: a clean rejoin, the iceoryx2 stream back,
//!   `snap_events` history served to a late joiner;
//! - a reader that never reads, on every topic, at 1000 Hz;
//! - 100 participants joining and leaving the domain;
//! - the stages commanded across the whole `command.max_angle` range;
//! - the node's standard error closed (the launcher that read it gone), or full and never
//!   read;
//! - a control period that runs for seconds (a configuration far outside the physical): a
//!   reset and the stop do not wait for its end, and the recording replays as it ran;
//! - SIGTERM (`kill`, `docker stop`, systemd): as clean a shutdown as Ctrl-C;
//! - a full disk under a recording: the recording stops, the node does not.
//!
//! Domains 104-108, 117, 120-123.

mod common;

use common::{NodeProcess, call, client, controller, matched, replay_check, runtime, subscribe, topic};
use futures::StreamExt;
use ribbon_actuator::ros::msg;
use ribbon_actuator::ros::{default_qos, latched_qos};
use std::time::{Duration, Instant};

/// The environment variable that turns [`commander_process`] into a commander.
const COMMANDER: &str = "RIBBON_FAULTS_COMMANDER";

/// Not a test: the controller process of [`a_controller_killed_mid_command_is_replaced`],
/// started by re-running this test binary with `COMMANDER=domain,target_rad`. It publishes
/// `[target, target]` on `commands` at 1 kHz until killed.
#[test]
#[ignore = "a child process of the fault tests, not a test"]
fn commander_process() {
    let Ok(spec) = std::env::var(COMMANDER) else { return };
    let (domain, target) = spec.split_once(',').expect("domain,target");
    let (domain, target): (u16, f64) = (domain.parse().unwrap(), target.parse().unwrap());
    let mut c = controller(domain);
    let t = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &default_qos());
    let cmd = c.create_publisher::<msg::Float64MultiArray>(&t, None).unwrap();
    runtime().block_on(async {
        let mut tick = tokio::time::interval(Duration::from_millis(1));
        loop {
            tick.tick().await;
            let m = msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![target, target],
            };
            let _ = cmd.async_publish(m).await;
        }
    });
}

/// A commander process on `domain` sending `target` (rad); killed when dropped.
struct Commander(std::process::Child);

impl Commander {
    fn start(domain: u16, target: f64) -> Self {
        let child = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "commander_process",
                "--exact",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(COMMANDER, format!("{domain},{target}"))
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        Commander(child)
    }

    /// SIGKILL, as a crash.
    fn kill(mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Drop for Commander {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Waits (up to `limit`) for a `joint_states` that satisfies `ok`; returns it.
async fn joint_state_where<S>(js: &mut S, limit: Duration, ok: impl Fn(&msg::JointState) -> bool) -> msg::JointState
where
    S: futures::Stream<Item = ros2_client::ReadResult<(msg::JointState, ros2_client::MessageInfo)>> + Unpin,
{
    message_where(js, "joint_states", limit, ok).await
}

/// Waits (up to `limit`) for a message on `topic` (named in the panic) that satisfies `ok`;
/// returns it.
async fn message_where<M, S>(stream: &mut S, topic: &str, limit: Duration, ok: impl Fn(&M) -> bool) -> M
where
    S: futures::Stream<Item = ros2_client::ReadResult<(M, ros2_client::MessageInfo)>> + Unpin,
{
    let found = tokio::time::timeout(limit, async {
        while let Some(r) = stream.next().await {
            if let Ok((m, _)) = r
                && ok(&m)
            {
                return m;
            }
        }
        panic!("{topic} ended");
    })
    .await;
    found.unwrap_or_else(|_| panic!("no such {topic} within {limit:?}"))
}

#[test]
fn a_controller_killed_mid_command_is_replaced_and_the_node_follows_the_new_one() {
    let domain = 104;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast"]);
    runtime().block_on(async {
        let mut c = controller(domain);
        let t_js = topic(&c, "/", "joint_states", "sensor_msgs", "JointState", &default_qos());
        let js = c.create_subscription::<msg::JointState>(&t_js, None).unwrap();
        let mut js = Box::pin(js.async_stream());
        // The first controller drives toward 3 rad; it is killed while the stages move.
        let first = Commander::start(domain, 3.0);
        joint_state_where(&mut js, Duration::from_secs(30), |j| j.position[0] > 0.5).await;
        first.kill();
        // The node goes on (its clock and joint_states), holding the last setpoint: the stages
        // arrive at 3 rad and stay.
        joint_state_where(&mut js, Duration::from_secs(30), |j| {
            (j.position[0] - 3.0).abs() < 1e-9 && j.velocity == [0.0, 0.0]
        })
        .await;
        // A new controller takes over at once (latest wins): back to 1 rad.
        let _second = Commander::start(domain, 1.0);
        let j = joint_state_where(&mut js, Duration::from_secs(30), |j| {
            (j.position[0] - 1.0).abs() < 1e-9 && j.velocity == [0.0, 0.0]
        })
        .await;
        assert!(j.position.iter().chain(&j.effort).all(|x| x.is_finite()));
    });
}

#[test]
fn a_node_killed_under_load_rejoins_cleanly_with_its_stream_and_event_history() {
    let domain = 105;
    // A node name of this test's own: the iceoryx2 stream is shared memory, which no
    // network namespace separates, so the default name would meet other runs' nodes.
    let name = format!("faults_restart_{}", std::process::id());
    let args: Vec<String> = ["-p", "clock.mode:=fast", "-p", "stage.max_speed:=3.0", "-r"]
        .iter()
        .map(|s| s.to_string())
        .chain([format!("__node:={name}")])
        .collect();
    let node = NodeProcess::spawn(domain, &args);
    // Load: a commander at 1 kHz toward the fold and beyond (3 rad = 172 deg: one flip).
    let _load = Commander::start(domain, 3.0);
    // The stream of this node's name (it was the default name's, which this node does not
    // use: the test passed only while another test's node published there).
    let stream = ribbon_actuator::stream::StateSubscriber::open(&ribbon_actuator::stream::service_name("/", &name))
        .expect("the stream opens");
    runtime().block_on(async {
        let mut c = controller(domain);
        let t_js = topic(&c, "/", "joint_states", "sensor_msgs", "JointState", &default_qos());
        let js = c.create_subscription::<msg::JointState>(&t_js, None).unwrap();
        let mut js = Box::pin(js.async_stream());
        joint_state_where(&mut js, Duration::from_secs(30), |j| j.position[0] > 0.5).await;
        node.crash();
        // What the killed node sent before it died, drained: what arrives later is the new one's.
        while let Ok(Some(_)) = stream.receive() {}
        // Restarted on the same domain, same name, while the commander keeps sending.
        let _node = NodeProcess::spawn(domain, &args);
        // A clean rejoin: joint_states of the new node (its clock from 0) reaching the target.
        joint_state_where(&mut js, Duration::from_secs(60), |j| {
            (j.position[0] - 3.0).abs() < 1e-9 && j.velocity == [0.0, 0.0]
        })
        .await;
        // The stream is back: the new node's steps arrive.
        let deadline = Instant::now() + Duration::from_secs(30);
        let mut got = None;
        while Instant::now() < deadline && got.is_none() {
            if let Ok(Some(s)) = stream.receive() {
                got = Some(*s.payload());
            } else {
                tokio::time::sleep(Duration::from_millis(5)).await;
            }
        }
        let s = got.expect("the restarted node's stream");
        assert!(s.sim_time.is_finite() && s.segments == 50);
        // The new node's snap (the ramp to 3 rad crossed the fold once) reaches a reader that
        // joins after it: transient local, from the restarted node.
        let mut late = controller(domain);
        let t = topic(
            &late,
            "/",
            "snap_events",
            "ribbon_actuator",
            "SnapEvent",
            &latched_qos(),
        );
        let sub = late.create_subscription::<msg::SnapEvent>(&t, None).unwrap();
        let mut events = Box::pin(sub.async_stream());
        let e = tokio::time::timeout(Duration::from_secs(30), events.next())
            .await
            .expect("the history reaches a late joiner")
            .expect("a message")
            .expect("a snap event")
            .0;
        assert_eq!((e.sequence, e.kind.as_str()), (1, "flip"), "{e:?}");
    });
}

#[test]
fn a_reader_that_never_reads_any_topic_at_1000_hz_stalls_nothing() {
    let domain = 106;
    let _node = NodeProcess::start(
        domain,
        &[
            "rate.joint_states:=1000.0",
            "rate.state:=1000.0",
            "rate.centerline:=1000.0",
        ],
    );
    runtime().block_on(async {
        // The stuck reader: reliable subscriptions to every output, never read.
        let mut stuck = controller(domain);
        let q = default_qos();
        let _subs = (
            subscribe::<msg::JointState>(&mut stuck, "/", "joint_states", "sensor_msgs", "JointState", &q),
            subscribe::<msg::RibbonState>(&mut stuck, "/", "state", "ribbon_actuator", "RibbonState", &q),
            subscribe::<msg::PoseArray>(&mut stuck, "/", "centerline", "geometry_msgs", "PoseArray", &q),
            subscribe::<msg::Marker>(&mut stuck, "/", "markers", "visualization_msgs", "Marker", &q),
            subscribe::<msg::WrenchStamped>(
                &mut stuck,
                "/left_stage",
                "wrench",
                "geometry_msgs",
                "WrenchStamped",
                &q,
            ),
            subscribe::<msg::WrenchStamped>(
                &mut stuck,
                "/right_stage",
                "wrench",
                "geometry_msgs",
                "WrenchStamped",
                &q,
            ),
            subscribe::<msg::SnapEvent>(
                &mut stuck,
                "/",
                "snap_events",
                "ribbon_actuator",
                "SnapEvent",
                &latched_qos(),
            ),
        );
        // A healthy controller beside it.
        let mut c = controller(domain);
        let spinner = c.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let t_js = topic(&c, "/", "joint_states", "sensor_msgs", "JointState", &q);
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &q);
        let js = c.create_subscription::<msg::JointState>(&t_js, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        matched(&cmd, &c).await;
        let mut js = Box::pin(js.async_stream());
        joint_state_where(&mut js, Duration::from_secs(30), |_| true).await;
        // Two seconds of joint_states at 1000 Hz: the healthy reader gets them at about the
        // rate. A publisher that waited for the stuck reader's full queue would be held to a
        // trickle (a reliable write into a full window waits up to 100 ms, ros2-client's
        // `WhenFull::DEFAULT`: some 20 samples in 2 s); 200, a tenth of the rate and ten
        // times that trickle, tells the two apart with room for a loaded 2-core machine (976
        // of 2000 were seen beside the soak and the rest of this file's nodes).
        let start = Instant::now();
        let mut n = 0usize;
        while start.elapsed() < Duration::from_secs(2) {
            if let Ok(Some(Ok(_))) = tokio::time::timeout(Duration::from_millis(100), js.next()).await {
                n += 1;
            }
        }
        assert!(n >= 200, "{n} joint_states in 2 s at 1000 Hz beside a stuck reader");
        // And a command still moves the stages.
        let m = msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![0.5, 0.5],
        };
        cmd.async_publish(m).await.unwrap();
        joint_state_where(&mut js, Duration::from_secs(30), |j| (j.position[0] - 0.5).abs() < 1e-9).await;
    });
}

#[test]
fn a_hundred_participants_joining_and_leaving_disturb_nothing() {
    let domain = 107;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast"]);
    runtime().block_on(async {
        let mut c = controller(domain);
        let spinner = c.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let q = default_qos();
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &q);
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &q);
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        matched(&cmd, &c).await;
        let mut states = Box::pin(state.async_stream());
        // Ten rounds of ten participants, each subscribing to state and commands' echo, that
        // join, stay 200 ms and leave, while the controller reads state throughout.
        let mut last_stamp = f64::NEG_INFINITY;
        let mut read = 0usize;
        for round in 0..10 {
            let crowd: Vec<_> = (0..10)
                .map(|_| {
                    let mut p = controller(domain);
                    let t = topic(&p, "/", "state", "ribbon_actuator", "RibbonState", &q);
                    let s = p.create_subscription::<msg::RibbonState>(&t, None).unwrap();
                    (p, s)
                })
                .collect();
            let until = Instant::now() + Duration::from_millis(200);
            while Instant::now() < until {
                if let Ok(Some(Ok((s, _)))) = tokio::time::timeout(Duration::from_millis(100), states.next()).await {
                    let t = s.stamp.to_nanos() as f64 * 1e-9;
                    assert!(t >= last_stamp, "round {round}: state went back in time");
                    last_stamp = t;
                    read += 1;
                }
            }
            drop(crowd);
        }
        assert!(read > 0, "state read while the crowd came and went");
        // The node still follows a command and counts nothing rejected.
        let m = msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![0.7, 0.7],
        };
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            cmd.async_publish(m.clone()).await.unwrap();
            if let Ok(Some(Ok((s, _)))) = tokio::time::timeout(Duration::from_millis(100), states.next()).await
                && (s.phi_left - 0.7).abs() < 1e-9
            {
                assert_eq!(s.rejected_commands, 0);
                break;
            }
            assert!(
                Instant::now() < deadline,
                "the node did not follow the command after the crowd"
            );
        }
    });
}

#[test]
fn commanded_across_the_whole_max_angle_range_the_node_snaps_at_every_half_turn() {
    // command.max_angle = 20 pi (the default): ten turns of both stages, at the speed limit in
    // fast mode. The ribbon flips every half turn (at 115.6 deg + k 180 deg by the half-turn
    // symmetry): 20 flips numbered 1..20, every number finite; a command past the limit is
    // clamped to it and counted.
    let domain = 108;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast"]);
    runtime().block_on(async {
        let mut c = controller(domain);
        let spinner = c.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let q = default_qos();
        let t_js = topic(&c, "/", "joint_states", "sensor_msgs", "JointState", &q);
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &q);
        let t_snaps = topic(&c, "/", "snap_events", "ribbon_actuator", "SnapEvent", &latched_qos());
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &q);
        let js = c.create_subscription::<msg::JointState>(&t_js, None).unwrap();
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let snaps = c.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        matched(&cmd, &c).await;
        let limit = 20.0 * std::f64::consts::PI;
        let m = msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![1e6, 1e6],
        };
        cmd.async_publish(m).await.unwrap();
        let mut js = Box::pin(js.async_stream());
        joint_state_where(&mut js, Duration::from_secs(300), |j| {
            (j.position[0] - limit).abs() < 1e-9 && j.velocity == [0.0, 0.0]
        })
        .await;
        let mut events = Box::pin(snaps.async_stream());
        let mut all = Vec::new();
        while all.len() < 20 {
            match tokio::time::timeout(Duration::from_secs(60), events.next()).await {
                Ok(Some(Ok((e, _)))) => all.push(e),
                other => panic!("after {} events: {:?}", all.len(), other.map(|o| o.is_some())),
            }
        }
        for (k, e) in all.iter().enumerate() {
            assert_eq!(e.sequence as usize, k + 1);
            assert_eq!(e.kind, "flip", "{e:?}");
            let expected = 115.59 + 180.0 * k as f64;
            // The half-turn symmetry to 0.03 deg (tests/node.rs holds three half turns to it).
            assert!(
                (e.phi_left.to_degrees() - expected).abs() < 0.05,
                "event {k} at {} deg",
                e.phi_left.to_degrees()
            );
            let numbers = [
                e.phi_left,
                e.phi_right,
                e.y0_before,
                e.y0_after,
                e.energy_released,
                e.peak_kinetic_energy,
                e.duration,
            ];
            assert!(numbers.iter().all(|x| x.is_finite()), "{e:?}");
        }
        // No 21st: 3600 deg holds no further fold (the next is at 3715.6 deg).
        assert!(
            tokio::time::timeout(Duration::from_secs(2), events.next())
                .await
                .is_err()
        );
        let s = next_state(&state).await;
        assert_eq!(s.rejected_commands, 1, "the command past the limit is counted");
    });
}

/// The next `state` of `sub`, within 10 s.
async fn next_state(sub: &ros2_client::Subscription<msg::RibbonState>) -> msg::RibbonState {
    let mut states = Box::pin(sub.async_stream());
    tokio::time::timeout(Duration::from_secs(10), states.next())
        .await
        .expect("a state within 10 s")
        .unwrap()
        .unwrap()
        .0
}

#[test]
fn with_its_stderr_closed_the_node_drops_its_log_lines_and_goes_on() {
    // The launcher that read the node's standard error is gone (a closed pipe), so every log
    // line fails to write: the start-up's, the warning of a refused command, a flip's. The
    // node drops them and goes on (it used to panic at its first line).
    let domain = 117;
    let mut node = NodeProcess::start_with_closed_stderr(domain, &["clock.mode:=fast"]);
    goes_on_with_its_log_lost(domain);
    assert!(node.running(), "the node exited with its stderr closed");
}

#[test]
fn with_its_stderr_full_and_never_read_the_node_goes_on() {
    // The launcher keeps the node's stderr open and never reads it (a Popen(stderr=PIPE)
    // nobody drains): the pipe is full before the node writes its first line. A plain
    // eprintln! then blocks the thread that logs, for good: the node never came up (its
    // start-up line is written before DDS). Now the log's own thread waits, the lines past
    // its queue are dropped, and the node works.
    let domain = 121;
    let (reader, writer) = std::io::pipe().unwrap();
    let mut filler = writer.try_clone().unwrap();
    let written = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let count = written.clone();
    // Left blocked on the full pipe for the rest of the test process.
    std::thread::spawn(move || {
        use std::io::Write as _;
        let chunk = [b'x'; 512];
        while filler.write_all(&chunk).is_ok() {
            count.fetch_add(chunk.len(), std::sync::atomic::Ordering::SeqCst);
        }
    });
    // Full: nothing more written for half a second.
    let mut last = usize::MAX;
    loop {
        std::thread::sleep(Duration::from_millis(500));
        let now = written.load(std::sync::atomic::Ordering::SeqCst);
        if now == last && now > 0 {
            break;
        }
        last = now;
    }
    let mut node = NodeProcess::start_with_stderr(domain, &["clock.mode:=fast"], writer.into());
    goes_on_with_its_log_lost(domain);
    assert!(node.running(), "the node exited with its stderr full");
    drop(reader);
}

/// The node on `domain`, whose log nobody reads, still works: a NaN command is refused and
/// counted, a valid one past the fold moves the stages there and flips the ribbon (its
/// event arrives).
fn goes_on_with_its_log_lost(domain: u16) {
    runtime().block_on(async {
        let mut c = controller(domain);
        let spinner = c.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let q = default_qos();
        let js = subscribe::<msg::JointState>(&mut c, "/", "joint_states", "sensor_msgs", "JointState", &q);
        let state = subscribe::<msg::RibbonState>(&mut c, "/", "state", "ribbon_actuator", "RibbonState", &q);
        let t_snaps = topic(&c, "/", "snap_events", "ribbon_actuator", "SnapEvent", &latched_qos());
        let snaps = c.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &q);
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        matched(&cmd, &c).await;
        let command = |v: f64| msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![v, v],
        };
        // First a harmless setpoint, until the node's state shows it: the publisher seeing
        // the node's reader is not the reader knowing the publisher yet, and a sample sent
        // in between is lost (this test failed so once in a full run on a loaded machine).
        let ready = command(0.01);
        let mut states = Box::pin(state.async_stream());
        tokio::time::timeout(Duration::from_secs(60), async {
            loop {
                cmd.async_publish(ready.clone()).await.unwrap();
                let s = states.next().await.unwrap().unwrap().0;
                if s.setpoint_left == 0.01 {
                    break;
                }
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        })
        .await
        .expect("the node takes a setpoint within 60 s");
        drop(states);
        cmd.async_publish(command(f64::NAN)).await.unwrap();
        // 2.5 rad = 143 deg: past the flip at 115.6 deg.
        cmd.async_publish(command(2.5)).await.unwrap();
        let mut js = Box::pin(js.async_stream());
        joint_state_where(&mut js, Duration::from_secs(120), |j| {
            (j.position[0] - 2.5).abs() < 1e-9 && j.velocity == [0.0, 0.0]
        })
        .await;
        let mut events = Box::pin(snaps.async_stream());
        let e = tokio::time::timeout(Duration::from_secs(60), events.next())
            .await
            .expect("the flip's event")
            .unwrap()
            .unwrap()
            .0;
        assert_eq!((e.sequence, e.kind.as_str()), (1, "flip"), "{e:?}");
        // The reader keeps the last 10 states, which can predate the NaN: the first one that
        // counts a refused command.
        let mut states = Box::pin(state.async_stream());
        let s = message_where(&mut states, "state", Duration::from_secs(20), |s: &msg::RibbonState| {
            s.rejected_commands > 0
        })
        .await;
        assert_eq!(s.rejected_commands, 1, "the NaN command is refused and counted once");
    });
}

/// A fresh folder `tag`-PID for a test's recording and log: the folder, `run.mcap`,
/// `node.log` and the parameter that records to the file.
fn recorded(tag: &str) -> (std::path::PathBuf, std::path::PathBuf, std::path::PathBuf, String) {
    let dir = std::env::temp_dir().join(format!("{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (file, log) = (dir.join("run.mcap"), dir.join("node.log"));
    let record = format!("record.path:={}", file.display());
    (dir, file, log, record)
}

/// Waits up to `limit` until the node's log `log` has `n` lines containing `what`; its text.
fn log_has(log: &std::path::Path, what: &str, n: usize, limit: Duration) -> String {
    let start = Instant::now();
    loop {
        let text = std::fs::read_to_string(log).unwrap_or_default();
        if text.matches(what).count() >= n {
            return text;
        }
        assert!(
            start.elapsed() < limit,
            "no {n} lines with '{what}' in {limit:?}; the log:\n{text}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_control_period_that_runs_for_seconds_gives_way_to_a_reset_and_to_the_stop() {
    // Fixed BDF2 steps of 1e-8 s, the smallest dynamics.dt accepts, and no quasi-static
    // tracking: 1e5 implicit steps a control period, about a second of work at N = 50 on
    // this machine (each step at rest one gradient and one solve, docs/BENCHMARKS.md). The
    // node used to finish the period before it looked at a reset or the stop; now, past
    // LONG_PERIOD (0.1 s) of work, the period gives way to either (and says so), and the
    // recording keeps where, so that the replay interrupts it after the same steps.
    // Generous waits only: nothing here is timed.
    let domain = 120;
    let (dir, file, log, record) = recorded("ribbon-long-period");
    let mut node = NodeProcess::start_logged(
        domain,
        &[
            "clock.mode:=fast",
            "dynamics.integrator:=bdf2",
            "dynamics.adaptive:=false",
            "dynamics.dt:=1.0e-8",
            "iceoryx2.enabled:=false",
            &record,
        ],
        &log,
    );
    let long = "one control period has taken 1 s of work so far";
    log_has(&log, long, 1, Duration::from_secs(120));
    runtime().block_on(async {
        let mut c = controller(domain);
        let reset = client::<msg::TriggerRequest, msg::TriggerResponse>(&mut c, "/", "reset", "std_srvs", "Trigger");
        tokio::spawn(c.spinner().unwrap().spin());
        let reply = call(&reset, msg::TriggerRequest::default()).await;
        assert!(reply.success, "{reply:?}");
    });
    let text = log_has(&log, "gave way to a reset", 1, Duration::from_secs(60));
    // The reset took its period's place; the next period runs long again, and the stop
    // (SIGINT) ends it too.
    log_has(&log, long, text.matches(long).count() + 1, Duration::from_secs(120));
    assert!(node.interrupt().success());
    let text = log_has(&log, "gave way to the stop", 1, Duration::from_secs(1));
    eprintln!("{text}");
    let (code, json, stderr) = replay_check(&file);
    assert_eq!(code, 0, "replay --check: {json} {stderr}");
    assert_eq!(json["identical"], true, "{json}");
    assert_eq!(json["interrupted_periods"], 2, "{json}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigterm_shuts_the_node_down_as_cleanly_as_sigint() {
    // What `kill`, `docker stop` and systemd send. The node used to die of it at once (the
    // signal's default action): its recording left without a summary, its iceoryx2
    // resources to the next start's clean-up. Now: exit 0, the recording finished.
    let domain = 122;
    let (dir, file, log, record) = recorded("ribbon-sigterm");
    let mut node = NodeProcess::start_logged(domain, &["clock.mode:=fast", &record], &log);
    runtime().block_on(async {
        let mut c = controller(domain);
        let state =
            subscribe::<msg::RibbonState>(&mut c, "/", "state", "ribbon_actuator", "RibbonState", &default_qos());
        tokio::spawn(c.spinner().unwrap().spin());
        let mut states = Box::pin(state.async_stream());
        tokio::time::timeout(Duration::from_secs(60), states.next())
            .await
            .expect("a state within 60 s");
    });
    let status = node.terminate();
    assert!(status.success(), "SIGTERM: {status:?}");
    let text = log_has(&log, "shutting down (SIGTERM)", 1, Duration::from_secs(1));
    assert!(text.contains("recorded"), "{text}");
    let bytes = std::fs::read(&file).expect("the recording exists");
    let summary = mcap::Summary::read(&bytes).unwrap();
    assert!(summary.is_some(), "the recording has no summary: it was not finished");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A full disk, as a file size limit (RLIMIT_FSIZE, 100 kB) the recording reaches: the
/// node goes on simulating and publishing, says once in its log and on `/diagnostics`
/// (`recording` at ERROR) that the recording stopped and why, and the file written so far
/// stays readable: cut back to its last flush, it replays identically (exit 3, not
/// finished).
#[test]
fn a_full_disk_stops_the_recording_not_the_node_and_the_file_so_far_replays() {
    use std::os::unix::process::CommandExt;
    let domain = 123;
    let (dir, file, log, record) = recorded("ribbon-full-disk");
    let mut command = std::process::Command::new(env!("CARGO_BIN_EXE_ribbon_actuator"));
    command
        .args(["--ros-args", "-p", "clock.mode:=fast", "-p", "model.segments:=12"])
        .args([
            "-p",
            "iceoryx2.enabled:=false",
            "-p",
            "record.flush_period:=0.1",
            "-p",
            &record,
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stderr(std::fs::File::create(&log).unwrap());
    // SAFETY: setrlimit in the child before exec touches only the child's limits.
    unsafe {
        command.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: 100_000,
                rlim_max: 100_000,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) == 0 {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
    let mut node = common::NodeProcess::from_child(command.spawn().expect("the node starts"));
    let text = log_has(&log, "stopped", 1, Duration::from_secs(60));
    assert!(
        text.contains("File too large") || text.contains("file too large"),
        "{text}"
    );
    runtime().block_on(async {
        let mut c = controller(domain);
        let js = subscribe::<msg::JointState>(&mut c, "/", "joint_states", "sensor_msgs", "JointState", &default_qos());
        let diag = subscribe::<msg::DiagnosticArray>(
            &mut c,
            "/",
            "diagnostics",
            "diagnostic_msgs",
            "DiagnosticArray",
            &default_qos(),
        );
        let pair_t = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &default_qos());
        let pair = c.create_publisher::<msg::Float64MultiArray>(&pair_t, None).unwrap();
        tokio::spawn(c.spinner().unwrap().spin());
        let mut js = Box::pin(js.async_stream());
        let mut diag = Box::pin(diag.async_stream());
        let stopped = message_where(
            &mut diag,
            "/diagnostics",
            Duration::from_secs(30),
            |d: &msg::DiagnosticArray| {
                d.status
                    .iter()
                    .any(|s| s.name.ends_with(": recording") && s.level == msg::DiagnosticStatus::ERROR)
            },
        )
        .await;
        let status = stopped.status.iter().find(|s| s.name.ends_with(": recording")).unwrap();
        assert!(status.message.contains("stopped"), "{status:?}");
        // Still simulating and publishing: the stages follow a command.
        matched(&pair, &c).await;
        let send = || {
            pair.publish(msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![0.4, 0.4],
            })
            .unwrap()
        };
        send();
        joint_state_where(&mut js, Duration::from_secs(60), |j| {
            send();
            j.position.iter().all(|p| (p - 0.4).abs() < 1e-9)
        })
        .await;
    });
    assert!(node.interrupt().success());
    assert!(std::fs::metadata(&file).unwrap().len() <= 100_000);
    let (code, json, stderr) = replay_check(&file);
    assert_eq!(code, 3, "{json} {stderr}");
    assert_eq!(json["identical"], true, "{json}");
    assert_eq!(json["end"]["kind"], "unfinished", "{json}");
    let _ = std::fs::remove_dir_all(&dir);
}
