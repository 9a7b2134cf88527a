"""The ribbon_actuator node used from a standard ROS 2 stack: rclpy on Fast DDS (ROS 2 Kilted
from the Python package index), with the node's own messages generated from msg/ by the
ROS 2 generators (tests/ros2/build-msgs). Each test is what a person on a ROS 2 system
would do: `ros2 topic pub`-style commands, a forward_command_controller-style array, the
graph, parameters, the reset service, snap events, QoS defaults and use_sim_time.

Every wait has a timeout; the one wall-clock maximum asserted is docs/node.md's 0.1 s to a new
subscriber's first message.
"""

import json
import math
import os
import subprocess
import sys
import time

import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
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
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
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
    # At rest there, the efforts are the stage torques of the equilibrium at (0.3, -0.2) rad,
    # as the offline sweep finds it along that line (`--direction 0.3,-0.2`, the left stage
    # turning by 0.3 rad): the same model and solver tolerance (1e-9), reached by another
    # path (the node's stages move at their speed limit, so dynamically, then settle onto
    # the followed equilibrium): held to 1e-6 relative.
    reference = sweep("--direction", "0.3,-0.2", "--to-deg", repr(math.degrees(0.3)))["samples"][-1]
    expected = [reference["tau_left"], reference["tau_right"]]

    def at_rest():
        left.publish(Float64(data=0.3))
        right.publish(Float64(data=-0.2))
        last = js.last
        return list(last.velocity) == [0.0, 0.0] and all(
            abs(e - x) < 1e-6 * abs(x) for e, x in zip(last.effort, expected)
        )

    peer.spin_until(at_rest, 60, f"the stages at rest with torques {expected}")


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
            # builtin_interfaces/msg/Time, attributed to no node (docs/node.md, "Known limits").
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


def sweep(*args):
    """`ribbon-sim sweep --json` of the default config: what the Rust tests compare with."""
    out = subprocess.run(
        [os.environ["RIBBON_SIM_BIN"], "sweep", "--json", *args], check=True, capture_output=True, text=True, timeout=300
    ).stdout
    return json.loads(out)


