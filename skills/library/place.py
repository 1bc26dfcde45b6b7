"""place: put the held object down on a target, feeling for the touchdown with the wrist sensor.

Resting pose: the held object's centre at rest is the target's position with
z raised by the held object's half height (and, when the target is an
object to stack on, by the target's half height too), all from the world
belief. The tip keeps its offset from the held object's believed centre (when
that offset is plausible, i.e. within the object; otherwise the object is
assumed grasped at its centre) and its current yaw, pointing down (or, with
``keep_orientation``, the orientation it has: a side grasp keeps the object upright).

1. move (joint space, as reach: Pa + minimum-jerk, with the obstacle
   clearance of seed 000 eq. 9 and 13) to ``clearance`` above the resting
   pose. Obstacles, as for reach (:func:`~skills.collision.scene_obstacles`):
   the table, every other believed object (the one to stack on too: the
   lowering below is what brings the held object onto it) and, on a
   two-armed robot, the other arm. The held object is part of the moving
   hand: its believed shape, at its pose relative to the tip when place
   starts, becomes spheres attached to the hand (:mod:`skills.held`), kept
   ``margin`` (the embodiment's ``[collision]``) clear of every obstacle along
   the path (a bounce, Pb, when the direct path would bring it closer), and
   its bottom ``TABLE_MARGIN`` above the table; a path nothing clears fails
   naming what it would hit (``collision: arm link held 'cube' with object
   'wall' ...``);
2. hold still 0.1 s and average the vertical wrist force (``f_top``);
3. lower straight down at ``speed`` (damped-least-squares steps) until the
   vertical wrist force (mean of the last 3 periods) differs from ``f_top``
   by more than ``contact_force``: the table (or the object below) takes the
   load -> rise slowly (at most 5 mm) until the arm no longer presses the
   object down (the wrist reads at most ``f_top`` plus the held object's
   believed weight plus 1 N), then 1 mm more so the object hangs just clear of
   the support (a state belief and reality reproduce, unlike the edge of
   contact), hold 0.1 s, ``success``; signals ``touchdown_height``
   (tip z at contact, m) and ``touchdown_force`` (the change, N);
4. ``failure`` if the tip gets 2 cm below the resting pose with no contact felt.

The gripper's command is left as it is (release opens it).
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
from forethought.architecture.interfaces.geometry import GRAVITY, object_half_extents
from forethought.skills.base import Done, Skill
from forethought.skills.collision import arm_spheres, scene_obstacles
from forethought.skills.commanders import CartesianLine, JointMotion, hold
from forethought.skills.context import arm_kinematics, lookup_target
from forethought.skills.held import with_held_object
from forethought.skills.kinematics import tip_error
from forethought.skills.planning import TABLE_MARGIN, MotionPlan, max_step, plan_to_pose
from forethought.skills.ports import HAND_PARAM
from forethought.skills.posture import grasp_rotation
from forethought.skills.sensors import mean_recent, wrist_force

#: Tip speed (m/s) of the approach to the start of lowering (its duration is at least 0.5 s).
APPROACH_SPEED = 0.15
#: Tip error (m) after which lowering starts, and the longest settle (s) waiting for it.
APPROACH_TOLERANCE = 0.005
SETTLE_TIME = 0.5
#: Still time (s) before lowering, to measure the reference wrist force.
MEASURE_TIME = 0.1
#: How far (m) below the resting pose the tip may go before "no contact" fails.
FLOOR_DEPTH = 0.02
#: After touchdown the tip rises at RELIEF_SPEED (m/s), at most RELIEF_MAX (m), until the arm
#: presses the object down by less than RELIEF_FORCE (N); then RELIEF_EXTRA (m) more, so the
#: object hangs just clear of the support, and it holds STOP_SETTLE (s).
RELIEF_SPEED = 0.005
RELIEF_MAX = 0.005
RELIEF_FORCE = 1.0
RELIEF_EXTRA = 0.001
STOP_SETTLE = 0.1
#: Periods averaged when watching the wrist force.
FORCE_WINDOW = 3


class Place(Skill):
    """Lower the held object onto a target until the wrist feels touchdown (module docstring)."""

    spec = SkillSpec(
        name="place",
        doc="put the held object down on a target, stopping when the wrist force shows touchdown",
        params=(
            ParamSpec("target", "target", doc="where to put the object down (marker or object "
                      "to stack on)"),
            ParamSpec("object", "object", doc="the held object"),
            ParamSpec("clearance", "float", "m", 0.05, "start lowering from this height above "
                      "the resting pose", minimum=0.0),
            ParamSpec("speed", "float", "m/s", 0.04, "lowering speed", minimum=0.0),
            ParamSpec("contact_force", "float", "N", 3.0, "change of vertical wrist force that "
                      "means touched down", minimum=0.0),
            ParamSpec("keep_orientation", "bool", "", False, "keep the hand's orientation "
                      "instead of turning it to point down (an object held from the side, "
                      "e.g. after a handover, stays upright)"),
            HAND_PARAM,
        ),
        signals=(
            SignalSpec("touchdown_height", "recorded", "m", "tip height when touchdown was felt"),
            SignalSpec("touchdown_force", "recorded", "N",
                       "change of the vertical wrist force that meant touchdown"),
        ),
        needs=frozenset({"arms>=1", "wrist_wrench"}),
        timeout=10.0,
    )

    def on_start(self, state: RobotState) -> None:
        ctx, arm = self.ctx, self.ctx.arm
        self.kin = arm_kinematics(ctx)
        self.q_last = np.asarray(state.arms[arm].q, dtype=float).copy()
        p = self.params
        self.speed: float = max(p.speed, 1e-4)
        self.contact_force: float = p.contact_force
        self.error: str | None = None
        self.phase = "approach"
        self.phase_start = state.time
        self.k = 0
        self.fz: list[float] = []
        self.fz_top = 0.0
        self.touchdown: tuple[float, float] | None = None
        self.plan: MotionPlan | None = None
        self.motion: JointMotion | None = None
        self.lowering: CartesianLine | None = None
        self.q_stop = self.q_last.copy()
        self.relief: CartesianLine | None = None
        self.relief_z0 = 0.0
        self.relieved_at: float | None = None
        self.hand_alone = 0.0
        self.notes: list[str] = []
        target: str = p.target
        held_name: str = p.object
        try:
            pos_t, _, belief_t = lookup_target(ctx.world, target)
            held = ctx.world.object(held_name)
        except KeyError as e:
            self.error = f"{ctx.path}: place: {e.args[0]}"
            return
        # Upright objects: centre to bottom is the half extent along z.
        hh = float(object_half_extents(held.shape, held.size)[2])
        self.held_weight = held.mass * GRAVITY  # N, believed
        rest_centre = pos_t.copy()
        rest_centre[2] += hh + (float(object_half_extents(belief_t.shape, belief_t.size)[2])
                                if belief_t is not None else 0.0)
        tip, r_tip = self.kin.fk(self.q_last)
        offset = tip - np.asarray(held.pose.position, dtype=float)
        if abs(offset[2]) > hh + 0.01 or np.linalg.norm(offset[:2]) > 0.5 * max(held.size):
            self.notes.append(f"tip {np.round(offset, 3).tolist()} m from the believed centre of "
                              f"'{held_name}': assumed grasped at its centre")
            offset = np.zeros(3)
        self.rest_tip = rest_centre + offset
        self.top = self.rest_tip + np.array([0.0, 0.0, p.clearance])
        self.rotation = (r_tip if p.keep_orientation
                         else grasp_rotation(float(np.arctan2(r_tip[1, 0], r_tip[0, 0]))))
        distance = float(np.linalg.norm(self.top - tip))
        # The held object hangs below the tip: keep its bottom TABLE_MARGIN above the table.
        margin = TABLE_MARGIN + max(0.0, float(offset[2]) + hh)
        obstacles, _ = scene_obstacles(ctx.embodiment, ctx.world, arm, state, (held_name,))
        spheres = with_held_object(arm_spheres(ctx.embodiment, arm), self.q_last, held_name,
                                   held.shape, held.size, tip - offset,
                                   held.pose.orientation)
        self.plan = plan_to_pose(ctx, self.kin, self.q_last, self.top, self.rotation,
                                 max(0.5, distance / APPROACH_SPEED),
                                 table_z=ctx.world.table_height(), margin=margin,
                                 obstacles=obstacles, spheres=spheres)
        if self.plan.trajectory is None:
            self.error = f"{ctx.path}: place on '{target}': {self.plan.message}"
            return
        self.notes += self.plan.notes
        self.motion = JointMotion(arm, self.plan.trajectory, ctx.control_dt,
                                  self.kin.lower, self.kin.upper)

    def step(self, state: RobotState) -> RobotCommand | Done:
        arm = self.ctx.arm
        q = np.asarray(state.arms[arm].q, dtype=float)
        self.q_last = q.copy()
        if self.error is not None or self.motion is None:
            return Done("failure", self.error or "place: no plan")
        fz = float(wrist_force(state, arm)[2])
        t = state.time - self.phase_start
        if self.phase == "approach":
            if not self.motion.finished(self.k):
                cmd = self.motion.command(self.k)
                self.k += 1
                return cmd
            err, _ = tip_error(self.kin, q, self.top)
            if err > APPROACH_TOLERANCE and t < self.motion.trajectory.duration + SETTLE_TIME:
                return self.motion.command(self.k)
            if err > 2 * APPROACH_TOLERANCE + 0.01:
                return Done("failure", f"{self.ctx.path}: place: the tip stopped "
                                       f"{err * 1000:.1f} mm from the start of lowering")
            self.phase, self.phase_start, t = "measure", state.time, 0.0
        if self.phase == "measure":
            self.fz.append(fz)
            if t < MEASURE_TIME - 1e-9:
                return self.motion.command(self.k)
            self.fz_top = float(np.mean(self.fz))
            self.hand_alone = self.fz_top + self.held_weight
            self.fz = []
            self.lowering = CartesianLine(arm, self.kin, self.motion.trajectory.thetaf, self.top,
                                          1.0, self.ctx.control_dt, max_step(self.ctx, self.kin))
            self.phase, self.phase_start, t = "lower", state.time, 0.0
        if self.phase == "relieve":
            return self._relieve(state, fz, t)
        if self.phase == "stop":
            # Hold still so what is left of the touchdown transient dies down.
            if t < STOP_SETTLE - 1e-9:
                return hold(arm, self.q_stop)
            return Done("success", "; ".join(self.notes))
        assert self.lowering is not None
        self.fz.append(fz)
        tip, _ = self.kin.fk(q)
        change = abs(mean_recent(self.fz, FORCE_WINDOW) - self.fz_top)
        if len(self.fz) >= FORCE_WINDOW and change > self.contact_force:
            self.touchdown = (float(tip[2]), change)
            self.phase, self.phase_start = "relieve", state.time
            self.relief = CartesianLine(arm, self.kin, q, tip, 1.0, self.ctx.control_dt,
                                        max_step(self.ctx, self.kin))
            self.relief_z0 = float(tip[2])
            self.fz = []
            return hold(arm, q)
        z_cmd = self.top[2] - self.speed * (t + self.ctx.control_dt)
        floor = self.rest_tip[2] - FLOOR_DEPTH
        if tip[2] < floor or z_cmd < floor - 0.01:
            return Done("failure", f"{self.ctx.path}: place: no touchdown felt: the tip is "
                                   f"{(self.rest_tip[2] - tip[2]) * 1000:.0f} mm below the "
                                   f"resting pose and the wrist force changed by only "
                                   f"{change:.2f} N (contact_force {self.contact_force:.1f} N)")
        return self.lowering.toward(np.array([self.top[0], self.top[1], z_cmd]))

    def _relieve(self, state: RobotState, fz: float, t: float) -> RobotCommand:
        """Raise the tip slowly until the arm no longer presses the object onto the table.

        The position-held arm ends the lowering a fraction of a millimetre into
        the contact and keeps pressing (measured in PyBullet: about 13 N); how
        hard depends on the exact period contact was felt, so belief and
        reality would end in different states. Relieved, the wrist reads about
        the hand alone: ``f_top`` plus the held object's weight. (Lowering again
        when the reading shows the object carried, not pressed, made the heavy
        object's touchdown oscillate until the skill timed out; a reading below
        the band ends the relief as it is.) Stopping right at that reading
        leaves the object on the edge of contact, where a fraction of a
        millimetre of sag when the arm stops changes the pressing by several N
        and belief and reality part again; rising ``RELIEF_EXTRA`` further
        lets the object hang just clear, where the wrist reads the hand and
        the object whatever the exact height.
        """
        assert self.relief is not None
        self.fz.append(fz)
        pressing = mean_recent(self.fz, 2) - self.hand_alone
        rise = RELIEF_SPEED * (t + self.ctx.control_dt)
        if self.relieved_at is None and pressing <= RELIEF_FORCE:
            self.relieved_at = rise
        if self.relieved_at is not None:
            if rise > self.relieved_at + RELIEF_EXTRA:
                return self._settled(state)
        elif rise > RELIEF_MAX:
            self.notes.append(f"still pressing {pressing:.1f} N after rising "
                              f"{RELIEF_MAX * 1000:.0f} mm")
            return self._settled(state)
        return self.relief.toward(np.array([self.top[0], self.top[1], self.relief_z0 + rise]))

    def _settled(self, state: RobotState) -> RobotCommand:
        assert self.relief is not None
        self.phase, self.phase_start = "stop", state.time
        self.q_stop = self.relief.q.copy()
        return hold(self.ctx.arm, self.q_stop)

    def on_halt(self) -> RobotCommand | None:
        return hold(self.ctx.arm, self.q_last)

    def signals(self) -> dict[str, Any]:
        if self.touchdown is None:
            return {}
        return {"touchdown_height": self.touchdown[0], "touchdown_force": self.touchdown[1]}
