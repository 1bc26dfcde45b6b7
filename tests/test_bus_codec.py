"""Bus payloads, key expressions and the zenoh config: pure functions, no session."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from bus_support import assert_states_equal
from hypothesis import given, settings
from hypothesis import strategies as st

from forethought.architecture.bus import check_name, codec, episode_events, make_config, robot_keys
from forethought.architecture.bus.config import check_endpoint
from forethought.architecture.interfaces import (
    ArmCommand,
    ArmState,
    GripperCommand,
    GripperState,
    ObjectObservation,
    Pose,
    RobotCommand,
    RobotState,
)
from forethought.architecture.interfaces.errors import (
    BusError,
    CommandRejected,
    InputError,
    RuntimeFault,
)

KEY = "forethought/robot/r/step"

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
names = st.text(alphabet="abcdefghij_0123", min_size=1, max_size=6)


def _vec(n: int) -> st.SearchStrategy[np.ndarray]:
    return st.lists(floats, min_size=n, max_size=n).map(lambda v: np.array(v, dtype=float))


@st.composite
def arm_states(draw: st.DrawFn) -> ArmState:
    n = draw(st.integers(0, 8))
    return ArmState(q=draw(_vec(n)), dq=draw(_vec(n)), tau=draw(_vec(n)),
                    wrist_wrench=draw(_vec(6)))


gripper_states = st.builds(
    GripperState, width=floats, velocity=floats, effort=floats,
    tactile=st.lists(floats, max_size=3).map(tuple))
robot_states = st.builds(
    RobotState, time=floats,
    arms=st.dictionaries(names, arm_states(), max_size=3),
    grippers=st.dictionaries(names, gripper_states, max_size=3))


@st.composite
def arm_commands(draw: st.DrawFn) -> ArmCommand:
    n = draw(st.integers(0, 8))
    return ArmCommand(q=draw(_vec(n)), dq=draw(st.none() | _vec(n)))


robot_commands = st.none() | st.builds(
    RobotCommand,
    arms=st.dictionaries(names, arm_commands(), max_size=3),
    grippers=st.dictionaries(names, st.builds(GripperCommand, floats, floats, floats),
                             max_size=3))
poses = st.builds(Pose, st.tuples(floats, floats, floats),
                  st.tuples(floats, floats, floats, floats))
observations = st.builds(ObjectObservation, name=names, visible=st.booleans(),
                         pose=st.none() | poses, position_std=floats)


def _same(x: float, y: float) -> bool:
    return x == y or (math.isnan(x) and math.isnan(y))


def _strict_json(data: bytes) -> object:
    """Parse as standard JSON: fail on Python's bare NaN/Infinity tokens."""
    def no_constants(name: str) -> None:
        raise AssertionError(f"non-standard JSON token {name}")
    return json.loads(data.decode("utf-8"), parse_constant=no_constants)


# --------------------------------------------------------------------------- round trips


@settings(max_examples=60, deadline=None)
@given(robot_states)
def test_robot_state_round_trips_exactly(state: RobotState) -> None:
    data = codec.dumps(codec.state_to_dict(state))
    _strict_json(data)
    assert_states_equal(codec.state_from_dict(codec.loads(data, KEY), KEY), state)


@settings(max_examples=60, deadline=None)
@given(robot_commands, st.integers(1, 1000))
def test_step_request_round_trips_exactly(command: RobotCommand | None, n: int) -> None:
    data = codec.dumps(codec.step_request_to_dict(command, n))
    _strict_json(data)
    back, n_back = codec.step_request_from_dict(codec.loads(data, KEY), KEY)
    assert n_back == n
    if command is None:
        assert back is None
        return
    assert back is not None
    assert back.arms.keys() == command.arms.keys()
    for name, c in command.arms.items():
        assert np.array_equal(back.arms[name].q, c.q, equal_nan=True)
        dq = back.arms[name].dq
        if c.dq is None:
            assert dq is None
        else:
            assert dq is not None and np.array_equal(dq, c.dq, equal_nan=True)
    assert back.grippers.keys() == command.grippers.keys()
    for name, g in command.grippers.items():
        b = back.grippers[name]
        assert _same(b.width, g.width) and _same(b.speed, g.speed) and _same(b.force, g.force)


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(names, observations, max_size=4))
def test_observations_round_trip_exactly(obs: dict[str, ObjectObservation]) -> None:
    data = codec.dumps(codec.observations_to_dict(obs))
    _strict_json(data)
    back = codec.observations_from_dict(codec.loads(data, KEY), KEY)
    assert back.keys() == obs.keys()
    for name, o in obs.items():
        b = back[name]
        assert (b.name, b.visible) == (o.name, o.visible)
        assert _same(b.position_std, o.position_std)
        if o.pose is None:
            assert b.pose is None
        else:
            assert b.pose is not None
            for x, y in zip(b.pose.position + b.pose.orientation,
                            o.pose.position + o.pose.orientation, strict=True):
                assert _same(x, y)


