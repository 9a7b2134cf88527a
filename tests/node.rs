//! The node over DDS: each test starts it in-process on its own ROS domain, restricted to
//! loopback, in fast mode, and drives it from a separate ros2-client participant as an
//! external controller would. Every receive has a timeout; no wall-clock maximum is
//! asserted.

mod common;

use common::{NodeProcess, call, client, controller, runtime, topic};
use futures::StreamExt;
use ribbon_actuator::ros::msg;
use ros2_client::QosProfile;
use std::time::Duration;

/// snap_events' profile.
fn latched() -> QosProfile {
    ribbon_actuator::ros::latched_qos()
}

/// rclpy's default profile.
fn qos() -> QosProfile {
    ribbon_actuator::ros::default_qos()
}

/// Reads joint_states until both positions are at `target` (each read within 10 s),
/// sending `command` on `publisher` before each read (latest wins: the first may go out
/// before the node's reader is matched, so it is not sent once and hoped for), and checking
/// every number is finite.
async fn reached<S, E, M>(
    stream: &mut S,
    publisher: &ros2_client::Publisher<M>,
    command: M,
    target: [f64; 2],
) -> msg::JointState
where
    S: futures::Stream<Item = Result<(msg::JointState, ros2_client::MessageInfo), E>> + Unpin,
    E: std::fmt::Debug,
    M: ros2_client::Message + Clone + std::fmt::Debug,
{
    for _ in 0..2000 {
        publisher.async_publish(command.clone()).await.unwrap();
        let Ok(Some(Ok((m, _)))) = tokio::time::timeout(Duration::from_secs(10), stream.next()).await else {
            panic!("no joint_states");
        };
        assert!(
            m.position
                .iter()
                .chain(&m.velocity)
                .chain(&m.effort)
                .all(|x| x.is_finite())
        );
        if (m.position[0] - target[0]).abs() < 1e-9 && (m.position[1] - target[1]).abs() < 1e-9 {
            return m;
        }
    }
    panic!("stages never reached {target:?}");
}

#[test]
fn stage_commands_move_the_stages_seen_in_joint_states() {
    let domain = 61;
    runtime().block_on(async {
        let _node = NodeProcess::start(domain, &["clock.mode:=fast", "model.ribbon_stretch:=off"]);
        let mut c = controller(domain);
        let t_js = topic(&c, "/", "joint_states", "sensor_msgs", "JointState", &qos());
        let t_left = topic(&c, "/left_stage", "command", "std_msgs", "Float64", &qos());
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &qos());
        let js = c.create_subscription::<msg::JointState>(&t_js, None).unwrap();
        let left = c.create_publisher::<msg::Float64>(&t_left, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        let mut stream = Box::pin(js.async_stream());
        // Wait for the node, then command and watch until the stages get there.
        let first = tokio::time::timeout(Duration::from_secs(20), stream.next()).await;
        let first = first.expect("joint_states arrive");
        let (m, _) = first.unwrap().unwrap();
        assert_eq!(m.name, vec!["left_stage", "right_stage"]);
        // What `ros2 topic pub /left_stage/command std_msgs/msg/Float64 "{data: 0.2}"` does
        // (it publishes at 1 Hz until stopped).
        let m = reached(&mut stream, &left, msg::Float64 { data: 0.2 }, [0.2, 0.0]).await;
        // A twisted stage holds a torque of the stage's sign.
        assert!(m.effort[0] > 0.0, "{m:?}");
        // forward_command_controller style.
        let both = msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![0.3, 0.3],
        };
        reached(&mut stream, &cmd, both, [0.3, 0.3]).await;
        // The quick move rings the ribbon (the hybrid integrates it); once it has settled
        // the two torques agree (mirror symmetry; 1e-6 is far above the solver's residual).
        let mut settled = false;
        for _ in 0..3000 {
            let Ok(Some(Ok((m, _)))) = tokio::time::timeout(Duration::from_secs(10), stream.next()).await else {
                panic!("no joint_states");
            };
            if (m.effort[0] - m.effort[1]).abs() < 1e-6 * m.effort[0].abs() && m.velocity == [0.0, 0.0] {
                settled = true;
                break;
            }
        }
        assert!(settled, "the torques never became symmetric");
    });
}

