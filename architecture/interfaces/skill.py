"""Skill specs and what passes through a skill's ports.

* :class:`ParamSpec`: one input port, a parameter with a type, unit and default;
* :class:`SignalSpec`: one output port, a signal the skill reports with its
  comparison kind and unit;
* :class:`SkillSpec`: everything a skill declares statically, at class level;
* :class:`Params`: the typed parameters one skill run receives, built once
  from the task loader's values;
* :class:`SkillResult`: how one run ended and the signals it reported.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np

from forethought.architecture.interfaces.errors import SkillError, did_you_mean

ParamType = Literal["float", "int", "bool", "str", "object", "marker", "target", "hand", "vec3"]

#: How a signal is compared with its prediction (``world_model.compare``): each kind has
#: its tolerance model. ``recorded`` signals go into the trace and are never compared.
SignalKind = Literal["position", "tip", "force", "tactile", "width", "load", "duration",
                     "recorded"]
SIGNAL_KINDS: tuple[str, ...] = get_args(SignalKind)
#: The kind of signals that are recorded in the trace but not compared.
RECORDED: SignalKind = "recorded"

#: Parameter types whose value is a name (of a scene object or marker, or a hand role).
NAME_TYPES = ("str", "object", "marker", "target", "hand")


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class ParamSpec:
    """One parameter a skill takes.

    ``type`` names how the XML value is parsed: ``object``/``marker`` are names
    of scene entries, ``target`` is the name of either, ``hand`` is a hand
    role, ``vec3`` is three floats separated by spaces.

    ``choices`` lists every value a ``str`` parameter may take (for example a
    grasp: ``("auto", "top", "side")``); the task loader rejects any other
    value at its file, line and column, and docs list them. Empty: any string.
    """

    name: str
    type: ParamType
    unit: str = ""
    default: Any = REQUIRED
    doc: str = ""
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.choices:
            return
        if self.type != "str":
            raise ValueError(f"parameter '{self.name}': choices: expected only on type 'str', "
                             f"got type '{self.type}'")
        if not all(isinstance(c, str) and c for c in self.choices) or \
                len(set(self.choices)) != len(self.choices):
            raise ValueError(f"parameter '{self.name}': choices: expected distinct non-empty "
                             f"strings, got {self.choices!r}")
        if not self.required and self.default not in self.choices:
            raise ValueError(f"parameter '{self.name}': default: expected one of "
                             f"{', '.join(self.choices)}, got {self.default!r}")

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def choice_error(self, value: str) -> str | None:
        """Why ``value`` is not one of :attr:`choices` (with a "did you mean"), or None."""
        if not self.choices or value in self.choices:
            return None
        return (f"'{value}' is not one of its values: {', '.join(self.choices)}"
                f"{did_you_mean(value, self.choices)}")


@dataclass(frozen=True)
class SignalSpec:
    """One signal a skill reports at the end of a run (an output port).

    ``kind`` says how the signal is compared with its prediction: one of the
    comparison kinds of ``world_model.compare`` (``position``, ``tip``,
    ``force``, ``tactile``, ``width``, ``load``, ``duration``), each with its
    own tolerance, or :data:`RECORDED` for a signal that goes into the trace
    and is not compared. ``unit`` is what surprise messages print.
    """

    name: str
    kind: SignalKind
    unit: str = ""
    doc: str = ""

    def __post_init__(self) -> None:
        if self.kind not in SIGNAL_KINDS:
            raise ValueError(f"signal '{self.name}': unknown kind '{self.kind}'"
                             f"{did_you_mean(self.kind, SIGNAL_KINDS)}; expected one of "
                             f"{', '.join(SIGNAL_KINDS)}")

    @property
    def compared(self) -> bool:
        return self.kind != RECORDED


#: Signal the framework adds to every run that it stopped at the skill's timeout.
TIMED_OUT = SignalSpec("timed_out", RECORDED, "",
                       "1.0 when the framework stopped the skill at its timeout")


@dataclass(frozen=True)
class SkillSpec:
    """What a skill declares statically, at class level.

    ``params`` are its inputs, ``signals`` every signal its ``signals()`` may
    return (a signal not declared is an error); ``needs`` are embodiment
    capabilities (for example ``"arms>=1"``, ``"gripper:parallel"``,
    ``"tactile"``, ``"wrist_wrench"``); ``outcomes`` always include
    ``success`` and ``failure``; ``timeout`` is in s of simulated time.

    ``hands`` are the hand ports of a skill that uses more than one hand (in
    the style of BehaviorTree.CPP's statically declared ports), for example
    ``("giver", "taker")``: the task state names one hand role per port, in
    this order (``hands="left right"``), the compiler maps each to a distinct
    arm, and the run gets each role as a parameter of the port's name
    (``params.giver``) and its arm in ``SkillContext.arms``. A one-hand skill
    leaves ``hands`` empty and takes the ``hand`` parameter instead.
    """

    name: str
    doc: str
    params: tuple[ParamSpec, ...]
    signals: tuple[SignalSpec, ...] = ()
    needs: frozenset[str] = frozenset()
    outcomes: tuple[str, ...] = ("success", "failure")
    timeout: float = 10.0  # s of simulated time
    hands: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        if self.hands and (len(self.hands) < 2 or len(set(self.hands)) != len(self.hands)):
            raise ValueError(f"skill '{self.name}': hands: expected two or more distinct port "
                             f"names, got {self.hands!r}")
        clash = [h for h in self.hands if h in names or h == "hand"]
        if clash:
            raise ValueError(f"skill '{self.name}': hand port(s) {clash} clash with a "
                             "parameter name (or 'hand'); a hand port is not also a parameter")

    def param(self, name: str) -> ParamSpec:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    def signal(self, name: str) -> SignalSpec:
        """The declared signal ``name`` (or the framework's ``timed_out``); KeyError if none."""
        for s in (*self.signals, TIMED_OUT):
            if s.name == name:
                return s
        raise KeyError(name)


class Params:
    """The typed parameters of one skill run: ``params.duration``, ``params.offset``, ...

    Built once from the values the task loader parsed (or a test gives),
    checked against the spec: every declared parameter is an attribute,
    defaults filled in; ``float`` is a float, ``int`` an int, ``bool`` a bool,
    ``vec3`` a read-only numpy array (3,), and the name types (``str``,
    ``object``, ``marker``, ``target``, ``hand``) are strings. Nothing is
    parsed here: a value of the wrong type, a missing required parameter or
    an undeclared name raises :class:`~architecture.interfaces.errors.SkillError`
    naming the skill. Reading an undeclared attribute raises AttributeError.
    """

    __slots__ = ("_spec", "_values")

    def __init__(self, spec: SkillSpec, given: Mapping[str, Any]) -> None:
        declared = [p.name for p in spec.params] + list(spec.hands)
        for name in given:
            if name not in declared:
                raise SkillError(f"no parameter '{name}'{did_you_mean(name, declared)}; its "
                                 f"parameters are: {', '.join(declared) or 'none'}",
                                 skill=spec.name)
        values: dict[str, Any] = {}
        for p in spec.params:
            if p.name in given:
                value = given[p.name]
            elif p.required:
                raise SkillError(f"required parameter '{p.name}' is missing", skill=spec.name)
            else:
                value = p.default
            values[p.name] = _typed(spec, p, value)
        for port in spec.hands:  # each hand port: the hand role the state names for it
            role = given.get(port)
            if not isinstance(role, str):
                raise SkillError(f"hand port '{port}': expected a hand role, got {role!r}",
                                 skill=spec.name)
            values[port] = role
        object.__setattr__(self, "_spec", spec)
        object.__setattr__(self, "_values", values)

    def __getattr__(self, name: str) -> Any:
        values: dict[str, Any] = object.__getattribute__(self, "_values")
        try:
            return values[name]
        except KeyError:
            spec: SkillSpec = object.__getattribute__(self, "_spec")
            raise AttributeError(f"skill '{spec.name}' has no parameter '{name}'"
                                 f"{did_you_mean(name, values)}") from None

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("Params are read-only")

    def as_dict(self) -> dict[str, Any]:
        """Name -> typed value, in the spec's order (vec3 as arrays)."""
        return dict(self._values)

    def __repr__(self) -> str:
        inner = ", ".join(f"{k}={v!r}" for k, v in self._values.items())
        return f"Params({self._spec.name}: {inner})"


def _typed(spec: SkillSpec, p: ParamSpec, value: Any) -> Any:
    """``value`` as parameter ``p`` holds it; SkillError when it has another type."""
    def bad(expected: str) -> SkillError:
        return SkillError(f"parameter '{p.name}' ({p.type}): expected {expected}, got "
                          f"{value!r}", skill=spec.name)

    if p.type == "bool":
        if isinstance(value, bool | np.bool_):
            return bool(value)
        raise bad("true or false")
    if p.type in ("float", "int"):
        integral = isinstance(value, int | np.integer)
        if isinstance(value, bool | np.bool_) or not (integral or isinstance(value, float)):
            raise bad("a number")
        if p.type == "int":
            if not integral:
                raise bad("an integer")
            return int(value)
        return float(value)
    if p.type == "vec3":
        try:
            # Text is not parsed here: the loader has turned "x y z" into numbers.
            v = np.array(value if not isinstance(value, str) else None, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise bad("three finite numbers") from None
        if v.shape != (3,) or not all(map(math.isfinite, v)):
            raise bad("three finite numbers")
        v.setflags(write=False)
        return v
    if not isinstance(value, str):
        raise bad("a name")
    wrong = p.choice_error(value)
    if wrong is not None:
        raise SkillError(f"parameter '{p.name}': {wrong}", skill=spec.name)
    return value


@dataclass
class SkillResult:
    """How one run of a skill ended and the signals to compare with a prediction.

    ``signals`` maps a declared signal name (:attr:`SkillSpec.signals`) to a
    float or a list of floats.
    """

    outcome: str
    message: str = ""
    duration: float = 0.0  # s, simulated
    signals: dict[str, Any] = field(default_factory=dict)
