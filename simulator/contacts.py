"""Contact queries of a :class:`~simulator.physics.PhysicsWorld`: what touches what.

Contacts are named as the task format names them (``<contact with="..."/>``):
object names, ``"table"``, ``"<arm>.finger"`` and ``"<arm>.robot"`` (the labels
:func:`simulator.scene_builder.resolve_robot` gives the robot's links).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from forethought.architecture.interfaces.errors import did_you_mean
from forethought.simulator.bodies import ObjectBody
from forethought.simulator.scene_builder import GripperHandles

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

#: Contact points farther apart than this (m) are not touching.
TOUCH_DISTANCE = 1e-3


class ContactsMixin:
    """``contacts`` and ``held_objects`` for :class:`~simulator.physics.PhysicsWorld`.

    The attributes and methods declared here are the world's; the mixin only
    reads them.
    """

    client: BulletClient
    table: int
    _by_body: dict[int, str]
    _link_labels: dict[tuple[int, int], str]
    _grippers: dict[str, GripperHandles]

    if TYPE_CHECKING:

        def _object(self, name: str) -> ObjectBody: ...

    def _label(self, body: int, link: int) -> str | None:
        if body == self.table:
            return "table"
        if body in self._by_body:
            return self._by_body[body]
        return self._link_labels.get((body, link))

    def contacts(self, name: str) -> set[str]:
        """What touches an object: object names, "table", "<arm>.finger", "<arm>.robot"."""
        body = self._object(name).body
        out = set()
        for cp in self.client.getContactPoints(bodyA=body):
            if cp[8] <= TOUCH_DISTANCE:
                label = self._label(cp[2], cp[4])
                if label is not None:
                    out.add(label)
        return out

    def held_objects(self, arm: str) -> set[str]:
        """Objects touching every finger link of the arm's gripper."""
        if arm not in self._grippers:
            raise KeyError(f"arm '{arm}' has no gripper{did_you_mean(arm, self._grippers)}")
        g = self._grippers[arm]
        held: set[str] | None = None
        for link in g.finger_links:
            touching = {
                self._by_body[cp[2]]
                for cp in self.client.getContactPoints(bodyA=g.body, linkIndexA=link)
                if cp[2] in self._by_body and cp[8] <= TOUCH_DISTANCE
            }
            held = touching if held is None else held & touching
        return held or set()