/// Reads the next message of `stream` within 10 s.
async fn next<S, M, E>(stream: &mut S) -> M
where
    S: futures::Stream<Item = Result<(M, ros2_client::MessageInfo), E>> + Unpin,
    E: std::fmt::Debug,
{
    match tokio::time::timeout(Duration::from_secs(10), stream.next()).await {
        Ok(Some(Ok((m, _)))) => m,
        other => panic!("no message: {:?}", other.map(|o| o.map(|r| r.map(|_| ()))).is_ok()),
    }
}

#[test]
fn a_ramp_through_the_fold_gives_one_snap_event_and_bad_commands_are_counted() {
    // The default config (in-plane stretching included), slow stages (0.5 rad/s: 0.006 rad
    // per t_b) so the hybrid tracks the equilibrium to the fold, ramped to 180 deg: one snap,
    // at the offline sweep's fold with the sweep's jump, and the arch inside out at the end.
    let (expected, jump) = {
        let cfg = ribbon_actuator::config::SimConfig::default_config();
        let model = ribbon_actuator::rod::RodModel::new(&cfg).unwrap();
        let mut s = ribbon_actuator::solver::Solver::new(model, cfg.solver);
        let opts = ribbon_actuator::solver::sweep::SweepOptions::default();
        let res = ribbon_actuator::solver::sweep::sweep(&mut s, opts, |_| {}).unwrap();
        (res.phi_star.unwrap().to_degrees(), res.snaps[0].jump.clone())
    };
    let domain = 62;
    let _node = NodeProcess::start(
        domain,
        &["clock.mode:=fast", "stage.max_speed:=0.5", "damping.drag:=2.0"],
    );
    runtime().block_on(async {
        let mut c = controller(domain);
        let spinner = c.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let latched = latched();
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &qos());
        let t_snaps = topic(&c, "/", "snap_events", "ribbon_actuator", "SnapEvent", &latched);
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &qos());
        let t_right = topic(&c, "/right_stage", "command", "std_msgs", "Float64", &qos());
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let snaps = c.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        let right = c.create_publisher::<msg::Float64>(&t_right, None).unwrap();
        let mut states = Box::pin(state.async_stream());
        let first: msg::RibbonState = next(&mut states).await;
        assert_eq!(first.mode, "quasi-static");
        // Both command readers of the node matched before anything is sent.
        common::matched(&cmd, &c).await;
        common::matched(&right, &c).await;
        // A barrage of bad commands: wrong lengths, non-finite values, beyond the limit. Six a
        // round, and the next round only when the node has counted this one (5 of the 6 at
        // least: the clamped 1e6 one may be counted or not), so the keep-last-10 endpoints
        // never hold more than they can and no command is lost to the scheduler.
        let bad = [
            vec![1.0],
            vec![f64::NAN, 0.0],
            vec![0.0, f64::INFINITY],
            vec![1e6, 1e6],
            vec![],
        ];
        for round in 0..20u64 {
            for data in &bad {
                let m = msg::Float64MultiArray {
                    layout: Default::default(),
                    data: data.clone(),
                };
                cmd.async_publish(m).await.unwrap();
            }
            right.async_publish(msg::Float64 { data: f64::NAN }).await.unwrap();
            let mut counted = 0;
            for _ in 0..2000 {
                let s: msg::RibbonState = next(&mut states).await;
                counted = s.rejected_commands;
                if counted >= 5 * (round + 1) {
                    break;
                }
            }
            assert!(counted >= 5 * (round + 1), "round {round}: {counted} counted");
        }
        // The clamped 1e6 one moved the setpoints to the limit: send them back to 0 and
        // wait until the count of rejected commands shows the barrage.
        let zero = msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![0.0, 0.0],
        };
        let mut seen = 0;
        for _ in 0..2000 {
            cmd.async_publish(zero.clone()).await.unwrap();
            let s: msg::RibbonState = next(&mut states).await;
            let numbers = [
                s.phi_left,
                s.y0,
                s.torque_left,
                s.elastic_energy,
                s.kinetic_energy,
                s.lowest_eigenvalue,
            ];
            assert!(numbers.iter().all(|x| x.is_finite()), "{s:?}");
            seen = s.rejected_commands;
            if seen >= 100 && s.setpoint_left == 0.0 && s.phi_left.abs() < 1e-9 && s.mode == "quasi-static" {
                break;
            }
        }
        // 4 rejected or clamped kinds x 20 + the NaN right-stage commands x 20 (the empty
        // array is a wrong length too): at least 100.
        assert!(seen >= 100, "rejected {seen}");
        // The ramp: a command to 180 deg; the slow stages take it there.
        let target = 180f64.to_radians();
        for _ in 0..5 {
            let m = msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![target, target],
            };
            cmd.async_publish(m).await.unwrap();
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        let mut events = Box::pin(snaps.async_stream());
        let e: msg::SnapEvent = match tokio::time::timeout(Duration::from_secs(120), events.next()).await {
            Ok(Some(Ok((m, _)))) => m,
            _ => panic!("no snap event"),
        };
        assert_eq!(e.sequence, 1);
        assert_eq!(e.kind, "flip");
        // At the sweep's fold (both located to 0.01 deg: 0.05), with its jump: the landing's
        // y0 (a smooth branch, 4e-4 R per 0.05 deg) to 1e-3 R, the lost branch's (a
        // square-root singularity at the fold, up to 1.7e-2 R between two points each within
        // 0.01 deg of it: tests/ros2/test_interop.py) to 2e-2 R, the released energy to 1 %.
        assert!((e.phi_left.to_degrees() - expected).abs() < 0.05, "{e:?} vs {expected}");
        let r = 0.108;
        assert!(
            (e.y0_after - jump.after.y0).abs() < 1e-3 * r,
            "{e:?} vs {:?}",
            jump.after.y0
        );
        assert!(
            (e.y0_before - jump.before.y0).abs() < 2e-2 * r,
            "{e:?} vs {:?}",
            jump.before.y0
        );
        let released = jump.before.energy.elastic() - jump.after.energy.elastic();
        assert!((e.energy_released / released - 1.0).abs() < 1e-2, "{e:?} vs {released}");
        // Exactly one: nothing more while the stages finish the ramp (64 deg past the fold,
        // where the flipped branch has none) and the ribbon settles; then at 180 deg the arch
        // is inside out: y0 and the torques back to zero. The state stream, not the wall
        // clock, says when that is: the stages at 180 deg and the motion settled.
        let mut done = false;
        for _ in 0..20_000 {
            let s: msg::RibbonState = next(&mut states).await;
            if (s.phi_left - target).abs() < 1e-9 && s.mode == "quasi-static" {
                // |y0| < 1e-3 R and |tau| < 1e-3 of the torque scale C/R (tests/snap.rs
                // finds both at round-off level offline).
                assert!(s.y0.abs() < 1e-3 * 0.108, "{s:?}");
                assert!(s.torque_left.abs() < 1e-3 * 1.64e-3 / 0.108, "{s:?}");
                assert!(!s.snapping, "{s:?}");
                done = true;
                break;
            }
        }
        assert!(done, "never settled at 180 deg");
        // Snap events are reliable and transient local, published when a snap ends: any
        // second one would have been sent before the state that says settled at 180 deg.
        // Read what has come (a read of a present sample takes microseconds; 1 s is room).
        let more = tokio::time::timeout(Duration::from_secs(1), events.next()).await;
        assert!(more.is_err(), "a second snap event: {more:?}");
    });
}

