//! What the node publishes: the messages of a [`Snapshot`] and of a snap event, and the
//! three publishing tasks, each at its own rate and only for topics someone subscribes to.

use super::sim_thread::{Link, Snapshot};
use crate::Real;
use crate::dynamics::hybrid::{Mode, SnapEvent};
use crate::observe::Pose;
use crate::ros::msg::{self, Header};
use crate::ros::record::{Recorder, Topic};
use nalgebra::{UnitQuaternion, Vector3};
use ros2_client::builtin_interfaces::Time;
use ros2_client::{Node, Publisher};
use std::time::Duration;

/// How often a publishing task with no subscriber looks again: a new subscriber's first
/// message follows the node's discovery of it by at most this plus one publishing period
/// (docs/node.md's 0.1 s with room: 25 + 33 ms at the centerline's 30 Hz). A look is a count
/// of matched readers, nothing serialized.
const UNHEARD_TOPIC_CHECK: Duration = Duration::from_millis(25);

/// A ROS time of `t` seconds, to the nearest nanosecond (0 for a negative or non-finite
/// `t`).
pub fn stamp(t: Real) -> Time {
    let t = if t.is_finite() && t > 0.0 { t } else { 0.0 };
    let mut sec = t.floor();
    let mut nanosec = ((t - sec) * 1e9).round();
    if nanosec >= 1e9 {
        sec += 1.0;
        nanosec = 0.0;
    }
    Time::new(sec as i32, nanosec as u32)
}

/// `x` if finite, else `fallback`: the node never publishes a non-finite number.
pub fn finite_or(x: Real, fallback: Real) -> Real {
    if x.is_finite() { x } else { fallback }
}

/// The `snap_events` message of a snap, stamped in simulated time.
pub fn snap_event(e: &SnapEvent, sequence: u32, t_b: Real) -> msg::SnapEvent {
    msg::SnapEvent {
        stamp: stamp(e.time),
        sequence,
        phi_left: finite_or(e.stage_at_onset[0], 0.0),
        phi_right: finite_or(e.stage_at_onset[1], 0.0),
        y0_before: finite_or(e.y0_before, 0.0),
        y0_after: finite_or(e.y0_after, 0.0),
        energy_released: finite_or(e.energy_released, 0.0),
        peak_kinetic_energy: finite_or(e.peak_kinetic_energy, 0.0),
        duration: finite_or(e.duration, 0.0),
        duration_over_tb: finite_or(e.duration / t_b, 0.0),
        transit_time: e.transit_time.map_or(-1.0, |t| finite_or(t, -1.0)),
        kind: e.kind.name().into(),
        end: e.end.name().into(),
    }
}

/// The `state` message of a snapshot, stamped on the node's clock as every other message
/// (`sim_time` holds the simulated time).
pub fn ribbon_state(stamper: &Stamper, s: &Snapshot) -> msg::RibbonState {
    let v = &s.view;
    let e = &v.energy;
    msg::RibbonState {
        stamp: stamper.stamp(v.time),
        phi_left: finite_or(v.stage[0], 0.0),
        phi_right: finite_or(v.stage[1], 0.0),
        setpoint_left: finite_or(v.setpoint[0], 0.0),
        setpoint_right: finite_or(v.setpoint[1], 0.0),
        speed_left: finite_or(v.speed[0], 0.0),
        speed_right: finite_or(v.speed[1], 0.0),
        torque_left: finite_or(v.torque[0], 0.0),
        torque_right: finite_or(v.torque[1], 0.0),
        y0: finite_or(v.y0, 0.0),
        elastic_energy: finite_or(e.elastic(), 0.0),
        stretch_energy: finite_or(e.stretch, 0.0),
        bend_energy: finite_or(e.bend, 0.0),
        twist_energy: finite_or(e.twist, 0.0),
        ribbon_stretch_energy: finite_or(e.ribbon_stretch, 0.0),
        gravity_energy: finite_or(e.gravity, 0.0),
        kinetic_energy: finite_or(v.kinetic, 0.0),
        negative_eigenvalues: v.negative,
        lowest_eigenvalue: finite_or(v.lowest, 0.0),
        snapping: v.snapping.is_some(),
        snap_onset_left: v.snapping.map_or(0.0, |p| finite_or(p[0], 0.0)),
        snap_onset_right: v.snapping.map_or(0.0, |p| finite_or(p[1], 0.0)),
        distance_to_snap: finite_or(v.margins[0], -1.0),
        margin_left_positive: finite_or(v.margins[1], -1.0),
        margin_left_negative: finite_or(v.margins[2], -1.0),
        margin_right_positive: finite_or(v.margins[3], -1.0),
        margin_right_negative: finite_or(v.margins[4], -1.0),
        min_distance_over_w: v.shape.map_or(-1.0, |x| finite_or(x.min_distance_over_w, -1.0)),
        self_contact: v.shape.is_some_and(|x| x.surface_gap_over_h < 1.0),
        mode: match v.mode {
            Mode::QuasiStatic => "quasi-static".into(),
            Mode::Dynamic => "dynamic".into(),
        },
        active_terms: v.active_terms.clone(),
        sim_time: finite_or(v.time, 0.0),
        real_time_factor: finite_or(s.rtf, 0.0),
        rejected_commands: s.rejected,
        solver_retries: v.retries,
        overruns: s.overruns,
    }
}

