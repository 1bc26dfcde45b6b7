"""The gripper contract and the finger geometry, read from the model file (docs/embodiments.md).

A parallel gripper, as the skills drive it, is two prismatic finger joints,
each 0 when its finger is closed and growing as it opens, so that the width
between the pads is the sum of the two joint positions; the arm's tip frame
is the grasp point between the pads, its y axis along the fingers' closing
direction and its z axis out of the gripper (the direction the hand moves in
to grasp); the links the wrist sensor carries have masses in the model file,
which ``lift`` subtracts as its tare. :func:`check_gripper` checks each of
these against the URDF and reports every violation at its key
(``FILE: grippers[0].joints[1]: ...``), and derives the finger geometry that
grasp planning needs (:class:`FingerGeometry`) from the collision shapes, in
the tip frame, with the fingers closed:

* ``finger_reach``: how far the fingertips reach beyond the grasp point (+z);
* ``palm_depth``: from the grasp point back (−z) to the nearest other part of
  the hand (the palm: every link from the arm's last joint on that is not a
  finger);
* ``pad_length``: the fingers' extent along z in front of the palm;
* ``finger_width``: the fingers' extent along x.

Any of the four given in the gripper's table overrides the derived value.
Shapes are bounding boxes (a mesh's vertices' bounding box): the derived
values are conservative for a finger that tapers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from forethought.architecture.configcheck import ConfigChecker, fmt_number
from forethought.architecture.urdf import UrdfModel, link_pose, urdf_label

#: A finger joint's axis counts as along the tip's y axis within this angle (cos of 5 degrees).
AXIS_COS = float(np.cos(np.radians(5.0)))
#: Largest gap (m) between the finger pads with both finger joints at 0 ("0 = closed").
CLOSED_GAP = 0.003
#: Keys of a gripper table that override the derived finger geometry.
GEOMETRY_KEYS = ("palm_depth", "finger_reach", "pad_length", "finger_width")


@dataclass(frozen=True)
class FingerGeometry:
    """The finger geometry of a parallel gripper in its tip frame (m); see the module docstring."""

    palm_depth: float
    finger_reach: float
    pad_length: float
    finger_width: float


@dataclass(frozen=True)
class GripperContext:
    """What the check needs of the arm a gripper is on."""

    urdf: UrdfModel
    arm_path: str  # e.g. "arms[0]"
    arm_joints: tuple[str, ...]
    tip: str
    wrist_joint: str | None


def _points_in_tip(urdf: UrdfModel, links: Sequence[str], tip_inv: np.ndarray,
                   q: Mapping[str, float] | None = None) -> np.ndarray:
    out = [np.zeros((0, 3))]
    for link in links:
        t = tip_inv @ link_pose(urdf, link, q)
        for shape in urdf.collisions.get(link, ()):
            out.append(shape.points @ t[:3, :3].T + t[:3, 3])
    return np.vstack(out)


def _palm_links(urdf: UrdfModel, ctx: GripperContext, joints: Sequence[str]) -> list[str]:
    """Links from the arm's last joint on that do not move with a finger joint."""
    last_child = urdf.joints[ctx.arm_joints[-1]].child
    finger_children = [urdf.joints[j].child for j in joints]
    return sorted(link for link in urdf.links
                  if urdf.is_at_or_below(link, last_child)
                  and not any(urdf.is_at_or_below(link, c) for c in finger_children))


