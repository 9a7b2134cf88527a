//! Rust mirrors of the ROS 2 messages the node uses, field for field in the order of their
//! definitions (CDR serializes fields in order): the project's own `msg/SnapEvent.msg` and
//! `msg/RibbonState.msg`, and the standard ones (std_msgs, geometry_msgs, sensor_msgs,
//! rosgraph_msgs, std_srvs, diagnostic_msgs) that ros2-client does not ship.

use ros2_client::Message;
use ros2_client::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// std_msgs/msg/Header.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time stamp.
    pub stamp: Time,
    /// Frame.
    pub frame_id: String,
}
impl Message for Header {}

/// diagnostic_msgs/msg/KeyValue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// What is measured.
    pub key: String,
    /// Its value, as text.
    pub value: String,
}

/// diagnostic_msgs/msg/DiagnosticStatus.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// `OK` (0), `WARN` (1), `ERROR` (2) or `STALE` (3).
    pub level: u8,
    /// What is reported on, `<node>: <part>` by convention.
    pub name: String,
    /// A human-readable summary.
    pub message: String,
    /// The device.
    pub hardware_id: String,
    /// The figures.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// Level OK.
    pub const OK: u8 = 0;
    /// Level WARN.
    pub const WARN: u8 = 1;
    /// Level ERROR.
    pub const ERROR: u8 = 2;
}

/// diagnostic_msgs/msg/DiagnosticArray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp (the node's clock).
    pub header: Header,
    /// One status per part.
    pub status: Vec<DiagnosticStatus>,
}
impl Message for DiagnosticArray {}

/// std_msgs/msg/Float64.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Float64 {
    /// Value.
    pub data: f64,
}
impl Message for Float64 {}

/// std_msgs/msg/MultiArrayDimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Label.
    pub label: String,
    /// Size.
    pub size: u32,
    /// Stride.
    pub stride: u32,
}

/// std_msgs/msg/MultiArrayLayout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct MultiArrayLayout {
    /// Dimensions.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding at the start.
    pub data_offset: u32,
}

/// std_msgs/msg/Float64MultiArray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout.
    pub layout: MultiArrayLayout,
    /// Data.
    pub data: Vec<f64>,
}
impl Message for Float64MultiArray {}

/// sensor_msgs/msg/JointState.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad).
    pub position: Vec<f64>,
    /// Velocities (rad/s).
    pub velocity: Vec<f64>,
    /// Efforts (N m).
    pub effort: Vec<f64>,
}
impl Message for JointState {}

/// geometry_msgs/msg/Point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Point {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// geometry_msgs/msg/Quaternion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

/// geometry_msgs/msg/Pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// geometry_msgs/msg/PoseArray.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseArray {
    /// Header.
    pub header: Header,
    /// Poses.
    pub poses: Vec<Pose>,
}
impl Message for PoseArray {}

/// geometry_msgs/msg/Vector3.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// geometry_msgs/msg/Wrench.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force (N).
    pub force: Vector3,
    /// Torque (N m).
    pub torque: Vector3,
}

/// geometry_msgs/msg/WrenchStamped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Header.
    pub header: Header,
    /// Wrench.
    pub wrench: Wrench,
}
impl Message for WrenchStamped {}

/// builtin_interfaces/msg/Duration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds.
    pub nanosec: u32,
}

/// std_msgs/msg/ColorRGBA.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct ColorRGBA {
    /// Red.
    pub r: f32,
    /// Green.
    pub g: f32,
    /// Blue.
    pub b: f32,
    /// Opacity.
    pub a: f32,
}

/// sensor_msgs/msg/CompressedImage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Header.
    pub header: Header,
    /// Format.
    pub format: String,
    /// Bytes.
    pub data: Vec<u8>,
}

/// visualization_msgs/msg/UVCoordinate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UVCoordinate {
    /// u.
    pub u: f32,
    /// v.
    pub v: f32,
}

/// visualization_msgs/msg/MeshFile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct MeshFile {
    /// File name.
    pub filename: String,
    /// Bytes.
    pub data: Vec<u8>,
}