def test_snap_event_after_a_ramp(start_node, peer):
    # The default ribbon ramped to 180 deg by slow stages (the hybrid tracks the equilibrium
    # to the fold; tests/node.rs does the same from Rust): one SnapEvent, a flip, at the
    # offline sweep's fold, with the sweep's jump. The onset is the fold of the followed
    # equilibrium, located to 0.01 deg like the sweep's (tests/events.rs holds the two within
    # 0.02 deg): held to 0.05 deg. The landing's y0 lies on a smooth branch (about 0.4 R per
    # rad there): 0.05 deg moves it by 4e-4 R, held to 1e-3 R. The lost branch's y0 has a
    # square-root singularity at the fold (y0_fold - y0 = c sqrt(phi_fold - phi), c = 1.25 R
    # from the sweep's samples 0.5-3 deg before it): the last stable points of two
    # continuations, each within 0.01 deg of the fold, differ by up to c sqrt(1.75e-4) =
    # 1.7e-2 R (measured 8.2e-3 R), held to 2e-2 R. The energy is smooth to first order
    # there: the released energy to 1 %.
    reference = sweep()
    expected = reference["phi_star_deg"]
    (jump,) = reference["snaps"]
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
    assert abs(math.degrees(e.phi_left) - expected) < 0.05, (math.degrees(e.phi_left), expected)
    assert e.phi_right == e.phi_left
    r = 0.108
    assert abs(e.y0_before / r - jump["y0_before_over_r"]) < 2e-2, (e.y0_before / r, jump)
    assert abs(e.y0_after / r - jump["y0_after_over_r"]) < 1e-3, (e.y0_after / r, jump)
    assert e.energy_released == pytest.approx(jump["energy_released"], rel=1e-2)
    # The duration in bending times: t_b = R^2 / (h v_s) of the default ribbon, exactly.
    t_b = r**2 / (2e-4 * math.sqrt(200e9 / 7900.0))
    assert e.duration_over_tb == pytest.approx(e.duration / t_b, rel=1e-9)
    assert e.duration > 0.0 and 0.0 < e.peak_kinetic_energy < e.energy_released
    # A late joiner gets it too: snap_events is transient local.
    late = Latest(peer, SnapEvent, "snap_events", QoSProfile(depth=10, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
    peer.spin_until(lambda: bool(late.messages), 30, "the latched snap event")
    assert late.messages[0].sequence == 1
    # No second event: the stages stop at 180 deg, 64 deg past the fold, and the flipped
    # ribbon has no fold before 180 deg (the sweep's one snap). Waiting on simulated time
    # (1 s of it after the event's end), not on the wall clock.
    settled_at = e.stamp.sec + e.stamp.nanosec * 1e-9 + e.duration
    peer.spin_until(lambda: state.last.sim_time > settled_at + 1.0, 60, "1 s of sim time after the snap")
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


def test_a_new_subscriber_gets_its_first_message_soon_after_discovery(start_node, peer):
    # docs/node.md: a topic nobody subscribes to is not serialized, and a new subscriber gets
    # its first message soon after its discovery (the node looks at an unheard topic every
    # 25 ms and publishes at its next tick: at most 58 ms by design). How soon is a timing,
    # measured by tests/ros2/bench_first_message.py (docs/BENCHMARKS.md); what the suite
    # asserts is that nothing is missed: each new subscriber, on each of the three topics,
    # is served, and within 5 s of seeing the node's publisher (rclpy's publisher count),
    # a bound a loaded 2-core machine cannot reach by slowness (50 times the design's worst
    # case) and that a node which never noticed the new subscriber would miss.
    from geometry_msgs.msg import PoseArray

    start_node()
    peer.spin_until(lambda: peer.node.count_publishers("/centerline") > 0, 30, "the node in the graph")
    for topic, ty in [("/state", RibbonState), ("/joint_states", JointState), ("/centerline", PoseArray)]:
        sub = Latest(peer, ty, topic)
        matched = None
        deadline = time.monotonic() + 30
        while not sub.messages and time.monotonic() < deadline:
            if matched is None and sub.subscription.get_publisher_count() > 0:
                matched = time.monotonic()
            peer.executor.spin_once(timeout_sec=0.001)
        assert sub.messages and matched is not None, topic
        latency = time.monotonic() - matched
        assert latency < 5.0, (topic, latency)


SLOW_SUBSCRIBER = """
import sys, rclpy
from rclpy.qos import QoSProfile
from geometry_msgs.msg import PoseArray
from sensor_msgs.msg import JointState
from ribbon_actuator.msg import RibbonState
rclpy.init(domain_id=int(sys.argv[1]))
node = rclpy.create_node("slow_subscriber")
subs = [node.create_subscription(t, n, lambda m: None, QoSProfile(depth=10))
        for t, n in [(RibbonState, "state"), (JointState, "joint_states"), (PoseArray, "centerline")]]
print("ready", flush=True)
rclpy.spin(node)
"""


def test_a_stopped_subscriber_does_not_stall_the_node(start_node, peer, domain):
    # docs/node.md: outputs are snapshots published at their own rates, so a slow subscriber
    # never stalls the simulation. The slowest there is: an rclpy subscriber (reliable, keep
    # last 10, on state, joint_states and centerline) frozen by SIGSTOP for 3 s, so it
    # acknowledges nothing. Meanwhile the node in realtime mode keeps its clock (simulated
    # time advances with the wall clock: at least 80 % of it, the pacing's own slack on a
    # loaded machine being under MAX_LAG = 0.25 s) and keeps publishing to a live subscriber
    # (at least half of the 300 states of 3 s at 100 Hz arrive: a stall would deliver a
    # history of 10, then nothing). Resumed, the frozen one is still matched.
    import signal

    start_node()
    state = Latest(peer, RibbonState, "state")
    peer.spin_until(lambda: state.last is not None, 30, "state")
    slow = subprocess.Popen([sys.executable, "-c", SLOW_SUBSCRIBER, str(domain)], stdout=subprocess.PIPE, text=True)
    try:
        assert slow.stdout.readline().strip() == "ready"

        def matched():
            subs = peer.node.get_subscriptions_info_by_topic("/centerline")
            return any(i.node_name == "slow_subscriber" for i in subs)

        peer.spin_until(matched, 30, "the slow subscriber in the graph")
        peer.spin_for(0.5)
        os.kill(slow.pid, signal.SIGSTOP)
        before = len(state.messages)
        wall0, sim0 = time.monotonic(), state.last.sim_time
        peer.spin_for(3.0)
        wall = time.monotonic() - wall0
        sim = state.last.sim_time - sim0
        received = len(state.messages) - before
        os.kill(slow.pid, signal.SIGCONT)
        assert sim > 0.8 * wall, (sim, wall)
        assert received > 150, received
        peer.spin_for(0.5)
        assert matched()
    finally:
        slow.kill()
        slow.wait(timeout=10)


def stamp_ns(t):
    return t.sec * 1_000_000_000 + t.nanosec


@pytest.mark.parametrize("mode", ["realtime", "fast"])
def test_state_and_joint_states_of_one_period_carry_one_stamp(start_node, peer, mode):
    # Every message on one clock per mode: the system clock in realtime mode, simulated time
    # in fast mode. While the stages move, each period has its own stage angles and speeds,
    # so a `state` and a `joint_states` showing the same ones come from the same period:
    # their stamps must be equal to the nanosecond. `state` also carries the simulated time:
    # its stamp is that plus one epoch (0 in fast mode, the node's start in realtime).
    start_node([f"clock.mode:={mode}", "model.segments:=24", "stage.max_speed:=0.5"])
    state = Latest(peer, RibbonState, "state")
    js = Latest(peer, JointState, "joint_states")
    commands = peer.node.create_publisher(Float64MultiArray, "commands", DEFAULT)
    peer.spin_until(lambda: state.last is not None and js.last is not None, 30, "state and joint_states")
    target = 0.5

    def moved():
        commands.publish(Float64MultiArray(data=[target, -target]))
        return state.last.phi_left >= 0.4

    peer.spin_until(moved, 60, "the stages under way")
    pairs = 0
    by_motion = {(tuple(j.position), tuple(j.velocity)): j for j in js.messages}
    epochs = set()
    for s in state.messages:
        epochs.add(stamp_ns(s.stamp) - round(s.sim_time * 1e9))
        j = by_motion.get(((s.phi_left, s.phi_right), (s.speed_left, s.speed_right)))
        if j is None or s.speed_left == 0.0:
            continue
        assert stamp_ns(j.header.stamp) == stamp_ns(s.stamp), (j.header.stamp, s.stamp)
        pairs += 1
    # In realtime mode both topics sample the 1 ms periods at 100 Hz, so some periods are
    # seen on both; in fast mode a period lasts microseconds of wall time and two samplings
    # rarely meet (the same snapshot's two messages are held to one stamp by publish.rs's
    # unit test): there the stamps are held to the simulated time below.
    if mode == "realtime":
        assert pairs >= 5, f"only {pairs} periods seen on both topics"
    else:
        # Simulated time (this run's is minutes at most, the system clock's 1.8e9 s), in
        # order.
        times = [stamp_ns(j.header.stamp) for j in js.messages]
        assert max(times) < 1e6 * 1e9 and times == sorted(times), (min(times), max(times))
    # One epoch (to the nanosecond's rounding of the two conversions).
    assert max(epochs) - min(epochs) <= 2, epochs
    epoch = min(epochs) * 1e-9
    if mode == "fast":
        assert abs(epoch) < 1e-8, epoch
    else:
        assert abs(epoch - time.time()) < 300, epoch


def diagnostics_of(peer, array, part):
    (status,) = [s for s in array.status if s.name == f"/ribbon_actuator: {part}"]
    return status, {kv.key: kv.value for kv in status.values}


def test_diagnostics_report_every_part_ok_at_rest(start_node, peer):
    start_node(["model.segments:=24"])
    diag = Latest(peer, DiagnosticArray, "/diagnostics")
    peer.spin_until(lambda: len(diag.messages) >= 4, 30, "four /diagnostics arrays")
    last = diag.last
    names = sorted(s.name for s in last.status)
    expected = ["commands", "contact", "control period", "real time", "recording", "security", "snap onsets", "tracking"]
    assert names == sorted(f"/ribbon_actuator: {p}" for p in expected), names
    for s in last.status:
        assert s.level == DiagnosticStatus.OK, (s.name, s.message)
        assert s.hardware_id == "/ribbon_actuator"
    _, values = diagnostics_of(peer, last, "real time")
    assert values["clock mode"] == "realtime"
    assert abs(float(values["real-time factor"]) - 1.0) < 0.05, values


def test_an_overrunning_node_says_so_on_diagnostics(start_node, peer):
    # Work no machine does in a 1 ms control period, on any machine: the explicit integrator
    # at fixed steps of 1e-7 s, 1e4 steps a period (each a gradient at N = 50: about 0.1 s
    # of work a period here, so a machine a hundred times faster is still too slow), yet
    # short enough for the once-a-second diagnostics to come. (The test used a local-error
    # tolerance of 1e-10, which only a slow enough machine could not keep up with.) The
    # node falls behind whatever it simulated ahead: the control period's status must say
    # WARN or ERROR with the figure, and the real time's fall below OK.
    start_node(
        [
            "model.segments:=50",
            "dynamics.integrator:=symplectic",
            "dynamics.adaptive:=false",
            "dynamics.dt:=1e-7",
            "stage.max_speed:=3.14",
        ]
    )
    diag = Latest(peer, DiagnosticArray, "/diagnostics")
    commands = peer.node.create_publisher(Float64MultiArray, "commands", DEFAULT)
    peer.spin_until(lambda: diag.last is not None, 30, "/diagnostics")

    def overrunning():
        commands.publish(Float64MultiArray(data=[3.0, 3.0]))
        status, values = diagnostics_of(peer, diag.last, "control period")
        # (A single late period, such as the first one's, is not yet the motion's.)
        return (
            status.level >= DiagnosticStatus.WARN
            and int(values["overruns in the last second"]) > 0
            and float(values["work max [ms]"]) > 1.0
        )

    peer.spin_until(overrunning, 60, "the control period's status at WARN or ERROR")
    status, values = diagnostics_of(peer, diag.last, "control period")
    assert float(values["work max [ms]"]) > 1.0, values
    assert "control periods published after their end" in status.message, status.message
    # Behind the wall clock, with nothing ahead: the lead says so, and the overruns are the
    # work's (simulated after their end), not the publishing's.
    assert float(values["least lead in the last second [ms]"]) < 0.0, values
    overruns = int(values["overruns since the start"])
    simulated_late = int(values["overruns simulated after their end since the start"])
    published_late = int(values["overruns simulated in time and published late since the start"])
    assert simulated_late + published_late == overruns, values
    assert simulated_late > published_late, values
