"""bimanual_place: both hands set the object they hold down level, on a straight line.

Hand ports ``first`` and ``second``. The cooperative loop of
``bimanual_transport`` (:class:`~skills.library.bimanual_transport.CarryBoth`:
relative pose, absolute pose, tilt, joint limits in strict priority, seed 004
eq. 6) drives the object's centre straight down toward its resting height on
the table (the believed half height above the table top) and ``overshoot``
below it, at ``speed``.

1. **lower**: every period the summed vertical wrist force of both hands is
   compared with its mean over the first periods (``f_top``, the object in
   the hands): a rise of more than ``contact_force`` (the wrists read the
   load as a downward force) means the table takes the weight;
2. **rise** slowly (``RISE_SPEED``, at most ``RISE`` m) until the wrists carry
   the whole object again (less than ``contact_force / 2`` above ``f_top``), then
   ``CLEAR`` m more: the object hangs just clear of the table, a state that
   belief and reality reproduce (as ``place`` does), unlike the edge of
   contact where either world may press a little harder;
3. **hold** ``HOLD`` s, ``success``; the grippers stay closed (``release``
   opens them and the object drops the last millimetre).

``failure`` when the object reaches ``overshoot`` below its resting height
without the wrists feeling the table, or for the causes
``bimanual_transport`` names (slip, drift, tilt).
"""

from __future__ import annotations

import numpy as np

from forethought.architecture.interfaces import (
    ParamSpec,
    RobotCommand,
    RobotState,
    SkillSpec,
)
from forethought.architecture.interfaces.geometry import quat_to_matrix
from forethought.skills.base import Done
from forethought.skills.cooperative_control import PosePath
from forethought.skills.library.bimanual_transport import (
    CARRY_PARAMS,
    CARRY_SIGNALS,
    PORTS,
    CarryBoth,
)

#: s the arms hold still at the end.
HOLD = 0.2
#: Periods of wrist force averaged (sensor noise).
WINDOW = 3
#: m and m/s: the rise after the touchdown, at most this far, this fast.
RISE = 0.01
RISE_SPEED = 0.01
#: m the object is raised once the wrists carry it again.
CLEAR = 0.001


class BimanualPlace(CarryBoth):
    """Set an object held by two hands down on the table (see module docstring)."""

    spec = SkillSpec(
        name="bimanual_place",
        doc="both hands lower the object they hold straight down, level, until the table "
            "takes its weight, and let it hang just clear",
        params=(
            *[p for p in CARRY_PARAMS if p.name != "speed"],
            ParamSpec("speed", "float", "m/s", 0.03, "peak lowering speed", minimum=0.001),
            ParamSpec("overshoot", "float", "m", 0.02, "how far below the believed resting "
                      "height the lowering may go before it fails", minimum=0.0),
            ParamSpec("contact_force", "float", "N", 2.0, "change of the summed vertical "
                      "wrist force that means the table takes the weight", minimum=0.0),
        ),
        hands=PORTS,
        signals=CARRY_SIGNALS,
        needs=frozenset({"arms>=2", "wrist_wrench"}),
        timeout=30.0,
    )

    def _goal(self, p_obj: np.ndarray) -> np.ndarray:
        b = self.ctx.world.object(self.params.object)
        r = quat_to_matrix(b.pose.orientation)
        if b.shape == "box":
            half = 0.5 * float(np.abs(r[2]) @ np.asarray(b.size[:3], dtype=float))
        elif b.shape == "cylinder":
            half = 0.5 * float(b.size[1])
        else:
            half = float(b.size[0])
        self.rest_z = self.ctx.world.table_height() + half
        return np.array([p_obj[0], p_obj[1], self.rest_z - self.params.overshoot])

    def on_start(self, state: RobotState) -> None:
        super().on_start(state)
        self.fz: list[float] = []
        self.f_top: float | None = None
        self.phase = "lower"
        self.touchdown = 0.0

    def _fz(self, state: RobotState) -> float:
        return float(sum(float(state.arms[a].wrist_wrench[2]) for a in self.arms))

    def _new_path(self, rise: float, duration: float) -> None:
        """Follow a straight vertical path of ``rise`` m from where the reference is now."""
        st = self.dual.state(self.q_ref)
        self.path = PosePath(st.p_a, self.path.r1, st.p_a + np.array([0.0, 0.0, rise]),
                             self.path.r1, duration)
        self.t_path = self.t

    def _finished(self, state: RobotState) -> bool:
        return self.phase == "clear" and self.t - self.t_path >= self.path.duration + HOLD

    def step(self, state: RobotState) -> RobotCommand | Done:
        p = self.params
        self.fz.append(self._fz(state))
        if self.f_top is None and len(self.fz) >= WINDOW:
            self.f_top = float(np.mean(self.fz[:WINDOW]))
        now = float(np.mean(self.fz[-WINDOW:]))
        if self.f_top is not None:
            change = now - self.f_top
            # Signed: the wrists read the load as a downward (negative) force, which the
            # table's taking the weight raises; a transient the other way (the arms
            # settling under a heavier object) is not a touchdown.
            if self.phase == "lower" and change > p.contact_force:
                self.phase, self.touchdown = "rise", change
                self._new_path(RISE, RISE / RISE_SPEED)
            elif self.phase == "rise" and change < 0.5 * p.contact_force:
                self.phase = "clear"
                self._new_path(CLEAR, 0.2)
        if self.error is None and self.phase == "lower" \
                and self.t - self.t_path >= self.path.duration + HOLD:
            return Done("failure", f"{self.ctx.path}: bimanual_place: no touchdown: the "
                                   f"object went {p.overshoot * 1e3:.0f} mm below its "
                                   f"believed resting height {self.rest_z:.3f} m and the "
                                   f"wrists felt no change over {p.contact_force:.1f} N")
        if self.phase == "rise" and self.t - self.t_path >= self.path.duration + HOLD:
            return Done("failure", f"{self.ctx.path}: bimanual_place: the wrists do not "
                                   f"carry the object again {RISE * 1e3:.0f} mm above the "
                                   f"touchdown (vertical force {now:.2f} N, "
                                   f"{self.f_top:.2f} N before it)")
        return super().step(state)

    def _end(self, state: RobotState) -> Done:
        return Done("success", f"set down: the wrists' vertical force changed by "
                               f"{self.touchdown:.2f} N at the touchdown; hangs "
                               f"{CLEAR * 1e3:.0f} mm clear; drift {self.drift_t * 1e3:.2f} mm "
                               f"/ {np.degrees(self.drift_r):.2f} deg, tilt "
                               f"{np.degrees(self.tilt):.2f} deg")
