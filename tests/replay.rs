//! Record and replay over loopback DDS: the node records a run (`record.path`) with snaps,
//! a refused command, single-stage commands, a parameter change and a reset; the file opens
//! with the `mcap` crate's reader as a rosbag2 MCAP file; `ribbon-sim replay --check` finds
//! it identical, and finds the first difference in a copy with one output byte changed or
//! one input removed.
//!
//! Domain 109.

mod common;

use common::{NodeProcess, call, client, controller, matched, replay_check, runtime, subscribe, topic};
use futures::StreamExt;
use ribbon_actuator::ros::msg;
use ribbon_actuator::ros::record::Topic;
use ribbon_actuator::ros::{default_qos, latched_qos};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A copy of the MCAP file `from` at `to`, every message passed through `edit` (its topic,
/// its index among that topic's messages, its bytes; none drops it).
fn copy_mcap(from: &Path, to: &Path, mut edit: impl FnMut(&str, usize, Vec<u8>) -> Option<Vec<u8>>) {
    let bytes = std::fs::read(from).unwrap();
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(to).unwrap())).unwrap();
    for r in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let Ok(mcap::records::Record::Metadata(m)) = r {
            w.write_metadata(&m).unwrap();
        }
    }
    let mut channels = BTreeMap::new();
    let mut seen = BTreeMap::<String, usize>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let c = &m.channel;
        let id = *channels.entry(c.id).or_insert_with(|| {
            let s = c.schema.as_ref().unwrap();
            let sid = w.add_schema(&s.name, &s.encoding, &s.data).unwrap();
            w.add_channel(sid, &c.topic, &c.message_encoding, &c.metadata).unwrap()
        });
        let k = seen.entry(c.topic.clone()).or_insert(0);
        let index = *k;
        *k += 1;
        if let Some(data) = edit(&c.topic, index, m.data.into_owned()) {
            let header = mcap::records::MessageHeader {
                channel_id: id,
                sequence: m.sequence,
                log_time: m.log_time,
                publish_time: m.publish_time,
            };
            w.write_to_known_channel(&header, &data).unwrap();
        }
    }
    w.finish().unwrap();
}

/// The stages' command messages, resent every 50 ms (latest wins; the first may precede
/// discovery) until `joint_states` shows both stages at `target` (rad) at rest, within 60 s.
async fn go<F: Fn()>(send: F, js: &mut (impl futures::Stream<Item = msg::JointState> + Unpin), target: f64) {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
    loop {
        send();
        let arrived = tokio::time::timeout(Duration::from_millis(50), async {
            while let Some(j) = js.next().await {
                if j.position.iter().all(|p| (p - target).abs() < 1e-9) && j.velocity == [0.0, 0.0] {
                    return;
                }
            }
        })
        .await;
        if arrived.is_ok() {
            return;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "the stages did not reach {target} rad in 60 s"
        );
    }
}

