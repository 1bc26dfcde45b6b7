"""The held object as part of the moving hand: spheres attached to the tip's joint.

Seed 000 (000_6e7853b1a6163d39.txt, §2.3, text around eq. 13-14) models the
arm and hand as spheres and keeps them outside the obstacles (eq. 9 at the
final posture, eq. 13 along the movement); an object in the hand moves with
it, so while placing it is part of the hand. :func:`with_held_object` returns
the arm's :class:`~skills.collision.ArmSpheres` with the held object's spheres
added: its box corners, cylinder rims or sphere extremes (its believed shape
and size) are fitted with :func:`~skills.collision.fit_spheres`, placed at the
object's pose relative to the tip at the start of the movement, and attached
to the joint the tip frame moves with. They count as gripper spheres: fixed by
the tip pose in Pa (a goal pose where they would hit is refused), checked
along the path and in Pb like the hand's, and kept off the table by the
planner's tip bound (the caller lowers the tip's allowed height by the
object's hang).

The posture programs are built per sphere set (:mod:`skills.avoidance`
caches them by the identity of the spheres), so the held spheres are rounded
to :data:`ROUND` and cached here: the same object held the same way reuses
one set, in prediction and on the robot alike.
"""

from __future__ import annotations

import copy
from collections.abc import Hashable, Sequence

import numpy as np
import pinocchio as pin

from forethought.architecture.interfaces.geometry import quat_to_matrix
from forethought.skills.collision import ArmSpheres, LinkSphere, fit_spheres

#: m, held-sphere centres and radii are rounded up to this grid (radii up, so they contain).
ROUND = 0.005


def object_points(shape: str, size: Sequence[float]) -> np.ndarray:
    """Points (k, 3) m on the hull of an object in its own frame (box corners, cylinder rims,
    sphere extremes); sizes as ``ObjectSpec.size`` (box x y z, cylinder r h, sphere r)."""
    if shape == "box":
        h = 0.5 * np.asarray(size[:3], dtype=float)
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                        dtype=float) * h
    if shape == "cylinder":
        r, half = float(size[0]), 0.5 * float(size[1])
        a = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        return np.vstack([np.column_stack([ring, np.full(16, z)]) for z in (-half, half)])
    if shape == "sphere":
        r = float(size[0])
        return np.vstack([np.eye(3) * r, -np.eye(3) * r])
    raise ValueError(f"object_points: shape: expected box, cylinder or sphere, got {shape!r}")


_HELD: dict[Hashable, ArmSpheres] = {}


def with_held_object(spheres: ArmSpheres, q: np.ndarray, name: str, shape: str,
                     size: Sequence[float], position: Sequence[float],
                     orientation: Sequence[float]) -> ArmSpheres:
    """``spheres`` plus the spheres of an object held at posture ``q`` (see module docstring).

    Parameters
    ----------
    spheres : ArmSpheres
        The arm's own spheres.
    q : (n,) array, rad
        The posture at which the object is held at ``position`` (3,) m, ``orientation``
        (4,) quaternion x y z w, world frame.
    name, shape, size
        The object's name (for messages: link ``held 'name'``), shape and size (m).
    """
    kin = spheres.kin
    joint = int(kin.model.frames[kin.tip_id].parentJoint)
    pin.forwardKinematics(kin.model, kin.data, kin.to_pin(np.asarray(q, dtype=float)))
    frame = kin.data.oMi[joint]
    rot_o = quat_to_matrix(orientation)
    fitted = fit_spheres(object_points(shape, size))
    local, radii = [], []
    for c, r in fitted:
        world = rot_o @ c + np.asarray(position, dtype=float)
        local.append(np.round(frame.actInv(world) / ROUND) * ROUND)
        radii.append(np.ceil(r / ROUND) * ROUND + ROUND)  # + the rounding of the centre
    link = f"held '{name}'"
    key = (id(spheres), joint, link, tuple(np.round(np.ravel(local), 6)),
           tuple(np.round(radii, 6)))
    out = _HELD.get(key)
    if out is not None:
        return out
    out = copy.copy(spheres)
    centres = np.array(local, dtype=float).reshape(-1, 3)
    added = tuple(LinkSphere(link, (float(c[0]), float(c[1]), float(c[2])), float(r), True)
                  for c, r in zip(centres, radii, strict=True))
    out.spheres = spheres.spheres + added
    out.joint_ids = np.concatenate([spheres.joint_ids, np.full(len(added), joint, dtype=int)])
    out.local = np.vstack([spheres.local, centres])
    out.radii = np.concatenate([spheres.radii, np.asarray(radii, dtype=float)])
    out.gripper = np.concatenate([spheres.gripper, np.ones(len(added), dtype=bool)])
    out.links = spheres.links + tuple(s.link for s in added)
    _HELD[key] = out  # kept alive: the solver cache keys on its identity
    return out
