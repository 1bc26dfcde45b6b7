"""lift and retreat move the tip straight up, within 2 mm of the line, minimum-jerk in time.

In PyBullet (simulator.physics.PhysicsWorld) on the Panda, the iiwa with its
WSG-50 and the far-edge Panda (6 cm pedestal, facing -x), each holding an
object the code was not tuned on: a 4 x 4 x 10 cm post, an upright can (r 2.5
cm, h 8 cm) and a 1 kg 5 cm box. The executed tip (the physics' tip link,
every control period) is compared with the segment from where it started to
the goal, and its speed along the line with seed 000 eq. 4's minimum-jerk
profile: one peak, at the middle, the same bell.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from skills_support import TruthWorld

from forethought.architecture.bench_grid import far_panda_config
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    EmbodimentSpec,
    MarkerSpec,
    ObjectSpec,
    Pose,
    RobotState,
    SceneSpec,
)
from forethought.skills import registry
from forethought.skills.base import SkillContext, SkillResult, run_skill
from forethought.skills.kinematics import kinematics_for
from forethought.skills.library.lift import PRE_HOLD

physics = pytest.importorskip("forethought.simulator.physics")

#: m, the issue's bound on a straight segment's deviation from its line.
STRAIGHT = 0.002



def objects(xy: tuple[float, float]) -> dict[str, ObjectSpec]:
    x, y = xy
    return {
        "post": ObjectSpec("post", "box", (0.04, 0.04, 0.10), 0.3, 1.0, Pose((x, y, 0.05))),
        "can": ObjectSpec("can", "cylinder", (0.025, 0.08), 0.2, 1.0, Pose((x, y, 0.04))),
        "box1kg": ObjectSpec("box1kg", "box", (0.05, 0.05, 0.05), 1.0, 1.0,
                             Pose((x, y, 0.025))),
    }


class Runner:
    """Runs skills; records the executed tip position and time after every control period."""

    def __init__(self, emb: EmbodimentSpec, scene: SceneSpec,
                 world: physics.PhysicsWorld) -> None:
        self.emb, self.world = emb, world
        self.arm = emb.arms[0].name
        self.belief = TruthWorld(scene, world)
        self.tips: list[np.ndarray] = []
        self.times: list[float] = []

    def run(self, name: str, **params: object) -> SkillResult:
        ctx = SkillContext(arm=self.arm, embodiment=self.emb, world=self.belief,
                           kinematics=kinematics_for(self.emb), rng=np.random.default_rng(0),
                           path=f"test/{name}")
        self.tips = [np.asarray(self.world.tip_pose(self.arm).position)]
        self.times = [self.world.time]

        def hook(state: RobotState, command: object) -> None:
            self.tips.append(np.asarray(self.world.tip_pose(self.arm).position))
            self.times.append(state.time)

        return run_skill(registry.get(name)(params, ctx), self.world,
                         on_step=hook)  # type: ignore[arg-type]


def deviation(tips: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance (m) of tip positions (k, 3) from the segment a-b."""
    ab = b - a
    t = np.clip((tips - a) @ ab / float(ab @ ab), 0.0, 1.0)
    return float(np.max(np.linalg.norm(tips - (a + t[:, None] * ab), axis=1)))


