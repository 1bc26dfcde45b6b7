"""VerticalMove: the straight vertical tip move that lift and retreat share."""

from __future__ import annotations

from typing import Any

import numpy as np

from forethought.architecture.interfaces import RobotCommand, RobotState
from forethought.skills.base import Done, Skill
from forethought.skills.commanders import CartesianLine, hold
from forethought.skills.context import arm_kinematics
from forethought.skills.kinematics import tip_error
from forethought.skills.planning import max_step
from forethought.skills.sensors import GripWatch, wrist_force

#: Consecutive periods a finger must read no contact before a held object counts as lost.
LOST_PERIODS = 3
#: Tip error (m) allowed at the end of a vertical move.
END_TOLERANCE = 0.01
#: Longest settle (s) after a vertical move without a post hold.
VERTICAL_SETTLE = 0.5
#: Rise (m) of the tip after which a held object hangs from the fingers (the wrist weighs it).
WEIGH_RISE = 0.001


class VerticalMove(Skill):
    """A straight vertical tip move with optional still holds before and after (lift, retreat).

    Subclasses set ``spec``, ``pre_hold``/``post_hold`` (s) and ``watch_grip``
    and call :meth:`_start` from ``on_start``. While ``watch_grip``, a
    :class:`~skills.sensors.GripWatch` watches the grip for slip and
    re-squeezes; from a rise of :data:`WEIGH_RISE` on it also weighs the held
    object when ``grip_friction`` (the pad-object friction) is set. A slip it
    cannot stop (contact lost on a finger for :data:`LOST_PERIODS` periods, a
    sign of slip at the gripper's limit, a weight beyond it) fails with a
    message that says slip.
    """

    pre_hold = 0.0
    post_hold = 0.0
    watch_grip = False
    grip_friction: float | None = None
    safety = 2.0

    def _start(self, state: RobotState, rise: float, duration: float) -> None:
        arm = self.ctx.arm
        self.kin = arm_kinematics(self.ctx)
        self.q_last = np.asarray(state.arms[arm].q, dtype=float).copy()
        p0, _ = self.kin.fk(self.q_last)
        self.goal = p0 + np.array([0.0, 0.0, rise])
        self.line = CartesianLine(arm, self.kin, self.q_last, self.goal, max(duration, 1e-3),
                                  self.ctx.control_dt, max_step(self.ctx, self.kin))
        self.phase = "pre" if self.pre_hold > 0.0 else "move"
        self.phase_start = state.time
        self.k = 0
        self.fz_post: list[tuple[float, float]] = []
        self.final_error = float("nan")
        self.z0 = float(p0[2])
        self.slipped = False
        self.grip: GripWatch | None = None
        if self.watch_grip:
            self.grip = GripWatch(arm, self.ctx.embodiment.gripper_of(arm), state,
                                  friction=self.grip_friction, hand_mass=self.kin.wrist_mass,
                                  safety=self.safety)

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.grip is None:
            return self._step(state)
        tip, _ = self.kin.fk(np.asarray(state.arms[self.ctx.arm].q, dtype=float))
        self.grip.weigh = float(tip[2]) - self.z0 >= WEIGH_RISE
        verdict = self.grip.check(state, LOST_PERIODS)
        if verdict.failure is not None:
            self.slipped = True
            self.q_last = np.asarray(state.arms[self.ctx.arm].q, dtype=float).copy()
            return Done("failure", f"{self.ctx.path}: {self.spec.name}: {verdict.failure}")
        return self.grip.apply(self._step(state), verdict)

    def notes(self) -> str:
        """What the grip watch did (re-squeezes), for the success message."""
        return "; ".join(self.grip.resqueezes) if self.grip is not None else ""

    def _step(self, state: RobotState) -> RobotCommand | Done:
        arm = self.ctx.arm
        q = np.asarray(state.arms[arm].q, dtype=float)
        self.q_last = q.copy()
        fz = float(wrist_force(state, arm)[2])
        t = state.time - self.phase_start
        if self.phase == "pre":
            if t >= self.pre_hold - 1e-9:
                self.phase, self.phase_start = "move", state.time
            else:
                return hold(arm, self.line.q)
        if self.phase == "move":
            if not self.line.finished(self.k):
                cmd = self.line.command(self.k)
                self.k += 1
                return cmd
            self.phase, self.phase_start = "post", state.time
            t = 0.0
        self.final_error, _ = tip_error(self.kin, q, self.goal)
        if self.post_hold > 0.0:
            if t < self.post_hold - 1e-9:
                self.fz_post.append((t, fz))
                return hold(arm, self.line.q)
        elif self.final_error > END_TOLERANCE and t < VERTICAL_SETTLE - 1e-9:
            return hold(arm, self.line.q)
        if self.final_error > END_TOLERANCE:
            return Done("failure", f"{self.ctx.path}: {self.spec.name}: tip ended "
                                   f"{self.final_error * 1000:.1f} mm from its goal "
                                   f"(tolerance {END_TOLERANCE * 1000:.0f} mm)")
        return Done("success", self.notes())

    def on_halt(self) -> RobotCommand | None:
        return hold(self.ctx.arm, self.q_last)

    def signals(self) -> dict[str, Any]:
        return {"tip_error": self.final_error} if np.isfinite(self.final_error) else {}
