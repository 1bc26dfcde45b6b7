"""release: open the gripper and let go (the last step of seed 003 §3.4.1's test sequence).

Opens to ``width`` (clamped to the gripper's range) at ``speed`` with the
gripper's maximum force. Success once the width is within 5 mm of the
commanded width and every tactile finger reads below 0.5 N. Failure when that
has not happened by the opening time plus a 1 s settle time: the message says
whether the fingers are still short of the width or still touching something.
The arm gets no command: it holds where it is. Signal ``final_width`` (m).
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
from forethought.skills.base import Done, Skill
from forethought.skills.context import gripper_of
from forethought.skills.ports import HAND_PARAM
from forethought.skills.sensors import NO_CONTACT, tactile

#: Width (m) short of the commanded width that counts as open.
WIDTH_TOLERANCE = 0.005
#: Time (s) allowed after the nominal opening time.
SETTLE_TIME = 1.0


class Release(Skill):
    """Open the gripper until it is open and touches nothing (see module docstring)."""

    spec = SkillSpec(
        name="release",
        doc="open the gripper to a width and let go",
        params=(
            ParamSpec("width", "float", "m", 0.08, "opening width", minimum=0.0),
            ParamSpec("speed", "float", "m/s", 0.1, "opening speed of the width", minimum=0.0),
            HAND_PARAM,
        ),
        signals=(SignalSpec("final_width", "recorded", "m", "gripper width at the end"),),
        needs=frozenset({"gripper:parallel"}),
        timeout=10.0,
    )

    def on_start(self, state: RobotState) -> None:
        g = gripper_of(self.ctx)
        self.width: float = min(max(self.params.width, g.min_width), g.max_width)
        self.speed: float = min(max(self.params.speed, 1e-4), g.max_speed)
        self.command = RobotCommand(grippers={self.ctx.arm: GripperCommand(
            width=self.width, speed=self.speed, force=g.max_force)})
        w0 = state.grippers[self.ctx.arm].width
        self.deadline = state.time + abs(self.width - w0) / self.speed + SETTLE_TIME
        self.final_width = float(w0)

    def step(self, state: RobotState) -> RobotCommand | Done:
        gs = state.grippers[self.ctx.arm]
        self.final_width = float(gs.width)
        touch = tactile(state, self.ctx.arm)
        opened = gs.width >= self.width - WIDTH_TOLERANCE
        free = bool(np.all(touch < NO_CONTACT))
        if opened and free:
            return Done("success", f"opened to {gs.width * 1000:.1f} mm")
        if state.time >= self.deadline:
            why = (f"still touching (tactile {np.round(touch, 2).tolist()} N)" if opened else
                   f"width {gs.width * 1000:.1f} mm short of {self.width * 1000:.1f} mm")
            return Done("failure", f"{self.ctx.path}: release: {why}")
        return self.command

    def signals(self) -> dict[str, Any]:
        return {"final_width": self.final_width}