#[test]
fn parameters_are_checked_and_reset_applies_them() {
    use ros2_client::rcl_interfaces::{
        ListParametersRequest, ListParametersResponse, SetParametersRequest, SetParametersResponse,
    };
    use ros2_client::{Parameter, ParameterValue};
    let domain = 63;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast", "model.ribbon_stretch:=off"]);
    runtime().block_on(async {
        let mut c = controller(domain);
        let spinner = c.spinner().unwrap();
        tokio::spawn(spinner.spin());
        let set = client::<SetParametersRequest, SetParametersResponse>(
            &mut c,
            "/ribbon_actuator",
            "set_parameters",
            "rcl_interfaces",
            "SetParameters",
        );
        let reset = client::<msg::TriggerRequest, msg::TriggerResponse>(&mut c, "/", "reset", "std_srvs", "Trigger");
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &qos());
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let mut states = Box::pin(state.async_stream());
        let before: msg::RibbonState = next(&mut states).await;
        tokio::time::timeout(Duration::from_secs(20), set.wait_for_service(&c))
            .await
            .expect("parameter service");
        // Listed: every declared parameter.
        let list = client::<ListParametersRequest, ListParametersResponse>(
            &mut c,
            "/ribbon_actuator",
            "list_parameters",
            "rcl_interfaces",
            "ListParameters",
        );
        let listed = call(
            &list,
            ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            },
        )
        .await;
        for p in ribbon_actuator::params::PARAMETERS {
            assert!(
                listed.result.names.iter().any(|n| n == p.name),
                "{} not listed: {:?}",
                p.name,
                listed.result.names
            );
        }
        let request = |name: &str, value: ParameterValue| SetParametersRequest {
            parameter: vec![
                Parameter {
                    name: name.into(),
                    value,
                }
                .into(),
            ],
        };
        // Refused, with a reason naming the parameter and its range.
        for (name, value, word) in [
            ("ribbon.thickness", ParameterValue::Double(-1.0), "> 0"),
            ("ribbon.poisson_ratio", ParameterValue::Double(0.7), "(-1, 0.5]"),
            ("model.segments", ParameterValue::Integer(2), "[4,"),
            (
                "model.ribbon_stretch",
                ParameterValue::String("cubic".into()),
                "saturating",
            ),
        ] {
            let r = call(&set, request(name, value)).await;
            assert!(!r.results[0].successful, "{name} accepted");
            assert!(r.results[0].reason.contains(word), "{name}: {}", r.results[0].reason);
        }
        // Accepted, and it applies at the reset: a wider ribbon has more elastic energy.
        let r = call(&set, request("ribbon.width", ParameterValue::Double(0.012))).await;
        assert!(r.results[0].successful, "{}", r.results[0].reason);
        tokio::time::timeout(Duration::from_secs(20), reset.wait_for_service(&c))
            .await
            .expect("reset service");
        let reply = call(&reset, msg::TriggerRequest::default()).await;
        assert!(reply.success, "{}", reply.message);
        // The base arch's bending energy scales with w: 12/8 of the default's.
        let mut after: msg::RibbonState = next(&mut states).await;
        let mut clock = vec![before.sim_time, after.sim_time];
        for _ in 0..200 {
            if (after.elastic_energy / before.elastic_energy - 1.5).abs() < 1e-3 {
                break;
            }
            after = next(&mut states).await;
            clock.push(after.sim_time);
        }
        assert!(
            (after.elastic_energy / before.elastic_energy - 1.5).abs() < 1e-3,
            "{} vs {}",
            after.elastic_energy,
            before.elastic_energy
        );
        // A reset rebuilds the ribbon, not the clock: no state, through the reset, is earlier
        // than the one before it (a snapshot may be published twice when the simulation has
        // not stepped between two publishing ticks, on a loaded machine: seen in
        // tests/flake-check), and the clock went on.
        assert!(
            clock.windows(2).all(|w| w[1] >= w[0]) && clock.last() > clock.first(),
            "the clock across the reset: {clock:?}"
        );
    });
}