/// The message of a centerline pose, or none if a number of it is not finite.
fn pose(p: &Pose) -> Option<msg::Pose> {
    let [x, y, z] = p.position;
    let [qx, qy, qz, qw] = p.orientation;
    [x, y, z, qx, qy, qz, qw]
        .iter()
        .all(|v| v.is_finite())
        .then_some(msg::Pose {
            position: msg::Point { x, y, z },
            orientation: msg::Quaternion {
                x: qx,
                y: qy,
                z: qz,
                w: qw,
            },
        })
}

/// The stamps of the node's messages: on the system clock in realtime mode (the simulation
/// is paced to it from the start), in simulated time in fast mode (which `/clock` publishes).
/// A stamp is the epoch plus the simulated time, added in whole nanoseconds: at 1.8e9 s of
/// system clock a sum in `f64` would round to 0.24 us, and two messages of one period must
/// carry one stamp.
pub struct Stamper {
    epoch: Real,
    epoch_ns: i128,
    frame_id: String,
}

impl Stamper {
    /// The stamper of a node in `fast` mode or not, its messages in `frame_id`.
    pub fn new(fast: bool, frame_id: String) -> Self {
        let epoch = if fast {
            0.0
        } else {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64())
        };
        Self::with_epoch(epoch, frame_id)
    }

    /// The stamper whose stamps are simulated time plus `epoch` (s), as recorded.
    pub fn with_epoch(epoch: Real, frame_id: String) -> Self {
        let epoch_ns = if epoch.is_finite() && epoch > 0.0 {
            (epoch * 1e9).round() as i128
        } else {
            0
        };
        Self {
            epoch,
            epoch_ns,
            frame_id,
        }
    }

    /// What it adds to simulated time (s): 0 in fast mode.
    pub fn epoch(&self) -> Real {
        self.epoch
    }

    /// The stamp of simulated time `t` (the epoch's for a negative or non-finite `t`).
    pub fn stamp(&self, t: Real) -> Time {
        let t_ns = if t.is_finite() && t > 0.0 {
            (t * 1e9).round() as i128
        } else {
            0
        };
        let ns = (self.epoch_ns + t_ns).clamp(0, i128::from(i32::MAX) * 1_000_000_000);
        Time::new((ns / 1_000_000_000) as i32, (ns % 1_000_000_000) as u32)
    }

    /// The header of simulated time `t`.
    pub fn header(&self, t: Real) -> Header {
        Header {
            stamp: self.stamp(t),
            frame_id: self.frame_id.clone(),
        }
    }
}

/// The `joint_states` message of a snapshot's view.
pub fn joint_state(stamper: &Stamper, v: &crate::actuator::View) -> msg::JointState {
    msg::JointState {
        header: stamper.header(v.time),
        name: vec!["left_stage".to_string(), "right_stage".to_string()],
        position: v.stage.iter().map(|x| finite_or(*x, 0.0)).collect(),
        velocity: v.speed.iter().map(|x| finite_or(*x, 0.0)).collect(),
        effort: v.torque.iter().map(|x| finite_or(*x, 0.0)).collect(),
    }
}

/// A publishing interval at `rate` (Hz) that skips the ticks it missed.
fn interval(rate: Real) -> tokio::time::Interval {
    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / rate));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    tick
}

