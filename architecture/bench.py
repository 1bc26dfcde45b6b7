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

import json
import statistics
import tempfile
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from forethought.architecture.executor import EpisodeResult
from forethought.architecture.interfaces.errors import InputError
from forethought.architecture.runner import load_all, local_robot, run_episode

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


def why_failed(result: EpisodeResult) -> str:
    """One line on why an episode did not succeed: its fault, its failure, or the last
    state that did not end in success (with its message), or the unmet conditions."""
    if result.fault:
        return f"fault: {result.fault}"
    if result.failure:
        return f"failure: {result.failure}"
    bad = [r for r in result.states if r.actual != "success" and r.path != "(start)"]
    if bad:
        return f"state {bad[-1].path} ({bad[-1].skill}): {bad[-1].actual}: {bad[-1].message}"
    unmet = [k for k, v in result.conditions.items() if not v]
    return f"conditions not met: {', '.join(unmet) or 'none'}; outcome {result.outcome}"


def _print_carry(figures: list[dict[str, float]], embodiment: str) -> None:
    print("two-hand carrying (worst over the episodes):")
    for name, (_, unit, is_max) in CARRY_SIGNALS.items():
        values = [f[name] for f in figures if name in f]
        if values:
            worst = max(values) if is_max else min(values)
            print(f"  {name.removeprefix('skill:'):<18} {'max' if is_max else 'min'} "
                  f"{worst:8.2f} {unit:<3} (median {statistics.median(values):.2f}, "
                  f"{len(values)} episodes)")
    from forethought.architecture.bench_controller import step_time

    try:
        cpu, wall = step_time(embodiment)
    except (KeyError, ValueError, RuntimeError) as err:
        print(f"  controller step: not measured on '{embodiment}' ({err})")
        return
    print(f"  controller step: median {cpu:.0f} us CPU, {wall:.0f} us wall (300 steps of the "
          "closed loop, forethought bench-controller for the full benchmark)")


def bench(task: str, embodiment: str, episodes: int, scenario: str = "nominal",
          seed: int = 0, roles: Sequence[str] = ()) -> int:
    if episodes < 1:
        raise InputError(f"--episodes: expected an integer >= 1, got {episodes}")
    t0 = time.perf_counter()
    loaded = load_all(task, embodiment, scenario, roles)
    load_s = time.perf_counter() - t0
    rows = []
    channels: Counter[str] = Counter()
    mapping = ", ".join(f"{r}->{a}" for r, a in sorted(loaded.embodiment.roles.items()))
    print(f"bench: task '{loaded.task.name}' on '{loaded.embodiment.name}' (roles {mapping}), "
          f"scenario '{loaded.scenario.name}', seeds {seed}..{seed + episodes - 1}")
    print(f"  {'seed':>4} {'ok':>3} {'sim s':>7} {'wall s':>7} {'RTF':>6} {'predict':>8} "
          f"{'physics':>8} {'bus':>6} {'tree+':>6} {'surpr':>5}")
    figures: list[dict[str, float]] = []
    tmp = Path(tempfile.mkdtemp(prefix="forethought-bench-"))
    for k in range(episodes):
        s = seed + k
        trace = tmp / f"seed{s}.jsonl"
        with local_robot(loaded, s) as (_bus, robot, timed):
            bus0 = getattr(robot, "bus_seconds", 0.0)
            phys0 = timed.seconds
            w0 = time.perf_counter()
            result = run_episode(loaded, robot, seed=s, trace_path=trace)
            wall = time.perf_counter() - w0
            physics = timed.seconds - phys0
            bus = max(0.0, getattr(robot, "bus_seconds", 0.0) - bus0 - physics)
        carry = carry_figures(trace)
        trace.unlink()
        if carry:
            figures.append(carry)
        predict = result.timings.get("predict", 0.0)
        rest = max(0.0, wall - predict - physics - bus)
        rows.append((result.success, result.sim_time, wall, predict, physics, bus, rest,
                     len(result.surprises)))
        channels.update(f"L{x.level} {x.channel}" for x in result.surprises)
        rtf = result.sim_time / wall if wall else 0.0
        print(f"  {s:>4} {'yes' if result.success else 'NO':>3} {result.sim_time:7.2f} "
              f"{wall:7.2f} {rtf:6.1f} {predict / wall:8.0%} {physics / wall:8.0%} "
              f"{bus / wall:6.0%} {rest / wall:6.0%} {len(result.surprises):5d}"
              + "".join(f" {CARRY_SIGNALS[c][0]} {v:.2f} {CARRY_SIGNALS[c][1]}"
                        for c, v in carry.items()), flush=True)
        if not result.success:
            print(f"       why: {why_failed(result)}", flush=True)
    n = len(rows)
    succ = sum(1 for r in rows if r[0])
    sims = [r[1] for r in rows]
    walls = [r[2] for r in rows]
    total_wall = sum(walls)

    def share(i: int) -> float:
        return sum(r[i] for r in rows) / total_wall if total_wall else 0.0

    print(f"success rate: {succ}/{n} ({succ / n:.0%})")
    print(f"simulated time per episode: median {statistics.median(sims):.2f} s")
    print(f"wall time per episode: median {statistics.median(walls):.2f} s "
          f"(plus {load_s:.2f} s loading and compiling once)")
    print(f"real-time factor: {sum(sims) / total_wall:.1f}x (simulated / wall, all episodes)")
    print(f"wall time shares: prediction {share(3):.0%}, physics {share(4):.0%}, "
          f"bus {share(5):.0%}, tree ticking and perception {share(6):.0%}")
    print(f"surprises: {sum(r[7] for r in rows)} in {n} episodes")
    for channel, count in sorted(channels.items()):
        print(f"  {channel}: {count}")
    tmp.rmdir()
    if figures:
        _print_carry(figures, loaded.embodiment.name)
    return 0 if succ == n else 1
