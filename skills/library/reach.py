"""reach: move the tip to a grasp pose at a target (seed 000 §2.2).

Grasp pose of an object target: planned from the object (``grasp`` = ``auto``,
``top`` or ``side``; :mod:`skills.grasp_choice`): the candidates that fit the
gripper for the believed shape, size and pose, ranked by reachability, the
posture cost of seed 000 eq. 6 and grip stability. The tip goes to the chosen
grasp point plus ``offset`` (world frame; so ``offset = 0 0 0.12`` is 12 cm
above the grasp point, and a tall object grasped with offset 0 is grasped
where the fingers fit, not at its centre), in the grasp's orientation turned
by ``yaw`` about world z. The approach, descent and grasp states of one pick
agree on one grasp (see :mod:`skills.grasp_choice`). No grasp fitting the
gripper fails with ``no grasp fits: ...``; none reachable with
``unreachable: ...``. For a 5 cm cube the planned top grasp is its centre, as
task format v1 files assumed.

Marker targets (top-down), and objects for an arm without a gripper. The tip
frame (the arm's ``tip_frame``, the grasp point between the fingers:
``panda_grasptarget`` on the Panda,
``wsg50_grasptarget`` on the iiwa with its WSG-50) gets the orientation::

    R = Rz(yaw_target + yaw) · Rx(π)

so its z axis points down (world −z) and it is then turned by
``yaw_target + yaw`` about world z, where ``yaw_target`` is the yaw of the
target's believed quaternion (object) or of the marker's pose. The model file
must give the tip frame this convention: z out of the gripper, the fingers
closing along its y axis, which at a total yaw of 0 is world ±y.
A parallel gripper is symmetric under a half turn, so the posture problem also
accepts the yaw + π branch and keeps whichever is nearer the current posture.
The tip position is the marker's position plus ``offset`` (world frame).

Plan (on start; :mod:`skills.approach`, docs/motion.md): the final posture
solves Pa (seed 000 eq. 6-10, with the obstacle clearance of eq. 9 from the
arm's collision spheres, :mod:`skills.avoidance`); obstacles are the table,
the other believed objects and, on a two-armed robot, the other arm. A reach
onto a grasp (an object target with ``offset`` within 3 cm) that is short and
hardly turns the hand is one straight Cartesian line with the minimum-jerk
time law; onto a grasp from farther away, a joint-space move to a pre-grasp
10 cm back along the approach axis, then the straight line. Other reaches
follow the minimum-jerk direct movement of eq. 4 over ``duration`` (lengthened
if a joint would exceed the velocity limits), with a bounce (eq. 5, posture
from Pb, eq. 11-15) when the direct path would come too close to an obstacle;
a path no bounce clears fails naming the link and what it would hit.
Carrying (the hand holds something, see "The gripper" below): the believed
object nearest the tip among those within the collision margin of the hand
is part of the moving hand, as in place (:mod:`skills.held`): its spheres
keep clear of the obstacles and its bottom stays ``TABLE_MARGIN`` above the
table. Run: one
trajectory point per control period, then hold the final posture up to 0.5 s
until the tip is within ``tolerance`` of the target.

Outcomes: ``success``; ``failure`` (no posture or path, or the tip did not
settle within tolerance: the message gives the error); ``contact`` when
``guarded`` and the wrist force deviates from its value at the start by more
than ``contact_force`` (norm of the force part of the wrist wrench).

The gripper. Reaching for an object with an empty hand whose fingers are
narrower than the planned grasp's opening (closed, or partly closed, on
nothing after a failed grasp), reach opens them to that opening while the arm
moves, and before a straight final segment onto the object the arm waits at
its start until they are open (at most ``OPEN_TIME`` plus the stroke at the
gripper's speed; else ``failure`` saying the gripper did not open); a reach
that ends without such a segment (an approach above the object) succeeds
only once they are open. The hand counts as holding something when every
tactile finger reads more than ``NO_CONTACT`` (without tactile fingers: the
gripper pushes with more than ``NO_CONTACT`` at a width above its closed
width); then, as for a marker target or fingers already open wide enough,
the gripper's command is left as it is (reach while holding is a carry:
opening would drop the object).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from forethought.architecture.interfaces import (
    GripperCommand,
    GripperSpec,
    ObjectBelief,
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.geometry import object_half_extents
from forethought.skills.approach import ReachPlan, plan_reach
from forethought.skills.base import Done, Skill
from forethought.skills.collision import (
    arm_spheres,
    object_obstacle,
    scene_obstacles,
    signed_distance,
)
from forethought.skills.commanders import Chain, hold
from forethought.skills.context import arm_kinematics, gripper_of, lookup_target
from forethought.skills.grasp_choice import GRASP_CHOICES, choose_grasp, rotate_z
from forethought.skills.grasp_planner import ApproachChoice, Grasp
from forethought.skills.held import with_held_object
from forethought.skills.kinematics import tip_error
from forethought.skills.planning import TABLE_MARGIN
from forethought.skills.ports import HAND_PARAM, TIP_ERROR
from forethought.skills.posture import grasp_rotation
from forethought.skills.sensors import NO_CONTACT, GripWatch, watch_held, wrist_force

#: Longest time (s) the final posture is held waiting for the tip to settle.
SETTLE_TIME = 0.5
#: m: a reach to an object with an offset up to this grasps it (straight final segment).
ONTO_OBJECT = 0.03
#: Opening an empty gripper: longest wait (s) beyond the stroke at the gripper's speed, the
#: width (m) short of the grasp's opening that will do, and the force limit (N) of the
#: opening fingers.
OPEN_TIME = 1.0
OPEN_SLACK = 0.002
OPEN_FORCE = 10.0
#: Width (m) above the closed width below which fingers are closed (on nothing).
CLOSED_MARGIN = 0.002


def hand_holds(state: RobotState, arm: str, gripper: GripperSpec) -> bool:
    """Whether the gripper on ``arm`` holds something (see module docstring, "The gripper").

    Every tactile finger reads more than :data:`~skills.sensors.NO_CONTACT` N;
    a gripper without tactile fingers: its effort exceeds that and its width is
    above ``min_width`` by more than :data:`CLOSED_MARGIN` m.
    """
    gs = state.grippers.get(arm)
    if gs is None:
        return False
    touch = np.asarray(gs.tactile, dtype=float)
    if touch.size:
        return bool(np.all(touch > NO_CONTACT))
    return float(gs.effort) > NO_CONTACT and gs.width > gripper.min_width + CLOSED_MARGIN


class Reach(Skill):
    """Approach a target with the tip in a top-down grasp pose (see module docstring)."""

    spec = SkillSpec(
        name="reach",
        doc="move the tip to a grasp pose planned from the target object (or top-down at a "
            "marker), minimum-jerk (seed 000)",
        params=(
            ParamSpec("target", "target", doc="the object or marker to approach"),
            ParamSpec("offset", "vec3", "m", (0.0, 0.0, 0.0),
                      "offset of the tip from the planned grasp point (object) or the marker's "
                      "position, world frame"),
            ParamSpec("yaw", "float", "rad", 0.0, "gripper yaw about world z, added to the "
                      "planned grasp's (object) or the marker's yaw"),
            ParamSpec("grasp", "str", "", "auto", "which grasp of an object target: 'auto' "
                      "(top if one is reachable, else side), 'top' or 'side'",
                      choices=GRASP_CHOICES),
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

    #: The planned grasp of an object target (None for a marker), set on start.
    grasp: Grasp | None = None
    error: str | None = None

    def _pose(self, name: str, q0: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The tip pose (position, rotation) this reach goes to; None after setting ``error``."""
        ctx, p = self.ctx, self.params
        target, yaw_t, belief = lookup_target(ctx.world, name)
        if belief is None:
            return target + p.offset, grasp_rotation(yaw_t + p.yaw)
        # One of GRASP_CHOICES: the spec's choices, which Params checked.
        choice = cast(ApproachChoice, p.grasp)
        try:
            gripper = gripper_of(ctx)
        except KeyError:
            # An arm without a gripper reaches to the object's centre, top-down (as before).
            return target + p.offset, grasp_rotation(yaw_t + p.yaw)
        chosen = choose_grasp(self.kin, gripper, belief, ctx.world.table_height(),
                              choice, q0, np.asarray(p.offset), p.yaw)
        if chosen.grasp is None:
            self.error = f"{ctx.path}: reach '{name}': {chosen.message}"
            return None
        self.grasp = chosen.grasp
        return chosen.grasp.position + p.offset, rotate_z(p.yaw, chosen.grasp.rotation)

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
        self.motion: Chain | None = None
        self.plan: ReachPlan | None = None
        self.k = 0
        self.settle_start: float | None = None
        self.final_error = float("nan")
        self.grasp = None
        self.open_cmd: GripperCommand | None = None
        name: str = p.target
        try:
            pose = self._pose(name, self.q_last)
        except KeyError as e:
            self.error = f"{ctx.path}: reach: {e.args[0]}"
            return
        except ValueError as e:
            self.error = f"{ctx.path}: reach '{name}': {e}"
            return
        if pose is None:
            return
        self.position, self.rotation = pose
        held = self._held(state, name)
        exclude = (name,) if held is None else (name, held.name)
        obstacles, spheres = scene_obstacles(ctx.embodiment, ctx.world, arm, state, exclude)
        margin = TABLE_MARGIN
        if held is not None:
            # Carrying: the held object moves with the hand, its bottom above the table.
            spheres = with_held_object(spheres, self.q_last, held.name, held.shape, held.size,
                                       held.pose.position, held.pose.orientation)
            tip = self.kin.fk(self.q_last)[0]
            bottom = float(held.pose.position[2]) - float(
                object_half_extents(held.shape, held.size)[2])
            margin += max(0.0, float(tip[2]) - bottom)
        # Onto a grasp (a descent, or a reach straight to one) the last segment is a line.
        onto = self.grasp is not None and float(np.linalg.norm(p.offset)) <= ONTO_OBJECT
        self.plan = plan_reach(ctx, self.kin, self.q_last, self.position, self.rotation,
                               p.duration, table_z=ctx.world.table_height(), onto_object=onto,
                               obstacles=obstacles, spheres=spheres, margin=margin)
        if self.plan.motion is None:
            self.error = f"{ctx.path}: reach '{name}': {self.plan.message}"
            return
        self.motion = self.plan.motion
        self._plan_opening(state)

    def _held(self, state: RobotState, target: str) -> ObjectBelief | None:
        """The believed object the hand holds (module docstring, "Carrying"), or None."""
        ctx = self.ctx
        try:
            gripper = ctx.embodiment.gripper_of(ctx.arm)
        except KeyError:
            return None
        if not hand_holds(state, ctx.arm, gripper):
            return None
        spheres = arm_spheres(ctx.embodiment, ctx.arm)
        cs = spheres.centers(self.q_last)[spheres.gripper]
        radii = spheres.radii[spheres.gripper]
        tip = self.kin.fk(self.q_last)[0]
        best: tuple[float, ObjectBelief] | None = None
        for n in ctx.world.object_names():
            if n == target:
                continue
            b = ctx.world.object(n)
            ob = object_obstacle(n, b.shape, b.size, b.pose.position, b.pose.orientation)
            if float(np.min(signed_distance(cs, radii, ob))) >= spheres.margin:
                continue
            d = float(np.linalg.norm(np.asarray(b.pose.position, dtype=float) - tip))
            if best is None or d < best[0]:
                best = (d, b)
        return None if best is None else best[1]

    def _plan_opening(self, state: RobotState) -> None:
        """Open an empty hand narrower than the grasp's opening (module docstring)."""
        self.open_cmd = None
        self.open_wait: float | None = None
        self.line_start = -1
        if self.grasp is None or self.motion is None:
            return
        g = self.ctx.embodiment.gripper_of(self.ctx.arm)
        gs = state.grippers.get(self.ctx.arm)
        self.opening = min(self.grasp.opening, g.max_width)
        if gs is None or gs.width >= self.opening - OPEN_SLACK or hand_holds(state,
                                                                              self.ctx.arm, g):
            return
        self.open_cmd = GripperCommand(width=self.opening, speed=g.max_speed,
                                       force=min(OPEN_FORCE, g.max_force))
        self.open_time = OPEN_TIME + (self.opening - gs.width) / max(g.max_speed, 1e-6)
        self.open_from = gs.width
        line = self.plan.line if self.plan is not None else None
        if line is not None and self.motion.parts[-1] is line:
            self.line_start = int(self.motion.starts[-1])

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
        opened = self._opened(state)
        if not self.motion.finished(self.k):
            if self.k == self.line_start and not opened:
                # The fingers must be open before the straight segment onto the object.
                assert self.plan is not None and self.plan.line is not None
                return self._wait_open(state) or self._opening(hold(arm, self.plan.line.q))
            cmd = self.motion.command(self.k)
            self.k += 1
            return self._opening(cmd)
        if self.settle_start is None:
            self.settle_start = state.time
        self.final_error, _ = tip_error(self.kin, q, self.position)
        if self.final_error <= self.tolerance and opened:
            return Done("success", self._notes())
        if not opened:
            return self._wait_open(state) or self._opening(self.motion.command(self.k))
        if state.time - self.settle_start >= SETTLE_TIME - 1e-9:
            return Done("failure", f"{self.ctx.path}: reach: tip error "
                                   f"{self.final_error * 1000:.1f} mm after settling "
                                   f"{SETTLE_TIME:.1f} s exceeds the tolerance "
                                   f"{self.tolerance * 1000:.1f} mm. {self._notes()}".strip())
        return self.motion.command(self.k)

    def _opened(self, state: RobotState) -> bool:
        """True unless this reach opens the gripper and the fingers are not yet open."""
        if self.open_cmd is None:
            return True
        gs = state.grippers[self.ctx.arm]
        if gs.width >= self.opening - OPEN_SLACK:
            self.open_cmd = None  # open: the gripper keeps its last command
            if self.plan is not None:
                self.plan.notes.append(f"opened the empty gripper from "
                                       f"{self.open_from * 1000:.0f} mm to "
                                       f"{self.opening * 1000:.0f} mm")
            return True
        return False

    def _wait_open(self, state: RobotState) -> Done | None:
        """Failure when the fingers have not opened in time (the wait starts on first call)."""
        if self.open_wait is None:
            self.open_wait = state.time
        if state.time - self.open_wait < self.open_time - 1e-9:
            return None
        width = state.grippers[self.ctx.arm].width
        return Done("failure", f"{self.ctx.path}: reach: the gripper did not open to the "
                               f"grasp's {self.opening * 1000:.0f} mm (width {width * 1000:.1f} "
                               f"mm after {self.open_time:.1f} s): the fingers would hit the "
                               f"object")

    def _opening(self, cmd: RobotCommand) -> RobotCommand:
        """``cmd`` with the opening gripper command while the fingers open."""
        if self.open_cmd is None:
            return cmd
        return RobotCommand(arms=dict(cmd.arms), grippers={**cmd.grippers,
                                                           self.ctx.arm: self.open_cmd})

    def _notes(self) -> str:
        return "; ".join(self.plan.notes) if self.plan is not None else ""

    def on_halt(self) -> RobotCommand | None:
        return hold(self.ctx.arm, self.q_last)

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if np.isfinite(self.final_error):
            out["tip_error"] = self.final_error
        if self.plan is not None and self.plan.motion is not None:
            out["planned_duration"] = self.plan.duration
            out["lengthened"] = 1.0 if self.plan.lengthened else 0.0
            out["bounce"] = 1.0 if self.plan.bounced else 0.0
        return out
