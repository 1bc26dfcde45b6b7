"""reach and haptic_grasp with planned grasps, on the scripted mock robot (no physics)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from skills_support import panda

from forethought.architecture.interfaces import (
    GripperCommand,
    MarkerSpec,
    ObjectSpec,
    Pose,
    RobotCommand,
    SceneSpec,
)
from forethought.architecture.interfaces.errors import SkillError
from forethought.architecture.interfaces.mock_robot import MockRobot
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.skills import registry
from forethought.skills.base import SkillContext, run_skill
from forethought.skills.grasp_planner import CLEARANCE_MARGIN
from forethought.skills.kinematics import kinematics_for


@pytest.fixture(scope="module")
def emb():
    return panda()


@pytest.fixture(scope="module")
def kin(emb):
    return kinematics_for(emb)


def scene_world(*objects: ObjectSpec) -> SceneWorld:
    return SceneWorld(SceneSpec(objects=objects, markers=(MarkerSpec("goal", Pose((0.1, 0.25,
                                                                                   0.0))),)))


POST = ObjectSpec(name="post", shape="box", size=(0.04, 0.04, 0.10), mass=0.3, friction=1.0,
                  pose=Pose((0.1, 0.0, 0.05)))
CRATE = ObjectSpec(name="crate", shape="box", size=(0.12, 0.12, 0.05), mass=0.3, friction=1.0,
                   pose=Pose((0.1, -0.2, 0.025)))


def make(emb, kin, world, name, **params):
    ctx = SkillContext(arm="arm", embodiment=emb, world=world, kinematics=kin,
                       rng=np.random.default_rng(0), path=f"test/{name}")
    return registry.get(name)(params, ctx)


def tip(kin, robot) -> np.ndarray:
    return kin["arm"].fk(np.asarray(robot.read_state().arms["arm"].q))[0]


def test_reach_goes_where_the_fingers_fit_a_post(emb, kin):
    world = scene_world(POST)
    robot = MockRobot(emb, object_width=0.04)
    assert run_skill(make(emb, kin, world, "reach", target="post", offset=(0, 0, 0.12)),
                     robot).outcome == "success"
    palm = emb.gripper_of("arm").palm_depth
    assert palm is not None
    np.testing.assert_allclose(tip(kin, robot), [0.1, 0.0, 0.10 + CLEARANCE_MARGIN - palm + 0.12],
                               atol=2e-3)
    res = run_skill(make(emb, kin, world, "reach", target="post"), robot)
    assert res.outcome == "success", res.message
    # Grasp point 2.5 cm above the post's centre: the palm stays CLEARANCE_MARGIN above its top.
    np.testing.assert_allclose(tip(kin, robot), [0.1, 0.0, 0.10 + CLEARANCE_MARGIN - palm],
                               atol=2e-3)
    # The gripper, closed to 2 cm, opens to the grasp's opening (4 cm + 1 cm each side) first.
    robot.object_width = None  # nothing between the fingers while they move to 2 cm
    robot.step(RobotCommand(grippers={"arm": GripperCommand(width=0.02, speed=0.1, force=5.0)}),
               60)
    assert robot.read_state().grippers["arm"].width == pytest.approx(0.02)
    robot.object_width = 0.04
    start = len(robot.commands)
    res = run_skill(make(emb, kin, world, "haptic_grasp", object="post"), robot)
    assert res.outcome == "success", res.message
    widths = [c.grippers["arm"].width for c in robot.commands[start:] if c is not None]
    assert widths[0] == pytest.approx(0.06) and widths[-1] == pytest.approx(0.0)
    assert res.signals["grasp_width"] == pytest.approx(0.04, abs=1e-6)


def test_reach_and_grasp_say_when_no_grasp_fits(emb, kin):
    world = scene_world(CRATE)
    res = run_skill(make(emb, kin, world, "reach", target="crate"), MockRobot(emb))
    assert res.outcome == "failure"
    assert "reach 'crate': no grasp fits: 'crate' (box 120, 120, 50 mm) is 120 mm across" \
        in res.message
    res = run_skill(make(emb, kin, world, "haptic_grasp", object="crate"), MockRobot(emb))
    assert res.outcome == "failure" and "haptic_grasp 'crate': no grasp fits" in res.message


def test_a_bad_grasp_choice_and_a_hand_at_no_grasp(emb, kin):
    world = scene_world(POST)
    # The spec's choices: a value outside them never reaches a run (the loader rejects it at
    # its line; Params, built for any run, too).
    for name, target in (("reach", "target"), ("haptic_grasp", "object")):
        with pytest.raises(SkillError, match=re.escape(
                "parameter 'grasp': 'topp' is not one of its values: auto, top, side (did you "
                "mean 'top'?)")) as raised:
            make(emb, kin, world, name, **{target: "post"}, grasp="topp")
        assert raised.value.skill == name
    # At home the hand holds no grasp of the post: 'top' refuses, 'auto' closes as v1 did.
    res = run_skill(make(emb, kin, world, "haptic_grasp", object="post", grasp="top"),
                    MockRobot(emb, object_width=0.04))
    assert res.outcome == "failure" and "the hand is at no top grasp of 'post'" in res.message
    res = run_skill(make(emb, kin, world, "haptic_grasp", object="post"),
                    MockRobot(emb, object_width=0.04))
    assert res.outcome == "success", res.message
