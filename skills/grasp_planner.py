"""Grasp candidates from an object's believed shape, for a parallel gripper.

For a box, cylinder or sphere of the believed size and pose, :func:`grasp_candidates`
lists the grasps a parallel gripper can make: top grasps (the tip's z axis
pointing down) and side grasps (horizontal), each closing across one of the
object's widths that fits the gripper's opening. A symmetric object (an
upright cylinder about its axis, a sphere about every axis) allows every
rotation about that axis; the planner samples it in ``rotation_steps`` steps,
so the caller's posture solver can take the one nearest the arm's reach.

Tip frame convention (docs/embodiments.md): the origin is the grasp point
between the finger pads, z points out of the gripper (the direction the tip
moves in to grasp), the fingers close along y. A top grasp at yaw ψ is
``Rz(ψ) · Rx(π)``, as :func:`forethought.skills.posture.grasp_rotation` builds it.

Where along the object the grasp point goes (the grasp depth) follows from the
finger geometry and the object's extent along the approach: as close to the
object's centre (no torque on the grip) as the palm allows (the object may
reach at most ``palm_depth - margin`` beyond the grasp point towards the palm)
and as high as the table requires (the fingertips, ``finger_reach`` beyond the
grasp point, stay ``margin`` above it). A grasp is left out when no depth meets
both, or when the pads would overlap the object by less than ``min_overlap``.

:func:`grasp_cost` is the geometric part of the score (torque arm from the
centre of mass, use of the opening range, palm and table clearance); the
caller adds reachability and the posture cost of seed 000 eq. 6 from its
posture solver (:func:`rank_grasps`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from forethought.architecture.interfaces.geometry import quat_to_matrix

Approach = Literal["top", "side"]
ApproachChoice = Literal["auto", "top", "side"]

#: An axis counts as vertical when it is within this angle of world z (rad).
UPRIGHT_TOLERANCE = math.radians(20.0)


@dataclass(frozen=True)
class GripperGeometry:
    """The finger geometry that grasp planning needs, in the tip frame (m).

    ``palm_depth``: distance from the grasp point back (along −z) to the palm
    or to whatever of the hand would touch the object first. ``finger_reach``:
    how far the fingertips extend beyond the grasp point along +z.
    ``pad_length``: the pads' extent along z (the contact patch's height for a
    top grasp). ``finger_width``: the fingers' extent along x.
    ``open_margin``: opening beyond the object's width on each side before
    closing.
    """

    min_width: float
    max_width: float
    palm_depth: float
    finger_reach: float
    pad_length: float
    finger_width: float
    open_margin: float = 0.01

    def __post_init__(self) -> None:
        for name in ("max_width", "palm_depth", "pad_length", "finger_width"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"GripperGeometry.{name}: expected a length > 0 m, got {value!r}")
        if not 0.0 <= self.min_width < self.max_width:
            raise ValueError(f"GripperGeometry.min_width: expected 0 <= min_width < max_width "
                             f"({self.max_width}), got {self.min_width!r}")


@dataclass(frozen=True)
class Grasp:
    """One candidate grasp.

    ``position`` (3,) is the grasp point (tip frame origin, world, m),
    ``rotation`` (3, 3) the tip frame in the world; ``width`` the object's
    width across the closing axis (m), ``opening`` the width to open to
    before closing; ``com_offset`` the distance of the object's centre from
    the grasp point (m); ``palm_clearance`` and ``table_clearance`` the gaps
    left to the palm and between fingertips and table (m); ``overlap`` the
    pad length in contact along the approach (m).
    """

    approach: Approach
    position: np.ndarray
    rotation: np.ndarray
    width: float
    opening: float
    com_offset: float
    palm_clearance: float
    table_clearance: float
    overlap: float

    @property
    def closing_axis(self) -> np.ndarray:
        return self.rotation[:, 1]

    @property
    def approach_axis(self) -> np.ndarray:
        """The direction the tip moves in to grasp (the tip's z axis), world frame."""
        return self.rotation[:, 2]


def _frame(z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Right-handed rotation with columns (y × z, y, z); ``y`` is made orthogonal to ``z``."""
    z = z / np.linalg.norm(z)
    y = y - (y @ z) * z
    y = y / np.linalg.norm(y)
    return np.column_stack((np.cross(y, z), y, z))


def _top_frame(closing: np.ndarray) -> np.ndarray:
    """Top-grasp rotation ``Rz(ψ) · Rx(π)`` (3, 3) whose y axis is ``±closing`` (horizontal).

    Of the two yaws that close along the axis (a half turn apart), the one in
    (−π/2, π/2] is taken, so that a grasp closing across an object's y axis
    at yaw ψ is exactly ``grasp_rotation(ψ)`` of :mod:`skills.posture`, the
    orientation a top-down reach had before grasps were planned.
    """
    psi = math.atan2(float(closing[0]), -float(closing[1]))
    if psi > math.pi / 2.0 + 1e-12:
        psi -= math.pi
    elif psi <= -math.pi / 2.0 + 1e-12:
        psi += math.pi
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.diag([1.0, -1.0, -1.0])


def _object_axes(shape: str, size: Sequence[float], quat: Sequence[float],
                 ) -> list[tuple[np.ndarray, float]]:
    """(unit axis, half extent) of the object's three principal axes, world frame.

    A cylinder's axis is its local z, with half extent h/2; its radial axes
    have the radius. A sphere has the radius along every axis.
    """
    r = quat_to_matrix(quat)
    if shape == "box":
        return [(r[:, i], float(size[i]) / 2.0) for i in range(3)]
    if shape == "cylinder":
        radius, height = float(size[0]), float(size[1])
        return [(r[:, 0], radius), (r[:, 1], radius), (r[:, 2], height / 2.0)]
    if shape == "sphere":
        radius = float(size[0])
        return [(np.eye(3)[:, i], radius) for i in range(3)]
    raise ValueError(f"shape: expected 'box', 'cylinder' or 'sphere', got {shape!r}")


def _round_about(shape: str, axis_index: int) -> bool:
    """Is the object symmetric under any rotation about its axis ``axis_index``?"""
    return shape == "sphere" or (shape == "cylinder" and axis_index == 2)


def _horizontal(v: np.ndarray) -> np.ndarray | None:
    h = np.array([v[0], v[1], 0.0])
    n = float(np.linalg.norm(h))
    return h / n if n > 1e-6 else None


def _depth(extent: float, lowest: float, geometry: GripperGeometry, margin: float,
           min_overlap: float) -> tuple[float, float, float] | None:
    """Where along the approach axis the grasp point goes, as an offset from the centre.

    The axis ``u`` points from the object towards the palm (up, for a top
    grasp); the object spans ``[-extent, extent]`` along it. The grasp point
    goes at the smallest offset ``s >= max(0, lowest)`` (nearest the centre)
    that leaves the palm ``margin`` clear: ``extent - s <= palm_depth - margin``.
    Returns (s, palm clearance, pad overlap), or None when the pads would
    overlap the object by less than ``min_overlap``.
    """
    s = max(0.0, lowest, extent + margin - geometry.palm_depth)
    half = geometry.pad_length / 2.0
    overlap = min(s + half, extent) - max(s - half, -extent)
    if overlap < min_overlap:
        return None
    return s, geometry.palm_depth - (extent - s), overlap


#: Clearance (m) a grasp keeps between the object and the palm, and between fingertips and
#: table. Issue 7 asks for 1 cm in the executed motion; measured in PyBullet, the Panda
#: hand's mesh comes 1.0 mm closer than its bounding box (the engine's collision margin),
#: and a post put down slides up in the pads by about 1 mm (palm 7.9 mm from the post's top
#: on the Panda, 9.2 mm on the WSG-50 with 1 cm planned), so 4 mm are added.
CLEARANCE_MARGIN = 0.014


def grasp_candidates(
    shape: str,
    size: Sequence[float],
    position: Sequence[float],
    quat: Sequence[float],
    geometry: GripperGeometry,
    *,
    table_z: float = 0.0,
    approach: ApproachChoice = "auto",
    rotation_steps: int = 8,
    margin: float = CLEARANCE_MARGIN,
    min_overlap: float = 0.01,
) -> list[Grasp]:
    """Every grasp a parallel gripper of ``geometry`` can make on the object.

    Parameters
    ----------
    shape, size : str, sequence of float
        ``"box"`` (x, y, z full extents), ``"cylinder"`` (radius, height) or
        ``"sphere"`` (radius), m.
    position, quat : sequence of float, shape (3,) and (4,)
        The object's believed centre (m) and orientation (x, y, z, w), world frame.
    geometry : GripperGeometry
        The gripper's opening range and finger geometry.
    table_z : float
        Height of the support surface (m); the fingertips keep ``margin`` above it.
    approach : {"auto", "top", "side"}
        Which approaches to generate; ``auto`` gives both.
    rotation_steps : int
        Samples of a free rotation about a symmetry axis (over half a turn for
        a top grasp, a whole turn for a side grasp).
    margin, min_overlap : float
        Clearance kept to palm and table, and the least pad overlap (m).

    Returns
    -------
    list of Grasp
        In a fixed order (top before side, then by closing axis and angle),
        possibly empty when no grasp fits the gripper.
    """
    if approach not in ("auto", "top", "side"):
        raise ValueError(f"approach: expected 'auto', 'top' or 'side', got {approach!r}")
    if rotation_steps < 1:
        raise ValueError(f"rotation_steps: expected an integer >= 1, got {rotation_steps!r}")
    centre = np.asarray(position, dtype=float).reshape(3)
    axes = _object_axes(shape, size, quat)
    # The object's most vertical axis: what is "up" for it.
    up_index = int(np.argmax([abs(a[2]) for a, _ in axes]))
    up_axis, up_extent = axes[up_index]
    upright = math.acos(min(1.0, abs(float(up_axis[2])))) <= UPRIGHT_TOLERANCE
    others = [i for i in range(3) if i != up_index]
    out: list[Grasp] = []
    if approach in ("auto", "top"):
        out += _top_grasps(shape, axes, up_index, others, centre, upright, up_extent, geometry,
                           table_z, rotation_steps, margin, min_overlap)
    if approach in ("auto", "side"):
        out += _side_grasps(shape, axes, up_index, others, centre, geometry, table_z,
                            rotation_steps, margin, min_overlap)
    return out


#: Least gap (m) between the object and each finger when the gripper is fully open.
OPEN_CLEARANCE = 0.002


def _fits(width: float, geometry: GripperGeometry) -> bool:
    return geometry.min_width < width <= geometry.max_width - 2.0 * OPEN_CLEARANCE


def _make(approach: Approach, position: np.ndarray, rotation: np.ndarray, width: float,
          centre: np.ndarray, palm: float, table: float, overlap: float,
          geometry: GripperGeometry) -> Grasp:
    opening = min(geometry.max_width, width + 2.0 * geometry.open_margin)
    return Grasp(approach, position, rotation, width, opening,
                 float(np.linalg.norm(centre - position)), palm, table, overlap)


def _top_grasps(shape: str, axes: list[tuple[np.ndarray, float]], up_index: int,
                others: list[int], centre: np.ndarray, upright: bool, up_extent: float,
                geometry: GripperGeometry, table_z: float, steps: int, margin: float,
                min_overlap: float) -> list[Grasp]:
    # A top grasp descends along world -z onto the object's top; the object's extent
    # below and above its centre is its vertical half extent (exact when upright, the
    # bounding extent otherwise).
    vertical = up_extent if upright else sum(abs(a[2]) * e for a, e in axes)
    # Fingertips above the table: grasp z - finger_reach >= table_z + margin.
    reach_limit = table_z + geometry.finger_reach + margin - centre[2]
    depth = _depth(vertical, reach_limit, geometry, margin, min_overlap)
    if depth is None:
        return []
    s, palm, overlap = depth
    position = centre + np.array([0.0, 0.0, s])
    table = position[2] - geometry.finger_reach - table_z
    out = []
    if upright and _round_about(shape, up_index):
        width = 2.0 * axes[others[0]][1]
        if _fits(width, geometry):
            for k in range(steps):
                yaw = math.pi * k / steps
                closing = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
                out.append(_make("top", position, _top_frame(closing), width, centre, palm,
                                 table, overlap, geometry))
        return out
    for i in others if upright else range(3):
        axis, extent = axes[i]
        across = _horizontal(axis)
        if across is None or (not upright and i == up_index):
            continue
        width = 2.0 * extent
        if _fits(width, geometry):
            out.append(_make("top", position, _top_frame(across), width, centre, palm, table,
                             overlap, geometry))
    return out


def _side_grasps(shape: str, axes: list[tuple[np.ndarray, float]], up_index: int,
                 others: list[int], centre: np.ndarray, geometry: GripperGeometry,
                 table_z: float, steps: int, margin: float,
                 min_overlap: float) -> list[Grasp]:
    # The grasp point stays at the centre's height, raised if the fingers (their width
    # is vertical in a side grasp) would touch the table.
    z = max(centre[2], table_z + geometry.finger_width / 2.0 + margin)
    table = z - geometry.finger_width / 2.0 - table_z
    # The pads (finger_width tall in a side grasp) must overlap the object's height.
    vertical = sum(abs(a[2]) * e for a, e in axes)
    half = geometry.finger_width / 2.0
    if min(z + half, centre[2] + vertical) - max(z - half, centre[2] - vertical) < min_overlap:
        return []
    out = []
    if _round_about(shape, up_index) or shape == "sphere":
        radius = axes[others[0]][1]
        width = 2.0 * radius
        if not _fits(width, geometry):
            return []
        for k in range(steps):
            theta = 2.0 * math.pi * k / steps
            inward = -np.array([math.cos(theta), math.sin(theta), 0.0])
            g = _side(inward, radius, width, centre, z, table, geometry, margin, min_overlap)
            if g is not None:
                out.append(g)
        return out
    for i in others:
        normal = _horizontal(axes[i][0])
        if normal is None:
            continue
        across = next(j for j in others if j != i)
        width = 2.0 * axes[across][1]
        if not _fits(width, geometry):
            continue
        for sign in (1.0, -1.0):
            g = _side(-sign * normal, axes[i][1], width, centre, z, table, geometry, margin,
                      min_overlap)
            if g is not None:
                out.append(g)
    return out


def _side(inward: np.ndarray, extent: float, width: float, centre: np.ndarray, z: float,
          table: float, geometry: GripperGeometry, margin: float,
          min_overlap: float) -> Grasp | None:
    depth = _depth(extent, 0.0, geometry, margin, min_overlap)
    if depth is None:
        return None
    s, palm, overlap = depth
    position = centre - s * inward
    position[2] = z
    closing = np.cross(np.array([0.0, 0.0, 1.0]), inward)
    return _make("side", position, _frame(inward, closing), width, centre, palm, table, overlap,
                 geometry)


def grasp_cost(g: Grasp, geometry: GripperGeometry, size_scale: float) -> float:
    """The geometric part of a grasp's score (dimensionless; lower is better).

    Sums the torque arm relative to the object's size (``com_offset /
    size_scale``; grip stability: a grasp far from the centre of mass twists
    in the fingers), half the share of the opening range the object takes
    (narrower margins slip sooner on a noisy pose), half the share of the pad
    length not in contact (grip stability), a clearance penalty growing from
    0 to 0.5 as the smaller of the palm and table clearances falls from
    :data:`GOOD_CLEARANCE` to 0, and a small preference for top grasps, which
    keep the hand clear of neighbouring objects on the table.
    """
    torque = g.com_offset / max(size_scale, 1e-6)
    opening = g.width / geometry.max_width
    pad = 1.0 - min(1.0, g.overlap / geometry.pad_length)
    gap = min(g.palm_clearance, g.table_clearance)
    clearance = max(0.0, GOOD_CLEARANCE - gap) / GOOD_CLEARANCE
    side = 0.1 if g.approach == "side" else 0.0
    return float(torque + 0.5 * opening + 0.5 * pad + 0.5 * min(clearance, 1.0) + side)


#: Palm and table clearance (m) from which a grasp's score no longer improves.
GOOD_CLEARANCE = 0.02


def rank_grasps(
    grasps: Sequence[Grasp],
    geometry: GripperGeometry,
    size_scale: float,
    posture_cost: Callable[[Grasp], float | None],
    posture_weight: float = 1.0,
) -> list[tuple[float, Grasp]]:
    """Grasps with their total cost, best first; unreachable ones (cost None) are dropped.

    ``posture_cost`` is the caller's: for example the objective of Pa (seed 000
    eq. 6, the weighted joint displacement from the current posture) at the
    solved final posture, or None when Pa finds no posture that reaches the
    grasp. Ties keep the candidates' order, so the ranking is deterministic.
    """
    scored = []
    for k, g in enumerate(grasps):
        cost = posture_cost(g)
        if cost is None or not math.isfinite(cost):
            continue
        scored.append((grasp_cost(g, geometry, size_scale) + posture_weight * cost, k, g))
    scored.sort(key=lambda t: (t[0], t[1]))
    return [(c, g) for c, _, g in scored]
