"""The skill lifecycle: a skill author writes ``step``; the framework runs it.

In the style of py_trees, the framework owns the lifecycle. A skill class
declares a static :class:`~architecture.interfaces.SkillSpec` and implements

* ``on_start(state)`` (optional): plan, given the first measured state;
* ``step(state)``: return a :class:`~architecture.interfaces.RobotCommand` to
  keep running for one more control period, or :class:`Done` to finish;
* ``on_halt()`` (optional): called when the framework stops the skill early
  (timeout, fault) so it can leave the robot in a safe command;
* ``signals()`` (optional): the skill's signals at the end, every one of them
  declared in ``spec.signals`` (:class:`~architecture.interfaces.SignalSpec`).

The skill's parameters arrive once, typed, as ``self.params``
(:class:`~architecture.interfaces.Params`: ``self.params.duration`` is a
float, ``self.params.offset`` a numpy array, defaults filled in).

:func:`run_skill` drives this loop against any
:class:`~architecture.interfaces.RobotInterface`: the belief robot when
predicting, the remote robot when acting. The same code runs on both (the
GRASP rule that the simulated robot runs the real control logic, seed 003
§3.4).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from forethought.architecture.interfaces import (
    TIMED_OUT,
    EmbodimentSpec,
    ObjectObservation,
    Params,
    RobotCommand,
    RobotInterface,
    RobotState,
    SkillResult,
    SkillSpec,
    WorldInterface,
)
from forethought.architecture.interfaces.errors import SkillError


@dataclass(frozen=True)
class Done:
    """Returned by ``Skill.step`` to finish with ``outcome`` (a name in the spec's outcomes)."""

    outcome: str
    message: str = ""


@dataclass
class SkillContext:
    """What a skill instance is given besides its parameters.

    ``arm`` is the arm the state's hand role maps to on this embodiment;
    ``kinematics`` maps arm names to :class:`skills.kinematics.ArmKinematics`.
    ``path`` is the tree path of the state, for messages. A skill of several
    hands (``SkillSpec.hands``) also gets ``arms``: each hand port's arm (the
    compiler made them distinct), and ``arm`` is its first port's;
    :meth:`for_arm` gives the context of one of them, for the one-arm pieces
    such a skill runs.
    """

    arm: str
    embodiment: EmbodimentSpec
    world: WorldInterface
    kinematics: Mapping[str, Any]
    rng: np.random.Generator
    path: str = ""
    arms: Mapping[str, str] = field(default_factory=dict)  # hand port -> arm

    @property
    def control_dt(self) -> float:
        return self.embodiment.controller.control_dt

    def arm_of(self, port: str) -> str:
        """The arm of hand port ``port``; KeyError naming the ports when it has none."""
        try:
            return self.arms[port]
        except KeyError:
            raise KeyError(f"{self.path}: no hand port '{port}' (ports: "
                           f"{', '.join(self.arms) or 'none'})") from None

    def for_arm(self, arm: str) -> SkillContext:
        """This context for a one-arm piece on ``arm`` (same world, rng and path)."""
        return replace(self, arm=arm, arms={})


class Skill:
    """Base class of every skill. Subclasses set ``spec`` and implement ``step``.

    ``params`` are the state's parameter values as the task loader typed them
    (name -> value); they become :attr:`params`, a :class:`Params` checked
    against ``spec.params`` with the defaults filled in.
    """

    spec: ClassVar[SkillSpec]
    #: A skill that watches objects while it runs (release waits for the object to come to
    #: rest) sets this; the runner then calls :meth:`see` with the robot's
    #: ``observe_objects()`` before every ``step`` (vision, noisy on the robot).
    watches_objects: ClassVar[bool] = False

    def __init__(self, params: Mapping[str, Any], ctx: SkillContext) -> None:
        try:
            self.params = Params(self.spec, params)
        except SkillError as err:
            raise err.located(path=ctx.path or None) from None
        self.ctx = ctx

    def on_start(self, state: RobotState) -> None:
        """Called once with the first measured state, before the first ``step``."""

    def step(self, state: RobotState) -> RobotCommand | Done:
        raise NotImplementedError

    def see(self, objects: Mapping[str, ObjectObservation]) -> None:
        """Called before every ``step`` with what vision sees, when :attr:`watches_objects`."""

    def on_halt(self) -> RobotCommand | None:
        """Called when the framework stops the skill early; may return a last command."""
        return None

    def signals(self) -> dict[str, Any]:
        """The skill's signals at the end: declared name -> float or list of floats."""
        return {}


StepHook = Callable[[RobotState, RobotCommand | None], None]


class SkillRunner:
    """Runs one skill instance on one robot, one control period per :meth:`tick`.

    The behaviour tree's Act leaf ticks it once per tree tick; :func:`run_skill`
    ticks it to the end (prediction). ``tick`` returns ``None`` while the skill
    runs and the :class:`~architecture.interfaces.SkillResult` when it ends
    (finished, or timed out after ``timeout`` s of simulated time, which ends
    in ``failure``). :meth:`halt` stops a running skill early.
    """

    def __init__(self, skill: Skill, robot: RobotInterface, timeout: float | None = None) -> None:
        self.skill = skill
        self.robot = robot
        self.timeout = skill.spec.timeout if timeout is None else timeout
        self.state: RobotState | None = None
        self.result: SkillResult | None = None
        self._t0 = 0.0

    def tick(self, on_step: StepHook | None = None) -> SkillResult | None:
        if self.result is not None:
            return self.result
        if self.state is None:
            self.state = self.robot.read_state()
            self._t0 = self.state.time
            self.skill.on_start(self.state)
        state = self.state
        if self.skill.watches_objects:
            self.skill.see(self.robot.observe_objects())
        out = self.skill.step(state)
        if isinstance(out, Done):
            if out.outcome not in self.skill.spec.outcomes:
                raise SkillError(f"returned outcome '{out.outcome}', expected one of "
                                 f"{list(self.skill.spec.outcomes)}", skill=self.skill.spec.name,
                                 path=self.skill.ctx.path or None)
            self.result = SkillResult(
                outcome=out.outcome,
                message=out.message,
                duration=state.time - self._t0,
                signals=self._signals(),
            )
            return self.result
        if state.time - self._t0 >= self.timeout:
            self.halt()
            self.result = SkillResult(
                outcome="failure",
                message=f"{self.skill.spec.name}: timed out after {self.timeout:.2f} s (simulated)",
                duration=self.state.time - self._t0,
                signals={**self._signals(), TIMED_OUT.name: 1.0},
            )
            return self.result
        if on_step is not None:
            on_step(state, out)
        self.state = self.robot.step(out)
        return None

    def _signals(self) -> dict[str, Any]:
        """The skill's signals; SkillError naming the skill for any its spec does not declare."""
        spec = self.skill.spec
        out = self.skill.signals()
        declared = [s.name for s in spec.signals]
        undeclared = [k for k in out if k not in declared]
        if undeclared:
            raise SkillError(f"returned undeclared signal(s) {undeclared}; declare each in "
                             f"the spec's signals=(SignalSpec(name, kind, unit, doc), ...) "
                             f"(declared: {', '.join(declared) or 'none'})", skill=spec.name,
                             path=self.skill.ctx.path or None)
        return out

    def halt(self) -> None:
        """Stop the skill early: its ``on_halt`` command (if any) is sent once."""
        last = self.skill.on_halt()
        if last is not None:
            self.state = self.robot.step(last)


def run_skill(
    skill: Skill,
    robot: RobotInterface,
    timeout: float | None = None,
    on_step: StepHook | None = None,
) -> SkillResult:
    """Run ``skill`` on ``robot`` until it finishes or ``timeout`` s of simulated time pass.

    A timeout ends in the ``failure`` outcome with a message naming the skill
    and the time; ``on_halt`` is called and its command (if any) sent. Errors
    of the robot (a lost node, a rejected command) propagate unchanged.
    """
    runner = SkillRunner(skill, robot, timeout)
    while True:
        result = runner.tick(on_step)
        if result is not None:
            return result
