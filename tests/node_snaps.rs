//! Snap events over DDS as a controller keys on them: cycling at the stage speed limit with
//! no dwell, one stage alone, `snapping` within a control period of the onset, and the
//! predicted travel to the next fold. The node runs in fast mode on its own ROS domain,
//! restricted to loopback; every receive has a timeout; no wall-clock maximum is asserted.

mod common;

use common::{NodeProcess, call, client, controller, runtime, solver, topic};
use futures::StreamExt;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::ros::msg;
use ribbon_actuator::ros::{default_qos, latched_qos};
use ribbon_actuator::solver::sweep::{SweepOptions, sweep};
use std::time::Duration;

/// The static fold (deg) of the default ribbon along `direction`.
fn static_fold(direction: [f64; 2], to_deg: f64) -> f64 {
    let cfg = SimConfig::default_config();
    let mut s = solver(&cfg);
    let opts = SweepOptions {
        to: to_deg.to_radians(),
        direction,
        ..SweepOptions::default()
    };
    let res = sweep(&mut s, opts, |_| {}).unwrap();
    let f = res.snaps[0].jump.stage_at_fold;
    f[0].max(f[1]).to_degrees()
}

fn secs(t: &ros2_client::builtin_interfaces::Time) -> f64 {
    t.to_nanos() as f64 * 1e-9
}

/// Tolerance of an onset against the static fold (deg): both located to 0.005 deg; the
/// node's tracker follows the chord of the stages' path between control steps.
const ONSET_TOL: f64 = 0.05;

/// The node's control period (s).
const CONTROL_PERIOD: f64 = 1e-3;

#[test]
fn cycled_at_the_speed_limit_with_no_dwell_every_flip_arrives_at_its_fold() {
    // The default ribbon, its stages at their 180 deg/s limit between 40 and 140 deg (both
    // folds lie between), each new target sent as soon as joint_states shows the stages at
    // the last one: the ribbon still rings from the last snap (some 100 t_b) when the
    // stages turn. 20 cycles: 40 flips, alternately at the fold (115.6 deg) and at the
    // inverted branch's fold (64.4 deg, 180 deg - phi* by the inside-out symmetry).
    let up = static_fold([1.0, 1.0], 125.0);
    let down = 180.0 - up;
    let domain = 91;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast"]);
    runtime().block_on(async {
        let mut c = controller(domain);
        let t_js = topic(&c, "/", "joint_states", "sensor_msgs", "JointState", &default_qos());
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &default_qos());
        let t_snaps = topic(&c, "/", "snap_events", "ribbon_actuator", "SnapEvent", &latched_qos());
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &default_qos());
        let js = c.create_subscription::<msg::JointState>(&t_js, None).unwrap();
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let snaps = c.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        // Every state with `snapping` set, as it arrives.
        let snapping = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let seen = snapping.clone();
        let states = tokio::spawn(async move {
            let mut s = Box::pin(state.async_stream());
            while let Some(Ok((m, _))) = s.next().await {
                if m.snapping {
                    seen.lock()
                        .unwrap()
                        .push((secs(&m.stamp), m.snap_onset_left, m.snap_onset_right));
                }
            }
        });
        let events = tokio::spawn(async move {
            let mut s = Box::pin(snaps.async_stream());
            let mut all = Vec::new();
            while all.len() < 40 {
                match tokio::time::timeout(Duration::from_secs(60), s.next()).await {
                    Ok(Some(Ok((e, _)))) => all.push(e),
                    _ => break,
                }
            }
            all
        });
        let mut js = Box::pin(js.async_stream());
        let targets = [40f64.to_radians(), 140f64.to_radians()];
        for leg in 0..41 {
            let target = targets[(leg + 1) % 2];
            let m = msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![target, target],
            };
            // Resent every 50 ms until the stages are there (latest wins; the first may
            // precede discovery).
            loop {
                cmd.async_publish(m.clone()).await.unwrap();
                let arrived = tokio::time::timeout(Duration::from_millis(50), async {
                    loop {
                        match js.next().await {
                            Some(Ok((j, _))) if (j.position[0] - target).abs() < 1e-9 && j.velocity == [0.0, 0.0] => {
                                break;
                            }
                            Some(Ok(_)) => {}
                            _ => panic!("joint_states ended"),
                        }
                    }
                })
                .await;
                if arrived.is_ok() {
                    break;
                }
            }
        }
        let events = events.await.unwrap();
        assert_eq!(
            events.len(),
            40,
            "{:?}",
            events.iter().map(|e| e.phi_left.to_degrees()).collect::<Vec<_>>()
        );
        states.abort();
        let snapping = snapping.lock().unwrap().clone();
        for (k, e) in events.iter().enumerate() {
            assert_eq!(e.sequence as usize, k + 1);
            assert_eq!(e.kind, "flip", "{e:?}");
            let fold = if k % 2 == 0 { up } else { down };
            let (l, r) = (e.phi_left.to_degrees(), e.phi_right.to_degrees());
            assert!(
                (l - fold).abs() <= ONSET_TOL && l == r,
                "event {k}: ({l}, {r}) vs {fold}"
            );
            // Inside out after a flip up, upright after a flip down: y0 of the landing has the
            // sign of the inverted (+) or base (-) branch there.
            assert!(
                e.y0_after * e.y0_before > 0.0 && e.y0_after.abs() > e.y0_before.abs(),
                "{e:?}"
            );
            // A controller saw `snapping` with this onset within a control period of it.
            let onset = secs(&e.stamp);
            let seen = snapping
                .iter()
                .filter(|s| s.1 == e.phi_left && s.2 == e.phi_right)
                .map(|s| s.0)
                .fold(f64::INFINITY, f64::min);
            assert!(
                seen >= onset && seen - onset <= CONTROL_PERIOD + 1e-9,
                "event {k}: onset at {onset} s, first seen snapping at {seen} s"
            );
        }
    });
}

