"""The scene a task declares: objects and markers (SI units, world frame)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from forethought.architecture.interfaces.pose import Pose

Shape = Literal["box", "cylinder", "sphere"]


@dataclass(frozen=True)
class ObjectSpec:
    """A rigid object the task declares.

    ``size`` depends on ``shape``: box ``(x, y, z)`` full extents in m;
    cylinder ``(radius, height)`` in m; sphere ``(radius,)`` in m.
    """

    name: str
    shape: Shape
    size: tuple[float, ...]
    mass: float  # kg
    friction: float  # lateral friction coefficient, dimensionless
    pose: Pose
    color: tuple[float, float, float, float] = (0.8, 0.2, 0.2, 1.0)


@dataclass(frozen=True)
class MarkerSpec:
    """A named place (for example a place target) drawn on the table; no collision."""

    name: str
    pose: Pose
    size: tuple[float, float] = (0.08, 0.08)  # m, extents on the table
    color: tuple[float, float, float, float] = (0.1, 0.7, 0.2, 1.0)


@dataclass(frozen=True)
class SceneSpec:
    """What the world contains apart from the robot and its table."""

    objects: tuple[ObjectSpec, ...] = ()
    markers: tuple[MarkerSpec, ...] = ()

    def object(self, name: str) -> ObjectSpec:
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(name)

    def marker(self, name: str) -> MarkerSpec:
        for m in self.markers:
            if m.name == name:
                return m
        raise KeyError(name)
