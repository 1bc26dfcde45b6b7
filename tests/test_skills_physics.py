"""The shipped skills in PyBullet (simulator.physics.PhysicsWorld): a whole pick and place.

The skills run in-process with run_skill, exactly as the belief robot runs
them. The world interface reads the physics world's truth, as the belief world
does for its own physics.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
from skills_support import TruthWorld, panda, pick_place_scene

from forethought.skills import registry
from forethought.skills.base import SkillContext, run_skill
from forethought.skills.kinematics import kinematics_for

physics = pytest.importorskip("forethought.simulator.physics")

G = 9.81



def _runner(emb, scene, world):
    kin = kinematics_for(emb)
    belief = TruthWorld(scene, world)
    walls: dict[str, float] = {}

    def run(name: str, **params):
        ctx = SkillContext(
            arm="arm",
            embodiment=emb,
            world=belief,
            kinematics=kin,
            rng=np.random.default_rng(0),
            path=f"pick_place/{name}",
        )
        t = time.perf_counter()
        res = run_skill(registry.get(name)(params, ctx), world)
        walls[f"{len(walls)}:{name}"] = time.perf_counter() - t
        return res

    return run, walls


@pytest.fixture(scope="module")
def emb():
    return panda()


def test_pick_and_place_moves_the_cube_to_the_goal(emb):
    scene = pick_place_scene()
    with physics.PhysicsWorld(emb, scene) as world:
        run, walls = _runner(emb, scene, world)
        cube0 = np.array(world.object_pose("cube").position)
        t0 = world.time
        wall0 = time.perf_counter()

        res = run("reach", target="cube", offset=(0.0, 0.0, 0.1))
        assert res.outcome == "success", res.message
        res = run("reach", target="cube", duration=1.0)
        assert res.outcome == "success", res.message
        np.testing.assert_allclose(world.object_pose("cube").position, cube0, atol=2e-3)

        res = run("haptic_grasp", object="cube")
        assert res.outcome == "success", res.message
        assert res.signals["grasp_width"] == pytest.approx(0.05, abs=0.005)
        assert res.signals["grip_force"] == pytest.approx(20.0, abs=2.0)

        res = run("lift", object="cube")
        assert res.outcome == "success", res.message
        assert world.object_pose("cube").position[2] - cube0[2] > 0.1
        load = res.signals["load"]
        assert load > 0.5 * 0.1 * G, "lifting the cube loads the wrist"

        res = run("reach", target="goal", offset=(0.0, 0.0, 0.2))
        assert res.outcome == "success", res.message
        assert "cube" in world.held_objects("arm")

        res = run("place", target="goal", object="cube")
        assert res.outcome == "success", res.message
        touchdown = res.signals["touchdown_height"]
        # Relieved: the arm no longer presses the cube down (it pressed about 13 N before).
        fz = world.read_state().arms["arm"].wrist_wrench[2]
        hand = -kinematics_for(emb)["arm"].wrist_mass * G
        assert hand - 0.1 * G - 0.5 < fz < hand + 1.5
        res = run("release")
        assert res.outcome == "success", res.message
        res = run("retreat")
        assert res.outcome == "success", res.message
        sim = world.time - t0
        wall = time.perf_counter() - wall0

        for _ in range(30):  # let the cube come to rest
            world.step(None)
        cube = np.array(world.object_pose("cube").position)
        goal = np.array(scene.marker("goal").pose.position)
        assert np.linalg.norm(cube[:2] - goal[:2]) < 0.02
        assert cube[2] == pytest.approx(0.025, abs=0.003), "resting on the table"
        assert world.contacts("cube") == {"table"}
    print(
        f"\npick and place: {sim:.2f} s simulated in {wall:.2f} s wall; lift load "
        f"{load:.3f} N (m g = {0.1 * G:.3f} N); touchdown at tip z {touchdown:.4f} m"
    )
    for k, v in walls.items():
        print(f"  {k:>16}: {v * 1e3:6.0f} ms wall")


def test_lift_weighs_the_held_object(emb):
    """``load`` is the held object's weight m g, for a light and a heavier cube."""
    loads = []
    for mass in (0.1, 0.3):
        scene = pick_place_scene()
        cube = dataclasses.replace(scene.objects[0], mass=mass)
        scene = dataclasses.replace(scene, objects=(cube,))
        with physics.PhysicsWorld(emb, scene) as world:
            run, _ = _runner(emb, scene, world)
            assert run("reach", target="cube", offset=(0.0, 0.0, 0.1)).outcome == "success"
            assert run("reach", target="cube", duration=1.0).outcome == "success"
            assert run("haptic_grasp", object="cube").outcome == "success"
            res = run("lift", object="cube")
            assert res.outcome == "success", res.message
            loads.append(res.signals["load"])
        assert loads[-1] == pytest.approx(mass * G, abs=0.05)
    print(f"\nlift: load {loads[0]:.3f} / {loads[1]:.3f} N for 0.1 / 0.3 kg "
          f"(m g = {0.1 * G:.3f} / {0.3 * G:.3f} N)")


def test_guarded_reach_feels_the_table(emb):
    scene = pick_place_scene()
    with physics.PhysicsWorld(emb, scene) as world:
        run, _ = _runner(emb, scene, world)
        # Moving freely through the air is no contact ...
        res = run("reach", target="cube", offset=(0.0, -0.2, 0.1), guarded=True)
        assert res.outcome == "success", res.message
        # ... aiming the tip 2 cm into the table beside the cube is: the fingers hit the top.
        res = run("reach", target="cube", offset=(0.0, -0.2, -0.045), guarded=True)
        assert res.outcome == "contact", res.message
        assert "wrist force changed" in res.message
        assert world.tip_pose("arm").position[2] > -0.02


def test_haptic_grasp_on_nothing_fails_in_physics(emb):
    scene = pick_place_scene()
    with physics.PhysicsWorld(emb, scene) as world:
        run, _ = _runner(emb, scene, world)
        res = run("haptic_grasp", object="cube")  # the hand is at home, far from the cube
    assert res.outcome == "failure" and "closed on nothing" in res.message