class _Check:
    def __init__(self, check: ConfigChecker, ctx: GripperContext, p: str) -> None:
        self.check, self.ctx, self.p = check, ctx, p
        self.urdf = ctx.urdf
        self.label = urdf_label(ctx.urdf)
        self.tip_inv = np.linalg.inv(link_pose(ctx.urdf, ctx.tip))
        self.errors = 0

    def error(self, path: str, message: str) -> None:
        self.check.error(path, message)
        self.errors += 1

    def joints(self, joints: Sequence[str], fingers: Sequence[str]) -> bool:
        """Two prismatic joints, closed at 0, moving their finger along ±y of the tip, outward."""
        p, urdf = self.p, self.urdf
        if len(joints) != 2:
            self.error(f"{p}.joints", f"a parallel gripper has two finger joints (its width is "
                                      f"the sum of their positions), got {len(joints)}")
            return False
        ok = True
        for i, name in enumerate(joints):
            j = urdf.joints[name]
            if j.type != "prismatic":
                self.error(f"{p}.joints[{i}]", f"joint '{name}' is {j.type or 'of no type'} in "
                                               f"{self.label}; finger joints must be prismatic")
                ok = False
            elif (j.lower or 0.0) != 0.0:
                self.error(f"{p}.joints[{i}]", f"joint '{name}' has lower limit "
                                               f"{fmt_number(j.lower or 0.0)} m in {self.label};"
                                               " a finger joint is 0 when closed (lower limit 0)")
                ok = False
        for i, link in enumerate(fingers[:2]):
            child = urdf.joints[joints[i]].child
            if not urdf.is_at_or_below(link, child):
                self.error(f"{p}.finger_links[{i}]", f"link '{link}' does not move with finger "
                                                     f"joint '{joints[i]}' in {self.label}; "
                                                     "list the links in the joints' order")
                ok = False
        return ok and self.axes(joints)

    def axes(self, joints: Sequence[str]) -> bool:
        ok = True
        sides = []
        for i, name in enumerate(joints):
            j = self.urdf.joints[name]
            r = (self.tip_inv @ link_pose(self.urdf, j.child))[:3, :3]
            axis = r @ (np.asarray(j.axis, dtype=float) / (np.linalg.norm(j.axis) or 1.0))
            shown = "(" + ", ".join(f"{v:.2f}" for v in axis) + ")"
            if abs(float(axis[1])) < AXIS_COS:
                self.error(f"{self.p}.joints[{i}]",
                           f"joint '{name}' moves its finger along {shown} in the tip frame "
                           f"'{self.ctx.tip}' ({self.ctx.arm_path}.tip_frame); the fingers must "
                           "close along the tip frame's y axis")
                ok = False
                continue
            pts = _points_in_tip(self.urdf, [j.child], self.tip_inv)
            centre = float(np.mean(pts[:, 1])) if len(pts) else 0.0
            if len(pts) and centre * float(axis[1]) < 0.0:
                self.error(f"{self.p}.joints[{i}]",
                           f"joint '{name}' moves its finger toward the other one as its "
                           f"position grows (axis {shown} in the tip frame); each finger joint "
                           "must open as it grows, so that the width is the sum of the two")
                ok = False
            sides.append(np.sign(axis[1]))
        if ok and len(sides) == 2 and sides[0] == sides[1]:
            self.error(f"{self.p}.joints", f"both finger joints move their fingers the same way "
                                           f"(+{'y' if sides[0] > 0 else '-y'} of the tip frame)"
                                           "; a parallel gripper's fingers move opposite ways")
            ok = False
        return ok

    def closed_and_widths(self, joints: Sequence[str], fingers: Sequence[str],
                          min_width: float, max_width: float) -> None:
        """Pads meet at 0; the joints' travel covers max_width."""
        p, urdf = self.p, self.urdf
        left = _points_in_tip(urdf, [fingers[0]], self.tip_inv)
        right = _points_in_tip(urdf, [fingers[1]], self.tip_inv)
        if len(left) and len(right):
            a, b = (left, right) if np.mean(left[:, 1]) > np.mean(right[:, 1]) else (right, left)
            gap = float(np.min(a[:, 1]) - np.max(b[:, 1]))
            if gap > CLOSED_GAP + min_width:
                self.error(f"{p}.joints", f"with both finger joints at 0 the fingers are "
                                          f"{gap * 1000:.1f} mm apart in {self.label}; a finger "
                                          "joint must be 0 when its finger is closed")
        travel = sum((urdf.joints[j].upper or 0.0) for j in joints)
        if max_width > travel + 1e-6:
            uppers = " + ".join(fmt_number(urdf.joints[j].upper or 0.0) for j in joints)
            self.error(f"{p}.max_width", f"{fmt_number(max_width)} m is wider than the fingers "
                                         f"open in {self.label} (upper limits {uppers} = "
                                         f"{fmt_number(travel)} m; the width is the sum of the "
                                         "two joint positions)")

    def masses(self, fingers: Sequence[str]) -> None:
        p, urdf = self.p, self.urdf
        for i, link in enumerate(fingers):
            if urdf.masses.get(link, 0.0) <= 0.0:
                self.error(f"{p}.finger_links[{i}]", f"link '{link}' has no mass in "
                                                     f"{self.label}; lift weighs a held object "
                                                     "against the hand's model masses (its tare)")
        w = self.ctx.wrist_joint
        if w is not None:
            below = [k for k in urdf.links if urdf.is_at_or_below(k, urdf.joints[w].child)]
            if sum(urdf.masses.get(k, 0.0) for k in below) <= 0.0:
                self.error(f"{self.ctx.arm_path}.wrist_joint",
                           f"the links beyond '{w}' have no mass in {self.label}; lift weighs a "
                           "held object against them (its tare)")

    def geometry(self, joints: Sequence[str], fingers: Sequence[str],
                 given: Mapping[str, float | None]) -> FingerGeometry | None:
        """Derive the finger geometry in the tip frame; ``given`` values override."""
        p, urdf = self.p, self.urdf
        need = [k for k in GEOMETRY_KEYS if given.get(k) is None]
        if not need:
            return FingerGeometry(**{k: float(given[k] or 0.0) for k in GEOMETRY_KEYS})
        unreadable = [f"'{k}' ({urdf.problems[k]})" for k in fingers if k in urdf.problems]
        pts = _points_in_tip(urdf, fingers, self.tip_inv)
        if unreadable or not len(pts):
            why = (f"the collision shapes of {', '.join(unreadable)} cannot be read" if unreadable
                   else f"the finger links have no collision shapes in {self.label}")
            self.error(p, f"{why}; give {', '.join(need)} (m, tip frame) in this table")
            return None
        palm = _points_in_tip(urdf, _palm_links(urdf, self.ctx, joints), self.tip_inv)
        palm_z = float(np.max(palm[:, 2])) if len(palm) else float(np.min(pts[:, 2]))
        reach = float(np.max(pts[:, 2]))
        if reach <= palm_z:
            self.error(f"{self.ctx.arm_path}.tip_frame",
                       f"the fingertips (z = {reach * 1000:.1f} mm) do not reach beyond the palm "
                       f"(z = {palm_z * 1000:.1f} mm) in the tip frame '{self.ctx.tip}'; its z "
                       "axis must point out of the gripper")
            return None
        if not palm_z < 0.0 < reach + 1e-6:
            self.error(f"{self.ctx.arm_path}.tip_frame",
                       f"the tip frame '{self.ctx.tip}' is not between the palm (z = "
                       f"{palm_z * 1000:.1f} mm) and the fingertips (z = {reach * 1000:.1f} mm); "
                       "it must be the grasp point between the finger pads")
            return None
        derived = {"palm_depth": -palm_z, "finger_reach": reach,
                   "pad_length": reach - max(float(np.min(pts[:, 2])), palm_z),
                   "finger_width": float(np.max(pts[:, 0]) - np.min(pts[:, 0]))}
        return FingerGeometry(**{k: float(given[k]) if given.get(k) is not None  # type: ignore[arg-type]
                                 else round(derived[k], 6) for k in GEOMETRY_KEYS})


def check_gripper(check: ConfigChecker, ctx: GripperContext, p: str, joints: Sequence[str],
                  fingers: Sequence[str], min_width: float | None, max_width: float | None,
                  given: Mapping[str, float | None]) -> FingerGeometry | None:
    """Check one ``[[grippers]]`` table (path ``p``) against the model file; derive its geometry.

    ``joints`` and ``fingers`` must already be known to be in the model
    (``architecture.embodiment`` checks names first). Reports every violation
    into ``check``; returns the geometry, or None after reporting.
    """
    c = _Check(check, ctx, p)
    if c.joints(joints, fingers) and len(fingers) >= 2 and min_width is not None \
            and max_width is not None:
        c.closed_and_widths(joints, fingers, min_width, max_width)
    c.masses(fingers)
    geometry = c.geometry(joints, fingers, given)
    return geometry if c.errors == 0 else None
