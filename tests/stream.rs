//! The zero-copy state stream (iceoryx2): the node binary in realtime mode (its default
//! rate: one step per 1 ms of sim time, paced to the wall clock), each test on its own ROS
//! domain and under its own node name (so its own iceoryx2 service), read by a subscriber in
//! this process. Every wait has a deadline; no wall-clock maximum is asserted.

mod common;

use common::NodeProcess;
use ribbon_actuator::ros::msg;
use ribbon_actuator::stream::{MODE_QUASI_STATIC, StateSubscriber, StepState, service_name};
use std::time::{Duration, Instant};

/// A unique node name per run (tests of parallel runs must not share a service).
fn unique(name: &str) -> String {
    format!("{name}_{}", std::process::id())
}

/// Receives samples until `done` says so, polling every 100 us (a co-located controller's
/// loop), within `deadline`; returns copies of them in order of receipt.
fn collect(sub: &StateSubscriber, deadline: Duration, mut done: impl FnMut(&[StepState]) -> bool) -> Vec<StepState> {
    let start = Instant::now();
    let mut out = Vec::new();
    while start.elapsed() < deadline {
        while let Some(sample) = sub.receive().expect("receive") {
            out.push(*sample.payload());
        }
        if done(&out) {
            return out;
        }
        std::thread::sleep(Duration::from_micros(100));
    }
    panic!("deadline: {} samples received", out.len());
}

/// A controller on `domain` and its publisher of both stages' setpoints. Made before a
/// subscriber starts draining: creating a DDS participant can take longer than the 1 s the
/// subscriber's queue holds, so it must not happen between two drains.
fn commander(domain: u16) -> (ros2_client::Node, ros2_client::Publisher<msg::Float64MultiArray>) {
    let mut c = common::controller(domain);
    let t = common::topic(
        &c,
        "/",
        "commands",
        "std_msgs",
        "Float64MultiArray",
        &ribbon_actuator::ros::default_qos(),
    );
    let cmd = c.create_publisher::<msg::Float64MultiArray>(&t, None).unwrap();
    (c, cmd)
}

/// [`collect`], while `cmd` sends both stages the setpoint `target` over DDS every 100 ms
/// (latest wins; the first may come before discovery).
fn collect_commanding(
    sub: &StateSubscriber,
    cmd: &ros2_client::Publisher<msg::Float64MultiArray>,
    target: f64,
    mut done: impl FnMut(&[StepState]) -> bool,
) -> Vec<StepState> {
    let mut last_sent = Instant::now() - Duration::from_secs(1);
    collect(sub, Duration::from_secs(60), |s| {
        if last_sent.elapsed() > Duration::from_millis(100) {
            let m = msg::Float64MultiArray {
                layout: Default::default(),
                data: vec![target, target],
            };
            cmd.publish(m).unwrap();
            last_sent = Instant::now();
        }
        done(s)
    })
}

/// Sequence numbers consecutive, sim time one control period (1 ms) apart, all finite.
fn assert_every_step(samples: &[StepState]) {
    for w in samples.windows(2) {
        assert_eq!(w[1].sequence, w[0].sequence + 1, "a gap");
        // The clock advances in whole 1 ms periods: the step differs from 1e-3 by round-off.
        assert!(
            (w[1].sim_time - w[0].sim_time - 1e-3).abs() < 1e-9,
            "{} -> {}",
            w[0].sim_time,
            w[1].sim_time
        );
    }
    for s in samples {
        let n = s.pose_count as usize;
        let scalars = [
            s.sim_time,
            s.y0,
            s.elastic_energy,
            s.kinetic_energy,
            s.torque[0],
            s.torque[1],
        ];
        assert!(scalars.iter().all(|x| x.is_finite()), "{}", s.sequence);
        assert!(s.positions[..n].iter().flatten().all(|x| x.is_finite()));
        assert!(s.orientations[..n].iter().flatten().all(|x| x.is_finite()));
    }
}

