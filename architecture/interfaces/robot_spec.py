"""The embodiment a config file describes: :class:`EmbodimentSpec` and its parts.

Loaded from TOML by ``architecture.embodiment.load_embodiment``; limits in rad,
rad/s and N m, lengths in m.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from forethought.architecture.interfaces.pose import Pose, Vec3
from forethought.architecture.interfaces.scenario import SensorNoise


@dataclass(frozen=True)
class ModelSpec:
    """One robot model file placed in the world (a robot may consist of several)."""

    name: str
    urdf: str  # absolute path after loading
    base_pose: Pose
    fixed_base: bool = True


@dataclass(frozen=True)
class ArmSpec:
    """A kinematic chain the skills can command.

    Joint arrays are ordered as ``joints``; limits in rad and rad/s, efforts in N m.
    """

    name: str
    model: str  # ModelSpec.name
    joints: tuple[str, ...]
    tip_frame: str  # link whose frame is the grasp point between the fingers
    wrist_joint: str | None  # joint carrying the wrist force/torque sensor, or None
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity_limits: tuple[float, ...]
    effort_limits: tuple[float, ...]
    home: tuple[float, ...]


@dataclass(frozen=True)
class GripperSpec:
    """A parallel gripper on an arm; ``joints`` are the finger joints.

    The gripper model (docs/embodiments.md, checked at load): two prismatic
    finger joints, 0 when closed, the width between the pads the sum of the two
    joint positions; the arm's tip frame is the grasp point between the pads,
    y along the closing direction, z out of the gripper. The finger geometry
    (m, tip frame; derived from the model's collision shapes unless the config
    gives it, None when the spec was built without a model):
    ``palm_depth`` from the grasp point back to the palm, ``finger_reach`` of
    the fingertips beyond the grasp point, ``pad_length`` of the fingers in
    front of the palm (along z), ``finger_width`` (along x).
    """

    name: str
    arm: str  # ArmSpec.name
    type: Literal["parallel"]
    joints: tuple[str, ...]
    finger_links: tuple[str, ...]
    tactile_links: tuple[str, ...]  # the finger links that carry tactile sensors
    max_width: float  # m, fully open
    min_width: float  # m, fully closed
    max_force: float  # N, per finger
    max_speed: float  # m/s, of the width
    finger_friction: float = 1.0
    palm_depth: float | None = None  # m
    finger_reach: float | None = None  # m
    pad_length: float | None = None  # m
    finger_width: float | None = None  # m


@dataclass(frozen=True)
class ControllerSpec:
    """Rates and gains of the joint controllers (the control arbitrator's loop).

    Command rate limit: a joint target may change per control period by at most
    ``min(velocity_limit * control_dt * rate_margin, max_joint_step)``
    (``architecture.interfaces.geometry.max_joint_steps``), and a commanded joint
    velocity may be at most ``velocity_limit * rate_margin``.
    """

    physics_dt: float = 1.0 / 240.0  # s
    control_substeps: int = 4  # physics steps per control period
    position_gain: float = 0.3  # PyBullet POSITION_CONTROL positionGain
    velocity_gain: float = 1.0
    max_joint_step: float = 0.05  # rad per control period, command rate limit
    rate_margin: float = 1.5  # >= 1, allowed excess over the velocity limit (dimensionless)

    @property
    def control_dt(self) -> float:
        return self.physics_dt * self.control_substeps


@dataclass(frozen=True)
class WorkcellSpec:
    """The table the robot works at; its top is the world's z = 0 plane."""

    table_size: Vec3 = (1.2, 0.9, 0.05)  # m, box extents; top at z = 0
    table_center_xy: tuple[float, float] = (0.0, 0.0)
    table_friction: float = 0.8


@dataclass(frozen=True)
class CollisionSpec:
    """How the skills approximate the robot's links by spheres (seed 000 §2.3; docs/embodiments.md).

    By default every link that moves with an arm gets spheres generated from
    its collision shapes in the model file (``skills.collision``). The
    ``[collision]`` section of an embodiment overrides that:

    ``margin``
        m, clearance the planned postures and paths keep from obstacles.
    ``spheres``
        link name -> spheres ``(x, y, z, radius)`` in m, in the link's frame;
        they replace the generated spheres of that link.
    ``ignore_links``
        links that get no spheres at all.
    """

    margin: float = 0.01
    spheres: Mapping[str, tuple[tuple[float, float, float, float], ...]] = field(
        default_factory=dict)
    ignore_links: tuple[str, ...] = ()

    def key(self) -> tuple[object, ...]:
        """A hashable summary (for caches)."""
        return (self.margin, tuple(sorted(self.spheres.items())), self.ignore_links)


@dataclass(frozen=True)
class EmbodimentSpec:
    """Everything Forethought knows about one robot, loaded from its TOML file."""

    name: str
    source: str  # the file it came from
    models: tuple[ModelSpec, ...]
    arms: tuple[ArmSpec, ...]
    grippers: tuple[GripperSpec, ...]
    roles: Mapping[str, str]  # hand role -> arm name
    skills: Mapping[str, str]  # abstract skill -> implementation, where the two names differ
    capabilities: frozenset[str]
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    workcell: WorkcellSpec = field(default_factory=WorkcellSpec)
    substitutions: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    #: Per substituted skill, per step: the step's parameters mapped from the state's
    #: (``"$name"``) or given literally; empty where the step takes them by name.
    substitution_params: Mapping[str, tuple[Mapping[str, Any], ...]] = field(
        default_factory=dict)
    noise: SensorNoise = field(default_factory=lambda: SensorNoise())  # what the robot assumes
    collision: CollisionSpec = field(default_factory=CollisionSpec)
    description: str = ""

    def implementation(self, skill: str) -> str:
        """The registered skill that runs abstract ``skill``: its ``[skills]`` entry, or itself."""
        return self.skills.get(skill, skill)

    def arm(self, name: str) -> ArmSpec:
        for a in self.arms:
            if a.name == name:
                return a
        raise KeyError(name)

    def gripper_of(self, arm: str) -> GripperSpec:
        for g in self.grippers:
            if g.arm == arm:
                return g
        raise KeyError(arm)

    def model(self, name: str) -> ModelSpec:
        for m in self.models:
            if m.name == name:
                return m
        raise KeyError(name)