/// visualization_msgs/msg/Marker (the ROS 2 definition, with textures and mesh files).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Marker {
    /// Header.
    pub header: Header,
    /// Namespace.
    pub ns: String,
    /// Id.
    pub id: i32,
    /// Type (11: TRIANGLE_LIST).
    #[serde(rename = "type")]
    pub kind: i32,
    /// Action (0: ADD).
    pub action: i32,
    /// Pose.
    pub pose: Pose,
    /// Scale.
    pub scale: Vector3,
    /// Color.
    pub color: ColorRGBA,
    /// Lifetime (zero: forever).
    pub lifetime: Duration,
    /// Frame locked.
    pub frame_locked: bool,
    /// Points.
    pub points: Vec<Point>,
    /// Per-point colors.
    pub colors: Vec<ColorRGBA>,
    /// Texture resource.
    pub texture_resource: String,
    /// Texture.
    pub texture: CompressedImage,
    /// Texture coordinates.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// Text.
    pub text: String,
    /// Mesh resource.
    pub mesh_resource: String,
    /// Mesh file.
    pub mesh_file: MeshFile,
    /// Mesh materials.
    pub mesh_use_embedded_materials: bool,
}
impl Message for Marker {}

/// rosgraph_msgs/msg/Clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// Time.
    pub clock: Time,
}
impl Message for Clock {}

/// std_srvs/srv/Trigger request (empty; IDL needs one member).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct TriggerRequest {
    /// IDL's placeholder for an empty structure.
    pub structure_needs_at_least_one_member: u8,
}
impl Message for TriggerRequest {}

/// std_srvs/srv/Trigger response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether it worked.
    pub success: bool,
    /// What happened.
    pub message: String,
}
impl Message for TriggerResponse {}

/// ribbon_actuator/msg/SnapEvent (msg/SnapEvent.msg).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SnapEvent {
    /// Time of the onset.
    pub stamp: Time,
    /// Snaps since the start or the last reset, from 1.
    pub sequence: u32,
    /// Left stage angle at the onset (rad).
    pub phi_left: f64,
    /// Right stage angle at the onset (rad).
    pub phi_right: f64,
    /// `y0` before (m).
    pub y0_before: f64,
    /// `y0` after (m).
    pub y0_after: f64,
    /// Elastic energy released (J).
    pub energy_released: f64,
    /// Peak kinetic energy (J).
    pub peak_kinetic_energy: f64,
    /// Onset to end (s).
    pub duration: f64,
    /// `duration / t_b`.
    pub duration_over_tb: f64,
    /// Onset to the midpoint's passage (s); -1 if none.
    pub transit_time: f64,
    /// "flip" or "fold".
    pub kind: String,
    /// How the record ended: "settled", "next-snap" or "unfinished".
    pub end: String,
}
impl Message for SnapEvent {}

