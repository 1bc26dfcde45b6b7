"""The signals a skill run is judged by: one flat dict, measured the same way everywhere.

:func:`collect_signals` reads a :class:`~architecture.interfaces.RobotInterface`
after a skill ended. It runs unchanged on the belief robot (to record what is
*predicted*) and on the remote robot (to record what is *perceived*), so the
two dicts have the same keys and units and can be compared channel by channel
(``world_model.compare``). This is the "predict the values of different
sensors" mode of Predict-Act-Perceive (seed 003 §2.1).

Channels (all values plain Python: ``str``, ``bool``, ``float``, ``list[float]``):

==============================  ==========  ============================================
channel                         unit        source
==============================  ==========  ============================================
``outcome``                     --          ``SkillResult.outcome``
``duration``                    s           ``SkillResult.duration`` (simulated)
``object_visible:<name>``       bool        ``observe_objects()[name].visible``
``object_position:<name>``      m, (3,)     vision position; absent when not visible
``object_shape:<name>``         --          ``observe_objects()[name].shape``, only for an
                                            object the task does not declare (an
                                            unforeseen obstacle vision sees)
``object_size:<name>``          m, (k,)     its ``size`` (as ``ObjectSpec.size``), likewise
``object_orientation:<name>``   (4,)        its quaternion ``(x, y, z, w)``, likewise
``gripper_width:<arm>``         m           ``GripperState.width``
``tactile:<arm>``               N, (k,)     ``GripperState.tactile``, one per tactile finger
``wrist_force:<arm>``           N, (3,)     ``ArmState.wrist_wrench[:3]``, world frame
``skill:<key>``                 per skill   every entry of ``SkillResult.signals``
==============================  ==========  ============================================

The ``skill:<key>`` entries are the signals the skill's spec declares
(:class:`~architecture.interfaces.SignalSpec`; unit and comparison kind are
there), plus ``timed_out`` when the framework stopped the skill.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from forethought.architecture.interfaces import RobotInterface, SkillResult

OUTCOME = "outcome"
DURATION = "duration"
SKILL_PREFIX = "skill:"


def channel(kind: str, name: str) -> str:
    """The channel name ``"<kind>:<name>"``, for example ``channel("tactile", "arm")``."""
    return f"{kind}:{name}"


def split_channel(name: str) -> tuple[str, str]:
    """Split a channel name: ``"object_position:cube"`` -> ``("object_position", "cube")``.

    A name without a colon (``"outcome"``) gives ``("outcome", "")``.
    """
    kind, _, rest = name.partition(":")
    return kind, rest


def _plain(value: Any) -> Any:
    """A JSON-friendly copy: numpy scalars and arrays become floats and lists of floats."""
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, np.ndarray | list | tuple):
        return [float(v) for v in np.asarray(value, dtype=float).ravel()]
    return float(value)


def collect_signals(
    robot: RobotInterface,
    result: SkillResult | None,
    arms: Sequence[str],
) -> dict[str, Any]:
    """Measure every channel of ``robot`` (see the module docstring) after a skill run.

    Parameters
    ----------
    robot : RobotInterface
        The belief robot (prediction) or the remote robot (perception).
    result : SkillResult or None
        The run's result; ``None`` measures only the sensor channels (for a
        perception step that follows no skill, such as the first look at the scene).
    arms : sequence of str
        The arms whose gripper and wrist channels to record (the arms the skill
        used, or all arms). An arm without a gripper gets only ``wrist_force``.

    Returns
    -------
    dict
        Channel name -> value, plain Python types (JSON-serialisable).
    """
    state = robot.read_state()
    out: dict[str, Any] = {}
    if result is not None:
        out[OUTCOME] = str(result.outcome)
        out[DURATION] = float(result.duration)
        for key, value in result.signals.items():
            out[SKILL_PREFIX + key] = _plain(value)
    for name, obs in sorted(robot.observe_objects().items()):
        out[channel("object_visible", name)] = bool(obs.visible)
        if obs.visible and obs.pose is not None:
            out[channel("object_position", name)] = _plain(obs.pose.position)
            if obs.shape is not None:  # what vision makes of an object the task lacks
                out[channel("object_shape", name)] = str(obs.shape)
                out[channel("object_size", name)] = _plain(obs.size or ())
                out[channel("object_orientation", name)] = _plain(obs.pose.orientation)
    for arm in arms:
        if arm not in state.arms:
            raise KeyError(
                f"collect_signals: unknown arm '{arm}', the robot has {sorted(state.arms)}")
        out[channel("wrist_force", arm)] = _plain(np.asarray(state.arms[arm].wrist_wrench)[:3])
        gripper = state.grippers.get(arm)
        if gripper is not None:
            out[channel("gripper_width", arm)] = float(gripper.width)
            out[channel("tactile", arm)] = _plain(gripper.tactile)
    return out
