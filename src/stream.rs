//! The zero-copy local state stream: the node's full state after every simulation step, on
//! an iceoryx2 publish-subscribe service in shared memory, for co-located controllers that
//! need every step without serialization.
//!
//! The payload is [`StepState`], a fixed-size `repr(C)` struct (no pointers, so a C or C++
//! subscriber can mirror it); its iceoryx2 type name is [`TYPE_NAME`]. The service of a node
//! `/ns/name` is `/ns/name/state` ([`service_name`]). The publisher never waits for a
//! subscriber: each subscriber has a queue of [`BUFFER`] samples and loses the oldest when it
//! falls that far behind (visible as a gap in [`StepState::sequence`]).
//!
//! Stale resources of a crashed node (shared memory, files under the temp dir) are removed
//! by iceoryx2 when the next node opens the service: [`StatePublisher::open`] also asks it to
//! clean up every dead node first.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use thiserror::Error;

/// The most segments whose poses fit in a [`StepState`]; a longer rod streams its first
/// [`MAX_POSES`] poses and says so in `pose_count` < `segments + 2`.
pub const MAX_SEGMENTS: usize = 256;

/// Poses per sample: the two clamp centres and the nodes between them.
pub const MAX_POSES: usize = MAX_SEGMENTS + 2;

/// Each subscriber's queue (samples): one second of steps at the node's 1 kHz control rate.
pub const BUFFER: usize = 1000;

/// The payload's iceoryx2 type name (a subscriber in another language sets the same).
pub const TYPE_NAME: &str = "ribbon_actuator::StepState.v2";

/// `mode` of a [`StepState`]: tracking the equilibrium.
pub const MODE_QUASI_STATIC: u32 = 0;
/// `mode` of a [`StepState`]: integrating the dynamics.
pub const MODE_DYNAMIC: u32 = 1;

/// The state after one simulation step. SI units, the conventions of docs/conventions.md.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("ribbon_actuator::StepState.v2")]
#[repr(C)]
pub struct StepState {
    /// Steps since the node started, from 1; consecutive samples differ by 1.
    pub sequence: u64,
    /// Wall clock when the sample was sent (ns since the Unix epoch), for latency.
    pub sent_wall_ns: u64,
    /// The node's clock (s): sim time in fast mode, the same in realtime mode.
    pub sim_time: f64,
    /// Stage angles (rad).
    pub stage: [f64; 2],
    /// Stage setpoints (rad).
    pub setpoint: [f64; 2],
    /// Stage speeds (rad/s).
    pub speed: [f64; 2],
    /// Stage torques tau_i = dE/dphi_i (N m).
    pub torque: [f64; 2],
    /// y(s = 0) (m).
    pub y0: f64,
    /// Elastic energy (J).
    pub elastic_energy: f64,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// [`MODE_QUASI_STATIC`] or [`MODE_DYNAMIC`].
    pub mode: u32,
    /// Snaps since the start or the last reset.
    pub snaps: u32,
    /// Segments N of the rod.
    pub segments: u32,
    /// Valid entries of `positions` and `orientations`: min(N + 2, [`MAX_POSES`]).
    pub pose_count: u32,
    /// 1 while a snap is under way (from its onset, the fold, until its event), else 0.
    pub snapping: u32,
    /// Zero (keeps the next field 8-byte aligned).
    pub reserved: u32,
    /// Stage angles at the onset of the snap under way (rad; 0 when none).
    pub snap_onset: [f64; 2],
    /// Centerline: the left clamp centre, the N interior nodes... the right clamp centre (m,
    /// lab frame), as in the `centerline` topic.
    pub positions: [[f64; 3]; MAX_POSES],
    /// Material frame (d1, d2, tangent) at each pose as a unit quaternion [x, y, z, w].
    pub orientations: [[f64; 4]; MAX_POSES],
}

