//! Running ahead of the wall clock (`clock.lead`): the node's loop simulates periods before
//! their time from a copy of its [`Core`], and when a command comes first it goes back to the
//! copy. A core gone back to must go on exactly as one that never ran ahead, whatever the
//! periods taken back did (a snap's onset, its landing computed off the thread and taken,
//! events), or a recording would not replay and a controller would see a future that was
//! not its own. Over DDS, a command that comes while the node runs a quarter of a second
//! ahead applies from its arrival, not from the end of the lead.
//!
//! Domain 124.

mod common;

use common::{NodeProcess, controller, runtime, topic};
use futures::StreamExt;
use ribbon_actuator::actuator::Actuator;
use ribbon_actuator::config::SimConfig;
use ribbon_actuator::params::ParamMap;
use ribbon_actuator::ros::msg;
use ribbon_actuator::ros::node::commands::Command;
use ribbon_actuator::ros::node::sim_thread::{Core, Inputs, Output};
use std::f64::consts::PI;
use std::time::Duration;

/// The core of the default ribbon in realtime mode (its landings computed off the thread).
fn core() -> Core {
    let params = ParamMap::defaults();
    let cfg = SimConfig::from_params(&params).expect("the defaults");
    let actuator = Actuator::new(&cfg, params.double("command.max_angle").unwrap()).expect("the default ribbon");
    Core::new(actuator, params)
}

/// What a period showed a controller: the view without the margins (the scout answers on
/// the wall clock), whether a snap began, and the events.
type Shown = (Option<ribbon_actuator::actuator::View>, bool, Vec<msg::SnapEvent>);

/// One period of `core` taking `commands`. The landing is never taken early (that input
/// follows the wall clock): the simulation takes it when it needs it, the same in every run.
fn step(core: &mut Core, commands: Vec<Command>) -> Shown {
    let p = core.period(Inputs {
        commands,
        ..Inputs::default()
    });
    let (view, began) = match p.output {
        Output::Snapshot(s, began) => {
            let mut v = s.view;
            v.margins = [0.0; 5];
            (Some(v), began)
        }
        _ => (None, false),
    };
    (view, began, p.events)
}

/// Both stages to `target`, as a controller's `commands` message.
fn to(target: f64) -> Vec<Command> {
    vec![Command::Pair(vec![target, target])]
}

/// Runs `core` for `n` periods without commands.
fn run(core: &mut Core, n: usize) -> Vec<Shown> {
    (0..n).map(|_| step(core, Vec::new())).collect()
}

#[test]
fn a_core_gone_back_to_goes_on_as_one_that_never_ran_ahead() {
    // The reference: both stages to pi at the speed limit, reversed at 0.9 s (after the
    // snap's onset near 0.6 s, its landing taken meanwhile), on to 1.6 s.
    let mut reference = core();
    let mut shown = vec![step(&mut reference, to(PI))];
    shown.extend(run(&mut reference, 899));
    shown.push(step(&mut reference, to(0.0)));
    shown.extend(run(&mut reference, 699));
    let began: Vec<usize> = (0..shown.len()).filter(|&k| shown[k].1).collect();
    assert!(
        !began.is_empty() && began[0] < 900,
        "the snap began before the reversal: {began:?}"
    );
    let onset = began[0];
    let events = shown.iter().filter(|s| !s.2.is_empty()).count();
    assert!(events > 0, "the snap's event was published before the end");

    // The same inputs, with three excursions ahead taken back: one from before the onset
    // that runs through it (its landing begun off the thread, then taken by the copy), one
    // from between the onset and the reversal (the landing shared with the copy ahead), and
    // one that goes back to a copy three periods before the last published and simulates
    // those again, as the node does between its copies (one once the periods since the
    // last took REPLAY_WORK).
    let mut live = core();
    let mut seen = vec![step(&mut live, to(PI))];
    for (at, published, ahead) in [(onset - 50, 0, 400), (onset + 5, 0, 250), (onset + 100, 3, 200)] {
        seen.extend(run(&mut live, at - seen.len()));
        let back = live.clone();
        seen.extend(run(&mut live, published));
        let _ = run(&mut live, ahead);
        live = back;
        let _ = run(&mut live, published);
    }
    seen.extend(run(&mut live, 900 - seen.len()));
    seen.push(step(&mut live, to(0.0)));
    seen.extend(run(&mut live, 699));
    assert_eq!(seen.len(), shown.len());
    for (k, (a, b)) in seen.iter().zip(&shown).enumerate() {
        // Bit for bit: the copy shares nothing that moves (a landing off the thread is
        // computed once and read by each copy that takes it).
        assert!(a == b, "period {k} differs after going back:\n{a:?}\n{b:?}");
    }
}

