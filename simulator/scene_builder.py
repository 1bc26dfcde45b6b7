"""Build the bodies of a physics world: table, robot models, objects, markers.

Every function takes the world's own ``BulletClient`` (no module-level
client, DESIGN.md "Determinism"). Conventions: the table top is the world's
``z = 0`` plane; poses are world frame with ``(x, y, z, w)`` quaternions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet

from forethought.architecture.interfaces import (
    ArmSpec,
    ControllerSpec,
    EmbodimentSpec,
    GripperSpec,
    MarkerSpec,
    ModelSpec,
    ObjectSpec,
    WorkcellSpec,
)
from forethought.architecture.interfaces.errors import EmbodimentError, InputError, did_you_mean
from forethought.architecture.interfaces.geometry import GRAVITY

#: Solver iterations. Measured slip of a 1 kg cube pinched at 20 N over a 3 s
#: lift-and-carry: 1.4 mm at 20 iterations, 0.25 mm at 50 and 100; 0.5 kg: 0.16 mm
#: at 50, 0.04 mm at 100. 100 keeps a margin; its extra cost was within timing noise.
SOLVER_ITERATIONS = 100
#: Rolling and spinning friction of objects and fingers, dimensionless: small, so
#: that a ball does not roll forever and a pinched box resists turning about the
#: finger normal (the finger value is the URDF's). Rolling friction (Bullet's
#: rolling-resistance lever, m): at 0.0001 a 2.5 cm sphere let go at rest on the table
#: after a place spun up by itself (angular velocity 0.015 -> 0.5 rad/s in 0.2 s with
#: only the table touching it) and rolled 12-19 cm; 0.0003 and 0.0005 keep it still
#: (tests/test_grip_physics.py), within a hard ball's rolling resistance on a table.
OBJECT_SPINNING_FRICTION = 0.001
OBJECT_ROLLING_FRICTION = 0.0005
FINGER_SPINNING_FRICTION = 0.1
#: Half thickness of a marker's visual tile, m; drawn just above the table.
MARKER_HALF_THICKNESS = 0.0005
#: Finger coupling constraint, as pybullet's panda_sim_grasp.py (LIBRARY-NOTES).
GEAR_ERP = 0.1
GEAR_MAX_FORCE = 50.0  # N


def configure_engine(client: Any, controller: ControllerSpec) -> None:
    """Set gravity, time step and the solver settings that make runs repeatable.

    ``deterministicOverlappingPairs`` sorts the broadphase pairs so that a
    restored state continues bit-identically (LIBRARY-NOTES, bullet3 3993/4315).
    """
    client.setGravity(0.0, 0.0, -GRAVITY)  # m/s^2, along world -z
    client.setPhysicsEngineParameter(
        fixedTimeStep=controller.physics_dt,
        numSubSteps=0,
        numSolverIterations=SOLVER_ITERATIONS,
        deterministicOverlappingPairs=1,
    )


def disable_sleeping(client: Any, body: int) -> None:
    """Keep every link of ``body`` awake: a sleeping body is not restored exactly."""
    for link in range(-1, client.getNumJoints(body)):
        client.changeDynamics(
            body, link, activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING
        )


def build_table(client: Any, workcell: WorkcellSpec) -> int:
    """A static box whose top face is at ``z = 0``; returns its body id."""
    sx, sy, sz = workcell.table_size
    if min(sx, sy, sz) <= 0.0:
        raise InputError(
            f"workcell.table_size: expected three positive extents, got {workcell.table_size}"
        )
    half = (sx / 2.0, sy / 2.0, sz / 2.0)
    col = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
    vis = client.createVisualShape(
        pybullet.GEOM_BOX, halfExtents=half, rgbaColor=(0.6, 0.45, 0.3, 1.0)
    )
    cx, cy = workcell.table_center_xy
    body = int(client.createMultiBody(0.0, col, vis, basePosition=(cx, cy, -sz / 2.0)))
    client.changeDynamics(body, -1, lateralFriction=workcell.table_friction, restitution=0.0)
    return body


def load_robot_model(client: Any, model: ModelSpec) -> int:
    """Load one URDF at its base pose. Self-collision stays off (PyBullet's default)."""
    body = client.loadURDF(
        model.urdf,
        basePosition=model.base_pose.position,
        baseOrientation=model.base_pose.orientation,
        useFixedBase=model.fixed_base,
        flags=pybullet.URDF_ENABLE_CACHED_GRAPHICS_SHAPES,
    )
    if body < 0:
        raise InputError(f"models.{model.name}.urdf: PyBullet could not load '{model.urdf}'")
    disable_sleeping(client, body)
    return int(body)


def _object_shapes(client: Any, spec: ObjectSpec) -> tuple[int, int]:
    rgba = spec.color
    if spec.shape == "box":
        if len(spec.size) != 3:
            raise InputError(f"object '{spec.name}': a box needs size (x, y, z), got {spec.size}")
        half = tuple(s / 2.0 for s in spec.size)
        col = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        vis = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=rgba)
    elif spec.shape == "cylinder":
        if len(spec.size) != 2:
            raise InputError(
                f"object '{spec.name}': a cylinder needs size (radius, height), got {spec.size}"
            )
        r, h = spec.size
        col = client.createCollisionShape(pybullet.GEOM_CYLINDER, radius=r, height=h)
        vis = client.createVisualShape(pybullet.GEOM_CYLINDER, radius=r, length=h, rgbaColor=rgba)
    elif spec.shape == "sphere":
        if len(spec.size) != 1:
            raise InputError(
                f"object '{spec.name}': a sphere needs size (radius,), got {spec.size}"
            )
        col = client.createCollisionShape(pybullet.GEOM_SPHERE, radius=spec.size[0])
        vis = client.createVisualShape(pybullet.GEOM_SPHERE, radius=spec.size[0], rgbaColor=rgba)
    else:
        raise InputError(
            f"object '{spec.name}': unknown shape '{spec.shape}' (box, cylinder, sphere)"
        )
    return int(col), int(vis)


