//! The ROS 2 adapter: message mirrors, command-line arguments, and the node. The simulation
//! core does not depend on this module.

/// Logs one line to standard error, as `eprintln!` does, but never blocks and never panics
/// ([`log::line`]): the line is written by the log's own thread; one that cannot be written
/// (whoever read the node's stderr has gone: a closed pipe) is dropped, and so is one that
/// finds the queue full (a stderr nobody reads), counted. Every log line of the node goes
/// through it.
#[macro_export]
macro_rules! log_line {
    ($($arg:tt)*) => {{
        $crate::ros::log::line(format!($($arg)*));
    }};
}

pub mod args;
pub mod checkpoint;
pub mod enclave;
pub mod log;
pub mod mcap_scan;
pub mod msg;
pub mod node;
pub mod record;
pub mod replay;

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, QosProfile};

/// rclpy's default profile, used for every topic but `snap_events`: reliable, volatile,
/// keep last 10.
pub fn default_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// `snap_events`' profile: reliable, transient local (kept for late joiners), keep last 100.
pub fn latched_qos() -> QosProfile {
    default_qos()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 100 })
}

/// A DDS context on `domain`, restricted to 127.0.0.1 when `localhost_only` (RustDDS
/// otherwise sends multicast on every interface).
pub fn context(domain: u16, localhost_only: bool) -> Result<Context, String> {
    secure_context(domain, localhost_only, None)
}

/// [`context`], secured by DDS Security's builtin plugins (authentication, access control,
/// cryptography: RustDDS's) with the enclave folder `enclave` (SROS2's file names,
/// `args::ENCLAVE_FILES`; the private key unencrypted) if given.
pub fn secure_context(domain: u16, localhost_only: bool, enclave: Option<&std::path::Path>) -> Result<Context, String> {
    use ros2_client::dds::rustdds::{DomainParticipantBuilder, DomainParticipantSecurityConfigFiles};
    let mut builder = DomainParticipantBuilder::new(domain);
    if localhost_only {
        builder = builder.with_only_networks([std::net::Ipv4Addr::LOCALHOST]);
    }
    if let Some(dir) = enclave {
        builder = builder.builtin_security(DomainParticipantSecurityConfigFiles::with_ros_default_names(
            dir,
            String::new(),
        ));
    }
    let participant = builder.build().map_err(|e| match enclave {
        Some(dir) => format!("DDS Security with the enclave {}: {e}", dir.display()),
        None => format!("{e:?}"),
    })?;
    Context::from_domain_participant(participant).map_err(|e| format!("{e:?}"))
}

/// The topic `ns`/`name` (absolute: ros2-client turns a relative name in the root namespace
/// into "rt//name") of type `pkg`/msg/`ty` on `node`: what a client of the node (a test, an
/// example, a controller) subscribes or publishes to.
pub fn topic(
    node: &ros2_client::Node,
    ns: &str,
    name: &str,
    pkg: &str,
    ty: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, String> {
    let name = ros2_client::Name::new(ns, name).map_err(|e| format!("{ns}/{name}: {e:?}"))?;
    node.create_topic(&name, ros2_client::MessageTypeName::new(pkg, ty), qos)
        .map_err(|e| format!("{e:?}"))
}
