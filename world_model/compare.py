"""Compare perceived signals with predicted ones: tolerances and surprise levels.

Each channel of ``world_model.signals`` is compared with its prediction. A
numeric channel is *surprising* when the difference exceeds

.. math::  \\mathrm{tol} = k \\sqrt{\\sigma_{sensor}^2 + \\sigma_{belief}^2 + \\sigma_{floor}^2}

where ``sigma_sensor`` is the sensor noise the embodiment assumes
(``EmbodimentSpec.noise``), ``sigma_belief`` the belief's uncertainty of the
quantity (per-object ``position_std`` for positions) and ``sigma_floor`` a
*model floor*: how far two runs of the same physics may end apart although
nothing hidden differs (the real run's controllers react to noisy sensors, so
contacts start a few control periods earlier or later). For a vector channel
the magnitude is the Euclidean norm of the difference and ``sigma`` is per
axis; ``k = 4`` then keeps a nominal 3-D residual inside with probability
about 0.999 (the 0.999 quantile of a chi distribution with 3 degrees of
freedom is 4.03).

Surprise levels (seed 003, fig. 3.1; DESIGN.md "Predict, act, perceive"):

1. a sensor value outside tolerance (object position, wrist force, tactile,
   gripper width, skill signals such as ``skill:load``): estimate and adapt;
2. an action outcome other than predicted (channel ``outcome``): verify, explore;
3. the world does not fit the model: an object predicted visible and not seen
   (or seen and believed absent, or seen and not in the belief at all: an
   ``object_visible:<name>`` channel the prediction lacks, an unforeseen
   obstacle), an object seen farther than ``far`` from its
   prediction (no plausible correction explains it), or a tactile finger
   that feels contact where none was predicted ("unknown contact").

A channel raises at most one surprise, the highest level that applies.
Channels the prediction or the perception lacks are not compared, nor are
channels listed in :attr:`Tolerances.ignored`. A ``skill:<name>`` channel is
compared by the kind and in the unit its skill declares
(:class:`~architecture.interfaces.SignalSpec`, passed to :func:`compare` as
``signals``); a signal of kind ``recorded``, or not declared, is not compared.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Protocol, cast

import numpy as np

from forethought.architecture.interfaces import EmbodimentSpec, SignalSpec, Surprise
from forethought.world_model.signals import DURATION, OUTCOME, SKILL_PREFIX, split_channel

#: The kinds a channel is compared as (every :data:`~architecture.interfaces.SignalKind`
#: but ``recorded``).
Kind = Literal["position", "tip", "force", "tactile", "width", "load", "duration"]

#: Channel kind -> unit of the sensor channels, for messages (a skill's signal has its own).
UNITS: Mapping[str, str] = {
    "position": "m", "tip": "m", "force": "N", "tactile": "N", "width": "m", "load": "N",
    "duration": "s",
}


@dataclass(frozen=True)
class ModelFloors:
    """How far two runs of the same physics may differ per channel kind (absolute + relative).

    The floor of a channel is ``absolute + relative * |expected|``. Defaults were
    measured with nominal episodes (belief noise-free, reality with 2 mm vision
    and 0.2 N force noise); see docs/world-model.md.
    """

    position: float = 0.003  # m: objects settle, fingers nudge them
    tip: float = 0.003  # m: final tip error of a motion (proprioception, no vision)
    # N: wrist force while contacts start or end a period apart. Until the wrist averaged
    # contact forces over the control period and place ended with the object hanging just
    # clear, the end of place was the widest nominal residual (4.7 N at |f| = 8.5 N, 0.90 of
    # this tolerance). Now it is haptic_grasp's: over 40 nominal pick_and_place episodes
    # (panda, iiwa_wsg50, dual_panda with primary on either arm; seeds 0-9) at most 0.52 of
    # this tolerance (0.61 with 1.0 N); 1.2 N is kept because with 1.0 N the heavy-object
    # grasp and lift residuals come within 0.92-0.96 of the tolerance.
    force: float = 1.2
    force_relative: float = 0.01
    tactile: float = 0.5  # N: contact solver noise of a pinch
    tactile_relative: float = 0.02
    width: float = 0.001  # m: finger penetration, a stop one period late
    load: float = 0.2  # N: the load is a difference of two averaged wrist forces
    load_relative: float = 0.05
    duration: float = 0.1  # s: event-terminated skills stop a few periods apart
    duration_relative: float = 0.05


@dataclass(frozen=True)
class Tolerances:
    """Per-channel tolerances from assumed sensor noise, belief uncertainty and model floors.

    Build it with :meth:`from_embodiment`; ``position_std`` maps object names
    to the belief's position standard deviation (m); objects not listed use
    ``default_position_std``.
    """

    vision_position: float = 0.002  # m, assumed vision noise per axis
    force: float = 0.2  # N, assumed wrist-force and tactile noise
    width: float = 0.0  # m, assumed gripper-width noise
    position_std: Mapping[str, float] = field(default_factory=dict)
    default_position_std: float = 0.0
    floors: ModelFloors = field(default_factory=ModelFloors)
    k: float = 4.0
    far: float = 0.15  # m, beyond this an object position is level 3
    contact_threshold: float = 1.0  # N, a tactile reading at least this means contact
    #: Channels not compared: exact names ("wrist_force:arm") or kinds ("wrist_force").
    ignored: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        for name in ("vision_position", "force", "width", "default_position_std", "k", "far",
                     "contact_threshold"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"Tolerances.{name}: expected a finite value >= 0, got {v!r}")

    @classmethod
    def from_embodiment(
        cls,
        embodiment: EmbodimentSpec,
        position_std: Mapping[str, float] | None = None,
        **overrides: Any,
    ) -> Tolerances:
        """Tolerances from the embodiment's assumed sensor noise (``EmbodimentSpec.noise``).

        The gripper width is the sum of two finger joints, so its noise is
        ``2 * noise.joint_position`` (prismatic joints, m).
        """
        noise = embodiment.noise
        base = cls(
            vision_position=noise.vision_position,
            force=noise.force,
            width=2.0 * noise.joint_position,
            position_std=dict(position_std or {}),
        )
        return replace(base, **overrides) if overrides else base

    def with_position_std(self, position_std: Mapping[str, float]) -> Tolerances:
        """A copy with the belief's current per-object position uncertainty."""
        return replace(self, position_std=dict(position_std))

    # ------------------------------------------------------------------ per kind

    def _tol(self, *sigmas: float) -> float:
        return self.k * math.sqrt(sum(s * s for s in sigmas))

    def object_position(self, name: str) -> float:
        """m, tolerance on the norm of an object's position difference."""
        belief = self.position_std.get(name, self.default_position_std)
        return self._tol(self.vision_position, belief, self.floors.position)

    def of_kind(self, kind: Kind, expected: float = 0.0) -> float:
        """Tolerance of a channel kind given the expected magnitude (for relative floors)."""
        f = self.floors
        e = abs(expected)
        if kind == "position":  # a skill's position signal, measured like vision
            return self._tol(self.vision_position, f.position)
        if kind == "tip":
            return self._tol(f.tip)
        if kind == "force":
            return self._tol(self.force, f.force + f.force_relative * e)
        if kind == "tactile":
            return self._tol(self.force, f.tactile + f.tactile_relative * e)
        if kind == "width":
            return self._tol(self.width, f.width)
        if kind == "load":
            return self._tol(self.force, f.load + f.load_relative * e)
        if kind == "duration":
            return self._tol(f.duration + f.duration_relative * e)
        raise ValueError(
            f"Tolerances.of_kind: unknown kind '{kind}', expected one of {sorted(UNITS)}")

    def kind_of(self, channel: str,
                signals: Mapping[str, SignalSpec] | None = None) -> Kind | None:
        """The kind a numeric channel is compared as, or None when it is not compared.

        ``signals`` are the declared signals of the state's skill by name (a
        ``skill:<name>`` channel takes its kind from them).
        """
        if channel == DURATION:
            return "duration"
        if channel.startswith(SKILL_PREFIX):
            spec = (signals or {}).get(channel[len(SKILL_PREFIX):])
            if spec is None or not spec.compared:
                return None
            return cast(Kind, spec.kind)  # every compared SignalKind is a Kind
        kind, _ = split_channel(channel)
        return {
            "object_position": "position",
            "wrist_force": "force",
            "tactile": "tactile",
            "gripper_width": "width",
        }.get(kind)  # type: ignore[return-value]


