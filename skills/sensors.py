"""Reading a robot's sensors in a skill: wrist force, tactile fingers, running means."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from forethought.architecture.interfaces import RobotState

#: A tactile finger reading below this (N) means the finger touches nothing.
NO_CONTACT = 0.5


def wrist_force(state: RobotState, arm: str) -> np.ndarray:
    """Force part (3,) N, world frame, of the wrist wrench (what the hand exerts on the arm)."""
    return np.asarray(state.arms[arm].wrist_wrench, dtype=float)[:3].copy()


def tactile(state: RobotState, arm: str) -> np.ndarray:
    """Tactile readings (k,) N of the arm's gripper, one per tactile finger."""
    return np.asarray(state.grippers[arm].tactile, dtype=float)


def mean_recent(values: Sequence[float], n: int) -> float:
    """Mean of the last ``n`` values (all when fewer).

    Parameters
    ----------
    values : sequence of float
        Readings, oldest first.
    n : int
        How many of the newest to average.

    Returns
    -------
    float
        The mean, 0.0 when ``values`` is empty.
    """
    tail = list(values)[-n:]
    return float(np.mean(tail)) if tail else 0.0
