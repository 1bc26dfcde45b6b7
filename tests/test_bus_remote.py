"""The robot node and the remote robot in one process: one bus, or two connected over TCP."""

from __future__ import annotations

import math
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
from bus_support import (
    RejectingRobot,
    SlowRobot,
    assert_states_equal,
    make_mock,
    run_bounded,
    start_call,
)

from forethought.architecture.bus import Bus, RemoteRobot, episode_events, robot_keys
from forethought.architecture.bus.server import RobotNode, serve_robot
from forethought.architecture.interfaces import ArmCommand, GripperCommand, RobotCommand
from forethought.architecture.interfaces.errors import (
    BusError,
    CommandRejected,
    InputError,
    RuntimeFault,
)

BOUND = 5.0  # s, hang guard for calls that should return promptly


def _commands() -> list[tuple[RobotCommand | None, int]]:
    """A short scripted sequence: joint targets, gripper closing on the object, holds."""
    return [
        (RobotCommand(arms={"left": ArmCommand(q=np.array([0.2, -0.1, 0.35]))}), 1),
        (RobotCommand(grippers={"right": GripperCommand(width=0.0, speed=0.05, force=12.0)}), 4),
        (None, 3),
        (RobotCommand(arms={"right": ArmCommand(q=np.array([0.0, 0.3, -0.2]),
                                                 dq=np.array([0.1, 0.0, -0.1]))},
                      grippers={"left": GripperCommand(width=0.02, speed=0.1, force=5.0)}), 2),
        (None, 40),
    ]


@pytest.fixture
def bus() -> Iterator[Bus]:
    b = Bus(close_timeout=2.0)
    yield b
    finished, _, _ = run_bounded(b.close, BOUND)
    assert finished, "Bus.close did not return"


@contextmanager
def linked_buses() -> Iterator[tuple[Bus, Bus]]:
    """A node bus listening on a free loopback port and a client bus connected to it."""
    node_bus = Bus(listen=["tcp/127.0.0.1:0"])
    client_bus = Bus(connect=node_bus.locators())
    try:
        yield node_bus, client_bus
    finally:
        for b in (client_bus, node_bus):
            assert run_bounded(b.close, BOUND)[0], "Bus.close hung"


@pytest.fixture(params=["one session", "two sessions over tcp"])
def buses(request: pytest.FixtureRequest) -> Iterator[tuple[Bus, Bus]]:
    """(node bus, client bus): the same session, or two sessions linked via loopback TCP."""
    if request.param == "one session":
        b = Bus()
        yield b, b
        assert run_bounded(b.close, BOUND)[0], "Bus.close hung"
    else:
        with linked_buses() as pair:
            yield pair


def test_default_bus_listens_nowhere(bus: Bus) -> None:
    assert bus.locators() == []
    assert bus.peers() == []


def test_port_zero_reports_the_port_actually_bound() -> None:
    with Bus(listen=["tcp/127.0.0.1:0"]) as b:
        (locator,) = b.locators()
    host, port = locator.removeprefix("tcp/").rsplit(":", 1)
    assert host == "127.0.0.1" and int(port) > 0


def test_remote_robot_equals_driving_the_robot_directly(buses: tuple[Bus, Bus]) -> None:
    node_bus, client_bus = buses
    direct, served = make_mock(), make_mock()
    with RobotNode(node_bus, served, name="twin", info={"scenario": "nominal"}):
        remote = RemoteRobot(client_bus, "twin")
        assert remote.control_dt == direct.control_dt
        assert remote.info["embodiment"] == "toy2"
        assert remote.info["arms"] == ["left", "right"]
        assert remote.info["scenario"] == "nominal"
        assert_states_equal(remote.read_state(), direct.read_state())
        for command, n in _commands():
            assert_states_equal(remote.step(command, n), direct.step(command, n))
        assert_states_equal(remote.read_state(), direct.read_state())
        assert remote.observe_objects() == direct.observe_objects()
        # the robot behind the node saw the same commands, decoded faithfully
        assert len(served.commands) == len(direct.commands) == len(_commands())
        # info, claim, states, steps, observe
        assert remote.round_trips == 1 + 1 + 2 + len(_commands()) + 1
        assert remote.bus_seconds > 0.0
        remote.close()


def test_rejected_command_surfaces_and_node_keeps_serving(buses: tuple[Bus, Bus]) -> None:
    node_bus, client_bus = buses
    robot = RejectingRobot(make_mock())
    with RobotNode(node_bus, robot, name="r"):
        remote = RemoteRobot(client_bus, "r")
        bad = RobotCommand(arms={"left": ArmCommand(q=np.array([0.0, math.nan, 0.0]))})
        with pytest.raises(CommandRejected) as err:
            remote.step(bad)
        assert str(err.value) == "arm 'left': joint 1 target nan is not finite"
        t0 = remote.read_state().time
        state = remote.step(RobotCommand(arms={"left": ArmCommand(q=np.zeros(3))}), 2)
        assert state.time == pytest.approx(t0 + 2 * robot.control_dt)
        assert np.array_equal(state.arms["left"].q, np.zeros(3))


