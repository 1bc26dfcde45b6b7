"""regrasp: hand a held object over from one hand to the other (seed 000, movements 1-4).

Hand ports ``giver`` (holds ``object`` at the start) and ``taker`` (free), on
two distinct arms. Seed 000's reach-grasp-regrasp-place sequence (§4,
movements 2 and 3: "transporting the column from the left to the right
hand", "reaching and grasping the column using the right hand"):

1. **Handover pose** (on start). The object centre goes to one of a few
   points midway between the two arms' bases (in front of them, at
   ``height`` and 5 cm above and below it); the giver keeps its grasp (the
   tip's offset from the object and its orientation). A point is taken when
   the giver reaches it and the taker reaches a free grasp of the object
   there, each posture solving Pa with the obstacle clearance of eq. 9 (seed
   000; :func:`skills.avoidance.collision_free_posture`): the taker's keeps
   its spheres' margin from the giver's arm, hand and fingers at the giver's
   handover posture, so grasps on the side the giver's hand occupies are
   excluded. The taker's grasps come from the grasp planner (``taker_grasp``:
   ``side`` by default: a giver that picked the object from above holds its
   top, the taker takes it from the side, and ``place`` with
   ``keep_orientation`` stands it upright again; ``top`` or ``auto``), also
   slid along the pads' width (below or above the giver's hand); lowest
   posture cost (seed 000 eq. 6) first. None: ``failure`` naming why, before
   anything moves.
2. **Bring**: the giver moves the object to the handover pose (clear of the
   table, other objects and the taker's arm).
3. **Reach**: the taker goes onto its grasp: pre-grasp ``approach_distance``
   back along the approach axis, then a straight line, gripper open.
4. **Close**: the taker closes with tactile feedback and squeezes what the
   object needs (``haptic_grasp``, :class:`skills.library.grasp.HapticGrasp`).
5. **Let go**: only once the taker holds (its closing succeeded: every
   tactile finger above half its squeeze), the giver opens to its grasp's
   opening; then, after a still hold, the taker's tactile fingers must all
   still read contact and its wrist must carry at least ``min_load`` of the
   believed weight (the wrist force along -z beyond the hand's own weight;
   while both hold, the two wrists share it however the contacts fall, so
   only the reading after the giver opened tells). Otherwise ``failure``: the
   taker did not take the object (the giver has let go: it dropped or hangs).
6. **Retreat**: the giver backs off ``retreat`` m along its approach axis.

Prediction runs all this in the belief world; a handover in which the object
would fall (the taker's squeeze cannot hold it, or it slips out when the giver
opens) fails there, and the executor does not act it.

Signals: ``handover_position`` (m, object centre at the handover, recorded),
``grasp_width`` (taker, m), ``grip_force`` (taker, mean tactile reading, N),
``taker_load`` (N, the weight the taker's wrist carries after the giver let go).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, cast

import numpy as np

from forethought.architecture.interfaces import (
    GripperCommand,
    ParamSpec,
    Pose,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.geometry import GRAVITY
from forethought.skills.avoidance import collision_free_posture
from forethought.skills.base import Done, Skill
from forethought.skills.collision import Obstacle, arm_spheres, world_obstacles
from forethought.skills.commanders import CartesianLine
from forethought.skills.context import arm_kinematics, gripper_of
from forethought.skills.grasp_choice import GRASP_CHOICES
from forethought.skills.grasp_planner import ApproachChoice
from forethought.skills.library.grasp import HapticGrasp
from forethought.skills.planning import max_step
from forethought.skills.sensors import NO_CONTACT, tactile, wrist_force
from forethought.skills.two_hands import (
    OPEN_FORCE,
    MoveTo,
    Reachable,
    arm_base,
    arm_grasps,
)

PORTS = ("giver", "taker")
#: s: still hold before the taker's wrist is read (after the giver opened).
WEIGH_TIME = 0.4
#: s: longest time the giver's fingers take to open.
OPEN_TIME = 1.0
#: m: the handover points: ahead of the bases' midpoint, and the heights around ``height``.
AHEAD = (0.45, 0.35, 0.55)
HEIGHT_STEPS = (0.0, 0.05, -0.05)
#: m: least slide of a taker's grasp candidate along the pads' width (a shorter one is the same).
SLIDE = 0.02


def handover_points(base_a: np.ndarray, base_b: np.ndarray, height: float) -> list[np.ndarray]:
    """Candidate object centres (3,) m between two arm bases, most natural first.

    Midway between the bases in the horizontal plane, ``AHEAD`` m out along
    the bisector of the line between them (toward +x of the world when the
    bases stand side by side along y), at ``height`` plus ``HEIGHT_STEPS``.
    """
    mid = 0.5 * (base_a + base_b)
    across = base_b - base_a
    ahead = np.array([-across[1], across[0], 0.0])
    ahead = ahead / max(float(np.linalg.norm(ahead)), 1e-9)
    if ahead[0] < 0.0:
        ahead = -ahead
    return [np.array([mid[0], mid[1], 0.0]) + d * ahead + np.array([0.0, 0.0, height + dz])
            for dz in HEIGHT_STEPS for d in AHEAD]


def _arm_obstacles(name: str, centres: np.ndarray, radii: np.ndarray) -> list[Obstacle]:
    return [Obstacle(f"{name} sphere {i}", "sphere", c, np.eye(3), np.full(3, r))
            for i, (c, r) in enumerate(zip(centres, radii, strict=True))]


class Regrasp(Skill):
    """Hand a held object from the giver hand to the taker hand (module docstring)."""

    spec = SkillSpec(
        name="regrasp",
        doc="hand the held object over to the other hand at a pose both reach; the giver "
            "lets go only once the taker holds it (seed 000 movements 2-3)",
        params=(
            ParamSpec("object", "object", doc="the object the giver holds"),
            ParamSpec("height", "float", "m", 0.25, "preferred height of the object at the "
                      "handover", minimum=0.05),
            ParamSpec("taker_grasp", "str", "", "side", "the taker's grasp: 'side', 'top' or "
                      "'auto'"),
            ParamSpec("approach_distance", "float", "m", 0.1, "the taker's straight final "
                      "approach", minimum=0.0),
            ParamSpec("duration", "float", "s", 2.5, "movement time of the bring and reach",
                      minimum=0.1),
            ParamSpec("retreat", "float", "m", 0.1, "how far the giver backs off",
                      minimum=0.0),
            ParamSpec("min_load", "float", "", 0.5, "least share of the believed weight the "
                      "taker's wrist must carry after the giver let go", minimum=0.0),
            ParamSpec("set_down", "target", "", "", "where an embodiment with one arm sets the "
                      "object down to grasp it again (its [substitutions]); unused with two"),
        ),
        hands=PORTS,
        signals=(
            SignalSpec("handover_position", "recorded", "m", "object centre at the handover"),
            SignalSpec("grasp_width", "width", "m", "the taker's width at contact"),
            SignalSpec("grip_force", "tactile", "N", "the taker's mean tactile reading"),
            SignalSpec("taker_load", "load", "N",
                       "weight on the taker's wrist after the giver let go"),
        ),
        needs=frozenset({"arms>=2", "gripper:parallel", "tactile", "wrist_wrench"}),
        timeout=30.0,
    )

    def on_start(self, state: RobotState) -> None:
        self.giver, self.taker = (self.ctx.arm_of(p) for p in PORTS)
        self.error: str | None = None
        self.phase = "bring"
        self.piece: Any = None
        self.closer: HapticGrasp | None = None
        self.handover: np.ndarray | None = None
        self.load = float("nan")
        self.t_phase = state.time
        self.started = False
        self.giver_opening = 0.0
        p = self.params
        if p.taker_grasp not in GRASP_CHOICES:
            self.error = (f"{self.ctx.path}: regrasp: taker_grasp '{p.taker_grasp}': expected "
                          f"one of {', '.join(GRASP_CHOICES)}")
            return
        touch = tactile(state, self.giver)
        if not len(touch) or bool(np.any(touch <= NO_CONTACT)):
            self.error = (f"{self.ctx.path}: regrasp: the giver hand (arm '{self.giver}') does "
                          f"not hold '{p.object}' (tactile {np.round(touch, 2).tolist()} N)")
            return
        try:
            self._plan(state)
        except KeyError as e:
            self.error = f"{self.ctx.path}: regrasp: {e.args[0]}"

    # ------------------------------------------------------------------ planning

    def _plan(self, state: RobotState) -> None:
        """Choose the handover point and the taker's grasp (step 1), or set ``error``."""
        ctx, p = self.ctx, self.params
        belief = ctx.world.object(p.object)
        centre0 = np.asarray(belief.pose.position, dtype=float)
        gctx = ctx.for_arm(self.giver)
        gkin = arm_kinematics(gctx)
        qg0 = np.asarray(state.arms[self.giver].q, dtype=float)
        qt0 = np.asarray(state.arms[self.taker].q, dtype=float)
        tip0, r_tip = gkin.fk(qg0)
        offset = tip0 - centre0
        gsph = arm_spheres(ctx.embodiment, self.giver)
        table_z = ctx.world.table_height()
        others = world_obstacles(ctx.world, (p.object,))
        choice = cast(ApproachChoice, p.taker_grasp)  # checked in on_start
        reasons: list[str] = []
        for h in handover_points(arm_base(ctx.embodiment, self.giver),
                                 arm_base(ctx.embodiment, self.taker), p.height):
            at, _ = collision_free_posture(gkin, gsph, qg0, h + offset, r_tip, others,
                                           table_z=table_z, margin=gsph.margin)
            if not at.success:
                reasons.append(f"giver at {np.round(h, 2).tolist()}: {at.message}")
                continue
            moved = replace(belief, pose=Pose((float(h[0]), float(h[1]), float(h[2])),
                                              belief.pose.orientation))
            # Also slid along the pads' width, away from the giver's hand if the object is long
            # enough: the spheres' clearance from the giver's arm decides which side is free.
            giver_arm = _arm_obstacles(f"the giver arm '{self.giver}'", gsph.centers(at.q),
                                       gsph.radii)
            found = arm_grasps(ctx, self.taker, moved, choice, qt0, p.approach_distance,
                               others + giver_arm, slide=SLIDE, keep_unslid=True)
            ok = found.reachable
            if not ok:
                first = f" (first: {found.reasons[0]})" if found.reasons else ""
                reasons.append(f"taker at {np.round(h, 2).tolist()}: none of {found.tried} "
                               f"grasps is free and reachable{first}")
                continue
            best: Reachable = min(ok, key=lambda r: r.cost)
            self.handover, self.tip_h, self.r_tip = h, h + offset, r_tip
            self.taker_grasp = best.grasp
            self.piece = MoveTo(gctx, self.tip_h, r_tip, p.duration)
            return
        first = f"; first: {reasons[0]}" if reasons else ""
        self.error = (f"{ctx.path}: regrasp '{p.object}': no handover pose both arms reach "
                      f"without collision ({len(reasons)} tried{first})")

    # ------------------------------------------------------------------ running

    def _next(self, phase: str, state: RobotState) -> None:
        self.phase, self.t_phase, self.started = phase, state.time, False
        ctx, p = self.ctx, self.params
        if phase == "reach":
            g = self.taker_grasp
            self.piece = MoveTo(ctx.for_arm(self.taker), g.position, g.rotation, p.duration,
                                exclude=(p.object,), onto_object=True, opening=g.opening)
        elif phase == "close":
            self.closer = HapticGrasp({"object": p.object}, ctx.for_arm(self.taker))
            self.piece = self.closer
        elif phase == "open":
            gs = gripper_of(ctx.for_arm(self.giver))
            self.giver_opening = min(gs.max_width,
                                     float(state.grippers[self.giver].width) + 0.02)
        elif phase == "retreat":
            gkin = arm_kinematics(ctx.for_arm(self.giver))
            q = np.asarray(state.arms[self.giver].q, dtype=float)
            tip, r = gkin.fk(q)
            self.piece = _Line(CartesianLine(self.giver, gkin, q, tip - p.retreat * r[:, 2],
                                             max(1.0, p.retreat / 0.08), ctx.control_dt,
                                             max_step(ctx.for_arm(self.giver), gkin)))

    def _taker_weight(self, state: RobotState) -> float:
        kin = arm_kinematics(self.ctx.for_arm(self.taker))
        return float(-wrist_force(state, self.taker)[2] - kin.wrist_mass * GRAVITY)

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.error is not None:
            return Done("failure", self.error)
        if self.phase in ("bring", "reach", "close", "retreat"):
            if not self.started:
                self.piece.on_start(state)
                self.started = True
            out = self.piece.step(state)
            if not isinstance(out, Done):
                return out
            if out.outcome != "success":
                who = "giver" if self.phase in ("bring", "retreat") else "taker"
                return Done("failure", f"{self.ctx.path}: regrasp: {self.phase} ({who}): "
                                       f"{out.message}")
            if self.phase == "retreat":
                where = [] if self.handover is None else np.round(self.handover, 3).tolist()
                return Done("success", f"handed '{self.params.object}' over at {where} m; the "
                                       "taker "
                                       f"carries {self.load:.2f} N")
            self._next({"bring": "reach", "reach": "close", "close": "open"}[self.phase],
                       state)
            return self.step(state)
        return self._let_go(state)

    def _let_go(self, state: RobotState) -> RobotCommand | Done:
        """Step 5: the giver opens; after a still hold, the taker must carry the object."""
        g = gripper_of(self.ctx.for_arm(self.giver))
        t = state.time - self.t_phase
        cmd = RobotCommand(grippers={self.giver: GripperCommand(
            self.giver_opening, g.max_speed, min(OPEN_FORCE, g.max_force))})
        if t < OPEN_TIME + WEIGH_TIME - 1e-9:
            return cmd
        touch = tactile(state, self.taker)
        weight = self.ctx.world.object(self.params.object).mass * GRAVITY
        self.load = self._taker_weight(state)
        if not len(touch) or bool(np.any(touch <= NO_CONTACT)) \
                or self.load < self.params.min_load * weight:
            return Done("failure", f"{self.ctx.path}: regrasp: the taker (arm '{self.taker}') "
                                   f"did not take '{self.params.object}' when the giver let "
                                   f"go: tactile {np.round(touch, 2).tolist()} N, wrist "
                                   f"carries {self.load:.2f} N of {weight:.2f} N (dropped "
                                   "or slipping)")
        self._next("retreat", state)
        return self.step(state)

    def on_halt(self) -> RobotCommand | None:
        return self.piece.on_halt() if self.piece is not None else None

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.handover is not None:
            out["handover_position"] = [float(v) for v in self.handover]
        if self.closer is not None and hasattr(self.closer, "last_tactile"):
            sig = self.closer.signals()
            out["grip_force"] = sig["grip_force"]
            if "grasp_width" in sig:
                out["grasp_width"] = sig["grasp_width"]
        if np.isfinite(self.load):
            out["taker_load"] = self.load
        return out


class _Line:
    """A :class:`CartesianLine` as a piece: follow it, then done."""

    def __init__(self, line: CartesianLine) -> None:
        self.line, self.k = line, 0

    def on_start(self, state: RobotState) -> None:
        pass

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.line.finished(self.k):
            return Done("success")
        cmd = self.line.command(self.k)
        self.k += 1
        return cmd

    def on_halt(self) -> RobotCommand | None:
        return None
