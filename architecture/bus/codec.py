"""JSON payloads of the bus: what goes over the wire, readable by any zenoh client.

Every payload is one UTF-8 JSON document (zenoh encoding ``application/json``).
Arrays are JSON lists of numbers, in the joint order of the embodiment's
``ArmSpec.joints``; units are SI (rad, rad/s, N m, N, m, s). Shapes::

    Pose              {"position": [x, y, z], "orientation": [x, y, z, w]}
    RobotState        {"time": s,
                       "arms": {arm: {"q": [..], "dq": [..], "tau": [..],
                                      "wrist_wrench": [fx, fy, fz, tx, ty, tz]}},
                       "grippers": {arm: {"width": m, "velocity": m/s, "effort": N,
                                          "tactile": [N, ..]}}}
    RobotCommand      {"arms": {arm: {"q": [..], "dq": [..] | null}},
                       "grippers": {arm: {"width": m, "speed": m/s, "force": N}}}
    ObjectObservation {"name": str, "visible": bool, "pose": Pose | null,
                       "position_std": m,
                       "shape": "box" | "cylinder" | "sphere", "size": [m, ..]}
                      (shape and size only for an object the task does not
                      declare, an unforeseen obstacle: both or neither; size
                      as a task object's: box [x, y, z], cylinder [radius,
                      height], sphere [radius])
    step request      {"command": RobotCommand | null, "n": int, 1 <= n <= 10000}
                      plus the driver's "token" and "seq" (the claim, at the end)
    step reply        RobotState plus "seq": int (the step's sequence number)
    error reply       {"kind": "rejected" | "fault" | "denied" | "bus" | "input" | "error",
                       "type": exception class name, "message": str}

Non-finite numbers. Standard JSON has no NaN or infinity, so a non-finite
float is written as one of the strings ``"NaN"``, ``"Infinity"``,
``"-Infinity"`` (:mod:`architecture.interfaces.json_floats`, as in the
trace), and every float field reads those strings (and Python's bare
``NaN``/``Infinity`` tokens) back as the float. Encoding and decoding
are faithful: a command holding NaN arrives holding NaN, and it is the robot
node's command checks (the control arbitrator) that reject it, with a
``rejected`` error reply. Finite floats round-trip exactly (shortest repr).

Decoding is strict: a missing or unknown field, a wrong type or a wrong
array length raises :class:`BusError` naming the key expression, the field
path and what was expected.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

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
    did_you_mean,
)
from forethought.architecture.interfaces.json_floats import NON_FINITE, float_to_json

ENCODING = "application/json"


# --------------------------------------------------------------------------- raw JSON


def dumps(obj: Any) -> bytes:
    """Encode a JSON-able object (numpy arrays and scalars allowed) as UTF-8 JSON.

    Non-finite floats become ``"NaN"``/``"Infinity"``/``"-Infinity"``; objects
    with an ``as_dict()`` method (Pose, Surprise) are encoded as that dict.
    """
    try:
        text = json.dumps(obj, allow_nan=False, default=_default, separators=(",", ":"))
    except ValueError:  # a non-finite float somewhere: take the slow, explicit path
        text = json.dumps(_plain(obj), allow_nan=False, separators=(",", ":"))
    return text.encode("utf-8")


def loads(data: bytes | bytearray | memoryview | None, where: str) -> Any:
    """Decode one UTF-8 JSON payload; ``where`` (a key expression) goes into the error."""
    if data is None or len(data) == 0:
        raise BusError(f"{where}: empty payload, expected a JSON document")
    try:
        return json.loads(bytes(data).decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise BusError(f"{where}: payload is not UTF-8 text ({exc})") from None
    except json.JSONDecodeError as exc:
        raise BusError(f"{where}: payload is not JSON: {exc.msg} at line {exc.lineno} "
                       f"column {exc.colno}") from None


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    as_dict = getattr(obj, "as_dict", None)
    if callable(as_dict):
        return as_dict()
    raise TypeError(f"cannot put a {type(obj).__name__} in a bus payload")


def _plain(obj: Any) -> Any:
    """``obj`` as plain JSON types with non-finite floats spelled as strings."""
    if isinstance(obj, float | np.floating):
        return float_to_json(float(obj))
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if obj is None or isinstance(obj, bool | int | str):
        return obj
    return _plain(_default(obj))


def _enc_vec(values: Any) -> list[Any]:
    arr = np.asarray(values, dtype=float).ravel()
    if np.isfinite(arr).all():
        return arr.tolist()
    return [float_to_json(x) for x in arr.tolist()]


# --------------------------------------------------------------------------- strict readers


def _fail(where: str, path: str, expected: str, got: Any) -> BusError:
    shown = repr(got)
    if len(shown) > 80:
        shown = shown[:77] + "..."
    return BusError(f"{where}: {path}: expected {expected}, got {type(got).__name__} {shown}")


def _obj(d: Any, where: str, path: str, required: tuple[str, ...],
         optional: tuple[str, ...] = ()) -> Mapping[str, Any]:
    if not isinstance(d, Mapping):
        raise _fail(where, path, "a JSON object", d)
    known = required + optional
    for k in d:
        if k not in known:
            raise BusError(f"{where}: {path}: unknown field {k!r}{did_you_mean(str(k), known)}; "
                           f"expected fields {', '.join(known)}")
    for k in required:
        if k not in d:
            raise BusError(f"{where}: {path}: missing field {k!r}")
    return d


def _num(v: Any, where: str, path: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float | str):
        raise _fail(where, path, "a number", v)
    if isinstance(v, str):
        if v not in NON_FINITE:
            raise _fail(where, path, "a number (or 'NaN', 'Infinity', '-Infinity')", v)
        return NON_FINITE[v]
    return float(v)


def read_float(v: Any, where: str, path: str) -> float:
    """Read one float field (number or non-finite string); BusError naming ``where: path``."""
    return _num(v, where, path)


def _vec(v: Any, where: str, path: str, length: int | None = None) -> np.ndarray:
    if not isinstance(v, list):
        raise _fail(where, path, "a list of numbers", v)
    if length is not None and len(v) != length:
        raise BusError(f"{where}: {path}: expected {length} numbers, got {len(v)}")
    if all(type(x) is float or type(x) is int for x in v):  # fast path: plain numbers
        return np.array(v, dtype=float)
    return np.array([_num(x, where, f"{path}[{i}]") for i, x in enumerate(v)], dtype=float)


def _str_keys(d: Any, where: str, path: str) -> Mapping[str, Any]:
    if not isinstance(d, Mapping):
        raise _fail(where, path, "a JSON object keyed by arm name", d)
    return d


# --------------------------------------------------------------------------- pose


def pose_to_dict(pose: Pose) -> dict[str, Any]:
    return {"position": _enc_vec(pose.position), "orientation": _enc_vec(pose.orientation)}


def pose_from_dict(d: Any, where: str, path: str = "pose") -> Pose:
    d = _obj(d, where, path, ("position", "orientation"))
    p = _vec(d["position"], where, f"{path}.position", 3)
    o = _vec(d["orientation"], where, f"{path}.orientation", 4)
    return Pose((float(p[0]), float(p[1]), float(p[2])),
                (float(o[0]), float(o[1]), float(o[2]), float(o[3])))


# --------------------------------------------------------------------------- robot state


def state_to_dict(state: RobotState) -> dict[str, Any]:
    return {
        "time": float_to_json(float(state.time)),
        "arms": {
            name: {
                "q": _enc_vec(a.q),
                "dq": _enc_vec(a.dq),
                "tau": _enc_vec(a.tau),
                "wrist_wrench": _enc_vec(a.wrist_wrench),
            }
            for name, a in state.arms.items()
        },
        "grippers": {
            name: {
                "width": float_to_json(float(g.width)),
                "velocity": float_to_json(float(g.velocity)),
                "effort": float_to_json(float(g.effort)),
                "tactile": _enc_vec(g.tactile),
            }
            for name, g in state.grippers.items()
        },
    }


def state_from_dict(d: Any, where: str, path: str = "state") -> RobotState:
    d = _obj(d, where, path, ("time", "arms", "grippers"))
    arms = {}
    for name, a in _str_keys(d["arms"], where, f"{path}.arms").items():
        p = f"{path}.arms.{name}"
        a = _obj(a, where, p, ("q", "dq", "tau", "wrist_wrench"))
        q = _vec(a["q"], where, f"{p}.q")
        arms[name] = ArmState(
            q=q,
            dq=_vec(a["dq"], where, f"{p}.dq", len(q)),
            tau=_vec(a["tau"], where, f"{p}.tau", len(q)),
            wrist_wrench=_vec(a["wrist_wrench"], where, f"{p}.wrist_wrench", 6),
        )
    grippers = {}
    for name, g in _str_keys(d["grippers"], where, f"{path}.grippers").items():
        p = f"{path}.grippers.{name}"
        g = _obj(g, where, p, ("width", "velocity", "effort", "tactile"))
        grippers[name] = GripperState(
            width=_num(g["width"], where, f"{p}.width"),
            velocity=_num(g["velocity"], where, f"{p}.velocity"),
            effort=_num(g["effort"], where, f"{p}.effort"),
            tactile=tuple(float(x) for x in _vec(g["tactile"], where, f"{p}.tactile")),
        )
    return RobotState(time=_num(d["time"], where, f"{path}.time"), arms=arms, grippers=grippers)


# --------------------------------------------------------------------------- commands


def command_to_dict(command: RobotCommand | None) -> dict[str, Any] | None:
    if command is None:
        return None
    return {
        "arms": {
            name: {"q": _enc_vec(c.q), "dq": None if c.dq is None else _enc_vec(c.dq)}
            for name, c in command.arms.items()
        },
        "grippers": {
            name: {
                "width": float_to_json(float(g.width)),
                "speed": float_to_json(float(g.speed)),
                "force": float_to_json(float(g.force)),
            }
            for name, g in command.grippers.items()
        },
    }


def command_from_dict(d: Any, where: str, path: str = "command") -> RobotCommand | None:
    """Read a RobotCommand (``None`` for JSON null = hold). ``arms``/``grippers`` may be absent."""
    if d is None:
        return None
    d = _obj(d, where, path, (), ("arms", "grippers"))
    arms = {}
    for name, a in _str_keys(d.get("arms", {}), where, f"{path}.arms").items():
        p = f"{path}.arms.{name}"
        a = _obj(a, where, p, ("q",), ("dq",))
        q = _vec(a["q"], where, f"{p}.q")
        dq = a.get("dq")
        arms[name] = ArmCommand(q=q, dq=None if dq is None else _vec(dq, where, f"{p}.dq", len(q)))
    grippers = {}
    for name, g in _str_keys(d.get("grippers", {}), where, f"{path}.grippers").items():
        p = f"{path}.grippers.{name}"
        g = _obj(g, where, p, ("width", "speed", "force"))
        grippers[name] = GripperCommand(
            width=_num(g["width"], where, f"{p}.width"),
            speed=_num(g["speed"], where, f"{p}.speed"),
            force=_num(g["force"], where, f"{p}.force"),
        )
    return RobotCommand(arms=arms, grippers=grippers)


#: Most control periods one step request may advance: a peer must not freeze the node.
MAX_STEP_PERIODS = 10_000


def step_request_to_dict(command: RobotCommand | None, n: int = 1) -> dict[str, Any]:
    return {"command": command_to_dict(command), "n": int(n)}


def step_request_from_dict(d: Any, where: str) -> tuple[RobotCommand | None, int]:
    """Read ``{"command": ..., "n": int >= 1}``; ``n`` defaults to 1 when absent."""
    d = _obj(d, where, "request", ("command",), ("n",))
    n = d.get("n", 1)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_STEP_PERIODS:
        raise _fail(where, "request.n",
                    f"an integer from 1 to {MAX_STEP_PERIODS} (control periods to advance)", n)
    return command_from_dict(d["command"], where, "request.command"), n


# --------------------------------------------------------------------------- observations


#: Shape of an unforeseen object -> the number of its size values.
_SHAPE_SIZES = {"box": 3, "cylinder": 2, "sphere": 1}


def observation_to_dict(obs: ObjectObservation) -> dict[str, Any]:
    out: dict[str, Any] = {
        "name": obs.name,
        "visible": bool(obs.visible),
        "pose": None if obs.pose is None else pose_to_dict(obs.pose),
        "position_std": float_to_json(float(obs.position_std)),
    }
    if obs.shape is not None:  # only then: declared objects' payloads stay as they were
        out["shape"] = obs.shape
        out["size"] = _enc_vec(obs.size or ())
    return out


def observation_from_dict(d: Any, where: str, path: str = "observation") -> ObjectObservation:
    d = _obj(d, where, path, ("name", "visible", "pose", "position_std"), ("shape", "size"))
    if not isinstance(d["name"], str):
        raise _fail(where, f"{path}.name", "a string", d["name"])
    if not isinstance(d["visible"], bool):
        raise _fail(where, f"{path}.visible", "true or false", d["visible"])
    pose = None if d["pose"] is None else pose_from_dict(d["pose"], where, f"{path}.pose")
    shape, size = d.get("shape"), d.get("size")
    if (shape is None) != (size is None):
        raise BusError(f"{where}: {path}: 'shape' and 'size' come together, got only "
                       f"{'shape' if size is None else 'size'}")
    if shape is not None:
        if shape not in _SHAPE_SIZES:
            raise _fail(where, f"{path}.shape", "one of " + ", ".join(_SHAPE_SIZES), shape)
        size = tuple(float(v) for v in _vec(size, where, f"{path}.size", _SHAPE_SIZES[shape]))
    return ObjectObservation(name=d["name"], visible=d["visible"], pose=pose,
                             position_std=_num(d["position_std"], where, f"{path}.position_std"),
                             shape=shape, size=size)


def observations_to_dict(obs: Mapping[str, ObjectObservation]) -> dict[str, Any]:
    return {name: observation_to_dict(o) for name, o in obs.items()}


def observations_from_dict(d: Any, where: str) -> dict[str, ObjectObservation]:
    if not isinstance(d, Mapping):
        raise _fail(where, "observations", "a JSON object keyed by object name", d)
    return {name: observation_from_dict(o, where, f"observations.{name}") for name, o in d.items()}


# --------------------------------------------------------------------------- errors

class Denied(BusError):
    """A request the robot node refused: the sender does not hold the robot's claim, its
    token is wrong, or its step sequence number is not the next one (kind ``denied``)."""


#: error-reply kinds, most specific class first
_KINDS: tuple[tuple[type[BaseException], str], ...] = (
    (CommandRejected, "rejected"),
    (RuntimeFault, "fault"),
    (Denied, "denied"),
    (BusError, "bus"),
    (InputError, "input"),
)


def error_to_dict(exc: BaseException) -> dict[str, str]:
    """The payload of an error reply for ``exc`` (see the module docstring)."""
    kind = next((k for cls, k in _KINDS if isinstance(exc, cls)), "error")
    return {"kind": kind, "type": type(exc).__name__, "message": str(exc)}


def error_from_payload(data: bytes | None, key: str) -> Exception:
    """The exception to raise locally for an error reply received on ``key``.

    ``rejected`` becomes :class:`CommandRejected` and ``fault`` becomes
    :class:`RuntimeFault`, each with the remote message unchanged; anything
    else (including an error payload that is not ours) becomes
    :class:`BusError` carrying the remote text.
    """
    text = bytes(data or b"").decode("utf-8", errors="replace")
    try:
        d = json.loads(text)
    except json.JSONDecodeError:
        d = None
    if not (isinstance(d, Mapping) and isinstance(d.get("message"), str)):
        return BusError(f"{key}: error reply: {text or '(empty)'}")
    kind, message = d.get("kind"), d["message"]
    if kind == "rejected":
        return CommandRejected(message)
    if kind == "fault":
        return RuntimeFault(message)
    if kind == "denied":
        return Denied(f"{key}: denied: {message}")
    return BusError(f"{key}: the remote side failed ({d.get('type', kind)}): {message}")


# --------------------------------------------------------------------------- driving: claim


#: Largest step sequence number: an exact integer in every JSON reader (2**53).
MAX_SEQ = 2**53


def claimed_request(d: Any) -> tuple[Any, str | None, int | None]:
    """Split a mutating request into (the rest, its ``token``, its ``seq``).

    ``d`` is a decoded request payload; a payload that is not an object (or
    none) has neither. ``token`` must be a string and ``seq`` an integer from
    1 to :data:`MAX_SEQ` where present, else they read as absent: the node
    denies a request without a valid pair rather than parsing it further.
    The rest is ``d`` without both fields (for :func:`step_request_from_dict`).
    """
    if not isinstance(d, Mapping):
        return d, None, None
    rest = {k: v for k, v in d.items() if k not in ("token", "seq")}
    token = d.get("token")
    seq = d.get("seq")
    if not isinstance(token, str):
        token = None
    if isinstance(seq, bool) or not isinstance(seq, int) or not 1 <= seq <= MAX_SEQ:
        seq = None
    return rest, token, seq


def driven_step_request(command: RobotCommand | None, n: int, token: str,
                        seq: int) -> dict[str, Any]:
    """A step request of the claim holder: ``{"command", "n", "token", "seq"}``."""
    return {**step_request_to_dict(command, n), "token": token, "seq": int(seq)}


def step_reply_to_dict(state: RobotState, seq: int) -> dict[str, Any]:
    """A step reply: the RobotState (its ``time`` is the node's clock) plus the step's ``seq``."""
    return {**state_to_dict(state), "seq": int(seq)}


def step_reply_from_dict(d: Any, where: str) -> tuple[RobotState, int]:
    """Read a step reply: (RobotState, seq); BusError naming ``where`` and the field."""
    if not isinstance(d, Mapping):
        raise _fail(where, "reply", "a JSON object (RobotState and seq)", d)
    seq = d.get("seq")
    if isinstance(seq, bool) or not isinstance(seq, int):
        raise _fail(where, "reply.seq", "an integer (the step's sequence number)", seq)
    state = state_from_dict({k: v for k, v in d.items() if k != "seq"}, where, "reply")
    return state, seq


def claim_request_from_dict(d: Any, where: str) -> str:
    """Read a claim request ``{"driver": id}``: the driver's id (checked as a name by the node)."""
    d = _obj(d, where, "request", ("driver",))
    if not isinstance(d["driver"], str):
        raise _fail(where, "request.driver", "a string (the driver's id)", d["driver"])
    return d["driver"]


def claim_to_dict(token: str, driver: str, time: float) -> dict[str, Any]:
    """A claim reply: the token, the driver's id, ``seq`` 0 and the robot's clock (s)."""
    return {"token": token, "driver": driver, "seq": 0, "time": float_to_json(float(time))}


def claim_from_dict(d: Any, where: str) -> tuple[str, str, float]:
    """Read a claim reply ``{"token", "driver", "seq": 0, "time"}``: (token, driver, time)."""
    d = _obj(d, where, "claim", ("token", "driver", "seq", "time"))
    for field in ("token", "driver"):
        if not isinstance(d[field], str) or not d[field]:
            raise _fail(where, f"claim.{field}", "a non-empty string", d[field])
    if d["seq"] != 0 or isinstance(d["seq"], bool):
        raise _fail(where, "claim.seq", "0 (no step taken yet)", d["seq"])
    return d["token"], d["driver"], _num(d["time"], where, "claim.time")
