"""reach: move the tip to a top-down grasp pose at a target (seed 000 §2.2).

Grasp geometry (top-down). The tip frame (the arm's ``tip_frame``, the
grasp point between the fingers: ``panda_grasptarget`` on the Panda,
``wsg50_grasptarget`` on the iiwa with its WSG-50) gets the orientation::

    R = Rz(yaw_target + yaw) · Rx(π)

so its z axis points down (world −z) and it is then turned by
``yaw_target + yaw`` about world z, where ``yaw_target`` is the yaw of the
target's believed quaternion (object) or of the marker's pose. The model file
must give the tip frame this convention: z out of the gripper, the fingers
closing along its y axis, which at a total yaw of 0 is world ±y.
A parallel gripper is symmetric under a half turn, so the posture problem also
accepts the yaw + π branch and keeps whichever is nearer the current posture.
The tip position is the target's position plus ``offset`` (world frame).

Plan (on start): the final posture solves Pa (seed 000 eq. 6-10, see
:mod:`skills.posture`); the joints follow the minimum-jerk direct movement of
eq. 4 over ``duration`` (lengthened if a joint would exceed the velocity
limits, which the robot's arbitrator enforces); the tip and fingers are
checked against the table at 21 instants, and a bounce (eq. 5, posture from
Pb, eq. 11-15) is added when they dip below it (the check knows nothing of
a held object: carry it high, as the shipped tasks do). Run: one trajectory point per
control period (position and velocity), then hold the final posture up to
0.5 s until the tip is within ``tolerance`` of the target.

Outcomes: ``success``; ``failure`` (no posture or path, or the tip did not
settle within tolerance: the message gives the error); ``contact`` when
``guarded`` and the wrist force deviates from its value at the start by more
than ``contact_force`` (norm of the force part of the wrist wrench). The
gripper's command is left as it is.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forethought.architecture.interfaces import (
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.skills.base import Done, Skill
from forethought.skills.commanders import JointMotion, hold
from forethought.skills.context import arm_kinematics, lookup_target
from forethought.skills.kinematics import tip_error
from forethought.skills.planning import MotionPlan, plan_to_pose
from forethought.skills.ports import HAND_PARAM, TIP_ERROR
from forethought.skills.posture import grasp_rotation
from forethought.skills.sensors import GripWatch, watch_held, wrist_force

#: Longest time (s) the final posture is held waiting for the tip to settle.
SETTLE_TIME = 0.5


class Reach(Skill):
    """Approach a target with the tip in a top-down grasp pose (see module docstring)."""

    spec = SkillSpec(
        name="reach",
        doc="move the tip to a top-down grasp pose at a target (minimum-jerk, seed 000)",
        params=(
            ParamSpec("target", "target", doc="the object or marker to approach"),
            ParamSpec("offset", "vec3", "m", (0.0, 0.0, 0.0),
                      "offset of the grasp point from the target's position, world frame"),
            ParamSpec("yaw", "float", "rad", 0.0, "gripper yaw about world z, added to the "
                      "target's yaw"),
            ParamSpec("duration", "float", "s", 2.0, "minimum-jerk movement time (seed 000 "
                      "eq. 4)", minimum=0.1),
            ParamSpec("guarded", "bool", "", False, "stop with outcome 'contact' when the "
                      "wrist force changes by more than contact_force"),
            ParamSpec("contact_force", "float", "N", 8.0, "wrist force change that means "
                      "contact (guarded only)", minimum=0.0),
            ParamSpec("tolerance", "float", "m", 0.01, "final tip position error allowed "
                      "for success", minimum=0.0),
            HAND_PARAM,
        ),
        signals=(
            TIP_ERROR,
            SignalSpec("planned_duration", "duration", "s",
                       "duration of the planned trajectory (lengthened to respect joint limits)"),
            SignalSpec("lengthened", "recorded", "", "1.0 when the planner lengthened the "
                       "movement, else 0.0"),
            SignalSpec("bounce", "recorded", "", "1.0 when the plan has a bounce posture to "
                       "clear the table, else 0.0"),
        ),
        needs=frozenset({"arms>=1"}),
        outcomes=("success", "failure", "contact"),
        timeout=10.0,
    )

    def on_start(self, state: RobotState) -> None:
        ctx, arm = self.ctx, self.ctx.arm
        self.kin = arm_kinematics(ctx)
        self.q_last = np.asarray(state.arms[arm].q, dtype=float).copy()
        self.f0 = wrist_force(state, arm)
        # Carrying (every tactile finger holds something): watch the grip for slip.
        self.grip: GripWatch | None = watch_held(state, arm, ctx.embodiment)
        p = self.params
        self.guarded: bool = p.guarded
        self.contact_force: float = p.contact_force
        self.tolerance: float = p.tolerance
        self.error: str | None = None
        self.motion: JointMotion | None = None
        self.plan: MotionPlan | None = None
        self.k = 0
        self.settle_start: float | None = None
        self.final_error = float("nan")
        name: str = p.target
        try:
            target, yaw_t, _ = lookup_target(ctx.world, name)
        except KeyError as e:
            self.error = f"{ctx.path}: reach: {e.args[0]}"
            return
        self.position = target + p.offset
        self.rotation = grasp_rotation(yaw_t + p.yaw)
        self.plan = plan_to_pose(ctx, self.kin, self.q_last, self.position, self.rotation,
                                 p.duration, table_z=ctx.world.table_height())
        if self.plan.trajectory is None:
            self.error = f"{ctx.path}: reach '{name}': {self.plan.message}"
            return
        self.motion = JointMotion(arm, self.plan.trajectory, ctx.control_dt,
                                  self.kin.lower, self.kin.upper)

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.grip is None:
            return self._step(state)
        verdict = self.grip.check(state)  # a slip while carrying (skills.sensors.GripWatch)
        if verdict.failure is not None:
            self.q_last = np.asarray(state.arms[self.ctx.arm].q, dtype=float).copy()
            return Done("failure", f"{self.ctx.path}: reach: {verdict.failure}")
        return self.grip.apply(self._step(state), verdict)

    def _step(self, state: RobotState) -> RobotCommand | Done:
        arm = self.ctx.arm
        q = np.asarray(state.arms[arm].q, dtype=float)
        self.q_last = q.copy()
        if self.error is not None or self.motion is None:
            return Done("failure", self.error or "reach: no plan")
        if self.guarded:
            df = float(np.linalg.norm(wrist_force(state, arm) - self.f0))
            if df > self.contact_force:
                return Done("contact", f"{self.ctx.path}: reach stopped: wrist force changed by "
                                       f"{df:.1f} N (> contact_force {self.contact_force:.1f} N)")
        if not self.motion.finished(self.k):
            cmd = self.motion.command(self.k)
            self.k += 1
            return cmd
        if self.settle_start is None:
            self.settle_start = state.time
        self.final_error, _ = tip_error(self.kin, q, self.position)
        if self.final_error <= self.tolerance:
            return Done("success", self._notes())
        if state.time - self.settle_start >= SETTLE_TIME - 1e-9:
            return Done("failure", f"{self.ctx.path}: reach: tip error "
                                   f"{self.final_error * 1000:.1f} mm after settling "
                                   f"{SETTLE_TIME:.1f} s exceeds the tolerance "
                                   f"{self.tolerance * 1000:.1f} mm. {self._notes()}".strip())
        return self.motion.command(self.k)

    def _notes(self) -> str:
        return "; ".join(self.plan.notes) if self.plan is not None else ""

    def on_halt(self) -> RobotCommand | None:
        return hold(self.ctx.arm, self.q_last)

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if np.isfinite(self.final_error):
            out["tip_error"] = self.final_error
        if self.plan is not None and self.plan.trajectory is not None:
            out["planned_duration"] = self.plan.trajectory.duration
            out["lengthened"] = 1.0 if self.plan.lengthened else 0.0
            out["bounce"] = 1.0 if self.plan.bounced else 0.0
        return out
