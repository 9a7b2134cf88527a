//! The `ribbon_actuator` node: the hybrid simulation on its own thread, and a ROS 2 shell
//! (ros2-client over RustDDS, on tokio) that only moves messages.
//!
//! Commands are latest-wins setpoints shared with the simulation thread; the simulation
//! publishes snapshots that the shell's timers serialize at their own rates, so a slow or
//! absent subscriber never stalls the simulation.
//!
//! Topics (relative to the node's namespace), QoS reliable, volatile, keep-last 10 unless
//! said (the rclpy defaults):
//! - in: `commands` (std_msgs/Float64MultiArray, [phi_left, phi_right] rad),
//!   `left_stage/command`, `right_stage/command` (std_msgs/Float64, rad);
//! - out: `joint_states` (sensor_msgs/JointState), `centerline` (geometry_msgs/PoseArray),
//!   `markers` (visualization_msgs/Marker, the ribbon as a triangle strip),
//!   `left_stage/wrench`, `right_stage/wrench` (geometry_msgs/WrenchStamped), `state`
//!   (ribbon_actuator/RibbonState), `snap_events` (ribbon_actuator/SnapEvent, reliable,
//!   transient local, keep-last 100), `/clock` (rosgraph_msgs/Clock, fast mode only),
//!   `/diagnostics` (diagnostic_msgs/DiagnosticArray, once a second);
//! - service: `reset` (std_srvs/Trigger).
//!
//! The parts, one job each:
//! - [`parameters`]: the parameter services and the check of each change;
//! - [`commands`]: where a stage command and a reset enter;
//! - [`sim_thread`]: the actuator stepped at the control period, paced to the wall clock;
//! - [`publish`]: the messages and the publishing tasks;
//! - [`diagnostics`]: the node's health on `/diagnostics`, by documented thresholds.

pub mod commands;
pub mod diagnostics;
pub mod parameters;
pub mod publish;
pub mod sim_thread;

use super::msg;
use crate::config::SimConfig;
use crate::params::{CLOCK_MODES, ParamMap};
use crate::rod::RodModel;
use ros2_client::{MessageTypeName, Name, NodeName, QosProfile, ServiceMapping, ServiceTypeName};
use sim_thread::Link;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Settings of the node beyond the simulation's.
#[derive(Debug, Clone)]
pub struct NodeSettings {
    /// Node name.
    pub name: String,
    /// Namespace.
    pub namespace: String,
    /// ROS domain.
    pub domain: u16,
    /// Restrict DDS to 127.0.0.1.
    pub localhost_only: bool,
    /// The security enclave's folder (`args::security`), none without security.
    pub enclave: Option<std::path::PathBuf>,
    /// All parameters.
    pub params: ParamMap,
}

/// A rate-limited warning: at most one line per second per kind, with a count.
#[derive(Debug, Default, Clone)]
pub struct Warner {
    last: Option<Instant>,
    suppressed: u64,
}

impl Warner {
    /// Logs `what`, or counts it if a line was logged less than a second ago.
    pub fn warn(&mut self, what: &str) {
        let now = Instant::now();
        if self
            .last
            .is_none_or(|t| now.duration_since(t) >= Duration::from_secs(1))
        {
            if self.suppressed > 0 {
                crate::log_line!("ribbon_actuator: {what} (and {} more like it)", self.suppressed);
            } else {
                crate::log_line!("ribbon_actuator: {what}");
            }
            self.last = Some(now);
            self.suppressed = 0;
        } else {
            self.suppressed += 1;
        }
    }
}

/// Errors that stop the node at start-up.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The parameters are invalid.
    #[error(transparent)]
    Config(#[from] crate::params::ConfigError),
    /// The parameters are valid but the simulation cannot start from them.
    #[error("the configuration cannot be simulated: {0}")]
    Simulation(String),
    /// The recording file could not be created.
    #[error("{0}")]
    Record(String),
    /// DDS or ROS entities could not be created.
    #[error("ROS 2: {0}")]
    Ros(String),
}

fn ros_err(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Ros(format!("{e:?}"))
}

