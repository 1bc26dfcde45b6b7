"""haptic_grasp: close the gripper until the tactile sensors feel the object (seed 003 §3.4.1).

The grasp (``grasp`` = ``auto``, ``top`` or ``side``): the candidate of
:mod:`skills.grasp_choice` whose pose the hand holds (the one the reach states
of the pick went to, see there). The fingers close along its axis (the tip's
y axis, checked to be within 0.15 rad of the grasp's); if they are narrower
than its opening (the object's width plus a margin each side), they first
open to it. No candidate fitting the gripper fails with ``no grasp fits: ...``;
with ``top`` or ``side`` the hand must hold such a grasp; with ``auto`` a hand
at no planned grasp (a task that placed it with offsets of its own) closes
from where it is, as task format v1 did.

Seed 003 §3.4.1's test sequence for the simulated gripper: "The fingers start
closing while the gripper sensor is being read. When the readings indicate
that the fingers have closed around the object, they stop closing." Here:

1. close toward ``min_width`` at ``speed`` with a small force (5 N, at least
   twice ``contact_force``), reading width and tactile sensors each period;
2. when every tactile finger reads more than ``contact_force``: record the
   width (signal ``grasp_width``), then command the grip force ``force`` and
   hold it 0.3 s so it settles -> ``success``; signal ``grip_force`` is the
   mean tactile reading at the end;
3. if the width falls below ``min_width + 2 mm`` without contact on every
   finger -> ``failure`` ("closed on nothing"); no contact within the
   closing time plus 2 s -> ``failure``.

(The seed's last step, opening again, is the ``release`` skill.) The arm
gets no command: it holds where it is.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forethought.architecture.interfaces import (
    GripperCommand,
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.skills.base import Done, Skill
from forethought.skills.context import arm_kinematics, gripper_of
from forethought.skills.grasp_choice import (
    GRASP_CHOICES,
    candidates_for,
    grasp_at_hand,
    gripper_geometry,
    no_fit_reason,
)
from forethought.skills.grasp_planner import Grasp
from forethought.skills.ports import HAND_PARAM
from forethought.skills.sensors import tactile

#: Finger force (N) while closing, before contact.
CLOSING_FORCE = 5.0
#: Time (s) the grip force is held after contact before success.
GRIP_SETTLE = 0.3
#: Width (m) above min_width below which the fingers have closed on nothing.
EMPTY_MARGIN = 0.002
#: Longest time (s) spent opening to the grasp's opening; width (m) short of it that will do.
OPEN_TIME = 1.0
OPEN_SLACK = 0.002


class HapticGrasp(Skill):
    """Close on an object until both tactile fingers feel it, then grip (see module docstring)."""

    spec = SkillSpec(
        name="haptic_grasp",
        doc="close the gripper until the tactile fingers feel contact, then hold a grip force "
            "(seed 003 §3.4.1)",
        params=(
            ParamSpec("object", "object", doc="the object between the fingers"),
            ParamSpec("force", "float", "N", 20.0, "grip force held after contact", minimum=0.0),
            ParamSpec("speed", "float", "m/s", 0.05, "closing speed of the width", minimum=0.0),
            ParamSpec("contact_force", "float", "N", 1.0,
                      "per-finger tactile threshold that means contact", minimum=0.0),
            ParamSpec("grasp", "str", "", "auto", "which grasp of the object the hand holds: "
                      "'auto', 'top' or 'side' (as the reach that brought it there)"),
            HAND_PARAM,
        ),
        signals=(
            SignalSpec("grasp_width", "width", "m",
                       "gripper width when every tactile finger first felt contact"),
            SignalSpec("grip_force", "tactile", "N", "mean tactile reading at the end"),
        ),
        needs=frozenset({"arms>=1", "gripper:parallel", "tactile"}),
        timeout=10.0,
    )

    def _choose(self, state: RobotState) -> None:
        """The grasp the hand holds (``self.grasp``), or ``self.error`` saying why none fits."""
        ctx, p = self.ctx, self.params
        choice: str = p.grasp
        self.grasp: Grasp | None = None
        self.error: str | None = None
        if choice not in GRASP_CHOICES:
            self.error = (f"{ctx.path}: haptic_grasp: grasp '{choice}': expected one of "
                          f"{', '.join(GRASP_CHOICES)}{did_you_mean(choice, GRASP_CHOICES)}")
            return
        name: str = p.object
        try:
            belief = ctx.world.object(name)
            geometry = gripper_geometry(self.gripper)
        except (KeyError, ValueError) as e:
            self.error = f"{ctx.path}: haptic_grasp '{name}': {e.args[0]}"
            return
        grasps = candidates_for(belief, geometry, ctx.world.table_height(),
                                choice)
        if not grasps:
            self.error = f"{ctx.path}: haptic_grasp '{name}': " + no_fit_reason(
                belief, geometry, choice)
            return
        kin = arm_kinematics(ctx)
        tip, r_tip = kin.fk(np.asarray(state.arms[ctx.arm].q, dtype=float))
        self.grasp = grasp_at_hand(grasps, tip, r_tip)
        if self.grasp is None and choice != "auto":
            self.error = (f"{ctx.path}: haptic_grasp '{name}': the hand is at no {choice} grasp "
                          f"of '{name}' (tip at {np.round(tip, 3).tolist()} m); reach it with "
                          f"grasp = {choice} first")

    def on_start(self, state: RobotState) -> None:
        g = gripper_of(self.ctx)
        self.gripper = g
        self._choose(state)
        p = self.params
        self.speed: float = min(p.speed, g.max_speed)
        self.force: float = min(p.force, g.max_force)
        self.contact_force: float = p.contact_force
        self.closing_force = min(max(CLOSING_FORCE, 2.0 * self.contact_force), g.max_force)
        width = state.grippers[self.ctx.arm].width
        # Open first when the fingers are narrower than the grasp's opening.
        self.opening = self.grasp.opening if self.grasp is not None else 0.0
        self.opening_until = (state.time + OPEN_TIME
                              if self.opening > width + OPEN_SLACK else None)
        start = max(width, self.opening)
        self.deadline = (state.time + (OPEN_TIME if self.opening_until is not None else 0.0)
                         + max(start - g.min_width, 0.0) / max(self.speed, 1e-6) + 2.0)
        self.contact_width: float | None = None
        self.contact_time = 0.0
        self.last_tactile = tactile(state, self.ctx.arm)
        self.sent_grip = False
        self.started = False

    def _command(self, force: float) -> RobotCommand:
        return RobotCommand(grippers={self.ctx.arm: GripperCommand(
            width=self.gripper.min_width, speed=max(self.speed, 1e-6), force=max(force, 1e-6))})

    def step(self, state: RobotState) -> RobotCommand | Done:
        arm, g = self.ctx.arm, self.gripper
        gs = state.grippers[arm]
        touch = tactile(state, arm)
        self.last_tactile = touch
        if self.error is not None:
            return Done("failure", self.error)
        if self.opening_until is not None:
            if gs.width < self.opening - OPEN_SLACK and state.time < self.opening_until:
                return RobotCommand(grippers={arm: GripperCommand(
                    width=min(self.opening, g.max_width), speed=g.max_speed,
                    force=self.closing_force)})
            self.opening_until = None
        if self.contact_width is None:
            if len(touch) and bool(np.all(touch > self.contact_force)):
                self.contact_width = float(gs.width)
                self.contact_time = state.time
                self.sent_grip = True
                return self._command(self.force)
            if self.started and gs.width < g.min_width + EMPTY_MARGIN:
                return Done("failure", f"{self.ctx.path}: haptic_grasp: closed on nothing "
                                       f"(width {gs.width * 1000:.1f} mm, tactile "
                                       f"{np.round(touch, 2).tolist()} N)")
            if state.time >= self.deadline:
                return Done("failure", f"{self.ctx.path}: haptic_grasp: no contact on every "
                                       f"finger by width {gs.width * 1000:.1f} mm (tactile "
                                       f"{np.round(touch, 2).tolist()} N)")
            self.started = True
            return self._command(self.closing_force)
        # Gripping: hold the force and let it settle; contact must persist.
        if not bool(np.all(touch > min(self.contact_force, 0.5 * self.force))):
            return Done("failure", f"{self.ctx.path}: haptic_grasp: lost contact while "
                                   f"tightening the grip (tactile {np.round(touch, 2).tolist()} N)")
        if state.time - self.contact_time >= GRIP_SETTLE - 1e-9:
            return Done("success", f"grasped at width {self.contact_width * 1000:.1f} mm")
        return self._command(self.force)

    def on_halt(self) -> RobotCommand | None:
        return None  # keep the fingers' last command: opening could drop a held object

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {"grip_force": float(np.mean(self.last_tactile))
                               if len(self.last_tactile) else 0.0}
        if self.contact_width is not None:
            out["grasp_width"] = self.contact_width
        return out
