"""Wiring of one episode: load, compile, start (or reach) the robot node, run, trace.

Used by ``forethought run``, ``forethought bench`` and the end-to-end tests.
In one process the simulated robot node and the executor still talk over
zenoh (one peer session that does not listen unless asked to), so a run in one
process exchanges exactly what a two-process run does.
"""

from __future__ import annotations

import platform
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from forethought.architecture.compiler import CompiledTask, compile_task
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.embodiment_info import limits_info, with_roles
from forethought.architecture.executor import Episode, EpisodeOptions, EpisodeResult, StateReport
from forethought.architecture.interfaces import (
    EmbodimentSpec,
    ObjectObservation,
    RobotCommand,
    RobotInterface,
    RobotState,
    Scenario,
)
from forethought.architecture.interfaces.errors import (
    BusError,
    Diagnostic,
    InputError,
    did_you_mean,
)
from forethought.architecture.scenario import load_scenario
from forethought.architecture.taskformat import load_task
from forethought.architecture.taskformat.model import FORMAT_VERSION, Task
from forethought.architecture.trace import TraceWriter, to_json
from forethought.statemachines import task_path

if TYPE_CHECKING:
    from forethought.architecture.bus.config import BusConfig

ROBOT_NAME = "robot"
#: How long an episode waits for the robot node's reply to one query (s; a step
#: of n periods gets n control periods more). A lockstep step takes milliseconds,
#: but on a starved shared machine one has taken over 1 s (the bus's default),
#: which faulted a healthy episode. A node that dies is noticed sooner, by its
#: liveliness token and the query's end; this bounds only a node that hangs.
REPLY_TIMEOUT = 5.0


@dataclass
class Loaded:
    task: Task
    embodiment: EmbodimentSpec
    scenario: Scenario
    compiled: CompiledTask


def load_all(
    task_ref: str,
    embodiment_ref: str,
    scenario_ref: str = "nominal",
    roles: Sequence[str] = (),
) -> Loaded:
    """Load and check everything before anything runs.

    Task, embodiment and scenario are all loaded even when one fails, so that
    one run reports every problem of its input at once (InputError). ``roles``
    are ``ROLE=ARM`` overrides of the embodiment's hand-role mapping; a role
    overridden so is kept even where the task declares it ``arm="any"``.
    ``Loaded.embodiment`` is the compiled one: its roles include the arms the
    compiler chose for ``arm="any"`` (``compiled.role_choices``).
    """
    problems: list[Diagnostic] = []

    def attempt(load: Callable[[], Any]) -> Any:
        try:
            return load()
        except InputError as err:
            problems.extend(err.diagnostics or [Diagnostic("", 0, 0, str(err))])
        except FileNotFoundError as err:
            problems.append(Diagnostic(task_ref, 0, 0, str(err)))
        return None

    task = attempt(lambda: load_task(task_path(task_ref)))
    embodiment = attempt(
        lambda: with_roles(load_embodiment(embodiment_ref), roles))
    scenario = attempt(lambda: load_scenario(scenario_ref))
    if task is not None:
        problems.extend(_unknown_roles(roles, task))
    if task is not None and scenario is not None:
        problems.extend(_scenario_objects(scenario, task, scenario_ref))
    if problems:
        raise InputError("", problems)
    keep = [item.partition("=")[0].strip() for item in roles]
    compiled = compile_task(task, embodiment, keep_roles=keep)
    return Loaded(task, compiled.embodiment, scenario, compiled)


def _unknown_roles(roles: Sequence[str], task: Task) -> list[Diagnostic]:
    """``--role ROLE=ARM`` must name a hand role of the task: a typo would run on another arm."""
    out = []
    for item in roles:
        role, sep, _ = (part.strip() for part in item.partition("="))
        if sep and role and role not in task.hands:
            out.append(Diagnostic("", 0, 0, (
                f"--role {item}: task '{task.name}' has no hand role '{role}'"
                f"{did_you_mean(role, task.hands)}; its roles: "
                f"{', '.join(task.hands) or 'none'}")))
    return out


def _scenario_objects(scenario: Scenario, task: Task, ref: str) -> list[Diagnostic]:
    """Objects a scenario perturbs or pushes must be objects of the task's scene."""
    names = [o.name for o in task.scene.objects]
    out = []
    entries = [("perturb", p.object) for p in scenario.perturbations]
    entries += [("push", p.object) for p in scenario.pushes]
    counters = {"perturb": 0, "push": 0}
    for table, obj in entries:
        k = counters[table]
        counters[table] += 1
        if obj != "*" and obj not in names:
            out.append(Diagnostic(ref, 0, 0, (
                f"{table}[{k}].object: '{obj}' is not an object of task '{task.name}'"
                f"{did_you_mean(obj, names)}; its objects: {', '.join(names) or 'none'}")))
    return out


