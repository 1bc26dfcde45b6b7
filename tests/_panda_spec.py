"""The Panda embodiment and small scene and motion helpers for the simulator tests.

The motion helpers use the world's own client for inverse kinematics: test
code only, skills have their own kinematics.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    ArmCommand,
    EmbodimentSpec,
    MarkerSpec,
    ObjectSpec,
    Pose,
    RobotCommand,
    RobotState,
    SceneSpec,
)

HOME = (0.0, -0.4, 0.0, -2.3, 0.0, 1.9, 0.785)  # panda.toml's arms.home


def panda_spec() -> EmbodimentSpec:
    """The shipped Panda embodiment (architecture/embodiments/panda.toml)."""
    return load_embodiment("panda")


@functools.cache
def _shipped_control_dt() -> float:
    return panda_spec().controller.control_dt


def periods(seconds: float, control_dt: float | None = None) -> int:
    """Control periods (>= 1) lasting at least ``seconds`` s.

    ``control_dt`` defaults to the shipped Panda's; tests count periods with
    this instead of hard-coding a control rate.
    """
    dt = _shipped_control_dt() if control_dt is None else control_dt
    # The tolerance keeps an exact multiple (0.5 s at 1/30 s) from rounding up.
    return max(1, math.ceil(seconds / dt - 1e-9))


def cube(
    name: str = "cube",
    x: float = 0.1,
    y: float = 0.0,
    size: float = 0.04,
    mass: float = 0.2,
    friction: float = 0.8,
) -> ObjectSpec:
    """A cube resting on the table at (x, y)."""
    return ObjectSpec(name, "box", (size, size, size), mass, friction, Pose((x, y, size / 2.0)))


def basic_scene() -> SceneSpec:
    """A cube, a cylinder, a sphere and a marker."""
    return SceneSpec(
        objects=(
            cube(),
            ObjectSpec(
                "can",
                "cylinder",
                (0.03, 0.1),
                0.3,
                0.6,
                Pose((0.2, 0.2, 0.05)),
                color=(0.2, 0.2, 0.8, 1.0),
            ),
            ObjectSpec("ball", "sphere", (0.025,), 0.1, 0.5, Pose((0.2, -0.2, 0.025))),
        ),
        markers=(MarkerSpec("goal", Pose((0.25, 0.0, 0.0))),),
    )


DOWN = (1.0, 0.0, 0.0, 0.0)  # tip z axis pointing down, fingers along world y


def ik(
    world: Any,
    position: tuple[float, float, float] | np.ndarray,
    orientation: tuple[float, float, float, float] = DOWN,
) -> np.ndarray:
    """Arm joints (7,) putting the tip at ``position``, from the world's client (test code only)."""
    h = world.arm_handles("arm")
    spec = h.spec
    lower = [*spec.lower, 0.0, 0.0]
    upper = [*spec.upper, 0.04, 0.04]
    q = world.client.calculateInverseKinematics(
        h.body,
        h.tip_link,
        list(position),
        orientation,
        lowerLimits=lower,
        upperLimits=upper,
        jointRanges=[u - lo for lo, u in zip(lower, upper, strict=True)],
        restPoses=[*spec.home, 0.04, 0.04],
        maxNumIterations=200,
        residualThreshold=1e-6,
    )
    return np.array(q[:7])


def move_tip(
    world: Any,
    target: tuple[float, float, float],
    duration: float,
    settle_time: float = 1.0 / 3.0,
    each: Callable[[], None] | None = None,
) -> RobotState:
    """Move the tip along a straight minimum-jerk line to ``target`` (orientation DOWN).

    Joint targets come from IK per control period, clipped to 90 % of the
    arbitrator's rate limit; ``each`` is called after every period; then
    ``settle_time`` s (rounded up to whole periods; 0: none) of holding.
    """
    from forethought.architecture.interfaces.geometry import max_joint_steps

    spec = world.embodiment
    limit = 0.9 * np.array(max_joint_steps(spec.arms[0], spec.controller))
    start = np.array(world.tip_pose("arm").position)
    goal = np.array(target)
    q = world.arbitrator.targets["arm"].q.copy()
    n = periods(duration, world.control_dt)
    state = world.read_state()
    for k in range(1, n + 1):
        s = k / n
        s = 10 * s**3 - 15 * s**4 + 6 * s**5
        q = q + np.clip(ik(world, start + s * (goal - start)) - q, -limit, limit)
        state = world.step(RobotCommand(arms={"arm": ArmCommand(q)}))
        if each is not None:
            each()
    if settle_time <= 0.0:
        return state
    return world.step(None, periods(settle_time, world.control_dt))


def teleport_tip(world: Any, position: tuple[float, float, float]) -> None:
    """Put the arm (at rest) where the tip is at ``position`` (a few IK refinements)."""
    for _ in range(5):
        world.set_arm_joints("arm", ik(world, position))