#[test]
fn the_left_stage_alone_snaps_where_the_statics_say() {
    // What `ros2 topic pub /left_stage/command std_msgs/msg/Float64 "{data: 3.75}"` does:
    // the left stage turns alone to 215 deg and the ribbon snaps at the one-sided fold.
    let fold = static_fold([1.0, 0.0], 230.0);
    let domain = 92;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast"]);
    runtime().block_on(async {
        let mut c = controller(domain);
        let t_snaps = topic(&c, "/", "snap_events", "ribbon_actuator", "SnapEvent", &latched_qos());
        let t_left = topic(&c, "/left_stage", "command", "std_msgs", "Float64", &default_qos());
        let snaps = c.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
        let left = c.create_publisher::<msg::Float64>(&t_left, None).unwrap();
        let commander = tokio::spawn(async move {
            loop {
                let _ = left.async_publish(msg::Float64 { data: 3.75 }).await;
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
        });
        let mut s = Box::pin(snaps.async_stream());
        let Ok(Some(Ok((e, _)))) = tokio::time::timeout(Duration::from_secs(60), s.next()).await else {
            panic!("no snap event");
        };
        commander.abort();
        assert_eq!(e.kind, "flip");
        assert_eq!(e.phi_right, 0.0);
        let l = e.phi_left.to_degrees();
        assert!((l - fold).abs() <= ONSET_TOL, "onset {l} vs the one-sided fold {fold}");
    });
}

#[test]
fn distance_to_snap_predicts_the_remaining_travel_on_both_paths() {
    // Slow stages (0.1 rad/s), so that states arrive every fraction of a degree: along the
    // diagonal toward 120 deg, then (after a reset) the left stage alone toward 215 deg.
    // At 20, 5 and 1 deg before the fold the prediction must lie within 10 % of the true
    // remaining travel (it is computed by continuation to the fold on that line, so it is
    // exact to the 0.01 deg location once known). At rest in the base state each stage
    // alone has the one-sided fold's margin in both directions (mirror symmetry).
    let diag = static_fold([1.0, 1.0], 125.0);
    let one = static_fold([1.0, 0.0], 230.0);
    let domain = 93;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast", "stage.max_speed:=0.1"]);
    runtime().block_on(async {
        let mut c = controller(domain);
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &default_qos());
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &default_qos());
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        let mut s = Box::pin(state.async_stream());
        let mut next = async || match tokio::time::timeout(Duration::from_secs(20), s.next()).await {
            Ok(Some(Ok((m, _)))) => m,
            _ => panic!("no state"),
        };
        // At rest: the margins of each stage alone, once the scout has answered.
        let mut rest = next().await;
        for _ in 0..500 {
            if rest.margin_left_positive > 0.0 && rest.margin_right_negative > 0.0 {
                break;
            }
            rest = next().await;
        }
        for m in [
            rest.margin_left_positive,
            rest.margin_left_negative,
            rest.margin_right_positive,
            rest.margin_right_negative,
        ] {
            assert!(
                (m.to_degrees() - one).abs() <= ONSET_TOL,
                "margin {} vs {one}: {rest:?}",
                m.to_degrees()
            );
        }
        for (path, fold) in [([1.0, 1.0], diag), ([1.0, 0.0], one)] {
            let target = fold + 5.0;
            let m = msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![(target * path[0]).to_radians(), (target * path[1]).to_radians()],
            };
            for _ in 0..3 {
                cmd.async_publish(m.clone()).await.unwrap();
            }
            // Samples (true remaining, predicted) on the way to the fold.
            let mut samples = Vec::new();
            loop {
                let st = next().await;
                let phi = st.phi_left.to_degrees();
                if st.snapping || phi >= fold {
                    break;
                }
                if st.distance_to_snap >= 0.0 {
                    samples.push((fold - phi, st.distance_to_snap.to_degrees()));
                }
            }
            for want in [20.0, 5.0, 1.0] {
                let &(truth, predicted) = samples
                    .iter()
                    .min_by(|a, b| (a.0 - want).abs().total_cmp(&(b.0 - want).abs()))
                    .expect("samples");
                assert!(
                    (truth - want).abs() < 0.6,
                    "no sample near {want} deg before the fold: {truth}"
                );
                assert!(
                    (predicted - truth).abs() <= 0.1 * truth,
                    "path {path:?}: {truth} deg to go, predicted {predicted}"
                );
            }
            // Back to the base state for the next path: the stages return (through the
            // inverted branch's fold) and the ribbon with them.
            let home = msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![0.0, 0.0],
            };
            cmd.async_publish(home).await.unwrap();
            loop {
                let st = next().await;
                if st.phi_left == 0.0 && st.phi_right == 0.0 && !st.snapping && st.mode == "quasi-static" {
                    break;
                }
            }
        }
    });
}

