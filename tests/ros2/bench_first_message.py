"""Benchmark: how soon a new subscriber gets its first message, from the moment it sees the
node's publisher (rclpy's publisher count), for `state`, `joint_states` and `centerline`.

The node serializes nothing for a topic nobody subscribes to; its publishing task looks again
at such a topic every 25 ms and then publishes at its next tick (10 ms at 100 Hz, 33 ms at
30 Hz), so by design the first message comes at most 58 ms after discovery (docs/node.md).
This measures it: ROUNDS subscribers one after another on each topic (each destroyed before
the next, so the topic goes unheard in between), the node started once with the default
parameters. Prints one row per topic: median, p90 and max, in ms.

Run with the interop suite's environment (tests/run-all sets it; a timing, not a test, so it
is not in the suite):
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST RIBBON_NODE_BIN=target/release/ribbon_actuator \\
        PYTHONPATH=<target/ros2-msgs site-packages> target/venv/bin/python \\
        tests/ros2/bench_first_message.py [ROUNDS] [-v] [--control]

`-v` prints every round's figure in order.
"""

import statistics
import sys
import time

from conftest import NodeProcess, Peer  # the suite's fixtures, as plain classes

from geometry_msgs.msg import PoseArray  # noqa: E402
from ribbon_actuator.msg import RibbonState  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

DOMAIN = 69

# `--control`: also an rclpy (Fast DDS) publisher of JointState at 100 Hz on /control, in a
# process of its own that always publishes: the same measurement without our node's lazy
# serialization, for what discovery alone gives.
CONTROL = """
import sys, rclpy
from sensor_msgs.msg import JointState
rclpy.init(domain_id=int(sys.argv[1]))
node = rclpy.create_node("control_publisher")
pub = node.create_publisher(JointState, "control", 10)
node.create_timer(0.01, lambda: pub.publish(JointState(name=["a"], position=[0.0])))
rclpy.spin(node)
"""


def first_message_after_discovery(peer, msg_type, topic):
    """Seconds from the new subscription seeing the node's publisher to its first message."""
    got = []
    sub = peer.node.create_subscription(msg_type, topic, got.append, QoSProfile(depth=10))
    matched = None
    deadline = time.monotonic() + 30
    while not got and time.monotonic() < deadline:
        if matched is None and sub.get_publisher_count() > 0:
            matched = time.monotonic()
        peer.executor.spin_once(timeout_sec=0.001)
    peer.node.destroy_subscription(sub)
    if not got or matched is None:
        raise SystemExit(f"{topic}: no first message within 30 s")
    return time.monotonic() - matched


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("-")]
    rounds = int(args[0]) if args else 20
    node = NodeProcess(DOMAIN)
    topics = [("/state", RibbonState), ("/joint_states", JointState), ("/centerline", PoseArray)]
    control = None
    if "--control" in sys.argv:
        import subprocess

        control = subprocess.Popen([sys.executable, "-c", CONTROL, str(DOMAIN)])
        topics.append(("/control", JointState))
    peer = Peer(DOMAIN, name="first_message_bench")
    try:
        peer.spin_until(lambda: peer.node.count_publishers("/centerline") > 0, 30, "the node in the graph")
        print(f"{'topic':<14} {'rounds':>6} {'median ms':>10} {'p90 ms':>8} {'max ms':>8}")
        if control:
            peer.spin_until(lambda: peer.node.count_publishers("/control") > 0, 30, "the control publisher")
        for topic, ty in topics:
            times = []
            for _ in range(rounds):
                times.append(1e3 * first_message_after_discovery(peer, ty, topic))
                # Long enough for the node to see the subscription leave and stop serializing.
                peer.spin_for(0.2)
            in_order = list(times)
            times.sort()
            p90 = times[min(len(times) - 1, round(0.9 * (len(times) - 1)))]
            print(f"{topic:<14} {rounds:>6} {statistics.median(times):>10.1f} {p90:>8.1f} {times[-1]:>8.1f}")
            if "-v" in sys.argv:
                print("   in order:", " ".join(f"{t:.1f}" for t in in_order))
    finally:
        peer.close()
        node.stop()
        if control:
            control.kill()


if __name__ == "__main__":
    main()
