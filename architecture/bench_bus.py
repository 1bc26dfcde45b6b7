"""Step round-trip latency of the bus, and the node under hostile input (benchmarks, not tests).

Run ``python -m forethought.architecture.bench_bus [N]``, or with
``--hostile [--sim] [--rx-max BYTES] [N]`` for the bounded-input figures of
issue 9 (see :func:`measure_hostile`). It drives a MockRobot (a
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
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from forethought.architecture.bus import codec
from forethought.architecture.bus.config import RX_MAX_MESSAGE
from forethought.architecture.bus.keys import robot_keys
from forethought.architecture.bus.remote import RemoteRobot
from forethought.architecture.bus.server import RobotNode, serve_robot
from forethought.architecture.bus.session import Bus, Service
from forethought.architecture.interfaces import (
    ArmCommand,
    ArmSpec,
    EmbodimentSpec,
    GripperCommand,
    GripperSpec,
    RobotCommand,
)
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


# --------------------------------------------------------------------------- hostile input

#: What an attacker sends to the step key: (label, payload, repetitions).
def _hostile_requests() -> list[tuple[str, bytes, int]]:
    deep = 30_000  # as deep as fits under the size cap
    return [
        ("100 MB payload", b"[" * (100 * 1024 * 1024), 3),
        ("n = 10000", b'{"command": null, "n": 10000}', 20),
        ("400-digit integer", b'{"command": null, "n": ' + b"9" * 400 + b"}", 20),
        ("5000-digit integer", b'{"command": {"arms": {"arm": {"q": [' + b"9" * 5000 + b"]}}}}",
         20),
        ("30000-deep nesting", b"[" * deep + b"]" * deep, 20),
        ("100000-deep nesting", b"[" * 100_000 + b"]" * 100_000, 20),
        ("duplicate keys", b'{"command": null, "command": null}', 20),
        ("not JSON", b'{"command": nul', 20),
    ]


#: How long the driver steps while the attacker floods, s: several 100 MB transfers.
FLOOD_SECONDS = 5.0
#: How long the attacker waits for each reply, s (a 100 MB transfer takes about 0.5 s here).
ATTACK_TIMEOUT = 5.0


def _rss_kib(pid: int) -> dict[str, int]:
    """VmRSS and VmHWM (peak) of process ``pid`` in KiB, from /proc (Linux)."""
    out = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("VmRSS", "VmHWM"):
            out[key] = int(value.split()[0])
    return out


def _reset_peak(pid: int) -> bool:
    try:  # "5" resets VmHWM to the current RSS (Linux >= 4.0, own processes)
        Path(f"/proc/{pid}/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def _legit_sizes() -> dict[str, int]:
    """Bytes of the largest legitimate requests: a step for two 7-joint arms and grippers."""
    arm = ArmCommand(q=np.full(7, -1.2345678901234567), dq=np.full(7, 0.123456789012345))
    grip = GripperCommand(width=0.0123456789, speed=0.05, force=20.0)
    command = RobotCommand(arms={"left": arm, "right": arm}, grippers={"left": grip, "right": grip})
    return {"step_request_two_arms": len(codec.dumps(codec.step_request_to_dict(command, 1))),
            "step_request_hold": len(codec.dumps(codec.step_request_to_dict(None, 1)))}


def _driver_steps(remote: RemoteRobot, n: int, seconds: float = 0.0) -> dict[str, float]:
    """``n`` steps, or more until ``seconds`` have passed: latency figures (ms), and how
    many times the clock did not advance by exactly one period."""
    dt = remote.control_dt
    t_prev = remote.read_state().time
    samples: list[float] = []
    skipped = 0
    end = time.monotonic() + seconds
    while len(samples) < n or time.monotonic() < end:
        t0 = time.perf_counter()
        t = remote.step(None).time
        samples.append((time.perf_counter() - t0) * 1e3)
        skipped += abs(t - t_prev - dt) > 1e-9
        t_prev = t
    samples.sort()
    n = len(samples)
    return {"n": n, "median_ms": round(statistics.median(samples), 3),
            "p99_ms": round(samples[min(n - 1, int(0.99 * n))], 3),
            "max_ms": round(samples[-1], 3), "clock_errors": skipped}


def _attack(endpoint: str) -> None:
    """Child process: time each hostile request, then flood while stdin says so.

    Prints one JSON line of rejection times (ms, as this client sees them:
    for 100 MB mostly the transfer), then on the line ``flood`` sends all
    kinds round robin until the line ``stop``, and prints how many it sent.
    """
    key = robot_keys("bench").step
    with Bus(connect=[endpoint]) as bus:
        deadline = time.monotonic() + 10.0
        while not bus.alive_tokens(robot_keys("bench").alive):
            if time.monotonic() > deadline:
                raise RuntimeError(f"no robot node at {endpoint}")
        rejections: dict[str, dict[str, Any]] = {}
        for label, payload, reps in _hostile_requests():
            times = []
            for _ in range(reps):
                t0 = time.perf_counter()
                ok, reply = bus.query_bytes(key, payload, timeout=ATTACK_TIMEOUT)
                times.append((time.perf_counter() - t0) * 1e3)
                # zenoh's rx cap (--rx-max) drops the message unanswered: the query times out
                kind = "accepted" if ok else "dropped" if reply == b"Timeout" else \
                    json.loads(reply).get("kind")
                # "denied": the attacker holds no claim, so a step that parses is refused
                # before its fields are read (n = 10000); the node's driver's n: test_bus_limits
                if kind not in ("bus", "denied", "dropped"):
                    raise RuntimeError(f"{label}: expected a refusal, got {reply[:200]!r}")
            rejections[label] = {"median_ms": round(statistics.median(times), 2),
                                 "max_ms": round(max(times), 2), "reply": kind}
        print(json.dumps(rejections), flush=True)
        if sys.stdin.readline().strip() != "flood":
            return
        stop = threading.Event()

        def wait_for_stop() -> None:
            sys.stdin.readline()
            stop.set()

        threading.Thread(target=wait_for_stop, daemon=True).start()
        sent = 0
        kinds = _hostile_requests()
        while not stop.is_set():
            _label, payload, _reps = kinds[sent % len(kinds)]
            # a short wait: where zenoh drops the 100 MB message (--rx-max) nobody replies
            bus.query_bytes(key, payload, timeout=1.0)
            sent += 1
        print(json.dumps({"sent": sent}), flush=True)


def measure_hostile(steps: int = 300, rx_max: int | None = None,
                    sim: bool = False) -> dict[str, object]:
    """Hostile requests against a robot node, three processes over tcp/127.0.0.1.

    The node (a MockRobot) and the attacker each run in a child process; this
    process is the driver. Prints and returns: the size of legitimate
    requests; per kind of hostile request, the time from sending it to its
    ``bus`` error reply as the attacker sees it, and the node's own longest
    refusal in its zenoh callback; the driver's step latency alone and while
    the attacker floods the node with all the kinds round robin, and whether
    its clock advanced one period per step; the node's resident memory idle,
    after the flood and at its peak (VmHWM, reset after warm-up where Linux
    allows). ``sim`` serves the simulated panda of ``forethought sim`` instead
    of the MockRobot. ``rx_max`` (bytes) also sets zenoh's
    ``transport/link/rx/max_message_size`` in the node, to show what that
    transport-level cap (not set by ``make_config``) adds.
    """
    serve = [sys.executable, "-m", "forethought.architecture.bench_bus", "--serve"]
    if rx_max is not None:
        serve += ["--rx-max", str(rx_max)]
    if sim:
        serve += ["--sim"]
    node = subprocess.Popen(serve, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    attacker: subprocess.Popen[str] | None = None
    results: dict[str, object] = {"legit_bytes": _legit_sizes(), "rx_max": rx_max,
                                  "robot": "simulated panda" if sim else "MockRobot"}
    try:
        assert node.stdout is not None
        (endpoint,) = json.loads(node.stdout.readline())
        with Bus(connect=[endpoint]) as driver_bus:
            remote = RemoteRobot(driver_bus, "bench", wait=10.0)
            for _ in range(200):
                remote.step(None)
            time.sleep(0.5)
            peak_reset = _reset_peak(node.pid)
            idle = _rss_kib(node.pid)["VmRSS"]
            results["driver_clean"] = _driver_steps(remote, steps)
            attacker = subprocess.Popen(
                [sys.executable, "-m", "forethought.architecture.bench_bus", "--attack",
                 endpoint], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
            assert attacker.stdin is not None and attacker.stdout is not None
            results["rejections"] = json.loads(attacker.stdout.readline())
            attacker.stdin.write("flood\n")
            attacker.stdin.flush()
            time.sleep(0.2)
            results["driver_flooded"] = _driver_steps(remote, steps, FLOOD_SECONDS)
            attacker.stdin.write("stop\n")
            attacker.stdin.flush()
            results["flood_requests"] = json.loads(attacker.stdout.readline())["sent"]
            attacker.wait(timeout=60)
            mem = _rss_kib(node.pid)
            results["rss_kib"] = {"idle": idle, "after": mem["VmRSS"],
                                  "peak": mem["VmHWM"] if peak_reset else None}
            remote.shutdown_node()
        results["node"] = json.loads(node.stdout.readline())
        node.wait(timeout=10)
    finally:
        for child in (attacker, node):
            if child is not None and child.poll() is None:
                child.kill()
                child.wait()
    _print_hostile(results)
    return results


def _print_hostile(results: dict[str, Any]) -> None:
    print(f"node serving the {results['robot']}; "
          f"legitimate requests (bytes): {results['legit_bytes']}; "
          f"cap {codec.MAX_REQUEST_BYTES} bytes; zenoh rx max_message_size "
          f"{results['rx_max'] or f'forethought default ({RX_MAX_MESSAGE} bytes)'}")
    for label, r in results["rejections"].items():
        print(f"  rejected {label:22s} median {r['median_ms']:8.2f} ms   max {r['max_ms']:8.2f} ms"
              f"   (attacker's view; reply: {r['reply']})")
    step = results["node"]["step"]
    print(f"node, step key: {step['oversized']} refused oversized in the callback, longest "
          f"{step['refusal_max_ms']:.3f} ms; {step['busy']} refused busy")
    for name in ("driver_clean", "driver_flooded"):
        d = results[name]
        print(f"{name:14s} step: median {d['median_ms']:.3f} ms  p99 {d['p99_ms']:.3f} ms  "
              f"max {d['max_ms']:.3f} ms  clock errors {d['clock_errors']} (n={d['n']})")
    rss = results["rss_kib"]
    peak = "n/a" if rss["peak"] is None else f"{rss['peak'] / 1024:.1f} MiB"
    print(f"flood: {results['flood_requests']} hostile requests during the flooded steps")
    print(f"node RSS: idle {rss['idle'] / 1024:.1f} MiB, after {rss['after'] / 1024:.1f} MiB, "
          f"peak {peak}")


def _simulated_panda() -> Any:
    """The reality ``forethought sim --task pick_and_place --embodiment panda`` serves."""
    from forethought.architecture.runner import load_all, reality_rng
    from forethought.simulator.reality import build_reality

    loaded = load_all("pick_and_place", "panda", "nominal")
    return build_reality(loaded.embodiment, loaded.task.scene, loaded.scenario, reality_rng(0))


def _serve(rx_max: int | None = None, sim: bool = False) -> None:
    if rx_max is not None:  # another zenoh transport cap than make_config's RX_MAX_MESSAGE
        from forethought.architecture.bus import session

        plain = session.make_config

        def capped(*args: Any, **kwargs: Any) -> Any:
            config = plain(*args, **kwargs)
            config.insert_json5("transport/link/rx/max_message_size", str(rx_max))
            return config

        session.make_config = capped
    services: list[Service] = []

    def ready(node: RobotNode) -> None:
        services.extend(node._services)  # kept to read their counters after the node stops
        print(json.dumps(node.bus.locators()), flush=True)

    robot = _simulated_panda() if sim else _mock()
    serve_robot(robot, listen=["tcp/127.0.0.1:0"], name="bench", on_ready=ready)
    stats = {s.key.rsplit("/", 1)[-1]: {**s.refused, "refusal_max_ms": 1e3 * s.refusal_max_s}
             for s in services}
    print(json.dumps(stats), flush=True)


if __name__ == "__main__":
    rx = int(sys.argv[sys.argv.index("--rx-max") + 1]) if "--rx-max" in sys.argv else None
    if sys.argv[1:2] == ["--serve"]:
        _serve(rx, sim="--sim" in sys.argv)
    elif sys.argv[1:2] == ["--attack"]:
        _attack(sys.argv[2])
    elif sys.argv[1:2] == ["--hostile"]:
        steps = [a for a in sys.argv[2:] if a.isdigit() and a != str(rx)]
        measure_hostile(int(steps[0]) if steps else 300, rx, sim="--sim" in sys.argv)
    else:
        measure_roundtrip(int(sys.argv[1]) if len(sys.argv) > 1 else 500)
