"""The "real world": the declared scene changed by a scenario's hidden differences.

DESIGN.md "Predict, act, perceive": reality differs from the belief on
purpose. A :class:`~architecture.interfaces.Scenario` scales an object's mass,
friction or size, offsets its position, turns it about z, removes it, fixes
it to the table, pushes or slides it (at a time, or when the hand comes near
it), and sets the sensor noise, and adds objects the task does not declare
(unforeseen obstacles, fixed in place, seen by vision only within their
``seen_within`` of the robot; placed in the world or next to a task's object).
The belief never sees these; only the robot's sensors do.

:class:`RealWorld` is the :class:`~simulator.physics.PhysicsWorld` of reality:
the same physics, plus the pushes that wait for the hand and the slides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pybullet

from forethought.architecture.interfaces import (
    EmbodimentSpec,
    ObjectPerturbation,
    ObjectSpec,
    Pose,
    Push,
    Scenario,
    SceneSpec,
    UnforeseenObject,
)
from forethought.architecture.interfaces.errors import InputError, did_you_mean
from forethought.architecture.interfaces.geometry import (
    object_half_extents,
    quat_multiply,
    quat_to_matrix,
)
from forethought.simulator.physics import PhysicsWorld

#: ObjectPerturbation.object value that means every object of the scene.
EVERY_OBJECT = "*"


def vertical_half_extent(spec: ObjectSpec) -> float:
    """Half of the object's vertical extent (m) in its pose, tilted or not: centre to lowest point.

    With ``e`` the half extents in the object's axes (:func:`object_half_extents`)
    and ``R`` its rotation: box ``sum_i |R[2, i]| e_i``; cylinder (axis = local z)
    ``|R[2, 2]| e_z + sqrt(1 - R[2, 2]^2) r``; sphere ``r``.
    """
    e = object_half_extents(spec.shape, spec.size)
    if spec.shape == "sphere":
        return float(e[2])
    r = quat_to_matrix(spec.pose.orientation)
    if spec.shape == "box":
        return float(np.abs(r[2]) @ e)
    c = abs(float(r[2, 2]))
    return c * float(e[2]) + float(np.sqrt(max(0.0, 1.0 - c * c))) * float(e[0])


def _perturb_object(spec: ObjectSpec, p: ObjectPerturbation, scenario: str) -> ObjectSpec:
    where = f"scenario '{scenario}', object '{p.object}'"
    for key, value, strict in (
        ("mass_scale", p.mass_scale, True),
        ("size_scale", p.size_scale, True),
        ("friction_scale", p.friction_scale, False),
    ):
        if not np.isfinite(value) or value < 0.0 or (strict and value == 0.0):
            bound = "> 0" if strict else ">= 0"
            raise InputError(f"{where}: {key} must be {bound}, got {value}")
    if not np.isfinite(p.position_offset).all():
        raise InputError(f"{where}: position_offset must be finite, got {p.position_offset}")
    if not (math.isfinite(p.yaw_offset) and abs(p.yaw_offset) <= math.pi):
        raise InputError(f"{where}: yaw_offset must be within [-pi, pi] rad, got {p.yaw_offset}")
    # Scaling about the lowest point keeps a resting object on the table instead of inside it.
    lift = vertical_half_extent(spec) * (p.size_scale - 1.0)
    x, y, z = spec.pose.position
    dx, dy, dz = p.position_offset
    pose = Pose((x + dx, y + dy, z + dz + lift), _turned(spec.pose.orientation, p.yaw_offset))
    return replace(
        spec,
        size=tuple(s * p.size_scale for s in spec.size),
        mass=spec.mass * p.mass_scale,
        friction=spec.friction * p.friction_scale,
        pose=pose,
    )


def _turned(q: tuple[float, float, float, float], yaw: float) -> tuple[float, float, float, float]:
    """``q`` turned by ``yaw`` rad about the world z axis: ``Rz(yaw) q``, (x, y, z, w)."""
    if yaw == 0.0:
        return q  # bit-identical orientations for every scenario without a yaw
    rz = (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))
    out = quat_multiply(rz, q)
    return (float(out[0]), float(out[1]), float(out[2]), float(out[3]))


def perturbed_objects(
    scene: SceneSpec, scenario: Scenario
) -> tuple[tuple[ObjectSpec, ...], frozenset[str]]:
    """Every object with the scenario's perturbations applied (in order), and the missing names.

    Raises :class:`InputError` naming the scenario for an unknown object.
    """
    objects, missing, _ = _perturbed(scene, scenario)
    return objects, missing


def fixed_objects(scene: SceneSpec, scenario: Scenario) -> frozenset[str]:
    """Names of the objects the scenario fixes to the table (``fixed = true``)."""
    return _perturbed(scene, scenario)[2]


def _perturbed(
    scene: SceneSpec, scenario: Scenario
) -> tuple[tuple[ObjectSpec, ...], frozenset[str], frozenset[str]]:
    objects = {o.name: o for o in scene.objects}
    missing: set[str] = set()
    fixed: set[str] = set()
    for p in scenario.perturbations:
        if p.object == EVERY_OBJECT:
            names = list(objects)
        elif p.object in objects:
            names = [p.object]
        else:
            raise InputError(
                f"scenario '{scenario.name}': perturbation of unknown object '{p.object}'"
                f"{did_you_mean(p.object, objects)}; "
                f"the scene has: {', '.join(objects) or 'no objects'}"
            )
        for name in names:
            objects[name] = _perturb_object(objects[name], p, scenario.name)
            if p.missing:
                missing.add(name)
            if p.fixed:
                fixed.add(name)
    return tuple(objects.values()), frozenset(missing), frozenset(fixed - missing)


def apply_scenario(scene: SceneSpec, scenario: Scenario) -> SceneSpec:
    """The scene as it really is: objects perturbed, missing ones removed, markers unchanged."""
    objects, missing = perturbed_objects(scene, scenario)
    return SceneSpec(
        objects=tuple(o for o in objects if o.name not in missing), markers=scene.markers
    )


#: Lateral friction of an unforeseen obstacle (it is fixed; this is what sliding along it feels).
OBSTACLE_FRICTION = 0.5


def obstacle_position(obstacle: UnforeseenObject, scene: SceneSpec,
                      scenario: str) -> tuple[float, float, float]:
    """Where an obstacle's centre is, m, world frame: its ``position``, or, ``next_to`` an
    object of ``scene`` ("*": the first one), that object's x, y plus its (dx, dy); with a
    ``gap``, (dx, dy) is a direction ``u`` (normalised) and the distance between the centres
    is ``h_o(u) + h_b(u) + gap``, ``h(u) = |u_x| a_x + |u_y| a_y`` with ``a`` the half sizes
    of each body's world-aligned bounding box (:func:`bounding_half_extents`): the boxes
    are ``gap`` apart along ``u`` (exactly so along x or y).

    Raises :class:`InputError` naming the scenario and obstacle for an unknown object.
    """
    x, y, z = obstacle.position
    if obstacle.next_to is None:
        return (x, y, z)
    names = [o.name for o in scene.objects]
    ref = names[0] if obstacle.next_to == EVERY_OBJECT and names else obstacle.next_to
    if ref not in names:
        raise InputError(
            f"scenario '{scenario}', obstacle '{obstacle.name}': next_to '{obstacle.next_to}' "
            f"is not an object of the task{did_you_mean(obstacle.next_to, names)}; its "
            f"objects: {', '.join(names) or 'none'}")
    spec = next(o for o in scene.objects if o.name == ref)
    ox, oy, _ = spec.pose.position
    if obstacle.gap is None:
        return (ox + x, oy + y, z)
    norm = math.hypot(x, y)
    ux, uy = x / norm, y / norm
    a = bounding_half_extents(spec.shape, spec.size, spec.pose.orientation)
    b = bounding_half_extents(obstacle.shape, obstacle.size, obstacle.orientation)
    d = (abs(ux) * (a[0] + b[0]) + abs(uy) * (a[1] + b[1])) + obstacle.gap
    return (ox + d * ux, oy + d * uy, z)


def bounding_half_extents(shape: str, size: tuple[float, ...],
                          orientation: tuple[float, float, float, float]) -> np.ndarray:
    """(3,) half sizes, m, of the world-aligned box around a body: ``|R| e``, with ``e``
    its half extents in its own axes (:func:`object_half_extents`) and ``R`` its rotation."""
    return np.abs(quat_to_matrix(orientation)) @ object_half_extents(shape, size)


def add_unforeseen(world: PhysicsWorld, obstacle: UnforeseenObject, scenario: str) -> None:
    """Build a scenario's obstacle in ``world``: fixed, seen within its ``seen_within``.

    Raises :class:`InputError` naming the scenario and the obstacle when its
    name is taken by an object of the task, or when it would stand inside an
    object, the robot or the table (by more than 1 mm).
    """
    where = f"scenario '{scenario}', obstacle '{obstacle.name}'"
    if obstacle.name in {o.name for o in world.scene.objects}:
        raise InputError(f"{where}: the task has an object of that name; rename the obstacle")
    position = obstacle_position(obstacle, world.scene, scenario)
    spec = ObjectSpec(obstacle.name, obstacle.shape, tuple(obstacle.size), 1.0, OBSTACLE_FRICTION,
                      Pose(position, obstacle.orientation), obstacle.color)
    try:
        world.add_object(spec, fixed=True, seen_within=obstacle.seen_within)
    except InputError as err:
        raise InputError(f"{where}: {err}") from None
    inside = world.overlaps(obstacle.name)
    if inside:
        raise InputError(f"{where}: at {[round(v, 4) for v in position]} m it would stand inside "
                         f"{', '.join(inside)}; move it (positions are world frame, m, the "
                         "table top at z = 0)")


@dataclass
class _Waiting:
    """A push that waits for the hand or slides its object, and how far it has got."""

    push: Push
    body: int
    start: float | None = None  # s, once it started
    origin: tuple[float, float, float] | None = None  # m, where a slide started
    done: bool = False


class RealWorld(PhysicsWorld):
    """The physics world of reality: a :class:`PhysicsWorld` plus the scenario's pushes
    that wait for the hand (``Push.within``) or slide their object (``Push.move``),
    and objects fixed to the table.

    Plain pushes (a force at a time) are :meth:`PhysicsWorld.apply_push`'s.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._waiting: list[_Waiting] = []
        self.fixtures: dict[str, int] = {}  # object name -> PyBullet constraint id
        super().__init__(*args, **kwargs)

    def schedule_push(self, push: Push) -> None:
        """Schedule ``push``: plain ones at once, the waiting and sliding ones here."""
        if push.within is None and push.move is None:
            self.apply_push(push)
            return
        if push.object not in self._objects:
            raise InputError(f"push: unknown object '{push.object}'"
                             f"{did_you_mean(push.object, self._objects)}")
        values = [push.time, push.duration, *push.force, *(push.move or ()),
                  1.0 if push.within is None else push.within]
        if not np.isfinite(values).all() or push.duration <= 0.0 or (
                push.within is not None and push.within <= 0.0):
            raise InputError(
                f"push on '{push.object}': time, force, move and within must be finite, "
                f"duration and within > 0, got time {push.time}, force {push.force}, move "
                f"{push.move}, within {push.within}, duration {push.duration}")
        self._waiting.append(_Waiting(push, self._objects[push.object].body))

    def fix_to_table(self, name: str) -> int:
        """Hold object ``name`` where it is with a fixed constraint to the world (the table
        is static): it can be touched and squeezed but not lifted. Returns the constraint id."""
        body = self._object(name).body
        pose = self.object_pose(name)
        cid = int(self.client.createConstraint(
            body, -1, -1, -1, pybullet.JOINT_FIXED, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
            pose.position, childFrameOrientation=pose.orientation))
        # Far above what an arm can pull (a Panda lifts about 3 kg): the glue does not give.
        self.client.changeConstraint(cid, maxForce=FIXTURE_FORCE)
        self.fixtures[name] = cid
        return cid

    def _apply_pushes(self) -> None:
        super()._apply_pushes()
        if not self._waiting:
            return
        t = self.time
        # The hand's distance is checked once per control period, not per physics step.
        period_start = self._steps % self._substeps == 0
        for w in self._waiting:
            if w.done or self._by_body[w.body] in self._removed:
                continue
            p = w.push
            if w.start is None:
                if t < p.time or (p.within is not None
                                  and not (period_start and self._near_robot(w.body, p.within))):
                    continue
                w.start = t
                pos, _ = self.client.getBasePositionAndOrientation(w.body)
                w.origin = (pos[0], pos[1], pos[2])
            if p.move is None:
                if t < w.start + p.duration:
                    pos, _ = self.client.getBasePositionAndOrientation(w.body)
                    self.client.applyExternalForce(w.body, -1, p.force, pos,
                                                   pybullet.WORLD_FRAME)
                else:
                    w.done = True
                continue
            self._slide(w, p.move, min(1.0, (t - w.start) / p.duration))

    def _slide(self, w: _Waiting, move: tuple[float, float, float], frac: float) -> None:
        """Carry the object along its slide: at ``frac`` of ``move`` from its origin, moving
        at the slide's speed; at the end, exactly at ``origin + move`` and at rest."""
        assert w.origin is not None
        _, orn = self.client.getBasePositionAndOrientation(w.body)
        at = tuple(o + frac * m for o, m in zip(w.origin, move, strict=True))
        speed = (0.0, 0.0, 0.0) if frac >= 1.0 else tuple(m / w.push.duration for m in move)
        self.client.resetBasePositionAndOrientation(w.body, at, orn)
        self.client.resetBaseVelocity(w.body, speed, (0.0, 0.0, 0.0))
        w.done = frac >= 1.0


