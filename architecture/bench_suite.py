"""Machine-readable episode results and the perturbation suite's figures (issue 10).

What one episode did, as ``forethought bench --json`` and ``run --json`` print
it (docs/bench-json.md): its outcome, success, surprises by level and channel,
the belief's errors after its updates, and its times. Everything comes from
the episode's trace (the ``surprise`` and ``belief_update`` events, seq order)
and from the real world's truth at the end of the episode, so a figure here
can be checked against the trace line by line.

**Belief error after the update**: for each object and field the trace's
``belief_update`` events change (``mass``, ``friction``, ``size``,
``position``, ``visible``), the last ``new`` value against the real world's
value at the end of the episode: mass and friction as read back from PyBullet
(``getDynamicsInfo``), size as reality built it, position where the object
really rests, visible whether it is there at all. A field the belief never
updated has no error (``null``; "n/a" in the text): it was never estimated,
whatever the belief holds.

**Detection**: an episode detected its perturbation when it raised at least one
surprise; it raised the documented one when some surprise matches one of the
scenario's ``[[expect]]`` entries (level equal, channel matching the pattern
with :func:`fnmatch.fnmatchcase`).
"""

from __future__ import annotations

import fnmatch
import math
import statistics
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from forethought.architecture.executor import EpisodeResult
from forethought.architecture.interfaces import ExpectedSurprise, SceneSpec

#: Version of the JSON document (docs/bench-json.md); bump on an incompatible change.
JSON_FORMAT = 1
#: The shipped scenarios ``--suite perturbations`` runs (issue 10, Deliver 5), in order.
PERTURBATIONS = (
    "heavy_object", "light_object", "slippery_object", "displaced_object", "rotated_object",
    "oversized_object", "pushed_object", "missing_object", "extra_object", "stuck_object",
)
SUITES: Mapping[str, tuple[str, ...]] = {"perturbations": PERTURBATIONS}
#: Fields of the belief whose error is reported; mass and friction also relatively.
FIELDS = ("mass", "friction", "size", "position", "visible")
RELATIVE = frozenset({"mass", "friction"})


# --------------------------------------------------------------------------- truth


def true_values(world: Any, scene: SceneSpec) -> dict[str, dict[str, Any]]:
    """What the real world holds at the end of an episode, per object: the fields of
    :data:`FIELDS` (mass kg, friction, size m, position m, visible).

    Parameters
    ----------
    world : simulator.physics.PhysicsWorld
        The real world (``object_names``, ``object_dynamics``, ``object_pose``).
    scene : SceneSpec
        The real scene it was built from (``world.scene``: the task's objects as
        the scenario changed them), for the sizes.
    """
    present = set(world.object_names())
    sizes = {o.name: [float(s) for s in o.size] for o in scene.objects}
    out: dict[str, dict[str, Any]] = {}
    for name in sorted(present | set(sizes)):
        if name not in present:
            out[name] = {"visible": False}
            continue
        mass, friction = world.object_dynamics(name)
        row: dict[str, Any] = {"visible": True,
                               "position": [float(v) for v in world.object_pose(name).position]}
        if name in sizes:  # a task's object; an unforeseen obstacle is static (mass 0)
            row.update(mass=float(mass), friction=float(friction), size=sizes[name])
        out[name] = row
    return out


# --------------------------------------------------------------------------- pure figures


def field_error(field: str, believed: Any, true: Any) -> float | None:
    """How far a believed value is from the true one; None when they cannot be compared.

    ``mass``, ``friction``: ``|b - t|`` (kg, dimensionless); ``size``: the largest
    ``|b_i - t_i|`` over the extents, m; ``position``: the Euclidean distance, m
    (both (3,)); ``visible``: 0.0 when they agree, 1.0 when not.
    """
    if field == "visible":
        return 0.0 if bool(believed) == bool(true) else 1.0
    if isinstance(believed, int | float) and isinstance(true, int | float):
        return abs(float(believed) - float(true))
    if (isinstance(believed, list | tuple) and isinstance(true, list | tuple)
            and len(believed) == len(true) and believed):
        diffs = [float(b) - float(t) for b, t in zip(believed, true, strict=True)]
        if field == "position":
            return math.sqrt(sum(d * d for d in diffs))
        return max(abs(d) for d in diffs)
    return None