def speed_profile(tips: np.ndarray, times: np.ndarray, a: np.ndarray,
                  b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times (k-1,) s and speeds (k-1,) m/s of the tip along the line a-b (central times)."""
    u = (b - a) / np.linalg.norm(b - a)
    keep = np.concatenate([[True], np.diff(times) > 1e-9])  # the first tick takes no time
    s, t = tips[keep] @ u, times[keep]
    return 0.5 * (t[1:] + t[:-1]), np.diff(s) / np.diff(t)


def peaks(speed: np.ndarray) -> int:
    """Local maxima of a speed profile above 15 % of its largest value."""
    s = np.asarray(speed)
    inner = (s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:]) & (s[1:-1] > 0.15 * s.max())
    return int(inner.sum())


def check_line(run: Runner, rise: float, duration: float, start_delay: float,
               what: str) -> tuple[float, float]:
    """Assert the last skill moved the tip straight up by ``rise`` on a minimum-jerk law.

    Returns the deviation (m) and the largest difference of the executed speed from the
    minimum-jerk speed, as a fraction of its peak.
    """
    tips, times = np.array(run.tips), np.array(run.times)
    a = tips[0]
    b = a + np.array([0.0, 0.0, rise])
    dev = deviation(tips, a, b)
    assert dev <= STRAIGHT, f"{what}: the tip left its line by {dev * 1000:.2f} mm"
    assert np.linalg.norm(tips[-1] - b) < 0.005, f"{what}: ended {tips[-1]} m, goal {b}"
    tc, v = speed_profile(tips, times, a, b)
    assert peaks(v) == 1, f"{what}: the speed along the line has {peaks(v)} peaks"
    t0 = times[0] + start_delay
    tau = np.clip((tc - t0) / duration, 0.0, 1.0)
    ideal = rise / duration * 30.0 * tau ** 2 * (1.0 - tau) ** 2  # eq. 4, differentiated
    peak_time = float(tc[int(np.argmax(v))] - t0)
    assert abs(peak_time - 0.5 * duration) <= 0.1 * duration, \
        f"{what}: speed peaks at {peak_time:.2f} s of {duration:.2f} s"
    err = float(np.max(np.abs(v - ideal)) / ideal.max())
    assert err < 0.15, f"{what}: speed differs from minimum jerk by {err:.0%} of its peak"
    return dev, err


ROBOTS = {"panda": (0.12, -0.1), "iiwa_wsg50": (0.05, 0.15), "far": (0.3, 0.1)}


def robot_of(name: str, tmp_path: Path) -> EmbodimentSpec:
    return load_embodiment(far_panda_config(tmp_path) if name == "far" else name)


@pytest.mark.parametrize("robot", list(ROBOTS))
@pytest.mark.parametrize("obj", ["post", "can", "box1kg"])
def test_lift_is_straight_and_minimum_jerk(robot: str, obj: str, tmp_path: Path) -> None:
    emb = robot_of(robot, tmp_path)
    spec = objects(ROBOTS[robot])[obj]
    scene = SceneSpec(objects=(spec,))
    with physics.PhysicsWorld(emb, scene) as world:
        run = Runner(emb, scene, world)
        for skill, params in (("reach", {"target": obj, "offset": (0.0, 0.0, 0.1)}),
                              ("reach", {"target": obj}),
                              ("haptic_grasp", {"object": obj})):
            res = run.run(skill, **params)
            assert res.outcome == "success", f"{skill}: {res.message}"
        z0 = world.object_pose(obj).position[2]
        res = run.run("lift", object=obj, height=0.12, duration=1.2)
        assert res.outcome == "success", res.message
        assert world.object_pose(obj).position[2] - z0 > 0.11, "the object rose with the hand"
        dev, err = check_line(run, 0.12, 1.2, PRE_HOLD, f"{robot} lift {obj}")
    print(f"\n{robot} lift {obj}: deviation {dev * 1000:.2f} mm, speed off minimum jerk by "
          f"{err:.1%} of its peak")


@pytest.mark.parametrize(("robot", "obj"), [("panda", "box1kg"), ("iiwa_wsg50", "post"),
                                            ("far", "can")])
def test_retreat_after_placing_is_straight_and_minimum_jerk(robot: str, obj: str,
                                                           tmp_path: Path) -> None:
    emb = robot_of(robot, tmp_path)
    spec = objects(ROBOTS[robot])[obj]
    x, y = ROBOTS[robot]
    scene = SceneSpec(objects=(spec,), markers=(MarkerSpec("spot", Pose((x, y, 0.0))),))
    with physics.PhysicsWorld(emb, scene) as world:
        run = Runner(emb, scene, world)
        for skill, params in (("reach", {"target": obj, "offset": (0.0, 0.0, 0.1)}),
                              ("reach", {"target": obj}),
                              ("haptic_grasp", {"object": obj}),
                              ("lift", {"object": obj, "height": 0.05}),
                              ("place", {"target": "spot", "object": obj}),
                              ("release", {})):
            res = run.run(skill, **params)
            assert res.outcome == "success", f"{skill}: {res.message}"
        res = run.run("retreat", distance=0.15, duration=1.5)
        assert res.outcome == "success", res.message
        dev, err = check_line(run, 0.15, 1.5, 0.0, f"{robot} retreat from {obj}")
        assert world.contacts(obj) == {"table"}, "left standing on the table"
    print(f"\n{robot} retreat from {obj}: deviation {dev * 1000:.2f} mm, speed off minimum "
          f"jerk by {err:.1%} of its peak")
