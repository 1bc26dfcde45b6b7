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


DRIVERS: dict[str, RemoteRobot] = {}


def _serves_on(node: RobotNode, before: float) -> None:
    """The node's driver steps once, and the clock advances one period from ``before``."""
    state = DRIVERS[node.name].step(None)
    assert state.time == pytest.approx(before + node.robot.control_dt)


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
    # The node's driver (issue 9: one driver per robot), on the node's own session; the
    # outsider's requests carry no claim, and the driver's steps show the node serves on.
    driver = RemoteRobot(node_bus, "r", timeout=BOUND)
    DRIVERS[node.name] = driver
    try:
        deadline = time.monotonic() + BOUND
        while not any(r.ok for r in raw.liveliness().get(node.keys.alive, timeout=0.5)):
            assert time.monotonic() < deadline, "the outsider never saw the node"
        yield node, raw
    finally:
        driver.close()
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
    # 512 KiB: beyond our cap, within zenoh's (config.RX_MAX_MESSAGE, 1 MiB), which drops
    # larger messages unread (test below); bench_bus --hostile sends 100 MB and times it
    ("512 KiB", b"[" * (512 * 1024), "payload of 524288 bytes is larger than the "
                                    "limit of 65536 bytes"),
    # valid JSON whose fields would be checked next, but an outsider's step is refused
    # before its fields are read (one driver per robot); the driver's own n: below
    ("n = 10000", b'{"command": null, "n": 10000}', "this step carries no claim token"),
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
    if what == "n = 10000":
        assert reply["kind"] == "denied" and reply["type"] == "Denied", reply
    else:
        assert reply["kind"] == "bus" and reply["type"] == "BusError", reply
        assert reply["message"].startswith(node.keys.step + ": "), reply
    assert fragment in reply["message"], reply
    assert node.robot.read_state().time == before and node.steps == steps
    _serves_on(node, before)  # and it goes on serving its driver


def test_messages_beyond_zenohs_receive_cap_are_dropped_unread(
        node_and_raw: tuple[RobotNode, zenoh.Session]) -> None:
    """8 MB (beyond ``RX_MAX_MESSAGE``): no reply, the robot unmoved, and it serves on."""
    node, raw = node_and_raw
    before, steps = node.robot.read_state().time, node.steps
    replies = list(raw.get(node.keys.step, payload=b"[" * (8 * 1024 * 1024), timeout=1.0))
    assert all(r.ok is None for r in replies), "the 8 MB step was answered"
    assert node.robot.read_state().time == before and node.steps == steps
    _serves_on(node, before)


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
    remote = DRIVERS[node.name]
    before = remote.read_state().time
    assert remote.step(None, 60).time == pytest.approx(before + 1.0)
    with pytest.raises(BusError, match=r"request\.n: expected an integer from 1 to 60"):
        remote.step(None, 61)
    with pytest.raises(BusError, match=r"request\.n: expected an integer from 1 to 60"):
        remote.step(None, 10_000)
    assert robot_keys("r").step == node.keys.step


# -------------------------------------------------------------------- a flood during an episode


def _flood(bus: Bus, stop: threading.Event, kinds: list[str]) -> None:
    """Send hostile requests round robin until ``stop``; record each reply's kind."""
    k = robot_keys("robot")
    payloads = [(k.step, payload) for _what, payload, _ in HOSTILE]
    # Other keys too, but nothing their handlers would accept: an n=10000 request is
    # valid JSON, and a valid observe or shutdown query would change the episode.
    payloads += [(key, payload) for key in (k.state, k.observe, k.info, k.shutdown)
                 for what, payload, _ in HOSTILE if what != "n = 10000"]
    i = 0
    while not stop.is_set():
        key, payload = payloads[i % len(payloads)]
        i += 1
        try:
            ok, reply = bus.query_bytes(key, payload, timeout=BOUND)
        except BusError as exc:  # recorded, so that the test says what happened
            kinds.append(f"no reply: {exc}")
            continue
        kinds.append("accepted" if ok else "zenoh timeout" if reply == b"Timeout"
                     else json.loads(reply)["kind"])