def build_object(client: Any, spec: ObjectSpec, fixed: bool = False) -> int:
    """A dynamic rigid body from ``spec`` (``fixed``: a static one, ``spec.mass`` unused);
    returns its body id."""
    if any(s <= 0.0 for s in spec.size):
        raise InputError(f"object '{spec.name}': sizes must be positive, got {spec.size}")
    if not fixed and spec.mass <= 0.0:
        raise InputError(f"object '{spec.name}': mass must be positive, got {spec.mass} kg")
    if spec.friction < 0.0:
        raise InputError(f"object '{spec.name}': friction must be >= 0, got {spec.friction}")
    col, vis = _object_shapes(client, spec)
    body = int(
        client.createMultiBody(
            0.0 if fixed else spec.mass,  # PyBullet: mass 0 is a static body
            col,
            vis,
            basePosition=spec.pose.position,
            baseOrientation=spec.pose.orientation,
        )
    )
    client.changeDynamics(
        body,
        -1,
        lateralFriction=spec.friction,
        spinningFriction=OBJECT_SPINNING_FRICTION,
        rollingFriction=OBJECT_ROLLING_FRICTION,
        restitution=0.0,
        # Friction anchors stop resting boxes from creeping (0.15 mm and 0.8 mrad of
        # yaw in 10 s without them, none with them); the Panda's fingers have them too.
        frictionAnchor=1,
        activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
    )
    return body


def build_marker(client: Any, spec: MarkerSpec) -> int:
    """A visual-only tile (no collision shape, no mass); returns its body id."""
    sx, sy = spec.size
    vis = client.createVisualShape(
        pybullet.GEOM_BOX,
        halfExtents=(sx / 2.0, sy / 2.0, MARKER_HALF_THICKNESS),
        rgbaColor=spec.color,
    )
    x, y, z = spec.pose.position
    return int(
        client.createMultiBody(
            0.0,
            -1,
            vis,
            basePosition=(x, y, z + MARKER_HALF_THICKNESS),
            baseOrientation=spec.pose.orientation,
        )
    )


@dataclass(frozen=True)
class BodyIndex:
    """Name lookups of one loaded URDF: joints and links to PyBullet indices.

    ``parents[link]`` is the parent link index (-1 is the base link).
    """

    model: str
    body: int
    joints: dict[str, int]
    links: dict[str, int]
    parents: dict[int, int]

    @staticmethod
    def of(client: Any, model: str, body: int) -> BodyIndex:
        joints: dict[str, int] = {}
        links: dict[str, int] = {client.getBodyInfo(body)[0].decode(): -1}
        parents: dict[int, int] = {}
        for j in range(client.getNumJoints(body)):
            info = client.getJointInfo(body, j)
            joints[info[1].decode()] = j
            links[info[12].decode()] = j
            parents[j] = int(info[16])
        return BodyIndex(model, body, joints, links, parents)

    def ancestors(self, link: int) -> list[int]:
        """``link`` and every link above it, up to and without the base (-1)."""
        chain = []
        while link >= 0:
            chain.append(link)
            link = self.parents[link]
        return chain


# --------------------------------------------------------------------------- robot handles


@dataclass(frozen=True)
class DistalChain:
    """The links beyond an arm's wrist joint (hand, fingers, ...) that load its F/T sensor.

    ``links[0]`` is the wrist joint's child; ``masses`` (k,) kg and ``inertias``
    (k, 3) kg m^2 (principal moments in each link's inertial frame) as PyBullet
    uses them.
    """

    links: list[int]
    masses: np.ndarray
    inertias: np.ndarray

    @staticmethod
    def of(client: Any, ix: BodyIndex, wrist: int | None) -> DistalChain:
        if wrist is None:
            return DistalChain([], np.zeros(0), np.zeros((0, 3)))
        links = [wrist] + [j for j in ix.parents if j != wrist and wrist in ix.ancestors(j)]
        info = [client.getDynamicsInfo(ix.body, j) for j in links]
        return DistalChain(links, np.array([i[0] for i in info]), np.array([i[2] for i in info]))


