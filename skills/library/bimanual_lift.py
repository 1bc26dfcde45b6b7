"""bimanual_lift: both hands lift the object they hold together straight up, and weigh it.

Hand ports ``first`` and ``second``. Each hand runs ``lift``
(:class:`skills.library.lift.Lift`, imported: a straight vertical minimum-jerk
line of the tip, the grip watched for slip, the held weight from the wrist
after a still hold) with the same height and duration, side by side
(:class:`skills.two_hands.SideBySide`), so the two tips rise on the same time
law and the hands keep their relative pose. A minimal two-hand lift: carrying
with both hands is ``bimanual_transport``'s.

``success`` when both lifts succeed and each hand carries at least
``min_share`` of the summed load, when given (:data:`MIN_SHARE` says why
it is not checked by default); otherwise ``failure`` naming the hand (a slip) or the shares.
Signals: ``load`` (N, the summed weight both wrists carry, compared as a
load: the world model's mass estimate reads the first load signal a skill
declares, and the whole object's weight is what it needs, ``m = m_belief +
(load_observed - load_predicted) / g``), recorded ``load_first`` /
``load_second`` (N, each wrist's share) and ``load_share`` (first / sum). The
shares are recorded, not compared: how two stiff grips on one object split
its weight is statically indeterminate (the pads' torsional friction carries
the difference), so it says nothing about the object that the sum does not.
"""

from __future__ import annotations

from typing import Any

from forethought.architecture.interfaces import (
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.skills.base import Done, Skill
from forethought.skills.library.lift import Lift
from forethought.skills.two_hands import SideBySide

PORTS = ("first", "second")
#: Default least share of the load per hand: 0, not checked. Two stiff grips on one object
#: share its weight as their contacts' torsional friction lets them (statically
#: indeterminate), not as the grasp points' symmetry says: measured in PyBullet on
#: bimanual_carry.xml's box with grasps symmetric about its centre to 0.1 mm, 0.28/0.72 at
#: the believed 0.8 kg, 0.22-0.43 after the hands centred on a box five times heavier, and
#: -0.18 (the first hand pushing up) in a belief whose two arms were synced to hands that
#: had centred 3 mm (issue 8). A task that wants a share says so with ``min_share``.
MIN_SHARE = 0.0


class BimanualLift(Skill):
    """Lift an object held by two hands straight up (see module docstring)."""

    spec = SkillSpec(
        name="bimanual_lift",
        doc="both hands lift the object they hold straight up on one time law and weigh "
            "each hand's share",
        params=(
            ParamSpec("object", "object", doc="the object both hands hold"),
            ParamSpec("height", "float", "m", 0.05, "how far both tips rise", minimum=0.0),
            ParamSpec("duration", "float", "s", 2.0, "minimum-jerk movement time",
                      minimum=0.1),
            ParamSpec("min_share", "float", "", MIN_SHARE, "least share of the summed load "
                      "each hand must carry", minimum=0.0, maximum=0.5),
        ),
        hands=PORTS,
        signals=(
            SignalSpec("load", "load", "N", "the weight both wrists carry together"),
            SignalSpec("load_first", "recorded", "N", "the first hand's share of the weight"),
            SignalSpec("load_second", "recorded", "N", "the second hand's share of the weight"),
            SignalSpec("load_share", "recorded", "", "first hand's load over the sum"),
        ),
        needs=frozenset({"arms>=2", "wrist_wrench"}),
        timeout=15.0,
    )

    def on_start(self, state: RobotState) -> None:
        p = self.params
        self.lifts = {port: Lift({"object": p.object, "height": p.height,
                                  "duration": p.duration},
                                 self.ctx.for_arm(self.ctx.arm_of(port)))
                      for port in PORTS}
        self.phase = SideBySide(self.lifts)
        self.loads: dict[str, float] = {}

    def step(self, state: RobotState) -> RobotCommand | Done:
        out = self.phase.step(state)
        if not isinstance(out, Done):
            return out
        for port, lift in self.lifts.items():
            load = lift.signals().get("load")
            if load is not None:
                self.loads[port] = float(load)
        if out.outcome != "success":
            return Done("failure", f"{self.ctx.path}: bimanual_lift: {out.message}")
        total = sum(self.loads.values())
        if len(self.loads) < 2 or total <= 0.0:
            return Done("failure", f"{self.ctx.path}: bimanual_lift: the wrists weigh "
                                   f"nothing held ({self.loads} N)")
        low = min(self.loads, key=lambda k: self.loads[k])
        if self.params.min_share > 0.0 and self.loads[low] < self.params.min_share * total:
            return Done("failure", f"{self.ctx.path}: bimanual_lift: the load is not shared: "
                                   f"the {low} hand carries {self.loads[low]:.2f} N of "
                                   f"{total:.2f} N (least share {self.params.min_share:.2f})")
        return Done("success", f"lifted by both hands: {self.loads['first']:.2f} N and "
                               f"{self.loads['second']:.2f} N")

    def on_halt(self) -> RobotCommand | None:
        return self.phase.halt()

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {f"load_{k}": v for k, v in self.loads.items()}
        total = sum(self.loads.values())
        if len(self.loads) == 2:
            out["load"] = total
            if total > 0.0:
                out["load_share"] = self.loads["first"] / total
        return out
