"""Benchmark: a controller that cycles both stages 0 <-> pi at the speed limit with no dwell
(each reversal as soon as `joint_states` shows the stages arrived), keyed on the snap as it
happens, as a plain rclpy node sees the node in its default realtime mode.

For each N: the onsets (a `state` with `snapping` and new `snap_onset_*` angles) and how late
each reached the subscriber: its receipt time minus its simulated time, less the smallest such
difference over all `state` messages of the run (the offset of the clocks and the fastest
delivery); the node's overrun control periods and its worst real-time factor over any second
(both from `state`), the node's own onset lateness from `/diagnostics`, the node's peak
resident memory (VmHWM), and how many of the overruns `/diagnostics` counts as simulated
after their end (the rest were published late). One row per N.

Run with the interop suite's environment (tests/run-all sets it; a timing, not a test, so it
is not in the suite):
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST RIBBON_NODE_BIN=target/release/ribbon_actuator \\
        PYTHONPATH=<target/ros2-msgs site-packages> LD_LIBRARY_PATH=<target/ros2-msgs lib> \\
        target/venv/bin/python tests/ros2/bench_onsets.py [CYCLES] [N ...] [NAME:=VALUE ...] [-v] [-t]

`NAME:=VALUE` sets a node parameter (`clock.lead:=0`, for example); `-v` prints every onset's
lateness in order; `-t` prints where the overruns came (per 50 ms of simulated time: how
many, the stages, and the time since the setpoint last changed).
"""

import math
import statistics
import sys
import time

from conftest import NodeProcess, Peer  # the suite's fixtures, as plain classes

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from ribbon_actuator.msg import RibbonState  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

DOMAIN = 68


def peak_rss_mb(pid):
    """The process's peak resident memory (MB), from /proc (Linux); nan elsewhere."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def run(segments, cycles, verbose, trace, extra):
    node = NodeProcess(DOMAIN, [f"model.segments:={segments}", "iceoryx2.enabled:=false", *extra])
    peer = Peer(DOMAIN, name="onset_bench")
    try:
        qos = QoSProfile(depth=100)
        received = []  # (receipt wall time, state)
        peer.node.create_subscription(RibbonState, "state", lambda m: received.append((time.time(), m)), qos)
        joints = []
        peer.node.create_subscription(JointState, "joint_states", joints.append, qos)
        diagnostics = []
        peer.node.create_subscription(DiagnosticArray, "/diagnostics", diagnostics.append, qos)
        commands = peer.node.create_publisher(Float64MultiArray, "commands", QoSProfile(depth=10))
        peer.spin_until(lambda: received and joints, 60, "the node")
        targets = [math.pi, 0.0]
        for leg in range(2 * cycles):
            target = targets[leg % 2]
            commands.publish(Float64MultiArray(data=[target, target]))

            def arrived():
                p = joints[-1].position
                return abs(p[0] - target) < 1e-9 and abs(p[1] - target) < 1e-9

            peer.spin_until(arrived, 60, f"the stages at {target:.3f} rad")
        peer.spin_for(1.5)  # the last snap's state, and a last /diagnostics
        peak_mb = peak_rss_mb(node.process.pid)
    finally:
        peer.close()
        node.stop()
    offsets = [wall - m.sim_time for wall, m in received]
    base = min(offsets)
    onsets, last = [], None
    for (wall, m), off in zip(received, offsets):
        key = (m.snap_onset_left, m.snap_onset_right) if m.snapping else None
        if key is not None and key != last:
            onsets.append(off - base)
        last = key
    # The worst real-time factor over a second, once the node had run a second.
    rtfs = [m.real_time_factor for _, m in received if m.sim_time > 1.0]
    final = received[-1][1]
    work = {}
    if diagnostics:
        for s in diagnostics[-1].status:
            for kv in s.values:
                work[kv.key] = kv.value
    periods = round(final.sim_time / 1e-3)
    if verbose:
        print(f"N = {segments}: onset lateness [ms] " + " ".join(f"{x * 1e3:.1f}" for x in onsets))
    if trace:
        # Where the overruns came: per 50 ms of simulated time with any, the new overruns,
        # the stages and the setpoint, and the time since the last command changed it.
        last_over, last_set, since, row = 0, None, 0.0, {}
        for _, m in received:
            if m.setpoint_left != last_set:
                last_set, since = m.setpoint_left, m.sim_time
            b = int(m.sim_time / 0.05)
            if m.overruns > last_over:
                r = row.setdefault(b, [0, m.phi_left, m.snapping, m.sim_time - since])
                r[0] += m.overruns - last_over
            last_over = max(last_over, m.overruns)
        for b, (n, phi, snapping, dt) in sorted(row.items()):
            print(f"  t {b * 0.05:7.2f} s: {n:4} overruns, phi {math.degrees(phi):6.1f} deg, snapping {snapping}, {dt:5.2f} s after the setpoint changed")
    return {
        "N": segments,
        "onsets": len(onsets),
        "median": statistics.median(onsets) * 1e3 if onsets else float("nan"),
        "max": max(onsets) * 1e3 if onsets else float("nan"),
        "over5": sum(x > 5e-3 for x in onsets),
        "overruns": final.overruns,
        "periods": periods,
        "rtf_min": min(rtfs) if rtfs else float("nan"),
        "late_node": work.get("late onsets (over 5.000 ms)", "-"),
        "simulated_late": work.get("overruns simulated after their end since the start", "-"),
        "peak_mb": peak_mb,
    }


def main():
    extra = [a for a in sys.argv[1:] if ":=" in a]
    args = [a for a in sys.argv[1:] if not a.startswith("-") and ":=" not in a]
    verbose = "-v" in sys.argv
    trace = "-t" in sys.argv
    cycles = int(args[0]) if args else 20
    sizes = [int(a) for a in args[1:]] or [50, 100]
    print(f"{cycles} cycles 0 <-> pi at the speed limit, no dwell; onset lateness at an rclpy subscriber {' '.join(extra)}")
    print(f"{'N':>4} {'onsets':>6} {'median ms':>9} {'max ms':>8} {'>5 ms':>6} {'overruns':>9} {'periods':>8} {'share':>7} {'min rtf':>8} {'late (node)':>11} {'peak MB':>8} {'sim. late':>9}")
    for n in sizes:
        r = run(n, cycles, verbose, trace, extra)
        share = r["overruns"] / max(r["periods"], 1)
        print(
            f"{r['N']:>4} {r['onsets']:>6} {r['median']:>9.2f} {r['max']:>8.2f} {r['over5']:>6} "
            f"{r['overruns']:>9} {r['periods']:>8} {share:>7.2%} {r['rtf_min']:>8.3f} {r['late_node']:>11} {r['peak_mb']:>8.0f} {r['simulated_late']:>9}"
        )


if __name__ == "__main__":
    main()
