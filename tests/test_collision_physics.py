"""Collision-aware, straight-where-it-matters motion, executed in PyBullet and measured there.

Like a stranger: a wall between start and goal that the old planner's
direct path would hit, a neighbour beside the target, the other arm of
dual_panda in the way, a Panda on a pedestal at the far edge of a larger
table facing -x; clearances are measured in the physics (PyBullet's closest
points between the robot's links and the obstacle), not in the planner.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from forethought.architecture.bench_grid import far_panda_config
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    EmbodimentSpec,
    MarkerSpec,
    ObjectBelief,
    ObjectSpec,
    Pose,
    SceneSpec,
)
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.simulator import physics
from forethought.skills import registry
from forethought.skills.base import SkillContext, run_skill
from forethought.skills.collision import (
    arm_spheres,
    object_obstacle,
    other_arm_obstacles,
    world_obstacles,
)
from forethought.skills.grasp_choice import gripper_geometry
from forethought.skills.grasp_planner import grasp_candidates
from forethought.skills.kinematics import kinematics_for
from forethought.skills.planning import path_hit, plan_to_pose
from forethought.skills.posture import grasp_rotation, solver_for
from forethought.world_model import BeliefWorld

#: m, the issue's bound on executed clearance from anything the arm should not touch.
CLEARANCE = 0.01
#: m, the issue's bound on a straight segment's deviation from its line.
STRAIGHT = 0.002


class TruthWorld(BeliefWorld):
    """Belief that reads object poses from the physics it plans for (as in test_skills_physics)."""

    def __init__(self, emb: EmbodimentSpec, scene: SceneSpec, world: physics.PhysicsWorld):
        super().__init__(emb, scene, position_std=0.001)
        self.world = world

    def object(self, name: str) -> ObjectBelief:
        b = super().object(name)
        return dataclasses.replace(b, pose=self.world.object_pose(name))


def far_panda(tmp_path: Path) -> EmbodimentSpec:
    """The Panda on a 6 cm pedestal at the far edge of a 1.8 m table, facing -x."""
    return load_embodiment(far_panda_config(tmp_path))


def box(name: str, size: tuple[float, float, float], xy: tuple[float, float],
        mass: float = 0.2) -> ObjectSpec:
    return ObjectSpec(name=name, shape="box", size=size, mass=mass, friction=1.0,
                      pose=Pose((xy[0], xy[1], size[2] / 2)))


class Recorder:
    """Runs skills on a world and records, after every control period, tip and clearance."""

    def __init__(self, emb: EmbodimentSpec, scene: SceneSpec, world: physics.PhysicsWorld,
                 watch: tuple[str, ...] = (), arms: tuple[str, ...] = ()) -> None:
        self.emb, self.world = emb, world
        self.belief = TruthWorld(emb, scene, world)
        self.watch = watch
        self.arms = arms
        self.tips: list[np.ndarray] = []
        self.clearance = np.inf

    def _on_step(self, arm: str) -> object:
        def hook(state: object, command: object) -> None:
            self.tips.append(np.asarray(self.world.tip_pose(arm).position))
            self.clearance = min(self.clearance, self.min_distance(arm))
        return hook

    def min_distance(self, arm: str) -> float:
        """Closest distance (m) in PyBullet between the arm's robot body and the watched
        objects and arms (0.1 m, or 0.3 m for an arm, when farther)."""
        client = self.world.client
        body = self.world.arm_handles(arm).body
        best = np.inf
        for name in self.watch:
            ob = self.world._object(name).body
            for cp in client.getClosestPoints(body, ob, 0.1):
                best = min(best, float(cp[8]))
        for other in self.arms:
            best = min(best, _arm_gap(self.world, arm, other))
        return best

    def run(self, name: str, arm: str = "arm", **params: object):
        ctx = SkillContext(arm=arm, embodiment=self.emb, world=self.belief,
                           kinematics=kinematics_for(self.emb), rng=np.random.default_rng(0),
                           path=f"test/{name}")
        self.tips = []
        return run_skill(registry.get(name)(params, ctx), self.world,
                         on_step=self._on_step(arm))  # type: ignore[arg-type]


def deviation(tips: list[np.ndarray], a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance (m) of recorded tip positions from the segment a-b."""
    ab = b - a
    worst = 0.0
    for p in tips:
        t = float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0))
        worst = max(worst, float(np.linalg.norm(p - (a + t * ab))))
    return worst


