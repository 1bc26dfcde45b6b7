"""One driver per robot (issue 9, items 1 and 6): the claim, its token and step sequence,
the driver's checks of every step reply, the safe hold when the driver goes.

The fast tests drive a MockRobot through a RobotNode in this process, the driver and a
second session ("the other") on two buses linked over loopback TCP, as two processes
would be. The slow ones run real episodes against ``forethought sim``.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bus_support import RejectingRobot, make_mock, run_bounded

from forethought.architecture.bus import (
    Bus,
    Denied,
    RemoteRobot,
    StepMismatch,
    codec,
    robot_keys,
)
from forethought.architecture.bus.claim import Throttle, hold_command
from forethought.architecture.bus.server import RobotNode
from forethought.architecture.interfaces import ArmCommand, GripperCommand, RobotCommand
from forethought.architecture.interfaces.errors import BusError, RuntimeFault
from forethought.architecture.runner import history_since
from forethought.architecture.trace import read_trace

BOUND = 5.0  # s, hang guard
GONE_BOUND = 10.0  # s, hang guard for noticing a driver gone (about a lease or less)
KEYS = robot_keys("r")


@contextmanager
def three_buses() -> Iterator[tuple[Bus, Bus, Bus]]:
    """(node bus listening on loopback, the driver's bus, the other session's bus)."""
    node_bus = Bus(listen=["tcp/127.0.0.1:0"])
    driver_bus = Bus(connect=node_bus.locators())
    other = Bus(connect=node_bus.locators())
    try:
        yield node_bus, driver_bus, other
    finally:
        for b in (other, driver_bus, node_bus):
            assert run_bounded(b.close, BOUND)[0], "Bus.close hung"


def _same_commands(a: list[RobotCommand | None], b: list[RobotCommand | None]) -> bool:
    return len(a) == len(b) and all(repr(x) == repr(y) for x, y in zip(a, b, strict=True))


def _move(state: Any, arm: str, delta: float) -> RobotCommand:
    q = state.arms[arm].q.copy()
    q[0] += delta
    return RobotCommand(arms={arm: ArmCommand(q=q)})


def test_the_other_session_is_denied_everything_but_reads(
        caplog: pytest.LogCaptureFixture) -> None:
    robot = make_mock()
    twin = make_mock()  # driven by the driver's commands only: what the robot must match
    with three_buses() as (node_bus, driver_bus, other), \
            RobotNode(node_bus, RejectingRobot(robot), name="r") as node:
        sent: list[tuple[str, Any]] = []
        query = driver_bus.query

        def spy(key: str, obj: Any = None, **kw: Any) -> Any:  # what a sniffer would capture
            sent.append((key, obj))
            return query(key, obj, **kw)

        driver_bus.query = spy  # type: ignore[method-assign]
        driver = RemoteRobot(driver_bus, "r")
        assert node.driver == driver.driver == driver_bus.zid
        state = driver.step(RobotCommand(grippers={"left": GripperCommand(0.0, 0.05, 8.0)}), 3)
        twin.step(RobotCommand(grippers={"left": GripperCommand(0.0, 0.05, 8.0)}), 3)
        captured = [obj for key, obj in sent if key == KEYS.step]
        assert captured and captured[-1]["token"] and captured[-1]["seq"] == 1

        # What the other session tries, and the start of what it is told.
        attempts = {
            "bare step": (KEYS.step, {"command": None, "n": 1}),
            "valid small joint move": (KEYS.step, {"command": {"arms": {"left": {
                "q": _move(state, "left", 0.01).arms["left"].q.tolist()}}}, "n": 1}),
            "step with a guessed token": (KEYS.step, {"command": None, "n": 1,
                                                      "token": "0" * 32, "seq": 2}),
            "replay of a captured step": (KEYS.step, captured[-1]),
            "captured token, seq skipped ahead": (KEYS.step, {**captured[-1], "seq": 9}),
            "shutdown": (KEYS.shutdown, None),
            "shutdown with a guessed token": (KEYS.shutdown, {"token": "f" * 32}),
            "release": (KEYS.release, None),
            "claim": (KEYS.claim, {"driver": other.zid}),
        }
        told = {}
        for what, (key, obj) in attempts.items():
            with pytest.raises(Denied) as err:
                other.query(key, obj)
            told[what] = str(err.value)
        assert "is not claimed" not in " ".join(told.values())
        assert told["bare step"].startswith(f"{KEYS.step}: denied: robot 'r' is driven by "
                                            f"{driver.driver}; this step carries no claim token")
        assert "carries a wrong claim token" in told["step with a guessed token"]
        assert "step seq 1, expected 2: a replayed step is not applied" in \
            told["replay of a captured step"]
        assert "step seq 9, expected 2: a skipped step is not applied" in \
            told["captured token, seq skipped ahead"]
        assert "this shutdown carries no claim token" in told["shutdown"]
        assert f"is driven by {driver.driver} (claimed" in told["claim"]
        assert node.denied == len(attempts)
        # Reads stay open to everyone, and change nothing.
        for _ in range(20):
            assert other.query(KEYS.state)["time"] == state.time
            assert set(other.query(KEYS.observe)) == {"cube", "ghost"}
        assert other.query(KEYS.info)["robot"] == "r"

        # The driver goes on as if nothing happened; the robot saw its commands only.
        for command, n in ((_move(state, "right", -0.02), 2), (None, 4)):
            got = driver.step(command, n)
            want = twin.step(command, n)
            assert got.time == want.time
            assert np.array_equal(got.arms["right"].q, want.arms["right"].q)
        assert _same_commands(robot.commands, twin.commands)
        assert not node.shutdown_requested.is_set() and node.running
    denials = [r for r in caplog.records if "denied" in r.getMessage()]
    assert 1 <= len(denials) <= len(attempts)
    assert all(r.levelno == logging.WARNING for r in denials)


def test_a_flood_of_refusals_is_logged_a_few_lines_at_most(
        caplog: pytest.LogCaptureFixture) -> None:
    with Bus() as bus, RobotNode(bus, make_mock(), name="r") as node:
        RemoteRobot(bus, "r")
        caplog.clear()
        for _ in range(200):
            with pytest.raises(Denied):
                bus.query(KEYS.step, {"command": None, "n": 1})
        assert node.denied == 200
    lines = [r.getMessage() for r in caplog.records if "denied step" in r.getMessage()]
    assert 1 <= len(lines) <= Throttle().burst + 2, lines


def test_throttle_counts_what_it_leaves_out() -> None:
    t = Throttle(burst=2, interval=0.2)
    assert [t.allow(), t.allow(), t.allow(), t.allow()] == [0, 0, None, None]
    time.sleep(0.25)
    assert t.allow() == 2  # the next line says how many were left out
    with pytest.raises(ValueError, match="burst >= 1"):
        Throttle(burst=0)


def test_an_unclaimed_robot_takes_no_commands() -> None:
    with Bus() as bus, RobotNode(bus, make_mock(), name="r") as node:
        for key in (KEYS.step, KEYS.shutdown, KEYS.release):
            with pytest.raises(Denied, match=r"robot 'r' is not claimed: a driver claims it "
                                             r"first \(forethought/robot/r/claim\)"):
                bus.query(key, {"command": None, "n": 1})
        reader = RemoteRobot(bus, "r", claim=False)
        with pytest.raises(Denied, match="not claimed"):
            reader.step(None)
        assert reader.read_state().time == 0.0
        # A claim needs the driver's liveliness token: without it the node could not
        # notice the driver going.
        with pytest.raises(Denied, match=r"no liveliness token on forethought/robot/r/"
                                         r"driver/nobody within"):
            bus.query(KEYS.claim, {"driver": "nobody"}, timeout=5.0)
        assert node.driver is None


def test_the_driver_checks_every_step_reply() -> None:
    class SkippingRobot(RejectingRobot):
        """Advances one control period more than asked, from its third step on."""

        def step(self, command: RobotCommand | None, n: int = 1) -> Any:
            extra = 1 if self.inner.steps >= 2 else 0
            return self.inner.step(command, n + extra)

    with Bus() as bus, RobotNode(bus, SkippingRobot(make_mock()), name="r"):
        driver = RemoteRobot(bus, "r")
        driver.step(None, 2)
        driver.step(None, 1)
        dt = driver.control_dt
        with pytest.raises(StepMismatch) as err:
            driver.step(None, 2)
        assert str(err.value) == (
            f"robot node 'r': step seq 3 (n=2) moved the robot's clock from {3 * dt:.6f} s "
            f"to {6 * dt:.6f} s, expected {5 * dt:.6f} s (2 control period(s) of {dt:g} s): "
            "the robot was stepped by someone else, or did not advance as asked")
        assert isinstance(err.value, RuntimeFault)  # the executor records it as a fault

    class WrongSeqNode(RobotNode):
        def _on_step(self, request: Any) -> Any:
            reply = super()._on_step(request)
            return {**reply, "seq": reply["seq"] + 1}

    with Bus() as bus, WrongSeqNode(bus, make_mock(), name="r"):
        driver = RemoteRobot(bus, "r")
        with pytest.raises(StepMismatch, match=r"step reply carries seq 2, this driver sent "
                                               r"seq 1: a reply to another step"):
            driver.step(None)


def test_a_rejected_command_uses_up_its_seq_and_the_clock_check_goes_on() -> None:
    with Bus() as bus, RobotNode(bus, RejectingRobot(make_mock()), name="r"):
        driver = RemoteRobot(bus, "r")
        driver.step(None, 3)
        bad = RobotCommand(arms={"left": ArmCommand(q=np.array([0.0, np.nan, 0.0]))})
        with pytest.raises(Exception, match="not finite"):
            driver.step(bad)
        assert driver.step(None, 2).time == pytest.approx(5 * driver.control_dt)


def test_driver_gone_the_node_holds_and_can_be_claimed_again(
        caplog: pytest.LogCaptureFixture) -> None:
    robot = make_mock()
    caplog.set_level(logging.INFO, logger="forethought.bus.server")
    with three_buses() as (node_bus, driver_bus, other), \
            RobotNode(node_bus, robot, name="r") as node:
        telemetry = other.subscribe(KEYS.telemetry)
        driver = RemoteRobot(driver_bus, "r")
        state = driver.step(RobotCommand(
            arms={"left": ArmCommand(q=np.array([0.2, -0.1, 0.3]))},
            grippers={"right": GripperCommand(width=0.0, speed=0.05, force=12.0)}), 5)
        held_before = len(robot.commands)
        t0 = time.monotonic()
        driver_bus.close()  # the driver's session ends: its liveliness token vanishes
        # A successor claims as soon as the node lets it: never before the hold is done
        # (its clock check would fail on the hold's control period otherwise).
        successor = None
        while successor is None:
            assert time.monotonic() - t0 < GONE_BOUND, "the node never noticed its driver gone"
            try:
                successor = RemoteRobot(other, "r")
            except Denied as err:
                assert f"is driven by {driver.driver}" in str(err)
                time.sleep(0.005)
        assert node.driver == other.zid
        # One hold, stepped by the node: arms at their measured posture, no gripper
        # command (each keeps its own: the right one its 12 N grip).
        assert node.holds == 1 and len(robot.commands) == held_before + 1
        hold = robot.commands[-1]
        assert hold is not None and hold.grippers == {}
        for arm, s in state.arms.items():
            assert np.array_equal(hold.arms[arm].q, s.q) and hold.arms[arm].dq is None
        # Watchers see the driver's step and the node's hold (seq 0; published from
        # another thread, it may overtake the step's echo).
        seen = [telemetry.get(timeout=BOUND) for _ in range(2)]
        assert sorted(s[1]["seq"] for s in seen if s is not None) == [0, 1]
        gone = [r for r in caplog.records if "gone: holding" in r.getMessage()]
        assert len(gone) == 1 and gone[0].levelno == logging.WARNING
        assert gone[0].getMessage().startswith(f"robot 'r': driver {driver.driver} gone: "
                                               "holding arms 'left', 'right' at their posture")
        assert "gripper 'right' keeping its command (width" in gone[0].getMessage()
        # The successor's steps continue from the hold (its clock check holds).
        assert successor.step(None).time == pytest.approx(state.time + 2 * driver.control_dt)


def test_release_holds_and_a_claim_that_never_stepped_holds_nothing() -> None:
    robot = make_mock()
    with Bus() as bus, RobotNode(bus, robot, name="r") as node:
        first = RemoteRobot(bus, "r")
        first.close()  # released before any step: nothing to hold
        assert node.driver is None and node.holds == 0 and robot.commands == []
        second = RemoteRobot(bus, "r")
        second.step(None, 2)
        second.close()
        assert node.driver is None and node.holds == 1
        assert _same_commands(robot.commands[-1:], [hold_command(robot.read_state())])
        with pytest.raises(Denied, match="not claimed"):
            second.step(None)


def test_shutdown_needs_the_token() -> None:
    with Bus() as bus:
        node = RobotNode(bus, make_mock(), name="r").start()
        driver = RemoteRobot(bus, "r")
        driver.shutdown_node()
        assert node.shutdown_requested.is_set()
        assert node.stopped.wait(BOUND)
        assert not node.running


def test_an_interrupted_connected_episode_releases_the_robot_and_the_node_holds_it() -> None:
    """Ctrl-C or SIGTERM of ``run --connect`` end the episode (the executor records the
    fault); leaving ``remote_robot`` then releases the robot, and the node holds it."""
    from forethought.architecture.runner import load_all, remote_robot, robot_info

    loaded = load_all("pick_and_place", "panda")
    robot = make_mock()
    with Bus(listen=["tcp/127.0.0.1:0"]) as node_bus, \
            RobotNode(node_bus, robot, name="robot", info=robot_info(loaded, 4)) as node:
        with pytest.raises(KeyboardInterrupt), \
                remote_robot(loaded, 4, node_bus.locators()) as (_bus, remote):
            assert node.driver == remote.driver
            remote.step(None, 3)
            raise KeyboardInterrupt("SIGTERM")
        assert node.driver is None and node.holds == 1
        assert robot.commands[-1] is not None and robot.commands[-1].grippers == {}
        # and a refused node (another episode's) is left exactly as it was: never claimed
        with pytest.raises(Exception, match="this run expects 5"), \
                remote_robot(loaded, 5, node_bus.locators()):
            pass
        assert node.driver is None and node.holds == 1 and len(robot.commands) == 2


def test_denied_round_trips_as_its_own_kind() -> None:
    payload = codec.error_to_dict(Denied("robot 'r' is driven by abc"))
    assert payload == {"kind": "denied", "type": "Denied",
                       "message": "robot 'r' is driven by abc"}
    back = codec.error_from_payload(codec.dumps(payload), "k/step")
    assert type(back) is Denied and isinstance(back, BusError)
    assert str(back) == "k/step: denied: robot 'r' is driven by abc"


def test_claim_and_step_reply_payloads_are_read_strictly() -> None:
    state = make_mock().read_state()
    back, seq = codec.step_reply_from_dict(
        json.loads(codec.dumps(codec.step_reply_to_dict(state, 7))), "k")
    assert seq == 7 and back.time == state.time
    with pytest.raises(BusError, match=r"k: reply.seq: expected an integer"):
        codec.step_reply_from_dict(codec.state_to_dict(state), "k")
    assert codec.claim_from_dict(codec.claim_to_dict("t0k", "me", 1.5), "k") == ("t0k", "me", 1.5)
    with pytest.raises(BusError, match=r"k: claim.seq: expected 0"):
        codec.claim_from_dict({**codec.claim_to_dict("t", "me", 0.0), "seq": 3}, "k")
    with pytest.raises(BusError, match=r"k: claim.token: expected a non-empty string"):
        codec.claim_from_dict(codec.claim_to_dict("", "me", 0.0), "k")
    # token and seq split off a step request; odd ones read as absent (then denied)
    rest, token, seq = codec.claimed_request({"command": None, "n": 2, "token": "t", "seq": 4})
    assert (rest, token, seq) == ({"command": None, "n": 2}, "t", 4)
    for odd in ({"token": 5, "seq": True}, {"token": None, "seq": 0}, {"seq": 2**60}):
        assert codec.claimed_request(odd)[1:] == (None, None)
    assert codec.claimed_request([1, 2]) == ([1, 2], None, None)


@pytest.mark.parametrize(("request_", "expected"), [
    (None, 0), ({"since": 0}, 0), ({"since": 17}, 17)])
def test_history_since_reads_where_to_start(request_: Any, expected: int) -> None:
    assert history_since(request_, "k") == expected


@pytest.mark.parametrize(("request_", "message"), [
    ({"since": -1}, r"k: request.since: expected an integer >= 0"),
    ({"since": True}, r"request.since: expected an integer >= 0"),
    ({"since": 1, "n": 2}, r"k: request: expected none or \{\"since\": int >= 0\}"),
    ([1], r"request: expected none or"),
])
def test_history_since_refuses_anything_else(request_: Any, message: str) -> None:
    with pytest.raises(BusError, match=message):
        history_since(request_, "k")


# --------------------------------------------------------------------------- episodes


def _free_loopback_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def sim_process(*extra: str) -> Iterator[tuple[subprocess.Popen[str], str,
                                               queue.Queue[tuple[float, str]]]]:
    """``forethought sim`` on a free loopback port: (process, endpoint, its output lines,
    each with the monotonic time it was read)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "forethought", "sim", "--task", "pick_and_place",
         "--embodiment", "panda", "--listen", "tcp/127.0.0.1:0", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: queue.Queue[tuple[float, str]] = queue.Queue()

    def read() -> None:
        assert proc.stdout is not None
        with proc.stdout:
            for line in proc.stdout:
                lines.put((time.monotonic(), line))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        endpoint = None
        deadline = time.monotonic() + 60
        while endpoint is None and time.monotonic() < deadline:
            try:
                _, line = lines.get(timeout=1.0)
            except queue.Empty:
                assert proc.poll() is None, "the sim process died at start"
                continue
            m = re.search(r"listening on (tcp/127\.0\.0\.1:\d+)", line)
            endpoint = m.group(1) if m else None
        assert endpoint is not None, "the sim process did not report its endpoint"
        yield proc, endpoint, lines
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        reader.join(timeout=10)


