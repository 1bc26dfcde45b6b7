"""Each perturbation scenario really changes the physics of the real world as it declares.

Read back from PyBullet (getDynamicsInfo, getCollisionShapeData, poses, bodies,
constraints), not from the specs the scenario produced, on pick_and_place's
scene (a 0.1 kg, 5 cm cube of friction 1.0 at (0.1, 0, 0.025)) on the Panda.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
import pytest

from forethought.architecture.interfaces import (
    ObjectSpec,
    Pose,
    Push,
    Scenario,
    SceneSpec,
    UnforeseenObject,
)
from forethought.architecture.interfaces.errors import InputError
from forethought.architecture.interfaces.geometry import quat_from_rpy
from forethought.architecture.runner import load_all
from forethought.simulator.reality import RealWorld, build_reality, obstacle_position

CUBE = (0.1, 0.0, 0.025)  # m: where the task declares it


@contextmanager
def reality(scenario: str | Scenario, seed: int = 0) -> Iterator[RealWorld]:
    name = scenario if isinstance(scenario, str) else "nominal"
    loaded = load_all("pick_and_place", "panda", name)
    sc = scenario if isinstance(scenario, Scenario) else loaded.scenario
    world = build_reality(loaded.embodiment, loaded.task.scene, sc, np.random.default_rng(seed))
    try:
        yield world
    finally:
        world.close()


def body(world: RealWorld, name: str) -> int:
    return world._objects[name].body


def box_extents(world: RealWorld, name: str) -> tuple[float, ...]:
    (shape,) = world.client.getCollisionShapeData(body(world, name), -1)
    return tuple(float(v) for v in shape[3])  # a box's full extents, m


def yaw_of(q: tuple[float, float, float, float]) -> float:
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def dynamics(world: RealWorld, name: str) -> tuple[float, float]:
    info = world.client.getDynamicsInfo(body(world, name), -1)
    return float(info[0]), float(info[1])


def test_nominal_is_the_declared_cube() -> None:
    with reality("nominal") as w:
        assert dynamics(w, "cube") == pytest.approx((0.1, 1.0))
        assert box_extents(w, "cube") == pytest.approx((0.05, 0.05, 0.05))
        assert w.object_pose("cube").position == pytest.approx(CUBE)
        assert not w.fixtures


@pytest.mark.parametrize(("scenario", "mass", "friction"), [
    ("heavy_object", 0.5, 1.0), ("light_object", 0.02, 1.0), ("slippery_object", 0.1, 0.3),
])
def test_mass_and_friction(scenario: str, mass: float, friction: float) -> None:
    with reality(scenario) as w:
        assert dynamics(w, "cube") == pytest.approx((mass, friction))


def test_displaced_and_rotated() -> None:
    with reality("displaced_object") as w:
        assert w.object_pose("cube").position == pytest.approx((0.13, 0.0, 0.025))
    with reality("rotated_object") as w:
        pose = w.object_pose("cube")
        assert pose.position == pytest.approx(CUBE)
        assert math.degrees(yaw_of(pose.orientation)) == pytest.approx(30.0)
        w.step(None, 30)  # it rests turned (not tipped, not sliding back)
        assert math.degrees(yaw_of(w.object_pose("cube").orientation)) == pytest.approx(
            30.0, abs=0.1)


def test_oversized_collision_shape_mass_and_height() -> None:
    with reality("oversized_object") as w:
        assert box_extents(w, "cube") == pytest.approx((0.07, 0.07, 0.07))
        assert dynamics(w, "cube")[0] == pytest.approx(0.1)  # only the size differs
        w.step(None, 15)
        assert w.object_pose("cube").position[2] == pytest.approx(0.035, abs=1e-3)  # on the table


def test_missing_body_is_gone_and_seen_as_not_visible() -> None:
    with reality("missing_object") as w:
        assert "cube" not in w.object_names()
        seen = w.observe_objects()
        assert seen["cube"].visible is False
        z = w.client.getBasePositionAndOrientation(body(w, "cube"))[0][2]
        assert z < -1.0  # parked far below the table, colliding with nothing


def test_extra_body_stands_fixed_next_to_the_cube() -> None:
    with reality("extra_object") as w:
        assert "stranger" in w.object_names()
        # 4 cm between the sides along +x: 0.1 + 0.025 + 0.04 + 0.02
        assert w.object_pose("stranger").position == pytest.approx((0.185, 0.0, 0.02))
        assert box_extents(w, "stranger") == pytest.approx((0.04, 0.04, 0.04))
        assert dynamics(w, "stranger")[0] == 0.0  # static
        assert "stranger" not in w.observe_objects()  # not seen from the home posture


def test_gap_is_between_the_bounding_boxes_of_any_object() -> None:
    bar = ObjectSpec("bar", "box", (0.14, 0.04, 0.05), 0.1, 1.0,
                     Pose((0.1, 0.2, 0.025), quat_from_rpy((0.0, 0.0, math.pi / 2))))
    mug = ObjectSpec("mug", "cylinder", (0.03, 0.1), 0.1, 1.0, Pose((0.0, 0.0, 0.05)))
    scene = SceneSpec(objects=(bar, mug))
    stranger = UnforeseenObject("s", "box", (0.04, 0.06, 0.04), (1.0, 0.0, 0.02),
                                next_to="*", gap=0.03)
    # The bar is turned 90 degrees: 4 cm wide along x. 0.02 + 0.02 + 0.03 from its centre.
    assert obstacle_position(stranger, scene, "t") == pytest.approx((0.17, 0.2, 0.02))
    beside_mug = replace(stranger, next_to="mug", position=(0.0, -2.0, 0.02))
    assert obstacle_position(beside_mug, scene, "t") == pytest.approx((0.0, -0.09, 0.02))
    plain = replace(stranger, next_to="mug", gap=None, position=(0.05, 0.01, 0.02))
    assert obstacle_position(plain, scene, "t") == pytest.approx((0.05, 0.01, 0.02))


def test_extra_object_next_to_an_unknown_object_is_a_located_error() -> None:
    loaded = load_all("pick_and_place", "panda", "extra_object")
    obstacle = replace(loaded.scenario.obstacles[0], next_to="cueb")
    sc = replace(loaded.scenario, obstacles=(obstacle,))
    with pytest.raises(InputError, match=r"obstacle 'stranger': next_to 'cueb' is not an "
                                         r"object of the task \(did you mean 'cube'\?\)"):
        build_reality(loaded.embodiment, loaded.task.scene, sc, np.random.default_rng(0))


def _lift(world: RealWorld, force: float = 20.0, seconds: float = 1.0) -> float:
    """Pull the cube up with ``force`` N (20 times its weight) and return its rise, m."""
    z0 = world.object_pose("cube").position[2]
    world.apply_push(Push("cube", time=world.time, force=(0.0, 0.0, force), duration=seconds))
    world.step(None, max(1, round(seconds / world.control_dt)))
    return world.object_pose("cube").position[2] - z0


def test_stuck_object_holds_under_a_lifting_force() -> None:
    with reality("stuck_object") as w:
        assert set(w.fixtures) == {"cube"}
        info = w.client.getConstraintInfo(w.fixtures["cube"])
        assert info[0] == body(w, "cube") and info[4] == 4  # pybullet.JOINT_FIXED
        assert abs(_lift(w)) < 1e-3
    with reality("nominal") as w:  # the same pull lifts a free cube off the table
        assert _lift(w) > 0.1


def _slide(within: float) -> Scenario:
    return Scenario(name="slide", pushes=(Push(object="*", time=0.0, force=(0.0, 0.0, 0.0),
                                               duration=0.3, within=within,
                                               move=(0.0, 0.04, 0.0)),))


def test_push_waits_for_the_hand_then_slides_4_cm() -> None:
    # From the home posture the nearest robot link is about 0.35 m from the cube.
    with reality(_slide(within=0.2)) as w:
        w.step(None, 30)
        assert w.object_pose("cube").position == pytest.approx(CUBE, abs=1e-4)
    with reality(_slide(within=0.5)) as w:
        w.step(None, 30)
        x, y, z = w.object_pose("cube").position
        assert (x, y, z) == pytest.approx((0.1, 0.04, 0.025), abs=1e-3)
        v, _ = w.object_velocity("cube")
        assert np.linalg.norm(v) < 1e-3  # at rest again


def test_shipped_pushed_object_is_a_slide_that_waits_for_the_hand() -> None:
    with reality("pushed_object") as w:
        (waiting,) = w._waiting
        assert waiting.push.object == "cube" and waiting.push.move == (0.0, 0.04, 0.0)
        w.step(None, 30)
        assert waiting.start is None  # the hand is still at home