@pytest.mark.slow
def test_a_flood_during_an_episode_leaves_its_trace_as_recorded(tmp_path) -> None:
    """Deliver 4's test: the episode's trace equals the golden one of the same seed.

    The node serves the simulated reality on a listening session; the driver
    and the attacker are two other sessions connected over loopback TCP. Costs
    one pick-and-place episode (about 20 s here) plus the flood's load.
    """
    from test_golden_traces import GOLDEN, _comparable

    from forethought.architecture.runner import (
        REPLY_TIMEOUT,
        ROBOT_NAME,
        TimedRobot,
        load_all,
        reality_rng,
        robot_info,
        run_episode,
    )
    from forethought.architecture.trace import read_trace
    from forethought.simulator.reality import build_reality

    stem = "pick_and_place-panda-nominal-seed0"
    loaded = load_all("pick_and_place", "panda", "nominal")
    world = build_reality(loaded.embodiment, loaded.task.scene, loaded.scenario, reality_rng(0))
    stop = threading.Event()
    kinds: list[str] = []
    node_bus = Bus(listen=["tcp/127.0.0.1:0"])
    try:
        node = RobotNode(node_bus, TimedRobot(world), name=ROBOT_NAME,
                         info=robot_info(loaded, 0)).start()
        with Bus(connect=node_bus.locators()) as driver, \
                Bus(connect=node_bus.locators()) as attacker:
            robot = RemoteRobot(driver, ROBOT_NAME, timeout=REPLY_TIMEOUT)
            flooder = threading.Thread(target=_flood, args=(attacker, stop, kinds),
                                       daemon=True)
            flooder.start()
            result = run_episode(loaded, robot, seed=0, trace_path=tmp_path / "trace.jsonl")
            stop.set()
            flooder.join(BOUND)
        refused = {s.key: dict(s.refused) for s in node._services}
        node.stop()
    finally:
        stop.set()
        world.close()
        assert run_bounded(node_bus.close, BOUND)[0], "Bus.close hung"
    assert result.success
    assert len(kinds) > 50 and set(kinds) == {"bus", "denied"}, (len(kinds), set(kinds))
    assert refused[node.keys.step]["oversized"] > 0 and refused[node.keys.step]["busy"] == 0
    recorded = [json.loads(line) for line in (GOLDEN / f"{stem}.jsonl").read_text().splitlines()]
    actual = [json.loads(json.dumps(e))
              for e in _comparable(read_trace(tmp_path / "trace.jsonl").events)]
    assert len(actual) == len(recorded)
    for got, want in zip(actual, recorded, strict=True):
        assert got == want, f"event {want.get('seq')} ({want.get('event')}) differs"


# --------------------------------------------------------------------------- published limits


@pytest.mark.parametrize("embodiment", ["panda", "iiwa_wsg50", "dual_panda"])
def test_published_limits_are_the_ones_the_robot_enforces(embodiment: str) -> None:
    """Just inside each published limit a command passes the arbitrator; just beyond, not."""
    import numpy as np

    from forethought.architecture.embodiment import load_embodiment
    from forethought.architecture.embodiment_info import limits_info
    from forethought.architecture.interfaces import ArmCommand, GripperCommand, RobotCommand
    from forethought.architecture.interfaces.errors import CommandRejected
    from forethought.simulator.arbitrator import ControlArbitrator

    spec = load_embodiment(embodiment)
    limits = json.loads(json.dumps(limits_info(spec)))  # as a client reads it
    assert set(limits["arms"]) == {a.name for a in spec.arms}
    assert set(limits["grippers"]) == {g.arm for g in spec.grippers}
    eps = 1e-4
    for name, arm in limits["arms"].items():
        home = np.array(next(a.home for a in spec.arms if a.name == name))
        measured = {a.name: np.array(a.home) for a in spec.arms}
        for i in range(len(arm["joints"])):
            step = arm["max_step"][i]
            for delta, ok in ((step - eps, True), (step + eps, False)):
                q = home.copy()
                q[i] += delta if q[i] + delta <= arm["upper"][i] else -delta
                arb = ControlArbitrator(spec)
                cmd = RobotCommand(arms={name: ArmCommand(q=q)})
                if ok:
                    arb.check(cmd, measured)
                else:
                    with pytest.raises(CommandRejected, match="per period"):
                        arb.check(cmd, measured)
        vmax = arm["velocity"][0] * limits["rate_margin"]
        for dq0, ok in ((vmax - eps, True), (vmax + eps, False)):
            dq = np.zeros(len(home))
            dq[0] = dq0
            cmd = RobotCommand(arms={name: ArmCommand(q=home, dq=dq)})
            if ok:
                ControlArbitrator(spec).check(cmd, measured)
            else:
                with pytest.raises(CommandRejected, match="velocity"):
                    ControlArbitrator(spec).check(cmd, measured)
        arb = ControlArbitrator(spec)
        i = len(arm["joints"]) - 1
        for limit, sign in ((arm["upper"][i], 1), (arm["lower"][i], -1)):
            arb.targets[name].q[i] = limit  # rate limit out of the way: the target sits there
            at, beyond = home.copy(), home.copy()
            at[i], beyond[i] = limit, limit + sign * eps
            arb.check(RobotCommand(arms={name: ArmCommand(q=at)}), measured)
            with pytest.raises(CommandRejected, match="outside its limits"):
                arb.check(RobotCommand(arms={name: ArmCommand(q=beyond)}), measured)
    for arm_name, g in limits["grippers"].items():
        arb = ControlArbitrator(spec)
        ok = GripperCommand(width=g["min_width"], speed=g["max_speed"], force=g["max_force"])
        arb.check(RobotCommand(grippers={arm_name: ok}), {})
        for bad in (GripperCommand(g["max_width"] + eps, g["max_speed"], g["max_force"]),
                    GripperCommand(g["min_width"], g["max_speed"] + eps, g["max_force"]),
                    GripperCommand(g["min_width"], g["max_speed"], g["max_force"] + eps)):
            with pytest.raises(CommandRejected, match="outside"):
                arb.check(RobotCommand(grippers={arm_name: bad}), {})


