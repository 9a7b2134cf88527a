"""Fixtures of the interoperability suite: the ribbon_actuator node binary, started on a ROS
domain of its own for each test, and an rclpy node (Fast DDS) on the same domain.

Run by tests/run-all, which sets RIBBON_NODE_BIN and RIBBON_SIM_BIN to the release
binaries, builds the custom messages (tests/ros2/build-msgs) and puts them on PYTHONPATH.
All DDS traffic stays on loopback: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for Fast DDS
(set below if the caller did not), and the node restricts RustDDS to 127.0.0.1 under it.
"""

import itertools
import os
import signal
import subprocess
import time

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST", "DDS must stay on loopback here"

import rclpy  # noqa: E402  (after the environment above)
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

# Domains 70-89: clear of the Rust tests' (61-66, 90) so both can run on one machine.
_DOMAINS = itertools.count(70)


def binary(var):
    path = os.environ.get(var)
    if not path or not os.path.exists(path):
        pytest.exit(f"{var} must name the built binary (tests/run-all sets it); got {path!r}", 2)
    return path


class Peer:
    """An rclpy node in its own context, spun by `spin_until`."""

    def __init__(self, domain, name="interop_peer", parameter_overrides=None):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context, parameter_overrides=parameter_overrides or [])
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout, what):
        """Spins until predicate() is true; fails the test naming `what` after `timeout` s."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.02)
        if not predicate():
            pytest.fail(f"timed out after {timeout} s waiting for {what}")

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def call(self, client, request, timeout=30.0, what="a service reply"):
        """Calls a service, retrying: a just-discovered service can miss the first request."""
        self.spin_until(lambda: client.wait_for_service(timeout_sec=0.0), timeout, f"{what}: service")
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            future = client.call_async(request)
            try:
                self.spin_until(future.done, min(5.0, max(0.1, deadline - time.monotonic())), what)
            except pytest.fail.Exception:
                continue
            return future.result()
        pytest.fail(f"no reply: {what}")

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


class NodeProcess:
    """The ribbon_actuator binary with ROS args; killed at the end of the test."""

    def __init__(self, domain, params=(), extra_args=()):
        args = [binary("RIBBON_NODE_BIN"), "--ros-args"]
        for p in params:
            args += ["-p", p]
        args += list(extra_args)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        self.process = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def interrupt(self, timeout=30):
        """SIGINT, as Ctrl-C: a clean shutdown (a recording is finished). The exit code."""
        self.process.send_signal(signal.SIGINT)
        return self.process.wait(timeout=timeout)

    def stop(self):
        self.process.kill()
        _, err = self.process.communicate(timeout=10)
        return err.decode(errors="replace")


@pytest.fixture
def domain():
    return next(_DOMAINS)


@pytest.fixture
def start_node(domain):
    """start_node(params=[...]) starts the node on this test's domain."""
    started = []

    def start(params=(), extra_args=()):
        n = NodeProcess(domain, params, extra_args)
        started.append(n)
        return n

    yield start
    for n in started:
        n.stop()


@pytest.fixture
def peer(domain):
    p = Peer(domain)
    yield p
    p.close()


@pytest.fixture
def make_peer(domain):
    made = []

    def make(**kwargs):
        p = Peer(domain, **kwargs)
        made.append(p)
        return p

    yield make
    for p in made:
        p.close()
