"""The ``forethought`` command line.

Exit codes: 0 the task succeeded (or the input is valid), 1 the task failed,
2 invalid input (every problem printed, one a line, with its location),
3 a runtime fault (lost robot node, rejected command, budget exceeded).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from forethought.architecture.interfaces.errors import (
    BusError,
    ForethoughtError,
    InputError,
    RuntimeFault,
)

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_FAULT = 0, 1, 2, 3
#: The reader of our output went away (``forethought compile ... | head``): end quietly
#: with the status of a program that SIGPIPE ended, as other command-line tools do.
EXIT_BROKEN_PIPE = 128 + 13

ROLE_HELP = "map a task's hand role to another arm of the embodiment, e.g. primary=right"


def _version() -> str:
    import forethought

    return forethought.__version__


def _err(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _print_input_error(err: InputError) -> None:
    if err.diagnostics:
        for d in err.diagnostics:
            _err(str(d))
    else:
        _err(str(err))


# --------------------------------------------------------------------------- commands


def _task_file(arg: str) -> Path:
    """A task argument as a file: the path itself, or a shipped task of that name.

    Raises :class:`InputError` (naming the shipped tasks and the closest one) for
    a name that is neither; an existing path that cannot be read as a task (a
    directory, a FIFO) is left to the loader, which reports it at its location.
    """
    path = Path(arg)
    if path.exists():
        return path
    from forethought.statemachines import task_path

    try:
        return task_path(arg)
    except FileNotFoundError as err:
        raise InputError(f"{arg}: error: {err}") from None


def cmd_validate(args: argparse.Namespace) -> int:
    from forethought.architecture.taskformat import validate_files

    files: list[Path] = []
    missing: list[str] = []
    for f in args.files:
        try:
            files.append(_task_file(f))
        except InputError as err:
            missing.append(str(err))
    problems = [*missing, *validate_files(files)]
    for d in problems:
        _err(str(d))
    if problems:
        return EXIT_INPUT
    if args.embodiment:
        return _validate_on(args)
    print(f"{len(args.files)} file(s) valid")
    return EXIT_OK


def _validate_on(args: argparse.Namespace) -> int:
    """Compile each (valid) file for ``--embodiment``; print its choices and reach warnings."""
    from forethought.architecture.runner import load_all

    problems: list[Any] = []
    for f in args.files:
        try:
            loaded = load_all(f, args.embodiment, roles=args.role)
        except InputError as err:
            problems.extend(err.diagnostics or [str(err)])
            continue
        _report_compiled(loaded.compiled)
    for d in problems:
        _err(str(d))
    if problems:
        return EXIT_INPUT
    print(f"{len(args.files)} file(s) valid for embodiment '{args.embodiment}'")
    return EXIT_OK


def _report_compiled(compiled: Any, choices_to_stderr: bool = False) -> None:
    """The arms chosen for roles declared arm="any" (stdout) and reach warnings (stderr).

    ``choices_to_stderr``: when stdout carries a document (DOT, XML) that tools read.
    """
    from forethought.architecture.compiler import reachability_warnings

    for c in compiled.role_choices:
        line = f"role {c.role} -> {c.arm} (arm=\"any\": {c.reason})"
        if choices_to_stderr:
            _err(line)
        else:
            print(line, flush=True)
    for d in reachability_warnings(compiled):
        _err(str(d))


def cmd_compile(args: argparse.Namespace) -> int:
    from forethought.architecture.runner import load_all

    loaded = load_all(args.task, args.embodiment, roles=args.role)
    _report_compiled(loaded.compiled, choices_to_stderr=args.format != "ascii")
    from forethought.architecture.tree_export import render

    print(render(loaded.compiled, args.format), end="" if args.format != "ascii" else "\n")
    return EXIT_OK


def cmd_tasks(args: argparse.Namespace) -> int:
    """The shipped tasks: name, file and description."""
    from forethought.architecture.taskformat import load_task
    from forethought.statemachines import shipped_tasks

    for name, path in shipped_tasks().items():
        print(f"{name:<20} {path}")
        _print_wrapped(load_task(path).description)
    return EXIT_OK


def _print_wrapped(text: str, indent: int = 21) -> None:
    import textwrap

    words = " ".join(text.split())
    if words:
        print(textwrap.fill(words, width=100, initial_indent=" " * indent,
                            subsequent_indent=" " * indent))


def cmd_scenarios(args: argparse.Namespace) -> int:
    """The shipped scenarios: name, file and description."""
    from forethought.architecture.scenario import load_scenario, shipped_scenarios

    for name, path in shipped_scenarios().items():
        print(f"{name:<20} {path}")
        _print_wrapped(load_scenario(path).description)
    return EXIT_OK


def cmd_embodiments(args: argparse.Namespace) -> int:
    from forethought.architecture.embodiment import load_embodiment, shipped_embodiments
    from forethought.architecture.embodiment_info import embodiment_summary

    for _name, path in sorted(shipped_embodiments().items()):
        print(embodiment_summary(load_embodiment(path)))
        print()
    return EXIT_OK


def _format_surprise(s: Any) -> str:
    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.3g}"
        if isinstance(v, list | tuple):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return str(v)

    return (f"L{s.level} {s.channel}: expected {fmt(s.expected)}, observed {fmt(s.observed)} "
            f"(|d|={s.magnitude:.3g} > {s.tolerance:.3g})")


def _state_printer(quiet: bool) -> Any:
    if quiet:
        return None
    print(f"  {'state':<22} {'skill':<13} {'predicted':<10} {'actual':<9} {'sim s':>6}  surprises")

    def show(r: Any) -> None:
        pred = r.predicted or "-"
        act = "skipped" if r.skipped else r.actual
        if r.skipped:
            pred = f"{r.predicted}"
        sur = "-" if not r.surprises else _format_surprise(r.surprises[0])
        print(f"  {r.path:<22} {r.skill:<13} {pred:<10} {act:<9} {r.sim_duration:6.2f}  {sur}",
              flush=True)
        for s in r.surprises[1:]:
            print(f"  {'':<22} {'':<13} {'':<10} {'':<9} {'':>6}  {_format_surprise(s)}")
        if r.skipped:
            print(f"  {'':<22} -> {r.message}")

    return show


def _summary(result: Any, trace: Path | None, out: Any = None) -> None:
    out = out or sys.stdout
    rtf = result.sim_time / result.wall_time if result.wall_time > 0 else 0.0
    verdict = "SUCCESS" if result.success else ("FAULT" if result.fault else "FAILED")
    print(f"result: {verdict} (final outcome: {result.outcome}); "
          f"{result.sim_time:.2f} s simulated in {result.wall_time:.2f} s wall "
          f"({rtf:.1f}x real time); {len(result.surprises)} surprise(s)", file=out)
    if result.conditions:
        conds = ", ".join(f"{k}: {'yes' if v else 'NO'}" for k, v in result.conditions.items())
        print(f"conditions: {conds}", file=out)
    if result.fault:
        print(f"fault: {result.fault}", file=out)
    if getattr(result, "failure", None):
        print(f"failure: {result.failure}", file=out)
    if trace is not None:
        print(f"trace: {trace}", file=out)


def _default_trace(task: str, embodiment: str, scenario: str, seed: int) -> Path:
    stem = "-".join(Path(x).stem for x in (task, embodiment, scenario))
    return Path("traces") / f"{stem}-seed{seed}.jsonl"


def cmd_run(args: argparse.Namespace) -> int:
    from forethought.architecture.runner import load_all, local_robot, remote_robot, run_episode

    bus_config = _bus_config(args)
    loaded = load_all(args.task, args.embodiment, args.scenario, args.role)
    trace = Path(args.trace) if args.trace else _default_trace(
        args.task, args.embodiment, args.scenario, args.seed)
    ctx: Any
    if args.connect:
        if not args.quiet:
            print(f"forethought: waiting up to {args.connect_timeout:g} s for the robot node at "
                  f"{', '.join(args.connect)}", flush=True)
        ctx = remote_robot(loaded, args.seed, args.connect, args.listen,
                           wait=args.connect_timeout, bus_config=bus_config)
    else:
        ctx = local_robot(loaded, args.seed, args.listen, bus_config=bus_config)
    text = sys.stderr if args.json else sys.stdout  # with --json, stdout is the document's
    _report_compiled(loaded.compiled, choices_to_stderr=args.json)
    truth = None
    with ctx as parts:
        bus, robot = parts[0], parts[1]
        if not args.quiet and not args.json:
            roles = ", ".join(f"{r}->{a}" for r, a in sorted(loaded.embodiment.roles.items()))
            print(f"forethought: task '{loaded.task.name}' on '{loaded.embodiment.name}' "
                  f"(roles {roles}), scenario '{loaded.scenario.name}', seed {args.seed}"
                  f"{', no prediction' if args.no_predict else ''}"
                  f"{', real time' if args.real_time else ''}")
        # With --json, stdout is the document's alone: what a library prints there (qpOASES'
        # banner, through casadi) goes to stderr.
        with _signals_stop_the_episode() as stop_requested, \
                contextlib.redirect_stdout(text):
            result = run_episode(
                loaded, robot, seed=args.seed, predict=not args.no_predict,
                real_time=args.real_time, trace_path=trace, bus=bus,
                on_state=_state_printer(args.quiet or args.json),
                max_state_entries=args.max_states, stop_requested=stop_requested,
            )
        if args.json and len(parts) > 2:  # the real world is in this process: its truth
            from forethought.architecture.bench_suite import true_values

            truth = true_values(parts[2].inner, parts[2].inner.scene)
    _summary(result, trace, text)
    if args.json:
        from forethought.architecture.bench_suite import run_document

        _print_json(run_document(loaded, result, trace, truth, args.seed))
    if result.fault:
        return EXIT_FAULT
    return EXIT_OK if result.success else EXIT_FAILED


def _print_json(doc: Any) -> None:
    import json

    from forethought.architecture.trace import to_json

    json.dump(to_json(doc), sys.stdout, allow_nan=False, indent=1)
    sys.stdout.write("\n")
    sys.stdout.flush()


@contextmanager
def _signals_stop_the_episode() -> Iterator[Callable[[], str | None]]:
    """While an episode runs, SIGINT and SIGTERM stop it; yields what the executor polls.

    The executor ends a stopped episode as a recorded fault (the running skill
    halted, ``episode_end`` written), so Ctrl-C or ``kill`` leaves a complete
    trace and exit 3 instead of a trace cut short (and status -15). The handler
    raises KeyboardInterrupt at once and also records the signal: raised while
    the main thread runs a callback of zenoh's (a query to a node in this
    process is answered on the caller's thread), the exception is swallowed
    there, and the executor's poll after the tick still sees the signal.
    """
    received: list[str] = []

    def requested() -> str | None:
        return received[0] if received else None

    if threading.current_thread() is not threading.main_thread():
        yield requested  # signal handlers belong to the main thread
        return

    def interrupt(signum: int, frame: object) -> None:
        name = signal.Signals(signum).name
        if not received:
            received.append(name)
            raise KeyboardInterrupt(name)

    previous = {s: signal.signal(s, interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield requested
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def cmd_sim(args: argparse.Namespace) -> int:
    from forethought.architecture.bus.server import serve_robot
    from forethought.architecture.runner import ROBOT_NAME, load_all, reality_rng, robot_info
    from forethought.simulator.reality import build_reality

    if not args.listen and not args.connect:
        raise InputError("sim: give --listen ENDPOINT (e.g. tcp/127.0.0.1:7447) or --connect "
                         "ENDPOINT; without one, nobody can reach the robot node")
    bus_config = _bus_config(args)
    loaded = load_all(args.task, args.embodiment, args.scenario, args.role)
    world = build_reality(loaded.embodiment, loaded.task.scene, loaded.scenario,
                          reality_rng(args.seed))
    def ready(node: Any) -> None:
        where = ", ".join(node.bus.locators()) or "nothing (connect-only)"
        if bus_config.summary:
            where += f" ({bus_config.summary})"
        print(f"forethought sim: robot '{ROBOT_NAME}' ({loaded.embodiment.name}) serving the "
              f"scene of '{loaded.task.name}', scenario '{loaded.scenario.name}', seed "
              f"{args.seed}; listening on {where}; Ctrl-C stops", flush=True)

    try:
        reason = serve_robot(world, listen=args.listen, connect=args.connect or [],
                             name=ROBOT_NAME, info=robot_info(loaded, args.seed),
                             on_ready=ready, bus_config=bus_config)
    finally:
        world.close()
    print(f"forethought sim: stopped ({reason})", flush=True)
    return EXIT_OK


def _bus_config(args: argparse.Namespace) -> Any:
    """The BusConfig of ``--bus-config`` and ``--insecure-listen``; ``--listen`` checked with it.

    Checked before anything is built, so that a bad file or a refused endpoint
    is an input error (exit 2) in a moment rather than after the world is loaded.
    """
    from forethought.architecture.bus.config import BusConfig, check_listen
    from forethought.architecture.bus.configfile import load_bus_config

    if args.bus_config:
        config = load_bus_config(args.bus_config, insecure_listen=args.insecure_listen)
    else:
        config = BusConfig(insecure_listen=args.insecure_listen)
    check_listen(args.listen, config, option="--listen")
    return config


def bus_args(q: argparse.ArgumentParser) -> None:
    """The bus options of ``run`` and ``sim`` (docs/bus.md, docs/bus-access.md)."""
    q.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable); "
                        "beyond loopback only with authentication (--bus-config) or "
                        "--insecure-listen")
    q.add_argument("--bus-config", metavar="FILE",
                   help="zenoh settings (JSON5) merged over Forethought's safe defaults: "
                        "user/password authentication, TLS or mTLS, access-control rules "
                        "(docs/bus-access.md)")
    q.add_argument("--insecure-listen", action="store_true",
                   help="allow --listen beyond loopback without authentication: anyone who "
                        "can reach the port can watch the robot and, with sim, command it")


def cmd_bench(args: argparse.Namespace) -> int:
    from forethought.architecture.bench import bench

    return bench(args.task, args.embodiment, args.episodes, args.scenario, args.seed, args.role,
                 suite=args.suite, only=args.only, as_json=args.json,
                 keep_traces=Path(args.keep_traces) if args.keep_traces else None)


def cmd_plot(args: argparse.Namespace) -> int:
    from forethought.architecture.plot import EPISODE, plot_trace

    data = plot_trace(args.trace, EPISODE if args.all else args.state, args.output,
                      phase=args.phase, embodiment=args.embodiment)
    shown = ", ".join(f"{ph} {len(s.time)} samples" for ph, s in data.phases.items())
    print(f"plot: {data.state} ({shown}) -> {args.output}")
    return EXIT_OK


def plot_parser(sub: Any) -> None:
    """The ``plot`` subcommand (architecture/plot.py)."""
    from forethought.architecture.plot import PHASE_CHOICES

    q = sub.add_parser("plot", help="draw a state's hand path, hand speed, joint trajectories "
                                    "and gripper width from a trace (PNG)")
    q.add_argument("trace", metavar="TRACE", help="a JSONL trace written by 'forethought run'")
    which = q.add_mutually_exclusive_group(required=True)
    which.add_argument("--state", metavar="NAME",
                       help="a state path as in the trace (pick/grasp; a composite plots its "
                            "sub-states one after another), or the end of one (grasp)")
    which.add_argument("--all", action="store_true", help="every state of the episode")
    q.add_argument("-o", "--output", required=True, metavar="OUT.png",
                   help="image file to write (.png; .svg and .pdf work too)")
    q.add_argument("--phase", choices=PHASE_CHOICES, default="both",
                   help="the prediction, the action, or both overlaid (default)")
    q.add_argument("--embodiment", help="the embodiment for the hand's forward kinematics "
                                        "(default: the one the trace names)")
    q.set_defaults(func=cmd_plot)


def cmd_bench_controller(args: argparse.Namespace) -> int:
    from forethought.architecture.bench_controller import main as bench_controller

    return bench_controller(["--steps", str(args.steps), "--seed", str(args.seed),
                             "--dt", str(args.dt), "--robot", args.robot])


def cmd_bench_plan(args: argparse.Namespace) -> int:
    from forethought.architecture.bench_plan import bench_plan

    return bench_plan(args.embodiment, args.problems, args.seed, args.obstacles)


# --------------------------------------------------------------------------- parser


def _natural(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _positive(text: str) -> int:
    value = _natural(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="forethought",
        description="Manipulation tasks that are predicted in a belief simulation before "
        "they are acted.",
    )
    p.add_argument("--version", action="version", version=f"forethought {_version()}")
    _verbosity_args(p, 0)
    sub = p.add_subparsers(dest="command", required=True)

    v = sub.add_parser("validate", help="check task files; print every error as FILE:LINE:COL")
    v.add_argument("files", nargs="+", metavar="FILE")
    v.add_argument("--embodiment", help="also compile for this embodiment (a shipped name or a "
                   "TOML path): its errors, and warnings for targets out of reach")
    v.add_argument("--role", action="append", default=[], metavar="ROLE=ARM", help=ROLE_HELP)
    v.set_defaults(func=cmd_validate)

    c = sub.add_parser("compile", help="print the behaviour tree of a task on an embodiment")
    c.add_argument("task", metavar="TASK", help="a task file or the name of a shipped task")
    c.add_argument("--embodiment", required=True, help="a shipped embodiment name or a TOML path")
    c.add_argument("--format", choices=("ascii", "dot", "btcpp"), default="ascii",
                   help="ascii: the tree as text; dot: Graphviz (quoted ids, transitions "
                   "dashed); btcpp: BehaviorTree.CPP v4 XML with a TreeNodesModel (Groot2 opens "
                   "it; see docs/task-format.md). Default: %(default)s")
    c.add_argument("--role", action="append", default=[], metavar="ROLE=ARM",
                   help=ROLE_HELP)
    c.set_defaults(func=cmd_compile)

    def episode_args(q: argparse.ArgumentParser) -> None:
        q.add_argument("--embodiment", required=True,
                       help="a shipped embodiment name or a TOML path")
        q.add_argument("--scenario", default="nominal",
                       help="a shipped scenario name or a TOML path (default: nominal)")
        q.add_argument("--seed", type=_natural, default=0, help="episode seed (>= 0)")
        q.add_argument("--role", action="append", default=[], metavar="ROLE=ARM",
                       help=ROLE_HELP)

    r = sub.add_parser("run", help="run one predict-act-perceive episode")
    r.add_argument("task", metavar="TASK", help="a task file or the name of a shipped task")
    episode_args(r)
    r.add_argument("--trace",
                   help="trace file (JSONL); default traces/TASK-EMB-SCENARIO-seedN.jsonl")
    r.add_argument("--no-predict", action="store_true", help="act without predicting first")
    bus_args(r)
    r.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="drive a robot node started with 'forethought sim' at this endpoint")
    r.add_argument("--connect-timeout", type=_positive_float, default=5.0, metavar="S",
                   help="with --connect: how long to wait for the robot node before giving "
                        "up (a fault, exit 3; default 5 s)")
    r.add_argument("--real-time", action="store_true",
                   help="pace the episode to the wall clock (for a real robot, or to watch)")
    r.add_argument("--quiet", action="store_true", help="print only the summary")
    r.add_argument("--json", action="store_true",
                   help="print one JSON document of the episode on stdout (docs/bench-json.md); "
                        "the summary goes to stderr")
    r.add_argument("--max-states", type=_positive, default=100, metavar="N",
                   help="states the episode may enter before it counts as stuck in a loop "
                        "(a task failure, exit 1; default 100)")
    r.set_defaults(func=cmd_run)

    s = sub.add_parser("sim", help="serve the simulated robot over the bus (its own process)")
    s.add_argument("--task", required=True, help="the task whose scene to build")
    episode_args(s)
    bus_args(s)
    s.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="connect to a peer listening there (e.g. a zenoh router)")
    s.set_defaults(func=cmd_sim)

    b = sub.add_parser("bench", help="run episodes and print success rate and timing shares")
    b.add_argument("task", metavar="TASK")
    episode_args(b)
    b.add_argument("--episodes", type=_positive, default=10)
    b.add_argument("--suite", metavar="NAME",
                   help="run every scenario of a suite instead of --scenario: perturbations "
                        "(docs/scenarios.md)")
    b.add_argument("--only", action="append", default=[], metavar="NAME[,NAME]",
                   help="with --suite: only these of its scenarios (repeatable)")
    b.add_argument("--json", action="store_true",
                   help="print one JSON document on stdout (docs/bench-json.md); the text "
                        "goes to stderr")
    b.add_argument("--keep-traces", metavar="DIR",
                   help="keep each episode's trace in DIR (TASK-EMB-SCENARIO-seedN.jsonl)")
    b.set_defaults(func=cmd_bench)

    bp = sub.add_parser("bench-plan", help="time the posture problems Pa and Pb on random "
                        "grasp targets among obstacles, beside PyBullet's IK")
    bp.add_argument("--embodiment", required=True, help="a shipped embodiment name or a TOML path")
    bp.add_argument("--problems", type=_positive, default=100)
    bp.add_argument("--seed", type=_natural, default=0)
    bp.add_argument("--obstacles", default="0-3", metavar="K or LO-HI",
                    help="obstacle counts the targets cycle through, within 0-3 (default 0-3)")
    bp.set_defaults(func=cmd_bench_plan)

    bc = sub.add_parser("bench-controller", help="time the cooperative two-arm transport "
                        "controller's step (closed loop in numpy, issue 8: median <= 200 us)")
    bc.add_argument("--steps", type=_positive, default=2000)
    bc.add_argument("--seed", type=_natural, default=0)
    bc.add_argument("--dt", type=float, default=0.001, help="control period, s (default 1 kHz)")
    bc.add_argument("--robot", default="dual_panda", help="dual_panda or dual_iiwa")
    bc.set_defaults(func=cmd_bench_controller)

    e = sub.add_parser("embodiments", help="list the shipped embodiments and their capabilities")
    e.set_defaults(func=cmd_embodiments)
    t = sub.add_parser("tasks", help="list the shipped tasks (each name works wherever a task "
                       "file does) with their files")
    t.set_defaults(func=cmd_tasks)
    sc = sub.add_parser("scenarios", help="list the shipped scenarios (names for --scenario) "
                        "with their files and what each perturbs")
    sc.set_defaults(func=cmd_scenarios)
    plot_parser(sub)
    for q in sub.choices.values():  # -v / -q also after the command, as people type them
        _verbosity_args(q, argparse.SUPPRESS)
    return p


def _verbosity_args(p: argparse.ArgumentParser, default: Any) -> None:
    """-v/--verbose and -q/--quiet (those of the spellings the parser does not have yet:
    ``run --quiet`` also prints only the summary)."""
    taken = p._option_string_actions
    verbose = [o for o in ("-v", "--verbose") if o not in taken]
    quiet = [o for o in ("-q", "--quiet") if o not in taken]
    if verbose:
        p.add_argument(*verbose, dest="verbose", action="count", default=default,
                       help="log more: -v info, -vv debug (the forethought.* loggers, on stderr)")
    if quiet:
        p.add_argument(*quiet, dest="quiet", action="count", default=default,
                       help="log errors only")


def configure_logging(verbose: int, quiet: int) -> Callable[[], None]:
    """The ``forethought`` loggers' level: -v info, -vv debug, -q errors only.

    Without either flag nothing is changed: Python's default shows warnings
    and errors on stderr (and a program embedding us keeps its own settings).
    Returns what puts the logger back as it was (:func:`main` calls it at the
    end, so that a command run in-process leaves no setting behind).
    """
    logger = logging.getLogger("forethought")
    before = (logger.level, logger.propagate, list(logger.handlers))

    def restore() -> None:
        logger.setLevel(before[0])
        logger.propagate = before[1]
        logger.handlers[:] = before[2]

    if not verbose and not quiet:
        return restore
    level = min(max(logging.WARNING - 10 * verbose + 10 * quiet, logging.DEBUG), logging.CRITICAL)
    logger.setLevel(level)
    if not any(isinstance(h, _StderrHandler) for h in logger.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        logger.addHandler(handler)
        logger.propagate = False  # one line per record, not a second from the root's handlers
    return restore


class _StderrHandler(logging.StreamHandler):
    """Writes to whatever ``sys.stderr`` is when a record comes (it may be replaced)."""

    @property
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, _value: Any) -> None:
        pass


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    restore_logging = configure_logging(args.verbose, int(args.quiet))
    try:
        return _dispatch(args)
    finally:
        restore_logging()


def _dispatch(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args))
    except InputError as err:
        _print_input_error(err)
        return EXIT_INPUT
    except (RuntimeFault, BusError) as err:
        _err(f"fault: {err}")
        return EXIT_FAULT
    except ForethoughtError as err:
        _err(f"error: {err}")
        return EXIT_FAULT
    except KeyboardInterrupt:
        _err("interrupted")
        return EXIT_FAULT
    except BrokenPipeError:
        # Python would report the failed flush of stdout again at exit; point it elsewhere.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BROKEN_PIPE
    except Exception as err:  # a bug of ours: say so plainly, never as "task failed"
        import traceback

        traceback.print_exc()
        _err(f"internal error: {type(err).__name__}: {err}")
        return EXIT_FAULT


if __name__ == "__main__":
    sys.exit(main())