def test_number_length_limit_is_exact_on_both_paths() -> None:
    """The cheap pre-scan only chooses the parser; the limit itself is exact."""
    at = "0." + "1" * (codec.MAX_NUMBER_CHARS - 2)
    over = at + "1"
    assert _loads(f'{{"q": [{at}]}}') == {"q": [float(at)]}
    with pytest.raises(BusError, match=r"request\.q\[0\]: number literal of 65 characters"):
        _loads(f'{{"q": [{over}]}}')
    # a long run of digits inside a string takes the checking path, and passes
    assert _loads(f'{{"id": "{"7" * 100}", "q": [1e308, 5e-324]}}') == {
        "id": "7" * 100, "q": [1e308, 5e-324]}


def test_replies_are_read_within_the_same_limits() -> None:
    """A reply (from a node that is not ours) with a duplicate key: a located error, 'reply'."""
    with Bus() as bus:
        queryable = bus._session.declare_queryable(
            "test/odd", lambda q: q.reply("test/odd", b'{"time": 1.0, "arms": {"a": 1, "a": 2}}'))
        try:
            with pytest.raises(BusError, match=r"^test/odd: reply\.arms: duplicate field 'a'"):
                bus.query("test/odd", timeout=BOUND)
        finally:
            queryable.undeclare()


def test_the_driver_tries_again_when_a_flood_fills_the_queue() -> None:
    """A query refused "busy" (never queued) is sent again within the driver's timeout."""
    release = threading.Event()
    entered = threading.Event()
    state = codec.state_to_dict(make_mock().read_state())

    def slow_state(_request: object) -> object:
        entered.set()
        release.wait(BOUND)
        return state

    keys = robot_keys("busy")
    with Bus() as bus:
        bus.declare_token(keys.alive)
        bus.serve(keys.info, lambda _r: {"control_dt": 1.0 / 60.0, "arms": ["arm"],
                                          "max_step_periods": 60})
        service = bus.serve(keys.state, slow_state, capacity=1)
        remote = RemoteRobot(bus, "busy", timeout=BOUND, claim=False)
        first = bus._session.get(keys.state, timeout=BOUND)  # the worker holds this one
        assert entered.wait(BOUND)
        waiting = bus._session.get(keys.state, timeout=BOUND)  # and this fills the queue
        threading.Timer(0.3, release.set).start()
        t0 = time.monotonic()
        assert remote.read_state().time == pytest.approx(state["time"])
        assert service.refused["busy"] >= 1 and remote.busy_retries == service.refused["busy"]
        assert 0.25 < time.monotonic() - t0 < BOUND
        for replies in (first, waiting):
            assert replies.recv().ok is not None
