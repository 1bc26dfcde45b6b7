"""How hard a parallel gripper must squeeze to hold an object: friction cones (seed 001 §III-B).

Seed 001 (``001_2bc92878ece0d80c.txt``) poses grasp-force optimisation as
finding the contact forces that balance the external wrench on the object
(eq. 22, ``f_e = G f_g``) with the least internal force, subject to the
friction cone of every contact (eq. 20, ``sqrt(f_x² + f_y²) / μ <= f_z``) and
the actuator limits (eq. 21). For a parallel-jaw gripper the problem has a
closed form, which this module implements instead of a QP:

* two contacts, one per finger pad, at ``∓ w/2`` along the closing axis ``y``
  of the tip frame, their normals along ``± y``;
* the external load on the object is its weight plus the inertial force of
  the commanded acceleration, ``F = m (a - g)``, applied at its centre of
  mass, which sits at ``r`` from the grasp point;
* the tangential part of ``F`` (perpendicular to ``y``) is shared equally by
  the two pads, so each pad needs a normal force of at least
  ``|F_t| / (2 μ)`` (eq. 20); the part along ``y`` is taken by one pad
  pressing harder, ``|F_y| / 2`` more on each side of the balance;
* the torque ``τ = r × F`` about the closing axis turns the object between
  the pads; the pads resist it by torsional (soft-finger) friction, at most
  ``μ N ρ`` each for a contact patch of effective radius ``ρ``, so each needs
  ``|τ_y| / (2 μ ρ)``. Adding the force and the torque demands is conservative:
  one pad's friction cannot serve both at its limit.

The commanded squeeze is that minimum times a safety factor, capped at the
gripper's force limit; when the cap is below the need, the grasp cannot hold
the object and :func:`squeeze_for` says so with the numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from forethought.architecture.interfaces.geometry import GRAVITY

#: Default safety factor on the friction-cone minimum (dimensionless).
SAFETY = 2.0


@dataclass(frozen=True)
class Squeeze:
    """The grip force a grasp needs and what will be commanded (N per finger).

    ``needed`` is the friction-cone minimum, ``commanded`` the squeeze to
    command (``safety · needed``, at least ``floor``, at most ``limit``);
    ``holds`` is False when ``limit`` is below ``needed`` (the object would
    slip whatever the gripper did), and ``reason`` then says why.
    """

    needed: float
    commanded: float
    limit: float
    holds: bool
    reason: str = ""


def min_normal_force(
    load: ArrayLike,
    closing_axis: ArrayLike,
    com_offset: ArrayLike,
    friction: float,
    patch_radius: float,
) -> float:
    """Least normal force per pad that holds ``load`` with two opposed pads (seed 001 eq. 20).

    Parameters
    ----------
    load : array_like, shape (3,)
        External force on the object (N, world frame), e.g. ``m (a - g)``.
    closing_axis : array_like, shape (3,)
        Direction the fingers close along (unit or not; normalised here).
    com_offset : array_like, shape (3,)
        Centre of mass minus grasp point (m, world frame).
    friction : float
        Coulomb friction coefficient between pad and object (> 0).
    patch_radius : float
        Effective radius of a pad's contact patch for torsional friction (m, > 0).

    Returns
    -------
    float
        The least normal force per pad (N).
    """
    if not (friction > 0.0 and np.isfinite(friction)):
        raise ValueError(f"friction: expected a finite number > 0, got {friction!r}")
    if not (patch_radius > 0.0 and np.isfinite(patch_radius)):
        raise ValueError(f"patch_radius: expected a finite number > 0 m, got {patch_radius!r}")
    f = np.asarray(load, dtype=float).reshape(3)
    y = np.asarray(closing_axis, dtype=float).reshape(3)
    norm = float(np.linalg.norm(y))
    if norm < 1e-9:
        raise ValueError("closing_axis: expected a non-zero vector, got zeros")
    y = y / norm
    r = np.asarray(com_offset, dtype=float).reshape(3)
    f_y = float(f @ y)
    f_t = float(np.linalg.norm(f - f_y * y))
    tau_y = float(np.cross(r, f) @ y)
    return f_t / (2.0 * friction) + abs(f_y) / 2.0 + abs(tau_y) / (2.0 * friction * patch_radius)


def squeeze_for(
    mass: float,
    friction: float,
    closing_axis: ArrayLike,
    *,
    com_offset: ArrayLike = (0.0, 0.0, 0.0),
    acceleration: ArrayLike = (0.0, 0.0, 0.0),
    patch_radius: float = 0.01,
    limit: float,
    safety: float = SAFETY,
    floor: float = 0.0,
) -> Squeeze:
    """The squeeze (N per finger) to hold an object of ``mass`` kg while it accelerates.

    ``acceleration`` (m/s², world) is the largest the carry will command; the
    load is ``mass · (acceleration - g)`` with g = (0, 0, -9.81). ``limit`` is
    the gripper's force limit per finger, ``floor`` the least squeeze worth
    commanding (a light object still needs firm contact for the tactile
    sensors to read it). See the module docstring for the model.
    """
    if not (mass >= 0.0 and np.isfinite(mass)):
        raise ValueError(f"mass: expected a finite number >= 0 kg, got {mass!r}")
    if not safety >= 1.0:
        raise ValueError(f"safety: expected a factor >= 1, got {safety!r}")
    if not limit > 0.0:
        raise ValueError(f"limit: expected a force > 0 N, got {limit!r}")
    load = mass * (np.asarray(acceleration, dtype=float) - np.array([0.0, 0.0, -GRAVITY]))
    needed = min_normal_force(load, closing_axis, com_offset, friction, patch_radius)
    want = max(safety * needed, floor)
    if needed > limit:
        return Squeeze(needed, limit, limit, False,
                       f"holding {mass:.3g} kg at friction {friction:.3g} needs {needed:.3g} N "
                       f"per finger, more than the gripper's {limit:.3g} N")
    return Squeeze(needed, min(want, limit), limit, True)


#: Effective radius (m) of a pad's contact patch for torsional friction, by the shape the
#: pad touches: a box face gives a flat patch, a cylinder's side a line along its axis
#: (short across it), a sphere a point (only the rubber's compliance gives it an area).
PATCH_RADIUS: dict[str, float] = {"box": 0.008, "cylinder": 0.004, "sphere": 0.002}

#: The unit directions the carry's acceleration is assumed to take (world frame): along
#: each axis both ways; the squeeze must hold the worst of them.
_DIRECTIONS = np.vstack([np.eye(3), -np.eye(3)])


def contact_friction(object_friction: float, finger_friction: float) -> float:
    """Friction coefficient of a pad on an object: the product of the two declared ones.

    That is how the physics engine (Bullet) combines two bodies' lateral
    friction; a real robot's embodiment declares ``finger_friction = 1`` and
    the task the pad-object coefficient as the object's friction.
    """
    return float(object_friction) * float(finger_friction)


def squeeze_to_carry(
    mass: float,
    friction: float,
    shape: str,
    closing_axis: ArrayLike,
    com_offset: ArrayLike,
    *,
    carry_acceleration: float,
    limit: float,
    safety: float = SAFETY,
    floor: float = 0.0,
) -> Squeeze:
    """The squeeze (N per finger) that holds an object through lift and carry.

    The worst case of :func:`squeeze_for` over an acceleration of magnitude
    ``carry_acceleration`` (m/s²) along each world axis, both ways (the
    largest a lift or carry of the shipped skills commands is below 1 m/s²;
    the default margin in ``haptic_grasp`` is 3 m/s²), with the contact patch
    of :data:`PATCH_RADIUS` for ``shape``.

    Parameters
    ----------
    mass : float
        Believed mass, kg.
    friction : float
        Pad-object friction coefficient (:func:`contact_friction`).
    shape : str
        ``box``, ``cylinder`` or ``sphere``: the pad's contact patch.
    closing_axis : array_like, shape (3,)
        Direction the fingers close along, world frame.
    com_offset : array_like, shape (3,)
        Centre of mass minus grasp point, m, world frame.
    carry_acceleration : float
        Largest acceleration of the held object, m/s² (>= 0).
    limit, safety, floor : float
        As :func:`squeeze_for` (N, factor, N).

    Returns
    -------
    Squeeze
        The worst direction's squeeze.
    """
    if shape not in PATCH_RADIUS:
        raise ValueError(f"shape: expected one of {sorted(PATCH_RADIUS)}, got {shape!r}")
    if not (carry_acceleration >= 0.0 and np.isfinite(carry_acceleration)):
        raise ValueError(f"carry_acceleration: expected a finite number >= 0 m/s², "
                         f"got {carry_acceleration!r}")
    worst: Squeeze | None = None
    for u in _DIRECTIONS:
        s = squeeze_for(mass, friction, closing_axis, com_offset=com_offset,
                        acceleration=carry_acceleration * u, patch_radius=PATCH_RADIUS[shape],
                        limit=limit, safety=safety, floor=floor)
        if worst is None or s.needed > worst.needed:
            worst = s
    assert worst is not None
    return worst
