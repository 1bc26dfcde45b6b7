"""``forethought plot``: a state's hand path, hand speed and joint trajectories from a trace.

The panels are those of seed 000 fig. 2 (hand trajectory, tangential hand
velocity, joint trajectories), plus the gripper width, for the prediction (in
the belief, dashed) and the action (on the robot, solid) overlaid. Seed 000
(§3, fig. 2) reads the hand speed: bell-shaped for a direct movement,
biphasic for a movement through a bounce posture.

The data come from the trace's ``samples`` events (:mod:`architecture.samples`):
joint positions, time and gripper width at the control rate. The hand path is
the forward kinematics of the recorded joints (:mod:`skills.kinematics`), and
its speed the norm of its time derivative. :func:`plot_data` extracts the
arrays, :func:`draw` draws them (matplotlib, Agg: no display needed).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from forethought.architecture.interfaces.errors import Diagnostic, InputError, did_you_mean
from forethought.architecture.samples import PHASES, Samples, samples_of
from forethought.architecture.trace import Trace, read_trace

#: What ``--phase`` may be.
PHASE_CHOICES: tuple[str, ...] = (*PHASES, "both")
#: s: a prediction whose clock is off its state's entry by more is shifted (:func:`_aligned`).
CLOCK_SLACK = 1e-5
#: ``--all``: every state of the episode.
EPISODE = "(episode)"


def hand_speed(time: np.ndarray, tip: np.ndarray) -> np.ndarray:
    """Tangential speed of the hand: the norm of the time derivative of its path.

    Parameters
    ----------
    time : (n,) ndarray, s
        Strictly increasing sample times (need not be evenly spaced).
    tip : (n, 3) ndarray, m
        Hand positions at those times.

    Returns
    -------
    speed : (n,) ndarray, m/s
        Second-order central differences inside, one-sided at the ends
        (``numpy.gradient``); zeros for fewer than two samples.
    """
    time = np.asarray(time, dtype=float)
    tip = np.asarray(tip, dtype=float)
    if tip.shape != (len(time), 3):
        raise ValueError(f"tip: expected shape ({len(time)}, 3), got {tip.shape}")
    if len(time) < 2:
        return np.zeros(len(time))
    if np.any(np.diff(time) <= 0):
        raise ValueError("time: must be strictly increasing")
    velocity = np.gradient(tip, time, axis=0, edge_order=1)
    return np.asarray(np.linalg.norm(velocity, axis=1))


@dataclass(frozen=True)
class PhaseSeries:
    """One phase of the plotted states, concatenated in time.

    ``time`` (n,) s; ``q`` arm -> (n, joints) rad; ``width`` arm -> (n,) m;
    ``tip`` arm -> (n, 3) m (forward kinematics of ``q``); ``speed`` arm -> (n,) m/s.
    """

    time: np.ndarray
    q: Mapping[str, np.ndarray]
    width: Mapping[str, np.ndarray]
    tip: Mapping[str, np.ndarray]
    speed: Mapping[str, np.ndarray]


@dataclass(frozen=True)
class PlotData:
    """What :func:`draw` draws: the state, its phases, where its sub-states start."""

    state: str
    phases: Mapping[str, PhaseSeries]
    boundaries: Sequence[tuple[float, str]]  # (s, path) where each plotted state starts
    joints: Mapping[str, Sequence[str]]  # arm -> joint names, as ArmSpec.joints


def state_paths(trace: Trace) -> list[str]:
    """The states entered in ``trace``, by path, in the order first entered."""
    return list(dict.fromkeys(str(e.get("path")) for e in trace.of("state_enter")))


def resolve_state(trace: Trace, name: str, where: str = "") -> str:
    """The state path ``name`` stands for: a path of the trace, or the end of exactly one.

    An unknown name is an :class:`InputError` listing the known ones, with a did-you-mean.
    """
    paths = state_paths(trace)
    if name in paths:
        return name
    ends = [p for p in paths if p.endswith("/" + name)]
    if len(ends) == 1:
        return ends[0]
    if len(ends) > 1:
        raise InputError("", [Diagnostic(where, 0, 0, (
            f"--state {name}: more than one state ends so: {', '.join(ends)}; "
            "give the whole path"))])
    raise InputError("", [Diagnostic(where, 0, 0, (
        f"--state {name}: no such state in the trace{did_you_mean(name, paths)}; "
        f"its states: {', '.join(paths) or 'none'}"))])


def _aligned(trace: Trace) -> list[Samples]:
    """The trace's samples with each prediction's clock put at its state's entry.

    The belief's clock need not agree with the robot's (an adopted prediction
    ends when the prediction did), so a predicted series is shifted to start
    at the ``sim_time`` of the ``state_enter`` it belongs to; an acted series
    keeps the robot's clock.
    """
    entered: dict[str, float] = {}
    out: list[Samples] = []
    for e in trace.events:
        if e.get("event") == "state_enter" and isinstance(e.get("sim_time"), int | float):
            entered[str(e.get("path"))] = float(e["sim_time"])
        elif e.get("event") == "samples":
            s = samples_of([e])[0]
            start = entered.get(s.path)
            # Within the rounding of the recorded times (1 us) the clocks agree: keep them.
            if s.phase == "predicted" and start is not None and s.n \
                    and abs(start - s.time[0]) > CLOCK_SLACK:
                s = Samples(s.path, s.phase, s.time - s.time[0] + start, s.q, s.width)
            out.append(s)
    return out


def _concatenate(parts: Sequence[Samples], kinematics: Mapping[str, Any]) -> PhaseSeries:
    """One series of consecutive samples; a sample at a time already covered is dropped."""
    arms = list(dict.fromkeys(a for p in parts for a in p.q))
    times: list[float] = []
    q: dict[str, list[np.ndarray]] = {a: [] for a in arms}
    width: dict[str, list[float]] = {a: [] for a in arms}
    for p in parts:
        for i, t in enumerate(p.time):
            if times and t <= times[-1]:
                continue  # the next state starts where the last ended: one sample there
            times.append(float(t))
            for a in arms:
                # An arm a state did not move is absent there: NaN, not a made-up value.
                q[a].append(p.q[a][i] if a in p.q else np.full(kinematics[a].n, np.nan))
                width[a].append(float(p.width[a][i]) if a in p.width else np.nan)
    time = np.asarray(times)
    qs = {a: np.asarray(v, dtype=float).reshape(len(times), -1) for a, v in q.items()}
    tips = {a: _tips(kinematics[a], qs[a]) for a in arms}
    return PhaseSeries(
        time=time,
        q=qs,
        width={a: np.asarray(v) for a, v in width.items() if not np.all(np.isnan(v))},
        tip=tips,
        speed={a: hand_speed(time, tips[a]) for a in arms},
    )


def _tips(kin: Any, q: np.ndarray) -> np.ndarray:
    """Tip positions (n, 3) m of joint rows ``q`` (n, joints); NaN rows stay NaN."""
    out = np.full((len(q), 3), np.nan)
    for i, row in enumerate(q):
        if np.all(np.isfinite(row)):
            out[i] = kin.fk(row)[0]
    return out


def plot_data(trace: Trace, state: str, kinematics: Mapping[str, Any],
              phases: Sequence[str] = PHASES, where: str = "") -> PlotData:
    """The arrays to plot for ``state`` (a path, or :data:`EPISODE` for all) in ``phases``.

    ``kinematics`` maps each arm to its :class:`skills.kinematics.ArmKinematics`.
    A composite state's series is its sub-states' one after another. Raises
    :class:`InputError` (``where`` names the trace) for a trace without
    samples, an unknown state, or a state without samples in ``phases``.
    """
    every = _aligned(trace)
    if not every:
        raise InputError("", [Diagnostic(where, 0, 0, (
            "the trace has no 'samples' events: it was written without them (an older "
            "Forethought, or samples off); run the episode again to plot it"))])
    path = state if state == EPISODE else resolve_state(trace, state, where)
    chosen = [s for s in every
              if path == EPISODE or s.path == path or s.path.startswith(path + "/")]
    series = {ph: _concatenate([s for s in chosen if s.phase == ph], kinematics)
              for ph in phases if any(s.phase == ph for s in chosen)}
    if not series:
        have = list(dict.fromkeys(s.path for s in every if s.phase in phases))
        raise InputError("", [Diagnostic(where, 0, 0, (
            f"--state {state}: no {'/'.join(phases)} samples recorded for '{path}' (a final "
            f"state, a skipped action, or prediction off); states with them: "
            f"{', '.join(have) or 'none'}"))])
    # Where each plotted state starts: on the robot's clock when it acted.
    marks = [s for s in chosen if s.phase == ("acted" if "acted" in series else phases[0])]
    boundaries = [(float(s.time[0]), s.path) for s in marks if s.n] if len(marks) > 1 else []
    joints = {a: tuple(kinematics[a].arm.joints)
              for ph in series.values() for a in ph.q}
    return PlotData(path, series, boundaries, joints)


def draw(data: PlotData, out: str | Path, *, dpi: int = 100) -> None:
    """Draw ``data`` to the image file ``out`` (its suffix picks the format: .png, .svg...)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 8.5))
    FigureCanvasAgg(fig)  # Agg, no display; never pyplot's global state
    # Fixed margins: a constrained layout measures every label and doubles the drawing time.
    grid = fig.add_gridspec(2, 3, left=0.05, right=0.985, bottom=0.07, top=0.92, wspace=0.22,
                            hspace=0.3)
    top, side = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])
    speed, width = fig.add_subplot(grid[0, 2]), fig.add_subplot(grid[1, 2])
    joints = fig.add_subplot(grid[1, 0:2])
    style: dict[str, dict[str, Any]] = {"predicted": {"linestyle": "--", "alpha": 0.8},
                                        "acted": {"linestyle": "-"}}
    colors = [f"C{i}" for i in range(10)]
    last = list(data.phases)[-1]  # the joints' legend names the lines drawn last (solid)
    for phase, s in data.phases.items():
        ls = style[phase]
        for k, arm in enumerate(s.q):
            color = colors[k % 10]
            label = f"{arm} {phase}"
            tip = s.tip[arm]
            top.plot(tip[:, 0], tip[:, 1], color=color, label=label, **ls)
            side.plot(tip[:, 0], tip[:, 2], color=color, label=label, **ls)
            speed.plot(s.time, s.speed[arm], color=color, label=label, **ls)
            if arm in s.width:
                width.plot(s.time, np.asarray(s.width[arm]) * 1000.0, color=color, label=label,
                           **ls)
            for j, name in enumerate(data.joints[arm]):
                joints.plot(s.time, s.q[arm][:, j], color=colors[j % 10],
                            label=f"{arm}:{name}" if phase == last else None,
                            **ls)
    _mark_starts(data, top, side)
    for ax in (speed, width, joints):
        for t, path in data.boundaries:
            ax.axvline(t, color="0.6", linewidth=0.8, linestyle=":")
            ax.annotate(_short(path, data.state), (t, 1.0), xycoords=("data", "axes fraction"),
                        rotation=90, va="top", ha="right", fontsize=7, color="0.4")
    top.set(title="hand path, top view", xlabel="x (m)", ylabel="y (m)", aspect="equal",
            adjustable="datalim")
    side.set(title="hand path, side view", xlabel="x (m)", ylabel="z (m)", aspect="equal",
             adjustable="datalim")
    speed.set(title="hand speed", xlabel="time (s)", ylabel="m/s")
    width.set(title="gripper width", xlabel="time (s)", ylabel="mm")
    joints.set(title="joint positions (solid acted, dashed predicted)", xlabel="time (s)",
               ylabel="rad")
    for ax in (top, speed):
        ax.legend(fontsize=7)
    joints.legend(fontsize=7, ncol=2, loc="best")
    fig.suptitle(f"{data.state}: predicted (dashed) and acted (solid)"
                 if len(data.phases) == 2 else f"{data.state}: {next(iter(data.phases))}")
    fig.savefig(out, dpi=dpi)


