"""The seams of Forethought: data types and protocols every room may import.

This package imports nothing from the other rooms, nor PyBullet, nor zenoh
(DESIGN.md, "Rooms"; the import contract in pyproject.toml checks it). It defines:

* the scene a task declares (:class:`ObjectSpec`, :class:`MarkerSpec`, :class:`SceneSpec`),
* the embodiment a config file describes (:class:`EmbodimentSpec` and its parts),
* hidden differences between belief and reality (:class:`Scenario`),
* the robot interface (:class:`RobotState`, :class:`RobotCommand`, :class:`RobotInterface`),
* the world interface (:class:`ObjectBelief`, :class:`WorldInterface`),
* skill specs (:class:`ParamSpec`, :class:`SignalSpec`, :class:`SkillSpec`), typed
  parameters (:class:`Params`) and results (:class:`SkillResult`),
* surprise events (:class:`Surprise`),
* declarative task conditions (:class:`Condition`).

Conventions: SI units (m, kg, s, N, rad); poses are a position and an
``(x, y, z, w)`` unit quaternion in the world frame, whose origin is the centre
of the table top, z up.

Each group lives in its own submodule (``pose``, ``scene``, ``scenario``,
``robot_spec``, ``robot``, ``world``, ``skill``, ``surprise``, ``condition``);
import the names from this package, which re-exports them all. Imported from
their own modules instead: the error hierarchy (``errors``), shared geometry
(``geometry``), the JSON spelling of non-finite floats (``json_floats``), and
the test seams that implement the interfaces (``mock_robot.MockRobot``,
``mock_world.SceneWorld``).
"""

from forethought.architecture.interfaces.condition import Condition, ConditionKind
from forethought.architecture.interfaces.pose import IDENTITY_QUAT, Pose, Quat, Vec3
from forethought.architecture.interfaces.robot import (
    ArmCommand,
    ArmState,
    GripperCommand,
    GripperState,
    ObjectObservation,
    RobotCommand,
    RobotInterface,
    RobotState,
)
from forethought.architecture.interfaces.robot_spec import (
    ArmSpec,
    CollisionSpec,
    ControllerSpec,
    EmbodimentSpec,
    GripperSpec,
    ModelSpec,
    WorkcellSpec,
)
from forethought.architecture.interfaces.scenario import (
    ExpectedSurprise,
    ObjectPerturbation,
    Push,
    Scenario,
    SensorNoise,
    UnforeseenObject,
)
from forethought.architecture.interfaces.scene import MarkerSpec, ObjectSpec, SceneSpec, Shape
from forethought.architecture.interfaces.skill import (
    RECORDED,
    REQUIRED,
    SIGNAL_KINDS,
    TIMED_OUT,
    Params,
    ParamSpec,
    ParamType,
    SignalKind,
    SignalSpec,
    SkillResult,
    SkillSpec,
)
from forethought.architecture.interfaces.surprise import Surprise
from forethought.architecture.interfaces.world import ObjectBelief, WorldInterface

__all__ = [
    "IDENTITY_QUAT",
    "RECORDED",
    "REQUIRED",
    "SIGNAL_KINDS",
    "TIMED_OUT",
    "ArmCommand",
    "ArmSpec",
    "ArmState",
    "CollisionSpec",
    "Condition",
    "ConditionKind",
    "ControllerSpec",
    "EmbodimentSpec",
    "ExpectedSurprise",
    "GripperCommand",
    "GripperSpec",
    "GripperState",
    "MarkerSpec",
    "ModelSpec",
    "ObjectBelief",
    "ObjectObservation",
    "ObjectPerturbation",
    "ObjectSpec",
    "ParamSpec",
    "ParamType",
    "Params",
    "Pose",
    "Push",
    "Quat",
    "RobotCommand",
    "RobotInterface",
    "RobotState",
    "Scenario",
    "SceneSpec",
    "SensorNoise",
    "Shape",
    "SignalKind",
    "SignalSpec",
    "SkillResult",
    "SkillSpec",
    "Surprise",
    "UnforeseenObject",
    "Vec3",
    "WorkcellSpec",
    "WorldInterface",
]
