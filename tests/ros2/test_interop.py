"""The ribbon_actuator node used from a standard ROS 2 stack: rclpy on Fast DDS (ROS 2 Kilted
from the Python package index), with the node's own messages generated from msg/ by the
ROS 2 generators (tests/ros2/build-msgs). Each test is what a person on a ROS 2 system
would do: `ros2 topic pub`-style commands, a forward_command_controller-style array, the
graph, parameters, the reset service, snap events, QoS defaults and use_sim_time.

Every wait has a timeout; no wall-clock maximum is asserted.
"""

import json
import math
import os
import subprocess

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.clock_type import ClockType
from rclpy.parameter import Parameter as RclpyParameter
from rclpy.qos import QoSCompatibility, QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy, qos_check_compatible
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from ribbon_actuator.msg import RibbonState, SnapEvent

# rclpy's default profile for publishers and subscriptions: reliable, volatile, keep last 10.
DEFAULT = QoSProfile(depth=10)

# The node's topics with their types (ROS 2 names), as `ros2 topic list -t` shows them.
PUBLISHED = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/centerline": "geometry_msgs/msg/PoseArray",
    "/left_stage/wrench": "geometry_msgs/msg/WrenchStamped",
    "/right_stage/wrench": "geometry_msgs/msg/WrenchStamped",
    "/state": "ribbon_actuator/msg/RibbonState",
    "/snap_events": "ribbon_actuator/msg/SnapEvent",
    "/markers": "visualization_msgs/msg/Marker",
    "/clock": "rosgraph_msgs/msg/Clock",
}
SUBSCRIBED = {
    "/commands": "std_msgs/msg/Float64MultiArray",
    "/left_stage/command": "std_msgs/msg/Float64",
    "/right_stage/command": "std_msgs/msg/Float64",
}
SERVICES = {
    "/reset": "std_srvs/srv/Trigger",
    "/ribbon_actuator/list_parameters": "rcl_interfaces/srv/ListParameters",
    "/ribbon_actuator/get_parameters": "rcl_interfaces/srv/GetParameters",
    "/ribbon_actuator/set_parameters": "rcl_interfaces/srv/SetParameters",
    "/ribbon_actuator/describe_parameters": "rcl_interfaces/srv/DescribeParameters",
}


class Latest:
    """The messages received on a topic, in order."""

    def __init__(self, peer, msg_type, topic, qos=DEFAULT):
        self.messages = []
        self.subscription = peer.node.create_subscription(msg_type, topic, self.messages.append, qos)

    @property
    def last(self):
        return self.messages[-1] if self.messages else None


def stages(js):
    """{joint name: position} of a JointState."""
    return dict(zip(js.name, js.position))


def test_float64_commands_move_each_stage(start_node, peer):
    # What `ros2 topic pub /left_stage/command std_msgs/msg/Float64 "{data: 0.3}"` does.
    start_node(["clock.mode:=fast"])
    js = Latest(peer, JointState, "joint_states")
    left = peer.node.create_publisher(Float64, "left_stage/command", DEFAULT)
    right = peer.node.create_publisher(Float64, "right_stage/command", DEFAULT)
    peer.spin_until(lambda: js.last is not None, 30, "joint_states")
    assert set(js.last.name) == {"left_stage", "right_stage"}
    assert stages(js.last) == {"left_stage": 0.0, "right_stage": 0.0}

    def reached(target):
        def check():
            left.publish(Float64(data=target[0]))
            right.publish(Float64(data=target[1]))
            s = stages(js.last)
            return abs(s["left_stage"] - target[0]) < 1e-9 and abs(s["right_stage"] - target[1]) < 1e-9

        return check

    # Each stage on its own: the left one first, then the right one to another angle.
    peer.spin_until(reached((0.3, 0.0)), 60, "the left stage at 0.3 rad")
    peer.spin_until(reached((0.3, -0.2)), 60, "the right stage at -0.2 rad")
    # Velocities and efforts are numbers (torques of a twisted arch are not zero).
    last = js.last
    assert all(math.isfinite(x) for x in list(last.velocity) + list(last.effort))
    assert any(abs(x) > 0 for x in last.effort)


