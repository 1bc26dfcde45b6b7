"""Grip force from the object, slip and re-squeeze, letting go: the skills in PyBullet.

Like a stranger: a 1 kg post and a 0.75 kg box grasped off-centre (as vision noise
leaves them), a slippery and a light box, a grip that starts far too weak for what
the object really weighs, an object no squeeze can hold, a sphere let go on the
table and one let go on the edge of a box (it rolls off). The skills run in-process
on a PhysicsWorld, as the belief robot runs them; the world interface reads the
physics world's object poses, with the mass and friction the *belief* declares
(which may differ from the physics, as a scenario makes them differ).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from skills_support import panda

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    MarkerSpec,
    ObjectBelief,
    ObjectSpec,
    Pose,
    SceneSpec,
)
from forethought.architecture.interfaces.geometry import GRAVITY
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.skills import registry
from forethought.skills.base import SkillContext, run_skill
from forethought.skills.kinematics import kinematics_for
from forethought.skills.library import grasp

physics = pytest.importorskip("forethought.simulator.physics")

GOAL = MarkerSpec(name="goal", pose=Pose((0.1, 0.25, 0.0)))


class Belief(SceneWorld):
    """The physics world's object poses with the mass and friction of ``believed``."""

    def __init__(self, believed: SceneSpec, world) -> None:
        super().__init__(believed, position_std=0.001)
        self.world = world

    def object(self, name: str) -> ObjectBelief:
        return dataclasses.replace(super().object(name), pose=self.world.object_pose(name))


def box(size=(0.05, 0.05, 0.05), mass=0.1, friction=1.0, xy=(0.1, 0.0), name="obj"):
    return ObjectSpec(name, "box", tuple(size), mass, friction, Pose((*xy, size[2] / 2)))


def runner(emb, believed, world):
    kin = kinematics_for(emb)
    belief = Belief(believed, world)

    def run(name: str, **params):
        ctx = SkillContext(arm="arm", embodiment=emb, world=belief, kinematics=kin,
                           rng=np.random.default_rng(0), path=f"grip/{name}")
        return run_skill(registry.get(name)(params, ctx), world)

    return run


def pick(run, offset=(0.0, 0.0, 0.0), **grasp):
    """Reach above, descend to the object's centre plus ``offset``, grasp; the grasp result."""
    high = (offset[0], offset[1], offset[2] + 0.12)
    assert run("reach", target="obj", offset=high).outcome == "success"
    res = run("reach", target="obj", offset=offset, duration=1.0)
    assert res.outcome == "success", res.message
    return run("haptic_grasp", object="obj", **grasp)


@pytest.fixture(scope="module")
def emb():
    return panda()


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4))
def test_a_heavy_box_grasped_off_centre_is_held(emb, seed):
    """0.75 kg and 1 kg objects with the tip 2-4 mm off the centre, as vision noise leaves it.

    Before: closing at 5 N, one finger pushed the object without moving it and the grasp
    failed for want of contact on both (7 of 10 episodes with a 1 kg cube, see the report).
    """
    rng = np.random.default_rng(seed)
    heavy = (box(mass=0.75) if seed % 2 else
             box(size=(0.04, 0.04, 0.10), mass=1.0))  # the post, grasped 3 cm above its centre
    dz = 0.0 if seed % 2 else 0.03
    angle = rng.uniform(0, 2 * np.pi)
    off = rng.uniform(0.002, 0.004) * np.array([np.cos(angle), np.sin(angle), 0.0])
    scene = SceneSpec(objects=(heavy,), markers=(GOAL,))
    with physics.PhysicsWorld(emb, scene) as world:
        run = runner(emb, scene, world)
        z0 = world.object_pose("obj").position[2]
        high = (off[0], off[1], dz + 0.12)
        assert run("reach", target="obj", offset=high).outcome == "success"
        res = run("reach", target="obj", offset=(off[0], off[1], dz), duration=1.0)
        assert res.outcome == "success", res.message
        free = float(world.read_state().arms["arm"].wrist_wrench[2])  # N, the free hand
        res = run("haptic_grasp", object="obj")
        assert res.outcome == "success", res.message
        assert res.signals["squeeze"] >= res.signals["squeeze_needed"] * 2.0 - 1e-9
        # The loading phase: the hand took up about half the weight, whatever preload the
        # squeeze locked (the wrist reads the hand's weight plus what it carries, downward),
        # and no more than the whole weight; the object did not leave the table for it.
        carried = free - float(world.read_state().arms["arm"].wrist_wrench[2])
        weight = heavy.mass * GRAVITY
        assert grasp.YIELD_CARRY * weight - grasp.YIELD_BAND - 0.6 <= carried <= weight + 0.6, \
            (carried, weight, res.message)
        assert abs(world.object_pose("obj").position[2] - z0) < 0.002
        res = run("lift", object="obj")
        assert res.outcome == "success", res.message
        assert world.object_pose("obj").position[2] - z0 > 0.12, "the object rose with the hand"
        assert res.signals["load"] == pytest.approx(heavy.mass * GRAVITY, rel=0.05)


