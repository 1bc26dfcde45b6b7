"""Step round-trip latency of the bus (a benchmark, not a test).

Run ``python -m forethought.architecture.bench_bus [N]``. It drives a MockRobot (a
7-joint arm with a parallel gripper, the Panda's shape) with ``step(None)``
through a RemoteRobot and a RobotNode:

* ``in_process``: node and client on one zenoh session;
* ``loopback_tcp``: two sessions of this process linked over tcp/127.0.0.1;
* ``two_process``: the node in a child process (``--serve``), over tcp/127.0.0.1.

Each result gives the median, 99th percentile and mean of the wall time of
one step call, in microseconds, plus the RemoteRobot's own count of bus
time per round trip.

It lives above the bus, not in it: it needs a robot to serve (the mock robot
of ``architecture.interfaces.mock_robot``) besides the bus's client and server.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

from forethought.architecture.bus.remote import RemoteRobot
from forethought.architecture.bus.server import RobotNode, serve_robot
from forethought.architecture.bus.session import Bus
from forethought.architecture.interfaces import ArmSpec, EmbodimentSpec, GripperSpec
from forethought.architecture.interfaces.mock_robot import MockRobot


def _embodiment() -> EmbodimentSpec:
    arm = ArmSpec(
        name="arm", model="bench", joints=tuple(f"j{i}" for i in range(1, 8)), tip_frame="tip",
        wrist_joint="wrist", lower=(-2.9,) * 7, upper=(2.9,) * 7, velocity_limits=(2.0,) * 7,
        effort_limits=(87.0,) * 7, home=(0.0, -0.4, 0.0, -2.3, 0.0, 1.9, 0.785))
    gripper = GripperSpec(
        name="hand", arm="arm", type="parallel", joints=("f1", "f2"), finger_links=("l", "r"),
        tactile_links=("l", "r"), max_width=0.08, min_width=0.0, max_force=40.0, max_speed=0.1)
    return EmbodimentSpec(name="bench", source="architecture/bench_bus.py", models=(),
                          arms=(arm,), grippers=(gripper,), roles={"primary": "arm"},
                          skills={}, capabilities=frozenset())


def _mock() -> MockRobot:
    return MockRobot(_embodiment())


def _time_steps(remote: RemoteRobot, n: int) -> dict[str, float]:
    for _ in range(min(50, n)):  # warm up: first queries declare routes, fill caches
        remote.step(None)
    seconds0, trips0 = remote.bus_seconds, remote.round_trips
    samples = []
    for _ in range(n):
        t0 = time.perf_counter()
        remote.step(None)
        samples.append(time.perf_counter() - t0)
    samples.sort()
    us = [s * 1e6 for s in samples]
    return {
        "n": n,
        "median_us": round(statistics.median(us), 1),
        "p99_us": round(us[min(n - 1, int(0.99 * n))], 1),
        "mean_us": round(statistics.fmean(us), 1),
        "bus_us_per_trip": round(
            1e6 * (remote.bus_seconds - seconds0) / (remote.round_trips - trips0), 1),
    }


def _in_process(n: int) -> dict[str, float]:
    with Bus() as bus, RobotNode(bus, _mock(), name="bench"):
        return _time_steps(RemoteRobot(bus, "bench"), n)


def _loopback_tcp(n: int) -> dict[str, float]:
    with (
        Bus(listen=["tcp/127.0.0.1:0"]) as node_bus,
        RobotNode(node_bus, _mock(), name="bench"),
        Bus(connect=node_bus.locators()) as client_bus,
    ):
        return _time_steps(RemoteRobot(client_bus, "bench"), n)


def _two_process(n: int) -> dict[str, float]:
    child = subprocess.Popen(
        [sys.executable, "-m", "forethought.architecture.bench_bus", "--serve"],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None
        (endpoint,) = json.loads(child.stdout.readline())
        with Bus(connect=[endpoint]) as bus:
            remote = RemoteRobot(bus, "bench", wait=10.0)
            result = _time_steps(remote, n)
            remote.shutdown_node()
        child.wait(timeout=10)
        return result
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


def measure_roundtrip(n: int = 500) -> dict[str, dict[str, float]]:
    """Measure and print the latency of ``n`` step round trips in each setting."""
    cases: dict[str, Callable[[int], dict[str, float]]] = {
        "in_process": _in_process,
        "loopback_tcp": _loopback_tcp,
        "two_process": _two_process,
    }
    results = {}
    for name, run in cases.items():
        results[name] = r = run(n)
        print(f"{name:13s} step round trip: median {r['median_us']:8.1f} us   "
              f"p99 {r['p99_us']:8.1f} us   mean {r['mean_us']:8.1f} us   (n={n})")
    return results


def _serve() -> None:
    serve_robot(_mock(), listen=["tcp/127.0.0.1:0"], name="bench",
                on_ready=lambda node: print(json.dumps(node.bus.locators()), flush=True))


if __name__ == "__main__":
    if sys.argv[1:] == ["--serve"]:
        _serve()
    else:
        measure_roundtrip(int(sys.argv[1]) if len(sys.argv) > 1 else 500)
