"""Contact queries of a :class:`~simulator.physics.PhysicsWorld`: what touches what.

Contacts are named as the task format names them (``<contact with="..."/>``):
object names, ``"table"``, ``"<arm>.finger"`` and ``"<arm>.robot"`` (the labels
:func:`simulator.scene_builder.resolve_robot` gives the robot's links).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from forethought.architecture.interfaces.errors import did_you_mean
from forethought.simulator.bodies import ObjectBody
from forethought.simulator.scene_builder import GripperHandles

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

#: Contact points farther apart than this (m) are not touching.
TOUCH_DISTANCE = 1e-3


@dataclass(frozen=True)
class RobotContact:
    """A contact of a robot link that no skill plans: the link, what it touches, the force.

    ``arm`` is the arm (or model) owning ``link``; ``other`` names what it
    touches as a message would ("object 'box2'", "the table",
    "arm 'right' link panda_link1"); ``force`` is the summed normal force, N.
    """

    arm: str
    link: str
    other: str
    force: float

    def message(self) -> str:
        return (f"collision: arm '{self.arm}' link {self.link} with {self.other} "
                f"({self.force:.0f} N)")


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

    def _link_name(self, body: int, link: int) -> str:
        if link < 0:
            return self.client.getBodyInfo(body)[0].decode()
        return str(self.client.getJointInfo(body, link)[12].decode())

    def robot_collisions(self) -> list[RobotContact]:
        """Contacts no skill plans, one per (link, other) pair with the summed normal force.

        A robot link other than a finger touching an object or the table, and
        any robot link touching another arm's link. (Fingers touch objects by
        design; whether they touch the right one is for the skill to judge.)
        """
        robot_bodies = {b for b, _ in self._link_labels}
        totals: dict[tuple[str, str, str], float] = {}
        for body in robot_bodies:
            for cp in self.client.getContactPoints(bodyA=body):
                if cp[8] > TOUCH_DISTANCE:
                    continue
                label = self._link_labels.get((body, cp[3]))
                if label is None:
                    continue
                owner, kind = label.rsplit(".", 1)
                other_label = self._label(cp[2], cp[4])
                if other_label is None:
                    continue
                if cp[2] in robot_bodies:
                    other_owner = other_label.rsplit(".", 1)[0]
                    if other_owner == owner:
                        continue
                    other = f"arm '{other_owner}' link {self._link_name(cp[2], cp[4])}"
                elif kind == "finger":
                    continue
                else:
                    other = "the table" if other_label == "table" else f"object '{other_label}'"
                key = (owner, self._link_name(body, cp[3]), other)
                totals[key] = totals.get(key, 0.0) + float(cp[9])
        return [RobotContact(a, link, other, f) for (a, link, other), f in sorted(totals.items())]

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
