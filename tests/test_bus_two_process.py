"""The robot node in a second process: drive it over loopback TCP, then lose it.

The node process is tests/bus_support.py run as a script; it listens on
``tcp/127.0.0.1:0`` and prints the endpoint zenoh actually bound, so no
fixed port is ever used.
"""

from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from bus_support import assert_states_equal, make_mock, run_bounded, start_call

from forethought.architecture.bus import Bus, RemoteRobot
from forethought.architecture.interfaces import ArmCommand, GripperCommand, RobotCommand
from forethought.architecture.interfaces.errors import BusError, CommandRejected

HELPER = Path(__file__).with_name("bus_support.py")
START_BOUND = 20.0  # s, for the child to import numpy/zenoh and come up (shared CI cores)
GONE_BOUND = 10.0  # s, hang guard: a lost node is reported in about a second (lease 1 s);
#   how fast is measured by architecture/bench_bus.py, not asserted here


def _read_lines(stream, lines: queue.Queue[str]) -> None:
    # The reader owns stdout and closes it when the process ends (no unclosed file).
    with stream:
        for line in stream:
            lines.put(line)


@contextmanager
def node_process(*args: str) -> Iterator[tuple[subprocess.Popen[str], str, queue.Queue[str]]]:
    """Start a node process; yield (process, endpoint it listens on, its stdout lines)."""
    proc = subprocess.Popen(
        [sys.executable, str(HELPER), "--listen", "tcp/127.0.0.1:0", "--name", "remote", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=HELPER.parent)
    lines: queue.Queue[str] = queue.Queue()
    reader = threading.Thread(target=_read_lines, args=(proc.stdout, lines), daemon=True)
    reader.start()
    try:
        try:
            first = lines.get(timeout=START_BOUND)
        except queue.Empty:
            proc.kill()
            pytest.fail(f"node process did not come up: {proc.communicate(timeout=5)[1]}")
        (endpoint,) = json.loads(first)
        assert endpoint.startswith("tcp/127.0.0.1:")
        yield proc, endpoint, lines
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        reader.join(timeout=10)
        if proc.stderr is not None:
            proc.stderr.close()


@contextmanager
def client(endpoint: str) -> Iterator[Bus]:
    bus = Bus(connect=[endpoint])
    try:
        yield bus
    finally:
        assert run_bounded(bus.close, 5.0)[0], "Bus.close hung"


def test_drive_then_sigkill_is_noticed() -> None:
    with node_process() as (proc, endpoint, _), client(endpoint) as bus:
        remote = RemoteRobot(bus, "remote")
        direct = make_mock()
        assert remote.control_dt == direct.control_dt
        commands = [
            (RobotCommand(arms={"left": ArmCommand(q=np.array([0.3, 0.1, -0.2]))}), 1),
            (RobotCommand(grippers={"left": GripperCommand(0.0, 0.08, 9.0)}), 10),
            (None, 2),
        ]
        for command, n in commands:
            assert_states_equal(remote.step(command, n), direct.step(command, n))
        assert remote.observe_objects() == direct.observe_objects()
        with pytest.raises(CommandRejected, match="not finite"):
            remote.step(RobotCommand(arms={"right": ArmCommand(q=np.full(3, np.inf))}))
        assert_states_equal(remote.read_state(), direct.read_state())

        proc.send_signal(signal.SIGKILL)
        finished, _, error = run_bounded(lambda: remote.step(None), GONE_BOUND)
        assert finished, "the call after SIGKILL hung"
        assert isinstance(error, BusError)
        assert "robot node 'remote' is gone" in str(error)


def test_sigkill_during_a_step_ends_the_call() -> None:
    with node_process("--step-delay", "30") as (proc, endpoint, lines), client(endpoint) as bus:
        remote = RemoteRobot(bus, "remote", timeout=30.0)
        caller, out = start_call(lambda: remote.step(None))
        assert json.loads(lines.get(timeout=START_BOUND)) == {"stepping": True}
        assert caller.is_alive()  # the node's robot is asleep inside this step
        proc.send_signal(signal.SIGKILL)
        caller.join(GONE_BOUND)
        assert not caller.is_alive(), "a step in progress hung after SIGKILL"
        assert isinstance(out.get("error"), BusError)
        assert "robot node 'remote' is gone" in str(out["error"])


def test_sigterm_stops_the_node_cleanly() -> None:
    with node_process() as (proc, endpoint, lines), client(endpoint) as bus:
        remote = RemoteRobot(bus, "remote")
        remote.step(None, 3)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
        assert json.loads(lines.get(timeout=5)) == {"stopped": "SIGTERM"}
        with pytest.raises(BusError, match="robot node 'remote' is gone"):
            remote.read_state()
