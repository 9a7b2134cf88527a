"""A recording (`record.path`) of a run commanded from rclpy, read back by independent
readers: the Python `mcap` reader with `mcap-ros2-support`'s decoder (which parses our
ros2msg schemas, as Foxglove and rosbag2 tooling do) and rclpy's own deserializer; then
`ribbon-sim replay --check` on it."""

import json
import math
import os
import subprocess
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import QoSDurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from ribbon_actuator.msg import RibbonState, SnapEvent
from test_interop import DEFAULT, Latest


def test_a_recording_reads_with_python_mcap_and_rclpy_and_replays(start_node, peer, tmp_path):
    path = tmp_path / "run.mcap"
    node = start_node(
        ["clock.mode:=fast", "model.segments:=24", "iceoryx2.enabled:=false", f"record.path:={path}"]
    )
    js = Latest(peer, JointState, "joint_states")
    events = Latest(
        peer, SnapEvent, "snap_events", QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    )
    commands = peer.node.create_publisher(Float64MultiArray, "commands", DEFAULT)
    left = peer.node.create_publisher(Float64, "left_stage/command", DEFAULT)
    target = math.pi

    def flipped():
        commands.publish(Float64MultiArray(data=[target, target]))
        return bool(events.messages)

    peer.spin_until(flipped, 120, "a snap event")
    peer.spin_until(lambda: left.get_subscription_count() > 0, 30, "the node's left_stage/command reader")

    def left_back():
        left.publish(Float64(data=0.5))
        return js.last is not None and abs(js.last.position[0] - 0.5) < 1e-9

    peer.spin_until(left_back, 60, "the left stage at 0.5 rad")
    reset = peer.node.create_client(Trigger, "reset")
    assert peer.call(reset, Trigger.Request(), what="reset").success
    peer.spin_for(0.5)
    assert node.interrupt() == 0

    # The Python MCAP reader and the ROS 2 decoder: every message decodes from our schemas,
    # but the reset's service events. Their type, std_srvs/srv/Trigger_Event, is the name
    # rosbag2 records a service under; mcap-ros2-support's parser refuses any name with an
    # underscore (its rosidl pattern ^[A-Z][A-Za-z0-9]*$), as it does rosbag2's own service
    # recordings (ros2/rosbag2#2365). rclpy's deserializer reads those below.
    topics = {}
    decoder = DecoderFactory()
    with open(path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.profile == "ros2"
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            if schema.name == "std_srvs/srv/Trigger_Event":
                decoded = deserialize_message(message.data, Trigger.Event)
            else:
                decoded = decoder.decoder_for(channel.message_encoding, schema)(message.data)
            topics.setdefault(channel.topic, []).append((message, decoded))
    assert set(topics) >= {
        "/commands",
        "/left_stage/command",
        "/reset/_service_event",
        "/parameter_events",
        "/joint_states",
        "/state",
        "/snap_events",
    }, sorted(topics)
    assert all(list(d.data) == [target, target] for _, d in topics["/commands"])
    assert {d.data for _, d in topics["/left_stage/command"]} == {0.5}
    first = topics["/snap_events"][0][1]
    assert first.sequence == 1 and first.kind == "flip"
    kinds = [d.info.event_type for _, d in topics["/reset/_service_event"]]
    assert kinds == [1, 2], kinds  # REQUEST_RECEIVED, RESPONSE_SENT
    assert topics["/reset/_service_event"][1][1].response[0].success
    start = topics["/parameter_events"][0][1]
    assert {p.name for p in start.new_parameters} >= {"ribbon.width", "record.path", "clock.mode"}
    # Log times are simulated time: the joint_states stamps (fast mode: simulated time).
    for message, d in topics["/joint_states"][:20]:
        assert message.log_time == d.header.stamp.sec * 10**9 + d.header.stamp.nanosec
        assert list(d.name) == ["left_stage", "right_stage"]

    # rclpy's deserializer reads the recorded bytes as the messages rclpy receives.
    reset_at = topics["/reset/_service_event"][0][0].log_time
    before = [m for m, _ in topics["/joint_states"] if m.log_time < reset_at]
    assert list(deserialize_message(before[-1].data, JointState).position) == [0.5, target]
    after = topics["/joint_states"][-1][0]
    assert list(deserialize_message(after.data, JointState).position) == [0.0, 0.0]
    s = deserialize_message(topics["/state"][-1][0].data, RibbonState)
    assert s.rejected_commands == 0 and s.mode == "quasi-static"
    assert deserialize_message(topics["/snap_events"][0][0].data, SnapEvent).sequence == 1

    # The replay finds the run identical.
    out = subprocess.run(
        [os.environ["RIBBON_SIM_BIN"], "replay", str(path), "--check", "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, (out.stdout, out.stderr)
    report = json.loads(out.stdout)
    assert report["identical"] is True
    assert report["compared"]["joint_states"] == len(topics["/joint_states"])


def recorded(path):
    """The (topic, log time) of every message the standard reader recovers from `path`, and
    whether it read to the end without an error."""
    found = []
    try:
        with open(path, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages():
                found.append((channel.topic, message.log_time))
    except Exception as e:  # noqa: BLE001 (what a damaged file raises, named below)
        return found, repr(e)
    return found, None


def test_a_killed_recording_keeps_every_message_older_than_the_flush_period(start_node, peer, tmp_path):
    # SIGKILL (as an out-of-memory kill, a power loss or `docker kill`) at three points of a
    # snapping run: at rest, during a snap, right after a reset. Every `state` the subscriber
    # received more than the flush period (plus 0.3 s for the delivery and the writer's own
    # wake-up, 0.1 s) before the kill is in the file, which the standard reader reads to its
    # end; `ribbon-sim replay --check` reports the file as not finished (exit 3), within a
    # time bound, identical to the last complete record.
    flush = 0.5
    for point in ["at rest", "during a snap", "after a reset"]:
        path = tmp_path / f"{point.replace(' ', '-')}.mcap"
        node = start_node(
            [
                "model.segments:=24",
                "iceoryx2.enabled:=false",
                f"record.path:={path}",
                f"record.flush_period:={flush}",
            ]
        )
        state = Latest(peer, RibbonState, "state")
        received = []
        receiver = peer.node.create_subscription(
            RibbonState, "state", lambda m, into=received: into.append((time.monotonic(), m)), DEFAULT
        )
        commands = peer.node.create_publisher(Float64MultiArray, "commands", DEFAULT)
        peer.spin_until(lambda: state.last is not None, 30, "state")
        peer.spin_for(1.0)
        if point == "at rest":
            peer.spin_for(1.0)
        elif point == "during a snap":

            def snapping():
                commands.publish(Float64MultiArray(data=[math.pi, math.pi]))
                return state.last.snapping

            peer.spin_until(snapping, 60, "a snap under way")
            peer.spin_for(0.05)
        else:
            commands.publish(Float64MultiArray(data=[1.0, 1.0]))
            peer.spin_for(1.0)
            reset = peer.node.create_client(Trigger, "reset")
            assert peer.call(reset, Trigger.Request(), what="reset").success
            peer.spin_for(0.2)
        killed = time.monotonic()
        node.process.kill()
        node.process.wait(timeout=10)
        found, error = recorded(path)
        assert error is None, f"{point}: the standard reader failed: {error}"
        times = {t for topic, t in found if topic == "/state"}
        old = [m for (seen, m) in received if seen < killed - flush - 0.3]
        assert old, f"{point}: no state old enough"
        missing = [m.sim_time for m in old if round(m.sim_time * 1e9) not in times]
        assert not missing, f"{point}: {len(missing)} of {len(old)} older states missing, from t = {missing[0]} s"
        started = time.monotonic()
        out = subprocess.run(
            [os.environ["RIBBON_SIM_BIN"], "replay", str(path), "--check", "--json"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        report = json.loads(out.stdout)
        assert out.returncode == 3, (point, out.returncode, out.stderr)
        assert report["identical"] is True and report["end"]["kind"] == "unfinished", report
        assert report["messages"] == len(found), (report["messages"], len(found))
        assert time.monotonic() - started < 60, f"{point}: the replay took {time.monotonic() - started:.1f} s"
        peer.node.destroy_subscription(state.subscription)
        peer.node.destroy_subscription(receiver)
