"""Tasks a new user writes: pick and place a post, a can and a sphere with offsets of 0.

The tasks are pick_and_place.xml with the cube swapped for another object and
moved to start and goal positions the shipped task does not use; they carry no
robot-specific number (the approach offset stays 12 cm above the planned grasp
point, the descent's offset 0). They run on the Panda, the iiwa with its
WSG-50, and a Panda mounted on a 6 cm pedestal at the far edge of a larger
table facing -x (written here). Success is the task's own end condition, which
the executor evaluates on what the robot perceives after the episode (the
object within 3 cm of the goal, not held), and the object starts 25 cm or more
from the goal, so it must have been carried there in physics.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import forethought as ft
from forethought.architecture.bench_grid import far_panda_config

ROOT = Path(__file__).resolve().parent.parent
PICK_AND_PLACE = ROOT / "statemachines" / "pick_and_place.xml"
PANDA = ROOT / "architecture" / "embodiments" / "panda.toml"

#: name -> (XML shape attributes, half height (m), start xy, goal xy)
OBJECTS = {
    "post": ('shape="box" size="0.04 0.04 0.10" mass="0.3"', 0.05, (0.05, -0.15), (0.2, 0.1)),
    "can": ('shape="cylinder" size="0.025 0.08" mass="0.2"', 0.04, (0.15, 0.1), (0.0, -0.15)),
    "sphere": ('shape="sphere" size="0.025" mass="0.1"', 0.025, (0.2, -0.1), (0.05, 0.15)),
}


def task_file(tmp_path: Path, name: str) -> Path:
    shape, half, start, goal = OBJECTS[name]
    assert math.dist(start, goal) >= 0.25
    t = PICK_AND_PLACE.read_text(encoding="utf-8")
    subs = [('shape="box" size="0.05 0.05 0.05" mass="0.1"', shape),
            ('position="0.1 0.0 0.025"', f'position="{start[0]} {start[1]} {half}"'),
            ('position="0.1 0.25 0"', f'position="{goal[0]} {goal[1]} 0"'),
            ('name="pick_and_place"', f'name="pick_{name}"')]
    for old, new in subs:
        assert t.count(old) == 1, f"test setup: {old!r} in pick_and_place.xml"
        t = t.replace(old, new)
    path = tmp_path / f"pick_{name}.xml"
    path.write_text(t, encoding="utf-8")
    return path


def far_panda(tmp_path: Path) -> Path:
    """A Panda on a 6 cm pedestal at the far edge of a 1.8 m table, facing -x."""
    return far_panda_config(tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["panda", "iiwa_wsg50", "panda_far"])
@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_pick_and_place_of_an_object_people_have(tmp_path: Path, name: str, robot: str) -> None:
    embodiment: str | Path = far_panda(tmp_path) if robot == "panda_far" else robot
    result = ft.run_episode(task_file(tmp_path, name), embodiment, seed=0)
    failed = [(s.path, s.actual, s.message) for s in result.states if s.actual != "success"]
    assert result.fault is None, result.fault
    assert result.success and result.conditions == {"success": True}, failed
    # Every state did what its prediction said (no outcome surprise).
    assert all(s.predicted in (None, s.actual) for s in result.states), \
        [(s.path, s.predicted, s.actual) for s in result.states]
    # Nominal: nothing differs but sensor noise, so nothing may surprise.
    assert not result.surprises, [s.message for s in result.surprises]