def test_robot_faults_keep_their_kind(bus: Bus) -> None:
    with RobotNode(bus, make_mock(fail_after=1, fault=RuntimeFault("gripper motor stalled")),
                   name="f"):
        remote = RemoteRobot(bus, "f")
        remote.step(None)
        with pytest.raises(RuntimeFault, match=r"^gripper motor stalled$"):
            remote.step(None)
    with RobotNode(bus, make_mock(fail_after=0), name="g"):
        remote = RemoteRobot(bus, "g")
        with pytest.raises(BusError, match=r"RuntimeError\): scripted fault"):
            remote.step(None)
        assert remote.read_state().time == 0.0  # still serving


def test_plain_client_with_a_bad_request_gets_a_precise_error(bus: Bus) -> None:
    keys = robot_keys("p")
    with RobotNode(bus, make_mock(), name="p"):
        # A plain client drives as RemoteRobot does: its liveliness token, then the claim.
        bus.declare_token(keys.driver("plain"))
        token = bus.query(keys.claim, {"driver": "plain"})["token"]
        with pytest.raises(BusError, match=r"unknown field 'comand' \(did you mean 'command'"):
            bus.query(keys.step, {"comand": None, "n": 1, "token": token, "seq": 1})
        with pytest.raises(BusError, match=r"request.n: expected an integer from 1 to 60 "):
            bus.query(keys.step, {"command": None, "n": 0, "token": token, "seq": 2})
        reply = bus.query(keys.step, {"command": {"grippers": {"left": {
            "width": 0.0, "speed": 0.1, "force": 3.0}}}, "n": 1, "token": token, "seq": 3})
        assert reply["grippers"]["left"]["width"] < 0.08
        assert reply["seq"] == 3  # a malformed step uses up its number too


def test_node_stopped_next_call_raises(buses: tuple[Bus, Bus]) -> None:
    node_bus, client_bus = buses
    node = RobotNode(node_bus, make_mock(), name="s").start()
    remote = RemoteRobot(client_bus, "s")
    remote.step(None)
    node.stop()
    finished, _, error = run_bounded(lambda: remote.step(None), BOUND)
    assert finished, "step after the node stopped hung"
    assert isinstance(error, BusError) and "robot node 's' is gone" in str(error)
    assert not remote.alive
    # and it stays gone, even if a node of that name comes back: a new robot
    with RobotNode(node_bus, make_mock(), name="s"), pytest.raises(BusError, match="is gone"):
        remote.read_state()


def test_node_session_closed_during_a_step() -> None:
    with linked_buses() as (node_bus, client_bus):
        _close_node_session_during_a_step(node_bus, client_bus)


def _close_node_session_during_a_step(node_bus: Bus, client_bus: Bus) -> None:
    robot = SlowRobot(make_mock(), delay=10.0)
    RobotNode(node_bus, robot, name="slow").start()
    remote = RemoteRobot(client_bus, "slow", timeout=10.0)
    node_bus.close_timeout = 0.3  # its worker is stuck in the robot; don't wait long for it
    caller, result = start_call(lambda: remote.step(None))
    assert robot.entered.wait(BOUND)
    assert run_bounded(node_bus.close, BOUND)[0]
    caller.join(BOUND)
    robot.release.set()
    assert not caller.is_alive(), "a step in progress hung after the node went away"
    assert isinstance(result.get("error"), BusError)
    assert "robot node 'slow' is gone" in str(result["error"])


def test_no_node_is_reported_not_waited_for(bus: Bus) -> None:
    finished, _, error = run_bounded(
        lambda: RemoteRobot(bus, "nobody", wait=0.2), BOUND)
    assert finished
    assert isinstance(error, BusError)
    assert "robot node 'nobody' not found" in str(error)
    assert "forethought/robot/nobody/alive" in str(error)


def test_second_node_with_the_same_name_is_refused(buses: tuple[Bus, Bus]) -> None:
    first_bus, second_bus = buses
    with RobotNode(first_bus, make_mock(), name="dup"):
        remote = RemoteRobot(second_bus, "dup")  # waits until the first node's token is seen
        second = RobotNode(second_bus, make_mock(), name="dup")
        with pytest.raises(BusError, match="a robot node named 'dup' is already serving"):
            second.start()
        assert not second.running
        remote.step(None)  # the first one still serves