@pytest.mark.parametrize("robot", ["panda", "iiwa_wsg50", "far"])
def test_descent_onto_a_post_is_straight_in_physics(robot: str, tmp_path: Path) -> None:
    emb = far_panda(tmp_path) if robot == "far" else load_embodiment(robot)
    xy = (0.3, 0.1) if robot == "far" else (0.12, -0.1)
    post = box("post", (0.04, 0.04, 0.10), xy, 0.3)
    scene = SceneSpec(objects=(post, box("nb", (0.05, 0.05, 0.05), (xy[0], xy[1] + 0.12))))
    with physics.PhysicsWorld(emb, scene) as world:
        rec = Recorder(emb, scene, world, watch=("nb",))
        arm = emb.arms[0].name
        res = rec.run("reach", arm, target="post", offset=(0.0, 0.0, 0.12 + 0.05))
        assert res.outcome == "success", res.message
        start = np.asarray(world.tip_pose(arm).position)
        # 3 cm above the planned top grasp, which sits where the palm clears the post's top.
        (gripper,) = [g for g in emb.grippers if g.arm == arm]
        grasp = grasp_candidates("box", post.size, post.pose.position, post.pose.orientation,
                                 gripper_geometry(gripper), approach="top")[0]
        goal = np.array([xy[0], xy[1], grasp.position[2] + 0.03])
        res = rec.run("reach", arm, target="post", offset=(0.0, 0.0, 0.03))
        assert res.outcome == "success", res.message
        dev = deviation(rec.tips, start, goal)
        assert dev <= STRAIGHT, f"descent left its line by {dev * 1000:.2f} mm"
        assert np.linalg.norm(rec.tips[-1] - goal) < 0.005
        assert rec.clearance >= CLEARANCE, f"came {rec.clearance * 1000:.1f} mm from 'nb'"
        moved = np.linalg.norm(np.subtract(world.object_pose("post").position,
                                           post.pose.position))
        assert moved < 1e-3, "the descent must not touch the post"
    print(f"\n{robot}: descent deviation {dev * 1000:.2f} mm, clearance to the neighbour "
          f"{rec.clearance * 1000:.0f} mm")


def _peaks(speed: np.ndarray) -> int:
    """Local maxima of a speed profile above 15 % of its largest value."""
    s = np.asarray(speed)
    inner = (s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:]) & (s[1:-1] > 0.15 * s.max())
    return int(inner.sum())


