"""Update the belief from what was perceived (the "perceive" step's estimate-and-adapt).

After an action the belief holds the predicted end state (``BeliefWorld.adopt``,
the predict step of a Kalman filter) and the measured robot state
(``BeliefWorld.sync_robot``). :func:`update_belief` then corrects it with the
perceived signals and the surprises the comparison raised (seed 003 §2.1: the
simulation state "is grounded and refined based on the experience in the real
world"; fig. 3.1: level-1 surprises are handled by estimation and adaptation):

* **process noise**: every object's ``position_std`` grows to
  ``sqrt(std^2 + process_std^2)`` once per update (the world may have moved in
  ways the model did not predict);
* **position, nominal**: the vision position is fused with the belief by a
  scalar Kalman gain (:func:`fuse_position`), and ``position_std`` shrinks;
* **position, surprise** (a level-1 or level-3 surprise on
  ``object_position:<name>``): the belief *snaps* to the observation (the
  prediction was wrong, not just uncertain) and ``position_std`` becomes the
  vision noise;
* an object the belief's gripper **holds** is not moved without a surprise:
  vision noise would teleport it into the fingers, while the grip already
  fixes where it is;
* an object not held keeps the belief's height unless vision differs by more
  than ``z_keep``: at the end of a skill it rests on the table or another
  object, whose contact constrains z better than vision, and a noisy z would
  drop it or sink it into its support;
* **mass** of a held object, after a successful skill that raised a
  surprise on a signal it declares of kind ``load`` (lift's ``skill:load``)
  or on ``wrist_force:<arm>``. From the load surprise (the measured weight of
  the held object, N):
  ``m = m_belief + (load_observed - load_predicted) / g``
  (:func:`mass_from_load`). Otherwise from the static wrist force of the arms
  holding it while, in the belief, it touches nothing but their grippers (it
  hangs in the fingers): a held mass ``m`` adds ``(0, 0, -m g)`` to the
  hand-on-arm force, so ``m = m_belief + sum_arms(f_z,predicted -
  f_z,observed) / g`` (:func:`mass_from_wrist_force`); the predicted forces are
  the belief's own readings when the update starts (after ``adopt`` they are
  the prediction's end state) unless ``predicted`` is given. Both are
  differences against the prediction, so any bias the belief reproduces
  cancels;
* **missing**, an object that vision reports not visible while the belief
  has it: it is removed from the belief's physics;
* **unknown**, an object vision sees that the belief does not hold (an
  ``object_visible:<name>`` channel with ``object_shape``, ``object_size``,
  ``object_orientation`` and ``object_position`` of it, the level-3 surprise
  of ``world_model.compare``): it is added as a fixed obstacle where vision
  saw it, with the vision noise as its ``position_std``
  (:meth:`BeliefWorld.add_obstacle`).

Each change is reported as a belief-update event
``{"object", "field", "old", "new", "reason", "how"}``, a mass estimate also with
``std`` (kg, :func:`mass_std`, when the force differences' tolerances are known) (``field`` is
``position``, ``mass`` or ``visible``; ``reason`` the channel that caused it;
``how`` one of ``fused``, ``snapped``, ``estimated``, ``removed``, ``added``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from forethought.architecture.interfaces import Pose, SignalSpec, Surprise
from forethought.architecture.interfaces.geometry import GRAVITY
from forethought.world_model.signals import OUTCOME, SKILL_PREFIX, channel, split_channel

if TYPE_CHECKING:
    from forethought.world_model.belief import BeliefWorld

#: Below this vision std (m) the gain computation would divide by ~0; a noise-free
#: camera is treated as this precise.
MIN_VISION_STD = 1e-4
#: Least mass (kg) a load estimate may give; a near-zero load means "no object", not a feather.
MIN_MASS = 0.01


# --------------------------------------------------------------------------- pure maths


def grow_std(std: float, process_std: float) -> float:
    """Position std after one state's process noise: ``sqrt(std^2 + process_std^2)``, m."""
    return math.sqrt(std * std + process_std * process_std)