def test_query_timeout_is_a_bus_error(bus: Bus) -> None:
    robot = SlowRobot(make_mock(), delay=10.0)
    with RobotNode(bus, robot, name="lag"):
        remote = RemoteRobot(bus, "lag", timeout=0.2)
        finished, _, error = run_bounded(lambda: remote.step(None), BOUND)
        robot.release.set()
    assert finished
    assert isinstance(error, BusError)
    limit = 0.2 + robot.control_dt  # a step of n periods may take n * control_dt more
    assert str(error) == f"forethought/robot/lag/step: no reply within {limit:g} s"


def test_telemetry_follows_every_step(bus: Bus) -> None:
    keys = robot_keys("t")
    sub = bus.subscribe(keys.telemetry)
    with RobotNode(bus, make_mock(), name="t"):
        remote = RemoteRobot(bus, "t")
        times = [remote.step(None, n).time for n in (1, 2, 3)]
        remote.read_state()  # not a step: no telemetry
        got = [sub.get(timeout=BOUND) for _ in times]
    assert [key for key, _ in got] == [keys.telemetry] * 3  # type: ignore[misc]
    assert [state["time"] for _, state in got] == times  # type: ignore[misc]
    assert [state["seq"] for _, state in got] == [1, 2, 3]  # type: ignore[misc]
    assert sub.get(timeout=0.05) is None


def test_shutdown_query_stops_run_forever(bus: Bus) -> None:
    node = RobotNode(bus, make_mock(), name="sd")
    out: dict[str, str] = {}
    runner = threading.Thread(target=lambda: out.update(reason=node.run_forever()), daemon=True)
    runner.start()
    remote = RemoteRobot(bus, "sd")
    remote.shutdown_node()
    runner.join(BOUND)
    assert not runner.is_alive()
    assert out["reason"] == "shutdown query"
    assert not node.running
    assert bus.alive_tokens(robot_keys("sd").alive) == []


def test_serve_robot_serves_until_stopped() -> None:
    stop = threading.Event()
    ready: list[list[str]] = []
    got_ready = threading.Event()

    def on_ready(node: RobotNode) -> None:
        ready.append(node.bus.locators())
        got_ready.set()

    out: dict[str, str] = {}
    server = threading.Thread(target=lambda: out.update(reason=serve_robot(
        make_mock(), listen=["tcp/127.0.0.1:0"], name="cli", stop_event=stop,
        on_ready=on_ready)), daemon=True)
    server.start()
    assert got_ready.wait(BOUND)
    with Bus(connect=ready[0]) as client:
        remote = RemoteRobot(client, "cli")
        assert remote.step(None, 5).time == pytest.approx(5 * remote.control_dt)
        stop.set()
        server.join(BOUND)
        assert not server.is_alive()
        assert out["reason"] == "stop event"
        with pytest.raises(BusError, match="gone"):
            remote.read_state()


def test_serve_robot_rejects_bad_endpoints_before_serving() -> None:
    with pytest.raises(InputError, match=r"^listen: bad endpoint '7447'"):
        serve_robot(make_mock(), listen=["7447"])


def test_episode_events_reach_a_subscriber(bus: Bus) -> None:
    key = episode_events("ep1")
    sub = bus.subscribe("forethought/episode/*/events")
    event = {"event": "surprise", "level": 2, "magnitude": math.inf, "state": "grasp"}
    bus.publish(key, event)
    got = sub.get(timeout=BOUND)
    assert got == (key, {**event, "magnitude": "Infinity"})


def test_taken_listen_port_is_a_bus_error() -> None:
    with Bus(listen=["tcp/127.0.0.1:0"]) as first:
        (taken,) = first.locators()
        with pytest.raises(BusError, match=r"cannot open the zenoh session") as err:
            Bus(listen=[taken])
        assert taken in str(err.value)


def test_closed_bus_refuses_work() -> None:
    b = Bus()
    b.close()
    b.close()  # idempotent
    with pytest.raises(BusError, match="closed"):
        b.query("forethought/x", None)
    with pytest.raises(BusError, match="closed"):
        b.publish("forethought/x", {})


def test_close_with_everything_declared_is_bounded() -> None:
    b = Bus(listen=["tcp/127.0.0.1:0"])
    peer = Bus(connect=b.locators())
    node = RobotNode(b, make_mock(), name="c").start()
    remote = RemoteRobot(peer, "c")
    remote.step(None)
    b.subscribe("forethought/**")
    peer.subscribe("forethought/**")
    for closing in (peer, b):
        assert run_bounded(closing.close, BOUND)[0], "Bus.close hung"
    assert not node.running or b.closed
