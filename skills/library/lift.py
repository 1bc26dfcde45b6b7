"""lift: raise the held object straight up and weigh it.

The tip moves straight up along world z on a Cartesian minimum-jerk profile
(seed 000 eq. 4 applied to the tip position), a few damped-least-squares
iterations per control period keeping the start orientation, so the path
stays vertical (:class:`~skills.library.vertical.VerticalMove`). The grip
command is left as haptic_grasp set it.

1. hold still 0.2 s (the grip settles while the object still rests on the table);
2. rise by ``height`` over ``duration``;
3. hold still 0.3 s and average the vertical wrist force over its last 0.2 s
   (after the swing of stopping dies down);
4. signal ``load`` = −(force held) − (hand mass from the model file) · g: the
   held object's weight (N). The wrist wrench is the force the hand exerts on
   the arm (simulator/sensors.py), so a held mass m adds (0, 0, −m g) and a
   believed mass m predicts a load of m g.

Why the hand's model mass and not the reading before the lift as the tare: in
PyBullet (as on a real table), gripping an object that rests on the table lets
the table carry part of the hand through the object (measured: 1.7 N up on a
gripped 0.1 kg cube, 4.8 N on a 0.3 kg one), so "before minus after" comes out
near 1.7-1.8 m g with a bias that grows with the mass, while the model tare
gives m g (0.981 N and 2.943 N; tests/test_skills_physics.py).

Grip watch (:class:`~skills.sensors.GripWatch`, where tactile fingers exist):
from a rise of 1 mm on, the wrist weighs the held object; when its weight
needs more squeeze than is commanded (``safety · W / (2 μ)`` per finger, the
pad-object friction μ from the belief, seed 001 eq. 20), or the tactile
reading drops or the width moves (signs of slip), the gripper re-squeezes.
Fails with a message that says slip when a finger loses contact for three
periods in a row (the object slipped out), when the signs persist at the
gripper's force limit, or when the weight needs more than the limit; the
``load`` signal is then the weight the wrist felt last (what was held).
Fails too when the tip ends more than 1 cm from the lift height.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from forethought.architecture.interfaces import ParamSpec, RobotState, SignalSpec, SkillSpec
from forethought.architecture.interfaces.geometry import GRAVITY
from forethought.skills.grip_force import contact_friction
from forethought.skills.library.vertical import VerticalMove
from forethought.skills.ports import HAND_PARAM, TIP_ERROR

#: Time (s) the arm holds still before lifting, for the grip to settle.
PRE_HOLD = 0.2
#: Time (s) the arm holds still after lifting; the load is averaged over its last LOAD_WINDOW s.
POST_HOLD = 0.3
LOAD_WINDOW = 0.2


class Lift(VerticalMove):
    """Lift a held object straight up and weigh it (see module docstring)."""

    spec = SkillSpec(
        name="lift",
        doc="lift the held object straight up and measure its weight (signal 'load', N)",
        params=(
            ParamSpec("object", "object", doc="the held object (its load is measured)"),
            ParamSpec("height", "float", "m", 0.15, "how far the tip rises", minimum=0.0),
            ParamSpec("duration", "float", "s", 1.5, "minimum-jerk movement time", minimum=0.1),
            HAND_PARAM,
        ),
        signals=(
            TIP_ERROR,
            SignalSpec("load", "load", "N", "weight of the held object, from the wrist force "
                       "after the lift"),
        ),
        needs=frozenset({"arms>=1"}),
        timeout=10.0,
    )
    pre_hold = PRE_HOLD
    post_hold = POST_HOLD

    def on_start(self, state: RobotState) -> None:
        # Watch the grip only where tactile fingers exist.
        grippers = state.grippers
        self.watch_grip = self.ctx.arm in grippers and bool(grippers[self.ctx.arm].tactile)
        if self.watch_grip:
            try:
                held = self.ctx.world.object(self.params.object)
            except KeyError:
                self.grip_friction = None  # watch tactile and width only
            else:
                self.grip_friction = contact_friction(
                    held.friction, self.ctx.embodiment.gripper_of(self.ctx.arm).finger_friction)
        self._start(state, self.params.height, self.params.duration)

    def signals(self) -> dict[str, Any]:
        out = super().signals()
        if self.slipped and self.grip is not None:
            out["load"] = self.grip.held_weight
            return out
        window = [f for t, f in self.fz_post if t >= POST_HOLD - LOAD_WINDOW - 1e-9]
        if window:
            out["load"] = float(-np.mean(window) - self.kin.wrist_mass * GRAVITY)
        return out