/// Publishes `joint_states` at `rate`, and in fast mode `/clock` with it; records each
/// `joint_states` message if the node records (whoever listens).
pub async fn joint_states(
    node: &Node,
    link: &Link,
    stamper: &Stamper,
    rate: Real,
    pub_js: Publisher<msg::JointState>,
    pub_clock: Option<Publisher<msg::Clock>>,
    recorder: Option<&Recorder>,
) {
    let mut tick = interval(rate);
    // /clock only moves forward: a tick that finds the simulation where the last one left it
    // (a starved simulation thread on a loaded machine) publishes no clock.
    let mut last_clock = Real::NEG_INFINITY;
    loop {
        tick.tick().await;
        // Nothing is serialized for a topic nobody subscribes to (the spinner keeps the
        // counts; a new subscriber gets the next message), unless it is recorded.
        let js_heard = pub_js.get_subscription_count(node) > 0;
        let js_live = js_heard || recorder.is_some();
        let clock_live = pub_clock.as_ref().is_some_and(|p| p.get_subscription_count(node) > 0);
        if !(js_live || clock_live) {
            tokio::time::sleep(UNHEARD_TOPIC_CHECK).await;
            continue;
        }
        let Some(s) = link.snapshot() else { continue };
        let v = &s.view;
        if js_live {
            let m = joint_state(stamper, v);
            if let Some(r) = recorder {
                r.record(Topic::JointStates, v.time, &m);
            }
            if js_heard {
                let _ = pub_js.async_publish(m).await;
            }
        }
        if let Some(p) = pub_clock.as_ref().filter(|_| clock_live && v.time > last_clock) {
            last_clock = v.time;
            let _ = p
                .async_publish(msg::Clock {
                    clock: stamper.stamp(v.time),
                })
                .await;
        }
    }
}

/// Publishes `state` and the stage wrenches at `rate`, the state of a snap's onset at once,
/// and every snap event (transient local: late joiners get them, so they are published
/// whoever listens); records each `state` and `snap_events` message if the node records.
#[allow(clippy::too_many_arguments)]
pub async fn state_and_events(
    node: &Node,
    link: &Link,
    stamper: &Stamper,
    rate: Real,
    pub_state: Publisher<msg::RibbonState>,
    pub_snaps: Publisher<msg::SnapEvent>,
    pub_wrench: [Publisher<msg::WrenchStamped>; 2],
    recorder: Option<&Recorder>,
) {
    let mut tick = interval(rate);
    loop {
        tokio::select! {
            _ = tick.tick() => {}
            // The state of a period in which a snap began or that took commands, at once;
            // the next tick a period later.
            _ = link.publish_now.notified() => tick.reset(),
        }
        // The state of the control period in which a snap began, at once: a controller
        // learns of the snap within a control period of its onset.
        let onsets = std::mem::take(&mut link.lock().onsets);
        let state_heard = pub_state.get_subscription_count(node) > 0;
        let state_live = state_heard || recorder.is_some();
        if state_live {
            for o in &onsets {
                let m = ribbon_state(stamper, o);
                if let Some(r) = recorder {
                    r.record(Topic::State, o.view.time, &m);
                }
                if state_heard {
                    let _ = pub_state.async_publish(m).await;
                }
            }
        }
        let wrench_live = pub_wrench.each_ref().map(|p| p.get_subscription_count(node) > 0);
        let snaps_live = pub_snaps.get_subscription_count(node) > 0;
        if !(state_live || snaps_live || wrench_live.contains(&true)) && link.lock().events.is_empty() {
            tokio::time::sleep(UNHEARD_TOPIC_CHECK).await;
            continue;
        }
        let (snap, events) = {
            let mut s = link.lock();
            let snap = (state_live || wrench_live.contains(&true))
                .then(|| s.snapshot.clone())
                .flatten();
            (snap, std::mem::take(&mut s.events))
        };
        for e in events {
            let t = e.stamp.to_nanos() as Real * 1e-9;
            let e = stamped_event(stamper, e);
            if let Some(r) = recorder {
                r.record(Topic::SnapEvents, t, &e);
            }
            let _ = pub_snaps.async_publish(e).await;
        }
        let Some(s) = snap else { continue };
        for (k, p) in pub_wrench.iter().enumerate() {
            if wrench_live[k] {
                let w = &s.view.wrench[k];
                let m = msg::WrenchStamped {
                    header: stamper.header(s.view.time),
                    wrench: msg::Wrench {
                        force: v3(w.force),
                        torque: v3(w.torque),
                    },
                };
                let _ = p.async_publish(m).await;
            }
        }
        if state_live {
            let m = ribbon_state(stamper, &s);
            if let Some(r) = recorder {
                r.record(Topic::State, s.view.time, &m);
            }
            if state_heard {
                let _ = pub_state.async_publish(m).await;
            }
        }
    }
}

/// A snap event as published: the simulation stamps in simulated time, the node's clock
/// may differ.
pub fn stamped_event(stamper: &Stamper, mut e: msg::SnapEvent) -> msg::SnapEvent {
    e.stamp = stamper.stamp(e.stamp.to_nanos() as Real * 1e-9);
    e
}