#[test]
fn turning_through_three_half_turns_snaps_three_times_evenly() {
    // Inside out at 180 deg, the arch is the base state again with its frames turned by
    // pi: the same snap recurs every 180 deg, from the static fold on.
    let domain = 64;
    let _node = NodeProcess::start(
        domain,
        &[
            "clock.mode:=fast",
            "model.ribbon_stretch:=off",
            "stage.max_speed:=0.5",
            "damping.drag:=2.0",
        ],
    );
    runtime().block_on(async {
        let mut c = controller(domain);
        let latched = latched();
        let t_snaps = topic(&c, "/", "snap_events", "ribbon_actuator", "SnapEvent", &latched);
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &qos());
        let snaps = c.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        let target = 560f64.to_radians();
        // Keep commanding (latest wins; the first ones may come before discovery).
        let commander = tokio::spawn(async move {
            loop {
                let m = msg::Float64MultiArray {
                    layout: Default::default(),
                    data: vec![target, target],
                };
                let _ = cmd.async_publish(m).await;
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
        });
        let mut events = Box::pin(snaps.async_stream());
        let mut angles = Vec::new();
        while angles.len() < 3 {
            match tokio::time::timeout(Duration::from_secs(120), events.next()).await {
                Ok(Some(Ok((e, _)))) => {
                    assert_eq!(e.sequence as usize, angles.len() + 1);
                    assert_eq!(e.kind, "flip");
                    angles.push(e.phi_left.to_degrees());
                }
                _ => panic!("snaps so far at {angles:?}"),
            }
        }
        commander.abort();
        // The first at the static fold of the same configuration (the Kirchhoff rod), both
        // located to 0.01 deg: 0.05. Turning both clamps by pi maps the ribbon onto itself
        // (its section is symmetric under a half turn), so the folds recur every 180 deg
        // exactly, and the onsets, each located to 0.01 deg, are 180 deg apart within 0.03.
        let mut cfg = ribbon_actuator::config::SimConfig::default_config();
        cfg.ribbon_stretch = ribbon_actuator::config::RibbonStretchForm::Off;
        let fold = common::run_sweep(&cfg, 125.0).phi_star.unwrap().to_degrees();
        assert!((angles[0] - fold).abs() < 0.05, "{angles:?} vs {fold}");
        for k in 1..3 {
            assert!((angles[k] - angles[k - 1] - 180.0).abs() < 0.03, "{angles:?}");
        }
    });
}

