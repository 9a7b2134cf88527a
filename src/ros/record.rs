//! Recording a run to a rosbag2-compatible MCAP file (`record.path`) and reading it back
//! for `ribbon-sim replay`.
//!
//! What is recorded, each message as the CDR bytes a ROS 2 peer sees and with its `ros2msg`
//! schema (the profile `ros2`, as rosbag2's MCAP storage writes it):
//! - what the node received, at the simulated time of the control period that took it:
//!   `commands`, `left_stage/command`, `right_stage/command` (every message, refused ones
//!   too), `reset` requests and their answers as `reset/_service_event`
//!   (std_srvs/srv/Trigger_Event, as rosbag2 records a service), and the parameters on
//!   `/parameter_events` (all of them at the start, as `new_parameters`, then each accepted
//!   change, as `changed_parameters`);
//! - what it published: `joint_states`, `state` and `snap_events`, each at the simulated
//!   time of the snapshot (or snap) it shows;
//! - the control periods that a stop or a reset interrupted after they had run long
//!   ([`Topic::Interrupted`], not a topic of the node: std_msgs/UInt64, the dynamic steps
//!   the period took, at its start), so that a replay interrupts them where the node did;
//! - the control periods that took a snap's landing computed off the control thread before
//!   the simulation needed it ([`Topic::Landings`], std_msgs/UInt64, the landings taken so
//!   far, at the period's start), so that a replay takes each at the same step.
//!
//! Log and publish times are simulated time in nanoseconds. A metadata record
//! `ribbon_actuator` holds what a replay needs besides: the stamps' epoch (0 in fast mode,
//! the wall clock at start-up in realtime mode) and the node's name.

use super::checkpoint::CheckpointFile;
use super::msg;
use super::node::commands::Command;
use super::node::sim_thread::Inputs;
use crate::Real;
use crate::params::{ParamMap, ParamValue};
use ros2_client::ParameterValue;
use ros2_client::builtin_interfaces::Time;
use ros2_client::parameters::raw;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::mpsc;

/// The name of the metadata record.
pub const METADATA: &str = "ribbon_actuator";

/// CDR, little endian, as a ROS 2 peer sends it (the 4-byte encapsulation header first).
const CDR_LE: [u8; 4] = [0, 1, 0, 0];

/// A recorded topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// In: `commands`.
    Commands,
    /// In: `left_stage/command`.
    LeftCommand,
    /// In: `right_stage/command`.
    RightCommand,
    /// In and out: the `reset` service's events.
    Reset,
    /// In: the parameters.
    ParameterEvents,
    /// Out: `joint_states`.
    JointStates,
    /// Out: `state`.
    State,
    /// Out: `snap_events`.
    SnapEvents,
    /// The node's own: a control period interrupted after this many dynamic steps.
    Interrupted,
    /// The node's own: a control period that began by taking a landing computed off the
    /// control thread (the count of such periods so far).
    Landings,
}

const TIME: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
const RULE: &str = "================================================================================\n";

impl Topic {
    /// Every topic.
    pub const ALL: [Topic; 10] = [
        Topic::Commands,
        Topic::LeftCommand,
        Topic::RightCommand,
        Topic::Reset,
        Topic::ParameterEvents,
        Topic::JointStates,
        Topic::State,
        Topic::SnapEvents,
        Topic::Interrupted,
        Topic::Landings,
    ];