def _drain(lines: queue.Queue[tuple[float, str]]) -> list[str]:
    out = []
    while True:
        try:
            out.append(lines.get_nowait()[1])
        except queue.Empty:
            return out


def _golden(stem: str) -> list[dict[str, Any]]:
    from test_golden_traces import GOLDEN

    return [json.loads(line) for line in (GOLDEN / f"{stem}.jsonl").read_text().splitlines()]


def _comparable_trace(path: Path) -> list[dict[str, Any]]:
    from test_golden_traces import _comparable

    return [json.loads(json.dumps(e)) for e in _comparable(read_trace(path).events)]


@pytest.mark.slow
def test_a_second_session_cannot_touch_a_connected_episode(tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    """One ``run --connect`` episode (about 15 s) attacked, read and joined late.

    A second session connected to the robot node tries steps, a valid small joint move,
    shutdowns, a release, a claim and the replay of a step the driver sent: each is
    denied. It reads ``state`` and ``observe`` 20 times. A watcher that joins mid-episode
    fetches the events so far. The trace is the clean run's (the golden trace of the same
    seed, which tests/test_golden_traces.py checks against a clean run).
    """
    from forethought.architecture.cli import main

    keys = robot_keys("robot")
    sent: list[tuple[str, str, Any]] = []  # (bus zid, key, payload): what a sniffer sees
    query = Bus.query

    def spy(self: Bus, key: str, obj: Any = None, **kw: Any) -> Any:
        sent.append((self.zid, key, obj))
        return query(self, key, obj, **kw)

    monkeypatch.setattr(Bus, "query", spy)
    feed = f"tcp/127.0.0.1:{_free_loopback_port()}"
    trace = tmp_path / "t.jsonl"
    result: dict[str, int] = {}
    with sim_process() as (_proc, endpoint, lines), Bus(connect=[endpoint]) as other:
        telemetry = other.subscribe(keys.telemetry)

        def run() -> None:
            result["code"] = main(["run", "pick_and_place", "--embodiment", "panda",
                                   "--connect", endpoint, "--listen", feed,
                                   "--trace", str(trace), "--quiet"])

        driver = threading.Thread(target=run, daemon=True)
        driver.start()
        # Under way: the robot has moved for a while, and the driver's steps were seen.
        deadline = time.monotonic() + 120
        while True:
            assert driver.is_alive() and time.monotonic() < deadline, "no episode under way"
            got = telemetry.get(timeout=1.0)
            if got is not None and got[1]["time"] > 0.5:
                break
        captured = [obj for zid, key, obj in sent if key == keys.step and zid != other.zid]
        assert captured and "token" in captured[-1]
        state = other.query(keys.state)
        (arm,) = state["arms"]
        q = state["arms"][arm]["q"]
        attempts = {
            "step": (keys.step, {"command": None, "n": 5}),
            "valid small joint move": (keys.step, {"command": {"arms": {arm: {
                "q": [q[0] + 0.002, *q[1:]]}}}, "n": 1}),
            "shutdown": (keys.shutdown, None),
            "release": (keys.release, None),
            "claim": (keys.claim, {"driver": other.zid}),
            "replay of a captured step": (keys.step, captured[-1]),
        }
        for what, (key, obj) in attempts.items():
            for _ in range(5 if what != "claim" else 1):
                with pytest.raises(Denied):
                    other.query(key, obj, timeout=5.0)
        for _ in range(20):  # reads never change the world
            assert set(other.query(keys.observe, timeout=5.0)) == {"cube"}
            assert other.query(keys.state, timeout=5.0)["time"] > 0.5

        # A late joiner: events from now on, and the ones before from the history.
        with Bus(connect=[feed]) as watcher:
            live = watcher.subscribe("forethought/episode/*/events")
            first = live.get(timeout=30.0)
            assert first is not None, "no live event reached the late joiner"
            events_key, event = first
            history = watcher.query(events_key.removesuffix("/events") + "/history",
                                    timeout=5.0)
            assert history[0]["event"] == "episode_start"
            assert [e["seq"] for e in history] == list(range(len(history)))
            assert history[event["seq"]] == event  # the live one is in the history
            rest = watcher.query(events_key.removesuffix("/events") + "/history",
                                 {"since": len(history)}, timeout=5.0)
            assert all(e["seq"] >= len(history) for e in rest)
        driver.join(timeout=180)
        assert not driver.is_alive(), "the episode did not end"
        log = "".join(_drain(lines))
    assert result["code"] == 0
    assert _comparable_trace(trace) == _golden("pick_and_place-panda-nominal-seed0")
    written = read_trace(trace).events
    assert history == written[:len(history)]
    denied = [line for line in log.splitlines() if "denied" in line]
    assert denied[0].startswith("robot 'robot': denied step: robot 'robot' is driven by ")
    assert len(denied) < 26, denied  # 26 refusals, a few log lines (throttled)


@pytest.mark.slow
def test_a_killed_driver_leaves_the_robot_held_and_claimable(tmp_path: Path) -> None:
    """kill -9 of ``run --connect`` mid-episode (about 10 s): the node holds and says so,
    and a new driver can claim the robot."""
    trace = tmp_path / "t.jsonl"
    with sim_process() as (_proc, endpoint, lines):
        run = subprocess.Popen(
            [sys.executable, "-m", "forethought", "run", "pick_and_place", "--embodiment",
             "panda", "--connect", endpoint, "--trace", str(trace), "--quiet"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 120
            # Mid-episode, with the cube in the hand: the grasp has been acted.
            grasped = re.compile(rb'"event":"outcome","seq":\d+,"path":"pick/grasp"')
            while not (trace.exists() and grasped.search(trace.read_bytes())):
                assert run.poll() is None, "the run ended before it could be killed"
                assert time.monotonic() < deadline, "the episode never grasped"
                time.sleep(0.05)
            killed = time.monotonic()
            run.send_signal(signal.SIGKILL)
        finally:
            if run.poll() is None:
                run.kill()
            run.wait(timeout=10)
        held = None
        while held is None:
            try:
                at, line = lines.get(timeout=GONE_BOUND)
            except queue.Empty:
                pytest.fail(f"the node never logged the safe hold; it said {_drain(lines)}")
            if " gone: holding " in line:
                held = at - killed, line
        after, line = held
        print(f"safe hold logged {after:.3f} s after kill -9: {line.strip()}")
        assert after < GONE_BOUND  # a hang guard; the figure (issue 9 asks for 2 s) is printed
        m = re.match(r"robot 'robot': driver [0-9a-f]+ gone: holding arm 'arm' at its "
                     r"posture, gripper 'arm' keeping its command \(width (\S+) m, effort "
                     r"(\S+) N\); claimable again$", line.strip())
        assert m, line
        width, effort = float(m.group(1)), float(m.group(2))
        assert 0.01 < width < 0.07 and effort > 1.0, line  # it still grips the cube
        with Bus(connect=[endpoint]) as bus:
            successor = RemoteRobot(bus, "robot")
            assert successor.claimed
            assert successor.step(None).time > 0.0
            successor.close()
    assert read_trace(trace).truncated  # the killed run could not end its trace
