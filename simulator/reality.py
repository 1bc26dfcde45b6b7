"""The "real world": the declared scene changed by a scenario's hidden differences.

DESIGN.md "Predict, act, perceive": reality differs from the belief on
purpose. A :class:`~architecture.interfaces.Scenario` scales an object's mass,
friction or size, offsets its position, removes it, pushes it, and sets the
sensor noise, and adds objects the task does not declare (unforeseen
obstacles, fixed in place, seen by vision only within their ``seen_within``
of the robot). The belief never sees these; only the robot's sensors do.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from forethought.architecture.interfaces import (
    EmbodimentSpec,
    ObjectPerturbation,
    ObjectSpec,
    Pose,
    Scenario,
    SceneSpec,
    UnforeseenObject,
)
from forethought.architecture.interfaces.errors import InputError, did_you_mean
from forethought.architecture.interfaces.geometry import object_half_extents, quat_to_matrix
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
    # Scaling about the lowest point keeps a resting object on the table instead of inside it.
    lift = vertical_half_extent(spec) * (p.size_scale - 1.0)
    x, y, z = spec.pose.position
    dx, dy, dz = p.position_offset
    pose = Pose((x + dx, y + dy, z + dz + lift), spec.pose.orientation)
    return replace(
        spec,
        size=tuple(s * p.size_scale for s in spec.size),
        mass=spec.mass * p.mass_scale,
        friction=spec.friction * p.friction_scale,
        pose=pose,
    )


def perturbed_objects(
    scene: SceneSpec, scenario: Scenario
) -> tuple[tuple[ObjectSpec, ...], frozenset[str]]:
    """Every object with the scenario's perturbations applied (in order), and the missing names.

    Raises :class:`InputError` naming the scenario for an unknown object.
    """
    objects = {o.name: o for o in scene.objects}
    missing: set[str] = set()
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
    return tuple(objects.values()), frozenset(missing)


def apply_scenario(scene: SceneSpec, scenario: Scenario) -> SceneSpec:
    """The scene as it really is: objects perturbed, missing ones removed, markers unchanged."""
    objects, missing = perturbed_objects(scene, scenario)
    return SceneSpec(
        objects=tuple(o for o in objects if o.name not in missing), markers=scene.markers
    )


#: Lateral friction of an unforeseen obstacle (it is fixed; this is what sliding along it feels).
OBSTACLE_FRICTION = 0.5


def add_unforeseen(world: PhysicsWorld, obstacle: UnforeseenObject, scenario: str) -> None:
    """Build a scenario's obstacle in ``world``: fixed, seen within its ``seen_within``.

    Raises :class:`InputError` naming the scenario and the obstacle when its
    name is taken by an object of the task, or when it would stand inside an
    object, the robot or the table (by more than 1 mm).
    """
    where = f"scenario '{scenario}', obstacle '{obstacle.name}'"
    if obstacle.name in {o.name for o in world.scene.objects}:
        raise InputError(f"{where}: the task has an object of that name; rename the obstacle")
    spec = ObjectSpec(obstacle.name, obstacle.shape, tuple(obstacle.size), 1.0, OBSTACLE_FRICTION,
                      Pose(obstacle.position, obstacle.orientation), obstacle.color)
    try:
        world.add_object(spec, fixed=True, seen_within=obstacle.seen_within)
    except InputError as err:
        raise InputError(f"{where}: {err}") from None
    inside = world.overlaps(obstacle.name)
    if inside:
        raise InputError(f"{where}: at {list(obstacle.position)} m it would stand inside "
                         f"{', '.join(inside)}; move it (positions are world frame, m, the "
                         "table top at z = 0)")


def build_reality(
    embodiment: EmbodimentSpec,
    scene: SceneSpec,
    scenario: Scenario,
    rng: np.random.Generator,
) -> PhysicsWorld:
    """The real world of an episode: perturbed scene, the scenario's noise and pushes.

    Missing objects are built and then removed (:meth:`PhysicsWorld.remove_object`)
    so that vision reports them as not visible rather than not knowing them.
    """
    objects, missing = perturbed_objects(scene, scenario)
    names = {o.name for o in objects}
    for push in scenario.pushes:
        if push.object not in names:
            raise InputError(
                f"scenario '{scenario.name}': push on unknown object '{push.object}'"
                f"{did_you_mean(push.object, names)}"
            )
    world = PhysicsWorld(
        embodiment, SceneSpec(objects=objects, markers=scene.markers), noise=scenario.noise, rng=rng
    )
    try:
        for name in sorted(missing):
            world.remove_object(name)
        for obstacle in scenario.obstacles:
            add_unforeseen(world, obstacle, scenario.name)
        for push in scenario.pushes:
            world.apply_push(push)
    except Exception:
        world.close()
        raise
    return world