#: N: the largest force a fixture (``fixed = true``) applies to hold its object.
FIXTURE_FORCE = 1e4


def build_reality(
    embodiment: EmbodimentSpec,
    scene: SceneSpec,
    scenario: Scenario,
    rng: np.random.Generator,
) -> RealWorld:
    """The real world of an episode: perturbed scene, the scenario's noise and pushes.

    Missing objects are built and then removed (:meth:`PhysicsWorld.remove_object`)
    so that vision reports them as not visible rather than not knowing them. A
    push on "*" pushes every object present, each when its own trigger fires.
    """
    objects, missing, fixed = _perturbed(scene, scenario)
    names = [o.name for o in objects]
    pushes: list[Push] = []
    for push in scenario.pushes:
        if push.object == EVERY_OBJECT:
            pushes += [replace(push, object=n) for n in names if n not in missing]
        elif push.object in names:
            pushes.append(push)
        else:
            raise InputError(
                f"scenario '{scenario.name}': push on unknown object '{push.object}'"
                f"{did_you_mean(push.object, names)}"
            )
    world = RealWorld(
        embodiment, SceneSpec(objects=objects, markers=scene.markers), noise=scenario.noise, rng=rng
    )
    try:
        for name in sorted(missing):
            world.remove_object(name)
        for name in sorted(fixed):
            world.fix_to_table(name)
        for obstacle in scenario.obstacles:
            add_unforeseen(world, obstacle, scenario.name)
        for push in pushes:
            world.schedule_push(push)
    except Exception:
        world.close()
        raise
    return world
