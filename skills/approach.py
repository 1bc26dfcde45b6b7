"""Straight where it matters: a reach's movement near an object runs on a straight line.

Seed 000 (000_6e7853b1a6163d39.txt, §2.2) moves the joints on the
minimum-jerk profile of eq. 4 (plus the bounce of eq. 5): human-like in free
space, but the hand's path is curved, and near the base or on a robot facing
the other way a "descent" onto a grasp sweeps sideways into the object. So
:func:`plan_reach` splits a reach:

* a short move that hardly turns the hand (at most :data:`STRAIGHT_RANGE` m and
  :data:`STRAIGHT_TURN` rad, such as a descent from a pre-grasp pose) is one
  straight Cartesian line, the minimum-jerk profile of eq. 4 applied to the
  path parameter (:class:`~skills.commanders.CartesianLine`);
* a reach onto an object from farther away is a joint-space movement
  (:func:`skills.planning.plan_to_pose`, eq. 3-15, collision-aware) to a
  pre-grasp pose :data:`APPROACH_DISTANCE` m back along the tip's approach
  axis, then a straight line onto the grasp;
* any other reach (to a marker, a carry) is the joint-space movement alone.

Every straight line is run through offline first, period by period, with the
same damped-least-squares steps the robot will be commanded: it is accepted
only when the commanded tip stays within :data:`LINE_TOLERANCE` of the line,
no joint step is clipped (else the duration is lengthened) and, with
spheres, no arm sphere comes closer to an obstacle than allowed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from forethought.skills.base import SkillContext
from forethought.skills.collision import ArmSpheres, Hit, Obstacle, closest_hit
from forethought.skills.commanders import CartesianLine, Chain, JointMotion
from forethought.skills.kinematics import ArmKinematics, rotation_error
from forethought.skills.planning import TABLE_MARGIN, MotionPlan, max_step, plan_to_pose

#: Longest (m) and most turning (rad) reach that is one straight line.
STRAIGHT_RANGE = 0.2
STRAIGHT_TURN = 0.35
#: m, how far back along the approach axis the straight final segment onto an object starts.
APPROACH_DISTANCE = 0.1
#: m, largest distance of the commanded tip from the line an accepted line may have.
LINE_TOLERANCE = 5e-4
#: Peak tip speed (m/s) of a straight final segment after a joint-space move.
LINE_SPEED = 0.12
#: Times a straight line's duration may be lengthened (by half each) to avoid clipped steps.
LENGTHEN_TRIES = 4


@dataclass
class ReachPlan:
    """A reach: an optional joint-space part, then an optional straight line (or why not).

    ``motion`` is None when planning failed (``message`` says why).
    """

    motion: Chain | None
    message: str = ""
    notes: list[str] = field(default_factory=list)
    joint: MotionPlan | None = None
    line: CartesianLine | None = None
    duration: float = 0.0
    lengthened: bool = False
    hit: Hit | None = None

    @property
    def bounced(self) -> bool:
        return self.joint is not None and self.joint.bounced


def line_deviation(line: CartesianLine, qs: np.ndarray) -> float:
    """Largest distance (m) of the tip at postures ``qs`` (k, n) from the segment of ``line``."""
    a, b = line.p0, line.p1
    ab = b - a
    worst = 0.0
    for q in qs:
        p, _ = line.kin.fk(q)
        t = 0.0 if not ab.any() else float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0, 1))
        worst = max(worst, float(np.linalg.norm(p - (a + t * ab))))
    return worst


def _dry_run(line: CartesianLine) -> tuple[np.ndarray, int]:
    """Commanded postures (periods, n) of a fresh copy of ``line``, and how many were clipped."""
    copy = CartesianLine(line.arm, line.kin, line.q, line.p1, line.duration, line.dt,
                         line.step_limit)
    copy.turn = line.turn
    qs = np.array([np.asarray(copy.command(k).arms[line.arm].q) for k in range(copy.periods)])
    return qs.reshape(-1, line.kin.n), copy.clipped


def plan_line(ctx: SkillContext, kin: ArmKinematics, q0: np.ndarray, position: np.ndarray,
              rotation: np.ndarray, duration: float, *, spheres: ArmSpheres | None = None,
              obstacles: Sequence[Obstacle] = (),
              table_z: float | None = None) -> tuple[CartesianLine | None, str, bool]:
    """A checked straight line from posture ``q0`` to a tip pose: (line, why not, lengthened)."""
    step = max_step(ctx, kin)
    lengthened = False
    for _ in range(LENGTHEN_TRIES + 1):
        line = CartesianLine(ctx.arm, kin, q0, position, max(duration, ctx.control_dt),
                             ctx.control_dt, step, rotation)
        qs, clipped = _dry_run(line)
        if not clipped:
            break
        duration *= 1.5
        lengthened = True
    else:
        return None, "a straight line there needs joint steps beyond the speed limits", False
    dev = line_deviation(line, qs)
    end = float(np.linalg.norm(kin.fk(qs[-1])[0] - np.asarray(position)))
    if dev > LINE_TOLERANCE or end > 1e-3:
        return None, (f"the tip cannot follow a straight line there (off the line by "
                      f"{dev * 1000:.1f} mm, {end * 1000:.1f} mm short)"), False
    if spheres is not None and obstacles:
        allowed = min(spheres.margin, *(h.clearance - 0.001 for h in
                                        (closest_hit(spheres, q, obstacles, table_z)
                                         for q in (q0, qs[-1])) if h is not None))
        for q in qs[::3]:
            h = closest_hit(spheres, q, obstacles, table_z)
            if h is not None and h.clearance < allowed - 1e-4:
                return None, h.message(), False
    return line, "", lengthened


def _straight_enough(kin: ArmKinematics, q0: np.ndarray, position: np.ndarray,
                     rotation: np.ndarray) -> bool:
    p0, r0 = kin.fk(q0)
    turn = float(np.linalg.norm(rotation_error(rotation, r0)))
    turn_sym = float(np.linalg.norm(rotation_error(rotation @ np.diag([-1.0, -1.0, 1.0]), r0)))
    return (float(np.linalg.norm(np.asarray(position) - p0)) <= STRAIGHT_RANGE
            and min(turn, turn_sym) <= STRAIGHT_TURN)


def _near_rotation(r0: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """``rotation`` or its half turn about the tip axis, whichever is nearer ``r0``."""
    flip = rotation @ np.diag([-1.0, -1.0, 1.0])
    a = np.linalg.norm(rotation_error(rotation, r0))
    b = np.linalg.norm(rotation_error(flip, r0))
    return rotation if a <= b else flip


def plan_reach(ctx: SkillContext, kin: ArmKinematics, q0: np.ndarray, position: np.ndarray,
               rotation: np.ndarray, duration: float, *, table_z: float,
               onto_object: bool, obstacles: Sequence[Obstacle] = (),
               spheres: ArmSpheres | None = None, margin: float = TABLE_MARGIN) -> ReachPlan:
    """Plan a reach (see module docstring): straight, joint then straight, or joint only.

    Parameters
    ----------
    q0 : (n,) array, rad
    position : (3,) array, m; rotation : (3, 3) array
        The tip's goal pose, world frame.
    duration : float, s
        The movement time asked for (the straight part of a two-part reach
        takes its own, from :data:`LINE_SPEED`).
    onto_object : bool
        The goal grasps an object: approach it on a straight final segment.
    margin : float, m
        Height above the table the tip and fingers keep in a joint-space move
        (more when a held object hangs below the hand).
    """
    q0 = np.asarray(q0, dtype=float)
    position = np.asarray(position, dtype=float)
    arm = ctx.arm
    if _straight_enough(kin, q0, position, rotation):
        rot = _near_rotation(kin.fk(q0)[1], rotation)
        line, why, longer = plan_line(ctx, kin, q0, position, rot, duration, spheres=spheres,
                                      obstacles=obstacles, table_z=table_z)
        if line is not None:
            notes = ["straight line (seed 000 eq. 4 on the path)"]
            return ReachPlan(Chain([line]), notes=notes, line=line, duration=line.duration,
                             lengthened=longer)
        straight_note = f"not straight: {why}"
    else:
        straight_note = ""
    if onto_object:
        pre = position - APPROACH_DISTANCE * rotation[:, 2]
        joint = plan_to_pose(ctx, kin, q0, pre, rotation, duration, table_z=table_z,
                             margin=margin, obstacles=obstacles, spheres=spheres)
        if joint.trajectory is not None:
            qf = joint.trajectory.thetaf
            rot = _near_rotation(kin.fk(qf)[1], rotation)
            t_line = 1.875 * APPROACH_DISTANCE / LINE_SPEED
            line, why, longer = plan_line(ctx, kin, qf, position, rot, t_line, spheres=spheres,
                                          obstacles=obstacles, table_z=table_z)
            if line is not None:
                jm = JointMotion(arm, joint.trajectory, ctx.control_dt, kin.lower, kin.upper)
                notes = [*joint.notes, f"pre-grasp {APPROACH_DISTANCE * 100:.0f} cm back, "
                                       f"then a straight line"]
                return ReachPlan(Chain([jm, line]), notes=notes, joint=joint, line=line,
                                 duration=joint.trajectory.duration + line.duration,
                                 lengthened=joint.lengthened or longer, hit=joint.hit)
            straight_note = f"no straight final segment: {why}"
    joint = plan_to_pose(ctx, kin, q0, position, rotation, duration, table_z=table_z,
                         margin=margin, obstacles=obstacles, spheres=spheres)
    if joint.trajectory is None:
        return ReachPlan(None, joint.message, hit=joint.hit)
    jm = JointMotion(arm, joint.trajectory, ctx.control_dt, kin.lower, kin.upper)
    notes = joint.notes + ([straight_note] if straight_note else [])
    return ReachPlan(Chain([jm]), notes=notes, joint=joint, duration=joint.trajectory.duration,
                     lengthened=joint.lengthened, hit=joint.hit)