#[test]
fn centerline_and_markers_describe_the_arch() {
    // At rest: the clamp centres at (∓R, 0, 0), the midpoint at the apex (0, 0, ~R), and a
    // triangle strip (6 points per segment) a ribbon's width wide.
    let domain = 65;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast", "model.ribbon_stretch:=off"]);
    runtime().block_on(async {
        let c = controller(domain);
        let t_c = topic(&c, "/", "centerline", "geometry_msgs", "PoseArray", &qos());
        let t_m = topic(&c, "/", "markers", "visualization_msgs", "Marker", &qos());
        let mut c = c;
        let center = c.create_subscription::<msg::PoseArray>(&t_c, None).unwrap();
        let markers = c.create_subscription::<msg::Marker>(&t_m, None).unwrap();
        let pa: msg::PoseArray = next(&mut Box::pin(center.async_stream())).await;
        let r = 0.108;
        assert_eq!(pa.header.frame_id, "ribbon_base");
        assert_eq!(pa.poses.len(), 52);
        let (first, last) = (pa.poses[0].position, pa.poses[51].position);
        assert!((first.x + r).abs() < 1e-9 && (last.x - r).abs() < 1e-9 && first.z.abs() < 1e-9);
        let top = pa.poses.iter().map(|p| p.position.z).fold(0.0, f64::max);
        // The vertices sit on the circumscribed polygon: within (1/cos(pi/100) - 1) R.
        assert!((top / r - 1.0).abs() < 5e-4, "{top}");
        let m: msg::Marker = next(&mut Box::pin(markers.async_stream())).await;
        assert_eq!((m.kind, m.action), (11, 0));
        assert_eq!(m.points.len(), 6 * 51);
        // The first cross-section spans the width along y at the left clamp (d2 = +y).
        let (a, b) = (m.points[0], m.points[1]);
        assert!(
            ((b.y - a.y) - 0.008).abs() < 1e-9 && (a.x - b.x).abs() < 1e-12,
            "{a:?} {b:?}"
        );
    });
}