def kalman_gain(belief_std: float, observed_std: float) -> float:
    """Scalar gain ``K = b^2 / (b^2 + o^2)`` of a position observation, dimensionless in [0, 1].

    Both standard deviations are per axis, m. ``b = o = 0`` gives 1 (trust the observation).
    """
    b2, o2 = belief_std * belief_std, observed_std * observed_std
    return 1.0 if b2 + o2 == 0.0 else b2 / (b2 + o2)


def fuse_position(
    belief: ArrayLike,
    belief_std: float,
    observed: ArrayLike,
    observed_std: float,
) -> tuple[np.ndarray, float]:
    """Fuse a believed and an observed position with isotropic Gaussian uncertainty.

    Parameters
    ----------
    belief, observed : sequence of float
        (3,) positions, m.
    belief_std, observed_std : float
        Per-axis standard deviations, m.

    Returns
    -------
    position : numpy.ndarray
        (3,) ``belief + K (observed - belief)``, m.
    std : float
        ``sqrt((1 - K) belief_std^2)``, m (never larger than either input std).
    """
    b = np.asarray(belief, dtype=float)
    o = np.asarray(observed, dtype=float)
    if b.shape != (3,) or o.shape != (3,):
        raise ValueError(f"fuse_position: expected two (3,) positions, got {b.shape} and {o.shape}")
    k = kalman_gain(belief_std, observed_std)
    return b + k * (o - b), math.sqrt((1.0 - k) * belief_std * belief_std)


def mass_from_load(
    observed_load: float,
    predicted_load: float | None = None,
    believed_mass: float = 0.0,
    gravity: float = GRAVITY,
    min_mass: float = MIN_MASS,
) -> float:
    """kg: the mass that explains an observed load (a lifted object's weight, N).

    ``believed_mass + (observed_load - predicted_load) / gravity``: the belief
    predicted ``predicted_load`` for ``believed_mass``, and a load grows by
    ``g`` per kg. Without a prediction, ``observed_load / gravity``. Never
    less than ``min_mass``.
    """
    values = (observed_load, believed_mass) if predicted_load is None else \
        (observed_load, predicted_load, believed_mass)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"mass_from_load: loads and mass must be finite, got {values!r}")
    if predicted_load is None:
        return max(abs(observed_load) / gravity, min_mass)
    return max(believed_mass + (observed_load - predicted_load) / gravity, min_mass)


def mass_from_wrist_force(
    believed_mass: float,
    predicted_fz: Sequence[float],
    observed_fz: Sequence[float],
    gravity: float = GRAVITY,
    min_mass: float = MIN_MASS,
) -> float:
    """kg: the mass of a hanging held object from the vertical wrist forces of the arms holding it.

    ``predicted_fz`` and ``observed_fz`` (N, one per holding arm) are the
    vertical hand-on-arm forces (``wrist_force[2]``); a held mass ``m`` adds
    ``-m g`` to their sum, so ``m = believed_mass + sum(predicted - observed) / g``,
    at least ``min_mass``.
    """
    p = np.asarray(predicted_fz, dtype=float)
    o = np.asarray(observed_fz, dtype=float)
    if p.shape != o.shape or not (np.isfinite(p).all() and np.isfinite(o).all()):
        raise ValueError(f"mass_from_wrist_force: expected finite forces of equal shape, got "
                         f"{predicted_fz!r} and {observed_fz!r}")
    return max(believed_mass + float(np.sum(p - o)) / gravity, min_mass)