def reality_rng(seed: int) -> np.random.Generator:
    """The generator of reality's sensor noise for an episode ``seed``.

    The first child of ``SeedSequence(seed)``, kept so that the noise of every
    seed stays what it was. Skills draw from their own generators,
    ``default_rng([seed, state_entry])`` (:mod:`architecture.executor`).
    """
    (reality,) = np.random.SeedSequence(seed).spawn(1)
    return np.random.default_rng(reality)


class TimedRobot:
    """Wraps a RobotInterface and accumulates the wall seconds spent inside it (physics)."""

    def __init__(self, robot: Any) -> None:
        self.inner = robot
        self.seconds = 0.0

    @property
    def control_dt(self) -> float:
        return float(self.inner.control_dt)

    def read_state(self) -> RobotState:
        t0 = time.perf_counter()
        try:
            return self.inner.read_state()
        finally:
            self.seconds += time.perf_counter() - t0

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState:
        t0 = time.perf_counter()
        try:
            return self.inner.step(command, n)
        finally:
            self.seconds += time.perf_counter() - t0

    def observe_objects(self) -> dict[str, ObjectObservation]:
        t0 = time.perf_counter()
        try:
            return self.inner.observe_objects()
        finally:
            self.seconds += time.perf_counter() - t0


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in ("forethought", "pybullet", "eclipse-zenoh", "py-trees", "pin", "casadi"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "unknown"
    return out


def robot_info(loaded: Loaded, seed: int) -> dict[str, Any]:
    """What the robot node tells clients about itself (its ``info`` query)."""
    return {
        "embodiment": loaded.embodiment.name,
        "control_dt": loaded.embodiment.controller.control_dt,
        "arms": [a.name for a in loaded.embodiment.arms],
        "node": "forethought-sim",
        "task": loaded.task.name,
        "scenario": loaded.scenario.name,
        "seed": seed,
        "limits": limits_info(loaded.embodiment),
    }


@contextmanager
def local_robot(
    loaded: Loaded, seed: int, listen: list[str] | None = None,
    bus_config: BusConfig | None = None,
) -> Iterator[tuple[Any, RobotInterface, TimedRobot]]:
    """Start the simulated robot node in this process and yield (bus, remote robot, timer).

    The node and its driver share a bus that listens nowhere, so nothing outside
    this process can reach the robot. With ``listen``, a second bus listening
    there is the watch feed: the yielded bus, for the episode's events, and the
    node's telemetry go out on it; the robot's keys are not served on it.
    ``bus_config`` (authentication, TLS, access control) applies to that bus.
    """
    from forethought.architecture.bus import Bus, RemoteRobot
    from forethought.architecture.bus.server import RobotNode
    from forethought.simulator.reality import build_reality

    with ExitStack() as stack:
        world = build_reality(loaded.embodiment, loaded.task.scene, loaded.scenario,
                              reality_rng(seed))
        stack.callback(world.close)
        timed = TimedRobot(world)
        bus = Bus()
        stack.callback(bus.close)
        feed = bus
        if listen:
            feed = Bus(listen=listen, config=bus_config)
            stack.callback(feed.close)
        node = RobotNode(bus, timed, name=ROBOT_NAME, info=robot_info(loaded, seed), feed=feed)
        node.start()
        stack.callback(node.stop)
        robot = RemoteRobot(bus, robot=ROBOT_NAME, timeout=REPLY_TIMEOUT)
        # However the episode ends (a fault, Ctrl-C, SIGTERM), the robot is released and
        # the node holds it, before the node stops.
        stack.callback(robot.close)
        yield feed, robot, timed


@contextmanager
def remote_robot(
    loaded: Loaded, seed: int, connect: list[str], listen: list[str] | None = None,
    wait: float = 5.0, bus_config: BusConfig | None = None,
) -> Iterator[tuple[Any, Any]]:
    """Connect to a robot node in another process; yield (bus, remote robot).

    The node must serve the same task scene, scenario, seed and embodiment as
    this run, and must not have run an episode yet (its clock reads 0): a
    mismatch is an InputError naming each difference. The remote robot claims
    the node (no other session can command it meanwhile) and releases it when
    the context ends, however it ends; the node then holds the robot.
    """
    from forethought.architecture.bus import Bus, RemoteRobot

    with Bus(listen=listen or [], connect=connect, config=bus_config) as bus:
        # Claimed only once the node is known to serve this episode: a refused node is
        # left exactly as it was.
        robot = RemoteRobot(bus, robot=ROBOT_NAME, timeout=REPLY_TIMEOUT, wait=wait,
                            claim=False)
        try:
            _check_node(robot, loaded, seed, connect)
            yield bus, robot
        finally:
            robot.close()


def _check_node(robot: Any, loaded: Loaded, seed: int, connect: list[str]) -> None:
    """Claim the node if it serves this run's episode, fresh (clock 0); else InputError."""
    expected = robot_info(loaded, seed)
    problems = [
        Diagnostic("", 0, 0, f"--connect {', '.join(connect)}: the robot node serves "
                             f"{key} {robot.info.get(key)!r}, this run expects {want!r}")
        for key, want in expected.items()
        if key in ("embodiment", "task", "scenario", "seed") and robot.info.get(key) != want
    ]
    if problems:
        raise InputError("", problems)
    robot.claim()
    clock = robot.read_state().time
    if clock > 0.0:
        problems.append(Diagnostic("", 0, 0, (
            f"--connect {', '.join(connect)}: the robot node has already run for "
            f"{clock:.2f} s of simulated time; start a fresh 'forethought sim' for each "
            "episode")))
    if problems:
        raise InputError("", problems)


def history_since(request: Any, where: str) -> int:
    """The first event a history query asks for: ``None`` (all) or ``{"since": k}``, k >= 0.

    Events are numbered from 0 in the order they were published, as the
    trace's ``seq``; a watcher that has seen events up to ``k - 1`` asks for
    ``since`` k. BusError (naming ``where`` and the field) for anything else.
    """
    if request is None:
        return 0
    if not isinstance(request, dict) or set(request) != {"since"}:
        raise BusError(f"{where}: request: expected none or {{\"since\": int >= 0}}, "
                       f"got {str(request)[:80]}")
    since = request["since"]
    if isinstance(since, bool) or not isinstance(since, int) or since < 0:
        raise BusError(f"{where}: request.since: expected an integer >= 0 (the first event's "
                       f"seq), got {since!r}")
    return since


def _open_trace(path: Path) -> TraceWriter:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return TraceWriter(path)
    except OSError as err:
        raise InputError(f"--trace {path}: cannot write the trace: {err.strerror or err}") from None


def run_episode(
    loaded: Loaded,
    robot: RobotInterface,
    *,
    seed: int = 0,
    predict: bool = True,
    real_time: bool = False,
    trace_path: Path | None = None,
    bus: Any = None,
    on_state: Callable[[StateReport], None] | None = None,
    max_state_entries: int = EpisodeOptions.max_state_entries,
    samples: bool = True,
    stop_requested: Callable[[], str | None] | None = None,
) -> EpisodeResult:
    """Run one episode of ``loaded`` against ``robot``; write its trace; publish its events.

    Events go to the trace file (if any) and, when ``bus`` is given, to
    ``forethought/episode/{episode_id}/events``; the id (task name plus a
    random suffix) is also in the trace as ``wall_episode``. While the
    episode runs, ``forethought/episode/{episode_id}/history`` answers a
    watcher that joins late with the events so far (:func:`history_since`). ``samples=False``
    leaves out the ``samples`` events (the time series of each state, docs/trace.md).
    """
    from forethought.architecture.bus import keys
    from forethought.skills.kinematics import kinematics_for
    from forethought.world_model import BeliefWorld

    episode_id = f"{loaded.task.name}-{uuid.uuid4().hex[:8]}"
    events_key = keys.episode_events(episode_id)
    history: list[dict[str, Any]] = []  # with a bus: every event so far, for late joiners

    with ExitStack() as stack:
        writer = stack.enter_context(_open_trace(trace_path)) if trace_path is not None else None

        def sink(event: str, **fields: Any) -> None:
            record = writer.write(event, **fields) if writer is not None else \
                {"event": event, **to_json(fields)}
            if bus is not None:
                history.append(record)  # before it is published: a live event is in it
                bus.publish(events_key, record)

        if bus is not None:
            history_key = keys.episode_history(episode_id)
            service = bus.serve(history_key, lambda request: history[
                history_since(request, history_key):])  # a slice: atomic against appends
            stack.callback(bus.release, service)

        belief = BeliefWorld(loaded.embodiment, loaded.task.scene)
        stack.callback(belief.close)
        sink(
            "episode_start",
            format=FORMAT_VERSION,
            task=loaded.task.name,
            task_file=Path(loaded.task.file).name,
            embodiment=loaded.embodiment.name,
            roles=dict(loaded.embodiment.roles),
            # Only when the task declares a role arm="any": nominal traces stay as they were.
            **({"role_choices": {c.role: {"arm": c.arm, "reason": c.reason}
                                 for c in loaded.compiled.role_choices}}
               if loaded.compiled.role_choices else {}),
            scenario=loaded.scenario.name,
            seed=seed,
            predict=predict,
            versions=versions(),
            wall_clock=time.time(),
            wall_episode=episode_id,
        )
        episode = Episode(
            loaded.compiled,
            robot,
            belief,
            kinematics_for(loaded.embodiment),
            sink=sink,
            options=EpisodeOptions(seed=seed, predict=predict, real_time=real_time,
                                   max_state_entries=max_state_entries, samples=samples,
                                   stop_requested=stop_requested),
            on_state=on_state,
        )
        return episode.run()