#[test]
fn a_reset_during_a_snap_reports_it_as_unfinished() {
    // Stages straight past the fold at their limit, and a reset as soon as `state` says a
    // snap is under way: its SnapEvent still comes, marked unfinished; a snap that ran its
    // course says settled.
    let domain = 94;
    let _node = NodeProcess::start(domain, &["clock.mode:=fast"]);
    runtime().block_on(async {
        let mut c = controller(domain);
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &default_qos());
        let t_snaps = topic(&c, "/", "snap_events", "ribbon_actuator", "SnapEvent", &latched_qos());
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &default_qos());
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let snaps = c.create_subscription::<msg::SnapEvent>(&t_snaps, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        let reset = client::<msg::TriggerRequest, msg::TriggerResponse>(&mut c, "/", "reset", "std_srvs", "Trigger");
        let mut states = Box::pin(state.async_stream());
        let mut events = Box::pin(snaps.async_stream());
        let target = 130f64.to_radians();
        loop {
            cmd.async_publish(msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![target, target],
            })
            .await
            .unwrap();
            match tokio::time::timeout(Duration::from_secs(20), states.next()).await {
                Ok(Some(Ok((m, _)))) if m.snapping => break,
                Ok(Some(Ok(_))) => {}
                _ => panic!("no state"),
            }
        }
        let reply = call(&reset, msg::TriggerRequest::default()).await;
        assert!(reply.success, "{reply:?}");
        let Ok(Some(Ok((e, _)))) = tokio::time::timeout(Duration::from_secs(20), events.next()).await else {
            panic!("no snap event");
        };
        assert_eq!(
            (e.kind.as_str(), e.end.as_str(), e.sequence),
            ("flip", "unfinished", 1),
            "{e:?}"
        );
        // After the reset, the same ramp: a snap that settles.
        let commander = tokio::spawn(async move {
            loop {
                let _ = cmd
                    .async_publish(msg::Float64MultiArray {
                        layout: Default::default(),
                        data: vec![target, target],
                    })
                    .await;
                tokio::time::sleep(Duration::from_millis(100)).await;
            }
        });
        let Ok(Some(Ok((e, _)))) = tokio::time::timeout(Duration::from_secs(60), events.next()).await else {
            panic!("no second snap event");
        };
        commander.abort();
        assert_eq!(
            (e.kind.as_str(), e.end.as_str(), e.sequence),
            ("flip", "settled", 1),
            "{e:?}"
        );
    });
}
