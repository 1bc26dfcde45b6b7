"""The world interface: what a skill may ask about the world, for planning."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from forethought.architecture.interfaces.pose import Pose
from forethought.architecture.interfaces.scene import MarkerSpec, Shape


@dataclass(frozen=True)
class ObjectBelief:
    """What the robot believes about one object."""

    name: str
    shape: Shape
    size: tuple[float, ...]
    pose: Pose
    position_std: float  # m
    mass: float  # kg
    friction: float


@runtime_checkable
class WorldInterface(Protocol):
    """What a skill may ask about the world, for planning."""

    def object_names(self) -> tuple[str, ...]: ...

    def object(self, name: str) -> ObjectBelief: ...

    def marker(self, name: str) -> MarkerSpec: ...

    def table_height(self) -> float: ...
