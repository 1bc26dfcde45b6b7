"""bimanual_transport and bimanual_place in PyBullet on dual_panda (issue 8, seed 004).

Slow (about 70 s together on a loaded 2-core box). Each case runs the real skills in a
physics world whose beliefs are its own object poses: bimanual_grasp, bimanual_lift,
then bimanual_transport carries the box across the table; the figures of the issue's
done-when (relative drift <= 2 mm and 1 deg, tilt <= 2 deg, internal force < 10 N) are
read from the skill's signals, and the box's motion from the physics world itself.
The first case is bimanual_carry.xml's box and path; the second is a box of another
size and mass, turned, starting elsewhere and carried the other way, then set down.
"""

from __future__ import annotations

import numpy as np
import pytest
from skills_support import TruthWorld

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    MarkerSpec,
    ObjectSpec,
    Pose,
    SceneSpec,
)
from forethought.architecture.interfaces.geometry import quat_to_matrix
from forethought.skills import registry
from forethought.skills.base import SkillContext, run_skill
from forethought.skills.kinematics import kinematics_for
from forethought.skills.library.bimanual_transport import signed_internal_force

physics = pytest.importorskip("forethought.simulator.physics")

BOTH = {"first": "left", "second": "right"}



def _run(emb, scene, world, name, arm=None, **params):
    """Run skill ``name``: with both hands, or with one ``arm`` (dual_panda's roles are its
    arms' names)."""
    arms = BOTH if arm is None else {}
    ctx = SkillContext(arm=arm or "left", embodiment=emb, world=TruthWorld(scene, world),
                       kinematics=kinematics_for(emb), rng=np.random.default_rng(0),
                       path=f"t/{name}", arms=arms)
    return run_skill(registry.get(name)({**params, **arms}, ctx), world)


def _tilt_deg(pose: Pose) -> float:
    return float(np.degrees(np.arccos(np.clip(quat_to_matrix(pose.orientation)[2, 2], -1, 1))))


def test_internal_force_is_the_opposite_part_along_the_hands_axis():
    p1, p2 = np.array([0.0, 0.2, 0.1]), np.array([0.0, -0.1, 0.1])
    # Common force (accelerating the object, or its weight): no internal force.
    assert signed_internal_force(np.array([1.0, 3.0, -5.0]), np.array([1.0, 3.0, -5.0]),
                                 p1, p2) == pytest.approx(0.0)
    # The object pushes the hands apart along their axis (squeezed): +4 N.
    assert signed_internal_force(np.array([0.0, 4.0, -5.0]), np.array([0.0, -4.0, -5.0]),
                                 p1, p2) == pytest.approx(4.0)
    # Pulled together (stretched): negative; across the axis: nothing.
    assert signed_internal_force(np.array([0.0, -2.0, 0.0]), np.array([0.0, 2.0, 0.0]),
                                 p1, p2) == pytest.approx(-2.0)
    assert signed_internal_force(np.array([3.0, 0.0, 0.0]), np.array([-3.0, 0.0, 0.0]),
                                 p1, p2) == pytest.approx(0.0)


CASES = {
    # bimanual_carry.xml's box and path: 30 cm along +y.
    "carry_task_box": dict(size=(0.06, 0.30, 0.08), mass=0.8, friction=1.0,
                           start=(0.15, -0.025), yaw=0.0, goal=(0.15, 0.275), place=False),
    # Not tuned on: narrower, taller, 1.2 kg, turned 6 deg, further out, carried 25 cm to -y
    # and 4 cm toward the robot, then set down.
    "other_box": dict(size=(0.05, 0.26, 0.10), mass=1.2, friction=0.9,
                      start=(0.22, 0.22), yaw=0.1, goal=(0.18, -0.03), place=True),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_two_hands_carry_a_box_level_across_the_table(case):
    c = CASES[case]
    emb = load_embodiment("dual_panda")
    h = c["size"][2] / 2
    quat = (0.0, 0.0, float(np.sin(c["yaw"] / 2)), float(np.cos(c["yaw"] / 2)))
    box = ObjectSpec(name="box", shape="box", size=c["size"], mass=c["mass"],
                     friction=c["friction"], pose=Pose((*c["start"], h), quat))
    goal = MarkerSpec(name="goal", pose=Pose((*c["goal"], 0.0)))
    scene = SceneSpec(objects=(box,), markers=(goal,))
    with physics.PhysicsWorld(emb, scene) as world:
        res = _run(emb, scene, world, "bimanual_grasp", object="box")
        assert res.outcome == "success", res.message
        res = _run(emb, scene, world, "bimanual_lift", object="box", height=0.05)
        assert res.outcome == "success", res.message
        p0 = np.array(world.object_pose("box").position)
        res = _run(emb, scene, world, "bimanual_transport", object="box", target="goal")
        assert res.outcome == "success", res.message
        pose = world.object_pose("box")
        p1 = np.array(pose.position)
        # Moved in physics: over the goal, at the carrying height, still level.
        np.testing.assert_allclose(p1[:2], c["goal"], atol=0.01)
        assert p1[2] == pytest.approx(p0[2], abs=0.01)
        assert np.linalg.norm(p1 - p0) > 0.24
        assert world.contacts("box") == {"left.finger", "right.finger"}, "held by both"
        assert _tilt_deg(pose) <= 2.0
        s = res.signals
        assert s["drift_translation"] <= 2.0, f"relative drift {s['drift_translation']:.2f} mm"
        assert s["drift_rotation"] <= 1.0, f"relative drift {s['drift_rotation']:.2f} deg"
        assert s["tilt"] <= 2.0, f"tilt {s['tilt']:.2f} deg"
        assert s["internal_force"] < 10.0, f"internal force {s['internal_force']:.2f} N"
        np.testing.assert_allclose(s["object_position"], p1, atol=0.01)
        if not c["place"]:
            return
        res = _run(emb, scene, world, "bimanual_place", object="box")
        assert res.outcome == "success", res.message
        for port in ("left", "right"):
            res = _run(emb, scene, world, "release", arm=port, object="box", hand=port)
            assert res.outcome == "success", res.message
        pose = world.object_pose("box")
        assert pose.position[2] == pytest.approx(h, abs=0.005), "resting on the table"
        np.testing.assert_allclose(pose.position[:2], c["goal"], atol=0.015)
        assert _tilt_deg(pose) <= 2.0
