"""Condition evaluation: truth tables on hand-made views, and views from signals and the belief."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    Condition,
    EmbodimentSpec,
    GripperSpec,
    MarkerSpec,
    ObjectSpec,
    Pose,
    SceneSpec,
)
from forethought.world_model.conditions import (
    WorldView,
    evaluate,
    object_extents,
    view_from_belief,
    view_from_signals,
)

GRIPPER = GripperSpec(
    name="hand", arm="arm", type="parallel", joints=("f1", "f2"), finger_links=("l", "r"),
    tactile_links=("l", "r"), max_width=0.08, min_width=0.0, max_force=40.0, max_speed=0.1,
)
CUBE = ObjectSpec("cube", "box", (0.05, 0.05, 0.05), 0.1, 1.0, Pose((0.1, 0.0, 0.025)))
BASE = ObjectSpec("base", "box", (0.1, 0.1, 0.04), 0.5, 1.0, Pose((0.1, 0.25, 0.02)))
SCENE = SceneSpec(objects=(CUBE, BASE), markers=(MarkerSpec("goal", Pose((0.1, -0.2, 0.0))),))


def view(**changes: Any) -> WorldView:
    """The cube held 15 cm up by the arm's closed gripper; the base on the table."""
    base = WorldView(
        positions={"cube": (0.1, 0.0, 0.175), "base": (0.1, 0.25, 0.02)},
        visible={"cube": True, "base": True},
        extents={"cube": (0.05, 0.05, 0.05), "base": (0.1, 0.1, 0.04)},
        start_z={"cube": 0.025, "base": 0.02},
        markers={"goal": (0.1, -0.2, 0.0)},
        gripper_width={"arm": 0.0512},
        tactile={"arm": (19.5, 20.2)},
        roles={"primary": "arm"},
        grippers={"arm": GRIPPER},
        tips={"arm": (0.1, 0.0, 0.18)},
    )
    return replace(base, **changes)


def leaf(kind: str, **args: Any) -> Condition:
    return Condition(kind, args)  # type: ignore[arg-type]


HOLDING = leaf("holding", object="cube", hand="primary")


def test_holding_needs_every_finger_a_plausible_width_and_the_object_at_the_tip() -> None:
    assert evaluate(HOLDING, view())
    assert not evaluate(HOLDING, view(tactile={"arm": (19.5, 0.3)}))  # one finger lost it
    assert not evaluate(HOLDING, view(gripper_width={"arm": 0.001}))  # closed on nothing
    assert not evaluate(HOLDING, view(gripper_width={"arm": 0.079}))  # wider than the cube
    assert not evaluate(HOLDING, view(tips={"arm": (0.1, 0.0, 0.40)}))  # cube left behind
    assert evaluate(HOLDING, view(tips=None))  # without kinematics: sensors only
    assert not evaluate(HOLDING, view(visible={"cube": False, "base": True}))


def test_gripper_closed() -> None:
    closed = leaf("gripper_closed", hand="primary")
    assert evaluate(closed, view())  # closed on an object: both fingers feel it
    assert evaluate(closed, view(gripper_width={"arm": 0.001}, tactile={"arm": (0.0, 0.0)}))
    assert not evaluate(closed, view(gripper_width={"arm": 0.08}, tactile={"arm": (0.0, 0.0)}))
    assert not evaluate(closed, view(tactile={"arm": (5.0, 0.0)}))


def test_at_a_marker_and_on_an_object() -> None:
    on_goal = view(positions={"cube": (0.11, -0.21, 0.025), "base": (0.1, 0.25, 0.02)})
    at_goal = leaf("at", object="cube", target="goal", tolerance=0.03)
    assert evaluate(at_goal, on_goal)
    assert not evaluate(leaf("at", object="cube", target="goal", tolerance=0.01), on_goal)
    assert not evaluate(at_goal, view())  # held 15 cm up and 20 cm away
    hovering = view(positions={"cube": (0.1, -0.2, 0.08), "base": (0.1, 0.25, 0.02)})
    assert not evaluate(at_goal, hovering)  # above the goal, not resting on it
    stacked = view(positions={"cube": (0.1, 0.25, 0.065), "base": (0.1, 0.25, 0.02)})
    assert evaluate(leaf("at", object="cube", target="base", tolerance=0.03), stacked)
    assert not evaluate(leaf("at", object="cube", target="base", tolerance=0.03), on_goal)


def test_lifted_is_relative_to_the_start() -> None:
    assert evaluate(leaf("lifted", object="cube", height=0.05), view())
    assert not evaluate(leaf("lifted", object="cube", height=0.2), view())
    assert not evaluate(leaf("lifted", object="base", height=0.05), view())


