"""Which grasp a pick uses: candidates from the belief, ranked by reachability and posture.

:func:`choose_grasp` turns an object's believed shape, size and pose into the
grasp a ``reach`` state goes to, for the gripper of the state's arm:
:func:`~skills.grasp_planner.grasp_candidates` lists what fits the fingers
(:func:`gripper_geometry`, from the embodiment's ``GripperSpec``), and
:func:`~skills.grasp_planner.rank_grasps` orders them by the geometric cost
(torque arm, opening use, pad overlap) plus the posture cost of seed 000
eq. 6, ``Σ_k (θf,k − θ0,k)²`` at the final posture Pa solves from the current
posture (:mod:`skills.posture`); a grasp whose pose (or, with an offset, whose
pre-grasp pose) Pa cannot reach is left out.

``auto`` takes a top grasp whenever one is reachable and a side grasp only
when none is: the carry and place skills keep the hand pointing down, so a
side-grasped object would be turned over on the way.

**One pick, one grasp.** The approach, descent and grasp states of a pick
each call this module with the same belief; they agree on one grasp without
sharing state: a state whose hand already holds the pose of a candidate (its
tip on the vertical line through the candidate's grasp point, within
:data:`COMMIT_RADIUS`, and its axes within :data:`COMMIT_ANGLE` of the
candidate's, up to the gripper's half-turn symmetry) keeps that candidate
(:func:`grasp_at_hand`). The approach ends on that line (its offset is
vertical), so the descent keeps the approach's grasp, and the grasp closes on
it, whatever small update the belief had in between. The choice is a pure
function of the belief, the robot state and the embodiment, so prediction
and action choose the same.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from forethought.architecture.interfaces import GripperSpec, ObjectBelief
from forethought.architecture.interfaces.geometry import quat_to_matrix
from forethought.skills.grasp_planner import (
    ApproachChoice,
    Grasp,
    GripperGeometry,
    grasp_candidates,
    rank_grasps,
)
from forethought.skills.kinematics import ArmKinematics
from forethought.skills.posture import solver_for

#: How far (m) the tip may be from the vertical line through a grasp point and keep that grasp.
COMMIT_RADIUS = 0.02
#: How far (rad) the tip's axes may be from a grasp's and keep it.
COMMIT_ANGLE = 0.15
#: The choices a ``grasp`` parameter takes.
GRASP_CHOICES: tuple[ApproachChoice, ...] = ("auto", "top", "side")


def gripper_geometry(g: GripperSpec) -> GripperGeometry:
    """The :class:`GripperGeometry` of an embodiment's gripper (its model-derived finger geometry).

    Raises ``ValueError`` naming the gripper when the spec carries no finger
    geometry (a spec built without a model file).
    """
    values = (g.palm_depth, g.finger_reach, g.pad_length, g.finger_width)
    if any(v is None for v in values):
        raise ValueError(f"gripper '{g.name}' has no finger geometry (palm_depth, finger_reach, "
                         "pad_length, finger_width): load the embodiment from its config")
    palm, reach, pad, width = (float(v) for v in values)  # type: ignore[arg-type]
    return GripperGeometry(min_width=g.min_width, max_width=g.max_width, palm_depth=palm,
                           finger_reach=reach, pad_length=pad, finger_width=width)


@dataclass(frozen=True)
class GraspChoice:
    """The grasp chosen for an object, or why there is none.

    ``status`` is ``ok``, ``no_fit`` (no grasp fits the gripper: ``message``
    says why) or ``unreachable`` (grasps fit, Pa reaches none of them);
    ``kept`` is True when the hand already held the grasp (see module docstring).
    """

    status: Literal["ok", "no_fit", "unreachable"]
    grasp: Grasp | None
    message: str
    candidates: int = 0
    kept: bool = False


def rotate_z(yaw: float, r: np.ndarray) -> np.ndarray:
    """``Rz(yaw) · r`` (3, 3): a rotation turned by ``yaw`` rad about world z."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ r


def no_fit_reason(belief: ObjectBelief, geometry: GripperGeometry,
                  approach: ApproachChoice) -> str:
    """Why no grasp of ``approach`` fits ``belief`` (``no grasp fits: ...``, ``no top ...``)."""
    size = ", ".join(f"{v * 1000:.0f}" for v in belief.size)
    what = f"'{belief.name}' ({belief.shape} {size} mm)"
    # The fingers close horizontally: the widths across the object's two most horizontal axes.
    if belief.shape == "box":
        r = quat_to_matrix(belief.pose.orientation)
        up = int(np.argmax(np.abs(r[2, :])))
        narrowest = min(float(belief.size[i]) for i in range(3) if i != up)
    else:
        narrowest = 2.0 * float(belief.size[0])
    if narrowest > geometry.max_width - 0.004:
        return (f"no grasp fits: {what} is {narrowest * 1000:.0f} mm across at its narrowest "
                f"horizontal width, "
                f"wider than the gripper opens ({geometry.max_width * 1000:.0f} mm)")
    if narrowest <= geometry.min_width:
        return (f"no grasp fits: {what} is {narrowest * 1000:.0f} mm across, not more than the "
                f"gripper's closed width ({geometry.min_width * 1000:.0f} mm)")
    kind = "" if approach == "auto" else f" {approach}"
    return (f"no{kind} grasp fits: the pads cannot overlap {what} by 1 cm with the fingertips "
            f"1 cm above the table and the palm 1 cm clear of it (finger reach "
            f"{geometry.finger_reach * 1000:.0f} mm, palm depth {geometry.palm_depth * 1000:.0f}"
            f" mm, pad length {geometry.pad_length * 1000:.0f} mm)")


