"""Hidden differences between belief and reality: perturbations, pushes, sensor noise."""

from __future__ import annotations

from dataclasses import dataclass, field

from forethought.architecture.interfaces.pose import Quat, Vec3
from forethought.architecture.interfaces.scene import Shape


@dataclass(frozen=True)
class ObjectPerturbation:
    """How the real object differs from the one the task (the belief) declares."""

    object: str
    mass_scale: float = 1.0
    friction_scale: float = 1.0
    size_scale: float = 1.0
    position_offset: Vec3 = (0.0, 0.0, 0.0)  # m, world frame
    missing: bool = False  # the object is not there at all


@dataclass(frozen=True)
class Push:
    """An external force applied to an object in the real world."""

    object: str
    time: float  # s of simulated time after the episode starts
    force: Vec3  # N, world frame
    duration: float = 0.1  # s


@dataclass(frozen=True)
class UnforeseenObject:
    """An object that is in the real world but not in the task's scene (the belief).

    Fixed in place (the robot cannot push it away). ``size`` as
    :class:`~architecture.interfaces.ObjectSpec`'s for ``shape``; ``position``
    is its centre, m, world frame; ``seen_within`` (m) is how close the robot
    (any of its links) must come for vision to see it.
    """

    name: str
    shape: Shape
    size: tuple[float, ...]
    position: Vec3
    orientation: Quat = (0.0, 0.0, 0.0, 1.0)
    seen_within: float = 0.5
    color: tuple[float, float, float, float] = (0.2, 0.3, 0.8, 1.0)


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of the simulated sensors (reality and belief share them)."""

    vision_position: float = 0.002  # m
    joint_position: float = 0.0  # rad
    force: float = 0.2  # N, wrist force and tactile


@dataclass(frozen=True)
class Scenario:
    """Hidden differences between the robot's belief and the real world."""

    name: str
    description: str = ""
    perturbations: tuple[ObjectPerturbation, ...] = ()
    pushes: tuple[Push, ...] = ()
    obstacles: tuple[UnforeseenObject, ...] = ()
    noise: SensorNoise = field(default_factory=SensorNoise)
