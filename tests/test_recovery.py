"""Surprise -> recovery (issue 10): the grasp's loading-phase bisection, the per-state policy."""

from __future__ import annotations

import pytest
from conftest_taskformat import skill_specs

from forethought.architecture.executor import learned_from
from forethought.architecture.interfaces.errors import TaskFormatError
from forethought.architecture.taskformat import parse_task_bytes
from forethought.architecture.taskformat.model import DEFAULT_SURPRISE_POLICY, SURPRISE_POLICIES
from forethought.skills.library.grasp import YIELD_BAND, yield_bisect
from forethought.statemachines import task_path

SPECS = skill_specs()
PICK = task_path("pick_and_place").read_text(encoding="utf-8")
LIFT = '<state id="lift" skill="lift" hand="primary">'

# --------------------------------------------------------------------------- yield_bisect


def reading(height: float, contact: float = 1e-4, weight: float = 9.8) -> float:
    """A stiff grasp: from 9 N of preload to hanging the whole weight within ``contact`` m."""
    share = min(max(height / contact, 0.0), 1.0)
    return 9.0 - share * (9.0 + weight)


def test_the_first_reading_past_the_target_that_is_close_enough_stops_the_yield() -> None:
    assert yield_bisect(0.0, None, 1e-4, -1.2, -1.0) == (0.0, None, None)


def test_an_overshoot_is_bisected_to_within_the_band_never_below_the_start() -> None:
    target = -0.5 * 0.2 * 9.81  # half a believed 0.2 kg; the object is 1 kg
    low, high, height = yield_bisect(0.0, None, 1e-4, reading(1e-4), target)
    assert (low, high, height) == (0.0, 1e-4, 5e-5)
    steps = 0
    while height is not None:
        at = height
        low, high, height = yield_bisect(low, high, at, reading(at), target)
        steps += 1
        assert height is None or low <= height <= (high or 0.0)
    assert abs(reading(at) - target) <= YIELD_BAND
    assert 0.0 <= at < 1e-4 and steps <= 12


def test_a_bracket_finer_than_the_resolution_stops_where_the_hand_is() -> None:
    # A contact so stiff that no height reads within the band: the bisection gives up.
    low, high, height = 0.0, 1e-4, 5e-5
    for _ in range(40):
        if height is None:
            break
        at = height
        low, high, height = yield_bisect(low, high, at, reading(at, contact=1e-9), -1.0)
    assert height is None and high is not None and high - low < 2e-6


# --------------------------------------------------------------------------- on_surprise


def test_a_state_takes_its_surprise_policy_from_the_task() -> None:
    task = parse_task_bytes(PICK.replace(LIFT, LIFT[:-1] + ' on_surprise="update">').encode(),
                            "task.xml", SPECS)
    assert task.state("lift").on_surprise == "update"
    assert task.state("release").on_surprise == DEFAULT_SURPRISE_POLICY == "repredict"
    assert set(SURPRISE_POLICIES) == {"repredict", "update", "record"}


def test_a_bad_surprise_policy_is_a_located_error_listing_the_policies() -> None:
    text = PICK.replace(LIFT, LIFT[:-1] + ' on_surprise="repredit">')
    with pytest.raises(TaskFormatError) as info:
        parse_task_bytes(text.encode(), "task.xml", SPECS)
    line = text[:text.index('on_surprise="repredit"')].count("\n") + 1
    messages = [str(d) for d in info.value.diagnostics]
    assert len(messages) == 1, messages
    assert messages[0].startswith(f"task.xml:{line}:"), messages
    assert "on_surprise" in messages[0] and "repredit" in messages[0]
    assert all(p in messages[0] for p in SURPRISE_POLICIES), messages


def test_only_a_learned_model_quantity_calls_for_a_reprediction() -> None:
    position = {"object": "cube", "field": "position", "old": [0, 0, 0], "new": [0, 0, 0.01],
                "reason": "object_position:cube", "how": "snapped"}
    mass = {"object": "cube", "field": "mass", "old": 0.1, "new": 0.5,
            "reason": "skill:load", "how": "estimated"}
    assert learned_from([position]) == set()
    assert learned_from([position, mass]) == {"skill:load"}
    both = dict(mass, reason="wrist_force:left,wrist_force:right")
    assert learned_from([both]) == {"wrist_force:left", "wrist_force:right"}