def test_forward_command_controller_array(start_node, peer):
    # ros2_control's forward_command_controller publishes Float64MultiArray, one entry per joint.
    start_node(["clock.mode:=fast"])
    js = Latest(peer, JointState, "joint_states")
    commands = peer.node.create_publisher(Float64MultiArray, "commands", DEFAULT)
    peer.spin_until(lambda: js.last is not None, 30, "joint_states")
    target = [0.25, 0.25]

    def reached():
        commands.publish(Float64MultiArray(data=target))
        s = stages(js.last)
        return abs(s["left_stage"] - target[0]) < 1e-9 and abs(s["right_stage"] - target[1]) < 1e-9

    peer.spin_until(reached, 60, "both stages at 0.25 rad")
    # A malformed array (three entries for two joints) is refused, not applied: the stages stay.
    for _ in range(5):
        commands.publish(Float64MultiArray(data=[1.0, 1.0, 1.0]))
        peer.spin_for(0.05)
    state = Latest(peer, RibbonState, "state")
    peer.spin_until(lambda: state.last is not None and state.last.rejected_commands >= 5, 30, "rejections counted")
    assert state.last.setpoint_left == pytest.approx(0.25, abs=1e-12)
    assert stages(js.last)["left_stage"] == pytest.approx(0.25, abs=1e-9)


def test_graph_shows_node_topics_and_services(start_node, peer):
    start_node(["clock.mode:=fast"])

    def visible():
        nodes = peer.node.get_node_names_and_namespaces()
        topics = dict(peer.node.get_topic_names_and_types())
        services = dict(peer.node.get_service_names_and_types())
        return (
            ("ribbon_actuator", "/") in nodes
            and all(t in topics for t in list(PUBLISHED) + list(SUBSCRIBED))
            and all(s in services for s in SERVICES)
        )

    peer.spin_until(visible, 30, "the node, its topics and services in the graph")
    topics = dict(peer.node.get_topic_names_and_types())
    for name, ty in {**PUBLISHED, **SUBSCRIBED}.items():
        if name == "/clock":
            # ros2-client's parameter spinner always opens a /clock reader of type
            # builtin_interfaces/msg/Time, attributed to no node (README, "Known limits").
            assert ty in topics[name] and set(topics[name]) <= {ty, "builtin_interfaces/msg/Time"}, topics[name]
            continue
        assert topics[name] == [ty], name
    services = dict(peer.node.get_service_names_and_types())
    for name, ty in SERVICES.items():
        assert services[name] == [ty], name
    # The node's own view, as `ros2 node info` asks for it.
    pubs = dict(peer.node.get_publisher_names_and_types_by_node("ribbon_actuator", "/"))
    subs = dict(peer.node.get_subscriber_names_and_types_by_node("ribbon_actuator", "/"))
    for name, ty in PUBLISHED.items():
        assert pubs.get(name) == [ty], name
    for name, ty in SUBSCRIBED.items():
        assert subs.get(name) == [ty], name


def test_parameters_list_get_set_and_refuse(start_node, peer):
    start_node(["clock.mode:=fast", "ribbon.width:=0.009"])
    listing = peer.node.create_client(ListParameters, "/ribbon_actuator/list_parameters")
    getting = peer.node.create_client(GetParameters, "/ribbon_actuator/get_parameters")
    setting = peer.node.create_client(SetParameters, "/ribbon_actuator/set_parameters")
    names = peer.call(listing, ListParameters.Request(), what="list_parameters").result.names
    for expected in ["ribbon.width", "ribbon.thickness", "model.segments", "model.ribbon_stretch", "clock.mode"]:
        assert expected in names
    got = peer.call(getting, GetParameters.Request(names=["ribbon.width", "model.segments"]), what="get").values
    assert got[0].type == ParameterType.PARAMETER_DOUBLE and got[0].double_value == 0.009  # the -p override
    assert got[1].type == ParameterType.PARAMETER_INTEGER and got[1].integer_value == 50

    def set_one(name, value):
        req = SetParameters.Request(parameters=[Parameter(name=name, value=value)])
        return peer.call(setting, req, what=f"set {name}").results[0]

    ok = set_one("ribbon.width", ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.010))
    assert ok.successful, ok.reason
    got = peer.call(getting, GetParameters.Request(names=["ribbon.width"]), what="get").values
    assert got[0].double_value == 0.010
    # Refused with a reason: out of range, wrong type, unknown name; the value stays.
    bad = set_one("ribbon.poisson_ratio", ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.7))
    assert not bad.successful and "(-1, 0.5]" in bad.reason, bad.reason
    bad = set_one("model.segments", ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="many"))
    assert not bad.successful and bad.reason, bad.reason
    bad = set_one("ribbon.colour", ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="red"))
    assert not bad.successful and bad.reason, bad.reason
    got = peer.call(getting, GetParameters.Request(names=["ribbon.poisson_ratio"]), what="get").values
    assert got[0].double_value == 0.3