/// Publishes `centerline` and the ribbon's `markers` (width `2 half_width`) at `rate`.
pub async fn centerline(
    node: &Node,
    link: &Link,
    stamper: &Stamper,
    rate: Real,
    half_width: Real,
    pub_center: Publisher<msg::PoseArray>,
    pub_markers: Publisher<msg::Marker>,
) {
    let mut tick = interval(rate);
    loop {
        tick.tick().await;
        let markers_live = pub_markers.get_subscription_count(node) > 0;
        let center_live = pub_center.get_subscription_count(node) > 0;
        if !(markers_live || center_live) {
            tokio::time::sleep(UNHEARD_TOPIC_CHECK).await;
            continue;
        }
        let Some(s) = link.snapshot() else { continue };
        let poses: Vec<msg::Pose> = s.view.poses.iter().filter_map(pose).collect();
        if markers_live {
            let marker = ribbon_marker(stamper.header(s.view.time), &poses, half_width);
            let _ = pub_markers.async_publish(marker).await;
        }
        if center_live {
            let m = msg::PoseArray {
                header: stamper.header(s.view.time),
                poses,
            };
            let _ = pub_center.async_publish(m).await;
        }
    }
}

/// The ribbon as a strip of triangles: at each centerline pose the two edges at `±w/2`
/// along the width direction `d2` (the pose's second axis).
fn ribbon_marker(header: Header, poses: &[msg::Pose], half_width: Real) -> msg::Marker {
    let edges: Vec<[msg::Point; 2]> = poses
        .iter()
        .map(|p| {
            let o = p.orientation;
            let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z));
            let d2 = q * Vector3::y() * half_width;
            let c = Vector3::new(p.position.x, p.position.y, p.position.z);
            let pt = |v: Vector3<Real>| msg::Point { x: v.x, y: v.y, z: v.z };
            [pt(c - d2), pt(c + d2)]
        })
        .collect();
    let mut points = Vec::with_capacity(6 * edges.len());
    for w in edges.windows(2) {
        let ([a0, a1], [b0, b1]) = (w[0], w[1]);
        points.extend([a0, a1, b0, a1, b1, b0]);
    }
    msg::Marker {
        header: header.clone(),
        ns: "ribbon".into(),
        id: 0,
        kind: 11,
        action: 0,
        pose: msg::Pose {
            position: msg::Point::default(),
            orientation: msg::Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
        scale: msg::Vector3 { x: 1.0, y: 1.0, z: 1.0 },
        color: msg::ColorRGBA {
            r: 0.85,
            g: 0.55,
            b: 0.2,
            a: 1.0,
        },
        lifetime: msg::Duration::default(),
        frame_locked: false,
        points,
        colors: Vec::new(),
        texture_resource: String::new(),
        texture: msg::CompressedImage {
            header,
            format: String::new(),
            data: Vec::new(),
        },
        uv_coordinates: Vec::new(),
        text: String::new(),
        mesh_resource: String::new(),
        mesh_file: msg::MeshFile::default(),
        mesh_use_embedded_materials: false,
    }
}

fn v3(a: [Real; 3]) -> msg::Vector3 {
    msg::Vector3 {
        x: finite_or(a[0], 0.0),
        y: finite_or(a[1], 0.0),
        z: finite_or(a[2], 0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A snapshot's `state` and `joint_states` carry one stamp, in either clock mode: the
    /// epoch plus the simulated time, to the nanosecond (the sum in f64 at 1.8e9 s rounds
    /// to 0.24 us).
    #[test]
    fn one_snapshot_one_stamp_in_both_clock_modes() {
        let cfg = crate::config::SimConfig::default_config();
        let mut actuator = crate::actuator::Actuator::new(&cfg, 1.0).unwrap();
        actuator.command([0.1, 0.1]);
        for _ in 0..7 {
            actuator.period(1e-3);
        }
        let (view, _) = actuator.view();
        let snap = Snapshot {
            view,
            rtf: 1.0,
            overruns: 0,
            rejected: 0,
        };
        for epoch in [0.0, 1_797_754_827.479_260_8] {
            let stamper = Stamper::with_epoch(epoch, "world".into());
            let state = ribbon_state(&stamper, &snap);
            let joints = joint_state(&stamper, &snap.view);
            assert_eq!(state.stamp, joints.header.stamp, "epoch {epoch}");
            let ns = state.stamp.to_nanos() as i128;
            let expected = (epoch * 1e9).round() as i128 + (snap.view.time * 1e9).round() as i128;
            assert_eq!(ns, expected, "epoch {epoch}");
        }
    }
}
