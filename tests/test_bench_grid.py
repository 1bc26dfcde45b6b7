"""The issue-7 grid benchmark: its tasks load, its positions are reachable and reproducible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import forethought as ft
from forethought.architecture import bench_grid as grid


@pytest.fixture(scope="module")
def robots(tmp_path_factory: pytest.TempPathFactory) -> dict[str, ft.EmbodimentSpec]:
    folder = tmp_path_factory.mktemp("robots")
    refs: dict[str, str | Path] = {r: r for r in grid.ROBOTS}
    refs["panda_far"] = grid.far_panda_config(folder)
    return {name: ft.load_embodiment(ref) for name, ref in refs.items()}


def test_the_far_panda_faces_the_table_from_the_other_edge(robots) -> None:
    far = robots["panda_far"]
    assert far.models[0].base_pose.position == (0.75, 0.0, 0.06)
    assert far.workcell.table_size[0] == 1.8


@pytest.mark.parametrize("name", grid.ROBOTS)
def test_positions_lie_in_front_of_the_arm_on_the_table(robots, name: str) -> None:
    robot = robots[name]
    centre, yaw = grid._base_of(robot, robot.roles["primary"])
    half = np.array(robot.workcell.table_size[:2]) / 2.0
    for seed in range(20):
        start, goal = grid.draw_positions(robot, np.random.default_rng([seed, 7]))
        assert np.linalg.norm(start - goal) >= grid.MIN_TRAVEL
        for p in (start, goal):
            assert np.all(np.abs(p - np.array(robot.workcell.table_center_xy)) < half)
            r = np.linalg.norm(p - centre)
            assert grid.RING_RADII[0] <= r <= grid.RING_RADII[1]
            ahead = np.array([np.cos(yaw), np.sin(yaw)]) @ (p - centre) / r
            assert ahead >= np.cos(grid.RING_HALF_ANGLE) - 1e-9
    again = grid.draw_positions(robot, np.random.default_rng([3, 7]))
    first = grid.draw_positions(robot, np.random.default_rng([3, 7]))
    assert np.array_equal(again[0], first[0]) and np.array_equal(again[1], first[1])


@pytest.mark.parametrize("obj", grid.OBJECTS, ids=lambda o: o.name)
def test_every_grid_task_loads_and_compiles_on_every_robot(obj, robots, tmp_path) -> None:
    path = grid.write_task(obj, np.array([0.1, 0.0]), np.array([0.1, 0.25]), tmp_path)
    task = ft.load_task(path)
    o = task.scene.object(obj.name)
    assert o.shape == obj.shape and o.pose.position[2] == pytest.approx(obj.height)
    for robot in robots.values():
        assert ft.compile_task(task, robot).root is not None


@pytest.mark.slow
def test_a_cell_runs_episodes_in_physics(tmp_path) -> None:
    cell = grid.run_cell(grid.OBJECTS[0], "panda", [0], "nominal", tmp_path)
    assert cell.episodes == 1
    assert cell.successes == 1, cell.failures


#: The seed of the grid test: the benchmark prints seeds 0..4; the skills were tuned on 0-1.
GRID_SEED = 5

@pytest.mark.slow
@pytest.mark.parametrize("robot", grid.ROBOTS)
@pytest.mark.parametrize("obj", grid.OBJECTS, ids=lambda o: o.name)
def test_the_grid_cell_succeeds_without_surprise_and_keeps_its_clearance(
        obj, robot: str, tmp_path) -> None:
    """Issue 7's "Done when" per cell, nominal, one seed: success, 0 surprises, >= 1 cm."""
    ref: str | Path = grid.far_panda_config(tmp_path) if robot == "panda_far" else robot
    cell = grid.run_cell(obj, ref, [GRID_SEED], "nominal", tmp_path)
    assert cell.successes == 1, cell.failures
    assert cell.clearance.distance >= grid.MIN_CLEARANCE, cell.clearance.message()
    assert cell.surprises == 0, cell.surprise_notes
