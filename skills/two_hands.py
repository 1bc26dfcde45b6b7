"""Pieces that skills of two hands share: one-arm skills run side by side, grasp pairs.

:class:`SideBySide` steps one-arm skill instances (each with the context of
its own arm, :meth:`~skills.base.SkillContext.for_arm`) with the same
measured state and merges their commands: every piece commands only its own
arm and gripper, so the merge is a union. A piece that has finished gets no
more ``step`` calls; its arm and gripper hold their last command (the robot
interface's contract for absent commands). The run fails as soon as one
piece fails, naming which.

:func:`arm_grasps` is the grasp-choice rule of both two-hand skills
(bimanual_grasp and regrasp, one copy): one arm's candidates from the grasp
planner, slid along the pads' width, those it reaches.

:func:`grasp_pairs` chooses grasps for two arms on one object at once: each
arm's candidates from the grasp planner (:mod:`skills.grasp_planner`),
top grasps also slid toward the object's two ends along the tip's x axis (so
that two hands fit on one long object); a pair takes grasps on opposite sides
of the object's centre, at least ``min_separation`` apart, each reachable by
its arm (the posture solver, seed 000 eq. 6-10), with the two arms' collision
spheres (:mod:`skills.collision`) at least their margin apart at the grasp
postures. Pairs are ranked by the sum of the posture costs (seed 000 eq. 6).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Protocol

import numpy as np

from forethought.architecture.interfaces import (
    EmbodimentSpec,
    GripperCommand,
    ObjectBelief,
    RobotCommand,
    RobotState,
)
from forethought.architecture.interfaces.geometry import quat_to_matrix
from forethought.skills.approach import plan_reach
from forethought.skills.avoidance import collision_free_posture
from forethought.skills.base import Done, SkillContext
from forethought.skills.collision import ArmSpheres, Obstacle, arm_spheres, scene_obstacles
from forethought.skills.commanders import Chain, hold
from forethought.skills.context import arm_kinematics, gripper_of
from forethought.skills.grasp_choice import candidates_for, gripper_geometry
from forethought.skills.grasp_planner import ApproachChoice, Grasp, GripperGeometry
from forethought.skills.kinematics import ArmKinematics
from forethought.skills.posture import PostureResult

#: m: least distance between the two grasp points of a pair (two hands side by side).
MIN_SEPARATION = 0.12
#: N: finger force while the gripper opens on the way to a grasp.
OPEN_FORCE = 5.0
#: m: the pads of a slid grasp keep this much of the object beyond their outer edge.
END_MARGIN = 0.015


def arm_base(embodiment: EmbodimentSpec, arm: str) -> np.ndarray:
    """World position (3,) m of the base of ``arm``'s model (where the arm stands)."""
    model = embodiment.arm(arm).model
    pose = next(m.base_pose for m in embodiment.models if m.name == model)
    return np.asarray(pose.position, dtype=float)


def merge(commands: Sequence[RobotCommand]) -> RobotCommand:
    """The union of one-arm commands (each names only its own arm and gripper)."""
    out = RobotCommand()
    for c in commands:
        out.arms.update(c.arms)
        out.grippers.update(c.grippers)
    return out


class Piece(Protocol):
    """What :class:`SideBySide` runs: the lifecycle of a one-arm :class:`~skills.base.Skill`."""

    def on_start(self, state: RobotState) -> None: ...

    def step(self, state: RobotState) -> RobotCommand | Done: ...

    def on_halt(self) -> RobotCommand | None: ...


class SideBySide:
    """Run one-arm skill pieces together, one control period per :meth:`step`.

    ``pieces`` maps a label (the hand port, for messages) to a skill instance.
    :meth:`step` returns the merged command, or :class:`Done` once every
    piece has finished (``success``) or one has failed (its outcome and
    message, prefixed with its label).
    """

    def __init__(self, pieces: Mapping[str, Piece]) -> None:
        self.pieces = dict(pieces)
        self.done: dict[str, Done] = {}
        self.started = False

    def step(self, state: RobotState) -> RobotCommand | Done:
        if not self.started:
            for piece in self.pieces.values():
                piece.on_start(state)
            self.started = True
        commands: list[RobotCommand] = []
        for label, piece in self.pieces.items():
            if label in self.done:
                continue
            out = piece.step(state)
            if isinstance(out, Done):
                self.done[label] = out
                if out.outcome != "success":
                    return Done(out.outcome, f"{label} hand: {out.message}")
            else:
                commands.append(out)
        if len(self.done) == len(self.pieces):
            return Done("success", "; ".join(f"{k}: {d.message}" for k, d in self.done.items()
                                             if d.message))
        return merge(commands)

    def halt(self) -> RobotCommand:
        """The last commands of the pieces still running."""
        return merge([c for label, p in self.pieces.items() if label not in self.done
                      for c in [p.on_halt()] if c is not None])