def test_a_wall_between_start_and_goal_gets_a_bounce_that_clears_it_in_physics() -> None:
    emb = load_embodiment("panda")
    wall = box("wall", (0.2, 0.03, 0.3), (0.2, 0.0), 5.0)
    scene = SceneSpec(objects=(wall,), markers=(MarkerSpec("a", Pose((0.2, -0.2, 0.0))),
                                                MarkerSpec("b", Pose((0.2, 0.2, 0.0)))))
    with physics.PhysicsWorld(emb, scene) as world:
        rec = Recorder(emb, scene, world, watch=("wall",))
        res = rec.run("reach", target="a", offset=(0.0, 0.0, 0.1))
        assert res.outcome == "success", res.message
        q0 = world.read_state().arms["arm"].q
        kin = kinematics_for(emb)["arm"]
        sph = arm_spheres(emb, "arm")
        obstacles = world_obstacles(rec.belief)
        # The old planner (table only) goes straight through the wall.
        ctx = SkillContext("arm", emb, rec.belief, kinematics_for(emb), np.random.default_rng(0))
        old = plan_to_pose(ctx, kin, q0, np.array([0.2, 0.2, 0.1]), grasp_rotation(0.0), 2.0,
                           table_z=0.0)
        assert old.trajectory is not None
        hit = path_hit(sph, old.trajectory, obstacles, 0.0)
        assert hit is not None and hit.clearance < 0 and hit.obstacle == "object 'wall'"
        new = plan_to_pose(ctx, kin, q0, np.array([0.2, 0.2, 0.1]), grasp_rotation(0.0), 2.0,
                           table_z=0.0, obstacles=obstacles, spheres=sph)
        assert new.trajectory is not None, new.message
        assert new.bounced
        # Hand speed: the direct movement is bell-shaped (one peak), the bounce biphasic.
        ts = np.linspace(0.0, 1.0, 201)
        for plan, peaks in ((old, 1), (new, 2)):
            tr = plan.trajectory
            assert tr is not None
            qs, _ = tr.sample(ts * tr.duration)
            tips = np.array([kin.fk(q)[0] for q in qs])
            speed = np.linalg.norm(np.diff(tips, axis=0), axis=1)
            assert _peaks(speed) == peaks
        res = rec.run("reach", target="b", offset=(0.0, 0.0, 0.1))
        assert res.outcome == "success", res.message
        assert "bounce" in res.message
        assert rec.clearance >= CLEARANCE, f"came {rec.clearance * 1000:.1f} mm from the wall"
        assert np.linalg.norm(np.subtract(world.object_pose("wall").position,
                                          wall.pose.position)) < 1e-3
    print(f"\nwall: executed clearance {rec.clearance * 1000:.0f} mm")


def test_a_wall_no_posture_clears_is_refused_naming_the_link_and_the_wall() -> None:
    """A 1.2 m high, 1 m long wall across the reach: the plan fails and says what it would hit."""
    emb = load_embodiment("panda")
    kin, sph = kinematics_for(emb)["arm"], arm_spheres(emb, "arm")
    ctx = SkillContext("arm", emb, SceneWorld(SceneSpec()), kinematics_for(emb),
                       np.random.default_rng(0))
    q0 = solver_for(kin).final_posture(np.asarray(emb.arm("arm").home),
                                       np.array([0.2, -0.25, 0.1]), grasp_rotation(0.0)).q
    wall = object_obstacle("wall", "box", (1.0, 0.03, 1.2), (0.05, 0.0, 0.6), (0, 0, 0, 1))
    plan = plan_to_pose(ctx, kin, q0, np.array([0.2, 0.25, 0.1]), grasp_rotation(0.0), 2.0,
                        table_z=0.0, obstacles=[wall], spheres=sph)
    assert plan.trajectory is None
    assert re.search(r"collision: arm link panda_\w+ with object 'wall' \(clearance -?\d+ mm\)",
                     plan.message), plan.message
    assert "tip error" not in plan.message


def _park_left_across(world: physics.PhysicsWorld, emb: EmbodimentSpec) -> np.ndarray:
    """Park dual_panda's left arm across the middle of the table (hand near (0.18, 0.04))."""
    left = np.asarray(emb.arm("left").home, dtype=float).copy()
    left[0] = -1.2
    left[1], left[3] = 0.6, -1.6
    world.set_arm_joints("left", left)
    return left


def _arm_gap(world: physics.PhysicsWorld, a: str, b: str) -> float:
    """Closest distance (m) in PyBullet between the bodies of two arms (0.3 if farther)."""
    ba, bb = world.arm_handles(a).body, world.arm_handles(b).body
    return min((float(cp[8]) for cp in world.client.getClosestPoints(ba, bb, 0.3)), default=0.3)