#[test]
fn a_small_slow_ramp_follows_the_linear_theory() {
    // 2 deg at 0.05 rad/s: y0 from state and from the centerline's midpoint, and the stage
    // torque from joint_states, against the theory's slopes. The N = 50 discretization is
    // 0.1 % off (tests/linear_response.rs) and the cubic term at 2 deg about 0.2 %: 2 %.
    let domain = 66;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast", "stage.max_speed:=0.05"]);
    let cfg = ribbon_actuator::config::SimConfig::default_config();
    let (r, c) = (cfg.ribbon.arch_radius, cfg.ribbon.twist_stiffness());
    let theory = ribbon_actuator::theory::ribbon_response(&cfg.ribbon);
    runtime().block_on(async {
        let mut c_node = controller(domain);
        let t_state = topic(&c_node, "/", "state", "ribbon_actuator", "RibbonState", &qos());
        let t_js = topic(&c_node, "/", "joint_states", "sensor_msgs", "JointState", &qos());
        let t_c = topic(&c_node, "/", "centerline", "geometry_msgs", "PoseArray", &qos());
        let t_cmd = topic(&c_node, "/", "commands", "std_msgs", "Float64MultiArray", &qos());
        let state = c_node.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let js = c_node.create_subscription::<msg::JointState>(&t_js, None).unwrap();
        let center = c_node.create_subscription::<msg::PoseArray>(&t_c, None).unwrap();
        let cmd = c_node.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        let mut states = Box::pin(state.async_stream());
        let _: msg::RibbonState = next(&mut states).await;
        let phi = 2f64.to_radians();
        let m = msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![phi, phi],
        };
        let mut s: msg::RibbonState = next(&mut states).await;
        for _ in 0..20_000 {
            cmd.async_publish(m.clone()).await.unwrap();
            s = next(&mut states).await;
            if (s.phi_left - phi).abs() < 1e-12 && s.mode == "quasi-static" && s.speed_left == 0.0 {
                break;
            }
        }
        assert!((s.phi_left - phi).abs() < 1e-12, "never got there: {s:?}");
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(
            rel(s.y0 / (phi * r), theory.y0_slope) < 0.02,
            "y0 {} vs {}",
            s.y0 / (phi * r),
            theory.y0_slope
        );
        let mut jss = Box::pin(js.async_stream());
        let mut j: msg::JointState = next(&mut jss).await;
        while (j.position[0] - phi).abs() > 1e-12 {
            j = next(&mut jss).await;
        }
        assert!(
            rel(j.effort[0] * r / (c * phi), theory.torque_slope) < 0.02,
            "torque {}",
            j.effort[0] * r / (c * phi)
        );
        // The first centerlines in the reader's history may predate the ramp: read on to
        // one stamped at or after the settled state.
        let mut cs = Box::pin(center.async_stream());
        let mut p: msg::PoseArray = next(&mut cs).await;
        while p.header.stamp < s.stamp {
            p = next(&mut cs).await;
        }
        // N = 50: s = 0 is the midpoint of the middle edge, between nodes 25 and 26
        // (poses 25 and 26: pose 0 is the left clamp centre).
        let y_mid = 0.5 * (p.poses[25].position.y + p.poses[26].position.y);
        assert!(
            rel(y_mid / (phi * r), theory.y0_slope) < 0.02,
            "centerline y0 {}",
            y_mid / (phi * r)
        );
    });
}