impl Default for StepState {
    fn default() -> Self {
        StepState {
            sequence: 0,
            sent_wall_ns: 0,
            sim_time: 0.0,
            stage: [0.0; 2],
            setpoint: [0.0; 2],
            speed: [0.0; 2],
            torque: [0.0; 2],
            y0: 0.0,
            elastic_energy: 0.0,
            kinetic_energy: 0.0,
            mode: MODE_QUASI_STATIC,
            snaps: 0,
            segments: 0,
            pose_count: 0,
            snapping: 0,
            reserved: 0,
            snap_onset: [0.0; 2],
            positions: [[0.0; 3]; MAX_POSES],
            orientations: [[0.0, 0.0, 0.0, 1.0]; MAX_POSES],
        }
    }
}

impl StepState {
    /// Copies `view` of a rod of `segments` segments after `snaps` snaps (the sequence
    /// number and send time are the publisher's).
    pub fn fill(&mut self, view: &crate::actuator::View, segments: usize, snaps: u32) {
        self.sim_time = view.time;
        self.stage = view.stage;
        self.setpoint = view.setpoint;
        self.speed = view.speed;
        self.torque = view.torque;
        self.y0 = view.y0;
        self.elastic_energy = view.energy.elastic();
        self.kinetic_energy = view.kinetic;
        self.mode = match view.mode {
            crate::dynamics::hybrid::Mode::QuasiStatic => MODE_QUASI_STATIC,
            crate::dynamics::hybrid::Mode::Dynamic => MODE_DYNAMIC,
        };
        self.snaps = snaps;
        self.snapping = u32::from(view.snapping.is_some());
        self.snap_onset = view
            .snapping
            .map_or([0.0; 2], |p| p.map(|x| if x.is_finite() { x } else { 0.0 }));
        self.segments = segments as u32;
        let count = view.poses.len().min(MAX_POSES);
        self.pose_count = count as u32;
        for (k, p) in view.poses.iter().take(count).enumerate() {
            self.positions[k] = p.position;
            self.orientations[k] = p.orientation;
        }
    }
}

/// A failure of the state stream, with iceoryx2's reason.
#[derive(Debug, Error)]
pub enum StreamError {
    /// The service name is not valid for iceoryx2.
    #[error("iceoryx2 service name '{name}': {reason}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        reason: String,
    },
    /// Creating the iceoryx2 node, service or port failed.
    #[error("iceoryx2 service '{name}': cannot {what}: {reason}")]
    Open {
        /// The service.
        name: String,
        /// What was being done.
        what: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
    /// Loaning or sending a sample failed.
    #[error("iceoryx2 service '{name}': cannot {what}: {reason}")]
    Transfer {
        /// The service.
        name: String,
        /// What was being done.
        what: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
}

/// The state service of the node `name` in `namespace` ("/" or "/a/b"): `/ns/name/state`.
pub fn service_name(namespace: &str, name: &str) -> String {
    format!("{}/{}/state", namespace.trim_end_matches('/'), name)
}

type Service = iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, StepState, ()>;

/// An iceoryx2 node (no signal handling: the ROS node handles Ctrl-C) and the service.
fn open_service(name: &str, node_name: &str) -> Result<(Node<ipc::Service>, Service), StreamError> {
    let err = |what: &'static str| {
        move |e: &dyn std::fmt::Debug| StreamError::Open {
            name: name.into(),
            what,
            reason: format!("{e:?}"),
        }
    };
    let service_name: ServiceName = name.try_into().map_err(|e| StreamError::Name {
        name: name.into(),
        reason: format!("{e:?}"),
    })?;
    let node_name = NodeName::new(node_name).map_err(|e| err("name the node")(&e))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| err("create a node")(&e))?;
    let service = node
        .service_builder(&service_name)
        .publish_subscribe::<StepState>()
        .max_publishers(4)
        .max_subscribers(16)
        .history_size(0)
        .subscriber_max_buffer_size(BUFFER)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| err("open or create the publish-subscribe service")(&e))?;
    Ok((node, service))
}