    /// The name, relative to the node's namespace (absolute for `/parameter_events`).
    pub fn name(self) -> &'static str {
        match self {
            Topic::Commands => "commands",
            Topic::LeftCommand => "left_stage/command",
            Topic::RightCommand => "right_stage/command",
            Topic::Reset => "reset/_service_event",
            Topic::ParameterEvents => "/parameter_events",
            Topic::JointStates => "joint_states",
            Topic::State => "state",
            Topic::SnapEvents => "snap_events",
            Topic::Interrupted => "_recording/interrupted_periods",
            Topic::Landings => "_recording/landings_taken",
        }
    }

    /// The ROS 2 type.
    pub fn type_name(self) -> &'static str {
        match self {
            Topic::Commands => "std_msgs/msg/Float64MultiArray",
            Topic::LeftCommand | Topic::RightCommand => "std_msgs/msg/Float64",
            Topic::Reset => "std_srvs/srv/Trigger_Event",
            Topic::ParameterEvents => "rcl_interfaces/msg/ParameterEvent",
            Topic::JointStates => "sensor_msgs/msg/JointState",
            Topic::State => "ribbon_actuator/msg/RibbonState",
            Topic::SnapEvents => "ribbon_actuator/msg/SnapEvent",
            Topic::Interrupted | Topic::Landings => "std_msgs/msg/UInt64",
        }
    }

    /// The `ros2msg` schema: the definition, then each type it uses after a rule line.
    pub fn schema(self) -> String {
        let header = format!("MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n{RULE}{TIME}");
        match self {
            Topic::Commands => format!(
                "std_msgs/MultiArrayLayout layout\nfloat64[] data\n{RULE}MSG: std_msgs/MultiArrayLayout\nstd_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n{RULE}MSG: std_msgs/MultiArrayDimension\nstring label\nuint32 size\nuint32 stride\n"
            ),
            Topic::LeftCommand | Topic::RightCommand => "float64 data\n".into(),
            Topic::Reset => format!(
                "service_msgs/ServiceEventInfo info\nstd_srvs/Trigger_Request[<=1] request\nstd_srvs/Trigger_Response[<=1] response\n{RULE}MSG: service_msgs/ServiceEventInfo\nuint8 REQUEST_SENT = 0\nuint8 REQUEST_RECEIVED = 1\nuint8 RESPONSE_SENT = 2\nuint8 RESPONSE_RECEIVED = 3\nuint8 event_type\nbuiltin_interfaces/Time stamp\nchar[16] client_gid\nint64 sequence_number\n{RULE}{TIME}{RULE}MSG: std_srvs/Trigger_Request\nuint8 structure_needs_at_least_one_member\n{RULE}MSG: std_srvs/Trigger_Response\nbool success\nstring message\n"
            ),
            Topic::ParameterEvents => format!(
                "builtin_interfaces/Time stamp\nstring node\nrcl_interfaces/Parameter[] new_parameters\nrcl_interfaces/Parameter[] changed_parameters\nrcl_interfaces/Parameter[] deleted_parameters\n{RULE}{TIME}{RULE}MSG: rcl_interfaces/Parameter\nstring name\nrcl_interfaces/ParameterValue value\n{RULE}MSG: rcl_interfaces/ParameterValue\nuint8 type\nbool bool_value\nint64 integer_value\nfloat64 double_value\nstring string_value\nbyte[] byte_array_value\nbool[] bool_array_value\nint64[] integer_array_value\nfloat64[] double_array_value\nstring[] string_array_value\n"
            ),
            Topic::JointStates => format!(
                "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n{RULE}{header}"
            ),
            Topic::State => format!("{}{RULE}{TIME}", definition(include_str!("../../msg/RibbonState.msg"))),
            Topic::SnapEvents => format!("{}{RULE}{TIME}", definition(include_str!("../../msg/SnapEvent.msg"))),
            Topic::Interrupted | Topic::Landings => "uint64 data\n".into(),
        }
    }

    /// The QoS the node offers on it, as rosbag2 writes it in a channel's metadata.
    fn offered_qos(self) -> String {
        let (durability, depth) = match self {
            Topic::SnapEvents => ("transient_local", 100),
            _ => ("volatile", 10),
        };
        format!(
            "- history: keep_last\n  depth: {depth}\n  reliability: reliable\n  durability: {durability}\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false\n"
        )
    }

    /// The absolute topic name in namespace `ns`.
    pub fn resolve(self, ns: &str) -> String {
        let name = self.name();
        if name.starts_with('/') {
            name.to_string()
        } else if ns == "/" || ns.is_empty() {
            format!("/{name}")
        } else {
            format!("{}/{name}", ns.trim_end_matches('/'))
        }
    }
}