@dataclass(frozen=True)
class ArmHandles:
    """Where an arm lives in PyBullet: its body, joint and link indices."""

    spec: ArmSpec
    body: int
    joints: list[int]
    wrist_joint: int | None
    tip_link: int
    distal: DistalChain


@dataclass(frozen=True)
class GripperHandles:
    """Where a gripper lives in PyBullet; ``constraint`` couples its two fingers (or None)."""

    spec: GripperSpec
    body: int
    joints: list[int]
    finger_links: list[int]
    tactile_links: list[int]
    constraint: int | None


def _lookup(table: dict[str, int], name: str, key: str, model: str) -> int:
    if name not in table:
        raise EmbodimentError(
            f"{key}: '{name}' is not in model '{model}'{did_you_mean(name, table)}"
        )
    return table[name]


def couple_fingers(client: Any, body: int, a: int, b: int) -> int:
    """Mirror two finger joints with a gear constraint (pybullet's panda_sim_grasp.py)."""
    c = client.createConstraint(
        body,
        a,
        body,
        b,
        jointType=pybullet.JOINT_GEAR,
        jointAxis=(1, 0, 0),
        parentFramePosition=(0, 0, 0),
        childFramePosition=(0, 0, 0),
    )
    client.changeConstraint(c, gearRatio=-1, erp=GEAR_ERP, maxForce=GEAR_MAX_FORCE)
    return int(c)


def resolve_robot(
    client: Any,
    embodiment: EmbodimentSpec,
    bodies: dict[str, int],
) -> tuple[dict[str, ArmHandles], dict[str, GripperHandles], dict[tuple[int, int], str]]:
    """Resolve every arm and gripper name to indices, configure sensors and finger contacts.

    Returns the arm handles, the gripper handles (keyed by arm) and contact
    labels ``(body, link) -> "<arm>.finger" | "<arm>.robot" | "<model>.robot"``.
    Raises :class:`EmbodimentError` naming the key of a name the model lacks.
    """
    index = {m: BodyIndex.of(client, m, b) for m, b in bodies.items()}
    arms: dict[str, ArmHandles] = {}
    for a in embodiment.arms:
        if a.model not in index:
            raise EmbodimentError(
                f"arms.{a.name}.model: unknown model '{a.model}'{did_you_mean(a.model, index)}"
            )
        ix = index[a.model]
        joints = [_lookup(ix.joints, j, f"arms.{a.name}.joints", a.model) for j in a.joints]
        wrist = None
        if a.wrist_joint is not None:
            wrist = _lookup(ix.joints, a.wrist_joint, f"arms.{a.name}.wrist_joint", a.model)
        tip = _lookup(ix.links, a.tip_frame, f"arms.{a.name}.tip_frame", a.model)
        arms[a.name] = ArmHandles(a, ix.body, joints, wrist, tip, DistalChain.of(client, ix, wrist))
    grippers: dict[str, GripperHandles] = {}
    for g in embodiment.grippers:
        if g.arm not in arms:
            raise EmbodimentError(
                f"grippers.{g.name}.arm: unknown arm '{g.arm}'{did_you_mean(g.arm, arms)}"
            )
        body = arms[g.arm].body
        ix = index[arms[g.arm].spec.model]
        key = f"grippers.{g.name}"
        joints = [_lookup(ix.joints, j, f"{key}.joints", ix.model) for j in g.joints]
        fingers = [_lookup(ix.links, n, f"{key}.finger_links", ix.model) for n in g.finger_links]
        tactile = [_lookup(ix.links, n, f"{key}.tactile_links", ix.model) for n in g.tactile_links]
        for link in set(fingers) | set(tactile):
            client.changeDynamics(
                body,
                link,
                lateralFriction=g.finger_friction,
                spinningFriction=FINGER_SPINNING_FRICTION,
            )
        constraint = (
            couple_fingers(client, body, joints[0], joints[1]) if len(joints) == 2 else None
        )
        grippers[g.arm] = GripperHandles(g, body, joints, fingers, tactile, constraint)
    return arms, grippers, _contact_labels(client, embodiment, index, arms, grippers)


def _contact_labels(
    client: Any,
    embodiment: EmbodimentSpec,
    index: dict[str, BodyIndex],
    arms: dict[str, ArmHandles],
    grippers: dict[str, GripperHandles],
) -> dict[tuple[int, int], str]:
    labels: dict[tuple[int, int], str] = {}
    for model, ix in index.items():
        model_arms = [a for a in arms.values() if a.spec.model == model]
        for link in range(-1, client.getNumJoints(ix.body)):
            owner = model_arms[0].spec.name if len(model_arms) == 1 else None
            if owner is None:
                chain = set(ix.ancestors(link))
                owner = next((a.spec.name for a in model_arms if chain & set(a.joints)), None)
            labels[(ix.body, link)] = f"{owner or model}.robot"
    for arm, g in grippers.items():
        for link in set(g.finger_links) | set(g.tactile_links):
            labels[(g.body, link)] = f"{arm}.finger"
    return labels