# --------------------------------------------------------------------------- pure maths


def difference_magnitude(expected: Any, observed: Any) -> float:
    """Euclidean norm of ``observed - expected`` (scalars: absolute difference), same unit.

    Raises ValueError when the shapes differ (for example a tactile list of
    another length), naming both.
    """
    e = np.atleast_1d(np.asarray(expected, dtype=float))
    o = np.atleast_1d(np.asarray(observed, dtype=float))
    if e.shape != o.shape:
        raise ValueError(f"cannot compare values of shapes {e.shape} and {o.shape}: "
                         f"{expected!r} vs {observed!r}")
    return float(np.linalg.norm(o - e))


def unknown_contacts(
    expected: Any, observed: Any, threshold: float, tolerance: float
) -> list[int]:
    """Indices of fingers that feel contact where none was predicted.

    A finger's contact is unknown when its predicted reading is below
    ``threshold`` (N) and the observed one exceeds both ``threshold`` and the
    predicted value by more than ``tolerance`` (N).
    """
    e = np.atleast_1d(np.asarray(expected, dtype=float))
    o = np.atleast_1d(np.asarray(observed, dtype=float))
    if e.shape != o.shape:
        raise ValueError(f"tactile readings of different lengths: {expected!r} vs {observed!r}")
    return [i for i in range(e.size)
            if e[i] < threshold and o[i] > max(threshold, e[i] + tolerance)]


def _fmt(v: Any) -> str:
    if isinstance(v, list | tuple):
        return "[" + ", ".join(f"{float(x):.4g}" for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.4g}"
    return repr(v)


# --------------------------------------------------------------------------- compare


class HasPositionStds(Protocol):
    """Anything that reports per-object position uncertainty (the belief world)."""

    def position_stds(self) -> Mapping[str, float]: ...


