"""Forethought: robot manipulation that thinks before it acts.

A task written once in XML, as an abstract state machine, is compiled for one
robot (an *embodiment*, a TOML file) into a py_trees behaviour tree; every
skill in it is predicted in a simulation of the robot's belief, acted, and
what was perceived is compared with the prediction.

The public API (docs/api.md)::

    import forethought as ft

    task = ft.load_task("pick_and_place")
    robot = ft.load_embodiment("panda")
    print(ft.compile_task(task, robot).render("ascii"))
    result = ft.run_episode(task, robot, seed=0, trace="run.jsonl")
    events = ft.read_trace("run.jsonl").events

The rooms are subpackages: ``forethought.architecture`` (task format,
embodiments, compiler, executor, bus, trace, CLI), ``forethought.skills``,
``forethought.simulator``, ``forethought.world_model`` and
``forethought.statemachines`` (the shipped tasks). ``python -m forethought`` is
the command line.
"""

from __future__ import annotations

from importlib import import_module as _import_module
from importlib import metadata as _metadata
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from forethought.architecture.api import (
        CompiledTask,
        EmbodimentSpec,
        EpisodeResult,
        Scenario,
        StateReport,
        Task,
        Trace,
        compile_task,
        load_embodiment,
        load_scenario,
        load_task,
        read_trace,
        run_episode,
    )
    from forethought.architecture.interfaces.errors import (
        BusError,
        CommandRejected,
        CompileError,
        EmbodimentError,
        ForethoughtError,
        InputError,
        RuntimeFault,
        SkillError,
        TaskFormatError,
    )

try:
    __version__ = _metadata.version("forethought")
except _metadata.PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0+unknown"

# Loaded on first use (PEP 562), so that importing one room, for example
# forethought.architecture.interfaces, does not import the compiler and the rest.
_ERRORS = ("BusError", "CommandRejected", "CompileError", "EmbodimentError",
           "ForethoughtError", "InputError", "RuntimeFault", "SkillError", "TaskFormatError")

__all__ = [
    "BusError",
    "CommandRejected",
    "CompileError",
    "CompiledTask",
    "EmbodimentError",
    "EmbodimentSpec",
    "EpisodeResult",
    "ForethoughtError",
    "InputError",
    "RuntimeFault",
    "Scenario",
    "SkillError",
    "StateReport",
    "Task",
    "TaskFormatError",
    "Trace",
    "__version__",
    "compile_task",
    "load_embodiment",
    "load_scenario",
    "load_task",
    "read_trace",
    "run_episode",
]


def __getattr__(name: str) -> Any:
    if name in _ERRORS:
        return getattr(_import_module("forethought.architecture.interfaces.errors"), name)
    if name in __all__:
        return getattr(_import_module("forethought.architecture.api"), name)
    raise AttributeError(f"module 'forethought' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