#[test]
fn the_realtime_clock_is_paced_and_says_when_it_falls_behind() {
    let log = std::env::temp_dir().join(format!("ribbon-behind-{}.log", std::process::id()));
    runtime().block_on(async {
        // At rest (N = 50, quasi-static, nothing to do) the realtime node is paced to the wall
        // clock: its real-time factor over a second is 1, not the thousands it could run at.
        // (The window is a second of wall time; sleeping costs the pacing at most a control
        // period per wake, 1e-3 of it; 5 % leaves room for a loaded machine and still fails
        // on an unpaced or stalled clock.)
        {
            let domain = 96;
            let _node = NodeProcess::start(domain, &[]);
            let mut c = controller(domain);
            let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &qos());
            let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
            let mut states = Box::pin(state.async_stream());
            let first: msg::RibbonState = next(&mut states).await;
            let mut last = first.clone();
            while last.sim_time < first.sim_time + 2.5 {
                last = next(&mut states).await;
            }
            assert!(
                (last.real_time_factor - 1.0).abs() < 0.05,
                "real-time factor at rest {}",
                last.real_time_factor
            );
        }
        // Work no machine does in a 1 ms control period: the explicit integrator at fixed
        // steps of 1e-8 s, 1e5 steps a period (each a gradient at N = 50: about 1 s of work a
        // period here, a real-time factor of 9e-4; a machine a hundred times faster is still
        // ten times too slow), so the node falls behind whatever it runs on. (The test used N = 800 under the default
        // integrator, which only a slow enough machine could not keep up with.) It must count
        // the overruns, report a real-time factor below 1, and say so in at most one line a
        // second.
        let domain = 97;
        let node = NodeProcess::start_logged(
            domain,
            &[
                "dynamics.integrator:=symplectic",
                "dynamics.adaptive:=false",
                "dynamics.dt:=1e-8",
            ],
            &log,
        );
        let mut c = controller(domain);
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &qos());
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &qos());
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        let mut states = Box::pin(state.async_stream());
        let first: msg::RibbonState = next(&mut states).await;
        let wall = std::time::Instant::now();
        let mut last = first.clone();
        let mut target = 1.5;
        while wall.elapsed().as_secs_f64() < 4.0 {
            // Back and forth between 0 and 1.5 rad: the stages never settle.
            if (last.phi_left - target).abs() < 0.05 {
                target = 1.5 - target;
            }
            let m = msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![target, target],
            };
            cmd.async_publish(m).await.unwrap();
            last = next(&mut states).await;
        }
        let seconds = wall.elapsed().as_secs_f64();
        drop(node);
        eprintln!("real-time factor {} overruns {}", last.real_time_factor, last.overruns);
        assert!(last.overruns > 0, "no overruns counted: {last:?}");
        assert!(
            last.real_time_factor < 0.9,
            "real-time factor {} with 1e5 steps a period",
            last.real_time_factor
        );
        assert!(last.real_time_factor.is_finite() && last.real_time_factor > 0.0);
        let said = std::fs::read_to_string(&log).unwrap();
        let lines = said.lines().filter(|l| l.contains("behind the wall clock")).count();
        assert!(lines >= 1, "nothing said about falling behind:\n{said}");
        assert!(
            said.contains("snap onsets left more than 5 ms late"),
            "the line does not say how late the onsets were:\n{said}"
        );
        // One line a second at most: the node ran for `seconds` after the first state.
        assert!(
            lines as f64 <= seconds + 2.0,
            "{lines} lines about falling behind in {seconds:.1} s:\n{said}"
        );
    });
    let _ = std::fs::remove_file(&log);
}

