"""Two-hand skills in PyBullet on dual_panda: bimanual_grasp + bimanual_lift, and regrasp.

Slow (about 56 s together on this machine): each runs the real skills in a
physics world whose beliefs are its own object poses. The objects differ from
the shipped tasks' (sizes, masses, places), so nothing here is tuned on them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from skills_support import TruthWorld

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import ObjectSpec, Pose, SceneSpec
from forethought.architecture.interfaces.geometry import GRAVITY
from forethought.skills import registry
from forethought.skills.base import SkillContext, run_skill
from forethought.skills.kinematics import kinematics_for

physics = pytest.importorskip("forethought.simulator.physics")

pytestmark = pytest.mark.slow



@pytest.fixture(scope="module")
def dual():
    return load_embodiment("dual_panda")


def _run(emb, scene, world, name, arm="left", arms=None, **params):
    ctx = SkillContext(arm=arm, embodiment=emb, world=TruthWorld(scene, world),
                       kinematics=kinematics_for(emb), rng=np.random.default_rng(0),
                       path=f"t/{name}", arms=arms or {})
    # dual_panda's roles are its arms' names: each hand port's role is its arm.
    return run_skill(registry.get(name)({**params, **(arms or {})}, ctx), world)


BOTH = {"first": "left", "second": "right"}


def test_both_hands_grasp_a_long_box_at_its_ends_and_lift_it_sharing_the_load(dual):
    mass = 0.6
    box = ObjectSpec(name="bar", shape="box", size=(0.05, 0.34, 0.07), mass=mass, friction=0.9,
                     pose=Pose((0.2, 0.1, 0.035), (0.0, 0.0, 0.0998, 0.995)))
    scene = SceneSpec(objects=(box,))
    with physics.PhysicsWorld(dual, scene) as world:
        p0 = np.array(world.object_pose("bar").position)
        res = _run(dual, scene, world, "bimanual_grasp", arms=BOTH, object="bar")
        assert res.outcome == "success", res.message
        assert {"left.finger", "right.finger"} <= world.contacts("bar")
        assert res.signals["separation"] > 0.2, "the hands are at the two ends"
        for port in ("first", "second"):
            assert res.signals[f"grasp_width_{port}"] == pytest.approx(0.05, abs=0.006)
        np.testing.assert_allclose(world.object_pose("bar").position, p0, atol=0.01)

        res = _run(dual, scene, world, "bimanual_lift", arms=BOTH, object="bar", height=0.04)
        assert res.outcome == "success", res.message
        rise = np.array(world.object_pose("bar").position) - p0
        assert rise[2] == pytest.approx(0.04, abs=0.006)
        assert world.contacts("bar") == {"left.finger", "right.finger"}, "held by both, clear"
        weight = mass * GRAVITY
        assert res.signals["load_first"] + res.signals["load_second"] == pytest.approx(
            weight, rel=0.1)
        assert 0.35 < res.signals["load_share"] < 0.65, "each hand carries about half"


def _column_in_left_hand(dual, mass=0.2, friction=1.0):
    col = ObjectSpec(name="column", shape="box", size=(0.04, 0.04, 0.12), mass=mass,
                     friction=friction, pose=Pose((0.18, 0.32, 0.06)))
    return SceneSpec(objects=(col,))


def _pick(dual, scene, world):
    for name, kw in (("reach", {"target": "column", "offset": (0.0, 0.0, 0.12)}),
                     ("reach", {"target": "column"}),
                     ("haptic_grasp", {"object": "column"}),
                     ("lift", {"object": "column", "height": 0.15})):
        res = _run(dual, scene, world, name, **kw)
        assert res.outcome == "success", f"{name}: {res.message}"


def test_regrasp_hands_a_column_from_the_left_hand_to_the_right(dual):
    scene = _column_in_left_hand(dual)
    with physics.PhysicsWorld(dual, scene) as world:
        _pick(dual, scene, world)
        assert world.held_objects("left") == {"column"}
        res = _run(dual, scene, world, "regrasp", arms={"giver": "left", "taker": "right"},
                   object="column")
        assert res.outcome == "success", res.message
        assert world.contacts("column") == {"right.finger"}, "only the right hand holds it"
        assert world.held_objects("right") == {"column"}
        assert res.signals["taker_load"] == pytest.approx(0.2 * GRAVITY, rel=0.15)
        handover = np.array(res.signals["handover_position"])
        np.testing.assert_allclose(world.object_pose("column").position, handover, atol=0.02)
        # The left hand backed off: its tip is clear of the column.
        st = world.read_state()
        tip, _ = kinematics_for(dual)["left"].fk(np.asarray(st.arms["left"].q))
        assert np.linalg.norm(tip - handover) > 0.08


def test_a_handover_the_taker_cannot_hold_fails_before_the_giver_lets_go(dual):
    """A robot whose right gripper is weak: its squeeze could not hold the column.

    The handover would drop the column, so the regrasp fails (in prediction,
    the executor then does not act it), and it fails before the giver opens:
    the column is still in the left hand, and the message names the cause.
    """
    weak = dataclasses.replace(dual, grippers=tuple(
        dataclasses.replace(g, max_force=3.0) if g.arm == "right" else g
        for g in dual.grippers))
    scene = _column_in_left_hand(weak, mass=0.4)
    with physics.PhysicsWorld(weak, scene) as world:
        _pick(weak, scene, world)
        res = _run(weak, scene, world, "regrasp", arms={"giver": "left", "taker": "right"},
                   object="column")
        assert res.outcome == "failure"
        assert "close (taker)" in res.message and "cannot hold 'column'" in res.message, \
            res.message
        assert world.held_objects("left") == {"column"}, "the giver still holds it"
        assert "right.finger" not in world.contacts("column")