@pytest.mark.slow
def test_slippery_and_light_objects_get_the_squeeze_they_need(emb):
    # A 0.5 kg box at friction 0.4 (pads 1.5: mu = 0.6), least squeeze 2 N: raised.
    slippery = box(mass=0.5, friction=0.4)
    scene = SceneSpec(objects=(slippery,), markers=(GOAL,))
    with physics.PhysicsWorld(emb, scene) as world:
        run = runner(emb, scene, world)
        res = pick(run, force=2.0)
        assert res.outcome == "success", res.message
        # Friction cone, 3 m/s^2 upward margin, safety 2: 2 * 0.5 (9.81 + 3) / (2 * 0.6).
        assert res.signals["squeeze_needed"] == pytest.approx(0.5 * (GRAVITY + 3.0) / 1.2,
                                                              rel=0.05)
        assert res.signals["squeeze"] > 10.0
        assert res.signals["grip_force"] == pytest.approx(res.signals["squeeze"], rel=0.15)
        res = run("lift", object="obj")
        assert res.outcome == "success", res.message
        assert res.signals["load"] == pytest.approx(0.5 * GRAVITY, rel=0.05)
    # 50 g: the least squeeze holds it; the wrist weighs it.
    light = box(mass=0.05)
    scene = SceneSpec(objects=(light,), markers=(GOAL,))
    with physics.PhysicsWorld(emb, scene) as world:
        run = runner(emb, scene, world)
        res = pick(run, force=5.0)
        assert res.outcome == "success", res.message
        assert res.signals["squeeze"] == pytest.approx(5.0)
        res = run("lift", object="obj")
        assert res.outcome == "success", res.message
        assert res.signals["load"] == pytest.approx(0.05 * GRAVITY, abs=0.1)


@pytest.mark.slow
def test_a_grip_too_weak_for_the_real_weight_is_resqueezed_during_lift(emb):
    """The belief says 0.1 kg, the box weighs 1 kg at friction 0.4: 2 N would let it slip.

    (tests/test_physics_grasp.py shows a 2 N grip dropping a heavy slippery cube.) The
    lift's grip watch weighs it once it hangs and re-squeezes; the box comes up.
    """
    real = box(mass=1.0, friction=0.4)
    believed = SceneSpec(objects=(dataclasses.replace(real, mass=0.1),), markers=(GOAL,))
    with physics.PhysicsWorld(emb, SceneSpec(objects=(real,), markers=(GOAL,))) as world:
        run = runner(emb, believed, world)
        z0 = world.object_pose("obj").position[2]
        res = pick(run, force=0.5, safety=1.0, carry_acceleration=0.0)
        assert res.outcome == "success", res.message
        assert res.signals["squeeze"] < 2.0
        res = run("lift", object="obj")
        assert res.outcome == "success", res.message
        assert "re-squeezed" in res.message
        assert world.object_pose("obj").position[2] - z0 > 0.12
        assert res.signals["load"] == pytest.approx(GRAVITY, rel=0.05)


@pytest.mark.slow
def test_a_slip_that_cannot_be_stopped_fails_as_a_slip(emb):
    """5 kg at friction 0.3 (mu 0.45): even 40 N per finger holds 36 N, not 49 N."""
    real = box(mass=5.0, friction=0.3)
    believed = SceneSpec(objects=(dataclasses.replace(real, mass=0.2),), markers=(GOAL,))
    with physics.PhysicsWorld(emb, SceneSpec(objects=(real,), markers=(GOAL,))) as world:
        run = runner(emb, believed, world)
        z0 = world.object_pose("obj").position[2]
        assert pick(run).outcome == "success"
        res = run("lift", object="obj")
        assert res.outcome == "failure"
        assert "slip" in res.message and "tip" not in res.message, res.message
        assert world.object_pose("obj").position[2] - z0 < 0.02, "the box stayed down"
        assert res.signals["load"] < 0.5 * 5.0 * GRAVITY