/// A `.msg` file's definition without its comment lines.
fn definition(text: &str) -> String {
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .map(|l| format!("{l}\n"))
        .collect()
}

/// service_msgs/ServiceEventInfo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ServiceEventInfo {
    /// REQUEST_RECEIVED (1) or RESPONSE_SENT (2) here.
    pub event_type: u8,
    /// Simulated time of the control period that took the request.
    pub stamp: Time,
    /// The client's GID (not known to the node: zeros).
    pub client_gid: [u8; 16],
    /// The request's number in the recording, from 1.
    pub sequence_number: i64,
}

/// A request received.
pub const REQUEST_RECEIVED: u8 = 1;
/// A response sent.
pub const RESPONSE_SENT: u8 = 2;

/// std_srvs/srv/Trigger_Event.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TriggerEvent {
    /// What happened, when.
    pub info: ServiceEventInfo,
    /// The request (for REQUEST_RECEIVED).
    pub request: Vec<msg::TriggerRequest>,
    /// The response (for RESPONSE_SENT).
    pub response: Vec<msg::TriggerResponse>,
}

/// The CDR bytes of `m` as a ROS 2 peer sends them.
pub fn cdr<M: Serialize>(m: &M) -> Vec<u8> {
    let mut out = CDR_LE.to_vec();
    // Serializing plain message structs into a vector cannot fail.
    out.extend(cdr_encoding::to_vec::<_, byteorder::LittleEndian>(m).expect("a message serializes"));
    out
}

/// The message of CDR bytes `data`, or why not.
pub fn from_cdr<'de, M: Deserialize<'de>>(data: &'de [u8]) -> Result<M, String> {
    let body = data.get(4..).ok_or("shorter than the CDR header")?;
    let r = match data[..2] {
        [0, 1] => cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(body),
        [0, 0] => cdr_encoding::from_bytes::<M, byteorder::BigEndian>(body),
        _ => return Err(format!("not plain CDR (encapsulation {:02x?})", &data[..2])),
    };
    r.map(|(m, _)| m).map_err(|e| e.to_string())
}

/// Simulated time `t` (s) in nanoseconds, as log times are kept: those of the stamp of `t`.
pub fn nanos(t: Real) -> u64 {
    ros_time(t).to_nanos().max(0) as u64
}

fn ros_time(t: Real) -> Time {
    super::node::publish::stamp(t)
}

/// A parameter value as a ParameterEvent carries it.
fn raw_value(v: &ParamValue) -> raw::ParameterValue {
    super::node::parameters::to_ros(v).into()
}

/// One message for the writer.
struct Entry {
    topic: Topic,
    time: u64,
    data: Vec<u8>,
}

/// The recording side of the node: cheap to clone, each message serialized where it is
/// made and written by the file's own thread (the simulation never waits on the disk).
#[derive(Clone)]
pub struct Recorder {
    tx: mpsc::Sender<Entry>,
    node: String,
    requests: std::sync::Arc<std::sync::atomic::AtomicI64>,
    landings: std::sync::Arc<std::sync::atomic::AtomicU64>,
    status: std::sync::Arc<std::sync::Mutex<RecordStatus>>,
}

/// How the recording goes, for `/diagnostics`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordStatus {
    /// Messages written to the file so far (as of its last flush).
    pub written: u64,
    /// Why the recording stopped, if a write failed (a full disk): the file holds what was
    /// flushed before.
    pub stopped: Option<String>,
}

/// The open file: [`RecordFile::finish`] writes its summary and closes it.
pub struct RecordFile {
    tx: Option<mpsc::Sender<Entry>>,
    thread: std::thread::JoinHandle<Result<u64, String>>,
}

/// What the file's thread works with.
struct Sink {
    writer: mcap::Writer<CheckpointFile>,
    channels: BTreeMap<Topic, u16>,
    closing: std::sync::Arc<std::sync::atomic::AtomicBool>,
    status: std::sync::Arc<std::sync::Mutex<RecordStatus>>,
    flush_period: std::time::Duration,
}

