"""bimanual_grasp: both hands take one object, each on its own side, and share its load.

Hand ports ``first`` and ``second`` (``hands="left right"``): the compiler
maps them to two distinct arms.

1. **Choose a pair** (on start, :func:`skills.two_hands.grasp_pairs`): the
   grasp planner's candidates for the believed object (``grasp`` = ``auto``,
   ``top`` or ``side``), top grasps also slid toward the object's two ends;
   for each arm the ones it reaches (the grasp and ``approach_distance``
   behind it, seed 000 eq. 6-10), then the pair on opposite sides of the
   object's centre, far enough apart for two hands, with the two arms'
   collision spheres clear of each other at the grasp postures, lowest summed
   posture cost (seed 000 eq. 6) first. None: ``failure`` naming why
   (nothing fits the gripper, one arm reaches nothing, no pair keeps the arms
   apart).
2. **Approach** both at once (:func:`skills.approach.plan_reach`, as
   ``reach`` does onto an object): a joint-space move to ``approach_distance``
   back along each grasp's approach axis, then a straight line onto the
   grasp; each arm's plan keeps clear of the table, the other believed
   objects and the other arm at its start posture. Both grippers open to
   their grasp's opening on the way.
3. **Close** both with tactile confirmation (``haptic_grasp``'s closing and
   squeeze, :class:`skills.library.grasp.HapticGrasp`, imported): each hand
   squeezes what half the believed mass needs, with no torque about its grasp
   point (the other hand holds the other side). ``success`` once both hands
   report success; the first hand that fails fails the skill, named.

Signals (both hands): ``grasp_width_first``/``_second`` (m, when every finger
first felt contact), ``grip_force_first``/``_second`` (mean tactile reading,
N), and recorded: ``separation`` (m between the two grasp points).
"""

from __future__ import annotations

from typing import Any, cast

import numpy as np

