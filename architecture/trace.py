"""The episode trace: JSONL, one event a line, flushed as it is written (DESIGN.md, "Trace").

Every line is one JSON object ``{"event": name, "seq": n, ...fields}``;
``seq`` counts the events of one writer from 0. The executor writes, in order:

==============  =============================================================
event           fields (besides ``event`` and ``seq``)
==============  =============================================================
episode_start   ``format`` (trace format), ``task``, ``embodiment``, ``seed``,
                ``versions`` (forethought, pybullet, zenoh, py_trees, ...) and any
                others (scenario, ...)
state_enter     the state's path, skill, parameters, ...
prediction      the predicted outcome and signals
samples         ``path``, ``phase`` (``predicted`` after the prediction,
                ``acted`` after the outcome), ``n``, and the time series the
                skill's control loop read, one row per control period:
                ``time`` (n,) s, ``q`` {arm: (n, joints)} rad, ``width``
                {arm: (n,)} m (:mod:`architecture.samples`)
outcome         the actual outcome and signals
surprise        :meth:`Surprise.as_dict` fields
belief_update   what changed in the belief
reprediction    the state run again in the belief with what it learned (docs/surprises.md)
explained       a would-be surprise the reprediction explains (:meth:`Surprise.as_dict`)
state_exit      path, outcome, next state
episode_end     ``success`` (bool), ``sim_time`` (s), ``wall_time`` (s), ...
==============  =============================================================

Conventions:

* **Wall-clock fields are named with a ``wall`` prefix** (``wall_time``,
  ``wall_clock``, ``wall_predict_s``...): they are the only fields allowed to
  differ between two runs with the same seed, and :func:`strip_wall` removes
  exactly them before a determinism comparison.
* Values are converted to plain JSON: numpy arrays and tuples become lists,
  numpy scalars Python numbers, dataclasses (and objects with ``as_dict()``)
  objects, sets sorted lists, paths strings. Other types are a ``TypeError``
  naming the field, never silently ``str()``-ed.
* **Non-finite floats are written as the strings** ``"NaN"``, ``"Infinity"``
  and ``"-Infinity"``, so that every line is strict JSON (``allow_nan=False``)
  and no information is lost (``null`` could not tell NaN from infinity). The
  reader leaves them as strings; :func:`json_float` turns one back into a float
  (both directions are :mod:`architecture.interfaces.json_floats`, shared with
  the bus).
* A trace without its ``episode_end`` is truncated (the process died); every
  complete line in it is still readable, and a torn last line is dropped
  (:func:`read_trace`).
"""

from __future__ import annotations

import dataclasses
import json
import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from forethought.architecture.interfaces.errors import Diagnostic, InputError

# json_float is the trace reader's way back from "NaN"/"Infinity" to floats.
from forethought.architecture.interfaces.json_floats import float_to_json
from forethought.architecture.interfaces.json_floats import json_float as json_float

TRACE_FORMAT = "1"

EVENT_NAMES: tuple[str, ...] = (
    "episode_start",
    "state_enter",
    "prediction",
    "samples",
    "outcome",
    "surprise",
    "belief_update",
    "reprediction",
    "explained",
    "state_exit",
    "episode_end",
)

# Fields without which an event is not a record of the episode (the writer refuses it).
REQUIRED_FIELDS: Mapping[str, tuple[str, ...]] = {
    "episode_start": ("format", "task", "embodiment", "seed", "versions"),
    "episode_end": ("success", "sim_time", "wall_time"),
    "samples": ("path", "phase", "time", "q", "width"),
}

RESERVED_FIELDS = ("event", "seq")
WALL_PREFIX = "wall"