def candidates_for(belief: ObjectBelief, geometry: GripperGeometry, table_z: float,
                   approach: ApproachChoice) -> list[Grasp]:
    """:func:`grasp_candidates` for a believed object."""
    return grasp_candidates(belief.shape, belief.size, belief.pose.position,
                            belief.pose.orientation, geometry, table_z=table_z,
                            approach=approach)


def grasp_at_hand(grasps: list[Grasp], tip: np.ndarray, r_tip: np.ndarray,
                  yaw: float = 0.0) -> Grasp | None:
    """The candidate whose pose (turned by ``yaw`` about z) the hand holds, nearest first, or None.

    The tip must be within :data:`COMMIT_RADIUS` of the vertical line through
    the grasp point and its z and y axes within :data:`COMMIT_ANGLE` of the
    grasp's (y up to sign: a parallel gripper is symmetric under a half turn).
    """
    best, best_d = None, math.inf
    cos_max = math.cos(COMMIT_ANGLE)
    for g in grasps:
        r = rotate_z(yaw, g.rotation)
        d = float(np.linalg.norm((np.asarray(tip) - g.position)[:2]))
        if d > COMMIT_RADIUS or float(r[:, 2] @ r_tip[:, 2]) < cos_max \
                or abs(float(r[:, 1] @ r_tip[:, 1])) < cos_max:
            continue
        if d < best_d:
            best, best_d = g, d
    return best


def choose_grasp(kin: ArmKinematics, gripper: GripperSpec, belief: ObjectBelief,
                 table_z: float, approach: ApproachChoice, q0: np.ndarray,
                 offset: np.ndarray, yaw: float = 0.0) -> GraspChoice:
    """The grasp a reach to ``belief`` + ``offset`` goes for (module docstring).

    Parameters
    ----------
    kin : ArmKinematics
        The arm; its Pa solver scores reachability and the posture cost.
    gripper : GripperSpec
        The arm's gripper (opening range and finger geometry).
    belief : ObjectBelief
        The object, as believed.
    table_z : float
        Height of the table top (m).
    approach : {"auto", "top", "side"}
        Which grasps to consider (``auto``: top if any is reachable, else side).
    q0 : (n,) array_like
        The current posture (rad): Pa starts here and the hand's pose here may
        keep a grasp.
    offset : (3,) array_like
        World-frame offset (m) of this state's tip target from the grasp point.
    yaw : float
        Extra turn (rad) of the grasp about world z.
    """
    if approach not in GRASP_CHOICES:
        raise ValueError(f"grasp: expected one of {', '.join(GRASP_CHOICES)}, got {approach!r}")
    geometry = gripper_geometry(gripper)
    grasps = candidates_for(belief, geometry, table_z, approach)
    if not grasps:
        return GraspChoice("no_fit", None, no_fit_reason(belief, geometry, approach))
    q0 = np.asarray(q0, dtype=float)
    tip, r_tip = kin.fk(q0)
    kept = grasp_at_hand(grasps, tip, r_tip, yaw)
    if kept is not None:
        return GraspChoice("ok", kept, "", len(grasps), kept=True)
    solver = solver_for(kin)
    offset = np.asarray(offset, dtype=float)
    failures: list[str] = []

    def posture_cost(g: Grasp) -> float | None:
        r = rotate_z(yaw, g.rotation)
        pa = solver.final_posture(q0, g.position + offset, r)
        if not pa.success:
            failures.append(pa.message)
            return None
        if float(np.linalg.norm(offset)) > 1e-9:
            at = solver.final_posture(pa.q, g.position, r, guess=pa.q)
            if not at.success:
                failures.append(f"the grasp pose itself: {at.message}")
                return None
        return float(np.sum((pa.q - q0) ** 2))  # seed 000 eq. 6

    scale = float(max(belief.size)) * (2.0 if belief.shape != "box" else 1.0)
    order = [[g for g in grasps if g.approach == "top"], [g for g in grasps if g.approach != "top"]]
    for group in order if approach == "auto" else [grasps]:
        ranked = rank_grasps(group, geometry, scale, posture_cost)
        if ranked:
            return GraspChoice("ok", ranked[0][1], "", len(grasps))
    first = f" (first: {failures[0]})" if failures else ""
    return GraspChoice("unreachable", None,
                       f"unreachable: no posture reaches any of the {len(grasps)} grasps that fit "
                       f"'{belief.name}'{first}", len(grasps))