def _naive_hit(emb: EmbodimentSpec, belief: TruthWorld, world: physics.PhysicsWorld, arm: str,
               target: np.ndarray) -> float:
    """Clearance (m) from the other arm of the table-only plan (the old planner) to ``target``."""
    kins = kinematics_for(emb)
    ctx = SkillContext(arm, emb, belief, kins, np.random.default_rng(0))
    state = world.read_state()
    old = plan_to_pose(ctx, kins[arm], state.arms[arm].q, target, grasp_rotation(0.0), 2.0,
                       table_z=0.0)
    assert old.trajectory is not None, old.message
    hit = path_hit(arm_spheres(emb, arm), old.trajectory,
                   other_arm_obstacles(emb, arm, state), 0.0)
    assert hit is not None
    return hit.clearance


@pytest.mark.parametrize("goal", [(0.0, 0.2, 0.05), (0.3, -0.2, 0.15)])
def test_dual_panda_plans_around_the_other_arm(goal: tuple[float, float, float]) -> None:
    """The left arm parked across the middle: the right arm's move is planned around it.

    From above (0.1, -0.25) the right arm goes under the parked left arm to
    (0.0, 0.2) near the table, or out past its hand to (0.3, -0.2); the
    table-only plan drives a link into the left arm. Executed in PyBullet, the
    two arms keep at least 1 cm apart over the whole movement.
    """
    emb = load_embodiment("dual_panda")
    scene = SceneSpec(markers=(MarkerSpec("a", Pose((0.1, -0.25, 0.0))),
                               MarkerSpec("b", Pose((goal[0], goal[1], 0.0)))))
    with physics.PhysicsWorld(emb, scene) as world:
        _park_left_across(world, emb)
        rec = Recorder(emb, scene, world, arms=("left",))
        res = rec.run("reach", "right", target="a", offset=(0.0, 0.0, 0.15))
        assert res.outcome == "success", res.message
        naive = _naive_hit(emb, rec.belief, world, "right", np.asarray(goal))
        assert naive < 0.0, f"the table-only plan should hit the left arm (clearance {naive})"
        rec.clearance = np.inf
        res = rec.run("reach", "right", target="b", offset=(0.0, 0.0, goal[2]))
        assert res.outcome == "success", res.message
        tip = np.asarray(world.tip_pose("right").position)
        assert np.linalg.norm(tip - np.asarray(goal)) < 0.01
        assert rec.clearance >= CLEARANCE, \
            f"the arms came {rec.clearance * 1000:.1f} mm apart ({res.message})"
    print(f"\ndual_panda to {goal}: naive plan {naive * 1000:.0f} mm, executed gap "
          f"{rec.clearance * 1000:.0f} mm; {res.message[:160]}")


def test_dual_panda_refuses_a_goal_where_the_hand_itself_meets_the_other_arm() -> None:
    """With the hand top-down at (0.25, 0.2, 0.15) its own spheres overlap the parked left
    hand: no posture of the right arm helps, and the refusal names the left arm's link."""
    emb = load_embodiment("dual_panda")
    scene = SceneSpec(markers=(MarkerSpec("a", Pose((0.1, -0.25, 0.0))),
                               MarkerSpec("b", Pose((0.25, 0.2, 0.0)))))
    with physics.PhysicsWorld(emb, scene) as world:
        _park_left_across(world, emb)
        rec = Recorder(emb, scene, world, arms=("left",))
        assert rec.run("reach", "right", target="a", offset=(0.0, 0.0, 0.15)).outcome \
            == "success"
        q_before = world.read_state().arms["right"].q.copy()
        res = rec.run("reach", "right", target="b", offset=(0.0, 0.0, 0.15))
        assert res.outcome == "failure"
        assert re.search(r"gripper would hit: collision: arm link panda_\w+ with arm 'left' "
                         r"link panda_\w+", res.message), res.message
        assert "tip error" not in res.message
        # Refused before moving: the arm stayed where it was.
        np.testing.assert_allclose(world.read_state().arms["right"].q, q_before, atol=1e-3)
        assert _arm_gap(world, "right", "left") >= CLEARANCE