def test_an_object_no_squeeze_can_hold_is_a_failure_before_anything_moves(emb):
    heavy = box(mass=5.0, friction=0.2)  # needs 5 (9.81 + 3) / (2 * 0.3) = 107 N > 40 N
    scene = SceneSpec(objects=(heavy,), markers=(GOAL,))
    with physics.PhysicsWorld(emb, scene) as world:
        run = runner(emb, scene, world)
        w0 = world.read_state().grippers["arm"].width
        res = run("haptic_grasp", object="obj")
        assert res.outcome == "failure"
        assert "cannot hold 'obj'" in res.message
        assert "more than the gripper's 40 N" in res.message, res.message
        assert res.signals["squeeze_needed"] == pytest.approx(5.0 * (GRAVITY + 3.0) / 0.6,
                                                              rel=0.05)
        assert world.read_state().grippers["arm"].width == pytest.approx(w0, abs=1e-3)


def sphere(xy=(0.1, 0.0), z=0.025):
    return ObjectSpec("obj", "sphere", (0.025,), 0.1, 1.0, Pose((*xy, z)))


def can(xy=(0.1, 0.0)):
    return ObjectSpec("obj", "cylinder", (0.025, 0.08), 0.2, 1.0, Pose((*xy, 0.04)))


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["panda", "iiwa_wsg50"])
@pytest.mark.parametrize("shape", ["sphere", "can"])
def test_a_round_object_let_go_on_the_table_stays_where_it_was_put(robot, shape):
    """Before, a sphere let go at rest on the table spun up and rolled 12-19 cm away."""
    emb = load_embodiment(robot)
    obj, dz = (sphere(), 0.0) if shape == "sphere" else (can(), 0.02)  # the can above its centre
    scene = SceneSpec(objects=(obj,), markers=(GOAL,))
    with physics.PhysicsWorld(emb, scene) as world:
        run = runner(emb, scene, world)
        assert pick(run, offset=(0.0, 0.0, dz)).outcome == "success"
        assert run("lift", object="obj").outcome == "success"
        assert run("reach", target="goal", offset=(0.0, 0.0, 0.2)).outcome == "success"
        assert run("place", target="goal", object="obj").outcome == "success"
        res = run("release", width=emb.gripper_of("arm").max_width)
        assert res.outcome == "success", res.message
        rest = np.array(res.signals["rest_position"])
        truth = np.array(world.object_pose("obj").position)
        np.testing.assert_allclose(rest, truth, atol=1e-3)  # noise-free vision here
        assert res.signals["roll"] < 0.01
        assert np.linalg.norm(truth[:2] - np.array(GOAL.pose.position[:2])) < 0.015
        for _ in range(60):  # and it stays there
            world.step(None)
        assert np.linalg.norm(np.array(world.object_pose("obj").position) - truth) < 2e-3


@pytest.mark.slow
def test_a_sphere_let_go_on_an_edge_rolls_off_and_release_says_so(emb):
    """Put down over the edge of a 5 cm box, the sphere rolls off when let go: failure."""
    block = box(xy=(0.1, 0.25), name="block", mass=1.0)
    edge = MarkerSpec(name="edge", pose=Pose((0.1, 0.25 + 0.025 + 0.012, 0.05)))
    scene = SceneSpec(objects=(sphere(), block), markers=(GOAL, edge))
    with physics.PhysicsWorld(emb, scene) as world:
        run = runner(emb, scene, world)
        assert pick(run).outcome == "success"
        assert run("lift", object="obj").outcome == "success"
        assert run("reach", target="edge", offset=(0.0, 0.0, 0.2)).outcome == "success"
        res = run("place", target="edge", object="obj")
        assert res.outcome == "success", res.message
        let_go = np.array(world.object_pose("obj").position)
        res = run("release", object="obj")
        assert res.outcome == "failure", res.message
        assert "roll" in res.message, res.message
        moved = np.linalg.norm(np.array(world.object_pose("obj").position)[:2] - let_go[:2])
        assert moved > 0.02
        assert res.signals["roll"] > 0.02
