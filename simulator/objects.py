"""Objects of a :class:`~simulator.physics.PhysicsWorld`: truth access, edits and pushes.

What the world model and the scenarios read and change about the scene's
objects: poses and velocities, mass and friction, removal (an object parked
far below the table, static and colliding with nothing, that a restore brings
back), and external pushes, scheduled and applied at each physics step.
:class:`ObjectsMixin` is a mixin of :class:`~simulator.physics.PhysicsWorld`,
beside :mod:`simulator.contacts` and :mod:`simulator.snapshots`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pybullet

from forethought.architecture.interfaces import Pose, Push
from forethought.architecture.interfaces.errors import InputError, did_you_mean
from forethought.simulator.bodies import ObjectBody
from forethought.simulator.sensors import ContactLoad
from forethought.simulator.snapshots import RawReading

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient


class ObjectsMixin:
    """Object truth access, edits and pushes for :class:`~simulator.physics.PhysicsWorld`.

    The attributes and methods declared here are the world's; the mixin reads
    and changes them.
    """

    client: BulletClient
    _objects: dict[str, ObjectBody]
    _by_body: dict[int, str]
    _removed: set[str]
    _pushes: list[tuple[int, Push]]
    _raw: RawReading | None
    _period_contacts: dict[str, ContactLoad] | None

    if TYPE_CHECKING:

        @property
        def time(self) -> float: ...

    def object_names(self) -> tuple[str, ...]:
        """Names of the objects present (declared and not removed), in scene order."""
        return tuple(n for n in self._objects if n not in self._removed)

    def _object(self, name: str) -> ObjectBody:
        obj = self._objects.get(name)
        if obj is None or name in self._removed:
            state = "was removed" if obj is not None else "is not in the scene"
            raise KeyError(f"object '{name}' {state}{did_you_mean(name, self.object_names())}")
        return obj

    def _pose_of(self, body: int) -> Pose:
        p, o = self.client.getBasePositionAndOrientation(body)
        return Pose((p[0], p[1], p[2]), (o[0], o[1], o[2], o[3]))

    def object_pose(self, name: str) -> Pose:
        return self._pose_of(self._object(name).body)

    def object_velocity(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Linear (m/s) and angular (rad/s) velocity, world frame, each (3,)."""
        v, w = self.client.getBaseVelocity(self._object(name).body)
        return np.array(v), np.array(w)

    def set_object_pose(self, name: str, pose: Pose) -> None:
        """Teleport an object and zero its velocity."""
        body = self._object(name).body
        self.client.resetBasePositionAndOrientation(body, pose.position, pose.orientation)
        self.client.resetBaseVelocity(body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        self._raw = None
        self._period_contacts = None

    def set_object_dynamics(
        self, name: str, *, mass: float | None = None, friction: float | None = None
    ) -> None:
        """Change an object's mass (kg, > 0) and/or lateral friction (>= 0); not in snapshots."""
        obj = self._object(name)
        if mass is not None:
            if not np.isfinite(mass) or mass <= 0.0:
                raise ValueError(f"set_object_dynamics('{name}'): mass must be > 0 kg, got {mass}")
            self.client.changeDynamics(obj.body, -1, mass=float(mass))
            obj.mass = float(mass)
        if friction is not None:
            if not np.isfinite(friction) or friction < 0.0:
                raise ValueError(
                    f"set_object_dynamics('{name}'): friction must be >= 0, got {friction}"
                )
            self.client.changeDynamics(obj.body, -1, lateralFriction=float(friction))

    def object_dynamics(self, name: str) -> tuple[float, float]:
        """(mass kg, lateral friction) of an object."""
        info = self.client.getDynamicsInfo(self._object(name).body, -1)
        return float(info[0]), float(info[1])

    def remove_object(self, name: str) -> None:
        """Take an object out of the world: parked far below, static, colliding with nothing.

        It stays in :meth:`observe_objects` as invisible. Snapshots taken before
        the removal bring it back on :meth:`restore`.
        """
        obj = self._object(name)
        self._removed.add(name)
        self._park(obj)
        self._raw = None
        self._period_contacts = None

    def _park(self, obj: ObjectBody) -> None:
        self.client.resetBasePositionAndOrientation(obj.body, obj.park, (0.0, 0.0, 0.0, 1.0))
        self.client.resetBaseVelocity(obj.body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        self.client.changeDynamics(obj.body, -1, mass=0.0)
        self.client.setCollisionFilterGroupMask(obj.body, -1, 0, 0)

    def _unpark(self, obj: ObjectBody) -> None:
        self.client.changeDynamics(obj.body, -1, mass=obj.mass)
        self.client.setCollisionFilterGroupMask(obj.body, -1, 1, -1)

    # ------------------------------------------------------------------ pushes

    def apply_push(self, push: Push) -> None:
        """Schedule ``push``: its force acts at the object's centre in [time, time + duration)."""
        if push.object not in self._objects:
            raise InputError(
                f"push: unknown object '{push.object}'{did_you_mean(push.object, self._objects)}"
            )
        if not (np.isfinite(push.force).all() and np.isfinite(push.time) and push.duration > 0.0):
            raise InputError(
                f"push on '{push.object}': force and time must be finite and duration "
                f"> 0, got force {push.force}, time {push.time}, duration {push.duration}"
            )
        self._pushes.append((self._objects[push.object].body, push))

    def _apply_pushes(self) -> None:
        if not self._pushes:
            return
        t = self.time
        for body, p in self._pushes:
            if p.time <= t < p.time + p.duration and self._by_body[body] not in self._removed:
                pos, _ = self.client.getBasePositionAndOrientation(body)
                self.client.applyExternalForce(body, -1, p.force, pos, pybullet.WORLD_FRAME)