def test_non_finite_numbers_travel_as_strings() -> None:
    cmd = RobotCommand(arms={"a": ArmCommand(q=np.array([0.0, math.nan, math.inf, -math.inf]))})
    wire = _strict_json(codec.dumps(codec.step_request_to_dict(cmd)))
    assert wire == {"command": {"arms": {"a": {"q": [0.0, "NaN", "Infinity", "-Infinity"],
                                               "dq": None}}, "grippers": {}}, "n": 1}


def test_python_nan_tokens_are_read_too() -> None:
    data = b'{"command": {"arms": {"a": {"q": [NaN, Infinity, 1]}}}, "n": 2}'
    cmd, n = codec.step_request_from_dict(codec.loads(data, KEY), KEY)
    assert n == 2 and cmd is not None
    q = cmd.arms["a"].q
    assert math.isnan(q[0]) and q[1] == math.inf and q[2] == 1.0
    assert cmd.grippers == {}


def test_generic_dumps_handles_numpy_and_nonfinite() -> None:
    event = {"a": np.arange(3), "b": np.float32(0.5), "c": [math.nan], "p": Pose((1.0, 2.0, 3.0))}
    assert _strict_json(codec.dumps(event)) == {
        "a": [0, 1, 2], "b": 0.5, "c": ["NaN"],
        "p": {"position": [1.0, 2.0, 3.0], "orientation": [0.0, 0.0, 0.0, 1.0]}}


# --------------------------------------------------------------------------- malformed payloads


@pytest.mark.parametrize(("data", "fragment"), [
    (b"", "empty payload"),
    (b"\xff\xfe", "not UTF-8"),
    (b"{not json", "not JSON"),
])
def test_undecodable_payload_names_the_key(data: bytes, fragment: str) -> None:
    with pytest.raises(BusError, match=fragment) as err:
        codec.loads(data, KEY)
    assert str(err.value).startswith(KEY)


def _good_state() -> dict:
    return {"time": 0.5,
            "arms": {"a": {"q": [1.0, 2.0], "dq": [0.0, 0.0], "tau": [0.0, 0.0],
                           "wrist_wrench": [0.0] * 6}},
            "grippers": {"a": {"width": 0.04, "velocity": 0.0, "effort": 1.0,
                               "tactile": [1.0, 1.0]}}}


@pytest.mark.parametrize(("change", "fragment"), [
    (lambda d: d.pop("time"), "state: missing field 'time'"),
    (lambda d: d.update(tyme=1.0), "unknown field 'tyme'"),
    (lambda d: d["arms"]["a"].update(dq=[0.0]), r"state.arms.a.dq: expected 2 numbers, got 1"),
    (lambda d: d["arms"]["a"].update(wrist_wrench=[0.0] * 5), "wrist_wrench: expected 6"),
    (lambda d: d["arms"]["a"]["q"].__setitem__(1, None), r"state.arms.a.q\[1\]: expected a number"),
    (lambda d: d["arms"]["a"]["q"].__setitem__(0, "nan"), r"q\[0\]: expected a number"),
    (lambda d: d["arms"]["a"]["q"].__setitem__(0, True), r"q\[0\]: expected a number"),
    (lambda d: d["grippers"]["a"].update(width="wide"), "grippers.a.width: expected a number"),
    (lambda d: d.update(arms=[]), "state.arms: expected a JSON object"),
])
def test_malformed_state_names_key_and_field(change, fragment: str) -> None:
    d = _good_state()
    codec.state_from_dict(d, KEY)  # the unmodified dict is fine
    change(d)
    with pytest.raises(BusError, match=fragment) as err:
        codec.state_from_dict(d, KEY)
    assert str(err.value).startswith(KEY + ": ")


def test_unknown_field_suggests_the_known_one() -> None:
    with pytest.raises(BusError, match=r"unknown field 'comand' \(did you mean 'command'\?\)"):
        codec.step_request_from_dict({"comand": None, "n": 1}, KEY)


@pytest.mark.parametrize("n", [0, -3, 1.5, True, "2", None, 1001, 10_000])
def test_step_count_must_be_a_positive_integer(n: object) -> None:
    with pytest.raises(BusError, match=r"request.n: expected an integer from 1 to 1000 "):
        codec.step_request_from_dict({"command": None, "n": n}, KEY)


def test_step_count_defaults_to_one() -> None:
    assert codec.step_request_from_dict({"command": None}, KEY) == (None, 1)


def test_observation_visible_must_be_boolean() -> None:
    d = {"name": "cube", "visible": 1, "pose": None, "position_std": 0.0}
    with pytest.raises(BusError, match=r"observation\.visible: expected true or false"):
        codec.observation_from_dict(d, KEY)