def test_parameters_through_rclpy_parameter_client(start_node, peer):
    # rclpy's own AsyncParameterClient, as a launch tool or rqt would use it.
    from rclpy.parameter_client import AsyncParameterClient

    start_node(["clock.mode:=fast"])
    client = AsyncParameterClient(peer.node, "/ribbon_actuator")
    peer.spin_until(lambda: client.wait_for_services(timeout_sec=0.0), 30, "parameter services")
    future = client.list_parameters(prefixes=["ribbon"], depth=0)
    peer.spin_until(future.done, 30, "list_parameters")
    assert "ribbon.density" in future.result().result.names
    future = client.set_parameters([RclpyParameter("stage.max_speed", value=1.5)])
    peer.spin_until(future.done, 30, "set_parameters")
    assert future.result().results[0].successful
    future = client.set_parameters([RclpyParameter("stage.max_speed", value=-1.0)])
    peer.spin_until(future.done, 30, "set_parameters")
    result = future.result().results[0]
    assert not result.successful and result.reason, result.reason
    future = client.get_parameters(["stage.max_speed"])
    peer.spin_until(future.done, 30, "get_parameters")
    assert future.result().values[0].double_value == 1.5


def test_reset_service(start_node, peer):
    start_node(["clock.mode:=fast"])
    state = Latest(peer, RibbonState, "state")
    commands = peer.node.create_publisher(Float64MultiArray, "commands", DEFAULT)

    def twisted():
        commands.publish(Float64MultiArray(data=[0.2, 0.2]))
        return state.last is not None and abs(state.last.phi_left - 0.2) < 1e-9

    peer.spin_until(twisted, 60, "the stages at 0.2 rad")
    reset = peer.node.create_client(Trigger, "reset")
    reply = peer.call(reset, Trigger.Request(), what="reset")
    assert reply.success, reply.message
    # Back to the untwisted arch: stages at 0, y(s = 0) and the torques at zero (round-off:
    # 1e-9 of R and of the torque scale C/R, far below the 0.2 rad state's).
    peer.spin_until(
        lambda: state.last.phi_left == 0.0
        and state.last.setpoint_left == 0.0
        and abs(state.last.y0) < 1e-9 * 0.108
        and abs(state.last.torque_left) < 1e-9 * 1.64e-3 / 0.108,
        30,
        "the stages back at 0 after the reset",
    )
    # The fields from msg/RibbonState.msg beyond the ROS basics: the narrow arch at rest is
    # far from touching itself (its closest non-neighbouring parts are > 3 w apart).
    peer.spin_until(lambda: state.last.min_distance_over_w > 3.0, 30, "the self-distance")
    assert state.last.self_contact is False
    # The terms in use, as `ribbon-sim sweep` names them for the default ribbon (the
    # in-plane share is 9.5 % > 1 %; rod stiffness; no gravity).
    assert list(state.last.active_terms) == ["stretch", "bend", "twist", "ribbon_stretch:saturating"]


def sweep_phi_star(*args):
    """phi* (deg) from `ribbon-sim sweep` of the default config: what the Rust tests compare with."""
    out = subprocess.run(
        [os.environ["RIBBON_SIM_BIN"], "sweep", "--json", *args], check=True, capture_output=True, text=True, timeout=300
    ).stdout
    return json.loads(out)["phi_star_deg"]


