"""What a skill looks up through its :class:`~skills.base.SkillContext`: arm, gripper, targets."""

from __future__ import annotations

import numpy as np

from forethought.architecture.interfaces import GripperSpec, ObjectBelief, WorldInterface
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.skills.base import SkillContext
from forethought.skills.kinematics import ArmKinematics, kinematics_for, yaw_of


def arm_kinematics(ctx: SkillContext) -> ArmKinematics:
    """The :class:`ArmKinematics` of ``ctx.arm``: from ``ctx.kinematics`` or built (cached)."""
    kin = ctx.kinematics.get(ctx.arm) if ctx.kinematics else None
    if not isinstance(kin, ArmKinematics):
        kin = kinematics_for(ctx.embodiment)[ctx.arm]
    return kin


def gripper_of(ctx: SkillContext) -> GripperSpec:
    """The gripper on ``ctx.arm``; KeyError naming the state's path if it has none."""
    try:
        return ctx.embodiment.gripper_of(ctx.arm)
    except KeyError:
        raise KeyError(f"{ctx.path}: arm '{ctx.arm}' has no gripper") from None


def lookup_target(world: WorldInterface,
                  name: str) -> tuple[np.ndarray, float, ObjectBelief | None]:
    """Position (3,) m, yaw (rad) and belief (None for a marker) of an object or marker ``name``."""
    if name in world.object_names():
        b = world.object(name)
        return np.asarray(b.pose.position, dtype=float), yaw_of(b.pose.orientation), b
    try:
        m = world.marker(name)
    except KeyError:
        known = list(world.object_names())
        raise KeyError(f"target '{name}' is neither an object nor a marker the world knows"
                       f"{did_you_mean(name, known)}") from None
    return np.asarray(m.pose.position, dtype=float), yaw_of(m.pose.orientation), None