def test_contact_estimated_from_geometry_and_tactile() -> None:
    on_table = view(positions={"cube": (0.1, 0.0, 0.025), "base": (0.1, 0.25, 0.02)})
    stacked = view(positions={"cube": (0.1, 0.25, 0.065), "base": (0.1, 0.25, 0.02)})
    table = leaf("contact", object="cube", **{"with": "table"})
    on_base = leaf("contact", object="cube", **{"with": "base"})
    hand = leaf("contact", object="cube", **{"with": "primary"})
    assert evaluate(table, on_table) and not evaluate(table, view())
    assert evaluate(on_base, stacked) and not evaluate(on_base, on_table)
    assert evaluate(hand, view())
    assert not evaluate(hand, view(tactile={"arm": (0.0, 0.0)}))


def test_contact_uses_the_belief_contacts_when_present() -> None:
    v = view(contacts={"cube": frozenset({"table", "arm.finger"}), "base": frozenset()})
    assert evaluate(leaf("contact", object="cube", **{"with": "primary"}), v)
    assert evaluate(leaf("contact", object="cube", **{"with": "table"}), v)
    assert not evaluate(leaf("contact", object="cube", **{"with": "base"}), v)


def test_combinators() -> None:
    t, f = HOLDING, leaf("lifted", object="cube", height=1.0)
    assert evaluate(Condition("all", {}, (t, t)), view())
    assert not evaluate(Condition("all", {}, (t, f)), view())
    assert evaluate(Condition("any", {}, (f, t)), view())
    assert not evaluate(Condition("any", {}, (f, f)), view())
    assert evaluate(Condition("not", {}, (f,)), view())
    assert not evaluate(Condition("not", {}, (t,)), view())
    nested = Condition("all", {}, (Condition("not", {}, (f,)), Condition("any", {}, (f, t))))
    assert evaluate(nested, view())


def test_errors_name_what_is_wrong() -> None:
    with pytest.raises(ValueError, match=r"kind 'holdin'.*did you mean 'holding'"):
        evaluate(leaf("holdin", object="cube"), view())
    with pytest.raises(ValueError, match="unknown object 'cub'"):
        evaluate(leaf("lifted", object="cub", height=0.05), view())
    with pytest.raises(ValueError, match="unknown hand role 'left'"):
        evaluate(leaf("gripper_closed", hand="left"), view())
    with pytest.raises(ValueError, match="unknown target 'gaol'"):
        evaluate(leaf("at", object="cube", target="gaol", tolerance=0.03), view())
    with pytest.raises(ValueError, match="exactly one child"):
        evaluate(Condition("not", {}, (HOLDING, HOLDING)), view())


def test_object_extents() -> None:
    assert object_extents(CUBE) == (0.05, 0.05, 0.05)
    cyl = ObjectSpec("c", "cylinder", (0.02, 0.1), 0.1, 1.0, Pose((0.0, 0.0, 0.05)))
    assert object_extents(cyl) == (0.04, 0.04, 0.1)


@pytest.fixture(scope="module")
def panda() -> EmbodimentSpec:
    return load_embodiment("panda")


def test_view_from_signals(panda: EmbodimentSpec) -> None:
    signals = {
        "outcome": "success",
        "object_visible:cube": True, "object_position:cube": [0.1, 0.0, 0.175],
        "object_visible:base": False,
        "gripper_width:arm": 0.0512, "tactile:arm": [19.5, 20.2], "wrist_force:arm": [0, 0, -11],
    }
    v = view_from_signals(signals, panda, None, SCENE, tips={"arm": (0.1, 0.0, 0.18)})
    assert v.positions == {"cube": (0.1, 0.0, 0.175)}
    assert v.visible == {"cube": True, "base": False}
    assert v.start_z == {"cube": 0.025, "base": 0.02}
    assert v.roles == dict(panda.roles)
    assert evaluate(HOLDING, v) and evaluate(leaf("lifted", object="cube", height=0.1), v)
    assert not evaluate(leaf("contact", object="base", **{"with": "table"}), v)  # not seen


def test_view_from_belief(panda: EmbodimentSpec) -> None:
    from forethought.world_model.belief import BeliefWorld

    with BeliefWorld(panda, SCENE) as belief:
        belief.physics.step(None, 10)  # let contacts form
        v = view_from_belief(belief)
        assert v.contacts is not None and "table" in v.contacts["cube"]
        assert v.tips is not None
        np.testing.assert_allclose(v.tips["arm"], belief.physics.tip_pose("arm").position)
        assert evaluate(leaf("contact", object="cube", **{"with": "table"}), v)
        assert evaluate(leaf("at", object="base", target="goal", tolerance=0.5), v)
        assert not evaluate(HOLDING, v)
        assert not evaluate(leaf("gripper_closed", hand="primary"), v)  # opens at start
        # Perceived signals with the belief as the source of sizes and tip kinematics.
        sensed = view_from_signals(belief.signals(), panda, None, belief)
        assert sensed.contacts is None and sensed.tips == v.tips
        assert evaluate(leaf("contact", object="cube", **{"with": "table"}), sensed)
