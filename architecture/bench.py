"""``forethought bench``: episodes in a row, with where the wall time goes.

Shares of an episode's wall time:

* prediction: running skills in the belief world (its physics included);
* physics: stepping the real (simulated) world, measured inside the robot node;
* bus: zenoh round trips between executor and robot node, minus the physics;
* tree and perception: the rest (ticking, skill steps, comparison, belief updates, trace).

All figures come from one run side by side, so they are comparable even on a
noisy shared machine; nothing here is asserted.

Two-hand carrying (``bimanual_transport``, ``bimanual_place``): each episode's
trace is read back for the skills' signals, and the bench prints per episode
and over all of them the largest relative-pose drift between the hands
(translation mm, rotation deg), object tilt (deg), internal force (N) and the
smallest obstacle clearance (cm, when a skill reports one), plus the
cooperative controller's time per step from a short closed loop of
:mod:`architecture.bench_controller` on the same embodiment's arms.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import statistics
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from forethought.architecture.bench_suite import (
    JSON_FORMAT,
    SUITES,
    SUMMARY_HEADER,
    episode_record,
    scenario_summary,
    summary_line,
    true_values,
    why_failed,
)
from forethought.architecture.bench_suite import fmt_error as _fmt
from forethought.architecture.interfaces.errors import Diagnostic, InputError, did_you_mean
from forethought.architecture.runner import Loaded, load_all, local_robot, run_episode, versions
from forethought.architecture.trace import read_trace, to_json

#: Skill signal -> (label, unit, worst is the max (True) or the min (False)), of carrying.
CARRY_SIGNALS: dict[str, tuple[str, str, bool]] = {
    "skill:drift_translation": ("drift", "mm", True),
    "skill:drift_rotation": ("drift", "deg", True),
    "skill:tilt": ("tilt", "deg", True),
    "skill:internal_force": ("force", "N", True),
    "skill:clearance": ("clear", "cm", False),
}


def carry_figures(trace: Path) -> dict[str, float]:
    """Worst value of each :data:`CARRY_SIGNALS` signal over the acted states of a trace."""
    out: dict[str, float] = {}
    for line in trace.read_text().splitlines():
        event: dict[str, Any] = json.loads(line)
        if event.get("event") != "outcome":
            continue
        for name, value in (event.get("signals") or {}).items():
            if name not in CARRY_SIGNALS or not isinstance(value, int | float):
                continue
            worst = max if CARRY_SIGNALS[name][2] else min
            v = float(value) * (100.0 if name == "skill:clearance" else 1.0)
            out[name] = worst(out.get(name, v), v)
    return out


def _print_carry(figures: list[dict[str, float]], embodiment: str, out: TextIO) -> None:
    print("two-hand carrying (worst over the episodes):", file=out)
    for name, (_, unit, is_max) in CARRY_SIGNALS.items():
        values = [f[name] for f in figures if name in f]
        if values:
            worst = max(values) if is_max else min(values)
            print(f"  {name.removeprefix('skill:'):<18} {'max' if is_max else 'min'} "
                  f"{worst:8.2f} {unit:<3} (median {statistics.median(values):.2f}, "
                  f"{len(values)} episodes)", file=out)
    from forethought.architecture.bench_controller import step_time

    try:
        cpu, wall = step_time(embodiment)
    except (KeyError, ValueError, RuntimeError) as err:
        print(f"  controller step: not measured on '{embodiment}' ({err})", file=out)
        return
    print(f"  controller step: median {cpu:.0f} us CPU, {wall:.0f} us wall (300 steps of the "
          "closed loop, forethought bench-controller for the full benchmark)", file=out)


def bench(task: str, embodiment: str, episodes: int, scenario: str = "nominal",
          seed: int = 0, roles: Sequence[str] = (), *, suite: str | None = None,
          only: Sequence[str] = (), as_json: bool = False,
          keep_traces: Path | None = None) -> int:
    """Run ``episodes`` seeds from ``seed`` on ``scenario``, or on every scenario of ``suite``
    (``only``: some of them); print the figures, or one JSON document (``as_json``: the
    text then goes to stderr). Returns 0 when every episode succeeded, else 1."""
    if episodes < 1:
        raise InputError(f"--episodes: expected an integer >= 1, got {episodes}")
    names = _scenario_names(scenario, suite, only)
    out: TextIO = sys.stderr if as_json else sys.stdout
    t0 = time.perf_counter()
    loaded = [load_all(task, embodiment, name, roles) for name in names]
    load_s = time.perf_counter() - t0
    first = loaded[0]
    mapping = ", ".join(f"{r}->{a}" for r, a in sorted(first.embodiment.roles.items()))
    doc: dict[str, Any] = {
        "format": JSON_FORMAT, "command": "bench", "task": first.task.name,
        "embodiment": first.embodiment.name, "roles": dict(first.embodiment.roles),
        "suite": suite, "seeds": list(range(seed, seed + episodes)), "versions": versions(),
        "load_wall_time": load_s, "scenarios": [],
    }
    rows_all: list[tuple[str, dict[str, Any]]] = []
    failed = 0
    document = sys.stdout
    for one in loaded:
        try:
            # With --json, stdout is the document's alone: whatever a library prints there
            # (qpOASES' banner, through casadi, on its first solve) goes to stderr.
            with contextlib.redirect_stdout(out):
                entry, ok = _bench_scenario(one, episodes, seed, out, keep_traces,
                                            header=f"(roles {mapping}), ")
        except InputError as err:
            if suite is None:
                raise
            # A scenario of a suite that does not fit this task (an obstacle inside one of
            # its objects): said, and the suite goes on with the others.
            print(f"  not run: {err}", file=out, flush=True)
            entry = {"name": one.scenario.name, "description": one.scenario.description,
                     "expect": [{"level": x.level, "channel": x.channel}
                                for x in one.scenario.expect],
                     "episodes": [], "summary": None, "error": str(err)}
            ok = 0
        failed += episodes - ok
        doc["scenarios"].append(entry)
        rows_all.append((one.scenario.name, entry["summary"] or {"error": entry["error"]}))
    print(f"loading and compiling: {load_s:.2f} s ({len(loaded)} scenario(s), once)",
          file=out, flush=True)
    if suite is not None:
        print(f"suite '{suite}': {first.task.name} on {first.embodiment.name}, seeds "
              f"{seed}..{seed + episodes - 1} (worst belief error over the episodes; as doc.: "
              "the documented level and channel seen)", file=out)
        print(SUMMARY_HEADER, file=out)
        for name, summary in rows_all:
            print(summary_line(name, summary), file=out)
        out.flush()
    if as_json:
        json.dump(to_json(doc), document, allow_nan=False, indent=1)
        document.write("\n")
        document.flush()
    return 0 if failed == 0 else 1


def _scenario_names(scenario: str, suite: str | None, only: Sequence[str]) -> list[str]:
    if suite is None:
        if only:
            raise InputError("--only: selects scenarios of a --suite; give --suite too")
        return [scenario]
    if suite not in SUITES:
        raise InputError(f"--suite: unknown suite '{suite}'{did_you_mean(suite, SUITES)}; "
                         f"known: {', '.join(SUITES)}")
    names = list(SUITES[suite])
    picked = [n.strip() for item in only for n in item.split(",") if n.strip()]
    bad = [n for n in picked if n not in names]
    if bad:
        raise InputError("", [Diagnostic("", 0, 0, (
            f"--only: '{n}' is not a scenario of suite '{suite}'{did_you_mean(n, names)}; "
            f"its scenarios: {', '.join(names)}")) for n in bad])
    return [n for n in names if n in picked] if picked else names


def _bench_scenario(loaded: Loaded, episodes: int, seed: int, out: TextIO,
                    keep_traces: Path | None, header: str) -> tuple[dict[str, Any], int]:
    """Episodes of one scenario: the table of each (to ``out``), the JSON entry and how
    many succeeded."""
    print(f"bench: task '{loaded.task.name}' on '{loaded.embodiment.name}' {header}"
          f"scenario '{loaded.scenario.name}', seeds {seed}..{seed + episodes - 1}", file=out)
    print(f"  {'seed':>4} {'ok':>3} {'sim s':>7} {'wall s':>7} {'RTF':>6} {'predict':>8} "
          f"{'physics':>8} {'bus':>6} {'tree+':>6} {'surpr':>5}", file=out)
    tmp = Path(tempfile.mkdtemp(prefix="forethought-bench-"))
    try:
        return _run_scenario(loaded, episodes, seed, out, keep_traces or tmp,
                             keep=keep_traces is not None)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _run_scenario(loaded: Loaded, episodes: int, seed: int, out: TextIO, traces: Path,
                  keep: bool) -> tuple[dict[str, Any], int]:
    rows = []
    records: list[dict[str, Any]] = []
    channels: Counter[str] = Counter()
    figures: list[dict[str, float]] = []
    s0 = time.perf_counter()
    for k in range(episodes):
        s = seed + k
        stem = f"{loaded.task.name}-{loaded.embodiment.name}-{loaded.scenario.name}-seed{s}"
        trace = traces / f"{stem}.jsonl"
        with local_robot(loaded, s) as (_bus, robot, timed):
            bus0 = getattr(robot, "bus_seconds", 0.0)
            phys0 = timed.seconds
            w0 = time.perf_counter()
            result = run_episode(loaded, robot, seed=s, trace_path=trace)
            wall = time.perf_counter() - w0
            physics = timed.seconds - phys0
            bus = max(0.0, getattr(robot, "bus_seconds", 0.0) - bus0 - physics)
            truth = true_values(timed.inner, timed.inner.scene)
        events = read_trace(trace).events
        carry = carry_figures(trace)
        if not keep:
            trace.unlink()
        if carry:
            figures.append(carry)
        predict = result.timings.get("predict", 0.0)
        rest = max(0.0, wall - predict - physics - bus)
        timings = {"predict": predict, "physics": physics, "bus": bus, "tree": rest}
        record = episode_record(result, events, truth, seed=s, wall_time=wall,
                                timings=timings, expect=loaded.scenario.expect)
        if keep:
            record["trace"] = str(trace)
        if carry:
            record["carry"] = {k.removeprefix("skill:"): v for k, v in carry.items()}
        records.append(record)
        rows.append((result.success, result.sim_time, wall, predict, physics, bus, rest,
                     len(result.surprises)))
        channels.update(f"L{x.level} {x.channel}" for x in result.surprises)
        rtf = result.sim_time / wall if wall else 0.0
        print(f"  {s:>4} {'yes' if result.success else 'NO':>3} {result.sim_time:7.2f} "
              f"{wall:7.2f} {rtf:6.1f} {predict / wall:8.0%} {physics / wall:8.0%} "
              f"{bus / wall:6.0%} {rest / wall:6.0%} {len(result.surprises):5d}"
              + "".join(f" {CARRY_SIGNALS[c][0]} {v:.2f} {CARRY_SIGNALS[c][1]}"
                        for c, v in carry.items()), file=out, flush=True)
        if not result.success:
            print(f"       why: {why_failed(result)}", file=out, flush=True)
    scenario_wall = time.perf_counter() - s0
    n = len(rows)
    succ = sum(1 for r in rows if r[0])
    sims = [r[1] for r in rows]
    walls = [r[2] for r in rows]
    total_wall = sum(walls)

    def share(i: int) -> float:
        return sum(r[i] for r in rows) / total_wall if total_wall else 0.0

    print(f"success rate: {succ}/{n} ({succ / n:.0%})", file=out)
    print(f"simulated time per episode: median {statistics.median(sims):.2f} s", file=out)
    print(f"wall time per episode: median {statistics.median(walls):.2f} s", file=out)
    print(f"real-time factor: {sum(sims) / total_wall:.1f}x (simulated / wall, all episodes)",
          file=out)
    print(f"wall time shares: prediction {share(3):.0%}, physics {share(4):.0%}, "
          f"bus {share(5):.0%}, tree ticking and perception {share(6):.0%}", file=out)
    print(f"surprises: {sum(r[7] for r in rows)} in {n} episodes", file=out)
    for channel, count in sorted(channels.items()):
        print(f"  {channel}: {count}", file=out)
    summary = scenario_summary(records, scenario_wall)
    w = summary["worst_belief_error"]
    print("belief error after the updates (worst): "
          + ", ".join(f"{f} {_fmt(f, w[f])}" for f in w), file=out, flush=True)
    if figures:
        _print_carry(figures, loaded.embodiment.name, out)
    entry = {
        "name": loaded.scenario.name,
        "description": loaded.scenario.description,
        "expect": [{"level": x.level, "channel": x.channel} for x in loaded.scenario.expect],
        "episodes": records,
        "summary": summary,
    }
    return entry, succ
