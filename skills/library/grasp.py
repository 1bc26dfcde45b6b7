"""haptic_grasp: close on the object until the fingers feel it, then squeeze what it needs.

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
that the fingers have closed around the object, they stop closing." Here the
grip force is chosen from the object (seed 001 §III-B, :mod:`skills.grip_force`):

0. **Squeeze from the belief** (on start). The believed mass and friction of
   ``object`` (``WorldInterface.object``), the pad-object friction
   (object friction times the gripper's ``finger_friction``,
   :func:`~skills.grip_force.contact_friction`), the closing axis (the tip
   frame's y axis), the centre of mass's offset from the grasp point (the
   torque the pads must resist; taken as zero when the tip is farther from the
   centre than the object's largest half extent) and the pad's contact patch for the object's
   shape give the friction-cone minimum per finger for an acceleration of
   ``carry_acceleration`` in any direction (seed 001 eq. 20,
   :func:`~skills.grip_force.squeeze_to_carry`). The squeeze is ``safety``
   times that, at least ``force``, at most the gripper's ``max_force``. When
   even the limit is below the minimum the skill fails at once, naming the
   numbers: a predicted failure, before anything moves.
1. **Close** toward the closed width at ``speed`` with a gentle closing force
   (5 N, at least twice ``contact_force``) until a tactile finger reads more
   than ``contact_force``.
1b. **Centre on the first contact** (seed 002 eq. 11, :mod:`skills.centring`):
   when one finger touches and the other does not, the hand moves along the
   closing axis toward the touching finger at :data:`FOLLOW_SPEED` while the
   fingers keep closing with no more than ``contact_force``: the touching
   finger stays on its contact (the coupled fingers close as fast as the hand
   moves away from it) and the other one comes to the object, which is gripped
   where it stands. The hand stops when another finger touches (then 2), or
   after the largest offset the grasp's opening leaves (half the opening less
   the object's width, plus :data:`FOLLOW_SLACK`; then 2 pushes the rest).
   Only at a planned grasp (the closing axis and the object's width are the
   grasp's). Pushing the object to the middle with the closing force instead
   tips a tall one about its far bottom edge: its face rises against the pad
   and the pad's friction, locked in by the squeeze, presses it onto the
   table, so the arm holds less of the hand's weight than a prediction with
   the object a vision error away expects (issue 7's nominal wrist-force
   surprises at the grasp of a post or a can).
2. **Squeeze**: with one finger touching, the coupled fingers push the object
   toward the middle until the other touches too, with a force that ramps
   from the closing force to the squeeze over 0.5 s (a light object slides at
   the closing force and the arm is not strained; a heavy object off-centre
   no longer fails for want of contact on both fingers at 5 N); then the
   squeeze is commanded. ``grasp_width`` is the width when every finger first felt
   contact. Then the squeeze is **regulated on the tactile readings**: while
   the mean reading is off the squeeze by more than the sensor floor (0.5 N)
   the command is corrected by half the difference (within half the squeeze
   and the limit), from 0.1 s after every finger touched (the step settles).
   ``success`` after 0.3 s with every finger above half the squeeze.
2b. **Take up the weight** (after the squeeze settled): like the loading phase
   of a human grasp, the hand moves up along world z until the wrist's vertical
   force is :data:`YIELD_CARRY` (half) of the believed weight below the free
   hand's (read while closing), at most 5 mm and 0.5 s
   (:meth:`HapticGrasp._yield_step`): a vertical preload the squeeze locked
   between pads and table (pads pressing a tall object onto the table) and
   the sideways strain the table's friction held with it are let go, and the
   grasp ends in the same state whether or not one formed, on the robot as in
   the prediction (issue 7's nominal wrist-force surprises at the grasp: a
   post on dual_panda, 2.3 N observed, 9.0 N predicted; a can on the Panda
   and a post and a can on the WSG-50, 4-6 N apart, where a 3 N band for
   starting the yield split prediction and robot).
3. ``failure``: the width falls below the closed width + 2 mm with no contact
   ("closed on nothing"); no contact within the closing time plus 2 s; one
   finger only for 1 s of squeezing (the object does not come to the middle:
   blocked, or far heavier than believed); contact lost while squeezing.

Signals: ``grasp_width`` (m), ``grip_force`` (mean tactile reading at the end,
N), ``squeeze`` (the commanded squeeze, N per finger), ``squeeze_needed``
(the friction-cone minimum, N per finger) and ``centring`` (how far the hand
moved in step 1b, m) and ``yield`` (how far the hand rose in step 2b, m; the last
four recorded).

The parameter ``force`` keeps its shipped name (task format v1): it is the
least squeeze, which the object's need raises. The seed's last step, opening
again, is the ``release`` skill. The arm gets a command only while centring
(1b) and yielding (2b); otherwise it holds where it is.
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from forethought.architecture.interfaces import (
    GripperCommand,
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.geometry import GRAVITY, object_half_extents
from forethought.skills.base import Done, Skill
from forethought.skills.centring import centring_shift, finger_sides
from forethought.skills.commanders import CartesianLine
from forethought.skills.context import arm_kinematics, gripper_of
from forethought.skills.grasp_choice import (
    GRASP_CHOICES,
    candidates_for,
    grasp_at_hand,
    gripper_geometry,
    no_fit_reason,
)
from forethought.skills.grasp_planner import ApproachChoice, Grasp
from forethought.skills.grip_force import SAFETY, Squeeze, contact_friction, squeeze_to_carry
from forethought.skills.planning import max_step
from forethought.skills.ports import HAND_PARAM
from forethought.skills.sensors import NO_CONTACT, tactile, wrist_force

#: Finger force (N) while closing, before contact.
CLOSING_FORCE = 5.0
#: Time (s) the squeeze is held with every finger in contact before success.
GRIP_SETTLE = 0.3
#: Width (m) above min_width below which the fingers have closed on nothing.
EMPTY_MARGIN = 0.002
#: Longest time (s) spent opening to the grasp's opening; width (m) short of it that will do.
OPEN_TIME = 1.0
OPEN_SLACK = 0.002
#: Longest time (s) one finger may push the object toward the middle before failure, and
#: the time (s) over which that push ramps from the closing force up to the squeeze.
CENTRE_TIME = 1.0
CENTRE_RAMP = 0.5
#: Regulation: corrections start beyond this difference (N) of mean tactile reading and
#: squeeze, and take REGULATION_GAIN of it per period.
REGULATION_BAND = 0.5
REGULATION_GAIN = 0.5
#: Time (s) after every finger touched before regulating (the squeeze's step settles).
REGULATION_DELAY = 0.1
#: Centring on the first contact (step 1b): the hand's speed (m/s) along the closing axis, and
#: the travel (m) allowed beyond the largest offset the grasp's opening leaves.
FOLLOW_SPEED = 0.01
FOLLOW_SLACK = 0.002
#: Taking up the weight (step 2b). The difference of the wrist's vertical force and the free
#: hand's (the median of FREE_PERIODS readings while closing) goes to minus YIELD_CARRY of
#: the believed weight (the hand carries half of it; 0 is the object resting with no preload,
#: minus the whole weight the object hanging). The hand moves up unless the difference is
#: at most YIELD_BAND (N, the wrist's noise floor) above that target, at YIELD_GAIN (m/s
#: per N) of its distance to the target, within [YIELD_MIN_SPEED, YIELD_SPEED] (m/s), for
#: at most YIELD_TRAVEL (m) and YIELD_TIME (s), and stops at the first reading past it.
YIELD_CARRY = 0.5
YIELD_BAND = 0.5
YIELD_GAIN = 0.0005
YIELD_SPEED = 0.003
YIELD_MIN_SPEED = 0.0005
YIELD_TRAVEL = 0.005
YIELD_TIME = 0.5
#: A bisection of the yield (:func:`yield_bisect`) stops when its bracket is this narrow (m).
YIELD_RESOLUTION = 2e-6
FREE_PERIODS = 8
#: Default largest acceleration (m/s²) of the held object the squeeze must withstand.
CARRY_ACCELERATION = 3.0


def yield_bisect(
    low: float,
    high: float | None,
    height: float,
    error: float,
    target: float,
    band: float = YIELD_BAND,
    resolution: float = YIELD_RESOLUTION,
) -> tuple[float, float | None, float | None]:
    """One reading of step 2b past (or at) its target: the bracket and the next height.

    The wrist's vertical force less the free hand's, ``error`` (N), falls as the
    hand rises (it carries more of the object). Rising stops at the first
    reading at most ``target``; with stiff pad and table contacts one control
    period of rise can carry the reading far past it (a 1 kg post believed
    0.2 kg: from 9 N of preload to the whole 9.8 N weight in 0.1 mm, while the
    belief ends at its 2 N), so prediction and robot would end at readings
    their tolerance tells apart. A reading past the target by more than
    ``band`` brackets the target between ``low`` (the highest height that read
    carrying less) and ``height``; the hand then bisects that bracket until a
    reading is within ``band`` of the target or the bracket is narrower than
    ``resolution``. It never goes below ``low``, where it pressed less than at
    the start.

    Parameters
    ----------
    low : float
        m above the yield's start, the highest height read with ``error > target``.
    high : float or None
        m, the lowest height read with ``error < target - band``; None before that.
    height : float
        m, the height this reading was taken at.
    error, target, band : float
        N: the reading, its target and the band around the target that will do.
    resolution : float
        m, the narrowest bracket worth halving.

    Returns
    -------
    low, high : float, float or None
        The bracket after this reading.
    next : float or None
        m, the height to go to; None to stop where the hand is.
    """
    if high is None and target - band <= error <= target:
        return low, high, None  # the first reading past the target is close enough
    if high is not None and abs(error - target) <= band:
        return low, high, None
    if error < target - band:
        high = height if high is None else min(high, height)
    elif error > target:
        low = max(low, height)
    if high is None or high - low < resolution:
        return low, high, None
    return low, high, 0.5 * (low + high)


class HapticGrasp(Skill):
    """Close on an object until a finger feels it, then squeeze what it needs (module docstring)."""

    #: The share of the object's believed weight this hand carries once it is lifted (step
    #: 2b's target); a hand of two that share the load may set 0.5.
    load_share = 1.0

    spec = SkillSpec(
        name="haptic_grasp",
        doc="close the gripper until the tactile fingers feel contact, then squeeze as hard "
            "as the object's mass and friction need (seed 003 §3.4.1, seed 001 eq. 20)",
        params=(
            ParamSpec("object", "object", doc="the object between the fingers"),
            ParamSpec("force", "float", "N", 20.0, "least squeeze per finger held after "
                      "contact; raised to what the object needs", minimum=0.0),
            ParamSpec("speed", "float", "m/s", 0.05, "closing speed of the width", minimum=0.0),
            ParamSpec("contact_force", "float", "N", 1.0,
                      "per-finger tactile threshold that means contact", minimum=0.0),
            ParamSpec("grasp", "str", "", "auto", "which grasp of the object the hand holds: "
                      "'auto', 'top' or 'side' (as the reach that brought it there)",
                      choices=GRASP_CHOICES),
            ParamSpec("safety", "float", "", SAFETY, "factor on the friction-cone minimum "
                      "squeeze", minimum=1.0),
            ParamSpec("carry_acceleration", "float", "m/s^2", CARRY_ACCELERATION,
                      "largest acceleration of the held object (lift, carry) the squeeze "
                      "must withstand", minimum=0.0),
            HAND_PARAM,
        ),
        signals=(
            SignalSpec("grasp_width", "width", "m",
                       "gripper width when every tactile finger first felt contact"),
            SignalSpec("grip_force", "tactile", "N", "mean tactile reading at the end"),
            SignalSpec("squeeze", "recorded", "N", "commanded squeeze per finger"),
            SignalSpec("squeeze_needed", "recorded", "N",
                       "friction-cone minimum squeeze per finger for the carry"),
            SignalSpec("centring", "recorded", "m",
                       "how far the hand moved toward the first finger's contact"),
            SignalSpec("yield", "recorded", "m",
                       "how far the hand rose after the squeeze to take up half the "
                       "object's believed weight"),
        ),
        needs=frozenset({"arms>=1", "gripper:parallel", "tactile"}),
        timeout=10.0,
    )

    def _choose(self, state: RobotState) -> None:
        """The grasp the hand holds (``self.grasp``), or ``self.error`` saying why none fits."""
        ctx, p = self.ctx, self.params
        # One of GRASP_CHOICES: the spec's choices, which Params checked.
        choice = cast(ApproachChoice, p.grasp)
        self.grasp: Grasp | None = None
        self.error: str | None = None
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
        self.touch_time: float | None = None
        self.contact_width: float | None = None
        self.contact_time = 0.0
        self.last_tactile = tactile(state, self.ctx.arm)
        self.started = False
        self.centred = 0.0  # m, how far the hand followed the first contact (step 1b)
        self.follow: CartesianLine | None = None
        self.free_fz: list[float] = []  # N, wrist force z of the closing hand (step 2b)
        self.yield_line: CartesianLine | None = None
        self.yielded = 0.0  # m, the hand's vertical yield (step 2b)
        self.yield_start = 0.0
        self.yield_from = np.zeros(3)
        self.yield_low = 0.0  # m, the highest yield read carrying less than the target
        self.yield_high: float | None = None  # m, the lowest read past it beyond the band
        # _choose set self.error if no grasp fits or the hand holds none it was asked for;
        # that reason comes first.
        try:
            self.need = self._squeeze(state)
        except KeyError as e:
            self.need = Squeeze(0.0, self.closing_force, g.max_force, True)
            self.error = self.error or f"{self.ctx.path}: haptic_grasp: {e.args[0]}"
        self.squeeze = self.need.commanded
        try:  # N, this hand's share of the believed weight (step 2b)
            self.weight = self.load_share * self.ctx.world.object(p.object).mass * GRAVITY
        except KeyError:
            self.weight = 0.0  # the skill fails at once (self.error says why)
        self.command_force = self.squeeze
        if not self.need.holds and self.error is None:
            self.error = (f"{self.ctx.path}: haptic_grasp: cannot hold '{p.object}': "
                          f"{self.need.reason}")

    def _squeeze(self, state: RobotState) -> Squeeze:
        """The squeeze the believed object needs (step 0 of the module docstring)."""
        p, g = self.params, self.gripper
        obj = self.ctx.world.object(p.object)
        kin = arm_kinematics(self.ctx)
        tip, r_tip = kin.fk(np.asarray(state.arms[self.ctx.arm].q, dtype=float))
        offset = np.asarray(obj.pose.position, dtype=float) - tip
        if np.linalg.norm(offset) > float(np.max(object_half_extents(obj.shape, obj.size))):
            offset = np.zeros(3)  # the tip is not at the object (yet): as if at its centre
        return squeeze_to_carry(
            obj.mass, contact_friction(obj.friction, g.finger_friction), obj.shape,
            r_tip[:, 1], offset,
            carry_acceleration=p.carry_acceleration, limit=g.max_force, safety=p.safety,
            floor=min(p.force, g.max_force))

    def _command(self, force: float) -> RobotCommand:
        return RobotCommand(grippers={self.ctx.arm: GripperCommand(
            width=self.gripper.min_width, speed=max(self.speed, 1e-6), force=max(force, 1e-6))})

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.error is not None:
            return Done("failure", self.error)
        arm, g = self.ctx.arm, self.gripper
        gs = state.grippers[arm]
        touch = tactile(state, arm)
        self.last_tactile = touch
        if self.opening_until is not None:
            if gs.width < self.opening - OPEN_SLACK and state.time < self.opening_until:
                return RobotCommand(grippers={arm: GripperCommand(
                    width=min(self.opening, g.max_width), speed=g.max_speed,
                    force=self.closing_force)})
            self.opening_until = None
        if self.follow is not None:
            others = np.delete(touch, self.follow_first)
            if bool(np.any(others > self.contact_force)) or not self._follow_on(state):
                self.follow = None  # centred (or as far as the grasp allows): squeeze
                self.touch_time = state.time
                return self._squeeze_step(state, touch)
            return self._follow_step(state)
        if self.touch_time is None:
            if len(touch) and bool(np.any(touch > self.contact_force)):
                if not bool(np.all(touch > self.contact_force)) and \
                        self._start_follow(state, touch):
                    return self._follow_step(state)
                self.touch_time = state.time
                return self._squeeze_step(state, touch)
            if self.started and gs.width < g.min_width + EMPTY_MARGIN:
                return Done("failure", f"{self.ctx.path}: haptic_grasp: closed on nothing "
                                       f"(width {gs.width * 1000:.1f} mm, tactile "
                                       f"{np.round(touch, 2).tolist()} N)")
            if state.time >= self.deadline:
                return Done("failure", f"{self.ctx.path}: haptic_grasp: no contact by width "
                                       f"{gs.width * 1000:.1f} mm (tactile "
                                       f"{np.round(touch, 2).tolist()} N)")
            self.started = True
            self.free_fz = [*self.free_fz[-(FREE_PERIODS - 1):],
                            float(wrist_force(state, arm)[2])]
            return self._command(self.closing_force)
        return self._squeeze_step(state, touch)

    def _start_follow(self, state: RobotState, touch: np.ndarray) -> bool:
        """Begin step 1b (module docstring) at a planned grasp; False to squeeze at once."""
        if self.grasp is None:
            return False
        arm = self.ctx.arm
        kin = arm_kinematics(self.ctx)
        q = np.asarray(state.arms[arm].q, dtype=float)
        tip, r_tip = kin.fk(q)
        first = self.follow_first = int(np.argmax(touch))
        self.follow_dir = float(finger_sides(self.ctx.embodiment, arm)[first]) * r_tip[:, 1]
        self.follow_from = tip
        self.follow_start = state.time
        self.follow_travel = centring_shift(self.grasp.opening, self.grasp.width) + FOLLOW_SLACK
        self.follow = CartesianLine(arm, kin, q, tip, 1.0, self.ctx.control_dt,
                                    max_step(self.ctx, kin))

        self.deadline += self.follow_travel / FOLLOW_SPEED
        return True

    def _follow_on(self, state: RobotState) -> bool:
        """Whether the hand may follow one more period (it has not gone its whole travel)."""
        return (state.time - self.follow_start) * FOLLOW_SPEED < self.follow_travel - 1e-12

    def _follow_step(self, state: RobotState) -> RobotCommand:
        """Step 1b: the hand one period further toward the touching finger, fingers closing."""
        line, arm, g = self.follow, self.ctx.arm, self.gripper
        assert line is not None
        travel = min((state.time - self.follow_start + self.ctx.control_dt) * FOLLOW_SPEED,
                     self.follow_travel)
        self.centred = travel
        cmd = line.toward(self.follow_from + travel * self.follow_dir)
        return RobotCommand(arms=dict(cmd.arms), grippers={arm: GripperCommand(
            width=g.min_width, speed=max(self.speed, 1e-6), force=max(self.contact_force, 1e-6))})

    def _squeeze_step(self, state: RobotState, touch: np.ndarray) -> RobotCommand | Done:
        """Squeeze: bring the object to the middle, regulate on the tactile readings."""
        gs = state.grippers[self.ctx.arm]
        assert self.touch_time is not None
        if self.contact_width is None:
            if bool(np.all(touch > self.contact_force)):
                self.contact_width = float(gs.width)
                self.contact_time = state.time
            elif state.time - self.touch_time >= CENTRE_TIME - 1e-9:
                return Done("failure", f"{self.ctx.path}: haptic_grasp: only one finger "
                                       f"touches after squeezing {CENTRE_TIME:.1f} s at "
                                       f"{self.command_force:.1f} N (tactile "
                                       f"{np.round(touch, 2).tolist()} N, width "
                                       f"{gs.width * 1000:.1f} mm): the object does not come "
                                       f"to the middle (blocked, or heavier than believed)")
            elif gs.width < self.gripper.min_width + EMPTY_MARGIN:
                return Done("failure", f"{self.ctx.path}: haptic_grasp: closed on nothing "
                                       f"(width {gs.width * 1000:.1f} mm)")
            # Push gently first (a light object slides to the middle at the closing force,
            # and the arm is not strained), harder as time goes (a heavy one needs more).
            ramp = min((state.time - self.touch_time) / CENTRE_RAMP, 1.0)
            return self._command(min(self.closing_force, self.command_force)
                                 + ramp * max(self.command_force - self.closing_force, 0.0))
        hold = max(min(self.contact_force, 0.5 * self.squeeze), NO_CONTACT)
        if not bool(np.all(touch > hold)):
            return Done("failure", f"{self.ctx.path}: haptic_grasp: lost contact while "
                                   f"squeezing (tactile {np.round(touch, 2).tolist()} N)")
        if state.time - self.contact_time >= REGULATION_DELAY - 1e-9:
            self._regulate(touch)
        if (state.time - self.contact_time >= GRIP_SETTLE - 1e-9
                and bool(np.all(touch > 0.5 * self.squeeze))):
            moving = self._yield_step(state)
            if moving is not None:
                return RobotCommand(arms=dict(moving.arms), grippers=dict(
                    self._command(self.command_force).grippers))
            centred = (f", hand centred {self.centred * 1000:.1f} mm on the first contact"
                       if self.centred > 0.0 else "")
            yielded = (f", hand moved {self.yielded * 1000:+.1f} mm to take up the object's "
                       f"weight" if self.yielded != 0.0 else "")
            return Done("success", f"grasped at width {self.contact_width * 1000:.1f} mm, "
                                   f"squeeze {self.squeeze:.1f} N per finger (needs "
                                   f"{self.need.needed:.2f} N){centred}{yielded}")
        if state.time - self.contact_time >= GRIP_SETTLE + CENTRE_TIME:
            return Done("failure", f"{self.ctx.path}: haptic_grasp: the squeeze does not "
                                   f"reach {0.5 * self.squeeze:.1f} N on every finger "
                                   f"(tactile {np.round(touch, 2).tolist()} N)")
        return self._command(self.command_force)

    def _yield_step(self, state: RobotState) -> RobotCommand | None:
        """Step 2b: one period of the vertical yield, or None when it is done (success).

        The squeeze can lock a vertical preload between pads and table (a tall
        object that tipped against a pad is pressed onto the table by the pad's
        friction; a can pushed by the first finger is held down where the pads
        met it): the arm then carries less of the hand's weight than a free
        hand, and the table's friction holds the object off the pads' middle
        (a sideways strain on the wrist). Where the squeeze ends in that state
        depends on how the pads met the object, which a vision error changes,
        and stiff contacts make a fraction of a millimetre the whole way from
        a few newtons of preload to the object hanging in the grip. A yield
        only beyond a band (3 N before) then made the prediction and the robot
        end on different sides of it (issue 7's nominal wrist-force surprises:
        3.3 N predicted and yielded, 2.7-2.9 N on the robot and not, for a can
        on the Panda and a post on the WSG-50, 4-6 N apart with the sideways
        strain). So the hand always ends in one state that does not depend on
        how the squeeze began, with or without a preload: like the loading
        phase of a human grasp, it takes up the object's weight. It moves
        along world z until it carries :data:`YIELD_CARRY` of the object's
        believed weight (:attr:`load_share` of it, this hand's share), where
        neither the table's friction nor the pads' lock holds a strain, and
        stops at the first reading past that (the object may hang by then: the
        grip holds it, the squeeze is sized for its weight). It starts unless
        the wrist is within :data:`YIELD_BAND` (the wrist's noise floor) of
        that target or already carries more. It never moves down: by statics
        the hand carries at most the object's weight (the table only pushes),
        so carrying more means a heavier object than believed, and moving
        down then pressed a 1 kg post believed 0.2 kg onto the table with
        43 N after 0.1 mm (heavy_object, post on panda seed 1).
        """
        if not self.free_fz:
            return None
        arm = self.ctx.arm
        error = float(wrist_force(state, arm)[2]) - float(np.median(self.free_fz))
        target = -YIELD_CARRY * self.weight
        if self.yield_line is None:
            if error <= target + YIELD_BAND:
                return None  # no preload, or the hand carries as much already
            kin = arm_kinematics(self.ctx)
            q = np.asarray(state.arms[arm].q, dtype=float)
            self.yield_from = kin.fk(q)[0]
            self.yield_start = state.time
            # Micrometre steps: the IK's default tolerance (0.1 mm) would ignore the bisection's.
            self.yield_line = CartesianLine(arm, kin, q, self.yield_from, 1.0,
                                            self.ctx.control_dt, max_step(self.ctx, kin),
                                            position_tol=0.1 * YIELD_RESOLUTION)
        elif ((abs(self.yielded) >= YIELD_TRAVEL - 1e-12 and error > target)
              or state.time - self.yield_start >= YIELD_TIME - 1e-9):
            return None
        elif self.yield_high is not None or error <= target:
            # At the target, or past it: bisect between the last heights on either side.
            self.yield_low, self.yield_high, height = yield_bisect(
                self.yield_low, self.yield_high, self.yielded, error, target)
            if height is None:
                return None  # at the target (or the bracket is as fine as it gets)
            self.yielded = height
            return self.yield_line.toward(self.yield_from + np.array([0.0, 0.0, height]))
        # The hand carries less than the target (or the object pushes it up): move up.
        speed = float(np.clip(YIELD_GAIN * (error - target), YIELD_MIN_SPEED, YIELD_SPEED))
        self.yielded = min(self.yielded + speed * self.ctx.control_dt, YIELD_TRAVEL)
        return self.yield_line.toward(self.yield_from + np.array([0.0, 0.0, self.yielded]))

    def _regulate(self, touch: np.ndarray) -> None:
        """Correct the force command so the mean tactile reading follows the squeeze."""
        error = self.squeeze - float(np.mean(touch))
        if abs(error) > REGULATION_BAND:
            self.command_force = float(np.clip(self.command_force + REGULATION_GAIN * error,
                                               0.5 * self.squeeze, self.gripper.max_force))

    def on_halt(self) -> RobotCommand | None:
        return None  # keep the fingers' last command: opening could drop a held object

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {"grip_force": float(np.mean(self.last_tactile))
                               if len(self.last_tactile) else 0.0,
                               "squeeze": self.squeeze, "squeeze_needed": self.need.needed,
                               "centring": self.centred, "yield": self.yielded}
        if self.contact_width is not None:
            out["grasp_width"] = self.contact_width
        return out