/// Reads `state` until `done` holds of a message (each read within 10 s).
async fn until<S, E>(stream: &mut S, mut done: impl FnMut(&msg::RibbonState) -> bool) -> msg::RibbonState
where
    S: futures::Stream<Item = Result<(msg::RibbonState, ros2_client::MessageInfo), E>> + Unpin,
    E: std::fmt::Debug,
{
    for _ in 0..100_000 {
        let Ok(Some(Ok((m, _)))) = tokio::time::timeout(Duration::from_secs(10), stream.next()).await else {
            panic!("no state");
        };
        if done(&m) {
            return m;
        }
    }
    panic!("the state never came");
}

#[test]
fn a_command_that_comes_while_the_node_runs_ahead_applies_from_its_arrival() {
    let domain = 124;
    runtime().block_on(async {
        // The default realtime node, its state at 1 kHz so that each period's is seen.
        let _node = NodeProcess::start(domain, &["rate.state:=1000", "iceoryx2.enabled:=false"]);
        let mut c = controller(domain);
        let qos = ribbon_actuator::ros::default_qos();
        let t_state = topic(&c, "/", "state", "ribbon_actuator", "RibbonState", &qos);
        let t_cmd = topic(&c, "/", "commands", "std_msgs", "Float64MultiArray", &qos);
        let state = c.create_subscription::<msg::RibbonState>(&t_state, None).unwrap();
        let cmd = c.create_publisher::<msg::Float64MultiArray>(&t_cmd, None).unwrap();
        let mut stream = Box::pin(state.async_stream());
        let go = |target: f64| msg::Float64MultiArray {
            layout: Default::default(),
            data: vec![target, target],
        };
        // Both stages to pi: once moving (sent until seen: the first may go before the
        // node's reader is matched), the node runs ahead while they turn.
        let mut moving = None;
        for _ in 0..100 {
            cmd.async_publish(go(PI)).await.unwrap();
            let m = until(&mut stream, |_| true).await;
            if m.setpoint_left == PI {
                moving = Some(m);
                break;
            }
        }
        let start = moving.expect("the node took the command").sim_time;
        let last = until(&mut stream, |m| m.sim_time > start + 0.4).await;
        // 0.4 s in (the stages near 70 deg, before the snap): reverse them. The state
        // received just before the command was sent bounds its arrival from below.
        cmd.async_publish(go(0.0)).await.unwrap();
        let reversed = until(&mut stream, |m| m.setpoint_left == 0.0).await;
        let late = reversed.sim_time - last.sim_time;
        // A node that applied it at the end of its lead would show it 0.25 s later; one on
        // time shows it within a few periods and the delivery (loopback, a 2-core machine
        // shared with the test: tens of milliseconds at worst).
        assert!(
            late < 0.1,
            "the command showed {late:.4} s after the last state before it"
        );
        assert!(late > 0.0, "{late}");
        // And the stages turned back from where they were then, not from a future: at most
        // the speed limit (pi rad/s) times the time between.
        assert!(reversed.phi_left <= last.phi_left + PI * late + 1e-9, "{reversed:?}");
    });
}
