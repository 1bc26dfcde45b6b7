"""The public API of Forethought: what ``import forethought`` gives.

Five steps, each one call, each usable on its own (docs/api.md)::

    import forethought as ft

    task = ft.load_task("pick_and_place")          # a shipped name or a path to XML
    robot = ft.load_embodiment("panda")            # a shipped name or a path to TOML
    tree = ft.compile_task(task, robot)            # the py_trees tree for that robot
    result = ft.run_episode(task, robot, seed=0, trace="run.jsonl")
    trace = ft.read_trace("run.jsonl")

Input errors raise :class:`~forethought.architecture.interfaces.errors.InputError`
(every problem at once, each with its location); runtime faults raise
:class:`~forethought.architecture.interfaces.errors.RuntimeFault` or end the
episode with ``result.fault`` set, as ``forethought run`` does.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from forethought.architecture.compiler import CompiledTask
from forethought.architecture.compiler import compile_task as _compile
from forethought.architecture.embodiment import load_embodiment as _load_embodiment
from forethought.architecture.embodiment_info import with_roles
from forethought.architecture.executor import EpisodeResult, StateReport
from forethought.architecture.interfaces import EmbodimentSpec, Scenario
from forethought.architecture.runner import Loaded, local_robot
from forethought.architecture.runner import run_episode as _run_loaded
from forethought.architecture.scenario import load_scenario as _load_scenario
from forethought.architecture.taskformat import load_task as _load_task_file
from forethought.architecture.taskformat.model import Task
from forethought.architecture.trace import Trace, read_trace
from forethought.statemachines import task_path

PathLike = str | os.PathLike[str]

__all__ = [
    "CompiledTask",
    "EmbodimentSpec",
    "EpisodeResult",
    "Scenario",
    "StateReport",
    "Task",
    "Trace",
    "compile_task",
    "load_embodiment",
    "load_scenario",
    "load_task",
    "read_trace",
    "run_episode",
]


def load_task(task: PathLike) -> Task:
    """Load and check a task: a path to an XML file, or the name of a shipped task.

    Raises :class:`FileNotFoundError` (naming the shipped tasks) when neither
    matches, and ``TaskFormatError`` with every problem as ``FILE:LINE:COL``.
    """
    return _load_task_file(task_path(task))


def load_embodiment(embodiment: PathLike, roles: Sequence[str] = ()) -> EmbodimentSpec:
    """Load a robot: a path to a TOML file, or the name of a shipped embodiment.

    ``roles`` are ``"ROLE=ARM"`` overrides of its hand-role mapping (the CLI's ``--role``).
    """
    ref = embodiment if isinstance(embodiment, Path) else str(embodiment)
    return with_roles(_load_embodiment(ref), roles)


def load_scenario(scenario: PathLike = "nominal") -> Scenario:
    """Load how reality differs from the belief: a shipped name or a path to TOML."""
    return _load_scenario(scenario if isinstance(scenario, Path) else str(scenario))


def compile_task(task: Task, embodiment: EmbodimentSpec) -> CompiledTask:
    """Compile ``task`` for ``embodiment``: its behaviour tree, checked against the robot.

    ``.root`` is the py_trees tree; ``.render("ascii" | "dot")`` prints it.
    """
    return _compile(task, embodiment)


def run_episode(
    task: Task | PathLike,
    embodiment: EmbodimentSpec | PathLike,
    *,
    scenario: Scenario | PathLike = "nominal",
    seed: int = 0,
    predict: bool = True,
    trace: PathLike | None = None,
    on_state: Callable[[StateReport], None] | None = None,
) -> EpisodeResult:
    """Run one predict-act-perceive episode against the simulated robot.

    Objects or references (names, paths) are accepted for the task, the
    embodiment and the scenario. The simulated robot node is started in this
    process and reached over the bus, as ``forethought run`` does, so the
    episode (and its trace, written to ``trace`` if given) is the one the CLI
    gives for the same seed. ``on_state`` is called with each state's report.
    """
    task_obj = task if isinstance(task, Task) else load_task(task)
    robot = embodiment if isinstance(embodiment, EmbodimentSpec) else load_embodiment(embodiment)
    world = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    compiled = _compile(task_obj, robot)  # its embodiment has the roles of arm="any" chosen
    loaded = Loaded(task_obj, compiled.embodiment, world, compiled)
    with local_robot(loaded, seed) as (bus, remote, _timer):
        return _run_loaded(loaded, remote, seed=seed, predict=predict,
                           trace_path=Path(trace) if trace is not None else None,
                           bus=bus, on_state=on_state)
