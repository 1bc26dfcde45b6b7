"""The executor: one predict-act-perceive episode of a compiled task.

For every action state the tree's leaves call this runtime:

* **enter**: read the robot, put the belief robot where the real one is;
* **predict**: run the skill to completion in the belief world (fork, run,
  restore, :meth:`world_model.BeliefWorld.predict`); a predicted outcome other
  than ``success`` that the state has a transition for skips the action, so
  the robot learns why an action fails before it tries it (seed 003 §3.4);
* **act**: run the same skill code on the robot, one control period per tick;
* **perceive**: measure the same signals, compare them with the prediction
  (surprises, seed 003 fig. 3.1) and update the belief.

Everything is written to the trace and published on the bus as it happens.
A task that keeps entering states without ending (more than
``max_state_entries``) is stuck in a loop: the episode ends as a *task
failure*, not a fault, with ``EpisodeResult.failure`` (and ``failure`` in the
``episode_end`` event) naming the states that repeated (:func:`describe_loop`).
A fault (lost robot, rejected command, budget exceeded, a skill that breaks)
ends the episode with a recorded ``fault``; the trace keeps everything up to
that point. Whatever escapes a state is located there as a
:class:`~architecture.interfaces.errors.RuntimeFault` (its ``path``, ``state``,
``skill`` and ``cause``): ``EpisodeResult.error`` is that fault, and the
``episode_end`` event records it as ``fault`` (one line,
:meth:`~architecture.interfaces.errors.RuntimeFault.describe`) and, only when
there is one, as ``fault_type``, ``fault_path``, ``fault_state``,
``fault_skill`` and ``fault_cause``.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from py_trees.common import Status

from forethought.architecture.compiler import CompiledState, CompiledTask, Traversal
from forethought.architecture.interfaces import RobotInterface, SkillResult, Surprise
from forethought.architecture.interfaces.errors import ForethoughtError, RuntimeFault, SkillError
from forethought.architecture.samples import SAMPLES_EVENT, RecordingRobot
from forethought.skills import registry
from forethought.skills.base import Skill, SkillContext, SkillRunner, run_skill
from forethought.world_model import (
    BeliefWorld,
    Prediction,
    Tolerances,
    collect_signals,
    compare,
    evaluate,
    update_belief,
    view_from_signals,
)

EventSink = Callable[..., None]  # sink(event_name, **fields)

#: The state name of what is perceived before the first state runs.
START = "(start)"
#: The surprise policies (``State.on_surprise``) that re-predict a surprising state.
REPREDICTING = frozenset({"repredict"})
#: The belief's fields a belief update learns (a model change worth re-predicting for);
#: positions and visibility are re-observed, not learned.
LEARNED_FIELDS = frozenset({"mass", "size", "friction"})


def learned_from(updates: list[dict[str, Any]]) -> set[str]:
    """The channels belief-update events learned a model quantity from (:data:`LEARNED_FIELDS`).

    Empty when nothing was learned (positions are re-observed, not learned). An
    estimate from several channels names them joined by commas (the wrist forces of
    two arms); each is returned.
    """
    return {part for u in updates if u.get("field") in LEARNED_FIELDS
            for part in str(u["reason"]).split(",")}


@dataclass
class EpisodeOptions:
    seed: int = 0
    predict: bool = True
    skip_predicted_failures: bool = True
    max_sim_time: float = 240.0  # s of simulated time for the whole episode
    max_state_entries: int = 100
    real_time: bool = False  # pace acting to the wall clock instead of running ahead
    samples: bool = True  # a 'samples' event per state and phase (architecture.samples)
    #: Polled after every tick: the name of a signal that asked the episode to stop, or None.
    #: A signal handler's KeyboardInterrupt can be lost (raised inside a callback that a
    #: library calls and whose exceptions it swallows); this flag is not.
    stop_requested: Callable[[], str | None] | None = None


@dataclass
class StateReport:
    path: str
    skill: str
    predicted: str | None
    actual: str
    skipped: bool
    surprises: list[Surprise]
    sim_duration: float
    message: str = ""
    #: Level-1 differences the state's re-prediction explained (not surprises, docs/surprises.md).
    explained: list[Surprise] = field(default_factory=list)


@dataclass
class EpisodeResult:
    success: bool
    outcome: str | None
    sim_time: float
    wall_time: float
    states: list[StateReport] = field(default_factory=list)
    conditions: dict[str, bool] = field(default_factory=dict)
    fault: str | None = None  # the fault in one line (RuntimeFault.describe)
    timings: dict[str, float] = field(default_factory=dict)
    error: RuntimeFault | None = None  # the fault itself: its path, state, skill and cause
    failure: str | None = None  # why the task failed without reaching a final state (a loop)

    @property
    def surprises(self) -> list[Surprise]:
        return [s for r in self.states for s in r.surprises]


class TaskStuck(Exception):
    """The task entered more states than its budget allows: it loops without progress."""


def describe_loop(history: list[str]) -> tuple[list[str], int]:
    """The states a looping task repeated, in the order it ran them, and how often.

    The loop is the shortest sequence ``L`` of state paths with which
    ``history`` ends at least twice in a row (``history[-2p:] == L + L``);
    its count is how many times ``L`` repeats at the end. When the end of
    ``history`` is not periodic (a loop through varying branches), the loop
    is every state entered at least twice in the second half of ``history``,
    counted there.

    Parameters
    ----------
    history : list of str
        The paths of the states entered, in order (composites and finals too).

    Returns
    -------
    loop : list of str
        The repeated paths, starting with the one of them entered first.
    count : int
        How many times the loop ran (at least 2 when it was found).
    """
    n = len(history)
    for p in range(1, n // 2 + 1):
        if history[-p:] == history[-2 * p:-p]:
            loop = history[-p:]
            count = 2
            while n >= (count + 1) * p and history[n - (count + 1) * p:n - count * p] == loop:
                count += 1
            first = min(range(p), key=lambda i: history.index(loop[i]))
            return loop[first:] + loop[:first], count
    tail = history[n // 2:]
    repeated = [s for s in dict.fromkeys(tail) if tail.count(s) >= 2]
    return repeated, min((tail.count(s) for s in repeated), default=0)


class Episode:
    """Implements :class:`architecture.compiler.StateRuntime` for one episode."""

    def __init__(
        self,
        compiled: CompiledTask,
        robot: RobotInterface,
        belief: BeliefWorld,
        kinematics: Mapping[str, Any],
        *,
        sink: EventSink,
        options: EpisodeOptions | None = None,
        on_state: Callable[[StateReport], None] | None = None,
    ) -> None:
        self.compiled = compiled
        self.embodiment = compiled.embodiment
        self.robot = robot
        self.belief = belief
        self.kinematics = kinematics
        self.sink = sink
        self.options = options or EpisodeOptions()
        self.on_state = on_state
        self.tolerances = Tolerances.from_embodiment(self.embodiment)
        self.reports: list[StateReport] = []
        self.timings = {"predict": 0.0, "act": 0.0, "perceive": 0.0}
        self._entries = 0
        self._t_start = 0.0
        self._last_time = 0.0
        self._wall_start = 0.0
        self._path = ""  # the state entered last, and its skill: where a fault is located
        self._implementation: str | None = None
        self._pred: Prediction | None = None
        self._runner: SkillRunner | None = None
        self._recorder: RecordingRobot | None = None  # the acting robot, until its samples go out
        self._result: SkillResult | None = None
        self._skip = False
        self._last_signals: dict[str, Any] = {}
        self._arms = [a.name for a in self.embodiment.arms]
        self._history: list[str] = []  # paths of the states entered, for naming a loop

    # ---------------------------------------------------------------- helpers

    def _skill(self, cs: CompiledState) -> Skill:
        cls = registry.get(cs.implementation)
        arm = cs.arm or self._arms[0]
        # The same generator seed for prediction and action: the same plan both times.
        rng = np.random.default_rng([self.options.seed, self._entries])
        ctx = SkillContext(
            arm=arm,
            embodiment=self.embodiment,
            world=self.belief,
            kinematics=self.kinematics,
            rng=rng,
            path=cs.path,
            arms=dict(cs.hand_arms),
        )
        return cls(dict(cs.state.params), ctx)

    def _state_arms(self, cs: CompiledState) -> list[str]:
        """The arms a state's skill uses (both of a two-hand skill), for prediction and signals."""
        return list(cs.arms) or [self._arms[0]]

    def _clock(self, sim_time: float, path: str, skill: str | None = None) -> None:
        """Record the robot's time, enforce the episode budget, pace in real-time mode."""
        self._last_time = sim_time
        if sim_time - self._t_start > self.options.max_sim_time:
            raise RuntimeFault(
                f"episode exceeded its budget of {self.options.max_sim_time:.0f} s "
                "of simulated time", path=path, skill=skill
            )
        if self.options.real_time:
            # Pace the robot's clock to the wall clock (for a real robot, or to watch).
            ahead = (sim_time - self._t_start) - (time.perf_counter() - self._wall_start)
            if ahead > 0:
                time.sleep(ahead)

    @contextlib.contextmanager
    def _skill_code(self, cs: CompiledState) -> Iterator[None]:
        """Locate what escapes a run of ``cs``'s skill at its state and skill.

        A fault is located in place; another error of ours (a :class:`BusError`:
        the robot's, not the skill's) is wrapped in a :class:`RuntimeFault`; any
        other exception is the skill's own, wrapped in a :class:`SkillError`.
        """
        try:
            yield
        except RuntimeFault as err:
            err.located(path=cs.path, skill=cs.implementation)
            raise
        except ForethoughtError as err:
            raise RuntimeFault.wrap(err, path=cs.path, skill=cs.implementation) from err
        except Exception as err:
            raise SkillError.wrap(err, path=cs.path, skill=cs.implementation) from err

    def _samples(self, cs: CompiledState, phase: str, recorder: RecordingRobot | None) -> None:
        """Write what ``recorder`` kept as the ``samples`` event of ``cs`` (once)."""
        if recorder is None:
            return  # samples are off, or already written
        if phase == "acted":
            self._recorder = None  # a halt after perceive must not write them twice
        self.sink(SAMPLES_EVENT, **recorder.samples(cs.path, phase, self._state_arms(cs)).fields())

    # ---------------------------------------------------------------- runtime

    def enter(self, path: str, kind: str, cs: CompiledState | None) -> None:
        self._entries += 1
        self._path = path
        self._implementation = cs.implementation if cs is not None else None
        self._history.append(path)
        if self._entries > self.options.max_state_entries:
            loop, count = describe_loop(self._history)
            raise TaskStuck(
                f"stuck in a loop: more than {self.options.max_state_entries} states entered "
                f"without reaching a final state; the states {' -> '.join(loop)} repeated "
                f"({count} times); bound the transition that closes the loop "
                "(<on ... max=\"3\" exhausted=\"...\"/>) or give it a way out"
            )
        state = self.robot.read_state()
        self._clock(state.time, path)
        fields: dict[str, Any] = {"path": path, "kind": kind, "sim_time": state.time}
        if cs is not None:
            fields.update(skill=cs.state.skill, implementation=cs.implementation, arm=cs.arm,
                          params=dict(cs.state.params))
            if cs.hand_arms:  # a two-hand state: every port's arm (one-hand traces unchanged)
                fields["arms"] = dict(cs.hand_arms)
            self.belief.sync_robot(state)
        self.sink("state_enter", **fields)

    def predict(self, cs: CompiledState) -> None:
        self._pred = None
        if not self.options.predict:
            return
        t0 = time.perf_counter()
        recorders: list[RecordingRobot] = []

        def run(robot: RobotInterface) -> SkillResult:
            if not self.options.samples:
                return run_skill(skill, robot)
            recorders.append(RecordingRobot(robot))
            return run_skill(skill, recorders[-1])

        with self._skill_code(cs):
            skill = self._skill(cs)
            pred = self.belief.predict(run, arms=self._state_arms(cs),
                                       keep_start=cs.state.on_surprise in REPREDICTING)
        wall = time.perf_counter() - t0
        self.timings["predict"] += wall
        self._pred = pred
        self.sink(
            "prediction",
            path=cs.path,
            outcome=pred.result.outcome,
            message=pred.result.message,
            duration=pred.result.duration,
            signals=pred.signals,
            wall_seconds=wall,
        )
        if recorders:
            self._samples(cs, "predicted", recorders[-1])

    def act_start(self, cs: CompiledState) -> None:
        self._result = None
        self._runner = None
        self._recorder = None
        pred = self._pred
        self._skip = bool(
            pred is not None
            and self.options.skip_predicted_failures
            and pred.result.outcome != "success"
            and cs.state.transition(pred.result.outcome) is not None
        )
        if not self._skip:
            with self._skill_code(cs):
                self._recorder = RecordingRobot(self.robot) if self.options.samples else None
                robot = self.robot if self._recorder is None else self._recorder
                self._runner = SkillRunner(self._skill(cs), robot)

    def act_tick(self, cs: CompiledState) -> bool:
        if self._skip:
            return True
        assert self._runner is not None
        t0 = time.perf_counter()
        with self._skill_code(cs):
            result = self._runner.tick()
        self.timings["act"] += time.perf_counter() - t0
        if result is None:
            state = self._runner.state
            if state is not None:
                self._clock(state.time, cs.path, cs.implementation)
            return False
        self._result = result
        return True

    def act_halt(self, cs: CompiledState) -> None:
        if self._runner is not None and self._runner.result is None:
            with self._skill_code(cs):
                self._runner.halt()
            # What the arm did until it was stopped: the record of a halted state too.
            self._samples(cs, "acted", self._recorder)

    def perceive(self, cs: CompiledState) -> str:
        t0 = time.perf_counter()
        pred = self._pred
        if self._skip:
            assert pred is not None
            outcome = pred.result.outcome
            self.belief.discard(pred)
            report = StateReport(cs.path, cs.implementation, outcome, outcome, True, [], 0.0,
                                 f"skipped: predicted {outcome}: {pred.result.message}")
            self.sink("outcome", path=cs.path, outcome=outcome, skipped=True,
                      message=report.message)
        else:
            result = self._result
            assert result is not None
            observed = collect_signals(self.robot, result, self._state_arms(cs))
            self._last_signals = observed
            surprises: list[Surprise] = []
            if pred is not None:
                surprises = compare(cs.path, pred.signals, observed, self.tolerances,
                                    beliefs=self.belief, signals=cs.spec.signals)
                if any(s.level >= 3 for s in surprises):
                    # The belief's bodies may change (an object added): no snapshot may be held.
                    self.belief.release(pred)
                self.belief.adopt(pred)
            self.sink("outcome", path=cs.path, outcome=result.outcome, skipped=False,
                      message=result.message, duration=result.duration, signals=observed)
            self._samples(cs, "acted", self._recorder)
            policy = cs.state.on_surprise
            updates: list[dict[str, Any]] = []
            if policy != "record":
                updates = update_belief(self.belief, observed, surprises,
                                        signals=cs.spec.signals)
            explained: list[Surprise] = []
            if pred is not None:
                try:
                    reasons = learned_from(updates)
                    if pred.start_state is not None and reasons and any(
                            s.level == 1 and s.channel not in reasons for s in surprises):
                        surprises, explained = self._explain(cs, pred, observed, surprises,
                                                             reasons, updates)
                finally:
                    self.belief.release(pred)
            for s in surprises:
                self.sink("surprise", **s.as_dict())
            for u in updates:
                self.sink("belief_update", path=cs.path, **u)
            for s in explained:
                self.sink("explained", **s.as_dict())
            outcome = result.outcome
            report = StateReport(cs.path, cs.implementation,
                                 pred.result.outcome if pred else None, outcome, False,
                                 surprises, result.duration, result.message, explained)
        self.reports.append(report)
        if self.on_state is not None:
            self.on_state(report)
        self.timings["perceive"] += time.perf_counter() - t0
        return outcome

    def _explain(self, cs: CompiledState, pred: Prediction, observed: Mapping[str, Any],
                 surprises: list[Surprise], reasons: set[str], updates: list[dict[str, Any]]
                 ) -> tuple[list[Surprise], list[Surprise]]:
        """Re-predict ``cs`` with what the belief learned: which surprises does it explain?

        Level 1 of the policy (docs/surprises.md): the state is run again in
        the belief from where it started, with the learned quantities (a mass,
        a size), and its observed signals compared with that re-prediction. A
        level-1 surprise on a channel the re-prediction now matches is a
        consequence of what was learned, not news: it is recorded as an
        ``explained`` event, not a surprise. The surprises the learning was
        made from (``reasons``, the learning updates' channels) stay surprises,
        as do levels 2 and 3. Returns (surprises, explained).
        """
        t0 = time.perf_counter()
        with self._skill_code(cs):
            skill = self._skill(cs)
            again = self.belief.repredict(pred, lambda robot: run_skill(skill, robot))
        still = {s.channel for s in compare(cs.path, again.signals, observed, self.tolerances,
                                            beliefs=self.belief, signals=cs.spec.signals)}
        kept = [s for s in surprises
                if s.level != 1 or s.channel in still or s.channel in reasons]
        explained = [s for s in surprises if s not in kept]
        wall = time.perf_counter() - t0
        self.timings["predict"] += wall
        self.sink("reprediction", path=cs.path, outcome=again.result.outcome,
                  message=again.result.message, signals=again.signals, wall_seconds=wall,
                  learned=sorted({f"{u['object']}.{u['field']}" for u in updates
                                  if u["field"] in LEARNED_FIELDS}),
                  explained=[s.channel for s in explained])
        return kept, explained

    def exit(self, path: str, outcome: str, target: str | None,
             bound: Traversal | None = None) -> None:
        # A bounded transition adds its count: the traces of unbounded ones stay as they were.
        extra: dict[str, Any] = {} if bound is None else {
            "count": bound.count, "max": bound.max, "exhausted": bound.exhausted}
        self.sink("state_exit", path=path, outcome=outcome, next=target, **extra)

    # ---------------------------------------------------------------- loop

    def run(self) -> EpisodeResult:
        """Tick the tree until the task ends or a fault stops it."""
        wall0 = self._wall_start = time.perf_counter()
        self._t_start = self._last_time = self.robot.read_state().time
        self.compiled.bind(self)
        root = self.compiled.root
        error: RuntimeFault | None = None
        ticks = 0
        conditions: dict[str, bool] = {}
        failure: str | None = None
        self._path = START  # until the first state is entered
        try:
            self._first_look()
            stop_requested = self.options.stop_requested
            while True:
                root.tick_once()
                ticks += 1
                if stop_requested is not None and (signal_name := stop_requested()):
                    raise KeyboardInterrupt(signal_name)
                if root.status != Status.RUNNING:
                    break
            self._last_time = self.robot.read_state().time
            conditions = self._final_conditions()
        except TaskStuck as stuck:  # a task failure: the task's own doing, not a fault
            failure = str(stuck)
            with contextlib.suppress(Exception):
                root.stop(Status.INVALID)
        except Exception as err:  # every fault ends the episode with a record of it
            # Located at the state entered last, unless it already names its own.
            error = RuntimeFault.wrap(err, path=self._path, skill=self._implementation)
            # Halt a running skill (its last command), unless the robot is gone.
            with contextlib.suppress(Exception):
                root.stop(Status.INVALID)
        except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM (the CLI raises it for that)
            # A fault like any other: the running skill halted, the trace ended properly.
            signal_name = str(err) or "SIGINT"
            error = RuntimeFault(f"interrupted by {signal_name}: the episode was stopped",
                                 path=self._path, skill=self._implementation, cause=err)
            with contextlib.suppress(Exception):
                root.stop(Status.INVALID)
        outcome = self.compiled.outcome()
        sim_time = self._last_time - self._t_start
        fault = error.describe() if error is not None else None
        success = (fault is None and failure is None and outcome == "success"
                   and all(conditions.values()))
        wall = time.perf_counter() - wall0
        timings = dict(self.timings, ticks=float(ticks), wall=wall)
        # The fault's attributes only when there is one: nominal traces stay as they were.
        self.sink("episode_end", success=success, outcome=outcome, sim_time=sim_time,
                  fault=fault, conditions=conditions, wall_time=wall,
                  **(fault_fields(error) if error is not None else {}),
                  **({"failure": failure} if failure is not None else {}))
        return EpisodeResult(success, outcome, sim_time, wall, self.reports, conditions, fault,
                             timings, error, failure)

    def _first_look(self) -> None:
        """Perceive the scene once before the first state: the task's scene is only a prior.

        Surprises here carry the state name ``(start)``; the belief is updated
        from them before anything is predicted (or, with prediction off, acted).
        """
        believed = self.belief.signals(self._arms)
        observed = collect_signals(self.robot, None, self._arms)
        surprises = compare(START, believed, observed, self.tolerances, beliefs=self.belief)
        for s in surprises:
            self.sink("surprise", **s.as_dict())
        for u in update_belief(self.belief, observed, surprises):
            self.sink("belief_update", path=START, **u)
        if surprises:
            report = StateReport(START, "perceive", None, "observed", False, surprises, 0.0,
                                 "first look at the scene")
            self.reports.append(report)
            if self.on_state is not None:
                self.on_state(report)

    def _final_conditions(self) -> dict[str, bool]:
        task = self.compiled.task
        result: dict[str, bool] = {}
        if task.success is None and task.failure is None:
            return result
        signals = collect_signals(self.robot, SkillResult("success"), self._arms)
        view = view_from_signals(signals, self.embodiment, self.embodiment.roles, self.belief)
        if task.success is not None:
            result["success"] = evaluate(task.success, view)
        if task.failure is not None:
            result["not failure"] = not evaluate(task.failure, view)
        return result


def fault_fields(error: RuntimeFault) -> dict[str, str | None]:
    """What ``episode_end`` records of a fault besides its line: type, place and cause."""
    return {
        "fault_type": type(error).__name__,
        "fault_path": error.path,
        "fault_state": error.state,
        "fault_skill": error.skill,
        "fault_cause": type(error.cause).__name__ if error.cause is not None else None,
    }
