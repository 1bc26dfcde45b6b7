"""Comparison of perceived with predicted signals: tolerances and surprise levels (no physics)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from forethought.architecture.interfaces import SensorNoise, SignalSpec, Surprise
from forethought.skills import registry
from forethought.world_model.compare import (
    ModelFloors,
    Tolerances,
    difference_magnitude,
    max_level,
    unknown_contacts,
)
from forethought.world_model.compare import compare as compare_signals

NOISE = SensorNoise(vision_position=0.002, joint_position=0.0, force=0.2)


#: The declared signals of the shipped skills whose channels predicted_signals() holds.
SIGNALS = {s.name: s for name in ("reach", "haptic_grasp", "lift")
           for s in registry.get(name).spec.signals}


def compare(state: str, predicted: dict[str, Any], observed: dict[str, Any], tol: Tolerances,
            **kw: Any) -> list[Surprise]:
    """``world_model.compare`` with the skill signals declared as the shipped skills do."""
    return compare_signals(state, predicted, observed, tol, signals=SIGNALS.values(),
                                  **kw)


def tolerances(std: float = 0.005) -> Tolerances:
    return Tolerances(vision_position=NOISE.vision_position, force=NOISE.force,
                      position_std={"cube": std, "peg": std})


def predicted_signals() -> dict[str, Any]:
    """What a belief predicts after a lift of a 0.1 kg cube (values like a measured run)."""
    return {
        "outcome": "success",
        "duration": 2.35,
        "skill:load": 2.31,
        "skill:tip_error": 2e-5,
        "skill:lengthened": 0.0,
        "object_visible:cube": True,
        "object_position:cube": [0.1, 0.0, 0.175],
        "object_visible:peg": True,
        "object_position:peg": [0.2, 0.1, 0.03],
        "gripper_width:arm": 0.0513,
        "tactile:arm": [19.8, 20.1],
        "wrist_force:arm": [0.0, 0.0, -10.9],
    }


def noisy(signals: dict[str, Any], rng: np.random.Generator) -> dict[str, Any]:
    """The same signals as a noisy robot reports them (vision 2 mm, force 0.2 N per axis)."""
    out = dict(signals)
    for ch, v in signals.items():
        if ch.startswith("object_position:"):
            out[ch] = list(np.asarray(v) + rng.normal(0.0, NOISE.vision_position, 3))
        elif ch.startswith(("wrist_force:", "tactile:")):
            out[ch] = list(np.maximum(np.asarray(v) + rng.normal(0.0, NOISE.force, len(v)), 0.0)
                           if ch.startswith("tactile:") else
                           np.asarray(v) + rng.normal(0.0, NOISE.force, len(v)))
        elif ch == "skill:load":
            out[ch] = v + rng.normal(0.0, NOISE.force)
    return out


def channels(surprises: list[Surprise]) -> dict[str, int]:
    return {s.channel: s.level for s in surprises}


def test_nominal_noise_raises_no_surprise() -> None:
    rng = np.random.default_rng(7)
    pred = predicted_signals()
    tol = tolerances(std=0.002)
    for _ in range(300):
        assert compare("lift", pred, noisy(pred, rng), tol) == []


def test_object_displaced_3cm_is_level_1() -> None:
    rng = np.random.default_rng(1)
    pred = predicted_signals()
    obs = noisy(pred, rng)
    obs["object_position:cube"] = list(np.add(obs["object_position:cube"], (0.03, 0.0, 0.0)))
    for std in (0.005, 0.002):  # before and after the first fusion
        surprises = compare("reach", pred, obs, tolerances(std))
        assert channels(surprises) == {"object_position:cube": 1}
        s = surprises[0]
        assert s.state == "reach"
        assert s.expected == pred["object_position:cube"]
        assert s.observed == obs["object_position:cube"]
        assert s.magnitude == pytest.approx(difference_magnitude(s.expected, s.observed))
        assert 0.02 < s.magnitude < 0.04 and s.tolerance < s.magnitude
        assert "cube" in s.message and "mm" in s.message


def test_belief_uncertainty_widens_the_position_tolerance() -> None:
    pred = predicted_signals()
    obs = dict(pred)
    obs["object_position:cube"] = [0.1 + 0.025, 0.0, 0.175]
    assert channels(compare("s", pred, obs, tolerances(0.001))) == {"object_position:cube": 1}
    assert compare("s", pred, obs, tolerances(0.008)) == []


def test_object_far_from_prediction_is_level_3() -> None:
    pred = predicted_signals()
    obs = dict(pred)
    obs["object_position:cube"] = [0.1, 0.2, 0.175]
    (s,) = compare("place", pred, obs, tolerances())
    assert (s.channel, s.level) == ("object_position:cube", 3)
    assert s.tolerance == pytest.approx(0.15) and s.magnitude == pytest.approx(0.2)


def test_five_times_the_load_is_level_1_on_skill_load() -> None:
    pred = predicted_signals()
    obs = noisy(pred, np.random.default_rng(3))
    obs["skill:load"] = 5.0 * pred["skill:load"]
    surprises = compare("lift", pred, obs, tolerances())
    assert channels(surprises) == {"skill:load": 1}
    assert surprises[0].magnitude == pytest.approx(4.0 * pred["skill:load"])


def test_other_outcome_is_level_2() -> None:
    pred = predicted_signals()
    obs = dict(pred, outcome="failure")
    (s,) = compare("lift", pred, obs, tolerances())
    assert (s.channel, s.level, s.expected, s.observed) == ("outcome", 2, "success", "failure")


def test_missing_object_is_level_3_and_its_position_is_not_compared() -> None:
    pred = predicted_signals()
    obs = dict(pred)
    obs["object_visible:cube"] = False
    del obs["object_position:cube"]
    (s,) = compare("reach", pred, obs, tolerances())
    assert (s.channel, s.level, s.expected, s.observed) == ("object_visible:cube", 3, True, False)
    assert "missing" in s.message


def test_object_seen_where_none_is_believed_is_level_3() -> None:
    pred = dict(predicted_signals())
    pred["object_visible:cube"] = False
    obs = predicted_signals()
    assert channels(compare("s", pred, obs, tolerances())) == {"object_visible:cube": 3}


def test_unknown_contact_on_a_finger_is_level_3() -> None:
    pred = dict(predicted_signals(), **{"tactile:arm": [0.0, 0.0]})
    obs = dict(pred, **{"tactile:arm": [6.0, 0.1]})
    (s,) = compare("reach", pred, obs, tolerances())
    assert (s.channel, s.level) == ("tactile:arm", 3)
    assert "unknown contact" in s.message and "[0]" in s.message


def test_lost_contact_is_level_1() -> None:
    pred = predicted_signals()
    obs = dict(pred, **{"tactile:arm": [0.0, 0.0]})
    (s,) = compare("lift", pred, obs, tolerances())
    assert (s.channel, s.level) == ("tactile:arm", 1)
    assert s.magnitude == pytest.approx(20.1)


def test_grasp_width_tolerance_is_a_few_mm() -> None:
    pred = dict(predicted_signals(), **{"skill:grasp_width": 0.052})
    wider = dict(pred, **{"skill:grasp_width": 0.062})
    close = dict(pred, **{"skill:grasp_width": 0.053})
    assert channels(compare("grasp", pred, wider, tolerances())) == {"skill:grasp_width": 1}
    assert compare("grasp", pred, close, tolerances()) == []


def test_wrist_force_tolerance_is_about_half_a_kilogram() -> None:
    pred = predicted_signals()
    heavier = dict(pred, **{"wrist_force:arm": [0.0, 0.0, -10.9 - 0.6 * 9.81]})
    assert channels(compare("lift", pred, heavier, tolerances())) == {"wrist_force:arm": 1}
    slightly = dict(pred, **{"wrist_force:arm": [0.0, 0.0, -10.9 - 0.3 * 9.81]})
    assert compare("lift", pred, slightly, tolerances()) == []


def test_unlisted_skill_signals_and_one_sided_channels_are_not_compared() -> None:
    pred = dict(predicted_signals(), **{"skill:lengthened": 0.0, "skill:only_predicted": 1.0})
    obs = dict(pred, **{"skill:lengthened": 1.0, "skill:only_observed": 5.0})
    del obs["skill:only_predicted"]
    assert compare("s", pred, obs, tolerances()) == []


def test_surprises_are_ordered_by_channel_and_one_per_channel() -> None:
    pred = predicted_signals()
    obs = dict(pred, outcome="failure", **{"skill:load": 20.0,
                                           "object_position:peg": [0.2, 0.5, 0.03]})
    surprises = compare("s", pred, obs, tolerances())
    assert [s.channel for s in surprises] == ["object_position:peg", "outcome", "skill:load"]
    assert [s.level for s in surprises] == [3, 2, 1]
    assert max_level(surprises) == 3 and max_level([]) == 0


def test_tolerance_formula() -> None:
    floors = ModelFloors()
    tol = tolerances(std=0.005)
    expected = 4.0 * math.sqrt(0.002**2 + 0.005**2 + floors.position**2)
    assert tol.object_position("cube") == pytest.approx(expected)
    load_tol = 4.0 * math.sqrt(0.2**2 + (floors.load + floors.load_relative * 2.0) ** 2)
    assert tol.of_kind("load", 2.0) == pytest.approx(load_tol)
    assert tol.kind_of("skill:load", SIGNALS) == "load"
    assert tol.kind_of("skill:load") is None  # not declared: not compared
    assert tol.kind_of("skill:lengthened", SIGNALS) is None  # declared as recorded
    assert tol.kind_of("skill:unheard_of", SIGNALS) is None
    assert tol.kind_of("gripper_width:arm") == "width"


def test_from_embodiment_takes_the_assumed_noise() -> None:
    from forethought.architecture.embodiment import load_embodiment

    emb = load_embodiment("panda")
    tol = Tolerances.from_embodiment(emb, {"cube": 0.003}, k=3.0)
    assert (tol.vision_position, tol.force) == (emb.noise.vision_position, emb.noise.force)
    assert tol.k == 3.0
    assert tol.position_std == {"cube": 0.003}
    wider = tol.with_position_std({"cube": 0.01})
    assert wider.object_position("cube") > tol.object_position("cube")


def test_bad_tolerances_and_shapes_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"Tolerances\.k"):
        Tolerances(k=-1.0)
    with pytest.raises(ValueError, match="shapes"):
        difference_magnitude([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="tactile"):
        unknown_contacts([0.0], [0.0, 1.0], 1.0, 1.0)


def test_the_beliefs_uncertainty_can_be_passed_directly() -> None:
    class Belief:
        def __init__(self, std: float) -> None:
            self.std = std

        def position_stds(self) -> dict[str, float]:
            return {"cube": self.std, "peg": self.std}

    pred = predicted_signals()
    obs = dict(pred, **{"object_position:cube": [0.125, 0.0, 0.175]})
    tol = Tolerances(position_std={"cube": 0.0})
    assert channels(compare("s", pred, obs, tol, beliefs=Belief(0.001))) == {
        "object_position:cube": 1}
    assert compare("s", pred, obs, tol, beliefs=Belief(0.008)) == []


def test_ignored_channels_by_name_or_kind() -> None:
    pred = predicted_signals()
    obs = dict(pred, **{"wrist_force:arm": [0.0, 0.0, 0.0], "skill:load": 9.0})
    assert channels(compare("s", pred, obs, tolerances())) == {"wrist_force:arm": 1,
                                                                "skill:load": 1}
    by_kind = replace(tolerances(), ignored=frozenset({"wrist_force"}))
    assert channels(compare("s", pred, obs, by_kind)) == {"skill:load": 1}
    by_name = replace(tolerances(), ignored=frozenset({"skill:load"}))
    assert channels(compare("s", pred, obs, by_name)) == {"wrist_force:arm": 1}


def test_a_skill_signal_is_compared_by_its_declared_kind_and_unit() -> None:
    pred = {"skill:squeeze": 0.050}
    obs = {"skill:squeeze": 0.060}
    width = SignalSpec("squeeze", "width", "m", "width when squeezed")
    (s,) = compare_signals("s", pred, obs, tolerances(), signals=[width])
    assert (s.channel, s.level) == ("skill:squeeze", 1)
    assert s.message.startswith("skill:squeeze: observed 0.06 m, predicted 0.05 m")
    assert s.tolerance == pytest.approx(tolerances().of_kind("width"))
    load = SignalSpec("squeeze", "load", "kgf", "the same number read as a load")
    (s,) = compare_signals("s", {"skill:squeeze": 1.0}, {"skill:squeeze": 9.0},
                                  tolerances(), signals=[load])
    assert "observed 9 kgf, predicted 1 kgf" in s.message
    recorded = SignalSpec("squeeze", "recorded", "m")
    assert compare_signals("s", pred, obs, tolerances(), signals=[recorded]) == []
    assert compare_signals("s", pred, obs, tolerances()) == []  # declared by no one


def test_a_signal_kind_must_be_known() -> None:
    with pytest.raises(ValueError, match="unknown kind 'widht' \\(did you mean 'width'\\?\\)"):
        SignalSpec("squeeze", "widht", "m")  # type: ignore[arg-type]


def test_every_signal_kind_but_recorded_has_a_tolerance_and_a_unit() -> None:
    from typing import get_args

    from forethought.architecture.interfaces import RECORDED, SIGNAL_KINDS
    from forethought.world_model.compare import UNITS, Kind

    assert set(SIGNAL_KINDS) - {RECORDED} == set(get_args(Kind)) == set(UNITS)
    for kind in get_args(Kind):
        assert tolerances().of_kind(kind, 1.0) > 0.0
