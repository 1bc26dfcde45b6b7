"""The object x robot grid of issue 7: pick and place tasks a new user would write.

Each cell is a task (one object of the grid, picked where it stands and put on
a goal marker, with no robot-specific numbers: the shipped ``pick_and_place``
with its cube swapped for the object, offsets only above the grasp) run on one
robot for several seeds. Start and goal positions are drawn per robot and seed from the
robot's reachable table area (a ring in front of its base), with an explicit
``numpy.random.Generator``, so the grid is the same every run.

Run ``python -m forethought.architecture.bench_grid [--seeds N] [--scenario S]
[--objects a,b] [--robots a,b]``; it prints one row per object, one column per
robot, ``successes/episodes`` and the surprises, then the least executed
clearance per cell (:mod:`simulator.clearance`, measured in the acting world
every control period: robot links to the table, to the object except the
grasping hand's fingers, and between the two arms) and which pair it was. The robots are the
three shipped ones and ``panda_far``, a Panda on a 6 cm pedestal at the far
edge of a larger table facing -x, written as a config by :func:`far_panda_config`.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from forethought.architecture.api import load_embodiment, load_scenario, load_task
from forethought.architecture.compiler import compile_task
from forethought.architecture.embodiment import EMBODIMENTS_DIR
from forethought.architecture.executor import EpisodeResult
from forethought.architecture.interfaces import EmbodimentSpec, Scenario
from forethought.architecture.runner import Loaded, local_robot
from forethought.architecture.runner import run_episode as run_loaded
from forethought.architecture.taskformat.model import Task
from forethought.simulator.clearance import Clearance, ClearanceMonitor, ClearanceWatch
from forethought.statemachines import task_path


@dataclass(frozen=True)
class GridObject:
    """An object of the grid: its task-format shape, size (m) and believed mass (kg)."""

    name: str
    shape: str
    size: tuple[float, ...]
    mass: float
    height: float  # m, of its centre above the table when it stands on it


#: The objects of issue 7's "Done when". The post's 0.2 kg become 1 kg under heavy_object.
OBJECTS: tuple[GridObject, ...] = (
    GridObject("box", "box", (0.05, 0.05, 0.05), 0.1, 0.025),
    GridObject("post", "box", (0.04, 0.04, 0.10), 0.2, 0.05),
    GridObject("can", "cylinder", (0.025, 0.08), 0.15, 0.04),
    GridObject("sphere", "sphere", (0.025,), 0.05, 0.025),
)

#: Shipped robots of the grid, and the far-edge Panda written by far_panda_config.
ROBOTS = ("panda", "iiwa_wsg50", "dual_panda", "panda_far")

#: Reachable ring in front of a robot's base (m, rad), where start and goal are drawn.
RING_RADII = (0.40, 0.62)
RING_HALF_ANGLE = math.radians(45.0)
#: Least distance (m) between start and goal.
MIN_TRAVEL = 0.15

#: The shipped task whose state machine every cell runs; only its scene changes.
TEMPLATE = "pick_and_place"
#: What the cell replaces in the template's text: its cube, the cube's pose, the goal's.
_CUBE = 'shape="box" size="0.05 0.05 0.05" mass="0.1"'
_CUBE_AT = 'position="0.1 0.0 0.025"'
_GOAL_AT = 'position="0.1 0.25 0"'


def far_panda_config(folder: Path) -> Path:
    """Write the far-edge Panda: 6 cm pedestal at x = +0.75 m, facing -x, a 1.8 m table."""
    text = (EMBODIMENTS_DIR / "panda.toml").read_text()
    edits = [
        (r'^name = "panda"', 'name = "panda_far"'),
        (r"^base_position = \[.*?\]", "base_position = [0.75, 0.0, 0.06]"),
        (r"^base_rpy = \[.*?\]", "base_rpy = [0.0, 0.0, 3.141592653589793]"),
        (r"^table_size = \[.*?\]", "table_size = [1.8, 1.0, 0.05]"),
    ]
    for pattern, new in edits:
        text, count = re.subn(pattern, new, text, count=1, flags=re.M)
        if count != 1:
            raise RuntimeError(f"panda.toml no longer has a line matching {pattern!r}")
    path = folder / "panda_far.toml"
    path.write_text(text)
    return path


def _base_of(robot: EmbodimentSpec, arm: str) -> tuple[np.ndarray, float]:
    """The xy position and yaw (rad) of the model carrying ``arm``."""
    model = next(a.model for a in robot.arms if a.name == arm)
    base = next(m.base_pose for m in robot.models if m.name == model)
    q = base.orientation
    yaw = math.atan2(2.0 * (q[3] * q[2] + q[0] * q[1]), 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2))
    return np.array(base.position[:2]), yaw


def draw_positions(robot: EmbodimentSpec, rng: np.random.Generator,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """A start and a goal (xy, m) in the ring in front of the primary arm, on the table."""
    centre, yaw = _base_of(robot, robot.roles["primary"])
    half = np.array(robot.workcell.table_size[:2]) / 2.0 - 0.06
    table = np.array(robot.workcell.table_center_xy)
    for _ in range(1000):
        r = rng.uniform(*RING_RADII, size=2)
        a = yaw + rng.uniform(-RING_HALF_ANGLE, RING_HALF_ANGLE, size=2)
        pts = centre + np.column_stack((r * np.cos(a), r * np.sin(a)))
        on_table = np.all(np.abs(pts - table) <= half)
        if on_table and np.linalg.norm(pts[0] - pts[1]) >= MIN_TRAVEL:
            return pts[0], pts[1]
    raise RuntimeError(f"no start and goal found on the table of '{robot.name}'")


def write_task(obj: GridObject, start: np.ndarray, goal: np.ndarray, folder: Path) -> Path:
    """The grid task for ``obj`` from ``start`` to ``goal`` (xy, m), written into ``folder``.

    It is the shipped ``pick_and_place`` with the cube swapped for ``obj`` and the
    cube and goal moved: the same states, parameters and conditions.
    """
    text = task_path(TEMPLATE).read_text(encoding="utf-8")
    size = " ".join(f"{s:g}" for s in obj.size)
    edits = [
        (_CUBE, f'shape="{obj.shape}" size="{size}" mass="{obj.mass:g}"'),
        (_CUBE_AT, f'position="{start[0]:.4f} {start[1]:.4f} {obj.height:.4f}"'),
        (_GOAL_AT, f'position="{goal[0]:.4f} {goal[1]:.4f} 0"'),
        ('name="pick_and_place"', f'name="grid_{obj.name}"'),
    ]
    for old, new in edits:
        if text.count(old) != 1:
            raise RuntimeError(f"{TEMPLATE}.xml no longer has exactly one {old!r}")
        text = text.replace(old, new)
    text = text.replace('"cube"', f'"{obj.name}"')
    path = folder / f"grid_{obj.name}.xml"
    path.write_text(text, encoding="utf-8")
    return path


#: Least executed clearance (m) issue 7 asks for.
MIN_CLEARANCE = 0.01


def run_measured(task: Task, robot: EmbodimentSpec, scenario: Scenario, seed: int,
                 grasped: str) -> tuple[EpisodeResult, Clearance]:
    """One episode as :func:`~architecture.api.run_episode` runs it, with its executed clearance.

    The acting world is wrapped in a :class:`~simulator.clearance.ClearanceWatch`
    whose monitor lets the ``primary`` hand's fingers touch ``grasped``.
    """
    compiled = compile_task(task, robot)
    loaded = Loaded(task, compiled.embodiment, scenario, compiled)
    with local_robot(loaded, seed) as (bus, remote, timed):
        physics = timed.inner
        monitor = ClearanceMonitor(physics, {grasped: compiled.embodiment.roles["primary"]})
        timed.inner = ClearanceWatch(physics, monitor)
        result = run_loaded(loaded, remote, seed=seed, bus=bus)
    return result, monitor.minimum()


@dataclass(frozen=True)
class Cell:
    """The outcome of one object on one robot over its seeds."""

    successes: int
    episodes: int
    surprises: int
    failures: tuple[str, ...]  # the first failing state and its message, per failed episode
    clearance: Clearance  # the least over the seeds
    surprise_notes: tuple[str, ...] = ()  # seed, state and message of every surprise


def run_cell(obj: GridObject, robot_ref: str | Path, seeds: Sequence[int], scenario: str,
             folder: Path) -> Cell:
    """Run ``obj`` on one robot for ``seeds`` (positions drawn from ``default_rng(seed)``)."""
    robot = load_embodiment(robot_ref)
    world = load_scenario(scenario)
    ok = surprises = 0
    failures = []
    notes = []
    least: Clearance | None = None
    for seed in seeds:
        start, goal = draw_positions(robot, np.random.default_rng([seed, 7]))
        task = load_task(write_task(obj, start, goal, folder))
        result, clear = run_measured(task, robot, world, seed, obj.name)
        if least is None or clear.distance < least.distance:
            least = Clearance(f"{clear.pair} (seed {seed})", clear.distance, clear.time)
        ok += int(result.success)
        surprises += len(result.surprises)
        notes += [f"seed {seed}: {s.state}: {s.message}" for s in result.surprises]
        if not result.success:
            bad = next((r for r in result.states if r.actual != "success"), None)
            why = result.fault or (f"{bad.path}: {bad.message}" if bad else "conditions")
            failures.append(f"seed {seed}: {why}")
    assert least is not None, "run_cell: expected at least one seed"
    return Cell(ok, len(seeds), surprises, tuple(failures), least, tuple(notes))


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m forethought.architecture.bench_grid",
                                description="issue 7's object x robot pick-and-place grid")
    p.add_argument("--seeds", type=int, default=5, help="seeds per cell (default 5)")
    p.add_argument("--scenario", default="nominal")
    p.add_argument("--objects", default=",".join(o.name for o in OBJECTS))
    p.add_argument("--robots", default=",".join(ROBOTS))
    p.add_argument("-v", "--verbose", action="store_true", help="print why each failure failed")
    args = p.parse_args(argv)
    objects = [o for o in OBJECTS if o.name in args.objects.split(",")]
    robots = args.robots.split(",")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        refs: dict[str, str | Path] = {r: r for r in robots}
        if "panda_far" in refs:
            refs["panda_far"] = far_panda_config(folder)
        print(f"grid: scenario '{args.scenario}', seeds 0..{args.seeds - 1}; "
              "cells: successes/episodes (surprises)")
        print(f"  {'object':<8}" + "".join(f"{r:>16}" for r in robots))
        total = done = surprises = 0
        notes = []
        clearances = []
        for obj in objects:
            row = f"  {obj.name:<8}"
            for r in robots:
                cell = run_cell(obj, refs[r], range(args.seeds), args.scenario, folder)
                total += cell.episodes
                done += cell.successes
                surprises += cell.surprises
                row += f"{f'{cell.successes}/{cell.episodes} ({cell.surprises})':>16}"
                notes += [f"  {obj.name} on {r}, {f}" for f in cell.failures]
                notes += [f"  {obj.name} on {r}, surprise {n}" for n in cell.surprise_notes]
                clearances.append((obj.name, r, cell.clearance))
            print(row, flush=True)
    print(f"total: {done}/{total} episodes succeeded ({done / total:.0%}), {surprises} "
          f"surprises, in {time.perf_counter() - t0:.0f} s wall")
    print(f"least executed clearance per cell (issue 7 asks >= {MIN_CLEARANCE * 1000:.0f} mm):")
    for name, r, c in clearances:
        flag = "" if c.distance >= MIN_CLEARANCE else "  BELOW"
        print(f"  {name:<8}{r:<12}{c.message()}{flag}")
    if args.verbose:
        print("\n".join(notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
