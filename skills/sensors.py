"""Reading a robot's sensors in a skill: wrist force, tactile fingers, running means, slip."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from forethought.architecture.interfaces import (
    EmbodimentSpec,
    GripperCommand,
    GripperSpec,
    RobotCommand,
    RobotState,
)
from forethought.architecture.interfaces.geometry import GRAVITY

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


# --------------------------------------------------------------------------- grip watch

#: A fall of the mean tactile reading by this fraction of its value when the watch began
#: (or was last re-squeezed) is a sign of slip (dimensionless).
TACTILE_DROP = 0.3
#: A change of the gripper width by more than this (m) while holding is a sign of slip.
WIDTH_SLIP = 0.002
#: Consecutive periods a sign must last before it counts (filters sensor noise).
SIGN_PERIODS = 2
#: Each re-squeeze raises the squeeze by at least this factor (capped at the gripper's limit).
RESQUEEZE_FACTOR = 2.0
#: Periods after a re-squeeze before the signs are watched again (the grip settles).
RESQUEEZE_SETTLE = 2
#: Periods of the wrist's held-weight estimate averaged before it is trusted.
WEIGHT_WINDOW = 2
#: Closing speed (m/s) of the width when re-squeezing.
SQUEEZE_SPEED = 0.05


@dataclass
class GripVerdict:
    """What :meth:`GripWatch.check` found this period.

    ``command`` is a re-squeeze to send (None: keep the gripper's command);
    ``failure`` says how the object slipped when the watch could not stop it.
    """

    command: GripperCommand | None = None
    failure: str | None = None


class GripWatch:
    """Watch the grip on a held object for slip, and re-squeeze (during lift and carry).

    Begun with the object held (haptic_grasp's grip). Every period it reads
    the tactile fingers, the width and (when given the pad friction) the wrist:

    * **lost**: any finger below :data:`NO_CONTACT` for
      :data:`~skills.library.vertical.LOST_PERIODS` periods: the object slipped out
      -> :attr:`GripVerdict.failure`;
    * **slipping**: the mean tactile reading fell by :data:`TACTILE_DROP` of its
      reference, or the width moved by more than :data:`WIDTH_SLIP`, for
      :data:`SIGN_PERIODS` periods -> re-squeeze by :data:`RESQUEEZE_FACTOR`;
      a sign that persists with the squeeze at the gripper's limit fails;
    * **too heavy for the squeeze**: with ``friction`` given, the held weight
      ``W = -f_z - m_hand g`` (N, mean of :data:`WEIGHT_WINDOW` periods, once
      ``weigh`` is switched on, i.e. the object no longer rests on anything)
      needs ``safety · W / (2 μ)`` per finger (seed 001 eq. 20, two pads
      sharing a vertical load); more than is squeezed -> re-squeeze to it,
      more than the limit even without the safety factor -> failure.

    Parameters
    ----------
    arm : str
        The arm holding the object.
    gripper : GripperSpec
        Its gripper (force limit, closed width, speed limit).
    state : RobotState
        The state when the watch begins; tactile and width references.
    friction : float or None
        Pad-object friction coefficient, or None to watch tactile and width only.
    hand_mass : float
        Mass (kg) beyond the wrist sensor (the wrist tare).
    safety : float
        Factor on the friction-cone minimum.
    """

    def __init__(self, arm: str, gripper: GripperSpec, state: RobotState, *,
                 friction: float | None = None, hand_mass: float = 0.0,
                 safety: float = 2.0) -> None:
        self.arm = arm
        self.gripper = gripper
        self.friction = friction
        self.hand_mass = hand_mass
        self.safety = safety
        gs = state.grippers[arm]
        touch = np.asarray(gs.tactile, dtype=float)
        self.squeeze = max(float(gs.effort), float(np.mean(touch)) if touch.size else 0.0)
        self._reference(state)
        self.lost = 0
        self.signs = 0
        self.quiet = 0
        self.weigh = False
        self.weights: list[float] = []
        self.resqueezes: list[str] = []

    def _reference(self, state: RobotState) -> None:
        gs = state.grippers[self.arm]
        touch = np.asarray(gs.tactile, dtype=float)
        self.ref_tactile = float(np.mean(touch)) if touch.size else 0.0
        self.ref_width = float(gs.width)

    @property
    def held_weight(self) -> float:
        """The wrist's estimate of the held weight (N), mean of the last periods; 0 before."""
        return mean_recent(self.weights, WEIGHT_WINDOW)

    def _resqueeze(self, force: float, why: str) -> GripperCommand:
        self.squeeze = min(force, self.gripper.max_force)
        self.quiet = RESQUEEZE_SETTLE
        self.signs = 0
        self.resqueezes.append(f"re-squeezed to {self.squeeze:.1f} N ({why})")
        return GripperCommand(width=self.gripper.min_width,
                              speed=min(SQUEEZE_SPEED, self.gripper.max_speed), force=self.squeeze)

    def check(self, state: RobotState, lost_periods: int = 3) -> GripVerdict:
        """One period's verdict (see the class docstring)."""
        gs = state.grippers[self.arm]
        touch = np.asarray(gs.tactile, dtype=float)
        self.weights.append(float(-wrist_force(state, self.arm)[2]) - self.hand_mass * GRAVITY)
        self.lost = self.lost + 1 if bool(np.any(touch < NO_CONTACT)) else 0
        if self.lost >= lost_periods:
            return GripVerdict(failure=f"slip: the object slipped out of the grip (tactile "
                                       f"{np.round(touch, 2).tolist()} N, width "
                                       f"{gs.width * 1000:.1f} mm, squeeze {self.squeeze:.1f} N"
                                       f"{self._history()})")
        if self.quiet > 0:
            self.quiet -= 1
            if self.quiet == 0:
                self._reference(state)
            return GripVerdict()
        if self.weigh and self.friction is not None and len(self.weights) >= WEIGHT_WINDOW:
            w = self.held_weight
            bare = max(w, 0.0) / (2.0 * self.friction)
            if bare > self.gripper.max_force:
                return GripVerdict(failure=f"slip: the held object weighs {w:.1f} N; at pad "
                                           f"friction {self.friction:.2g} it needs {bare:.1f} N "
                                           f"per finger, more than the gripper's "
                                           f"{self.gripper.max_force:.0f} N")
            need = self.safety * bare
            if need > self.squeeze + NO_CONTACT and self.squeeze < self.gripper.max_force:
                # A slipping object weighs only what the friction carries: raise by at least
                # RESQUEEZE_FACTOR, so that a weight held at the cone's edge keeps climbing.
                return GripVerdict(command=self._resqueeze(
                    max(need, RESQUEEZE_FACTOR * self.squeeze), f"the wrist weighs {w:.2f} N held"))
        mean = float(np.mean(touch)) if touch.size else 0.0
        dropped = mean < (1.0 - TACTILE_DROP) * self.ref_tactile
        moved = abs(float(gs.width) - self.ref_width) > WIDTH_SLIP
        self.signs = self.signs + 1 if (dropped or moved) else 0
        if self.signs < SIGN_PERIODS:
            return GripVerdict()
        what = (f"tactile fell to {mean:.1f} N from {self.ref_tactile:.1f} N" if dropped else
                f"width moved {(gs.width - self.ref_width) * 1000:+.1f} mm")
        if self.squeeze >= self.gripper.max_force - 1e-9:
            return GripVerdict(failure=f"slip: {what} with the squeeze at the gripper's limit "
                                       f"{self.gripper.max_force:.0f} N{self._history()}")
        return GripVerdict(command=self._resqueeze(self.squeeze * RESQUEEZE_FACTOR, what))

    def _history(self) -> str:
        return f"; {'; '.join(self.resqueezes)}" if self.resqueezes else ""

    def apply(self, out: RobotCommand | Any, verdict: GripVerdict) -> RobotCommand | Any:
        """``out`` with the verdict's re-squeeze added (a command; anything else unchanged)."""
        if verdict.command is None or not isinstance(out, RobotCommand):
            return out
        return RobotCommand(arms=dict(out.arms), grippers={**out.grippers,
                                                           self.arm: verdict.command})


def watch_held(state: RobotState, arm: str, embodiment: EmbodimentSpec,
               threshold: float = 2.0) -> GripWatch | None:
    """A tactile-and-width :class:`GripWatch` when every tactile finger of ``arm`` holds
    something (each reads more than ``threshold`` N), else None (carry's hook in reach)."""
    gs = state.grippers.get(arm)
    if gs is None or not gs.tactile:
        return None
    try:
        gripper = embodiment.gripper_of(arm)
    except KeyError:
        return None
    if not bool(np.all(np.asarray(gs.tactile, dtype=float) > threshold)):
        return None
    return GripWatch(arm, gripper, state)