def belief_errors(events: Iterable[Mapping[str, Any]],
                  truth: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per object and field of :data:`FIELDS`: the last ``belief_update`` value against
    the truth (:func:`true_values`), or None when the belief never updated that field.

    Each entry is ``{"believed", "true", "error", "updates", "how"}`` (``relative``
    too for mass and friction: ``error / true``); ``true`` is None (and so is
    ``error``) when reality has no such value (an object that is not there).
    """
    last: dict[tuple[str, str], Mapping[str, Any]] = {}
    count: Counter[tuple[str, str]] = Counter()
    for e in events:
        if e.get("event") == "belief_update":
            key = (str(e.get("object")), str(e.get("field")))
            last[key] = e
            count[key] += 1
    names = sorted(set(truth) | {o for o, _ in last})
    out: dict[str, dict[str, Any]] = {}
    for name in names:
        row: dict[str, Any] = {}
        for f in FIELDS:
            update = last.get((name, f))
            if update is None:
                row[f] = None
                continue
            true = truth.get(name, {}).get(f)
            err = None if true is None else field_error(f, update.get("new"), true)
            entry: dict[str, Any] = {"believed": update.get("new"), "true": true, "error": err,
                                     "updates": count[(name, f)], "how": update.get("how")}
            if f in RELATIVE:
                entry["relative"] = (err / abs(float(true)) if err is not None and true
                                     else None)
            row[f] = entry
        out[name] = row
    return out


def surprise_summary(events: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """The ``surprise`` events of a trace: their count, by level, by (level, channel), and
    each one's state, level, channel, magnitude and tolerance, in trace order."""
    each = [{"state": e.get("state"), "level": int(e.get("level", 0)),
             "channel": str(e.get("channel")), "magnitude": e.get("magnitude"),
             "tolerance": e.get("tolerance")}
            for e in events if e.get("event") == "surprise"]
    by_level = Counter(str(s["level"]) for s in each)
    by_channel = Counter((s["level"], s["channel"]) for s in each)
    return {
        "count": len(each),
        "by_level": dict(sorted(by_level.items())),
        "by_channel": [{"level": lv, "channel": ch, "count": n}
                       for (lv, ch), n in sorted(by_channel.items())],
        "events": each,
    }


def matches(expect: Sequence[ExpectedSurprise], level: int, channel: str) -> bool:
    """Whether a surprise of ``level`` on ``channel`` is one of the expected ones."""
    return any(x.level == level and fnmatch.fnmatchcase(channel, x.channel) for x in expect)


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


def episode_record(result: EpisodeResult, events: Sequence[Mapping[str, Any]],
                   truth: Mapping[str, Mapping[str, Any]] | None, *, seed: int,
                   wall_time: float, timings: Mapping[str, float],
                   expect: Sequence[ExpectedSurprise] = ()) -> dict[str, Any]:
    """One episode as the JSON document holds it (docs/bench-json.md, ``episodes[]``)."""
    surprises = surprise_summary(events)
    expected = sum(1 for s in surprises["events"] if matches(expect, s["level"], s["channel"]))
    end: Mapping[str, Any] = next(
        (e for e in reversed(events) if e.get("event") == "episode_end"), {})
    return {
        "seed": seed,
        "outcome": result.outcome,
        "success": result.success,
        "fault": result.fault,
        "failure": result.failure,
        "why": None if result.success else why_failed(result),
        "conditions": dict(result.conditions),
        "states": len(result.states),
        "sim_time": result.sim_time,
        "wall_time": wall_time,
        "timings": dict(timings),
        "surprises": surprises,
        "detected": surprises["count"] > 0,
        "expected_surprises": expected,
        "belief_errors": None if truth is None else belief_errors(events, truth),
        "trace_sim_time": end.get("sim_time"),
    }


# --------------------------------------------------------------------------- over episodes


def worst_errors(episodes: Sequence[Mapping[str, Any]]) -> dict[str, float | None]:
    """Per field, the largest error over the episodes and objects (``relative`` for mass
    and friction); None when no episode updated the field of an object reality holds."""
    out: dict[str, float | None] = {}
    for f in FIELDS:
        values = []
        for ep in episodes:
            for row in (ep.get("belief_errors") or {}).values():
                entry = row.get(f)
                if entry is None:
                    continue
                v = entry.get("relative") if f in RELATIVE else entry.get("error")
                if v is not None:
                    values.append(float(v))
        out[f] = max(values) if values else None
    return out


def scenario_summary(episodes: Sequence[Mapping[str, Any]], wall_time: float) -> dict[str, Any]:
    """Figures of one scenario over its episodes (docs/bench-json.md, ``summary``)."""
    n = len(episodes)
    levels: Counter[str] = Counter()
    channels: Counter[tuple[int, str]] = Counter()
    for ep in episodes:
        for s in ep["surprises"]["events"]:
            levels[str(s["level"])] += 1
            channels[(s["level"], s["channel"])] += 1
    return {
        "episodes": n,
        "detected": sum(1 for ep in episodes if ep["detected"]),
        "detected_as_expected": sum(1 for ep in episodes if ep["expected_surprises"] > 0),
        "success": sum(1 for ep in episodes if ep["success"]),
        "levels": dict(sorted(levels.items())),
        "channels": [{"level": lv, "channel": ch, "count": k}
                     for (lv, ch), k in sorted(channels.items())],
        "worst_belief_error": worst_errors(episodes),
        "sim_time_median": statistics.median(ep["sim_time"] for ep in episodes) if n else None,
        "wall_time": wall_time,
    }


def fmt_error(field: str, value: float | None) -> str:
    if value is None:
        return "n/a"
    if field in RELATIVE:
        return f"{value:.0%}"
    if field == "visible":
        return "ok" if value == 0.0 else "wrong"
    return f"{value * 1000.0:.1f}mm"


SUMMARY_HEADER = (f"  {'scenario':<18} {'detected':>8} {'as doc.':>7} {'success':>7} "
                  f"{'mass':>5} {'frict':>5} {'size':>7} {'pos':>7} {'vis':>5} "
                  f"{'wall s':>7}  levels/channels")


def summary_line(name: str, summary: Mapping[str, Any]) -> str:
    """One row of the suite's table (the text twin of ``summary``; ``{"error": ...}`` for a
    scenario that could not run on the task)."""
    if "error" in summary:
        return f"  {name:<18} not run: {summary['error']}"
    n = summary["episodes"]
    w = summary["worst_belief_error"]
    seen = ", ".join(f"L{c['level']} {c['channel']} x{c['count']}" for c in summary["channels"])
    return (f"  {name:<18} {summary['detected']:>4}/{n:<3} {summary['detected_as_expected']:>3}/"
            f"{n:<3} {summary['success']:>3}/{n:<3} {fmt_error('mass', w['mass']):>5} "
            f"{fmt_error('friction', w['friction']):>5} {fmt_error('size', w['size']):>7} "
            f"{fmt_error('position', w['position']):>7} {fmt_error('visible', w['visible']):>5} "
            f"{summary['wall_time']:7.1f}  {seen or '-'}")


def run_document(loaded: Any, result: EpisodeResult, trace: Path,
                 truth: Mapping[str, Mapping[str, Any]] | None, seed: int) -> dict[str, Any]:
    """The JSON document of ``forethought run --json``: one episode (docs/bench-json.md).

    ``loaded`` is the run's :class:`~architecture.runner.Loaded`; ``truth`` the real
    world's (:func:`true_values`), None when the robot node ran in another process.
    """
    from forethought.architecture.runner import versions
    from forethought.architecture.trace import read_trace

    events = read_trace(trace).events
    record = episode_record(result, events, truth, seed=seed, wall_time=result.wall_time,
                            timings=dict(result.timings), expect=loaded.scenario.expect)
    record["trace"] = str(trace)
    return {
        "format": JSON_FORMAT, "command": "run", "task": loaded.task.name,
        "embodiment": loaded.embodiment.name, "roles": dict(loaded.embodiment.roles),
        "scenario": loaded.scenario.name, "versions": versions(), "episode": record,
    }