#[test]
fn every_step_arrives_in_order_and_follows_a_command() {
    let domain = 67;
    let name = unique("stream_test");
    let _node = NodeProcess::named(domain, &name);
    let (_c, cmd) = commander(domain);
    let sub = StateSubscriber::open(&service_name("/", &name)).expect("subscriber");
    // Two seconds of steps at rest.
    let rest = collect(&sub, Duration::from_secs(60), |s| s.len() >= 2000);
    assert_every_step(&rest);
    let s = rest.last().unwrap();
    assert_eq!((s.segments, s.pose_count, s.mode), (50, 52, MODE_QUASI_STATIC));
    // The arch at rest: clamp centres at (-R, 0, 0), (R, 0, 0); the apex at z = R within the
    // circumscribed polygon's (1/cos(pi/100) - 1) R = 5e-4 R; unit quaternions.
    let r = 0.108;
    let (first, last) = (s.positions[0], s.positions[51]);
    assert!((first[0] + r).abs() < 1e-9 && (last[0] - r).abs() < 1e-9 && first[2].abs() < 1e-9);
    let top = s.positions[..52].iter().map(|p| p[2]).fold(0.0, f64::max);
    assert!((top / r - 1.0).abs() < 5e-4, "{top}");
    for q in &s.orientations[..52] {
        assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
    }

    // A command over DDS: the stream shows the stages moving at no more than their speed
    // limit (pi rad/s: 3.14e-3 rad per 1 ms step) to the setpoint, step by step, no gaps.
    let target = 0.1;
    let moving = collect_commanding(&sub, &cmd, target, |s| {
        s.last()
            .is_some_and(|x| (x.stage[0] - target).abs() < 1e-12 && x.speed[0] == 0.0)
    });
    let all: Vec<StepState> = rest.iter().chain(&moving).copied().collect();
    assert_every_step(&all);
    for w in moving.windows(2) {
        assert!((w[1].stage[0] - w[0].stage[0]).abs() <= std::f64::consts::PI * 1e-3 * (1.0 + 1e-9));
    }
    let end = moving.last().unwrap();
    assert_eq!(end.setpoint, [target, target]);
    // Twisted both ways by 0.1 rad: y0 follows the linear theory of this ribbon (src/theory.rs,
    // -0.3454 phi R) within 1 %: at 0.1 rad the nonlinear terms are ~0.3 % (the sweep's
    // y0/R at 10 deg is 1.003 x the linear one), and the discrete rod is within 0.1 %
    // (tests/linear_response.rs).
    let ribbon = ribbon_actuator::config::SimConfig::default_config().ribbon;
    let linear = ribbon_actuator::theory::ribbon_response(&ribbon).y0_slope * target * r;
    assert!((end.y0 / linear - 1.0).abs() < 1e-2, "{} vs {linear}", end.y0);
}

#[test]
fn a_crashed_node_does_not_break_the_next_start() {
    let domain = 68;
    let name = unique("stream_crash");
    let service = service_name("/", &name);
    let first = NodeProcess::named(domain, &name);
    {
        let sub = StateSubscriber::open(&service).expect("subscriber");
        collect(&sub, Duration::from_secs(60), |s| s.len() >= 10);
    }
    first.crash();
    // The next node of the same name opens the same service over the dead one's resources;
    // a subscriber gets its steps, numbered from the start again. The subscriber opens the
    // service first (over the dead node's resources too), so that it is there for the new
    // node's very first step whatever the scheduler does: every sample it gets is the new
    // node's (the dead one sends nothing), from sequence 1 on, without a gap.
    let sub = StateSubscriber::open(&service).expect("subscriber after the crash");
    let _second = NodeProcess::named(domain, &name);
    let fresh = collect(&sub, Duration::from_secs(60), |s| s.len() >= 200);
    assert_eq!(fresh[0].sequence, 1, "the new node's first step");
    assert_every_step(&fresh);
}

#[test]
fn the_step_in_which_a_snap_begins_says_so() {
    // The stages at their 180 deg/s limit through the fold: the first streamed step with
    // `snapping` set carries the onset at the static fold (both located to 0.005 deg; 0.05
    // allows for the tracker's chord), and the stages have gone on from it by at most one
    // control period of travel (pi rad/s x 1 ms): a controller reading the stream learns of
    // the snap within one control period.
    let cfg = ribbon_actuator::config::SimConfig::default_config();
    let mut s = common::solver(&cfg);
    let res = ribbon_actuator::solver::sweep::sweep(&mut s, Default::default(), |_| {}).unwrap();
    let fold = res.phi_star.unwrap();
    let domain = 95;
    let name = unique("stream_snap");
    let _node = NodeProcess::named(domain, &name);
    let (_c, cmd) = commander(domain);
    let sub = StateSubscriber::open(&service_name("/", &name)).expect("subscriber");
    collect(&sub, Duration::from_secs(60), |s| !s.is_empty());
    // (The reader drains what has arrived before it looks: the onset's step may come with
    // the steps after it, so the first step that says so is searched for, not assumed last.)
    let samples = collect_commanding(&sub, &cmd, 2.1, |s| s.iter().any(|x| x.snapping == 1));
    assert_every_step(&samples);
    let k = samples.iter().position(|s| s.snapping == 1).unwrap();
    let first = &samples[k];
    assert!(samples[..k].iter().all(|s| s.snapping == 0));
    let onset = first.snap_onset;
    assert_eq!(onset[0], onset[1]);
    assert!(
        (onset[0] - fold).abs() <= 0.05f64.to_radians(),
        "onset {} vs fold {}",
        onset[0],
        fold
    );
    let past = first.stage[0] - onset[0];
    assert!(
        (0.0..=std::f64::consts::PI * 1e-3 * (1.0 + 1e-9)).contains(&past),
        "the stages {past} rad past the onset"
    );
}

