"""Surprise -> recovery end to end: heavy_object on the handover gives a load surprise and no other.

Slow: one episode, about 25-40 s on this machine (handover on dual_panda, heavy_object,
seed 0), checked for the issue-8 target (one surprise: the lift's ``skill:load``), the
re-prediction that explains the lift's wrist force, the learned mass and the task's success.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import forethought as ft

pytestmark = pytest.mark.slow


def test_a_heavy_column_is_one_load_surprise_the_reprediction_explains_the_rest(
        tmp_path: Path) -> None:
    trace = tmp_path / "handover-heavy.jsonl"
    result = ft.run_episode("handover", "dual_panda", scenario="heavy_object", seed=0,
                            trace=trace)
    assert result.success, (result.fault, result.failure, result.conditions)
    events = ft.read_trace(trace).events
    # One surprise: the lift weighs the column (1.0 kg real, 0.2 kg believed). The grasp's
    # loading phase ends at the same wrist reading in the belief and on the robot.
    surprises = [(e["state"], e["level"], e["channel"]) for e in events
                 if e["event"] == "surprise"]
    assert surprises == [("lift", 1, "skill:load")]
    masses = [e for e in events if e["event"] == "belief_update" and e["field"] == "mass"]
    assert [(e["object"], e["old"], e["reason"]) for e in masses] == [
        ("column", 0.2, "skill:load")]
    assert masses[0]["new"] == pytest.approx(1.0, rel=0.1)
    # The lift re-predicted with the learned mass explains its wrist force, recorded as such.
    (again,) = [e for e in events if e["event"] == "reprediction"]
    assert again["path"] == "lift" and again["outcome"] == "success"
    assert again["learned"] == ["column.mass"] and "wrist_force:left" in again["explained"]
    explained = [e for e in events if e["event"] == "explained"]
    assert [e["channel"] for e in explained] == again["explained"]
    wrist = next(e for e in explained if e["channel"] == "wrist_force:left")
    assert wrist["magnitude"] > wrist["tolerance"], "it was a difference against the first one"
    assert abs(again["signals"]["wrist_force:left"][2] - wrist["observed"][2]) < wrist[
        "tolerance"]
    # Every later state was predicted with the learned mass: nothing else surprised.
    assert [r.path for r in result.states if r.surprises] == ["lift"]
    lift = next(r for r in result.states if r.path == "lift")
    assert [s.channel for s in lift.explained] == again["explained"]