def mass_std(tolerances: Sequence[float], k: float = 4.0, gravity: float = GRAVITY) -> float:
    """kg: the standard deviation of a mass estimated from force differences.

    Each ``tolerance`` (N) is the comparison's ``k sqrt(sigma_sensor^2 + sigma_floor^2)``
    for one force difference the estimate sums (a load, or one arm's wrist force): the
    spread two runs of the same physics and sensors show although nothing differs.
    Independent, they add in quadrature: ``sqrt(sum(tol^2)) / (k g)``.
    """
    t = np.asarray(tolerances, dtype=float)
    if t.size == 0 or not np.isfinite(t).all() or (t < 0.0).any() or k <= 0.0:
        raise ValueError(f"mass_std: expected finite tolerances >= 0 and k > 0, got "
                         f"{tolerances!r}, k={k!r}")
    return float(np.sqrt(np.sum(t * t))) / (k * gravity)


# --------------------------------------------------------------------------- the update


def _event(obj: str, field: str, old: Any, new: Any, reason: str, how: str) -> dict[str, Any]:
    return {"object": obj, "field": field, "old": old, "new": new, "reason": reason, "how": how}


def _vec(p: Any) -> list[float]:
    return [float(v) for v in p]


def update_belief(
    belief: BeliefWorld,
    observed: Mapping[str, Any],
    surprises: Sequence[Surprise],
    *,
    held: Mapping[str, set[str]] | None = None,
    predicted: Mapping[str, Any] | None = None,
    vision_std: float | None = None,
    process_std: float = 0.001,
    z_keep: float = 0.02,
    signals: Iterable[SignalSpec] = (),
) -> list[dict[str, Any]]:
    """Correct ``belief`` with perceived ``observed`` signals and the ``surprises`` they raised.

    Parameters
    ----------
    belief : BeliefWorld
        Holding the adopted prediction (the prior); edited in place.
    observed : mapping
        Perceived signals (``world_model.signals.collect_signals`` on the robot).
    surprises : sequence of Surprise
        What ``world_model.compare.compare`` found for these signals.
    held : mapping of arm -> set of object names, optional
        Objects held by the belief's grippers; by default asked from the belief.
    predicted : mapping, optional
        The prediction's signals (the predicted wrist forces for the mass
        estimate); by default the belief's readings before it is edited.
    vision_std : float, optional
        m, the vision noise to weigh observations with; by default the
        embodiment's assumed ``noise.vision_position``.
    process_std : float
        m, position std added per update (process noise).
    z_keep : float
        m, a resting object's height follows vision only beyond this difference.
    signals : iterable of SignalSpec
        The declared signals of the skill that ran: a surprise on one of kind
        ``load`` weighs the held object.

    Returns
    -------
    list of dict
        Belief-update events (see the module docstring), in object order.
    """
    if vision_std is None:
        vision_std = belief.embodiment.noise.vision_position
    vision_std = max(float(vision_std), MIN_VISION_STD)
    held_map = belief.held_objects() if held is None else held
    if predicted is None:
        predicted = belief.signals()  # the adopted prediction's end-state readings
    held_all = set().union(*held_map.values()) if held_map else set()
    by_channel: dict[str, Surprise] = {}
    for s in surprises:
        if s.channel not in by_channel or s.level > by_channel[s.channel].level:
            by_channel[s.channel] = s

    events: list[dict[str, Any]] = []
    for name in belief.object_names():
        belief.set_position_std(name, grow_std(belief.position_std(name), process_std))

    for name in belief.object_names():
        vis_ch = channel("object_visible", name)
        pos_ch = channel("object_position", name)
        if vis_ch in observed and not observed[vis_ch]:
            belief.remove(name)
            events.append(_event(name, "visible", True, False, vis_ch, "removed"))
            continue
        if pos_ch not in observed:
            continue
        obs = np.asarray(observed[pos_ch], dtype=float)
        old = np.asarray(belief.object(name).pose.position, dtype=float)
        std = belief.position_std(name)
        surprise = by_channel.get(pos_ch)
        if surprise is not None:
            new, new_std, how = obs.copy(), vision_std, "snapped"
        elif name in held_all:
            continue
        else:
            new, new_std = fuse_position(old, std, obs, vision_std)
            how = "fused"
        # A free object at rest lies on something: its contact fixes z better than vision.
        if name not in held_all and abs(obs[2] - old[2]) <= z_keep:
            new[2] = old[2]
        belief.set_object_position(name, new)
        belief.set_position_std(name, new_std)
        events.append(_event(name, "position", _vec(old), _vec(new), pos_ch, how))

    events += _add_unknown(belief, observed, vision_std)
    if observed.get(OUTCOME, "success") == "success":
        loads = [SKILL_PREFIX + s.name for s in signals if s.kind == "load"]
        events += _update_masses(belief, observed, by_channel, held_map, predicted, loads)
    return events