#[test]
fn with_the_stream_disabled_the_node_runs_on_dds_alone() {
    // `iceoryx2.enabled = false`: the node simulates and publishes over DDS, and nothing
    // reaches the zero-copy service (a subscriber opened on its name gets no sample while
    // 200 DDS states, 2 s of simulated time, arrive; enabled, it would get 2000 steps).
    let domain = 99;
    let name = unique("stream_off");
    let _node = NodeProcess::spawn(
        domain,
        &[
            "-r".into(),
            format!("__node:={name}"),
            "-p".into(),
            "iceoryx2.enabled:=false".into(),
        ],
    );
    let sub = StateSubscriber::open(&service_name("/", &name)).expect("subscriber");
    dds_states(domain, 200);
    assert!(sub.receive().unwrap().is_none(), "a sample on the disabled stream");
}

/// Waits for `count` RibbonState messages from the node on `domain` over DDS (30 s each).
fn dds_states(domain: u16, count: usize) -> Vec<msg::RibbonState> {
    common::runtime().block_on(async {
        use futures::StreamExt;
        let mut c = common::controller(domain);
        let q = ribbon_actuator::ros::default_qos();
        let t = common::topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &q);
        let states = c.create_subscription::<msg::RibbonState>(&t, None).unwrap();
        let mut stream = Box::pin(states.async_stream());
        let mut out = Vec::new();
        for _ in 0..count {
            let next = tokio::time::timeout(Duration::from_secs(30), stream.next()).await;
            out.push(next.expect("states arrive over DDS").unwrap().unwrap().0);
        }
        out
    })
}

#[test]
fn a_subscriber_that_falls_behind_loses_the_oldest_steps_and_the_node_goes_on() {
    // docs/node.md: a subscriber's queue holds 1000 samples (1 s of steps); the node never
    // waits for a subscriber, and one that falls further behind loses the oldest. Here the
    // subscriber reads one sample, then nothing for 2.5 s of wall time (2500 steps in
    // realtime mode), then drains: what it gets is one unbroken run of sequence numbers,
    // starting past a gap of at least 1000 after the one it read (the oldest are gone), of
    // at least the queue's 1000 (plus the few sent while it drains), and the node's clock
    // went on meanwhile (the newest is at least 1.5 s of sim time later: the pacing may
    // fall behind on a loaded machine, by at most MAX_LAG = 0.25 s before it re-anchors,
    // never by a stall).
    let domain = 102;
    let name = unique("stream_behind");
    let _node = NodeProcess::named(domain, &name);
    let sub = StateSubscriber::open(&service_name("/", &name)).expect("subscriber");
    let seen = *collect(&sub, Duration::from_secs(60), |s| !s.is_empty())
        .last()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    let mut drained = Vec::new();
    while let Some(sample) = sub.receive().expect("receive") {
        drained.push(*sample.payload());
    }
    assert!(
        drained.len() >= ribbon_actuator::stream::BUFFER && drained.len() < ribbon_actuator::stream::BUFFER + 100,
        "{} samples drained",
        drained.len()
    );
    assert_every_step(&drained);
    let first = drained[0].sequence;
    assert!(
        first > seen.sequence + 1000,
        "read {}, then {first}: the oldest were not dropped",
        seen.sequence
    );
    let newest = drained.last().unwrap();
    assert!(
        newest.sim_time - seen.sim_time > 1.5,
        "sim time {} -> {}",
        seen.sim_time,
        newest.sim_time
    );
}

#[test]
fn a_stream_that_cannot_open_is_reported_and_the_node_runs_without_it() {
    // docs/node.md: if the stream cannot be opened, the node says why and runs without it. The
    // service name is taken first by a service of another payload type, so the node's
    // open-or-create fails (incompatible types); the node must say so on standard error,
    // naming the service, and serve DDS as ever (200 states: 2 s of simulated time).
    use iceoryx2::prelude::*;
    let domain = 103;
    let name = unique("stream_taken");
    let service = service_name("/", &name);
    let squatter = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .unwrap();
    let service_name: ServiceName = service.as_str().try_into().unwrap();
    let _taken = squatter
        .service_builder(&service_name)
        .publish_subscribe::<u64>()
        .open_or_create()
        .unwrap();
    let log = std::env::temp_dir().join(format!("{name}.log"));
    let _node = NodeProcess::spawn_logged(domain, &["-r".into(), format!("__node:={name}")], &log);
    let states = dds_states(domain, 200);
    assert!(states.iter().all(|s| s.sim_time.is_finite()));
    assert!(states.last().unwrap().sim_time > states[0].sim_time);
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.contains(&service) && text.contains("the zero-copy state stream is off"),
        "the node's log: {text}"
    );
    eprintln!("{}", text.lines().find(|l| l.contains("stream is off")).unwrap());
    std::fs::remove_file(&log).ok();
}