def test_dual_panda_one_armed_reach_across_the_middle_keeps_clear_of_the_idle_arm() -> None:
    """The issue's case: the left arm alone reaches across the middle, to a spot 25 cm in front
    of the right arm's base (-0.05, -0.15), hand top-down at yaw 0, the right arm idle at
    home. From the left home posture Pa's nearest posture keeps joint 1 turned the other way
    (+0.47 rad) and folds the arm round, sweeping link 6 into the right arm's link 2 (the
    table-only plan). Pa with eq. 9 then finds a posture that keeps the margin from the right
    arm (or, when it does not, the planner solves Pa again with joint 1 turned toward the
    target); the movement there and the straight descent keep clear of the idle arm."""
    emb = load_embodiment("dual_panda")
    scene = SceneSpec(markers=(MarkerSpec("spot", Pose((-0.05, -0.15, 0.0))),))
    with physics.PhysicsWorld(emb, scene) as world:
        rec = Recorder(emb, scene, world, arms=("right",))
        naive = _naive_hit(emb, rec.belief, world, "left", np.array([-0.05, -0.15, 0.12]))
        assert naive < 0.0, f"the table-only plan should hit the right arm (clearance {naive})"
        res = rec.run("reach", "left", target="spot", offset=(0.0, 0.0, 0.12))
        assert res.outcome == "success", res.message
        if "first joint turned toward the target" in res.message:
            assert world.read_state().arms["left"].q[0] < -1.0  # turned toward the right side
        else:
            assert "final posture moved away from an obstacle (eq. 9)" in res.message
        q_above = np.array(world.read_state().arms["left"].q)
        start = np.asarray(world.tip_pose("left").position)
        res = rec.run("reach", "left", target="spot", offset=(0.0, 0.0, 0.04))
        assert res.outcome == "success", res.message
        goal = np.array([-0.05, -0.15, 0.04])
        assert deviation(rec.tips, start, goal) <= STRAIGHT
        assert rec.clearance >= CLEARANCE, f"the arms came {rec.clearance * 1000:.1f} mm apart"
    print(f"\ndual_panda left across: naive {naive * 1000:.0f} mm, executed gap "
          f"{rec.clearance * 1000:.0f} mm, joint 1 above the spot {q_above[0]:+.2f} rad "
          f"({res.message})")


def test_prediction_names_a_palm_that_hits_the_object() -> None:
    """Reaching a post's centre drives the palm into its top: the belief says so, with force.

    An object target would be grasped where the palm clears the top (the grasp
    planner), so the tip is sent to the centre through a marker at the post.
    """
    emb = load_embodiment("panda")
    post = box("post", (0.04, 0.04, 0.10), (0.12, 0.0), 0.3)
    spot = MarkerSpec("spot", Pose((0.12, 0.0, 0.0)))
    scene = SceneSpec(objects=(post,), markers=(spot,))
    with BeliefWorld(emb, scene) as belief:
        ctx = SkillContext("arm", emb, belief, kinematics_for(emb), np.random.default_rng(0),
                           path="t/reach")
        pre = belief.predict(lambda r: run_skill(registry.get("reach")(
            {"target": "post", "offset": (0.0, 0.0, 0.15)}, ctx), r))
        assert pre.outcome == "success", pre.result.message
        belief.adopt(pre)
        pred = belief.predict(lambda r: run_skill(registry.get("reach")(
            {"target": "spot", "offset": (0.0, 0.0, 0.05)}, ctx), r))
        assert pred.outcome == "failure"
        assert re.match(r"collision: arm 'arm' link panda_\w+ with object 'post' \(\d+ N\)",
                        pred.result.message), pred.result.message
        assert pred.collisions and pred.collisions[0].force >= 5.0
        belief.discard(pred)
