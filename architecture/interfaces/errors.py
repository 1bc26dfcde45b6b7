"""Forethought's exceptions: one small hierarchy, each class a built-in's subclass.

Every message starts with where the problem is: ``FILE:LINE:COL`` for task
files, ``FILE: key.path`` for configs, ``tree/path (skill)`` at run time.
Errors that collect several problems keep them as :class:`Diagnostic` rows so
that the CLI can print all of them, one a line.

Exit codes used by the CLI: 2 for :class:`InputError` subclasses (bad input),
3 for :class:`RuntimeFault` and :class:`BusError`.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True, order=True)
class Diagnostic:
    """One problem at one place. ``line``/``col`` are 1-based; 0 means unknown."""

    file: str
    line: int
    col: int
    message: str

    def __str__(self) -> str:
        if self.line:
            return f"{self.file}:{self.line}:{self.col}: {self.message}"
        if not self.file:
            return self.message
        return f"{self.file}: {self.message}"


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the closest candidate, or ``""``."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


class ForethoughtError(Exception):
    """Base of every error Forethought raises on purpose."""


class InputError(ForethoughtError, ValueError):
    """Bad input from the user: a task, an embodiment, a scenario, a CLI argument."""

    def __init__(self, message: str, diagnostics: Sequence[Diagnostic] = ()) -> None:
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diagnostics)
        if self.diagnostics and not message:
            message = "\n".join(str(d) for d in self.diagnostics)
        super().__init__(message)


class TaskFormatError(InputError):
    """A task file is malformed or inconsistent; ``diagnostics`` lists every problem."""


class EmbodimentError(InputError):
    """An embodiment (or scenario) config is invalid; messages name file and key path."""


class CompileError(InputError):
    """A task cannot be compiled for an embodiment (for example a missing capability)."""


class RuntimeFault(ForethoughtError, RuntimeError):
    """Something failed while an episode ran: a timeout, a rejected command, a lost robot.

    Where it happened is kept as attributes, not as a prefix of the message:
    ``path`` is the tree path of the state (``"pick/grasp"``), ``state`` its id,
    ``skill`` the skill (implementation) that ran, ``cause`` the underlying
    exception if there was one. ``str()`` puts the place first.
    """

    def __init__(self, message: str, *, path: str | None = None, state: str | None = None,
                 skill: str | None = None, cause: BaseException | None = None) -> None:
        self.message = message
        self.path = path
        self.state = state if state is not None else (path.rsplit("/", 1)[-1] if path else None)
        self.skill = skill
        self.cause = cause
        super().__init__(message)

    def located(self, *, path: str | None = None, state: str | None = None,
                skill: str | None = None) -> RuntimeFault:
        """Fill in the place where it is not known yet (the innermost place wins); returns self."""
        if self.path is None and path is not None:
            self.path = path
            if self.state is None:
                self.state = path.rsplit("/", 1)[-1]
        if self.state is None:
            self.state = state
        if self.skill is None:
            self.skill = skill
        return self

    def where(self) -> str:
        """``"tree/path (skill)"``, the place as messages print it; ``""`` when unknown."""
        if self.path and self.skill:
            return f"{self.path} ({self.skill})"
        return self.path or (f"({self.skill})" if self.skill else "")

    def __str__(self) -> str:
        where = self.where()
        return f"{where}: {self.message}" if where else self.message


class SkillError(RuntimeFault):
    """A skill broke its contract: an undeclared outcome or signal, a bad command, a crash."""


class CommandRejected(RuntimeFault):
    """A command failed its checks (finite, inside joint and rate limits) before an actuator."""


class BusError(ForethoughtError, ConnectionError):
    """The bus failed: the robot node is gone, a query timed out, a payload is malformed."""