def test_snap_event_after_a_ramp(start_node, peer):
    # The default ribbon ramped to 180 deg by slow stages (the hybrid tracks the equilibrium
    # to the fold; tests/node.rs does the same from Rust): one SnapEvent, a flip, within 1 deg
    # of the offline sweep's phi* (the stage moves 0.5 rad/s x the settle time past the fold
    # before the event's onset is detected: < 0.1 deg; 1 deg leaves room and still fails on
    # any wrong snap, the next candidate angles differ by > 3 deg).
    expected = sweep_phi_star()
    start_node(["clock.mode:=fast", "stage.max_speed:=0.5", "damping.drag:=2.0"])
    events = Latest(peer, SnapEvent, "snap_events", QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
    state = Latest(peer, RibbonState, "state")
    commands = peer.node.create_publisher(Float64MultiArray, "commands", DEFAULT)
    peer.spin_until(lambda: state.last is not None, 30, "state")
    target = math.radians(180.0)

    def snapped():
        commands.publish(Float64MultiArray(data=[target, target]))
        return bool(events.messages)

    peer.spin_until(snapped, 180, "a snap event")
    e = events.messages[0]
    assert e.sequence == 1 and e.kind == "flip" and e.end == "settled"
    assert abs(math.degrees(e.phi_left) - expected) < 1.0, (math.degrees(e.phi_left), expected)
    # Inside out after it (y0 > 0: y0_after is the landing equilibrium's at the onset) and
    # elastic energy released.
    assert e.y0_after > 0.0 and e.energy_released > 0.0
    assert all(math.isfinite(x) for x in [e.duration, e.duration_over_tb, e.peak_kinetic_energy])
    # A late joiner gets it too: snap_events is transient local.
    late = Latest(peer, SnapEvent, "snap_events", QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
    peer.spin_until(lambda: bool(late.messages), 30, "the latched snap event")
    assert late.messages[0].sequence == 1
    peer.spin_for(1.0)
    assert len(events.messages) == 1, [m.phi_left for m in events.messages]


def test_default_qos_profiles_match_every_topic(start_node, peer):
    # rclpy's defaults (reliable, volatile, keep last 10) on every topic: the node's endpoints,
    # as the graph reports them, are compatible with rclpy's own default endpoints on the same
    # topics (as the graph reports those: the same form), and messages flow both ways.
    start_node(["clock.mode:=fast"])
    received = {t: Latest(peer, _type(ty), t) for t, ty in PUBLISHED.items()}
    publishers = {t: peer.node.create_publisher(_type(ty), t, DEFAULT) for t, ty in SUBSCRIBED.items()}

    def by(infos, name):
        return [i for i in infos if i.node_name == name]

    def discovered():
        return all(
            by(peer.node.get_publishers_info_by_topic(t), "ribbon_actuator")
            and by(peer.node.get_subscriptions_info_by_topic(t), peer.node.get_name())
            for t in PUBLISHED
        ) and all(
            by(peer.node.get_subscriptions_info_by_topic(t), "ribbon_actuator")
            and by(peer.node.get_publishers_info_by_topic(t), peer.node.get_name())
            for t in SUBSCRIBED
        )

    peer.spin_until(discovered, 30, "the node's endpoints and ours in the graph")
    for topic in PUBLISHED:
        (ours,) = by(peer.node.get_publishers_info_by_topic(topic), "ribbon_actuator")
        (theirs,) = by(peer.node.get_subscriptions_info_by_topic(topic), peer.node.get_name())
        q = ours.qos_profile
        assert q.reliability == QoSReliabilityPolicy.RELIABLE, topic
        durability = QoSDurabilityPolicy.TRANSIENT_LOCAL if topic == "/snap_events" else QoSDurabilityPolicy.VOLATILE
        assert q.durability == durability, topic
        compatibility = qos_check_compatible(q, theirs.qos_profile)
        assert compatibility[0] == QoSCompatibility.OK, (topic, compatibility)
    for topic in SUBSCRIBED:
        (ours,) = by(peer.node.get_subscriptions_info_by_topic(topic), "ribbon_actuator")
        (theirs,) = by(peer.node.get_publishers_info_by_topic(topic), peer.node.get_name())
        assert ours.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE, topic
        compatibility = qos_check_compatible(theirs.qos_profile, ours.qos_profile)
        assert compatibility[0] == QoSCompatibility.OK, (topic, compatibility)
    # Data arrives on every published topic with a default subscription (snap_events only
    # when there is a snap: test_snap_event_after_a_ramp), and the default publishers' commands
    # reach the node (a tiny angle on each stage, seen in joint_states).
    del received["/snap_events"]
    peer.spin_until(lambda: all(r.messages for r in received.values()), 30, "a message on every topic")
    js = received["/joint_states"]

    def moved():
        publishers["/left_stage/command"].publish(Float64(data=0.01))
        publishers["/right_stage/command"].publish(Float64(data=0.01))
        return stages(js.messages[-1]) == {"left_stage": 0.01, "right_stage": 0.01}

    peer.spin_until(moved, 30, "the stages at 0.01 rad")


def _type(ros_type):
    package, _, name = ros_type.split("/")
    module = __import__(f"{package}.msg", fromlist=[name])
    return getattr(module, name)


def test_use_sim_time_follows_clock(start_node, make_peer):
    # An rclpy node with use_sim_time follows /clock in fast mode: its time is the node's
    # simulated time, monotonic, and it advances.
    start_node(["clock.mode:=fast"])
    peer = make_peer(name="sim_time_follower", parameter_overrides=[RclpyParameter("use_sim_time", value=True)])
    clock = peer.node.get_clock()
    assert clock.clock_type == ClockType.ROS_TIME
    ticks = Latest(peer, Clock, "/clock")
    peer.spin_until(lambda: len(ticks.messages) >= 2, 30, "/clock")
    seen = []

    def enough():
        seen.append(clock.now().nanoseconds)
        return len(seen) > 50 and seen[-1] > seen[0] > 0

    peer.spin_until(enough, 30, "sim time advancing")
    assert all(b >= a for a, b in zip(seen, seen[1:])), "sim time went back"
    stamps = [m.clock.sec * 10**9 + m.clock.nanosec for m in ticks.messages]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "/clock not increasing"
    # The node's state stamps are on the same clock: sim_time (s) equals the stamp.
    state = Latest(peer, RibbonState, "state")
    peer.spin_until(lambda: state.last is not None, 30, "state")
    s = state.last
    assert s.stamp.sec + s.stamp.nanosec * 1e-9 == pytest.approx(s.sim_time, abs=1e-6)
