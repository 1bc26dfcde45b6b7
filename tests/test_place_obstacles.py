"""place (and a carrying reach) keep the held object and the arm clear of other objects.

A cube is picked and lifted; between it and the goal stands a wall that the
old place path (joint space, table only) sweeps the cube through. The new
path treats the cube as part of the hand (skills/held.py) and goes over the
wall; clearances are measured in the physics every control period
(PyBullet's closest points between the wall and the robot, and between the
wall and the cube), and the cube must end at the goal. In the carry case a
reach takes the cube over the wall to above the goal first, with the same
held-object spheres, and place only lowers it.
"""

from __future__ import annotations

import numpy as np
import pytest
from skills_support import TruthWorld

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    EmbodimentSpec,
    MarkerSpec,
    ObjectSpec,
    Pose,
    SceneSpec,
)
from forethought.skills import registry
from forethought.skills.base import SkillContext, SkillResult, run_skill
from forethought.skills.collision import arm_spheres, closest_hit, world_obstacles
from forethought.skills.held import with_held_object
from forethought.skills.kinematics import kinematics_for
from forethought.skills.planning import TABLE_MARGIN, path_hit, plan_to_pose
from forethought.skills.posture import grasp_rotation

physics = pytest.importorskip("forethought.simulator.physics")

#: m, the issue's bound on executed clearance.
CLEARANCE = 0.01



def box(name: str, size: tuple[float, float, float], xy: tuple[float, float],
        mass: float) -> ObjectSpec:
    return ObjectSpec(name=name, shape="box", size=size, mass=mass, friction=1.0,
                      pose=Pose((xy[0], xy[1], size[2] / 2)))


class Runner:
    def __init__(self, emb: EmbodimentSpec, scene: SceneSpec,
                 world: physics.PhysicsWorld) -> None:
        self.emb, self.world = emb, world
        self.belief = TruthWorld(scene, world)
        self.gap = np.inf

    def closest(self, a: int, b: int) -> float:
        return min((float(cp[8]) for cp in self.world.client.getClosestPoints(a, b, 0.2)),
                   default=0.2)

    def run(self, name: str, watch: tuple[str, str] | None = None,
            **params: object) -> SkillResult:
        ctx = SkillContext(arm="arm", embodiment=self.emb, world=self.belief,
                           kinematics=kinematics_for(self.emb), rng=np.random.default_rng(0),
                           path=f"test/{name}")

        def hook(state: object, command: object) -> None:
            if watch is None:
                return
            held, wall = (self.world._object(n).body for n in watch)
            robot = self.world.arm_handles("arm").body
            self.gap = min(self.gap, self.closest(robot, wall), self.closest(held, wall))

        return run_skill(registry.get(name)(params, ctx), self.world, on_step=hook)


@pytest.mark.parametrize(("robot", "cube_xy", "wall_xy", "goal_xy", "carry"), [
    ("panda", (0.1, -0.18), (0.12, 0.03), (0.12, 0.2), False),
    ("iiwa_wsg50", (0.0, -0.2), (0.05, 0.0), (0.05, 0.2), False),
    ("panda", (0.15, -0.15), (0.15, 0.05), (0.15, 0.22), True),
])
def test_place_carries_the_cube_over_a_wall_the_old_path_hits(
        robot: str, cube_xy: tuple[float, float], wall_xy: tuple[float, float],
        goal_xy: tuple[float, float], carry: bool) -> None:
    """``carry``: a reach to 8 cm above the goal carries the cube there first (the same
    held-object spheres), and place only lowers it."""
    emb = load_embodiment(robot)
    cube = box("cube", (0.05, 0.05, 0.05), cube_xy, 0.2)
    wall = box("wall", (0.25, 0.03, 0.16), wall_xy, 5.0)
    scene = SceneSpec(objects=(cube, wall), markers=(MarkerSpec("goal", Pose((*goal_xy, 0.0))),))
    with physics.PhysicsWorld(emb, scene) as world:
        run = Runner(emb, scene, world)
        for skill, params in (("reach", {"target": "cube", "offset": (0.0, 0.0, 0.1)}),
                              ("reach", {"target": "cube"}),
                              ("haptic_grasp", {"object": "cube"}),
                              ("lift", {"object": "cube", "height": 0.1})):
            res = run.run(skill, **params)
            assert res.outcome == "success", f"{skill}: {res.message}"
        # The old path (table only, the cube's hang as the tip's margin) hits the wall.
        state = world.read_state()
        kin = kinematics_for(emb)["arm"]
        q = np.asarray(state.arms["arm"].q)
        tip, r_tip = kin.fk(q)
        held = run.belief.object("cube")
        hang = tip[2] - held.pose.position[2]
        top = np.array([goal_xy[0], goal_xy[1], 0.025 + hang + (0.08 if carry else 0.05)])
        rot = grasp_rotation(float(np.arctan2(r_tip[1, 0], r_tip[0, 0])))
        if carry:
            rot = grasp_rotation(0.0)  # a reach to the marker: top-down at its yaw
        ctx = SkillContext("arm", emb, run.belief, kinematics_for(emb), np.random.default_rng(0))
        old = plan_to_pose(ctx, kin, q, top, rot, 2.0, table_z=0.0,
                           margin=TABLE_MARGIN + 0.05)
        assert old.trajectory is not None, old.message
        spheres = with_held_object(arm_spheres(emb, "arm"), q, "cube", "box", cube.size,
                                   held.pose.position, held.pose.orientation)
        others = world_obstacles(run.belief, ("cube",))
        hit = path_hit(spheres, old.trajectory, others, 0.0)
        assert hit is not None and hit.clearance < 0.0 and hit.obstacle == "object 'wall'", hit
        # The cube itself goes into the wall (not only the arm): the held spheres matter.
        cube_only = np.array([link == "held 'cube'" for link in spheres.links])
        qs, _ = old.trajectory.sample(np.linspace(0.0, old.trajectory.duration, 41))
        cube_gap = min(h.clearance for h in (closest_hit(spheres, qi, others, None, cube_only)
                                             for qi in qs) if h is not None)
        assert cube_gap < 0.0
        run.gap = np.inf
        if carry:
            res = run.run("reach", watch=("cube", "wall"), target="goal",
                          offset=(0.0, 0.0, 0.025 + hang + 0.08))
            assert res.outcome == "success", res.message
            assert "bounce" in res.message, res.message
            assert "cube" in world.held_objects("arm")
        res = run.run("place", watch=("cube", "wall"), target="goal", object="cube")
        assert res.outcome == "success", res.message
        if not carry:
            assert "bounce" in res.message, res.message
        assert run.gap >= CLEARANCE, f"came {run.gap * 1000:.1f} mm from the wall"
        res = run.run("release", watch=("cube", "wall"))
        assert res.outcome == "success", res.message
        for _ in range(30):
            world.step(None)
        end = np.asarray(world.object_pose("cube").position)
        assert np.linalg.norm(end[:2] - np.asarray(goal_xy)) < 0.02
        assert end[2] == pytest.approx(0.025, abs=0.003)
        assert np.linalg.norm(np.subtract(world.object_pose("wall").position,
                                          wall.pose.position)) < 1e-3
    print(f"\n{robot}: old path {hit.link} {hit.clearance * 1000:.0f} mm into the wall (cube "
          f"{cube_gap * 1000:.0f} mm); "
          f"executed gap {run.gap * 1000:.0f} mm; cube {np.round(end, 3).tolist()}")