/// The node's side: one sample per step.
pub struct StatePublisher {
    name: String,
    publisher: Publisher<ipc::Service, StepState, ()>,
    _service: Service,
    _node: Node<ipc::Service>,
    sequence: u64,
}

impl std::fmt::Debug for StatePublisher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StatePublisher")
            .field("name", &self.name)
            .field("sequence", &self.sequence)
            .finish()
    }
}

impl StatePublisher {
    /// Opens (or creates) the service `name` and its publisher, after removing what dead
    /// nodes left behind.
    pub fn open(name: &str) -> Result<Self, StreamError> {
        iceoryx2::prelude::set_log_level_from_env_or(LogLevel::Error);
        let (node, service) = open_service(name, "ribbon_actuator")?;
        let _ = node.try_cleanup_dead_nodes();
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| StreamError::Open {
                name: name.into(),
                what: "create the publisher",
                reason: format!("{e:?}"),
            })?;
        Ok(StatePublisher {
            name: name.into(),
            publisher,
            _service: service,
            _node: node,
            sequence: 0,
        })
    }

    /// The service name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Sends a copy of `state` (one copy, straight into the loaned shared memory), numbered
    /// and stamped. Returns the sequence number sent.
    pub fn publish(&mut self, state: &StepState) -> Result<u64, StreamError> {
        let transfer = |what: &'static str, e: &dyn std::fmt::Debug| StreamError::Transfer {
            name: self.name.clone(),
            what,
            reason: format!("{e:?}"),
        };
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| transfer("loan a sample", &e))?;
        let mut sample = sample.write_payload(*state);
        self.sequence += 1;
        let p = sample.payload_mut();
        p.sequence = self.sequence;
        p.sent_wall_ns = wall_ns();
        sample.send().map_err(|e| transfer("send", &e))?;
        Ok(self.sequence)
    }
}

/// Nanoseconds since the Unix epoch (the clock shared by all processes of the machine).
pub fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// A co-located controller's side.
pub struct StateSubscriber {
    subscriber: Subscriber<ipc::Service, StepState, ()>,
    _service: Service,
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for StateSubscriber {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StateSubscriber").finish_non_exhaustive()
    }
}

impl StateSubscriber {
    /// Opens (or creates, if the node is not up yet) the service `name` and subscribes.
    pub fn open(name: &str) -> Result<Self, StreamError> {
        iceoryx2::prelude::set_log_level_from_env_or(LogLevel::Error);
        let (node, service) = open_service(name, "ribbon_state_subscriber")?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(BUFFER)
            .create()
            .map_err(|e| StreamError::Open {
                name: name.into(),
                what: "create the subscriber",
                reason: format!("{e:?}"),
            })?;
        Ok(StateSubscriber {
            subscriber,
            _service: service,
            _node: node,
        })
    }

    /// The next sample, if any: a view into shared memory, no copy (`sample.payload()`).
    pub fn receive(&self) -> Result<Option<Sample<ipc::Service, StepState, ()>>, StreamError> {
        self.subscriber.receive().map_err(|e| StreamError::Transfer {
            name: String::new(),
            what: "receive",
            reason: format!("{e:?}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_payload_has_no_padding_and_a_fixed_size() {
        // As declared: 2 u64 + 12 f64 + 6 u32 (`snapping` and its padding among them) + the
        // 2 f64 of the onset + the pose arrays.
        let expected = 8 * 2 + 8 * 12 + 4 * 6 + 8 * 2 + MAX_POSES * (3 + 4) * 8;
        assert_eq!(std::mem::size_of::<StepState>(), expected);
        assert_eq!(unsafe { <StepState as ZeroCopySend>::type_name() }, TYPE_NAME);
        assert_eq!(service_name("/", "ribbon_actuator"), "/ribbon_actuator/state");
        assert_eq!(service_name("/lab/a", "arm"), "/lab/a/arm/state");
    }
}
