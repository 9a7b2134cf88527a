"""A recording (`record.path`) of a run commanded from rclpy, read back by independent
readers: the Python `mcap` reader with `mcap-ros2-support`'s decoder (which parses our
ros2msg schemas, as Foxglove and rosbag2 tooling do) and rclpy's own deserializer; then
`ribbon-sim replay --check` on it."""

import json
import math
import os
import subprocess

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
