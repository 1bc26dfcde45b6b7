"""Two-hand tasks end to end (runner over zenoh, belief predicted, robot acted, perceived).

Slow: about 90 s together on this machine (handover on dual_panda about 57 s,
through panda's substitution about 33 s). bimanual_carry's one episode is
tests/test_bimanual_carry_episode.py's.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from forethought.architecture.cli import main
from forethought.architecture.trace import read_trace

pytestmark = pytest.mark.slow


def run(tmp_path: Path, task: str, robot: str) -> tuple[int, list[dict]]:
    trace = tmp_path / f"{task}-{robot}.jsonl"
    code = main(["run", task, "--embodiment", robot, "--trace", str(trace), "--quiet"])
    t = read_trace(trace)
    assert not t.truncated
    return code, t.events


def acted(evs: list[dict]) -> list[dict]:
    return [e for e in evs if e["event"] == "outcome" and not e["skipped"]]


def test_handover_on_dual_panda_left_hand_to_right_without_surprises(tmp_path):
    code, evs = run(tmp_path, "handover", "dual_panda")
    assert code == 0 and evs[-1]["success"] is True, evs[-1]
    assert [e for e in evs if e["event"] == "surprise"] == []
    enter = next(e for e in evs if e["event"] == "state_enter" and e["path"] == "handover")
    assert enter["arms"] == {"giver": "left", "taker": "right"}
    out = {e["path"]: e for e in acted(evs)}
    assert out["handover"]["outcome"] == "success"
    # Both hands' channels are perceived after the handover; only the right one holds.
    sig = out["handover"]["signals"]
    assert min(sig["tactile:right"]) > 1.0 and max(sig["tactile:left"]) < 0.5
    # The column went from the left of the table (y = 0.3) onto the base (y = -0.05).
    first = acted(evs)[0]["signals"]["object_position:column"]
    last = acted(evs)[-1]["signals"]["object_position:column"]
    assert first[1] > 0.25 and abs(last[1] + 0.05) < 0.03 and last[2] > 0.14
    assert [e["path"] for e in evs if e["event"] == "prediction"] == list(out)


def test_handover_on_one_arm_runs_the_substitution_and_succeeds(tmp_path):
    code, evs = run(tmp_path, "handover", "panda")
    assert code == 0 and evs[-1]["success"] is True, evs[-1]
    paths = [e["path"] for e in acted(evs)]
    assert [p for p in paths if p.startswith("handover/")] == [
        "handover/1_place", "handover/2_release", "handover/3_retreat", "handover/4_reach",
        "handover/5_reach", "handover/6_haptic_grasp", "handover/7_lift"]
    # Any surprise is a sensor value outside tolerance (level 1), none an outcome.
    assert all(e["level"] == 1 for e in evs if e["event"] == "surprise")