/// ribbon_actuator/msg/RibbonState (msg/RibbonState.msg).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RibbonState {
    /// The node's clock.
    pub stamp: Time,
    /// Left stage angle (rad).
    pub phi_left: f64,
    /// Right stage angle (rad).
    pub phi_right: f64,
    /// Left setpoint (rad).
    pub setpoint_left: f64,
    /// Right setpoint (rad).
    pub setpoint_right: f64,
    /// Left stage speed (rad/s).
    pub speed_left: f64,
    /// Right stage speed (rad/s).
    pub speed_right: f64,
    /// Left stage torque (N m).
    pub torque_left: f64,
    /// Right stage torque (N m).
    pub torque_right: f64,
    /// `y0` (m).
    pub y0: f64,
    /// Elastic energy (J).
    pub elastic_energy: f64,
    /// Stretching energy (J).
    pub stretch_energy: f64,
    /// Bending energy (J).
    pub bend_energy: f64,
    /// Twisting energy (J).
    pub twist_energy: f64,
    /// In-plane stretching energy (J).
    pub ribbon_stretch_energy: f64,
    /// Gravitational energy (J).
    pub gravity_energy: f64,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Negative eigenvalues (-1 in dynamic mode).
    pub negative_eigenvalues: i32,
    /// Lowest eigenvalue (1/s²; 0 in dynamic mode).
    pub lowest_eigenvalue: f64,
    /// A snap under way.
    pub snapping: bool,
    /// Left stage angle at the onset of the snap under way (rad; 0 when none).
    pub snap_onset_left: f64,
    /// Right stage angle at the onset (rad; 0 when none).
    pub snap_onset_right: f64,
    /// Predicted stage travel to the next fold along the line to the setpoints (rad); -1
    /// if none within half a turn or unknown.
    pub distance_to_snap: f64,
    /// The left stage alone, in its positive direction (rad; -1 as above).
    pub margin_left_positive: f64,
    /// The left stage alone, in its negative direction (rad; -1 as above).
    pub margin_left_negative: f64,
    /// The right stage alone, in its positive direction (rad; -1 as above).
    pub margin_right_positive: f64,
    /// The right stage alone, in its negative direction (rad; -1 as above).
    pub margin_right_negative: f64,
    /// Closest approach of the centerline to itself, over `w`.
    pub min_distance_over_w: f64,
    /// Two cross-sections closer than `h`.
    pub self_contact: bool,
    /// "quasi-static" or "dynamic".
    pub mode: String,
    /// Energy terms in use.
    pub active_terms: Vec<String>,
    /// Simulated time (s).
    pub sim_time: f64,
    /// Real-time factor.
    pub real_time_factor: f64,
    /// Rejected commands.
    pub rejected_commands: u64,
    /// Retried dynamic steps.
    pub solver_retries: u64,
    /// Control periods published after their end (realtime mode).
    pub overruns: u64,
}
impl Message for RibbonState {}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field names of a `.msg` file, in order.
    fn msg_fields(text: &str) -> Vec<String> {
        text.lines()
            .map(|l| l.split('#').next().unwrap().trim())
            .filter(|l| !l.is_empty())
            .map(|l| l.split_whitespace().nth(1).expect("type and name").to_string())
            .collect()
    }

    /// The field names of a mirror, in serialization order (serde_json's
    /// `preserve_order` keeps it).
    fn mirror_fields<T: Serialize>(value: &T) -> Vec<String> {
        match serde_json::to_value(value).unwrap() {
            serde_json::Value::Object(m) => m.keys().cloned().collect(),
            _ => panic!("a struct"),
        }
    }

    fn snap() -> SnapEvent {
        SnapEvent {
            stamp: Time::new(3, 5),
            sequence: 1,
            phi_left: 2.07,
            phi_right: 2.07,
            y0_before: 0.017,
            y0_after: 0.033,
            energy_released: 0.09,
            peak_kinetic_energy: 0.04,
            duration: 1.3,
            duration_over_tb: 117.0,
            transit_time: 0.11,
            kind: "flip".into(),
            end: "settled".into(),
        }
    }

    #[test]
    fn mirrors_follow_the_msg_files_field_by_field() {
        let snap_msg = include_str!("../../msg/SnapEvent.msg");
        assert_eq!(mirror_fields(&snap()), msg_fields(snap_msg));
        let state_msg = include_str!("../../msg/RibbonState.msg");
        let state = RibbonState {
            stamp: Time::ZERO,
            phi_left: 0.0,
            phi_right: 0.0,
            setpoint_left: 0.0,
            setpoint_right: 0.0,
            speed_left: 0.0,
            speed_right: 0.0,
            torque_left: 0.0,
            torque_right: 0.0,
            y0: 0.0,
            elastic_energy: 0.0,
            stretch_energy: 0.0,
            bend_energy: 0.0,
            twist_energy: 0.0,
            ribbon_stretch_energy: 0.0,
            gravity_energy: 0.0,
            kinetic_energy: 0.0,
            negative_eigenvalues: 0,
            lowest_eigenvalue: 0.0,
            snapping: true,
            snap_onset_left: 2.0,
            snap_onset_right: 2.01,
            distance_to_snap: -1.0,
            margin_left_positive: 0.3,
            margin_left_negative: -1.0,
            margin_right_positive: 0.4,
            margin_right_negative: 1.5,
            min_distance_over_w: 4.0,
            self_contact: false,
            mode: "quasi-static".into(),
            active_terms: vec!["bend".into()],
            sim_time: 0.0,
            real_time_factor: 1.0,
            rejected_commands: 0,
            solver_retries: 0,
            overruns: 0,
        };
        assert_eq!(mirror_fields(&state), msg_fields(state_msg));
    }

    #[test]
    fn snap_event_round_trips_through_cdr() {
        let s = snap();
        let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&s).unwrap();
        let (back, _) = cdr_encoding::from_bytes::<SnapEvent, byteorder::LittleEndian>(&bytes).unwrap();
        assert_eq!(back, s);
        // Layout: Time (8), u32 (4), pad to 8 (4), 9 × f64 (72), string length (4) + "flip\0",
        // pad to 4 (3), string length (4) + "settled\0".
        assert_eq!(bytes.len(), 8 + 4 + 4 + 72 + 4 + 5 + 3 + 4 + 8);
    }
}