def _mark_starts(data: PlotData, top: Any, side: Any) -> None:
    """A dot on the (first arm's) hand path where each plotted sub-state starts."""
    if not data.boundaries:
        return
    s = data.phases.get("acted") or next(iter(data.phases.values()))
    tip = next(iter(s.tip.values()))
    for t, path in data.boundaries:
        i = min(int(np.searchsorted(s.time, t)), len(tip) - 1)
        if not np.all(np.isfinite(tip[i])):
            continue
        top.plot(tip[i, 0], tip[i, 1], "o", color="0.3", markersize=3)
        side.plot(tip[i, 0], tip[i, 2], "o", color="0.3", markersize=3)
        top.annotate(_short(path, data.state), (tip[i, 0], tip[i, 1]), fontsize=7,
                     color="0.3")


def _short(path: str, state: str) -> str:
    return path.removeprefix(state + "/") if state != EPISODE else path


def plot_trace(trace_path: str | Path, state: str, out: str | Path, *,
               phase: str = "both", embodiment: str | None = None) -> PlotData:
    """Read ``trace_path``, plot ``state`` (or :data:`EPISODE`) to ``out``; return the data.

    The embodiment (for the forward kinematics) is the one the trace names,
    or ``embodiment`` (a shipped name or a TOML path) when given.
    """
    from forethought.architecture.embodiment import load_embodiment
    from forethought.skills.kinematics import kinematics_for

    shown = str(trace_path)
    if phase not in PHASE_CHOICES:
        raise InputError(f"--phase {phase}: expected one of {', '.join(PHASE_CHOICES)}")
    if not Path(trace_path).is_file():
        raise InputError("", [Diagnostic(shown, 0, 0, "no such trace file")])
    trace = read_trace(trace_path)
    starts = trace.of("episode_start")
    ref = embodiment or (str(starts[0].get("embodiment")) if starts else None)
    if ref is None:
        raise InputError("", [Diagnostic(shown, 0, 0, (
            "the trace has no episode_start naming its embodiment; pass --embodiment"))])
    try:
        kinematics = kinematics_for(load_embodiment(ref))
    except InputError as err:
        raise InputError("", [Diagnostic(shown, 0, 0, (
            f"cannot load the embodiment '{ref}' for the hand's forward kinematics: "
            f"{err}; pass --embodiment NAME_OR_TOML"))]) from None
    phases = PHASES if phase == "both" else (phase,)
    data = plot_data(trace, state, kinematics, phases, where=shown)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    draw(data, out)
    return data
