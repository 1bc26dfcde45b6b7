"""Small geometry every room shares: gravity, rotations, object extents, the command rate limit.

Pure functions and constants only (numpy, no PyBullet), so skills, the
simulator, the world model and the config loaders compute these the same way
and cannot drift apart: the command rate limit a skill plans for is the one
the robot's control arbitrator enforces, and a roll-pitch-yaw in a task file
becomes the same quaternion as one in an embodiment file. SI units;
quaternions ``(x, y, z, w)``, scalar last.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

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


def quat_from_rpy(rpy: Sequence[float]) -> tuple[float, float, float, float]:
    """Quaternion of roll, pitch, yaw about the fixed x, y, z axes (URDF's ``rpy``).

    The rotation is ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, the convention of
    URDF and of ``pybullet.getQuaternionFromEuler``.

    Parameters
    ----------
    rpy : sequence of 3 float
        Roll, pitch, yaw in rad, applied in that order about the world axes.

    Returns
    -------
    tuple of float
        (4,) unit quaternion ``(x, y, z, w)`` with ``w >= 0`` (q and -q are the
        same rotation; one of them is picked so that results compare equal).
    """
    r, p, y = (0.5 * float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    q = (float(sr * cp * cy - cr * sp * sy),
         float(cr * sp * cy + sr * cp * sy),
         float(cr * cp * sy - sr * sp * cy),
         float(cr * cp * cy + sr * sp * sy))
    if q[3] < 0.0:
        return (-q[0], -q[1], -q[2], -q[3])
    return q


def quat_multiply(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Hamilton product ``a * b`` of two ``(x, y, z, w)`` quaternions.

    Parameters
    ----------
    a, b : (4,) array_like
        Quaternions, scalar last; ``a * b`` rotates by ``b`` first, then ``a``.

    Returns
    -------
    numpy.ndarray
        (4,) the product, not renormalised.
    """
    ax, ay, az, aw = (float(v) for v in np.asarray(a, dtype=float))
    bx, by, bz, bw = (float(v) for v in np.asarray(b, dtype=float))
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def quat_conjugate(q: ArrayLike) -> np.ndarray:
    """Conjugate of an ``(x, y, z, w)`` quaternion: the inverse rotation of a unit one, (4,)."""
    x, y, z, w = (float(v) for v in np.asarray(q, dtype=float))
    return np.array([-x, -y, -z, w])


def quat_rotate(q: ArrayLike, v: ArrayLike) -> np.ndarray:
    """Rotate a vector by a unit quaternion: ``q * (v, 0) * q^-1``.

    Parameters
    ----------
    q : (4,) array_like
        Unit quaternion ``(x, y, z, w)``.
    v : (3,) array_like
        The vector, in any unit.

    Returns
    -------
    numpy.ndarray
        (3,) the rotated vector, in the unit of ``v``.
    """
    p = np.append(np.asarray(v, dtype=float), 0.0)
    return quat_multiply(quat_multiply(q, p), quat_conjugate(q))[:3]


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
