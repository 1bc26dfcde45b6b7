"""The JSONL trace: writing, flushing per line, reading truncated files, stripping wall time."""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from forethought.architecture.interfaces import Pose, Surprise
from forethought.architecture.interfaces.errors import InputError
from forethought.architecture.trace import (
    EVENT_NAMES,
    TraceWriter,
    json_float,
    read_trace,
    strip_wall,
    to_json,
)

START = {"format": "1", "task": "pick_place", "embodiment": "panda", "seed": 3,
         "versions": {"forethought": "0.1.0"}, "wall_clock": 1.7e9}


def write_episode(path: Path, wall: float) -> None:
    with TraceWriter(path) as w:
        w.write("episode_start", **{**START, "wall_clock": wall})
        w.write("state_enter", path="grasp", skill="haptic_grasp", wall_time=wall + 1)
        w.write("prediction", path="grasp", outcome="success",
                signals={"width": np.float64(0.05), "q": np.arange(3.0), "wall_ms": wall})
        w.write("episode_end", success=True, sim_time=4.5, wall_time=wall + 2)


def test_event_names_are_the_executors() -> None:
    assert EVENT_NAMES == ("episode_start", "state_enter", "prediction", "samples", "outcome",
                           "surprise", "belief_update", "reprediction", "explained",
                           "state_exit", "episode_end")


def test_each_line_is_flushed_and_readable_while_the_writer_is_open(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    w = TraceWriter(path)
    w.write("episode_start", **START)
    w.write("state_enter", path="reach", skill="reach")
    # Another reader (a separate file handle) sees both lines before close.
    trace = read_trace(path)
    assert [e["event"] for e in trace.events] == ["episode_start", "state_enter"]
    assert [e["seq"] for e in trace.events] == [0, 1]
    assert trace.truncated and not trace.torn_line  # no episode_end yet
    w.write("episode_end", success=False, sim_time=1.0, wall_time=0.1)
    assert not read_trace(path).truncated
    w.close()
    w.close()  # idempotent
    assert w.closed
    with pytest.raises(ValueError, match="closed"):
        w.write("state_enter", path="x")


def test_lines_are_strict_json_with_event_and_seq_first(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    write_episode(path, wall=100.0)
    lines = path.read_text().splitlines()
    assert len(lines) == 4
    first = json.loads(lines[0])
    assert list(first)[:2] == ["event", "seq"]
    assert json.loads(lines[2])["signals"] == {"width": 0.05, "q": [0.0, 1.0, 2.0],
                                               "wall_ms": 100.0}


def test_values_are_converted_to_plain_json() -> None:
    @dataclass
    class Thing:
        a: np.ndarray
        b: tuple[int, ...]

    surprise = Surprise("s", 1, "width", 0.05, 0.06, 0.01, 0.005)
    out = to_json({"i": np.int64(4), "b": np.bool_(True), "t": (1, 2), "set": {"z", "a"},
                   "pose": Pose((1.0, 2.0, 3.0)), "thing": Thing(np.ones(2), (1,)),
                   "surprise": surprise, "path": Path("/x/y")})
    assert out == {"i": 4, "b": True, "t": [1, 2], "set": ["a", "z"],
                   "pose": {"position": [1.0, 2.0, 3.0], "orientation": [0.0, 0.0, 0.0, 1.0]},
                   "thing": {"a": [1.0, 1.0], "b": [1]}, "surprise": surprise.as_dict(),
                   "path": "/x/y"}
    assert type(out["i"]) is int and type(out["b"]) is bool
    with pytest.raises(TypeError, match=r"trace field x\.y: cannot write a value of type object"):
        to_json({"x": {"y": object()}})
    with pytest.raises(TypeError, match="keys must be strings"):
        to_json({1: 2})


def test_non_finite_floats_become_strings_and_back(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    with TraceWriter(path) as w:
        w.write("outcome", values=[math.nan, math.inf, -np.inf, 1.5])
    (event,) = read_trace(path).events
    assert event["values"] == ["NaN", "Infinity", "-Infinity", 1.5]
    back = [json_float(v) for v in event["values"]]
    assert math.isnan(back[0]) and back[1:] == [math.inf, -math.inf, 1.5]
    with pytest.raises(TypeError):
        json_float("inf")


def test_the_writer_refuses_what_is_not_a_record(tmp_path: Path) -> None:
    w = TraceWriter(tmp_path / "t.jsonl")
    with pytest.raises(ValueError, match="unknown trace event 'state_entered'"):
        w.write("state_entered", path="x")
    with pytest.raises(ValueError, match="field 'seq' is set by the writer"):
        w.write("outcome", seq=4)
    with pytest.raises(ValueError, match="needs the fields sim_time, wall_time"):
        w.write("episode_end", success=True)
    with pytest.raises(TypeError):
        w.write("outcome", value=object())
    assert w.seq == 0  # nothing was written
    w.close()
    assert (tmp_path / "t.jsonl").read_text() == ""
    extended = TraceWriter(tmp_path / "u.jsonl", events=(*EVENT_NAMES, "note"))
    assert extended.write("note", text="hello")["seq"] == 0
    extended.close()


def test_a_file_object_target_is_left_open() -> None:
    buf = io.StringIO()
    with TraceWriter(buf) as w:
        w.write("state_enter", path="a")
        w.write("state_exit", path="a", outcome="success", next="b")
    assert not buf.closed
    assert [json.loads(x)["seq"] for x in buf.getvalue().splitlines()] == [0, 1]


def test_a_torn_last_line_is_dropped_and_reported(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    write_episode(path, wall=1.0)
    data = path.read_bytes()
    cut = data[: len(data) - 20]  # the process died while writing episode_end
    path.write_bytes(cut)
    trace = read_trace(path)
    assert [e["event"] for e in trace.events] == ["episode_start", "state_enter", "prediction"]
    assert trace.truncated and trace.torn_line
    # A whole last line without its newline is a complete event.
    path.write_bytes(data.rstrip(b"\n"))
    trace = read_trace(path)
    assert len(trace.events) == 4 and not trace.truncated and not trace.torn_line
    assert trace.of("episode_end")[0]["success"] is True


def test_a_corrupt_middle_line_is_an_error_with_its_line(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    write_episode(path, wall=1.0)
    lines = path.read_text().splitlines()
    lines[1] = lines[1][:10]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read_trace(path)
    (d,) = info.value.diagnostics
    assert d.line == 2 and d.file == str(path)
    path.write_text('{"event": "episode_start"}\n[1, 2]\n')
    with pytest.raises(InputError, match=r":2:0: not a trace event"):
        read_trace(path)


def test_empty_trace_is_truncated(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    path.write_text("")
    trace = read_trace(path)
    assert trace.events == [] and trace.truncated and not trace.torn_line


def test_strip_wall_makes_equal_seeds_compare_equal(tmp_path: Path) -> None:
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    write_episode(a, wall=1.0)
    write_episode(b, wall=2.0)
    ea, eb = read_trace(a).events, read_trace(b).events
    assert ea != eb
    assert strip_wall(ea) == strip_wall(eb)
    stripped = strip_wall(ea)
    assert "wall_clock" not in stripped[0] and "wall_time" not in stripped[-1]
    assert stripped[2]["signals"] == {"width": 0.05, "q": [0.0, 1.0, 2.0]}  # nested too
    assert stripped[0]["seed"] == 3
    assert "wall_clock" in ea[0]  # the input is not modified
