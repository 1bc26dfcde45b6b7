"""Task format 1: XML abstract state machines, loaded safely into a typed, located model.

Public API::

    load_task(path, specs=None) -> Task
    parse_task_bytes(data, filename, specs=None) -> Task
    validate_files(paths, specs=None) -> list[Diagnostic]

``specs`` maps skill names to their :class:`~architecture.interfaces.SkillSpec`;
``None`` means every registered skill (``skills.registry.specs()``, read when
the task is loaded, so a skill registered before counts). The format itself
(:mod:`.loader`, :mod:`.model`, ...) takes the specs as an argument and knows
no skill; only this entry point asks the registry. Loading
raises :class:`~architecture.interfaces.errors.TaskFormatError` whose
``diagnostics`` list every problem found, each with file, line and column.
The format is described in ``docs/task-format.md`` and ``statemachines/task.xsd``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping

from forethought.architecture.interfaces import SkillSpec
from forethought.architecture.interfaces.errors import Diagnostic, TaskFormatError
from forethought.architecture.taskformat.loader import parse_task, read_task_bytes
from forethought.architecture.taskformat.model import (
    FORMAT_VERSION,
    Location,
    State,
    Task,
    Transition,
)
from forethought.architecture.taskformat.safe_xml import MAX_BYTES, MAX_DEPTH
from forethought.skills import registry

__all__ = [
    "FORMAT_VERSION",
    "MAX_BYTES",
    "MAX_DEPTH",
    "Diagnostic",
    "Location",
    "State",
    "Task",
    "TaskFormatError",
    "Transition",
    "load_task",
    "parse_task_bytes",
    "validate_files",
]

PathLike = str | os.PathLike[str]


def _registered_specs() -> dict[str, SkillSpec]:
    return registry.specs()


def parse_task_bytes(data: bytes, filename: str,
                     specs: Mapping[str, SkillSpec] | None = None) -> Task:
    """Load a task from ``data``; ``filename`` names it in diagnostics and anchors includes.

    Raises only :class:`TaskFormatError`, whatever the bytes.
    """
    if not isinstance(data, bytes | bytearray | memoryview):
        raise TypeError(f"data: expected bytes, got {type(data).__name__}")
    return parse_task(bytes(data), filename, _registered_specs() if specs is None else specs)


def load_task(path: PathLike, specs: Mapping[str, SkillSpec] | None = None) -> Task:
    """Load and validate the task file at ``path``."""
    filename = os.fspath(path)
    return parse_task_bytes(read_task_bytes(filename, filename), filename, specs)


def validate_files(paths: Iterable[PathLike],
                   specs: Mapping[str, SkillSpec] | None = None) -> list[Diagnostic]:
    """Every problem of every file, in order (empty when all files are valid)."""
    resolved = _registered_specs() if specs is None else specs
    out: list[Diagnostic] = []
    for path in paths:
        try:
            load_task(path, resolved)
        except TaskFormatError as e:
            out.extend(e.diagnostics or [Diagnostic(os.fspath(path), 0, 0, str(e))])
    return out