def to_json(value: Any, where: str = "") -> Any:
    """``value`` as plain JSON data (dict, list, str, int, float, bool, None).

    Non-finite floats become ``"NaN"``, ``"Infinity"``, ``"-Infinity"``.
    ``where`` names the field in the ``TypeError`` raised for an unsupported type.
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float_to_json(float(value))
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "biu" or (value.dtype.kind == "f" and np.isfinite(value).all()):
            return value.tolist()  # plain numbers already: no walk (sample arrays are large)
        return to_json(value.tolist(), where)
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"trace field {where or '<top>'}: keys must be strings, "
                                f"got {type(k).__name__} {k!r}")
            out[k] = to_json(v, f"{where}.{k}" if where else k)
        return out
    if isinstance(value, list | tuple):
        return [to_json(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, set | frozenset):
        return [to_json(v, f"{where}[]") for v in sorted(value)]
    if isinstance(value, Path):
        return str(value)
    as_dict = getattr(value, "as_dict", None)
    if callable(as_dict):
        return to_json(as_dict(), where)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_json({f.name: getattr(value, f.name) for f in dataclasses.fields(value)},
                       where)
    raise TypeError(f"trace field {where or '<top>'}: cannot write a value of type "
                    f"{type(value).__name__} as JSON; convert it to numbers, strings, lists "
                    "or dicts")


class TraceWriter:
    """Write trace events to a JSONL file, one line per event, flushed after each line.

    ``target`` is a path (the file is created, or truncated, and closed by
    :meth:`close`) or an open text file (left open: its owner closes it).
    ``events`` is the vocabulary of event names accepted (default
    :data:`EVENT_NAMES`). Safe to call from several threads.

    Flushing hands every line to the operating system at once, so a reader (or
    a post-mortem after a crash of this process) sees every complete event;
    it does not ``fsync`` (a power cut may still lose the last lines).
    """

    def __init__(self, target: str | Path | IO[str], *,
                 events: Iterable[str] = EVENT_NAMES) -> None:
        self.events = frozenset(events)
        self._lock = threading.Lock()
        self._seq = 0
        self._owns = isinstance(target, str | Path)
        if isinstance(target, str | Path):
            path = Path(target)
            path.parent.mkdir(parents=True, exist_ok=True)
            self._file: IO[str] = path.open("w", encoding="utf-8")
            self.name = str(path)
        else:
            self._file = target
            self.name = str(getattr(target, "name", "<stream>"))
        self._closed = False

    @property
    def seq(self) -> int:
        """The ``seq`` the next event will get (= events written so far)."""
        return self._seq

    @property
    def closed(self) -> bool:
        return self._closed

    def write(self, event: str, **fields: Any) -> dict[str, Any]:
        """Write one event; return the record as written (plain JSON data).

        Raises ``ValueError`` for an unknown event name, a reserved field name
        (``event``, ``seq``), a missing required field (:data:`REQUIRED_FIELDS`)
        or a closed writer, and ``TypeError`` for a value with no JSON form;
        nothing is written then.
        """
        if event not in self.events:
            known = ", ".join(sorted(self.events))
            raise ValueError(f"unknown trace event '{event}'; known events: {known}")
        for name in RESERVED_FIELDS:
            if name in fields:
                raise ValueError(f"trace event '{event}': field '{name}' is set by the writer")
        missing = [f for f in REQUIRED_FIELDS.get(event, ()) if f not in fields]
        if missing:
            raise ValueError(f"trace event '{event}' needs the fields {', '.join(missing)}")
        body = to_json(fields)
        with self._lock:
            if self._closed:
                raise ValueError(f"trace writer for {self.name} is closed")
            record = {"event": event, "seq": self._seq, **body}
            line = json.dumps(record, allow_nan=False, separators=(",", ":"))
            self._file.write(line + "\n")  # one call: a crash tears at most this line
            self._file.flush()
            self._seq += 1
        return record

    def close(self) -> None:
        """Stop writing; close the file if this writer opened it. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._owns:
                self._file.close()
            else:
                self._file.flush()

    def __enter__(self) -> TraceWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class Trace:
    """The events of a trace file as read back.

    ``truncated``: the episode's record is incomplete: its last event is not
    ``episode_end`` (or there are no events), or ``torn_line``: the file ended
    in the middle of a line, which was dropped.
    """

    events: list[dict[str, Any]]
    truncated: bool
    torn_line: bool = False

    def of(self, event: str) -> list[dict[str, Any]]:
        """The events named ``event``, in order."""
        return [e for e in self.events if e.get("event") == event]


def read_trace(path: str | Path) -> Trace:
    """Read every complete line of a JSONL trace.

    A last line without its newline that is not a whole JSON object is a torn
    write and is dropped (``torn_line``). Any other line that is not a JSON
    object with a string ``event`` raises :class:`InputError` with its
    ``FILE:LINE:COL``. Blank lines are skipped.
    """
    shown = str(path)
    data = Path(path).read_bytes()
    chunks = data.split(b"\n")
    last_complete = data.endswith(b"\n") or not data
    if last_complete:
        chunks = chunks[:-1]  # the empty string after the final newline
    events: list[dict[str, Any]] = []
    torn = False
    for number, chunk in enumerate(chunks, 1):
        if not chunk.strip():
            continue
        is_tail = number == len(chunks) and not last_complete
        try:
            record = json.loads(chunk.decode("utf-8"))
            if not isinstance(record, dict) or not isinstance(record.get("event"), str):
                raise ValueError("not a JSON object with a string 'event'")
        except (ValueError, UnicodeDecodeError) as exc:
            if is_tail:
                torn = True
                break
            col = getattr(exc, "colno", 0)
            raise InputError("", [Diagnostic(shown, number, col,
                                             f"not a trace event: {exc}")]) from None
        events.append(record)
    ended = bool(events) and events[-1].get("event") == "episode_end"
    return Trace(events=events, truncated=torn or not ended, torn_line=torn)


def strip_wall(events: Any) -> Any:
    """A copy of ``events`` without any dict key starting with ``wall``, at any depth.

    What remains must be identical between two episodes run with the same seed.
    """
    if isinstance(events, Mapping):
        return {k: strip_wall(v) for k, v in events.items()
                if not (isinstance(k, str) and k.startswith(WALL_PREFIX))}
    if isinstance(events, list | tuple):
        return [strip_wall(v) for v in events]
    return events
