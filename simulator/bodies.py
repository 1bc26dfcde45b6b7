"""The record a :class:`~simulator.physics.PhysicsWorld` keeps per scene object.

It has its own module so that the world and its mixins
(:mod:`simulator.contacts`, :mod:`simulator.snapshots`) can all name it
without importing one another.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ObjectBody:
    """A scene object as the world holds it.

    Attributes
    ----------
    name : str
        The object's name in the scene.
    body : int
        Its PyBullet body id.
    mass : float
        kg; restored when a removed object comes back.
    park : tuple of float
        (3,) m, where the object waits while removed: far below the table.
    seen_within : float or None
        m: an object the task does not declare (an unforeseen obstacle, fixed in
        place) that vision sees only while a robot link is this close; its
        observations carry its shape and size. None for the declared objects.
    """

    name: str
    body: int
    mass: float
    park: tuple[float, float, float]
    seen_within: float | None = None
