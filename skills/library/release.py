"""release: open the gripper, let go, and wait for the object to come to rest.

The last step of seed 003 §3.4.1's test sequence (opening), then a watch of
the released object with the robot's vision (the skill sets
``watches_objects``; on the robot the readings are noisy):

1. open to ``width`` (clamped to the gripper's range) at ``speed`` with the
   gripper's maximum force, until the width is within 5 mm of it and every
   tactile finger reads below 0.5 N; failure when that has not happened by the
   opening time plus a 1 s settle time (the message says whether the fingers
   are still short of the width or still touching something);
2. the object let go is ``object`` or, when not given, the one vision sees
   nearest the tip (within the gripper's opening plus 3 cm; none: success
   after step 1, as before). Its position when the fingers came free is where
   it was let go. Hold the arm and watch it until it is **at rest**: over the
   last 0.25 s window its mean position moved less than ``settle_speed`` times
   the window (means of a window, so that vision noise does not count as
   motion); ``failure`` when it is still moving after ``settle_time``, or out
   of sight then (occluded, or fallen off its support: the message gives how
   far it had rolled when last seen);
3. ``rest_position`` is that window's mean (signal, kind ``position``: a roll the
   prediction missed is a surprise); ``roll`` the horizontal distance from where
   it was let go. A roll beyond ``roll_tolerance`` is a ``failure`` that says so;
   predicted, the task can choose another placement before letting go.

Signals ``final_width`` (m), ``rest_position`` (m, world), ``roll`` (m). The arm
gets no command: it holds where it is.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from forethought.architecture.interfaces import (
    GripperCommand,
    ObjectObservation,
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.skills.base import Done, Skill
from forethought.skills.context import arm_kinematics, gripper_of
from forethought.skills.ports import HAND_PARAM
from forethought.skills.sensors import NO_CONTACT, tactile

#: Width (m) short of the commanded width that counts as open.
WIDTH_TOLERANCE = 0.005
#: Time (s) allowed after the nominal opening time.
SETTLE_TIME = 1.0
#: Window (s) of vision readings averaged when judging whether the object is at rest.
REST_WINDOW = 0.25
#: Search radius (m) beyond half the gripper's opening for the object let go.
NEAR = 0.03


class Release(Skill):
    """Open the gripper, let go and wait for the object to come to rest (module docstring)."""

    spec = SkillSpec(
        name="release",
        doc="open the gripper to a width, let go, and wait for the object to come to rest",
        params=(
            ParamSpec("width", "float", "m", 0.08, "opening width", minimum=0.0),
            ParamSpec("speed", "float", "m/s", 0.1, "opening speed of the width", minimum=0.0),
            ParamSpec("object", "str", "", "", "name of the object let go (default: the one "
                      "vision sees nearest the tip)"),
            ParamSpec("settle_speed", "float", "m/s", 0.01, "the object is at rest below this "
                      "speed", minimum=0.0),
            ParamSpec("settle_time", "float", "s", 2.0, "longest wait for the object to come "
                      "to rest after the fingers opened", minimum=0.0),
            ParamSpec("roll_tolerance", "float", "m", 0.02, "horizontal distance the object "
                      "may move from where it was let go", minimum=0.0),
            HAND_PARAM,
        ),
        signals=(
            SignalSpec("final_width", "recorded", "m", "gripper width at the end"),
            SignalSpec("rest_position", "position", "m",
                       "where the object let go came to rest (world frame)"),
            SignalSpec("roll", "recorded", "m",
                       "horizontal distance the object moved after it was let go"),
        ),
        needs=frozenset({"gripper:parallel"}),
        timeout=10.0,
    )
    watches_objects = True

    def on_start(self, state: RobotState) -> None:
        g = gripper_of(self.ctx)
        p = self.params
        self.width: float = min(max(p.width, g.min_width), g.max_width)
        self.speed: float = min(max(p.speed, 1e-4), g.max_speed)
        self.command = RobotCommand(grippers={self.ctx.arm: GripperCommand(
            width=self.width, speed=self.speed, force=g.max_force)})
        w0 = state.grippers[self.ctx.arm].width
        self.deadline = state.time + abs(self.width - w0) / self.speed + SETTLE_TIME
        self.final_width = float(w0)
        self.near = 0.5 * g.max_width + NEAR
        self.tip = self._tip(state)
        self.name: str | None = p.object or None
        self.error: str | None = None
        known = self.ctx.world.object_names()
        if self.name is not None and self.name not in known:
            self.error = (f"{self.ctx.path}: release: object: unknown object '{self.name}'"
                          f"{did_you_mean(self.name, known)}; the scene's objects are: "
                          f"{', '.join(known)}")
        self.seen: Mapping[str, ObjectObservation] = {}
        self.track: list[tuple[float, np.ndarray]] = []
        self.let_go: np.ndarray | None = None
        self.free_time: float | None = None
        self.rest: np.ndarray | None = None
        self.roll: float | None = None

    def _tip(self, state: RobotState) -> np.ndarray | None:
        try:
            kin = arm_kinematics(self.ctx)
        except (KeyError, ValueError):
            return None
        return kin.fk(np.asarray(state.arms[self.ctx.arm].q, dtype=float))[0]

    def see(self, objects: Mapping[str, ObjectObservation]) -> None:
        self.seen = objects
        if self.name is None and self.tip is not None:
            self.name = self._nearest(objects, self.tip)

    def _nearest(self, objects: Mapping[str, ObjectObservation],
                 tip: np.ndarray) -> str | None:
        best, name = self.near, None
        for n, o in sorted(objects.items()):
            if o.visible and o.pose is not None:
                d = float(np.linalg.norm(np.asarray(o.pose.position, dtype=float) - tip))
                if d < best:
                    best, name = d, n
        self.tip = None  # chosen once, at the start
        return name if name is not None else ""

    def _position(self) -> np.ndarray | None:
        o = self.seen.get(self.name or "")
        if o is None or not o.visible or o.pose is None:
            return None
        return np.asarray(o.pose.position, dtype=float)

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.error is not None:
            return Done("failure", self.error)
        gs = state.grippers[self.ctx.arm]
        self.final_width = float(gs.width)
        if self.free_time is not None:
            return self._settle(state)
        touch = tactile(state, self.ctx.arm)
        opened = gs.width >= self.width - WIDTH_TOLERANCE
        free = bool(np.all(touch < NO_CONTACT))
        if opened and free:
            self.free_time = state.time
            self.let_go = self._position()
            if self.let_go is None:
                return Done("success", f"opened to {gs.width * 1000:.1f} mm")
            return self._settle(state)
        if state.time >= self.deadline:
            why = (f"still touching (tactile {np.round(touch, 2).tolist()} N)" if opened else
                   f"width {gs.width * 1000:.1f} mm short of {self.width * 1000:.1f} mm")
            return Done("failure", f"{self.ctx.path}: release: {why}")
        return self.command

    def _settle(self, state: RobotState) -> RobotCommand | Done:
        """Watch the object let go until its windowed mean position stops moving."""
        assert self.free_time is not None and self.let_go is not None
        pos = self._position()
        t = state.time - self.free_time
        if pos is None:  # out of sight (occluded, or fallen off): wait, as long as settle_time
            if t < self.params.settle_time:
                return self.command
            last = self.track[-1][1] if self.track else self.let_go
            self.rest = None
            self.roll = float(np.linalg.norm((last - self.let_go)[:2]))
            return Done("failure", f"{self.ctx.path}: release: '{self.name}' went out of sight "
                                   f"after it was let go; it had rolled {self.roll * 1000:.0f} "
                                   f"mm when last seen")
        self.track.append((t, pos))
        recent = [p for s, p in self.track if s > t - REST_WINDOW + 1e-9]
        before = [p for s, p in self.track if t - 2 * REST_WINDOW + 1e-9 < s <= t - REST_WINDOW]
        if before and t >= 2 * REST_WINDOW - 1e-9:
            moved = float(np.linalg.norm(np.mean(recent, axis=0) - np.mean(before, axis=0)))
            if moved < self.params.settle_speed * REST_WINDOW:
                return self._at_rest(np.mean(recent, axis=0))
            if t >= self.params.settle_time:
                self.rest = np.mean(recent, axis=0)
                self._roll()
                return Done("failure", f"{self.ctx.path}: release: '{self.name}' still moves "
                                       f"{moved / REST_WINDOW * 1000:.0f} mm/s "
                                       f"{self.params.settle_time:.1f} s after it was let go "
                                       f"(it rolled {self._roll() * 1000:.0f} mm so far)")
        return self.command

    def _roll(self) -> float:
        assert self.rest is not None and self.let_go is not None
        self.roll = float(np.linalg.norm((self.rest - self.let_go)[:2]))
        return self.roll

    def _at_rest(self, rest: np.ndarray) -> Done:
        self.rest = rest
        roll = self._roll()
        where = (f"'{self.name}' came to rest at {np.round(rest, 3).tolist()} m, "
                 f"{roll * 1000:.0f} mm from where it was let go")
        if roll > self.params.roll_tolerance:
            return Done("failure", f"{self.ctx.path}: release: {where}: it rolled more than "
                                   f"roll_tolerance {self.params.roll_tolerance * 1000:.0f} mm")
        return Done("success", f"opened to {self.final_width * 1000:.1f} mm; {where}")

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {"final_width": self.final_width}
        if self.rest is not None:
            out["rest_position"] = [float(v) for v in self.rest]
        if self.roll is not None:
            out["roll"] = self.roll
        return out