#[test]
fn a_recorded_run_replays_identically_and_a_changed_copy_does_not() {
    use ros2_client::rcl_interfaces::{SetParametersRequest, SetParametersResponse};
    use ros2_client::{Parameter, ParameterValue};
    let domain = 109;
    let dir = std::env::temp_dir().join(format!("ribbon-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file: PathBuf = dir.join("run.mcap");
    let record = format!("record.path:={}", file.display());
    // A coarse rod (the replay re-simulates the whole run) and no iceoryx2 stream (its
    // shared memory is machine-wide: no other test's subscriber attaches).
    let mut node = NodeProcess::start(
        domain,
        &[
            "clock.mode:=fast",
            "model.segments:=24",
            "iceoryx2.enabled:=false",
            &record,
        ],
    );
    let pi = std::f64::consts::PI;
    runtime().block_on(async {
        let mut c = controller(domain);
        let pair_t = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &default_qos());
        let pair = c.create_publisher::<msg::Float64MultiArray>(&pair_t, None).unwrap();
        let left_t = topic(&c, "/left_stage", "command", "std_msgs", "Float64", &default_qos());
        let left = c.create_publisher::<msg::Float64>(&left_t, None).unwrap();
        let right_t = topic(&c, "/right_stage", "command", "std_msgs", "Float64", &default_qos());
        let right = c.create_publisher::<msg::Float64>(&right_t, None).unwrap();
        let js = subscribe::<msg::JointState>(&mut c, "/", "joint_states", "sensor_msgs", "JointState", &default_qos());
        let snaps = subscribe::<msg::SnapEvent>(
            &mut c,
            "/",
            "snap_events",
            "ribbon_actuator",
            "SnapEvent",
            &latched_qos(),
        );
        let set = client::<SetParametersRequest, SetParametersResponse>(
            &mut c,
            "/ribbon_actuator",
            "set_parameters",
            "rcl_interfaces",
            "SetParameters",
        );
        let reset = client::<msg::TriggerRequest, msg::TriggerResponse>(&mut c, "/", "reset", "std_srvs", "Trigger");
        tokio::spawn(c.spinner().unwrap().spin());
        let mut js = Box::pin(js.async_stream().filter_map(|r| async move { r.ok().map(|(m, _)| m) }));
        let mut snaps = Box::pin(
            snaps
                .async_stream()
                .filter_map(|r| async move { r.ok().map(|(m, _)| m) }),
        );
        matched(&pair, &c).await;
        matched(&left, &c).await;
        matched(&right, &c).await;
        let send_pair = |v: Vec<f64>| {
            pair.publish(msg::Float64MultiArray {
                layout: Default::default(),
                data: v,
            })
            .unwrap()
        };
        // A refused command (counted in state, recorded as received).
        send_pair(vec![f64::NAN, 0.0]);
        // Up through the flip, then back, one stage command each.
        go(|| send_pair(vec![pi, pi]), &mut js, pi).await;
        go(
            || {
                left.publish(msg::Float64 { data: 0.0 }).unwrap();
                right.publish(msg::Float64 { data: 0.0 }).unwrap();
            },
            &mut js,
            0.0,
        )
        .await;
        let within = |s| Duration::from_secs(s);
        for k in 1..=2 {
            let e = tokio::time::timeout(within(30), snaps.next())
                .await
                .expect("a snap event")
                .unwrap();
            assert_eq!((e.sequence, e.kind.as_str()), (k, "flip"), "{e:?}");
        }
        // A parameter change (it applies at the reset), the reset, and the flip again at the
        // new stage speed.
        let r = call(
            &set,
            SetParametersRequest {
                parameter: vec![
                    Parameter {
                        name: "stage.max_speed".into(),
                        value: ParameterValue::Double(2.0),
                    }
                    .into(),
                ],
            },
        )
        .await;
        assert!(r.results[0].successful, "{r:?}");
        let r = call(&reset, msg::TriggerRequest::default()).await;
        assert!(r.success, "{r:?}");
        go(|| send_pair(vec![pi, pi]), &mut js, pi).await;
        let e = tokio::time::timeout(within(30), snaps.next())
            .await
            .expect("a snap event")
            .unwrap();
        assert_eq!(
            (e.sequence, e.kind.as_str()),
            (1, "flip"),
            "numbered from 1 after the reset: {e:?}"
        );
        // The state reaches the controller a little after joint_states: give the last
        // outputs time to be recorded.
        tokio::time::sleep(Duration::from_millis(300)).await;
    });
    assert!(node.interrupt().success(), "the node exits cleanly on SIGINT");

    // The file is a finished MCAP file (summary written) that the mcap crate reads as
    // rosbag2 writes one: profile ros2, ros2msg schemas, CDR messages.
    let bytes = std::fs::read(&file).expect("the recording exists");
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary: the file was finished");
    assert_eq!(summary.channels.len(), Topic::ALL.len());
    let mut counts = BTreeMap::<String, usize>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.expect("every message reads back");
        let s = m.channel.schema.as_ref().expect("a schema");
        assert_eq!(
            (s.encoding.as_str(), m.channel.message_encoding.as_str()),
            ("ros2msg", "cdr")
        );
        assert_eq!(&m.data[..4], &[0, 1, 0, 0], "CDR, little endian");
        *counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    let n = |t: &str| counts.get(t).copied().unwrap_or(0);
    assert!(
        n("/commands") >= 3 && n("/left_stage/command") >= 1 && n("/right_stage/command") >= 1,
        "{counts:?}"
    );
    assert_eq!(n("/reset/_service_event"), 2, "one request, one response: {counts:?}");
    assert_eq!(n("/parameter_events"), 2, "the start and the change: {counts:?}");
    assert_eq!(n("/snap_events"), 3, "{counts:?}");
    assert!(n("/joint_states") > 50 && n("/state") > 50, "{counts:?}");

    // The replay: identical, every recorded output compared.
    let (code, json, stderr) = replay_check(&file);
    assert_eq!(code, 0, "replay --check: {json} {stderr}");
    assert_eq!(json["identical"], true, "{json}");
    eprintln!("replay of the recording: {json}");
    assert_eq!(json["compared"]["joint_states"], n("/joint_states"), "{json}");
    assert_eq!(json["compared"]["state"], n("/state"), "{json}");
    assert_eq!(json["compared"]["snap_events"], 3, "{json}");
    assert_eq!(json["events"].as_array().map(Vec::len), Some(3), "{json}");

    // One byte of one joint_states message changed (the last effort's lowest mantissa
    // byte): found, named, exit 1.
    let changed = dir.join("changed-output.mcap");
    copy_mcap(&file, &changed, |topic, k, mut data| {
        if topic == "/joint_states" && k == 40 {
            let i = data.len() - 8;
            data[i] ^= 1;
        }
        Some(data)
    });
    let (code, json, _) = replay_check(&changed);
    assert_eq!(code, 1, "{json}");
    let d = json["first_difference"].as_str().unwrap_or_default();
    assert!(
        d.starts_with("joint_states at t = ") && d.contains("field effort"),
        "{d}"
    );
    eprintln!("one byte changed: {d}");

    // The reset request removed: the replay diverges after it, and says where first.
    let no_reset = dir.join("no-reset.mcap");
    copy_mcap(&file, &no_reset, |topic, k, data| {
        (!(topic == "/reset/_service_event" && k == 0)).then_some(data)
    });
    let (code, json, _) = replay_check(&no_reset);
    assert_eq!(code, 1, "{json}");
    assert!(json["first_difference"].is_string(), "{json}");
    eprintln!("without the reset: {}", json["first_difference"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A realtime recording replays identically too: the inputs are recorded at the simulated
/// time of the control period that took them, whatever the wall clock did (the commands'
/// arrival in simulated time is what realtime mode cannot repeat from one live run to the
/// next; the replay of one recording is exact). Its stamps are the wall clock's: the epoch is
/// recorded.
#[test]
fn a_realtime_recording_replays_identically() {
    let domain = 110;
    let dir = std::env::temp_dir().join(format!("ribbon-replay-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.mcap");
    let record = format!("record.path:={}", file.display());
    let mut node = NodeProcess::start(domain, &["model.segments:=24", "iceoryx2.enabled:=false", &record]);
    let pi = std::f64::consts::PI;
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    runtime().block_on(async {
        let mut c = controller(domain);
        let pair_t = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &default_qos());
        let pair = c.create_publisher::<msg::Float64MultiArray>(&pair_t, None).unwrap();
        let js = subscribe::<msg::JointState>(&mut c, "/", "joint_states", "sensor_msgs", "JointState", &default_qos());
        let snaps = subscribe::<msg::SnapEvent>(
            &mut c,
            "/",
            "snap_events",
            "ribbon_actuator",
            "SnapEvent",
            &latched_qos(),
        );
        tokio::spawn(c.spinner().unwrap().spin());
        let mut js = Box::pin(js.async_stream().filter_map(|r| async move { r.ok().map(|(m, _)| m) }));
        let mut snaps = Box::pin(
            snaps
                .async_stream()
                .filter_map(|r| async move { r.ok().map(|(m, _)| m) }),
        );
        matched(&pair, &c).await;
        let send = |v: f64| {
            pair.publish(msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![v, v],
            })
            .unwrap()
        };
        go(|| send(pi), &mut js, pi).await;
        let e = tokio::time::timeout(Duration::from_secs(30), snaps.next())
            .await
            .expect("a snap event")
            .unwrap();
        assert_eq!(e.kind, "flip", "{e:?}");
        go(|| send(0.0), &mut js, 0.0).await;
        // The flip back ends (its event is out) after the stages stop.
        let e = tokio::time::timeout(Duration::from_secs(30), snaps.next())
            .await
            .expect("a snap event")
            .unwrap();
        assert_eq!((e.sequence, e.kind.as_str()), (2, "flip"), "{e:?}");
        tokio::time::sleep(Duration::from_millis(300)).await;
    });
    assert!(node.interrupt().success());
    let (code, json, stderr) = replay_check(&file);
    assert_eq!(code, 0, "replay --check: {json} {stderr}");
    assert_eq!(json["identical"], true, "{json}");
    assert_eq!(json["events"].as_array().map(Vec::len), Some(2), "{json}");
    // The stamps are on the wall clock: the recorded epoch is the node's start.
    let rec = ribbon_actuator::ros::record::Recording::read(&file).unwrap();
    assert!(
        (rec.stamp_epoch - started).abs() < 60.0,
        "epoch {} vs start {started}",
        rec.stamp_epoch
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Replays `bytes` (a recording or what is left of one) under a liveness bound: the replay
/// runs on a thread of its own, and a replay still running after `LIVENESS` fails the test
/// instead of hanging it. Returns how the file ended (or why it is not a recording) and
/// whether the replay found a difference.
fn replay_bounded(bytes: Vec<u8>, what: &str) -> Result<(ribbon_actuator::ros::mcap_scan::End, bool), String> {
    const LIVENESS: Duration = Duration::from_secs(120);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let result = ribbon_actuator::ros::record::Recording::from_bytes(&bytes, "cut").and_then(|rec| {
            let report = ribbon_actuator::ros::replay::replay(&rec, true)?;
            Ok((rec.end.clone(), report.first_difference.is_some()))
        });
        let _ = tx.send(result);
    });
    rx.recv_timeout(LIVENESS)
        .unwrap_or_else(|_| panic!("{what}: the replay still ran after {LIVENESS:?}"))
}

/// A recording cut at every byte offset, as a crash, a full disk or a copy cut short leaves
/// it, reads to its last complete record and says it is cut; replayed at a stride of
/// offsets, each is identical to its end; with a byte changed anywhere, the read and the
/// replay end (a changed chunk is found by its CRC-32 and not replayed; a changed metadata
/// or footer byte is a difference or a damaged end), under a liveness bound each time.
#[test]
fn a_recording_cut_anywhere_or_with_a_byte_changed_reads_and_replays_to_an_end() {
    use ribbon_actuator::ros::mcap_scan::End;
    use ribbon_actuator::ros::record::Recording;
    let domain = 111;
    let dir = std::env::temp_dir().join(format!("ribbon-replay-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("run.mcap");
    let record = format!("record.path:={}", file.display());
    let mut node = NodeProcess::start(
        domain,
        &[
            "clock.mode:=fast",
            "model.segments:=12",
            "iceoryx2.enabled:=false",
            "record.flush_period:=0.05",
            &record,
        ],
    );
    runtime().block_on(async {
        let mut c = controller(domain);
        let pair_t = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &default_qos());
        let pair = c.create_publisher::<msg::Float64MultiArray>(&pair_t, None).unwrap();
        let js = subscribe::<msg::JointState>(&mut c, "/", "joint_states", "sensor_msgs", "JointState", &default_qos());
        tokio::spawn(c.spinner().unwrap().spin());
        let mut js = Box::pin(js.async_stream().filter_map(|r| async move { r.ok().map(|(m, _)| m) }));
        matched(&pair, &c).await;
        let send = || {
            pair.publish(msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![0.3, 0.3],
            })
            .unwrap()
        };
        go(send, &mut js, 0.3).await;
        tokio::time::sleep(Duration::from_millis(300)).await;
    });
    assert!(node.interrupt().success());
    let bytes = std::fs::read(&file).unwrap();
    let whole = Recording::from_bytes(&bytes, "whole").unwrap();
    assert_eq!(whole.end, End::Complete);
    // Every offset: a recording from where its metadata and parameters are in, its messages
    // never fewer for a longer piece, cut short (or, at the very end, complete).
    let mut from = None;
    let mut last = 0;
    for k in 0..=bytes.len() {
        match Recording::from_bytes(&bytes[..k], "cut") {
            Err(e) => assert!(from.is_none(), "cut at {k}: {e}, though a shorter piece read"),
            Ok(rec) => {
                from.get_or_insert(k);
                assert!(
                    rec.messages >= last,
                    "cut at {k}: {} messages after {last}",
                    rec.messages
                );
                last = rec.messages;
                if k < bytes.len() {
                    assert!(matches!(rec.end, End::Cut { .. }), "cut at {k}: {:?}", rec.end);
                }
            }
        }
    }
    assert_eq!(last, whole.messages);
    let from = from.expect("some piece reads");
    for j in 0..=16 {
        let k = from + (bytes.len() - from) * j / 16;
        let (end, differs) = replay_bounded(bytes[..k].to_vec(), &format!("cut at {k}")).unwrap();
        assert!(!differs, "cut at {k}: the replay differs before the cut");
        assert!(matches!(end, End::Cut { .. } | End::Complete), "cut at {k}: {end:?}");
    }
    // The chunks' records (each chunk's body past its 8 + 8 + 8 + 4 + 4-byte header and the
    // 8-byte length of its records): where a changed byte must be found by the CRC.
    let mut chunks = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let length = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if bytes[at] == 0x06 {
            chunks.push(at + 9 + 40..at + 9 + length);
        }
        at += 9 + length;
    }
    assert!(chunks.len() > 3, "{} chunks", chunks.len());
    // A byte changed at 64 places over the file: the read and the replay end every time.
    for j in 0..64 {
        let k = bytes.len() * j / 64;
        let mut changed = bytes.clone();
        changed[k] ^= 0x5a;
        let in_chunk = chunks.iter().any(|c| c.contains(&k));
        match replay_bounded(changed, &format!("byte {k} changed")) {
            // Not a recording any more (the magic, the metadata, the parameters): said so.
            Err(e) => assert!(!e.is_empty()),
            Ok((end, _)) if in_chunk => {
                assert!(
                    matches!(end, End::Damaged { .. }),
                    "byte {k} changed in a chunk: {end:?}"
                )
            }
            Ok(_) => {}
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