class MoveTo:
    """One arm's move to a tip pose (a :class:`Piece`): planned on start, then followed.

    :func:`skills.approach.plan_reach` as ``reach`` plans it: onto an object
    (``onto_object``) a joint-space move to a pre-grasp and a straight line,
    else a direct (or bounced) minimum-jerk movement; clear of the table, the
    believed objects but ``exclude`` (and those the hand holds) and the other
    arms at their postures when it starts. ``opening`` (m), if given, opens
    the gripper to that width on the way; otherwise the gripper is left as it
    is. Fails, naming why, when there is no plan.
    """

    def __init__(self, ctx: SkillContext, position: np.ndarray, rotation: np.ndarray,
                 duration: float, *, exclude: Sequence[str] = (), onto_object: bool = False,
                 opening: float | None = None) -> None:
        self.ctx, self.position, self.rotation = ctx, np.asarray(position, dtype=float), rotation
        self.duration, self.exclude, self.onto, self.opening = (duration, tuple(exclude),
                                                                onto_object, opening)
        self.kin = arm_kinematics(ctx)
        self.motion: Chain | None = None
        self.error = ""
        self.k = 0
        self.q_last = np.zeros(self.kin.n)

    def on_start(self, state: RobotState) -> None:
        ctx = self.ctx
        self.q_last = np.asarray(state.arms[ctx.arm].q, dtype=float).copy()
        obstacles, spheres = scene_obstacles(ctx.embodiment, ctx.world, ctx.arm, state,
                                             self.exclude)
        plan = plan_reach(ctx, self.kin, self.q_last, self.position, self.rotation,
                          self.duration, table_z=ctx.world.table_height(),
                          onto_object=self.onto, obstacles=obstacles, spheres=spheres)
        self.motion = plan.motion
        self.error = plan.message

    def step(self, state: RobotState) -> RobotCommand | Done:
        self.q_last = np.asarray(state.arms[self.ctx.arm].q, dtype=float).copy()
        if self.motion is None:
            return Done("failure", f"no path to {np.round(self.position, 3).tolist()} m: "
                                   f"{self.error}")
        if self.motion.finished(self.k):
            return Done("success")
        cmd = self.motion.command(self.k)
        self.k += 1
        if self.opening is not None:
            g = gripper_of(self.ctx)
            cmd.grippers[self.ctx.arm] = GripperCommand(
                width=min(self.opening, g.max_width), speed=g.max_speed,
                force=min(OPEN_FORCE, g.max_force))
        return cmd

    def on_halt(self) -> RobotCommand | None:
        return hold(self.ctx.arm, self.q_last)


def slid_to_ends(g: Grasp, belief: ObjectBelief, geometry: GripperGeometry,
                 least: float = 0.5 * MIN_SEPARATION) -> list[Grasp]:
    """A grasp slid both ways along its tip x axis to near the object's ends along that axis.

    The tip's x axis is the direction along which the fingers' pads are
    ``finger_width`` wide (horizontal for a top grasp, vertical for a side
    grasp closing horizontally); the slide keeps :data:`END_MARGIN` of the
    object beyond the pads. Returns ``[]`` for an object that is not a box, or
    too short along x to slide on by ``least`` m (by default half of
    :data:`MIN_SEPARATION`: two hands side by side).

    Parameters
    ----------
    g : Grasp
        A planner candidate.
    belief : ObjectBelief
        The object (box extents), for its extent along x.
    geometry : GripperGeometry
        Finger width (m).
    """
    if belief.shape != "box":
        return []
    x = g.rotation[:, 0]
    r_obj = quat_to_matrix(belief.pose.orientation)
    half = 0.5 * np.abs(r_obj.T @ x) @ np.asarray(belief.size, dtype=float)
    slide = float(half) - 0.5 * geometry.finger_width - END_MARGIN
    if slide < least:
        return []
    centre = np.asarray(belief.pose.position, dtype=float)
    out = []
    for sign in (1.0, -1.0):
        p = g.position + sign * slide * x
        out.append(replace(g, position=p, com_offset=float(np.linalg.norm(p - centre))))
    return out


@dataclass(frozen=True)
class Reachable:
    """A grasp one arm reaches: the grasp, its posture ``q`` (n,) rad and posture cost (rad²)."""

    grasp: Grasp
    q: np.ndarray
    cost: float


