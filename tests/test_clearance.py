"""Executed clearance (simulator/clearance.py): what it measures and what it lets touch."""

from __future__ import annotations

import pytest

import forethought as ft
from forethought.simulator.clearance import ClearanceMonitor, ClearanceWatch
from forethought.simulator.physics import PhysicsWorld


@pytest.fixture()
def world():
    task = ft.load_task("pick_and_place")
    w = PhysicsWorld(ft.load_embodiment("panda"), task.scene)
    yield w
    w.close()


def _put_cube_on_finger(w: PhysicsWorld) -> None:
    g = w._grippers["arm"]
    pos = w.client.getLinkState(g.body, g.finger_links[0])[0]
    w.client.resetBasePositionAndOrientation(w._object("cube").body, pos, (0, 0, 0, 1))


def test_the_base_on_the_table_is_not_a_collision_and_far_pairs_are_bounded(world) -> None:
    m = ClearanceMonitor(world, {"cube": "arm"}, bound=0.5)
    m.measure()
    least = m.minimum()
    # The base stands on the table (-1 mm) by design; the closest moving link at home is
    # panda_link1, 14 cm above it.
    assert least.distance > 0.1, least.message()
    assert "the table" in least.pair
    near = ClearanceMonitor(world, {"cube": "arm"}, bound=0.05)
    near.measure()
    assert near.minimum().pair == "nothing within 50 mm" and near.minimum().distance == 0.05


def test_the_grasping_fingers_may_touch_their_object_and_nothing_else_may(world) -> None:
    _put_cube_on_finger(world)
    free = ClearanceMonitor(world, {})
    free.measure()
    touching = [c for c in free.least.values() if c.distance < 0.0]
    assert any("finger" in c.pair and "object 'cube'" in c.pair for c in touching), \
        [c.message() for c in touching]
    held = ClearanceMonitor(world, {"cube": "arm"})
    held.measure()
    assert not [c for c in held.least.values() if "finger" in c.pair and "cube" in c.pair]
    # The hand's other links still count against the grasped object.
    assert any("panda_hand" in c.pair for c in held.least.values())


def test_the_watch_samples_after_every_step_and_passes_the_rest_through(world) -> None:
    m = ClearanceMonitor(world, {"cube": "arm"}, bound=0.5)
    watch = ClearanceWatch(world, m)
    watch.step(None, 1)
    watch.step(None, 2)
    assert m.samples == 2
    assert watch.control_dt == world.control_dt


def test_unknown_objects_and_arms_without_fingers_are_errors(world) -> None:
    with pytest.raises(KeyError, match="unknown object"):
        ClearanceMonitor(world, {"ball": "arm"})
    with pytest.raises(KeyError, match="no finger links"):
        ClearanceMonitor(world, {"cube": "left"})
    with pytest.raises(ValueError, match="bound"):
        ClearanceMonitor(world, {}, bound=0.0)
