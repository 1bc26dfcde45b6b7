"""The typed, located task model that the loader produces and the compiler consumes.

Every element keeps the :class:`Location` it came from so that later stages
(compiler, executor) can report problems as ``FILE:LINE:COL``.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from forethought.architecture.interfaces import Condition, SceneSpec

FORMAT_VERSION = "1"


@dataclass(frozen=True)
class Location:
    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


@dataclass(frozen=True)
class Transition:
    """On ``outcome`` of the state's skill (or composite), go to ``target``.

    A bounded transition (``max`` set) is taken at most ``max`` times per run
    of its machine (counted from the machine's entry); when the outcome
    happens again, the machine goes to ``exhausted`` instead.
    """

    outcome: str
    target: str
    loc: Location
    max: int | None = None
    exhausted: str | None = None


StateKind = Literal["action", "composite", "final"]

#: What a surprise in an action state makes the executor do (``<state on_surprise="...">``,
#: docs/surprises.md): ``repredict`` (the default) updates the belief and, when the update
#: learned a model quantity, re-predicts the state with it (level-1 surprises it explains
#: are recorded as explained); ``update`` only updates the belief (before issue 10);
#: ``record`` records the surprises and leaves the belief as predicted.
SURPRISE_POLICIES: tuple[str, ...] = ("repredict", "update", "record")
DEFAULT_SURPRISE_POLICY = "repredict"


@dataclass(frozen=True)
class State:
    """One state of the abstract state machine.

    * ``action``: runs ``skill`` with ``params`` (typed, defaults filled in;
      ``hand`` is the hand role if the skill takes one);
    * ``composite``: runs the child machine ``children`` from ``initial``; its
      outcome is the ``outcome`` of the child final state it ends in;
    * ``final``: ends the enclosing machine with ``outcome``
      (``success`` or ``failure``).
    """

    id: str
    kind: StateKind
    loc: Location
    skill: str | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    param_locs: Mapping[str, Location] = field(default_factory=dict)
    transitions: tuple[Transition, ...] = ()
    outcome: str | None = None  # for final states
    initial: str | None = None  # for composite states
    children: tuple[State, ...] = ()
    description: str = ""
    #: An action state's surprise policy (one of :data:`SURPRISE_POLICIES`).
    on_surprise: str = DEFAULT_SURPRISE_POLICY

    def transition(self, outcome: str) -> Transition | None:
        for t in self.transitions:
            if t.outcome == outcome:
                return t
        return None


@dataclass(frozen=True)
class Task:
    """A loaded, validated task (``format="1"``)."""

    name: str
    file: str
    loc: Location
    scene: SceneSpec
    hands: tuple[str, ...]
    initial: str
    states: tuple[State, ...]
    success: Condition | None = None
    failure: Condition | None = None
    description: str = ""
    format: str = FORMAT_VERSION
    #: Hand roles declared ``<hand role=... arm="any"/>``: the compiler picks their arm.
    any_hands: tuple[str, ...] = ()

    def state(self, state_id: str) -> State:
        for s in self.states:
            if s.id == state_id:
                return s
        raise KeyError(state_id)

    def walk(self) -> Iterator[tuple[str, State]]:
        """Every state with its path (``"pick/grasp"`` for a child of ``pick``), depth first."""

        def rec(prefix: str, states: tuple[State, ...]) -> Iterator[tuple[str, State]]:
            for s in states:
                path = f"{prefix}/{s.id}" if prefix else s.id
                yield path, s
                yield from rec(path, s.children)

        yield from rec("", self.states)
