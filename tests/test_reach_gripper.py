"""reach opens an empty, closed gripper before it goes down onto an object; never a full one.

In PyBullet (simulator.physics.PhysicsWorld), as a user would meet it: a
haptic_grasp that closed on nothing leaves the fingers shut (or a task left
them partly closed); the next reach onto an object must open them to the
planned grasp's opening before the straight descent, or the fingers land on
the object. Holding an object, a reach toward another object (to stack on it)
must leave the grip alone.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from skills_support import TruthWorld

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    EmbodimentSpec,
    ObjectSpec,
    Pose,
    SceneSpec,
)
from forethought.skills import registry
from forethought.skills.base import SkillContext, SkillResult, run_skill
from forethought.skills.kinematics import kinematics_for
from forethought.skills.library import reach as reach_module

physics = pytest.importorskip("forethought.simulator.physics")



class Runner:
    """Runs skills on a physics world; records what touched ``watch`` and the gripper width."""

    def __init__(self, emb: EmbodimentSpec, scene: SceneSpec, world: physics.PhysicsWorld,
                 watch: str) -> None:
        self.emb, self.world, self.watch = emb, world, watch
        self.arm = emb.arms[0].name
        self.belief = TruthWorld(scene, world)
        self.touched: set[str] = set()
        self.widths: list[float] = []

    def run(self, name: str, **params: object) -> SkillResult:
        ctx = SkillContext(arm=self.arm, embodiment=self.emb, world=self.belief,
                           kinematics=kinematics_for(self.emb), rng=np.random.default_rng(0),
                           path=f"test/{name}")
        self.touched, self.widths = set(), []

        def hook(state: object, command: object) -> None:
            self.touched |= self.world.contacts(self.watch) - {"table"}
            self.widths.append(self.world.read_state().grippers[self.arm].width)

        return run_skill(registry.get(name)(params, ctx), self.world, on_step=hook)


def can(xy: tuple[float, float]) -> ObjectSpec:
    """An upright can, r 2.5 cm, h 8 cm, 0.2 kg."""
    return ObjectSpec(name="can", shape="cylinder", size=(0.025, 0.08), mass=0.2, friction=1.0,
                      pose=Pose((xy[0], xy[1], 0.04)))


def _reach_down(run: Runner) -> tuple[SkillResult, SkillResult]:
    """The approach above the object, then the straight descent onto its grasp."""
    approach = run.run("reach", target="can", offset=(0.0, 0.0, 0.1))
    descent = run.run("reach", target="can")
    return approach, descent


@pytest.mark.parametrize(("robot", "xy"), [("panda", (0.15, -0.12)),
                                           ("iiwa_wsg50", (0.05, 0.15))])
def test_reach_opens_fingers_closed_on_nothing_before_the_descent(
        robot: str, xy: tuple[float, float]) -> None:
    """A grasp at home closes on nothing; the next reach opens the fingers on its way, the
    descent touches nothing, and the grasp that follows holds the can."""
    emb = load_embodiment(robot)
    scene = SceneSpec(objects=(can(xy),))
    with physics.PhysicsWorld(emb, scene) as world:
        run = Runner(emb, scene, world, "can")
        failed = run.run("haptic_grasp", object="can")
        assert failed.outcome == "failure" and "closed on nothing" in failed.message
        closed = world.read_state().grippers[run.arm].width
        assert closed < 0.005
        approach, descent = _reach_down(run)
        assert approach.outcome == "success", approach.message
        assert "opened the empty gripper" in approach.message
        assert descent.outcome == "success", descent.message
        assert run.touched == set(), f"the descent touched the can: {run.touched}"
        assert min(run.widths) > 0.05 + 0.002, "open wider than the can all the way down"
        moved = np.linalg.norm(np.subtract(world.object_pose("can").position,
                                           scene.objects[0].pose.position))
        assert moved < 1e-3
        grasp = run.run("haptic_grasp", object="can")
        assert grasp.outcome == "success", grasp.message
        lift = run.run("lift", object="can")
        assert lift.outcome == "success", lift.message
        assert world.object_pose("can").position[2] > 0.04 + 0.1
    print(f"\n{robot}: closed at {closed * 1000:.1f} mm; {approach.message}")


def test_without_opening_the_closed_fingers_land_on_the_object(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The check above can fail: with the opening switched off (the hand taken for full), the
    same descent with half-closed fingers strikes the can."""
    monkeypatch.setattr(reach_module, "hand_holds", lambda *a: True)
    emb = load_embodiment("panda")
    scene = SceneSpec(objects=(can((0.15, -0.12)),))
    with physics.PhysicsWorld(emb, scene) as world:
        run = Runner(emb, scene, world, "can")
        world.set_gripper_width("arm", 0.02)
        approach, descent = _reach_down(run)
        assert approach.outcome == "success", approach.message
        assert "opened" not in approach.message
        struck = run.touched or descent.outcome != "success" or np.linalg.norm(np.subtract(
            world.object_pose("can").position, scene.objects[0].pose.position)) > 1e-3
        assert struck, "half-closed fingers should not pass a 5 cm can"