# --------------------------------------------------------------------------- error replies


@pytest.mark.parametrize(("exc", "kind", "local"), [
    (CommandRejected("arm 'a': joint 2 target 9.0 above limit 2.9"), "rejected", CommandRejected),
    (RuntimeFault("tree/grasp (haptic_grasp): timeout"), "fault", RuntimeFault),
    (BusError("k: broken"), "bus", BusError),
    (InputError("bad"), "input", BusError),
    (KeyError("right"), "error", BusError),
])
def test_error_reply_carries_kind_and_message(exc: Exception, kind: str,
                                              local: type[Exception]) -> None:
    payload = codec.error_to_dict(exc)
    assert payload == {"kind": kind, "type": type(exc).__name__, "message": str(exc)}
    back = codec.error_from_payload(codec.dumps(payload), KEY)
    assert type(back) is local
    if local is BusError:
        assert str(exc) in str(back) and type(exc).__name__ in str(back)
    else:
        assert str(back) == str(exc)


def test_foreign_error_reply_is_a_bus_error_with_its_text() -> None:
    back = codec.error_from_payload(b"queryable exploded", KEY)
    assert isinstance(back, BusError)
    assert str(back) == f"{KEY}: error reply: queryable exploded"


# --------------------------------------------------------------------------- keys


def test_robot_keys_are_under_the_prefix() -> None:
    k = robot_keys("sim1")
    leaves = ("step", "state", "observe", "info", "shutdown", "alive", "telemetry")
    assert [getattr(k, leaf) for leaf in leaves] == [f"forethought/robot/sim1/{x}" for x in leaves]
    assert episode_events("ep-7") == "forethought/episode/ep-7/events"


@pytest.mark.parametrize("bad", ["", "a/b", "r*", "$x", "a#b", "what?", "two words", "@admin",
                                 "tab\tx"])
def test_names_with_key_expression_characters_are_refused(bad: str) -> None:
    with pytest.raises(InputError, match="robot name"):
        robot_keys(bad)
    with pytest.raises(InputError, match="episode id"):
        episode_events(bad)


def test_check_name_accepts_ordinary_names() -> None:
    assert check_name("panda-2_left.v1") == "panda-2_left.v1"


# --------------------------------------------------------------------------- config


def _get(config, key: str) -> object:
    return json.loads(config.get_json(key))


def test_default_config_keeps_everything_on_the_machine() -> None:
    c = make_config()
    assert _get(c, "mode") == "peer"
    assert _get(c, "scouting/multicast/enabled") is False
    assert _get(c, "scouting/gossip/enabled") is False
    assert _get(c, "listen/endpoints") == []
    assert _get(c, "connect/endpoints") == []
    assert _get(c, "transport/link/tx/lease") == 1000


def test_config_takes_exactly_the_given_endpoints() -> None:
    c = make_config(listen=["tcp/127.0.0.1:0"], connect=["tcp/[::1]:7447"], lease=0.5)
    assert _get(c, "listen/endpoints") == ["tcp/127.0.0.1:0"]
    assert _get(c, "connect/endpoints") == ["tcp/[::1]:7447"]
    assert _get(c, "scouting/gossip/enabled") is True
    assert _get(c, "transport/link/tx/lease") == 500


@pytest.mark.parametrize(("endpoint", "fragment"), [
    ("127.0.0.1:7447", "expected PROTOCOL/HOST:PORT"),
    ("tcp/127.0.0.1", "missing ':PORT'"),
    ("tcp/127.0.0.1:99999", "port '99999'"),
    ("tcp/127.0.0.1:http", "port 'http'"),
    ("tpc/127.0.0.1:7447", "unknown protocol 'tpc'"),
    ("tcp/[::zz]:7447", "not an IPv6 address"),
    ("tcp/bad host:1", "not an IP address or host name"),
])
@pytest.mark.parametrize("option", ["listen", "connect"])
def test_bad_endpoints_name_option_and_value(endpoint: str, fragment: str, option: str) -> None:
    endpoints = {option: [endpoint]}
    with pytest.raises(InputError, match=fragment) as err:
        make_config(listen=endpoints.get("listen", ()), connect=endpoints.get("connect", ()))
    assert str(err.value).startswith(f"{option}: bad endpoint {endpoint!r}")


def test_a_lone_string_is_not_a_list_of_endpoints() -> None:
    with pytest.raises(InputError, match=r"listen: expected a list of endpoints"):
        make_config(listen="tcp/127.0.0.1:0")


def test_check_endpoint_accepts_zenoh_forms() -> None:
    for ep in ("tcp/127.0.0.1:0", "tcp/localhost:7447", "udp/[::1]:7447",
               "tcp/127.0.0.1:7447#iface=lo", "unixsock-stream//tmp/zenoh.sock"):
        assert check_endpoint(ep) == ep
