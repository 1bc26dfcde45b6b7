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
    yaw_offset: float = 0.0  # rad, about the world z axis through the object's centre
    fixed: bool = False  # held to the table by a fixed constraint: it cannot be lifted


@dataclass(frozen=True)
class Push:
    """An external force on an object in the real world, or an external hand sliding it.

    It starts at ``time`` or, with ``within``, at the first control period at
    or after ``time`` in which some robot link is at most ``within`` from the
    object (the hand approaching it). It then acts for ``duration``: the
    ``force`` at the object's centre or, with ``move``, a slide of the object
    by ``move`` at constant speed (the object is carried along a straight line,
    whatever its mass and friction, as a person's hand would shift it).
    """

    object: str
    time: float  # s of simulated time after the episode starts (the earliest start)
    force: Vec3  # N, world frame; (0, 0, 0) with move
    duration: float = 0.1  # s
    within: float | None = None  # m: wait for a robot link this close to the object
    move: Vec3 | None = None  # m, world frame: slide the object by this much instead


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
    #: An object of the task ("*": its first one): ``position``'s x and y are then offsets
    #: from that object's position (z stays world frame).
    next_to: str | None = None
    #: m, with ``next_to``: ``position``'s (x, y) is then only a direction, and the obstacle
    #: stands this far from the object's side along it (their bounding boxes this far apart).
    gap: float | None = None


@dataclass(frozen=True)
class ExpectedSurprise:
    """A surprise a scenario is meant to raise: its level and channel (a pattern).

    ``channel`` is matched with :func:`fnmatch.fnmatchcase` (``object_position:*``
    matches every object's position channel).
    """

    level: int
    channel: str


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
    #: The surprises it should raise (documentation that ``forethought bench`` checks).
    expect: tuple[ExpectedSurprise, ...] = ()