def reachable_grasps(kin: ArmKinematics, grasps: Sequence[Grasp], q0: np.ndarray,
                     back: float, spheres: ArmSpheres, obstacles: Sequence[Obstacle],
                     table_z: float) -> tuple[list[Reachable], list[str]]:
    """The grasps ``kin``'s arm reaches from ``q0``: at the grasp and ``back`` m behind it.

    Each posture solves Pa with the obstacle clearance of eq. 9 (seed 000;
    :func:`skills.avoidance.collision_free_posture`: the table and
    ``obstacles``, keeping the spheres' margin). Returns the reachable ones
    (posture at the grasp, cost ``|q - q0|²``, seed 000 eq. 6) and the
    solver's reasons for the others.
    """
    out: list[Reachable] = []
    why: list[str] = []

    def solve(q: np.ndarray, p: np.ndarray, r: np.ndarray) -> PostureResult:
        res, _ = collision_free_posture(kin, spheres, q, p, r, obstacles, table_z=table_z,
                                        margin=spheres.margin)
        return res

    for g in grasps:
        pre = solve(q0, g.position - back * g.approach_axis, g.rotation)
        if not pre.success:
            why.append(pre.message)
            continue
        at = solve(pre.q, g.position, g.rotation)
        if not at.success:
            why.append(f"the grasp pose itself: {at.message}")
            continue
        out.append(Reachable(g, at.q, float(np.sum((at.q - q0) ** 2))))
    return out, why


@dataclass(frozen=True)
class ArmGrasps:
    """What :func:`arm_grasps` found for one arm: the grasps it reaches and why not the rest.

    ``reachable`` as :func:`reachable_grasps` returns them, ``reasons`` the
    solver's for the others, ``tried`` how many grasps were tried and
    ``planned`` how many the grasp planner gave before sliding and filtering
    (for messages).
    """

    reachable: list[Reachable]
    reasons: list[str]
    tried: int
    planned: int


def arm_grasps(ctx: SkillContext, arm: str, belief: ObjectBelief, choice: ApproachChoice,
               q0: np.ndarray, back: float, obstacles: Sequence[Obstacle], *,
               slide: float, keep_unslid: bool,
               side_of: np.ndarray | None = None) -> ArmGrasps:
    """The grasps of ``belief`` that ``arm`` reaches from ``q0``: the rule both two-hand skills use.

    The grasp planner's candidates for ``arm``'s gripper (``choice``: auto,
    top or side), each also slid toward the object's two ends by at least
    ``slide`` m (:func:`slid_to_ends`); with ``keep_unslid`` the planner's own
    candidates stay too (a handover's taker), otherwise only side grasps do
    and top grasps are slid (two hands side by side on one object). With
    ``side_of`` (3,) m, only grasps on ``arm``'s own side of that point
    (toward its base) are kept: the far side would cross the other arm. Then
    :func:`reachable_grasps` with ``arm``'s spheres, the table and
    ``obstacles``.
    """
    actx = ctx.for_arm(arm)
    geometry = gripper_geometry(gripper_of(actx))
    table_z = ctx.world.table_height()
    planned = candidates_for(belief, geometry, table_z, choice)
    slid = [s for g in planned if keep_unslid or g.approach == "top"
            for s in slid_to_ends(g, belief, geometry, slide)]
    grasps = planned + slid if keep_unslid else slid + [g for g in planned
                                                        if g.approach == "side"]
    if side_of is not None:
        base = arm_base(ctx.embodiment, arm)
        grasps = [g for g in grasps if np.dot(g.position - side_of, base - side_of) > 0.0]
    ok, why = reachable_grasps(arm_kinematics(actx), grasps, q0, back,
                               arm_spheres(ctx.embodiment, arm), obstacles, table_z)
    return ArmGrasps(ok, why, len(grasps), len(planned))


def arms_clearance(a: ArmSpheres, qa: np.ndarray, b: ArmSpheres, qb: np.ndarray) -> float:
    """Least surface distance (m) between two arms' collision spheres at postures qa, qb."""
    ca, cb = a.centers(qa), b.centers(qb)
    d = np.linalg.norm(ca[:, None, :] - cb[None, :, :], axis=2)
    return float(np.min(d - a.radii[:, None] - b.radii[None, :]))


def grasp_pairs(first: Sequence[Reachable], second: Sequence[Reachable], centre: np.ndarray,
                spheres: tuple[ArmSpheres, ArmSpheres],
                min_separation: float = MIN_SEPARATION) -> list[tuple[Reachable, Reachable]]:
    """Pairs of grasps for two arms on one object, best (lowest summed cost) first.

    A pair's grasp points lie on opposite sides of ``centre`` (3,) m (their
    offsets from it point away from each other), at least ``min_separation``
    m apart, and the arms' spheres at the two grasp postures stay at least the
    larger of their margins apart.
    """
    margin = max(spheres[0].margin, spheres[1].margin)
    out = []
    for a in first:
        for b in second:
            da, db = a.grasp.position - centre, b.grasp.position - centre
            if float(np.dot(da, db)) >= 0.0:
                continue
            if float(np.linalg.norm(a.grasp.position - b.grasp.position)) < min_separation:
                continue
            if arms_clearance(spheres[0], a.q, spheres[1], b.q) < margin:
                continue
            out.append((a, b))
    out.sort(key=lambda ab: ab[0].cost + ab[1].cost)
    return out