from forethought.architecture.interfaces import (
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.skills.base import Done, Skill, SkillContext
from forethought.skills.collision import arm_spheres, world_obstacles
from forethought.skills.context import arm_kinematics
from forethought.skills.grasp_choice import GRASP_CHOICES
from forethought.skills.grasp_planner import ApproachChoice, Grasp
from forethought.skills.grip_force import Squeeze, contact_friction, squeeze_to_carry
from forethought.skills.library.grasp import CENTRE_TIME, HapticGrasp
from forethought.skills.two_hands import (
    MIN_SEPARATION,
    MoveTo,
    Reachable,
    SideBySide,
    arm_grasps,
    grasp_pairs,
)

#: The hand ports, in the order a state names their roles (``hands="left right"``).
PORTS = ("first", "second")


class ShareGrasp(HapticGrasp):
    """``haptic_grasp`` for one hand of two, at the grasp the pair chose for it.

    * **The grasp is given** (``grasp``, the pair's), not looked up among the
      planner's candidates: a grasp slid toward the object's end is none of
      them, and without it the closing cannot centre on the first contact
      (step 1b of ``haptic_grasp``). It centres only after the push of step 2
      failed (one finger for the whole ramp): a box five times heavier than
      believed does not come to the middle (issue 8, heavy_object: 6 of 10
      bimanual_carry episodes failed there), while a hand that centres where
      the belief's does not leaves the belief inconsistent (``_start_follow``).
    * **Half the load, no torque**: the other hand holds the object's other
      side, so its weight is shared and its torque about this grasp point is
      taken by the other hand.
    * **No vertical yield** (step 2b): the hands hold one long object lying on
      the table, whose contact with the pads is stiff: 0.1 mm up (each hand
      yielding by itself, or both together) already lifts it off the table,
      so the hands end carrying a believed 0.8 kg box but not a real one five
      times heavier, whose wrist forces then differ from the prediction by
      more than their tolerance (measured on bimanual_carry.xml's box: 6.5 N
      against 5.4 N; without the yield 4.5 N). The object stays on the table
      with the pads' preload until ``bimanual_lift`` weighs it.
    """

    def __init__(self, params: dict[str, Any], ctx: SkillContext, grasp: Grasp) -> None:
        super().__init__(params, ctx)
        self.planned = grasp
        self.push_failed = False

    def _choose(self, state: RobotState) -> None:
        self.grasp, self.error = self.planned, None

    def _start_follow(self, state: RobotState, touch: np.ndarray) -> bool:
        # Push first: a hand that moves while the belief's does not (its object stands where
        # believed) is synced to the robot with the object it holds carried along, once per
        # arm, which for an object in two hands misplaces it against the first hand's fingers
        # (bimanual_carry nominal seed 5: hands centred 2.3 and 2.7 mm, a predicted share of
        # 0.20 and wrist surprises at the set-down). Centre only when the push fails.
        return self.push_failed and super()._start_follow(state, touch)

    def _squeeze_step(self, state: RobotState, touch: np.ndarray) -> RobotCommand | Done:
        if (self.contact_width is None and not self.push_failed and self.touch_time is not None
                and state.time - self.touch_time >= CENTRE_TIME - self.ctx.control_dt - 1e-9
                and not bool(np.all(touch > self.contact_force))
                and bool(np.any(touch > self.contact_force))):
            # One finger has pushed the whole ramp and the object did not come to the middle
            # (heavier than believed, or blocked): centre the hand on that finger's contact.
            self.push_failed = True
            if self._start_follow(state, touch):
                return self._follow_step(state)
        return super()._squeeze_step(state, touch)

    def _squeeze(self, state: RobotState) -> Squeeze:
        p, g = self.params, self.gripper
        obj = self.ctx.world.object(p.object)
        _, r_tip = arm_kinematics(self.ctx).fk(np.asarray(state.arms[self.ctx.arm].q,
                                                          dtype=float))
        return squeeze_to_carry(
            0.5 * obj.mass, contact_friction(obj.friction, g.finger_friction), obj.shape,
            r_tip[:, 1], np.zeros(3), carry_acceleration=p.carry_acceleration,
            limit=g.max_force, safety=p.safety, floor=min(p.force, g.max_force))

    def _yield_step(self, state: RobotState) -> RobotCommand | None:
        return None


class BimanualGrasp(Skill):
    """Both hands grasp one object on opposite sides (see module docstring)."""

    spec = SkillSpec(
        name="bimanual_grasp",
        doc="both hands reach grasps on opposite sides of one object (chosen for both arms "
            "at once), close with tactile confirmation and share its load",
        params=(
            ParamSpec("object", "object", doc="the object both hands take"),
            ParamSpec("grasp", "str", "", "auto", "which grasps: 'auto', 'top' or 'side'",
                      choices=GRASP_CHOICES),
            ParamSpec("approach_distance", "float", "m", 0.1, "the straight final approach "
                      "onto each grasp", minimum=0.0),
            ParamSpec("duration", "float", "s", 2.5, "movement time to the pre-grasps",
                      minimum=0.1),
            ParamSpec("force", "float", "N", 10.0, "least squeeze per finger", minimum=0.0),
            ParamSpec("carry_acceleration", "float", "m/s^2", 3.0, "largest acceleration "
                      "of the held object the squeeze must withstand", minimum=0.0),
        ),
        hands=PORTS,
        signals=(
            SignalSpec("grasp_width_first", "width", "m", "first hand's width at contact"),
            SignalSpec("grasp_width_second", "width", "m", "second hand's width at contact"),
            SignalSpec("grip_force_first", "tactile", "N", "first hand's mean tactile reading"),
            SignalSpec("grip_force_second", "tactile", "N",
                       "second hand's mean tactile reading"),
            SignalSpec("separation", "recorded", "m", "distance between the grasp points"),
        ),
        needs=frozenset({"arms>=2", "gripper:parallel", "tactile"}),
        timeout=20.0,
    )

    def on_start(self, state: RobotState) -> None:
        self.error: str | None = None
        self.phase: SideBySide | None = None
        self.closers: dict[str, ShareGrasp] = {}
        self.pair: tuple[Reachable, Reachable] | None = None
        self.arms = [self.ctx.arm_of(p) for p in PORTS]
        try:
            self.pair = self._choose(state)
        except (KeyError, ValueError) as e:
            self.error = f"{self.ctx.path}: bimanual_grasp: {e.args[0]}"
            return
        if self.pair is None:
            return
        pieces = {port: MoveTo(self.ctx.for_arm(arm), r.grasp.position, r.grasp.rotation,
                               self.params.duration, exclude=(self.params.object,),
                               onto_object=True, opening=r.grasp.opening)
                  for port, arm, r in zip(PORTS, self.arms, self.pair, strict=True)}
        self.phase = SideBySide(pieces)
        self.closing = False

    def _choose(self, state: RobotState) -> tuple[Reachable, Reachable] | None:
        p, ctx = self.params, self.ctx
        # One of GRASP_CHOICES: the spec's choices, which Params checked.
        choice = cast(ApproachChoice, p.grasp)
        belief = ctx.world.object(p.object)
        reach: list[list[Reachable]] = []
        centre = np.asarray(belief.pose.position, dtype=float)
        for port, arm in zip(PORTS, self.arms, strict=True):
            q0 = np.asarray(state.arms[arm].q, dtype=float)
            found = arm_grasps(ctx, arm, belief, choice, q0, p.approach_distance,
                               world_obstacles(ctx.world, (p.object,)),
                               slide=0.5 * MIN_SEPARATION, keep_unslid=False, side_of=centre)
            if not found.reachable:
                if found.tried == 0:
                    self.error = (f"{ctx.path}: bimanual_grasp '{p.object}': no grasp for two "
                                  f"hands fits the {port} hand's gripper on its side "
                                  f"({found.planned} one-hand grasps fit)")
                    return None
                first = f" (first: {found.reasons[0]})" if found.reasons else ""
                self.error = (f"{ctx.path}: bimanual_grasp '{p.object}': unreachable: arm "
                              f"'{arm}' ({port} hand) reaches none of the {found.tried} grasps "
                              f"on its side{first}")
                return None
            reach.append(found.reachable)
        spheres = (arm_spheres(ctx.embodiment, self.arms[0]),
                   arm_spheres(ctx.embodiment, self.arms[1]))
        pairs = grasp_pairs(reach[0], reach[1], centre, spheres)
        if not pairs:
            self.error = (f"{ctx.path}: bimanual_grasp '{p.object}': no pair of grasps on "
                          f"opposite sides keeps the arms clear of each other "
                          f"({len(reach[0])} x {len(reach[1])} reachable grasps tried)")
            return None
        return pairs[0]

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.error is not None or self.phase is None:
            return Done("failure", self.error or "bimanual_grasp: no plan")
        out = self.phase.step(state)
        if not isinstance(out, Done):
            return out
        if out.outcome != "success":
            return Done("failure", f"{self.ctx.path}: bimanual_grasp: "
                                   f"{'closing' if self.closing else 'approach'}: {out.message}")
        if self.closing:
            return Done("success", f"both hands hold '{self.params.object}': {out.message}")
        self.closing = True
        p = self.params
        assert self.pair is not None
        for port, arm, reach in zip(PORTS, self.arms, self.pair, strict=True):
            self.closers[port] = ShareGrasp(
                {"object": p.object, "force": p.force,
                 "carry_acceleration": p.carry_acceleration},
                self.ctx.for_arm(arm), reach.grasp)
        self.phase = SideBySide(dict(self.closers))
        return self.step(state)  # the closing starts in this period

    def on_halt(self) -> RobotCommand | None:
        return self.phase.halt() if self.phase is not None else None

    def signals(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for port, closer in self.closers.items():
            sig = closer.signals()
            out[f"grip_force_{port}"] = sig["grip_force"]
            if "grasp_width" in sig:
                out[f"grasp_width_{port}"] = sig["grasp_width"]
        if self.pair is not None:
            out["separation"] = float(np.linalg.norm(self.pair[0].grasp.position
                                                     - self.pair[1].grasp.position))
        return out