def _partly(emb: EmbodimentSpec) -> Callable[[physics.PhysicsWorld], None]:
    def close(world: physics.PhysicsWorld) -> None:
        world.set_gripper_width(emb.arms[0].name, 0.03)
    return close


def test_reach_opens_partly_closed_fingers_in_the_straight_reach_itself() -> None:
    """Already above the can with the fingers at 3 cm (a straight reach, no joint-space part):
    the arm waits at the top until the fingers have opened, then goes down."""
    emb = load_embodiment("panda")
    scene = SceneSpec(objects=(can((0.12, 0.1)),))
    with physics.PhysicsWorld(emb, scene) as world:
        run = Runner(emb, scene, world, "can")
        assert run.run("reach", target="can", offset=(0.0, 0.0, 0.1)).outcome == "success"
        _partly(emb)(world)
        top = np.asarray(world.tip_pose("arm").position)
        tips: list[np.ndarray] = []
        ctx = SkillContext(arm="arm", embodiment=emb, world=run.belief,
                           kinematics=kinematics_for(emb), rng=np.random.default_rng(0),
                           path="test/reach")

        def hook(state: object, command: object) -> None:
            tips.append(np.asarray(world.tip_pose("arm").position))
            run.widths.append(world.read_state().grippers["arm"].width)
            run.touched |= world.contacts("can") - {"table"}

        run.widths = []
        res = run_skill(registry.get("reach")({"target": "can"}, ctx), world, on_step=hook)
        assert res.outcome == "success", res.message
        assert "opened the empty gripper from 30 mm" in res.message
        assert run.touched == set()
        # While the fingers were narrower than the can, the tip stayed at the top.
        narrow = [t for t, w in zip(tips, run.widths, strict=True) if w < 0.05]
        assert narrow and max(float(np.linalg.norm(t - top)) for t in narrow) < 0.002


def test_reach_toward_another_object_while_holding_keeps_the_grip() -> None:
    """Holding the can, a reach above a box (to stack on it) plans a grasp of the box whose
    opening is wider than the can, but the hand is full: the fingers stay closed on the can."""
    emb = load_embodiment("panda")
    base = ObjectSpec(name="base", shape="box", size=(0.07, 0.07, 0.04), mass=0.5,
                      friction=1.0, pose=Pose((0.15, 0.2, 0.02)))
    scene = SceneSpec(objects=(can((0.15, -0.12)), base))
    with physics.PhysicsWorld(emb, scene) as world:
        run = Runner(emb, scene, world, "can")
        for skill, params in (("reach", {"target": "can", "offset": (0.0, 0.0, 0.1)}),
                              ("reach", {"target": "can"}),
                              ("haptic_grasp", {"object": "can"}),
                              ("lift", {"object": "can"})):
            res = run.run(skill, **params)
            assert res.outcome == "success", f"{skill}: {res.message}"
        state = world.read_state()
        assert reach_module.hand_holds(state, "arm", emb.gripper_of("arm"))
        width0 = state.grippers["arm"].width
        res = run.run("reach", target="base", offset=(0.0, 0.0, 0.15))
        assert res.outcome == "success", res.message
        assert "opened" not in res.message
        assert max(abs(w - width0) for w in run.widths) < 0.002
        assert "can" in world.held_objects("arm")
        tip = np.asarray(world.tip_pose("arm").position)
        assert tip[2] > 0.15 and np.linalg.norm(tip[:2] - (0.15, 0.2)) < 0.01
