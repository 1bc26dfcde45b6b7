"""Forethought's exceptions: one small hierarchy, each class a built-in's subclass.

::

    ForethoughtError(Exception)
    ├── InputError(ValueError)         bad input; ``diagnostics`` lists every problem
    │   ├── TaskFormatError            a task file (``FILE:LINE:COL: message`` rows)
    │   ├── EmbodimentError            an embodiment or scenario (``FILE: key.path: message``)
    │   └── CompileError               a task that cannot run on an embodiment
    ├── RuntimeFault(RuntimeError)     an episode failed while it ran; the place is attributes
    │   ├── SkillError                 a skill broke its contract or crashed
    │   └── CommandRejected            a command failed its checks before an actuator
    └── BusError(ConnectionError)      the bus failed: a lost node, a timeout, a bad payload

Input errors say where in their messages: ``FILE:LINE:COL`` for task files,
``FILE: key.path`` for configs. Errors that collect several problems keep them
as :class:`Diagnostic` rows so that the CLI can print all of them, one a line.

A :class:`RuntimeFault` keeps its place as attributes, never as a prefix of its
message: ``path`` (tree path of the state), ``state`` (its id), ``skill`` (the
implementation that ran) and ``cause`` (the exception it wraps, if any). Code
that catches a fault reads them; ``str()`` prints ``tree/path (skill): message``
and :meth:`RuntimeFault.describe` the one-line record of an episode's end.
Where an exception of a lower layer (a :class:`BusError`, a plain exception of
a skill) escapes a state, the executor wraps it (:meth:`RuntimeFault.wrap`)
at that state; a fault raised without a place is located there
(:meth:`RuntimeFault.located`, the innermost place wins).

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
    exception if there was one. ``kind`` names what failed: this class, or the
    cause's class for a fault that only wraps one (:meth:`wrap`). ``str()``
    puts the place first.
    """

    def __init__(self, message: str, *, path: str | None = None, state: str | None = None,
                 skill: str | None = None, cause: BaseException | None = None) -> None:
        self.message = message
        self.path = path
        self.state = state if state is not None else _leaf(path)
        self.skill = skill
        self.cause = cause
        self.kind = type(self).__name__
        super().__init__(message)

    @classmethod
    def wrap(cls, err: BaseException, *, path: str | None = None, state: str | None = None,
             skill: str | None = None) -> RuntimeFault:
        """``err`` as a located fault.

        A :class:`RuntimeFault` is located in place (:meth:`located`) and
        returned; anything else becomes a new ``cls`` with ``err``'s message,
        ``cause=err`` and ``kind`` the name of ``err``'s type.
        """
        if isinstance(err, RuntimeFault):
            return err.located(path=path, state=state, skill=skill)
        fault = cls(str(err), path=path, state=state, skill=skill, cause=err)
        fault.kind = type(err).__name__
        return fault

    def located(self, *, path: str | None = None, state: str | None = None,
                skill: str | None = None) -> RuntimeFault:
        """Fill in the place where it is not known yet; returns self.

        The innermost place wins: a fault that already names another state
        keeps that state, and takes no state or skill from ``path``'s.
        """
        if self.path is not None and path is not None and self.path != path:
            return self
        if self.path is None:
            self.path = path
        if self.state is None:
            self.state = state if state is not None else _leaf(self.path)
        if self.skill is None:
            self.skill = skill
        return self

    def where(self) -> str:
        """``"tree/path (skill)"``, the place as messages print it; ``""`` when unknown."""
        if self.path and self.skill:
            return f"{self.path} ({self.skill})"
        return self.path or (f"({self.skill})" if self.skill else "")

    def describe(self) -> str:
        """One line: ``"tree/path (skill): Kind: message"``, as an episode's end records it."""
        where = self.where()
        return f"{where}: {self.kind}: {self.message}" if where else f"{self.kind}: {self.message}"

    def __str__(self) -> str:
        where = self.where()
        return f"{where}: {self.message}" if where else self.message


def _leaf(path: str | None) -> str | None:
    """The state id at the end of a tree path (``"pick/grasp"`` -> ``"grasp"``)."""
    return path.rsplit("/", 1)[-1] if path else None


class SkillError(RuntimeFault):
    """A skill broke its contract: an undeclared outcome or signal, a bad command, a crash."""


class CommandRejected(RuntimeFault):
    """A command failed its checks (finite, inside joint and rate limits) before an actuator."""


class BusError(ForethoughtError, ConnectionError):
    """The bus failed: the robot node is gone, a query timed out, a payload is malformed."""
