"""The machine-readable results (docs/bench-json.md): the figures, the CLI, the suite's table.

The figures are checked on hand-written events (their arithmetic), then on
real episodes in one slow test: ``run --json`` on an episode that ends at its
first look (missing_object), and ``bench --suite`` of two scenarios for one
seed whose JSON is checked against its kept traces.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import pytest

from forethought.architecture.bench_suite import (
    PERTURBATIONS,
    belief_errors,
    field_error,
    matches,
    scenario_summary,
    summary_line,
    surprise_summary,
)
from forethought.architecture.cli import main
from forethought.architecture.interfaces import ExpectedSurprise
from forethought.architecture.trace import read_trace
from forethought.statemachines import task_path


def update(obj: str, field: str, old: Any, new: Any, how: str = "estimated") -> dict[str, Any]:
    return {"event": "belief_update", "object": obj, "field": field, "old": old, "new": new,
            "reason": "test", "how": how}


def surprise(level: int, channel: str, state: str = "lift") -> dict[str, Any]:
    return {"event": "surprise", "state": state, "level": level, "channel": channel,
            "magnitude": 2.0, "tolerance": 1.0}


def test_field_errors() -> None:
    assert field_error("mass", 0.45, 0.5) == pytest.approx(0.05)
    assert field_error("position", [0.0, 0.0, 0.0], [0.003, 0.004, 0.0]) == pytest.approx(0.005)
    assert field_error("size", [0.05, 0.05, 0.05], [0.07, 0.05, 0.06]) == pytest.approx(0.02)
    assert field_error("visible", False, False) == 0.0
    assert field_error("visible", True, False) == 1.0
    assert field_error("size", [0.05], [0.05, 0.05, 0.05]) is None  # not comparable


def test_belief_errors_take_the_last_update_and_say_never_updated() -> None:
    events = [update("cube", "mass", 0.1, 0.3), update("cube", "position", [0, 0, 0],
                                                       [0.1, 0.0, 0.025], "fused"),
              update("cube", "mass", 0.3, 0.48), update("ghost", "visible", True, False,
                                                        "removed")]
    cube = {"mass": 0.5, "friction": 1.0, "size": [0.05] * 3, "visible": True,
            "position": [0.1, 0.0, 0.03]}
    truth: dict[str, dict[str, Any]] = {"cube": cube, "ghost": {"visible": False}}
    err = belief_errors(events, truth)
    mass = err["cube"]["mass"]
    assert (mass["believed"], mass["true"], mass["updates"]) == (0.48, 0.5, 2)
    assert mass["error"] == pytest.approx(0.02) and mass["relative"] == pytest.approx(0.04)
    assert err["cube"]["position"]["error"] == pytest.approx(0.005)
    assert err["cube"]["friction"] is None and err["cube"]["size"] is None  # never estimated
    assert err["ghost"]["visible"]["error"] == 0.0 and err["ghost"]["mass"] is None


def test_surprise_summary_and_expectations() -> None:
    events = [surprise(1, "skill:load"), surprise(1, "skill:load", "carry"),
              surprise(3, "object_visible:cube", "(start)"), {"event": "outcome"}]
    s = surprise_summary(events)
    assert s["count"] == 3 and s["by_level"] == {"1": 2, "3": 1}
    assert s["by_channel"] == [{"level": 1, "channel": "skill:load", "count": 2},
                               {"level": 3, "channel": "object_visible:cube", "count": 1}]
    assert [e["state"] for e in s["events"]] == ["lift", "carry", "(start)"]
    expect = (ExpectedSurprise(3, "object_visible:*"),)
    assert matches(expect, 3, "object_visible:cube")
    assert not matches(expect, 1, "object_visible:cube")  # the level counts too
    assert not matches(expect, 3, "object_position:cube")


def test_summary_row_of_an_undetected_scenario() -> None:
    quiet = {"surprises": surprise_summary([]), "detected": False, "expected_surprises": 0,
             "success": True, "sim_time": 14.0,
             "belief_errors": {"cube": {"mass": None, "friction": None, "size": None,
                                        "position": {"error": 0.0021}, "visible": None}}}
    summary = scenario_summary([quiet, quiet], wall_time=20.0)
    assert summary["detected"] == 0 and summary["success"] == 2
    assert summary["worst_belief_error"]["position"] == pytest.approx(0.0021)
    row = summary_line("slippery_object", summary)
    assert row.split()[:4] == ["slippery_object", "0/2", "0/2", "2/2"]
    assert "n/a" in row and "2.1mm" in row


def test_bench_input_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["bench", "pick_and_place", "--embodiment", "panda", "--episodes", "1", "--json"]
    assert main([*args, "--suite", "perturbation"]) == 2
    assert "unknown suite 'perturbation' (did you mean 'perturbations'?)" in \
        capsys.readouterr().err
    assert main([*args, "--suite", "perturbations", "--only", "heavy_object,stuk_object"]) == 2
    err = capsys.readouterr()
    assert "'stuk_object' is not a scenario of suite 'perturbations' (did you mean " \
           "'stuck_object'?)" in err.err
    assert err.out == ""  # no document after bad input
    assert main([*args, "--only", "heavy_object"]) == 2
    assert "give --suite too" in capsys.readouterr().err


def _check_against_trace(episode: dict[str, Any], events: list[dict[str, Any]]) -> None:
    """The episode's figures are the trace's."""
    end = events[-1]
    assert end["event"] == "episode_end"
    assert episode["success"] == end["success"] and episode["outcome"] == end["outcome"]
    assert episode["sim_time"] == pytest.approx(end["sim_time"])
    seen = [e for e in events if e["event"] == "surprise"]
    assert episode["surprises"]["count"] == len(seen)
    by_channel = Counter((e["level"], e["channel"]) for e in seen)
    assert {(c["level"], c["channel"]): c["count"]
            for c in episode["surprises"]["by_channel"]} == dict(by_channel)
    for obj, fields in episode["belief_errors"].items():
        for field, entry in fields.items():
            ups = [e for e in events if e["event"] == "belief_update"
                   and e["object"] == obj and e["field"] == field]
            if not ups:
                assert entry is None, (obj, field)
                continue
            assert entry["believed"] == ups[-1]["new"] and entry["updates"] == len(ups)


def _run_json_on_stdout_only(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # missing_object ends at its first look (about 1 s): a real episode, cheaply.
    trace = tmp_path / "run" / "t.jsonl"
    code = main(["run", "pick_and_place", "--embodiment", "panda", "--scenario",
                 "missing_object", "--json", "--trace", str(trace)])
    out = capsys.readouterr()
    assert code == 1  # a clean task failure
    doc = json.loads(out.out)  # stdout is the document and nothing else
    assert "result: FAILED" in out.err
    assert (doc["format"], doc["command"], doc["scenario"]) == (1, "run", "missing_object")
    ep = doc["episode"]
    assert ep["trace"] == str(trace) and not ep["success"] and ep["detected"]
    assert ep["surprises"]["by_channel"] == [
        {"level": 3, "channel": "object_visible:cube", "count": 1}]
    assert ep["expected_surprises"] == 1
    vis = ep["belief_errors"]["cube"]["visible"]
    assert (vis["believed"], vis["true"], vis["error"]) == (False, False, 0.0)
    _check_against_trace(ep, read_trace(trace).events)


@pytest.mark.slow
def test_json_documents_match_the_traces(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    """``run --json`` of missing_object, then ``bench --suite`` of two scenarios for seed 0
    (about 20 s in all): heavy_object (a mass estimate, a success) and missing_object (a
    level-3 surprise, a clean failure)."""
    _run_json_on_stdout_only(tmp_path, capsys)
    code = main(["bench", "pick_and_place", "--embodiment", "panda", "--episodes", "1",
                 "--suite", "perturbations", "--only", "missing_object,heavy_object",
                 "--json", "--keep-traces", str(tmp_path)])
    out = capsys.readouterr()
    assert code == 1  # missing_object fails
    doc = json.loads(out.out)
    assert "suite 'perturbations'" in out.err and "heavy_object" in out.err
    assert doc["suite"] == "perturbations" and doc["seeds"] == [0]
    names = [s["name"] for s in doc["scenarios"]]
    assert names == [n for n in PERTURBATIONS if n in ("missing_object", "heavy_object")]
    heavy, missing = doc["scenarios"]
    for entry in (heavy, missing):
        (ep,) = entry["episodes"]
        _check_against_trace(ep, read_trace(ep["trace"]).events)
        s = entry["summary"]
        assert s["episodes"] == 1 and s["detected"] == int(ep["detected"])
        assert s["success"] == int(ep["success"]) and s["wall_time"] >= ep["wall_time"] > 0
    (h,) = heavy["episodes"]
    assert h["success"] and heavy["expect"] == [{"level": 1, "channel": "skill:load"}]
    assert any(c["channel"] == "skill:load" for c in h["surprises"]["by_channel"])
    mass = h["belief_errors"]["cube"]["mass"]
    assert mass["true"] == pytest.approx(0.5)  # five times the believed 0.1 kg
    assert mass["relative"] == pytest.approx(abs(mass["believed"] - 0.5) / 0.5)
    assert heavy["summary"]["worst_belief_error"]["mass"] == pytest.approx(mass["relative"])
    assert math.isfinite(h["belief_errors"]["cube"]["position"]["error"])
    (m,) = missing["episodes"]
    assert not m["success"] and missing["summary"]["detected_as_expected"] == 1


def test_a_suite_scenario_that_does_not_fit_the_task_is_reported(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # A second cube where extra_object's stranger would stand (4 cm off the first's +x side).
    text = Path(task_path("pick_and_place")).read_text()
    text = text.replace('<marker name="goal"', '<object name="neighbour" shape="box" '
                        'size="0.05 0.05 0.05" mass="0.1" friction="1.0" '
                        'position="0.19 0.0 0.025" rpy="0 0 0"/>\n    <marker name="goal"')
    task = tmp_path / "crowded.xml"
    task.write_text(text)
    code = main(["bench", str(task), "--embodiment", "panda", "--episodes", "1", "--suite",
                 "perturbations", "--only", "extra_object", "--json"])
    out = capsys.readouterr()
    assert code == 1  # no episode of it succeeded, and nothing crashed
    (entry,) = json.loads(out.out)["scenarios"]
    assert entry["episodes"] == [] and entry["summary"] is None
    assert "obstacle 'stranger'" in entry["error"] and "inside neighbour" in entry["error"]
    assert "extra_object       not run: scenario 'extra_object'" in out.err
