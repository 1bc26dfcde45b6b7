"""Small geometry every room shares: gravity, rotations, object extents, the command rate limit.

Pure functions and constants only (numpy, no PyBullet), so skills, the
simulator and the world model compute these the same way and cannot drift
apart: the command rate limit a skill plans for is the one the robot's
control arbitrator enforces. SI units; quaternions ``(x, y, z, w)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from forethought.architecture.interfaces import ArmSpec, ControllerSpec

#: Magnitude of the gravitational acceleration, m/s^2; gravity points along world -z.
GRAVITY = 9.81


def quat_to_matrix(q: Sequence[float] | np.ndarray) -> np.ndarray:
    """Rotation matrix of an ``(x, y, z, w)`` quaternion.

    Parameters
    ----------
    q : (4,) array_like
        Quaternion, scalar last, dimensionless; normalised here.

    Returns
    -------
    numpy.ndarray
        (3, 3) rotation matrix; its columns are the rotated frame's axes in world axes.

    Raises
    ------
    ValueError
        For the zero quaternion, which is no rotation.
    """
    x, y, z, w = (float(v) for v in q)
    n = np.sqrt(x * x + y * y + z * z + w * w)
    if n == 0.0:
        raise ValueError("quat: expected a non-zero quaternion, got (0, 0, 0, 0)")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


#: How many numbers ``ObjectSpec.size`` holds per shape, and what they are.
_SIZE_FIELDS = {"box": (3, "(x, y, z) full extents"), "cylinder": (2, "(radius, height)"),
                "sphere": (1, "(radius,)")}


def object_half_extents(shape: str, size: Sequence[float]) -> np.ndarray:
    """Half extents along the object's own x, y, z axes (upright: world axes) of a shape.

    Parameters
    ----------
    shape : {"box", "cylinder", "sphere"}
        As ``ObjectSpec.shape``; a cylinder's axis is its local z.
    size : array_like, m
        As ``ObjectSpec.size``: box (3,) ``(x, y, z)`` full extents; cylinder
        (2,) ``(radius, height)``; sphere (1,) ``(radius,)``.

    Returns
    -------
    numpy.ndarray
        (3,) m, centre to face along each axis: box ``size / 2``; cylinder
        ``(r, r, h / 2)``; sphere ``(r, r, r)``.

    Raises
    ------
    ValueError
        For an unknown shape or a size of the wrong length.
    """
    if shape not in _SIZE_FIELDS:
        raise ValueError(f"shape: expected one of {', '.join(_SIZE_FIELDS)}, got '{shape}'")
    count, fields = _SIZE_FIELDS[shape]
    s = np.asarray(size, dtype=float).reshape(-1)
    if s.shape != (count,):
        raise ValueError(f"size of a {shape}: expected {count} number(s) {fields}, "
                         f"got {tuple(size)}")
    if shape == "box":
        return s / 2.0
    if shape == "cylinder":
        return np.array([s[0], s[0], s[1] / 2.0])
    return np.array([s[0], s[0], s[0]])


def max_joint_steps(arm: ArmSpec, controller: ControllerSpec) -> tuple[float, ...]:
    """Largest change of each joint target per control period the robot accepts.

    The control arbitrator rejects a larger step; skills plan below it.

    Parameters
    ----------
    arm : ArmSpec
        Its ``velocity_limits`` (n,), rad/s.
    controller : ControllerSpec
        Its ``control_dt`` (s), ``rate_margin`` (dimensionless) and
        ``max_joint_step`` (rad per control period).

    Returns
    -------
    tuple of float
        (n,) rad per control period, ordered as ``arm.joints``:
        ``min(velocity_limit * control_dt * rate_margin, max_joint_step)``.
    """
    v = np.asarray(arm.velocity_limits, dtype=float)
    step = np.minimum(v * controller.control_dt * controller.rate_margin,
                      controller.max_joint_step)
    return tuple(float(s) for s in step)