def compare(
    state: str,
    predicted: Mapping[str, Any],
    observed: Mapping[str, Any],
    tol: Tolerances,
    *,
    beliefs: HasPositionStds | None = None,
    signals: Iterable[SignalSpec] = (),
) -> list[Surprise]:
    """Surprises of one state: every channel of ``observed`` that contradicts ``predicted``.

    Parameters
    ----------
    state : str
        The state (tree path or id) the surprises are reported for.
    predicted, observed : mapping
        Signals from :func:`world_model.signals.collect_signals` on the belief
        robot (prediction) and on the robot (perception).
    tol : Tolerances
        Per-channel tolerances (see the module docstring).
    beliefs : optional
        The belief world: its current ``position_stds()`` replace
        ``tol.position_std`` (the uncertainty the prediction started from).
    signals : iterable of SignalSpec
        The declared signals of the state's skill (``SkillSpec.signals``): the
        kind and unit each ``skill:<name>`` channel is compared in.

    Returns
    -------
    list of Surprise
        Ordered by channel name; empty when everything is within tolerance.
    """
    if beliefs is not None:
        tol = tol.with_position_std(beliefs.position_stds())
    declared = {s.name: s for s in signals}
    out: list[Surprise] = []
    # An object seen that the belief does not hold at all: predicted as not there.
    unknown = {ch: False for ch in set(observed) - set(predicted)
               if split_channel(ch)[0] == "object_visible" and observed[ch]}
    expected = {**predicted, **unknown}
    for ch in sorted(set(expected) & set(observed)):
        if ch in tol.ignored or split_channel(ch)[0] in tol.ignored:
            continue
        s = _compare_channel(state, ch, expected[ch], observed[ch], tol, declared)
        if s is not None:
            out.append(s)
    return out


def _compare_channel(state: str, ch: str, exp: Any, obs: Any, tol: Tolerances,
                     declared: Mapping[str, SignalSpec]) -> Surprise | None:
    kind, name = split_channel(ch)
    if ch == OUTCOME:
        if str(exp) == str(obs):
            return None
        return Surprise(state, 2, ch, exp, obs, 1.0, 0.0,
                        f"outcome '{obs}' where '{exp}' was predicted")
    if kind == "object_visible":
        if bool(exp) == bool(obs):
            return None
        what = "missing: predicted visible, not observed" if exp else \
            "unexpected: observed, believed absent or not known at all"
        return Surprise(state, 3, ch, bool(exp), bool(obs), 1.0, 0.0, f"object '{name}' {what}")
    k = tol.kind_of(ch, declared)
    if k is None:
        return None
    if kind == "object_position":
        t = tol.object_position(name)
        mag = difference_magnitude(exp, obs)
        if mag > tol.far:
            return Surprise(state, 3, ch, exp, obs, mag, tol.far,
                            f"object '{name}' observed {mag:.3f} m from its prediction, beyond "
                            f"any plausible correction ({tol.far:.3f} m)")
        if mag > t:
            return Surprise(state, 1, ch, exp, obs, mag, t,
                            f"object '{name}' {mag * 1000:.1f} mm from its prediction "
                            f"(tolerance {t * 1000:.1f} mm)")
        return None
    if k == "tactile":
        e = np.atleast_1d(np.asarray(exp, dtype=float))
        o = np.atleast_1d(np.asarray(obs, dtype=float))
        t = tol.of_kind("tactile", float(np.max(np.abs(e))) if e.size else 0.0)
        fingers = unknown_contacts(e, o, tol.contact_threshold, t)
        mag = float(np.max(np.abs(o - e))) if e.size == o.size and e.size else \
            difference_magnitude(e, o)
        if fingers:
            return Surprise(state, 3, ch, _plain_list(e), _plain_list(o), mag, t,
                            f"unknown contact on finger(s) {fingers} of '{name}': "
                            f"{_fmt(_plain_list(o))} N where {_fmt(_plain_list(e))} N "
                            "was predicted")
        if mag > t:
            return Surprise(state, 1, ch, _plain_list(e), _plain_list(o), mag, t,
                            f"tactile of '{name}' {_fmt(_plain_list(o))} N, predicted "
                            f"{_fmt(_plain_list(e))} N (max difference {mag:.3g} > {t:.3g} N)")
        return None
    mag = difference_magnitude(exp, obs)
    t = tol.of_kind(k, float(np.linalg.norm(np.asarray(exp, dtype=float))))
    if mag <= t:
        return None
    unit = declared[name].unit if ch.startswith(SKILL_PREFIX) else UNITS[k]
    return Surprise(state, 1, ch, exp, obs, mag, t,
                    f"{ch}: observed {_fmt(obs)} {unit}, predicted {_fmt(exp)} {unit} "
                    f"(difference {mag:.4g} > {t:.4g} {unit})")


def _plain_list(a: np.ndarray) -> list[float]:
    return [float(v) for v in a]


def max_level(surprises: list[Surprise]) -> int:
    """The highest level among ``surprises``, 0 when there are none."""
    return max((s.level for s in surprises), default=0)