/// Writes what arrives on `rx`, flushing every flush period (each flush a complete file: a
/// node killed loses at most what came since, [`CheckpointFile`]). A write that fails (a full
/// disk) stops the recording with a log line and the reason in the status; the file keeps
/// what was flushed, and the node goes on. Returns the messages written.
fn write_loop(sink: Sink, rx: mpsc::Receiver<Entry>, path: String) -> Result<u64, String> {
    let Sink {
        mut writer,
        channels,
        closing,
        status,
        flush_period,
    } = sink;
    let mut sequence = 0u32;
    let mut last_flush = std::time::Instant::now();
    let mut failure = None;
    loop {
        let result = match rx.recv_timeout(flush_period.min(std::time::Duration::from_millis(100))) {
            Ok(e) if failure.is_none() => {
                sequence = sequence.wrapping_add(1);
                let header = mcap::records::MessageHeader {
                    channel_id: channels[&e.topic],
                    sequence,
                    log_time: e.time,
                    publish_time: e.time,
                };
                writer.write_to_known_channel(&header, &e.data)
            }
            // A stopped recording drops what comes, so that nobody waits on it.
            Ok(_) | Err(mpsc::RecvTimeoutError::Timeout) => Ok(()),
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let result = result.and_then(|()| {
            if failure.is_none() && last_flush.elapsed() >= flush_period {
                last_flush = std::time::Instant::now();
                writer.flush()?;
                let mut s = status.lock().unwrap_or_else(|e| e.into_inner());
                s.written = u64::from(sequence);
            }
            Ok(())
        });
        if let (Err(e), None) = (result, &failure) {
            let flushed = status.lock().unwrap_or_else(|e| e.into_inner()).written;
            // The cause itself (the MCAP error wraps the file's).
            let cause = std::error::Error::source(&e).map_or_else(|| e.to_string(), |c| c.to_string());
            let why = format!(
                "recording to {path} stopped: {cause}; the file holds the {flushed} messages flushed before, and the node goes on without recording"
            );
            crate::log_line!("ribbon_actuator: {why}");
            status.lock().unwrap_or_else(|e| e.into_inner()).stopped = Some(why.clone());
            failure = Some(why);
        }
    }
    if let Some(why) = failure {
        return Err(why);
    }
    closing.store(true, std::sync::atomic::Ordering::SeqCst);
    writer.finish().map_err(|e| format!("recording to {path}: {e}"))?;
    Ok(u64::from(sequence))
}

impl Recorder {
    /// Creates the recording `path` of node `node` (its fully qualified name) in namespace
    /// `ns`, whose stamps are simulated time plus `epoch` (s), flushed every `flush_period`
    /// (s) of wall time.
    pub fn create(
        path: &Path,
        node: &str,
        ns: &str,
        epoch: Real,
        flush_period: Real,
    ) -> Result<(Recorder, RecordFile), String> {
        let shown = path.display().to_string();
        let file = std::fs::File::create(path).map_err(|e| format!("record.path {shown}: {e}"))?;
        let fail = |e: mcap::McapError| format!("record.path {shown}: {e}");
        let closing = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        // Chunks held in memory and ended only by the flushes, each of which leaves a
        // complete file (src/ros/checkpoint.rs).
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .disable_seeking(true)
            .chunk_size(None)
            .profile("ros2")
            .library(concat!("ribbon-actuator ", env!("CARGO_PKG_VERSION")))
            .create(CheckpointFile::new(file, closing.clone()))
            .map_err(fail)?;
        let mut channels = BTreeMap::new();
        for topic in Topic::ALL {
            let schema = writer
                .add_schema(topic.type_name(), "ros2msg", topic.schema().as_bytes())
                .map_err(fail)?;
            let meta = BTreeMap::from([("offered_qos_profiles".to_string(), topic.offered_qos())]);
            let id = writer
                .add_channel(schema, &topic.resolve(ns), "cdr", &meta)
                .map_err(fail)?;
            channels.insert(topic, id);
        }
        writer
            .write_metadata(&mcap::records::Metadata {
                name: METADATA.into(),
                metadata: BTreeMap::from([
                    ("node".to_string(), node.to_string()),
                    ("namespace".to_string(), ns.to_string()),
                    // Debug formatting of an f64 reads back to the same bits.
                    ("stamp_epoch".to_string(), format!("{epoch:?}")),
                    ("time".to_string(), "simulated, ns".to_string()),
                ]),
            })
            .map_err(fail)?;
        // A complete file from the start: the schemas, channels and metadata.
        writer.flush().map_err(fail)?;
        let (tx, rx) = mpsc::channel();
        let status = std::sync::Arc::new(std::sync::Mutex::new(RecordStatus::default()));
        let sink = Sink {
            writer,
            channels,
            closing,
            status: status.clone(),
            flush_period: std::time::Duration::from_secs_f64(flush_period),
        };
        let thread = std::thread::Builder::new()
            .name("ribbon-record".into())
            .spawn(move || write_loop(sink, rx, shown))
            .map_err(|e| e.to_string())?;
        let recorder = Recorder {
            tx: tx.clone(),
            node: node.to_string(),
            requests: Default::default(),
            landings: Default::default(),
            status,
        };
        Ok((recorder, RecordFile { tx: Some(tx), thread }))
    }

    /// How the recording goes.
    pub fn status(&self) -> RecordStatus {
        self.status.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// Records `m` on `topic` at simulated time `t` (s).
    pub fn record<M: Serialize>(&self, topic: Topic, t: Real, m: &M) {
        // A writer that stopped (its error is reported when the file is finished) takes
        // nothing more; the simulation goes on.
        let _ = self.tx.send(Entry {
            topic,
            time: nanos(t),
            data: cdr(m),
        });
    }

    /// Records the parameters at `t`: all of them if `old` is none, else those that differ.
    pub fn parameters(&self, t: Real, old: Option<&ParamMap>, new: &ParamMap) {
        let changed: Vec<raw::Parameter> = new
            .iter()
            .filter(|(name, value, _)| old.is_none_or(|o| o.value(name) != Some(*value)))
            .map(|(name, value, _)| raw::Parameter {
                name: name.to_string(),
                value: raw_value(value),
            })
            .collect();
        let (new_parameters, changed_parameters) = if old.is_none() {
            (changed, Vec::new())
        } else {
            (Vec::new(), changed)
        };
        let event = raw::ParameterEvent {
            stamp: ros_time(t),
            node: self.node.clone(),
            new_parameters,
            changed_parameters,
            deleted_parameters: Vec::new(),
        };
        self.record(Topic::ParameterEvents, t, &event);
    }

    /// Records one control period's inputs, taken at `t` by a simulation whose parameters
    /// were `params`.
    pub fn inputs(&self, t: Real, inputs: &Inputs, params: &ParamMap) {
        if let Some(p) = &inputs.params {
            self.parameters(t, Some(params), p);
        }
        for _ in 0..inputs.resets {
            let n = self.requests.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
            self.record(
                Topic::Reset,
                t,
                &TriggerEvent {
                    info: ServiceEventInfo {
                        event_type: REQUEST_RECEIVED,
                        stamp: ros_time(t),
                        client_gid: [0; 16],
                        sequence_number: n,
                    },
                    request: vec![msg::TriggerRequest::default()],
                    response: Vec::new(),
                },
            );
        }
        if inputs.take_landing {
            self.landing_taken(t);
        }
        for c in &inputs.commands {
            match c {
                Command::Pair(data) => self.record(
                    Topic::Commands,
                    t,
                    &msg::Float64MultiArray {
                        layout: Default::default(),
                        data: data.clone(),
                    },
                ),
                Command::Stage(index, value) => self.record(
                    if *index == 0 {
                        Topic::LeftCommand
                    } else {
                        Topic::RightCommand
                    },
                    t,
                    &msg::Float64 { data: *value },
                ),
            }
        }
    }

    /// Records that the control period begun at `t` took the landing computed off the
    /// simulation's thread.
    pub fn landing_taken(&self, t: Real) {
        let n = self.landings.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
        self.record(Topic::Landings, t, &n);
    }

    /// Records that the control period begun at `t` was interrupted after `steps` dynamic
    /// steps.
    pub fn interrupted(&self, t: Real, steps: usize) {
        self.record(Topic::Interrupted, t, &(steps as u64));
    }

    /// Records the answer to the resets taken at `t`.
    pub fn reset_reply(&self, t: Real, reply: &msg::TriggerResponse) {
        let n = self.requests.load(std::sync::atomic::Ordering::SeqCst);
        self.record(
            Topic::Reset,
            t,
            &TriggerEvent {
                info: ServiceEventInfo {
                    event_type: RESPONSE_SENT,
                    stamp: ros_time(t),
                    client_gid: [0; 16],
                    sequence_number: n,
                },
                request: Vec::new(),
                response: vec![reply.clone()],
            },
        );
    }
}

impl RecordFile {
    /// Waits for every [`Recorder`] to be dropped, writes the summary and closes the file;
    /// the number of messages written, or why the recording failed.
    pub fn finish(mut self) -> Result<u64, String> {
        drop(self.tx.take());
        self.thread
            .join()
            .map_err(|_| "the recording thread panicked".to_string())?
    }
}

/// A published message as recorded.
#[derive(Debug, Clone)]
pub struct Published {
    /// Its topic.
    pub topic: Topic,
    /// Its log time (simulated, ns).
    pub time: u64,
    /// Its CDR bytes.
    pub data: Vec<u8>,
}

/// A recording read back.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The node's name.
    pub node: String,
    /// The stamps' epoch (s).
    pub stamp_epoch: Real,
    /// The parameters at the start.
    pub params: ParamMap,
    /// Simulated time at the start (ns).
    pub start: u64,
    /// The inputs of each control period that had any, by its start (simulated, ns).
    pub inputs: BTreeMap<u64, Inputs>,
    /// The control periods interrupted, by their start (simulated, ns): the dynamic steps
    /// each took.
    pub interrupted: BTreeMap<u64, usize>,
    /// The answers to resets, by the control period that took them.
    pub reset_replies: Vec<(u64, msg::TriggerResponse)>,
    /// What the node published, in the order it was written.
    pub published: Vec<Published>,
    /// Messages on each topic.
    pub counts: BTreeMap<Topic, usize>,
    /// How the file ends (a recording that was not finished is cut short).
    pub end: super::mcap_scan::End,
    /// The complete messages the file holds, and the log time of the last (ns).
    pub messages: usize,
    /// See `messages`.
    pub last_time: Option<u64>,
}

/// A parameter value of a ParameterEvent as this crate's.
fn param_value(v: raw::ParameterValue) -> Result<ParamValue, String> {
    let v = ParameterValue::from(v);
    super::node::parameters::from_ros(&v).ok_or(format!("unsupported parameter type {v:?}"))
}

impl Recording {
    /// Reads the recording at `path`: every complete record, however the file ends (cut
    /// short by a crash or a full disk, or damaged: [`Recording::end`] says which, and where).
    pub fn read(path: &Path) -> Result<Recording, String> {
        let shown = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| format!("{shown}: {e}"))?;
        Self::from_bytes(&bytes, &shown)
    }

    /// [`Recording::read`] of a file's bytes, `shown` naming it in errors.
    pub fn from_bytes(bytes: &[u8], shown: &str) -> Result<Recording, String> {
        let scan = super::mcap_scan::scan(bytes).map_err(|e| format!("{shown}: {e}"))?;
        let meta = scan.metadata.get(METADATA).cloned().ok_or(format!(
            "{shown}: no '{METADATA}' metadata: not a recording of this node ({})",
            scan.end
        ))?;
        let stamp_epoch: Real = meta
            .get("stamp_epoch")
            .and_then(|s| s.parse().ok())
            .ok_or(format!("{shown}: no stamp_epoch in the metadata"))?;
        let node = meta.get("node").cloned().unwrap_or_default();
        let ns = meta.get("namespace").cloned().unwrap_or_else(|| "/".into());
        let by_name: BTreeMap<String, Topic> = Topic::ALL.iter().map(|t| (t.resolve(&ns), *t)).collect();
        let mut params = None::<ParamMap>;
        let mut start = 0;
        let mut inputs = BTreeMap::<u64, Inputs>::new();
        let mut reset_replies = Vec::new();
        let mut interrupted = BTreeMap::new();
        let mut published = Vec::new();
        let mut counts = BTreeMap::new();
        for m in &scan.messages {
            let Some(&topic) = scan.channels.get(&m.channel).and_then(|name| by_name.get(name)) else {
                continue;
            };
            *counts.entry(topic).or_insert(0) += 1;
            let at = |what: &str, e: String| format!("{shown}: {what} at {} ns (byte {}): {e}", m.log_time, m.offset);
            let t = m.log_time;
            match topic {
                Topic::Commands => {
                    let c: msg::Float64MultiArray = from_cdr(&m.data).map_err(|e| at("commands", e))?;
                    inputs.entry(t).or_default().commands.push(Command::Pair(c.data));
                }
                Topic::LeftCommand | Topic::RightCommand => {
                    let c: msg::Float64 = from_cdr(&m.data).map_err(|e| at("a stage command", e))?;
                    let index = usize::from(topic == Topic::RightCommand);
                    inputs
                        .entry(t)
                        .or_default()
                        .commands
                        .push(Command::Stage(index, c.data));
                }
                Topic::Reset => {
                    let e: TriggerEvent = from_cdr(&m.data).map_err(|e| at("reset", e))?;
                    match e.info.event_type {
                        REQUEST_RECEIVED => inputs.entry(t).or_default().resets += 1,
                        RESPONSE_SENT => {
                            let r = e.response.into_iter().next().ok_or(at("reset", "no response".into()))?;
                            reset_replies.push((t, r));
                        }
                        _ => {}
                    }
                }
                Topic::ParameterEvents => {
                    let e: raw::ParameterEvent = from_cdr(&m.data).map_err(|e| at("parameters", e))?;
                    let mut p = match (&params, e.new_parameters.is_empty()) {
                        (None, false) => {
                            start = t;
                            ParamMap::defaults()
                        }
                        (None, true) => return Err(at("parameters", "a change before the start".into())),
                        (Some(_), _) => {
                            // The latest parameters of this period or before: the change
                            // applies to those the simulation holds.
                            let held = inputs.values().rev().find_map(|i| i.params.clone()).or(params.clone());
                            held.expect("some")
                        }
                    };
                    for x in e.new_parameters.into_iter().chain(e.changed_parameters) {
                        let v = param_value(x.value).map_err(|e| at("parameters", e))?;
                        p.set(&x.name, v, "recording")
                            .map_err(|e| at("parameters", e.to_string()))?;
                    }
                    if params.is_none() {
                        params = Some(p);
                    } else {
                        inputs.entry(t).or_default().params = Some(p);
                    }
                }
                Topic::Landings => {
                    let _: u64 = from_cdr(&m.data).map_err(|e| at("a landing taken", e))?;
                    inputs.entry(t).or_default().take_landing = true;
                }
                Topic::Interrupted => {
                    let steps: u64 = from_cdr(&m.data).map_err(|e| at("an interrupted period", e))?;
                    let steps = usize::try_from(steps).map_err(|e| at("an interrupted period", e.to_string()))?;
                    interrupted.insert(t, steps);
                }
                Topic::JointStates | Topic::State | Topic::SnapEvents => published.push(Published {
                    topic,
                    time: t,
                    data: m.data.clone(),
                }),
            }
        }
        Ok(Recording {
            node,
            stamp_epoch,
            params: params.ok_or(format!("{shown}: no parameters recorded at the start"))?,
            start,
            inputs,
            interrupted,
            reset_replies,
            published,
            counts,
            messages: scan.messages.len(),
            last_time: scan.messages.last().map(|m| m.log_time),
            end: scan.end,
        })
    }
}
