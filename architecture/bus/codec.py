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
    step request      {"command": RobotCommand | null, "n": int}  (n optional, default 1,
                       at most 1 s of control periods: info's "max_step_periods")
                      plus the driver's "token" and "seq" (the claim, at the end)
    step reply        RobotState plus "seq": int (the step's sequence number)
    error reply       {"kind": "rejected" | "fault" | "denied" | "busy" | "bus" | "input" | "error",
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

Bounded input (issue 9). Whatever a peer sends, :func:`loads` refuses it with
a located :class:`BusError` before it can cost much: a payload longer than
the caller's ``max_bytes`` (the services' :data:`MAX_REQUEST_BYTES`) before it
is copied out of zenoh or parsed; nesting deeper than :data:`MAX_DEPTH`
before the parser recurses; a number literal longer than
:data:`MAX_NUMBER_CHARS` (Python parses huge integers in quadratic time and
refuses those over 4300 digits) or a float literal beyond the float range
(``1e400``); an object with a duplicated key. The message names the field
path of the offending value (``request.command.arms.arm.q[2]``). ``n`` of a
step request is at most one second of control periods of the robot
(:func:`max_step_periods`).
"""

from __future__ import annotations

import json
import math
import re
import threading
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


#: Largest request payload (bytes) a service decodes; a longer one is refused unread.
#: A step request for two 7-joint arms with grippers weighs about 730 bytes
#: (bench_bus --hostile prints the figures): a margin of almost a hundred.
MAX_REQUEST_BYTES = 64 * 1024

#: Deepest nesting of JSON arrays and objects in any payload. The deepest
#: message of the protocol nests 5 levels (a step request's arm targets), the
#: trace events published on the bus fewer than 8; the parser recurses once per
#: level.
MAX_DEPTH = 32

#: Longest number literal (characters, sign and exponent included). A double
#: needs at most 24 in its shortest form; a longer literal is padding or an
#: attack (a 5,000-digit integer costs the parser milliseconds, and Python's
#: ``int`` refuses more than 4300 digits).
MAX_NUMBER_CHARS = 64

_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"')
_NOT_BRACKETS = bytes(sorted(set(range(256)) - set(b"[]{}")))
# Number characters, classified by bytes.translate (C speed, unlike a regular
# expression here): digits "1", signs "s", "." ".", exponents "e", the rest " ".
# An exponent of three digits or more, or a run of number characters longer
# than a number may be, is then a substring search; only if one is found do
# the (slower, per-number) parse hooks run.
_NUMBER_CLASSES = bytes(
    ord("1") if 48 <= b <= 57 else ord("s") if b in b"+-" else ord(".") if b == ord(".")
    else ord("e") if b in b"eE" else ord(" ") for b in range(256))
_ANY_NUMBER_CHAR = bytes(ord("1") if b in b"1se." else b for b in range(256))
_LONG_RUN = b"1" * (MAX_NUMBER_CHARS + 1)


def _suspect_numbers(data: bytes) -> bool:
    """Whether ``data`` may hold a number literal too long or beyond the float range.

    Errs towards True (strings are not told apart from numbers): then the
    exact checks of the parse hooks decide.
    """
    classes = data.translate(_NUMBER_CLASSES)
    if b"e111" in classes or b"es111" in classes:
        return True
    return len(classes) > MAX_NUMBER_CHARS and _LONG_RUN in classes.translate(_ANY_NUMBER_CHAR)


def loads(data: bytes | bytearray | memoryview | None, where: str, *, root: str = "payload",
          max_bytes: int | None = None) -> Any:
    """Decode one UTF-8 JSON payload, within the limits of this module.

    Parameters
    ----------
    data : bytes-like or None
        The payload.
    where : str
        The key expression it came on; every error message starts with it.
    root : str
        Name of the whole document in field paths (``request``, ``reply``...).
    max_bytes : int, optional
        Longest payload accepted (bytes); ``None`` for no cap (replies and
        samples, whose size the peer we asked chose).

    Raises
    ------
    BusError
        Empty, oversized, not UTF-8, not JSON, nested deeper than
        :data:`MAX_DEPTH`, a number literal too long or beyond the float
        range, or a duplicated key; located by field path where it has one.
    """
    if data is None or len(data) == 0:
        raise BusError(f"{where}: empty payload, expected a JSON document")
    if max_bytes is not None and len(data) > max_bytes:
        raise BusError(payload_too_large(where, len(data), max_bytes))
    raw = bytes(data)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BusError(f"{where}: payload is not UTF-8 text ({exc})") from None
    # Counting the opening brackets bounds the depth: most payloads need no scan.
    if raw.count(b"[") + raw.count(b"{") > MAX_DEPTH and (depth := nesting_depth(raw)) > MAX_DEPTH:
        raise BusError(f"{where}: {root}: nested {depth} levels deep; at most {MAX_DEPTH} "
                       "levels of arrays and objects")
    issues: list[_Refused] = []
    _parsing.issues = issues
    # Every literal short and every exponent small: the parser's own numbers will do.
    decoder = _CHECKING_NUMBERS if _suspect_numbers(raw) else _CHECKING_KEYS
    try:
        value = decoder.decode(text)
    except json.JSONDecodeError as exc:
        raise BusError(f"{where}: payload is not JSON: {exc.msg} at line {exc.lineno} "
                       f"column {exc.colno}") from None
    if issues:
        path = _path_of(value, issues[0], root) or root
        raise BusError(f"{where}: {path}: {issues[0].reason}")
    return value


def payload_too_large(where: str, size: int, limit: int) -> str:
    """The message refusing a payload of ``size`` bytes over ``limit`` on ``where``."""
    return (f"{where}: payload of {size} bytes is larger than the limit of {limit} bytes; "
            "nothing of it was read")


def nesting_depth(data: bytes) -> int:
    """How deep the arrays and objects of a JSON text nest; brackets in strings do not count.

    No recursion and no Python loop over the text (a regular expression drops
    the strings, ``bytes.translate`` keeps the brackets, numpy sums them), so
    it can run before the parser does. Unbalanced text gives some number; the
    parser rejects it anyway.
    """
    brackets = _STRING.sub(b"", data).translate(None, _NOT_BRACKETS)
    if not brackets:
        return 0
    codes = np.frombuffer(brackets, dtype=np.uint8)
    steps = np.where((codes == ord("[")) | (codes == ord("{")), 1, -1)
    return int(np.cumsum(steps).max())


class _Refused:
    """Stands in the parsed document for a refused value until its path is known."""

    __slots__ = ("reason",)

    def __init__(self, reason: str) -> None:
        self.reason = reason


#: The refusals of the document being parsed by this thread (the hooks of the
#: shared decoders below cannot take arguments).
_parsing = threading.local()


def _refuse(reason: str) -> _Refused:
    marker = _Refused(reason)
    _parsing.issues.append(marker)
    return marker


def _int(text: str) -> int | _Refused:
    if len(text) > MAX_NUMBER_CHARS:
        return _refuse(f"integer literal of {len(text)} characters; numbers may have "
                       f"at most {MAX_NUMBER_CHARS}")
    return int(text)


def _float(text: str) -> float | _Refused:
    if len(text) > MAX_NUMBER_CHARS:
        return _refuse(f"number literal of {len(text)} characters; numbers may have "
                       f"at most {MAX_NUMBER_CHARS}")
    value = float(text)
    if math.isinf(value):  # a finite literal that overflows; infinity is spelt "Infinity"
        return _refuse(f"number {text} is beyond the float range (write \"Infinity\" "
                       "for an infinite value)")
    return value


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any] | _Refused:
    d = dict(pairs)
    if len(d) == len(pairs):
        return d
    seen: set[str] = set()
    dup = ""
    for k, _ in pairs:
        if k in seen:
            dup = k
            break
        seen.add(k)
    return _refuse(f"duplicate field {dup!r}; each field may appear once")


# Built once: json.loads with hooks builds a decoder per call, which costs more
# than parsing a step reply.
_CHECKING_KEYS = json.JSONDecoder(object_pairs_hook=_object)
_CHECKING_NUMBERS = json.JSONDecoder(object_pairs_hook=_object, parse_int=_int,
                                     parse_float=_float)


def _path_of(value: Any, target: _Refused, path: str) -> str | None:
    """The field path of ``target`` inside ``value`` (depth-first, document order)."""
    if value is target:
        return path
    items: Any = ()
    if isinstance(value, dict):
        items = ((f"{path}.{k}", v) for k, v in value.items())
    elif isinstance(value, list):
        items = ((f"{path}[{i}]", v) for i, v in enumerate(value))
    for sub, v in items:
        found = _path_of(v, target, sub)
        if found is not None:
            return found
    return None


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


#: Most simulated (or real) time one step request may advance, s. The episode
#: steps one control period at a time; a request for thousands of periods would
#: keep the node busy, and every other client waiting, for seconds.
MAX_STEP_SECONDS = 1.0

#: Most control periods any step request may advance, whatever the control
#: period (1 s at 1 kHz); a node's own limit is :func:`max_step_periods`.
MAX_STEP_PERIODS = 1000


def max_step_periods(control_dt: float, seconds: float = MAX_STEP_SECONDS) -> int:
    """How many control periods of ``control_dt`` s fit in ``seconds`` (at least 1).

    Capped at :data:`MAX_STEP_PERIODS`. A panda at 30 Hz control may step 30
    periods per request.
    """
    if not (math.isfinite(control_dt) and control_dt > 0.0):
        raise ValueError(f"control_dt: expected a positive number of seconds, got {control_dt!r}")
    # The epsilon keeps 1.0 / (1 / 30) from flooring to 29.
    return max(1, min(MAX_STEP_PERIODS, math.floor(seconds / control_dt + 1e-9)))


def step_request_to_dict(command: RobotCommand | None, n: int = 1) -> dict[str, Any]:
    return {"command": command_to_dict(command), "n": int(n)}


def step_request_from_dict(d: Any, where: str,
                           max_n: int = MAX_STEP_PERIODS) -> tuple[RobotCommand | None, int]:
    """Read ``{"command": ..., "n": int}``; ``n`` defaults to 1, from 1 to ``max_n``."""
    d = _obj(d, where, "request", ("command",), ("n",))
    n = d.get("n", 1)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= max_n:
        raise _fail(where, "request.n",
                    f"an integer from 1 to {max_n} (control periods to advance, at most "
                    f"{MAX_STEP_SECONDS:g} s)", n)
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


class Busy(BusError):
    """A request the robot node refused unread because that key's queue was full (kind
    ``busy``): it was never queued nor counted, so the sender may send it again."""


#: error-reply kinds, most specific class first
_KINDS: tuple[tuple[type[BaseException], str], ...] = (
    (CommandRejected, "rejected"),
    (RuntimeFault, "fault"),
    (Denied, "denied"),
    (Busy, "busy"),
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
    if kind == "busy":
        return Busy(message)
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
