"""Bounded inputs of the robot node (issue 9, Deliver 4): size, numbers, nesting, keys, n.

Codec-level checks run without a session; the node-level ones send hostile
payloads to a RobotNode around a MockRobot from a second zenoh session over
loopback TCP, as an outside client would, and check that each gets a located
``bus`` error while the robot is untouched and the node keeps answering.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Iterator

import pytest
import zenoh
from bus_support import make_mock, run_bounded

from forethought.architecture.bus import Bus, RemoteRobot, codec, robot_keys
from forethought.architecture.bus.server import RobotNode
from forethought.architecture.interfaces.errors import BusError

KEY = "forethought/robot/r/step"
BOUND = 5.0  # s, hang guard


def _loads(text: str | bytes) -> object:
    data = text.encode() if isinstance(text, str) else text
    return codec.loads(data, KEY, root="request", max_bytes=codec.MAX_REQUEST_BYTES)


# --------------------------------------------------------------------------- codec


def test_oversized_payload_is_refused_by_its_length() -> None:
    data = b" " * (codec.MAX_REQUEST_BYTES + 1)  # not JSON either: it must not be read
    with pytest.raises(BusError) as err:
        _loads(data)
    assert str(err.value) == (f"{KEY}: payload of {codec.MAX_REQUEST_BYTES + 1} bytes is "
                              f"larger than the limit of {codec.MAX_REQUEST_BYTES} bytes; "
                              "nothing of it was read")
    assert codec.loads(b" " * 100 + b"1", KEY, max_bytes=101) == 1  # the limit itself is fine


@pytest.mark.parametrize("depth", [codec.MAX_DEPTH + 1, 100_000])
def test_deep_nesting_is_refused_before_parsing(depth: int) -> None:
    with pytest.raises(BusError, match=rf"^{KEY}: request: nested {depth} levels deep; "
                                       rf"at most {codec.MAX_DEPTH} levels"):
        codec.loads(b"[" * depth + b"]" * depth, KEY, root="request")


def test_nesting_at_the_limit_and_brackets_in_strings_are_fine() -> None:
    deep = "[" * codec.MAX_DEPTH + "]" * codec.MAX_DEPTH
    assert codec.nesting_depth(deep.encode()) == codec.MAX_DEPTH
    codec.loads(deep.encode(), KEY)
    noisy = json.dumps({"name": "[{" * 500 + '\\"' + "[[", "q": [[1, 2], {"a": []}]})
    assert codec.nesting_depth(noisy.encode()) == 4  # {q: [{a: []}]}
    assert _loads(noisy) == json.loads(noisy)


@pytest.mark.parametrize(("text", "path", "fragment"), [
    ('{"command": null, "n": ' + "9" * 400 + "}", "request.n",
     "integer literal of 400 characters; numbers may have at most 64"),
    ('{"command": {"arms": {"a": {"q": [0.5, ' + "1" * 5000 + "]}}}}",
     r"request.command.arms.a.q\[1\]", "integer literal of 5000 characters"),
    ('{"command": {"arms": {"a": {"q": [1e400]}}}}', r"request.command.arms.a.q\[0\]",
     "number 1e400 is beyond the float range"),
    ('{"command": {"arms": {"a": {"q": [-' + "2" * 70 + ".5]}}}}",
     r"request.command.arms.a.q\[0\]", "number literal of 73 characters"),
    ('{"command": null, "n": 1, "n": 10}', "request", "duplicate field 'n'"),
    ('{"command": {"grippers": {"g": {"width": 0, "width": 1, "speed": 0, "force": 1}}}}',
     "request.command.grippers.g", "duplicate field 'width'"),
    ("1e999", "request", "number 1e999 is beyond the float range"),
])
def test_refused_values_are_located(text: str, path: str, fragment: str) -> None:
    with pytest.raises(BusError, match=rf"^{KEY}: {path}: {fragment}"):
        _loads(text)


def test_legitimate_numbers_and_constants_still_read() -> None:
    text = '{"q": [1.7976931348623157e308, -5e-324, 12345678901234567890, NaN, "-Infinity"]}'
    d = _loads(text)
    assert isinstance(d, dict)
    assert d["q"][:3] == [1.7976931348623157e308, -5e-324, 12345678901234567890]
    assert d["q"][3] != d["q"][3] and d["q"][4] == "-Infinity"  # NaN token, string as sent


def test_step_periods_are_one_second_of_control() -> None:
    assert codec.max_step_periods(1.0 / 30.0) == 30
    assert codec.max_step_periods(0.001) == 1000
    assert codec.max_step_periods(1e-5) == codec.MAX_STEP_PERIODS
    assert codec.max_step_periods(2.5) == 1
    with pytest.raises(ValueError, match="control_dt: expected a positive number"):
        codec.max_step_periods(0.0)
    assert codec.step_request_from_dict({"command": None, "n": 30}, KEY, 30) == (None, 30)
    with pytest.raises(BusError, match=r"request.n: expected an integer from 1 to 30 "
                                       r"\(control periods to advance, at most 1 s\), got int 31"):
        codec.step_request_from_dict({"command": None, "n": 31}, KEY, 30)


# --------------------------------------------------------------------------- node


@pytest.fixture(scope="module")
def node_and_raw() -> Iterator[tuple[RobotNode, zenoh.Session]]:
    """A node around a MockRobot, and a plain zenoh session of an outsider linked to it."""
    node_bus = Bus(listen=["tcp/127.0.0.1:0"])
    node = RobotNode(node_bus, make_mock(), name="r").start()
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", json.dumps(node_bus.locators()))
    raw = zenoh.open(conf)
    try:
        deadline = time.monotonic() + BOUND
        while not any(r.ok for r in raw.liveliness().get(node.keys.alive, timeout=0.5)):
            assert time.monotonic() < deadline, "the outsider never saw the node"
        yield node, raw
    finally:
        raw.close()
        node.stop()
        assert run_bounded(node_bus.close, BOUND)[0], "Bus.close hung"


def _ask(raw: zenoh.Session, key: str, payload: bytes | None) -> tuple[bool, dict]:
    """One query from the outsider: (ok, decoded reply or error payload)."""
    reply = raw.get(key, payload=payload, timeout=BOUND).recv()
    if reply.ok is not None:
        return True, json.loads(reply.ok.payload.to_bytes())
    return False, json.loads(reply.err.payload.to_bytes())


HOSTILE: list[tuple[str, bytes, str]] = [
    # 8 MB here; bench_bus --hostile sends 100 MB and times it
    ("8 MB", b"[" * (8 * 1024 * 1024), "payload of 8388608 bytes is larger than the "
                                      "limit of 65536 bytes"),
    ("n = 10000", b'{"command": null, "n": 10000}', "request.n: expected an integer from 1 to 60"),
    ("400 digits", b'{"command": null, "n": ' + b"7" * 400 + b"}", "request.n: integer literal"),
    ("5000 digits", b'{"command": {"arms": {"left": {"q": [' + b"7" * 5000 + b"]}}}}",
     r"request.command.arms.left.q[0]: integer literal of 5000"),
    ("deep", b"[" * 30_000 + b"]" * 30_000, "request: nested 30000 levels deep"),  # 60 kB
    ("duplicate", b'{"command": null, "command": null}', "request: duplicate field 'command'"),
    ("not JSON", b'{"command": nul', "payload is not JSON"),
]


@pytest.mark.parametrize(("what", "payload", "fragment"), HOSTILE, ids=[h[0] for h in HOSTILE])
def test_hostile_step_requests_get_located_bus_errors(
        node_and_raw: tuple[RobotNode, zenoh.Session], what: str, payload: bytes,
        fragment: str) -> None:
    node, raw = node_and_raw
    before, steps = node.robot.read_state().time, node.steps
    ok, reply = _ask(raw, node.keys.step, payload)
    assert not ok, what
    assert reply["kind"] == "bus" and reply["type"] == "BusError", reply
    assert reply["message"].startswith(node.keys.step + ": "), reply
    assert fragment in reply["message"], reply
    assert node.robot.read_state().time == before and node.steps == steps
    ok, state = _ask(raw, node.keys.step, b'{"command": null}')  # and it goes on serving
    assert ok and state["time"] == pytest.approx(before + node.robot.control_dt)


def test_oversized_requests_are_refused_in_the_callback(
        node_and_raw: tuple[RobotNode, zenoh.Session]) -> None:
    node, raw = node_and_raw
    step = next(s for s in node._services if s.key == node.keys.step)
    before = dict(step.refused)
    for leaf in ("step", "state", "info"):
        ok, reply = _ask(raw, getattr(node.keys, leaf), b"0" * (codec.MAX_REQUEST_BYTES + 1))
        assert not ok and "larger than the limit" in reply["message"], reply
    assert step.refused == {"oversized": before["oversized"] + 1, "busy": 0}


def test_a_full_queue_refuses_at_once_and_recovers() -> None:
    """With ``capacity`` queries waiting, the next is told the service is busy."""
    release = threading.Event()
    entered = threading.Event()

    def handler(_request: object) -> object:
        entered.set()
        release.wait(BOUND)
        return "done"

    with Bus() as bus:
        service = bus.serve("test/slow", handler, capacity=2)
        first = bus._session.get("test/slow", timeout=BOUND)  # the worker holds this one
        assert entered.wait(BOUND)
        waiting = [bus._session.get("test/slow", timeout=BOUND) for _ in range(2)]
        t0 = time.monotonic()
        with pytest.raises(BusError, match=r"test/slow: .*busy: 2 queries are already waiting"):
            bus.query("test/slow", timeout=BOUND)
        assert time.monotonic() - t0 < 1.0  # refused, not queued behind the slow ones
        assert service.refused["busy"] == 1
        release.set()
        for replies in (first, *waiting):
            assert json.loads(replies.recv().ok.payload.to_bytes()) == "done"
        assert bus.query("test/slow", timeout=BOUND) == "done"


def test_node_publishes_its_step_limit(node_and_raw: tuple[RobotNode, zenoh.Session]) -> None:
    node, raw = node_and_raw
    ok, info = _ask(raw, node.keys.info, None)
    assert ok and info["max_step_periods"] == 60  # the toy robot controls at 60 Hz
    remote = RemoteRobot(node.bus, "r")
    before = remote.read_state().time
    assert remote.step(None, 60).time == pytest.approx(before + 1.0)
    with pytest.raises(BusError, match=r"request\.n: expected an integer from 1 to 60"):
        remote.step(None, 61)
    assert robot_keys("r").step == node.keys.step
