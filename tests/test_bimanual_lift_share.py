"""bimanual_lift's verdict on the two hands' loads (fast: the lifts' outcome is scripted).

The two one-arm lifts are replaced by pieces that end at once with a given
``load`` signal, so what is tested is bimanual_lift's own rule: the summed load
is its compared ``load`` signal, the shares are recorded, a hand carrying less
than ``min_share`` fails only when the task asks for a share, and wrists that
weigh nothing fail always.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import RobotCommand, RobotState, SceneSpec
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.skills import registry
from forethought.skills.base import Done, SkillContext
from forethought.skills.kinematics import kinematics_for
from forethought.skills.two_hands import SideBySide


class Weighed:
    """A lift piece that ends at once, having weighed ``load`` N."""

    def __init__(self, load: float) -> None:
        self.load = load

    def on_start(self, state: RobotState) -> None:
        pass

    def step(self, state: RobotState) -> RobotCommand | Done:
        return Done("success")

    def on_halt(self) -> RobotCommand | None:
        return None

    def signals(self) -> dict[str, Any]:
        return {"load": self.load}


def verdict(first: float, second: float, **params: Any) -> tuple[Done, dict[str, Any]]:
    emb = load_embodiment("dual_panda")
    ctx = SkillContext(arm="left", embodiment=emb, world=SceneWorld(SceneSpec(objects=())),
                       kinematics=kinematics_for(emb), rng=np.random.default_rng(0), path="t/lift",
                       arms={"first": "left", "second": "right"})
    skill = registry.get("bimanual_lift")({"object": "box", "first": "first",
                                           "second": "second", **params}, ctx)
    skill.lifts = {"first": Weighed(first), "second": Weighed(second)}  # type: ignore[assignment]
    skill.phase = SideBySide(skill.lifts)
    skill.loads = {}
    out = skill.step(None)  # type: ignore[arg-type]
    assert isinstance(out, Done)
    return out, skill.signals()


def test_the_summed_load_is_the_signal_and_an_uneven_split_passes_by_default():
    out, sig = verdict(1.5, 6.4)
    assert out.outcome == "success", out.message
    assert sig["load"] == pytest.approx(7.9)
    assert sig["load_share"] == pytest.approx(1.5 / 7.9)
    assert (sig["load_first"], sig["load_second"]) == (1.5, 6.4)


def test_a_share_below_min_share_fails_naming_the_hand_when_asked():
    out, _ = verdict(1.5, 6.4, min_share=0.25)
    assert out.outcome == "failure"
    assert "the first hand carries 1.50 N of 7.90 N (least share 0.25)" in out.message
    assert verdict(3.0, 4.9, min_share=0.25)[0].outcome == "success"


def test_wrists_that_weigh_nothing_fail():
    out, _ = verdict(-0.2, 0.1)
    assert out.outcome == "failure" and "the wrists weigh nothing held" in out.message