#[test]
fn a_namespace_remap_moves_every_topic_under_it() {
    // `-r __ns:=/lab`, as `ros2 run ... --ros-args -r __ns:=/lab` does: the state and the
    // stage commands live under /lab, end to end over DDS. A command on
    // /lab/left_stage/command must move the left stage seen on /lab/state.
    let domain = 100;
    let _node = NodeProcess::spawn(
        domain,
        &["-r".into(), "__ns:=/lab".into(), "-p".into(), "clock.mode:=fast".into()],
    );
    runtime().block_on(async {
        let mut c = controller(domain);
        let t_state = topic(&c, "/lab", "state", "ribbon_actuator", "RibbonState", &qos());
        let t_left = topic(&c, "/lab/left_stage", "command", "std_msgs", "Float64", &qos());
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let left = c.create_publisher::<msg::Float64>(&t_left, None).unwrap();
        let mut states = Box::pin(state.async_stream());
        let first: msg::RibbonState = next(&mut states).await;
        assert_eq!(first.phi_left, 0.0);
        let mut last = first;
        for _ in 0..2000 {
            if (last.phi_left - 0.2).abs() < 1e-9 {
                break;
            }
            left.async_publish(msg::Float64 { data: 0.2 }).await.unwrap();
            last = next(&mut states).await;
        }
        assert!((last.phi_left - 0.2).abs() < 1e-9, "left stage at {}", last.phi_left);
        assert_eq!(last.phi_right, 0.0);
    });
}

#[test]
fn a_flood_of_bad_commands_is_counted_and_warned_of_once_a_second() {
    // 30 non-finite commands every 100 ms for 3 s: the node refuses each (counted in
    // state.rejected_commands, however many DDS delivered) and logs at most one line a
    // second, naming the topic and the value, with a count of those it held back; the
    // simulation keeps running (sim time advances) and publishes nothing non-finite.
    let log = std::env::temp_dir().join(format!("ribbon-flood-{}.log", std::process::id()));
    let domain = 101;
    let node = NodeProcess::start_logged(domain, &["clock.mode:=fast"], &log);
    let (last, seconds) = runtime().block_on(async {
        let mut c = controller(domain);
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &qos());
        let t_left = topic(&c, "/left_stage", "command", "std_msgs", "Float64", &qos());
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let left = c.create_publisher::<msg::Float64>(&t_left, None).unwrap();
        let mut states = Box::pin(state.async_stream());
        let first: msg::RibbonState = next(&mut states).await;
        let wall = std::time::Instant::now();
        for _ in 0..30 {
            for _ in 0..30 {
                left.async_publish(msg::Float64 { data: f64::NAN }).await.unwrap();
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        let seconds = wall.elapsed().as_secs_f64();
        let mut last: msg::RibbonState = next(&mut states).await;
        for _ in 0..100 {
            if last.rejected_commands > 0 && last.sim_time > first.sim_time {
                break;
            }
            last = next(&mut states).await;
        }
        (last, seconds)
    });
    drop(node);
    assert!(last.rejected_commands > 0, "nothing rejected: {last:?}");
    assert!(last.sim_time.is_finite() && last.phi_left == 0.0, "{last:?}");
    let said = std::fs::read_to_string(&log).unwrap();
    let _ = std::fs::remove_file(&log);
    let lines: Vec<&str> = said
        .lines()
        .filter(|l| l.contains("left_stage/command: non-finite"))
        .collect();
    assert!(!lines.is_empty(), "no warning:\n{said}");
    assert!(
        lines.len() as f64 <= seconds + 2.0,
        "{} lines in {seconds:.1} s:\n{said}",
        lines.len()
    );
    assert!(lines.iter().skip(1).any(|l| l.contains("more like it")), "{said}");
}