/// The absolute name of `name` in namespace `ns` (ros2-client turns a relative name in the
/// root namespace into "rt//name", so names are resolved here).
fn resolve(ns: &str, name: &str) -> Result<Name, NodeError> {
    let full = if name.starts_with('/') {
        name.to_string()
    } else if ns == "/" {
        format!("/{name}")
    } else {
        format!("{}/{name}", ns.trim_end_matches('/'))
    };
    let (parent, base) = full.rsplit_once('/').expect("absolute");
    Name::new(if parent.is_empty() { "/" } else { parent }, base).map_err(ros_err)
}

/// Runs the node until `shutdown` completes.
pub async fn run(settings: NodeSettings, shutdown: impl std::future::Future<Output = ()>) -> Result<(), NodeError> {
    let params = &settings.params;
    let cfg = SimConfig::from_params(params)?;
    RodModel::new(&cfg).map_err(|e| {
        NodeError::Config(crate::params::ConfigError::Invalid {
            origin: "parameters".into(),
            key: e.name.into(),
            value: e.value,
            expected: e.range.into(),
        })
    })?;
    // The actuator (its base state) before any DDS traffic: a configuration it cannot be
    // computed for is refused at start-up with the reason. It then moves to its thread.
    let actuator = crate::actuator::Actuator::new(&cfg, params.double("command.max_angle")?)
        .map_err(|e| NodeError::Simulation(e.to_string()))?;
    let fast = params.choice("clock.mode")? == CLOCK_MODES[1];
    let stamper = publish::Stamper::new(fast, params.text("frame_id")?.to_string());
    let rate_js = params.double("rate.joint_states")?;
    let rate_state = params.double("rate.state")?;
    let rate_center = params.double("rate.centerline")?;
    let stream_name = params
        .boolean("iceoryx2.enabled")?
        .then(|| crate::stream::service_name(&settings.namespace, &settings.name));

    let context = super::secure_context(settings.domain, settings.localhost_only, settings.enclave.as_deref())
        .map_err(NodeError::Ros)?;
    if let Some(dir) = &settings.enclave {
        crate::log_line!("ribbon_actuator: DDS Security on, enclave {}", dir.display());
    }
    let link = Arc::new(Link::default());
    let (options, started) = parameters::options(params, link.clone());
    let node_name = NodeName::new(&settings.namespace, &settings.name).map_err(ros_err)?;
    let mut node = context.new_node(node_name, options).map_err(ros_err)?;
    started();
    let spinner = node.spinner().map_err(ros_err)?;

    let reliable = super::default_qos();
    let latched = super::latched_qos();
    let ns = settings.namespace.as_str();
    let topic = |node: &mut ros2_client::Node, name: &str, pkg: &str, ty: &str, qos: &QosProfile| {
        node.create_topic(&resolve(ns, name)?, MessageTypeName::new(pkg, ty), qos)
            .map_err(ros_err)
    };
    macro_rules! subscription {
        ($name:expr, $pkg:expr, $ty:ident) => {{
            let t = topic(&mut node, $name, $pkg, stringify!($ty), &reliable)?;
            node.create_subscription::<msg::$ty>(&t, None).map_err(ros_err)?
        }};
    }
    macro_rules! publisher {
        ($name:expr, $pkg:expr, $ty:ident, $qos:expr) => {{
            let t = topic(&mut node, $name, $pkg, stringify!($ty), $qos)?;
            node.create_publisher::<msg::$ty>(&t, None).map_err(ros_err)?
        }};
    }
    let sub_commands = subscription!("commands", "std_msgs", Float64MultiArray);
    let sub_left = subscription!("left_stage/command", "std_msgs", Float64);
    let sub_right = subscription!("right_stage/command", "std_msgs", Float64);
    let pub_js = publisher!("joint_states", "sensor_msgs", JointState, &reliable);
    let pub_center = publisher!("centerline", "geometry_msgs", PoseArray, &reliable);
    let pub_wl = publisher!("left_stage/wrench", "geometry_msgs", WrenchStamped, &reliable);
    let pub_wr = publisher!("right_stage/wrench", "geometry_msgs", WrenchStamped, &reliable);
    let pub_state = publisher!("state", "ribbon_actuator", RibbonState, &reliable);
    let pub_snaps = publisher!("snap_events", "ribbon_actuator", SnapEvent, &latched);
    let pub_clock = publisher!("/clock", "rosgraph_msgs", Clock, &reliable);
    let pub_markers = publisher!("markers", "visualization_msgs", Marker, &reliable);
    let pub_diagnostics = publisher!("/diagnostics", "diagnostic_msgs", DiagnosticArray, &reliable);
    let server = node
        .create_server::<msg::TriggerRequest, msg::TriggerResponse>(
            ServiceMapping::Enhanced,
            &resolve(ns, "reset")?,
            &ServiceTypeName::new("std_srvs", "Trigger"),
            reliable.clone(),
            reliable.clone(),
        )
        .map_err(ros_err)?;

    crate::log_line!(
        "ribbon_actuator: node {} on ROS domain {}{}, clock {}; publishing joint_states, centerline, left_stage/wrench, right_stage/wrench, state, snap_events, /diagnostics{}; commands on commands, left_stage/command, right_stage/command; service reset",
        node.fully_qualified_name(),
        settings.domain,
        if settings.localhost_only {
            " (loopback only)"
        } else {
            ""
        },
        if fast { "fast" } else { "realtime" },
        if fast { ", /clock" } else { "" }
    );
    let (used, left_out) = crate::scene::terms(&cfg);
    for t in &used {
        crate::log_line!("ribbon_actuator: term in: {} ({})", t.name, t.reason);
    }
    for t in &left_out {
        crate::log_line!("ribbon_actuator: term out: {} ({})", t.name, t.reason);
    }
    if let Some(name) = &stream_name {
        crate::log_line!("ribbon_actuator: the full state of every step on the iceoryx2 service {name}");
    }

    // The recording, if asked for: a file that cannot be created stops the start-up (a user
    // who asked for a record and did not get one would find out too late).
    let record_path = params.text("record.path")?.to_string();
    let (recorder, record_file) = if record_path.is_empty() {
        (None, None)
    } else {
        let (r, f) = super::record::Recorder::create(
            std::path::Path::new(&record_path),
            &node.fully_qualified_name(),
            ns,
            stamper.epoch(),
            params.double("record.flush_period")?,
        )
        .map_err(NodeError::Record)?;
        crate::log_line!("ribbon_actuator: recording inputs and outputs to {record_path} (MCAP)");
        (Some(r), Some(f))
    };

    let sim_link = link.clone();
    let sim_params = params.clone();
    let sim_recorder = recorder.clone();
    let sim = std::thread::Builder::new()
        .name("ribbon-sim".into())
        .spawn(move || sim_thread::run(&sim_link, actuator, sim_params, fast, stream_name, sim_recorder))
        .map_err(|e| NodeError::Ros(e.to_string()))?;

    let identity = diagnostics::Identity {
        node: node.fully_qualified_name(),
        enclave: settings.enclave.as_ref().map(|d| d.display().to_string()),
        security_requested: std::env::var("ROS_SECURITY_ENABLE").is_ok_and(|v| v.trim().eq_ignore_ascii_case("true")),
        record_path: (!record_path.is_empty()).then(|| record_path.clone()),
    };
    let inbox = commands::Inbox::new(link.clone());
    let node = &node;
    tokio::select! {
        _ = spinner.spin() => {}
        _ = inbox.clone().pairs(sub_commands) => {}
        _ = inbox.clone().stage(sub_left, 0) => {}
        _ = inbox.stage(sub_right, 1) => {}
        _ = commands::reset(link.clone(), server) => {}
        _ = publish::joint_states(node, &link, &stamper, rate_js, pub_js, fast.then_some(pub_clock), recorder.as_ref()) => {}
        _ = publish::state_and_events(node, &link, &stamper, rate_state, pub_state, pub_snaps, [pub_wl, pub_wr], recorder.as_ref()) => {}
        _ = publish::centerline(node, &link, &stamper, rate_center, cfg.ribbon.width / 2.0, pub_center, pub_markers) => {}
        _ = diagnostics::publish(node, &link, &stamper, identity, recorder.as_ref(), pub_diagnostics) => {}
        _ = shutdown => {}
    }
    link.lock().stop = true;
    link.wake();
    let _ = sim.join();
    drop(recorder);
    if let Some(f) = record_file {
        match f.finish() {
            Ok(n) => crate::log_line!("ribbon_actuator: recorded {n} messages to {record_path}"),
            Err(e) => crate::log_line!("ribbon_actuator: {e}"),
        }
    }
    Ok(())
}