def _update_masses(
    belief: BeliefWorld,
    observed: Mapping[str, Any],
    by_channel: Mapping[str, Surprise],
    held_map: Mapping[str, set[str]],
    predicted: Mapping[str, Any] | None,
    load_channels: Sequence[str],
) -> list[dict[str, Any]]:
    """Mass events of held objects (see the module docstring, "mass")."""
    events = []
    load = next((by_channel[ch] for ch in load_channels if ch in by_channel), None)
    holders: dict[str, list[str]] = {}
    for arm, names in held_map.items():
        for n in names:
            if belief.is_present(n):
                holders.setdefault(n, []).append(arm)
    for name, arms in sorted(holders.items()):
        wrist = [channel("wrist_force", a) for a in sorted(arms)]
        if load is None and not any(ch in by_channel for ch in wrist):
            continue  # nothing surprising about the weight
        old_mass = belief.object(name).mass
        grip = {lab for a in arms for lab in (f"{a}.finger", f"{a}.robot")}
        hanging = not (belief.contacts(name) - grip)
        fz = [_wrist_fz(ch, by_channel, predicted, observed) for ch in wrist]
        std: float | None = None
        if load is not None and len(holders) == 1:
            new_mass = mass_from_load(float(load.observed), float(load.expected), old_mass)
            reason = load.channel
            std = mass_std([load.tolerance])
        elif hanging and all(f is not None for f in fz):
            pairs = [f for f in fz if f is not None]
            new_mass = mass_from_wrist_force(old_mass, [p for p, _ in pairs], [o for _, o in pairs])
            reason = wrist[0] if len(wrist) == 1 else ",".join(wrist)
            tols = [by_channel[ch].tolerance for ch in wrist if ch in by_channel]
            std = mass_std(tols) if len(tols) == len(wrist) else None
        else:
            continue
        belief.set_mass(name, new_mass)
        event = _event(name, "mass", old_mass, new_mass, reason, "estimated")
        if std is not None:
            event["std"] = std
        events.append(event)
    return events


def _wrist_fz(
    ch: str,
    by_channel: Mapping[str, Surprise],
    predicted: Mapping[str, Any] | None,
    observed: Mapping[str, Any],
) -> tuple[float, float] | None:
    """(predicted, observed) vertical wrist force of one arm, N, or None if unknown."""
    if predicted is not None and ch in predicted and ch in observed:
        return float(predicted[ch][2]), float(observed[ch][2])
    s = by_channel.get(ch)
    if s is not None:
        return float(s.expected[2]), float(s.observed[2])
    return None


def _add_unknown(belief: BeliefWorld, observed: Mapping[str, Any],
                 vision_std: float) -> list[dict[str, Any]]:
    """Events of the objects seen that the belief does not hold, each added as an obstacle."""
    events = []
    for ch in sorted(observed):
        kind, name = split_channel(ch)
        if kind != "object_visible" or not observed[ch] or belief.knows(name):
            continue
        parts = [channel(k, name) for k in ("object_shape", "object_size",
                                            "object_orientation", "object_position")]
        if not all(p in observed for p in parts):
            continue  # seen, but not what it is: nothing to add
        shape, size, quat, pos = (observed[p] for p in parts)
        pose = Pose((float(pos[0]), float(pos[1]), float(pos[2])),
                    (float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])))
        belief.add_obstacle(name, shape, size, pose, vision_std)
        events.append(_event(name, "visible", False, True, ch, "added"))
    return events
