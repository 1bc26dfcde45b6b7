"""The robot interface: measured state, commands, observations and :class:`RobotInterface`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from forethought.architecture.interfaces.pose import Pose
from forethought.architecture.interfaces.scene import Shape


@dataclass
class ArmState:
    """Measured state of one arm; arrays ordered as ``ArmSpec.joints``."""

    q: np.ndarray  # (n,) rad
    dq: np.ndarray  # (n,) rad/s
    tau: np.ndarray  # (n,) N m, applied joint torques
    wrist_wrench: np.ndarray  # (6,) force N (world frame) then torque N m


@dataclass
class GripperState:
    """Measured state of one gripper (seed 003 §3.4.1: position, velocity, current)."""

    width: float  # m, distance between the fingers
    velocity: float  # m/s, rate of change of width
    effort: float  # N, mean finger motor force (the 'current' sensor)
    tactile: tuple[float, ...]  # N, normal contact force per tactile finger


@dataclass
class RobotState:
    """Everything the robot's sensors report at one instant."""

    time: float  # s, simulated time
    arms: dict[str, ArmState]
    grippers: dict[str, GripperState]  # keyed by arm name


@dataclass
class ArmCommand:
    """Joint position targets (rad); optional velocity feed-forward (rad/s)."""

    q: np.ndarray
    dq: np.ndarray | None = None


@dataclass
class GripperCommand:
    """Move the fingers to ``width`` (m) at ``speed`` (m/s), pushing at most ``force`` N."""

    width: float
    speed: float
    force: float


@dataclass
class RobotCommand:
    """Commands for some arms and grippers (keyed by arm name); absent ones hold."""

    arms: dict[str, ArmCommand] = field(default_factory=dict)
    grippers: dict[str, GripperCommand] = field(default_factory=dict)


@dataclass(frozen=True)
class ObjectObservation:
    """What the (noisy) vision sensor reports of one object.

    ``shape`` and ``size`` (as :class:`~architecture.interfaces.ObjectSpec`'s)
    are given only for an object the task does not declare (an unforeseen
    obstacle): the robot knows declared objects' shapes, and what vision makes
    of an unknown one is all it has of it. ``None`` for declared objects.
    """

    name: str
    visible: bool
    pose: Pose | None
    position_std: float  # m
    shape: Shape | None = None
    size: tuple[float, ...] | None = None


@runtime_checkable
class RobotInterface(Protocol):
    """What a skill may do to a robot (DESIGN.md, "The seams").

    Implemented by the belief robot (world_model), the remote robot (a bus
    client of the robot node) and a scripted mock for tests. ``step`` runs in
    lockstep: it applies the command, advances the clock by ``n`` control
    periods and returns the state measured afterwards.
    """

    @property
    def control_dt(self) -> float: ...

    def read_state(self) -> RobotState: ...

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState: ...

    def observe_objects(self) -> dict[str, ObjectObservation]: ...
