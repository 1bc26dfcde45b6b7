"""Collision model of the skills: arm links as spheres, obstacles as shapes (seed 000 §2.3).

Seed 000 (000_6e7853b1a6163d39.txt, §2.3, "Constraints specifications", text
around eq. 13-14) models "each arm and hand by spheres ... and the obstacles
as ellipsoids"; the obstacle constraints of the final posture (eq. 9) and of
the bounce movement (eq. 13) keep every sphere outside every obstacle.

Spheres (:class:`ArmSpheres`). Generated per arm from the collision shapes in
the model file: for every link that moves with the arm (pinocchio's bodies
attached to an arm joint, fingers included), the points of its collision
geometry (box corners, cylinder rims, sphere extremes, the vertices of an
OBJ mesh, each with its ``<origin>`` and mesh scale) are cut into slices along
the longest axis of their bounding box, and each slice gets the smallest
sphere about its centre that contains its points, so the spheres contain the
collision geometry. A finger's points are taken at both ends of its prismatic
stroke, so its spheres cover it open and closed. The embodiment's
``[collision]`` section (:class:`~architecture.interfaces.CollisionSpec`)
replaces a link's spheres (``spheres``) or drops them (``ignore_links``) and
sets the clearance ``margin``.

Obstacles (:class:`Obstacle`): the table (a half space below its top),
believed objects (box, cylinder, sphere, with their pose) and the spheres of
another arm at its current posture. :func:`signed_distance` is exact for
spheres against each shape; the posture programs use a smooth bounding
superellipsoid instead (:mod:`skills.posture`). The object being grasped is
not an obstacle at the grasp itself (seed 000 treats it apart, eq. 14): the
caller leaves it out.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin
from lxml import etree

from forethought.architecture.interfaces import (
    CollisionSpec,
    EmbodimentSpec,
    RobotState,
    WorldInterface,
)
from forethought.architecture.interfaces.geometry import quat_from_rpy, quat_to_matrix
from forethought.skills.kinematics import ArmKinematics, kinematics_for

#: Most spheres one link gets from its collision shape.
MAX_SPHERES_PER_LINK = 6
#: Slices per cross-section length: more, smaller spheres hug a long link more tightly.
SLICES_PER_CROSS = 1.5
_PARSER = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                          huge_tree=False)


# --------------------------------------------------------------------------- the model file


def _origin(el: etree._Element | None) -> tuple[np.ndarray, np.ndarray]:
    """Rotation (3, 3) and translation (3,) m of a URDF ``<origin>`` (identity if absent)."""
    if el is None:
        return np.eye(3), np.zeros(3)
    xyz = np.array([float(v) for v in el.get("xyz", "0 0 0").split()])
    rpy = [float(v) for v in el.get("rpy", "0 0 0").split()]
    return quat_to_matrix(quat_from_rpy(rpy)), xyz


def _obj_vertices(path: Path) -> np.ndarray:
    """Vertices (k, 3) of a Wavefront OBJ file (the ``v`` lines)."""
    rows = []
    with path.open(encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("v "):
                rows.append([float(v) for v in line.split()[1:4]])
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def _geometry_points(geom: etree._Element, base: Path) -> np.ndarray | None:
    """Points (k, 3) m in the shape's own frame of a URDF ``<geometry>``; None if unknown."""
    for shape in geom:
        tag = shape.tag
        if tag == "box":
            h = 0.5 * np.array([float(v) for v in shape.get("size", "0 0 0").split()])
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                                for sz in (-1, 1)], dtype=float)
            return corners * h
        if tag == "cylinder":
            r, half = float(shape.get("radius", 0)), 0.5 * float(shape.get("length", 0))
            a = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
            ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
            return np.vstack([np.column_stack([ring, np.full(16, z)]) for z in (-half, half)])
        if tag == "sphere":
            r = float(shape.get("radius", 0))
            return np.vstack([np.eye(3) * r, -np.eye(3) * r])
        if tag == "mesh":
            name = shape.get("filename", "")
            rel = name.split("://", 1)[1] if "://" in name else name
            path = (base / rel) if not Path(rel).is_absolute() else Path(rel)
            if path.suffix.lower() != ".obj" or not path.is_file():
                return None
            scale = np.array([float(v) for v in shape.get("scale", "1 1 1").split()])
            return _obj_vertices(path) * scale
    return None


def link_collision_points(urdf: str) -> dict[str, np.ndarray]:
    """Collision geometry points (k, 3) m of every link of a URDF, in the link's frame."""
    path = Path(urdf)
    root = etree.parse(str(path), _PARSER).getroot()
    out: dict[str, np.ndarray] = {}
    for link in root.iter("link"):
        pts = []
        for col in link.iter("collision"):
            geom = col.find("geometry")
            local = None if geom is None else _geometry_points(geom, path.parent)
            if local is None or not len(local):
                continue
            rot, xyz = _origin(col.find("origin"))
            pts.append(local @ rot.T + xyz)
        if pts:
            out[str(link.get("name"))] = np.vstack(pts)
    return out


def prismatic_strokes(urdf: str, joints: Iterable[str]) -> dict[str, np.ndarray]:
    """Child link -> displacement (3,) m, link frame, of each prismatic joint at its upper limit."""
    wanted = set(joints)
    root = etree.parse(str(Path(urdf)), _PARSER).getroot()
    out: dict[str, np.ndarray] = {}
    for j in root.iter("joint"):
        if j.get("name") not in wanted or j.get("type") != "prismatic":
            continue
        axis_el, limit, child = j.find("axis"), j.find("limit"), j.find("child")
        axis = np.array([float(v) for v in (axis_el.get("xyz", "1 0 0") if axis_el is not None
                                            else "1 0 0").split()])
        upper = float(limit.get("upper", 0.0)) if limit is not None else 0.0
        if child is not None:
            out[str(child.get("link"))] = axis / np.linalg.norm(axis) * upper
    return out


def fit_spheres(points: np.ndarray,
                max_spheres: int = MAX_SPHERES_PER_LINK) -> list[tuple[np.ndarray, float]]:
    """Spheres (centre (3,) m, radius m) that together contain ``points`` (k, 3).

    The points are cut into ``n`` equal slices along the longest side of their
    bounding box, ``n = ceil(SLICES_PER_CROSS · length / cross-section)`` (at
    most ``max_spheres``); each slice gets the sphere about its bounding-box centre
    through its farthest point.
    """
    pts = np.asarray(points, dtype=float)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    ext = hi - lo
    axis = int(np.argmax(ext))
    cross = float(max(np.delete(ext, axis).max(), 1e-3))
    n = int(np.clip(np.ceil(SLICES_PER_CROSS * ext[axis] / cross - 1e-9), 1, max_spheres))
    edges = np.linspace(lo[axis], hi[axis], n + 1)
    out = []
    for k in range(n):
        sel = pts[(pts[:, axis] >= edges[k] - 1e-12) & (pts[:, axis] <= edges[k + 1] + 1e-12)]
        if not len(sel):
            continue
        c = 0.5 * (sel.min(axis=0) + sel.max(axis=0))
        c[axis] = 0.5 * (edges[k] + edges[k + 1])
        out.append((c, float(np.max(np.linalg.norm(sel - c, axis=1)))))
    return out


# --------------------------------------------------------------------------- the arm's spheres


@dataclass(frozen=True)
class LinkSphere:
    """One sphere of an arm: on ``link``, centre in the link frame (m), radius (m)."""

    link: str
    center: tuple[float, float, float]
    radius: float
    gripper: bool  # on the hand or a finger (at or below the wrist joint, or a finger link)


class ArmSpheres:
    """The spheres of one arm and their world centres at a posture (see module docstring).

    Attributes
    ----------
    spheres : tuple of LinkSphere
    joint_ids : (m,) int array, the reduced model's joint each sphere moves with
    local : (m, 3) array, m, centres in that joint's frame
    radii : (m,) array, m
    gripper : (m,) bool array
    margin : float, m, the clearance to keep (``CollisionSpec.margin``)
    """

    def __init__(self, kin: ArmKinematics, spec: CollisionSpec) -> None:
        self.kin = kin
        self.margin = float(spec.margin)
        model = kin.model
        fingers = {f for g in kin.grippers for f in g.finger_links}
        strokes = prismatic_strokes(kin.model_spec.urdf, [j for g in kin.grippers
                                                          for j in g.joints])
        points = link_collision_points(kin.model_spec.urdf)
        below_wrist = _links_below(kin.model_spec.urdf, kin.arm.wrist_joint)
        spheres: list[LinkSphere] = []
        ids: list[int] = []
        local: list[np.ndarray] = []
        self.unmodelled: list[str] = []
        for frame in model.frames:
            if frame.type != pin.FrameType.BODY or frame.parentJoint == 0:
                continue
            name = frame.name
            if name in spec.ignore_links:
                continue
            if name in spec.spheres:
                fitted = [(np.array(s[:3], dtype=float), float(s[3])) for s in spec.spheres[name]]
            elif name in points:
                pts = points[name]
                if name in strokes:
                    pts = np.vstack([pts, pts + strokes[name]])
                fitted = fit_spheres(pts)
            else:
                if name != kin.arm.tip_frame:
                    self.unmodelled.append(name)
                continue
            grip = name in fingers or name in below_wrist
            for c, r in fitted:
                spheres.append(LinkSphere(name, (float(c[0]), float(c[1]), float(c[2])), r, grip))
                ids.append(int(frame.parentJoint))
                local.append(frame.placement.act(c))
        self.spheres = tuple(spheres)
        self.joint_ids = np.array(ids, dtype=int)
        self.local = np.array(local, dtype=float).reshape(-1, 3)
        self.radii = np.array([s.radius for s in spheres], dtype=float)
        self.gripper = np.array([s.gripper for s in spheres], dtype=bool)
        self.links = tuple(s.link for s in spheres)
        tip = model.frames[kin.frame_id(kin.arm.tip_frame)]
        self._tip_joint = int(tip.parentJoint)
        self._tip_place = (np.asarray(tip.placement.translation).copy(),
                           np.asarray(tip.placement.rotation).copy())

    # Derived from joint_ids and local when asked: skills.held extends a copy's arrays with
    # the held object's spheres (on the tip's joint, so rigid with the tip too).
    @property
    def tip_rigid(self) -> np.ndarray:
        """(m,) bool: the spheres on the tip frame's joint, which move rigidly with the tip (a
        tip pose fixes them whatever the posture: the hand, the fingers, the last link)."""
        return np.asarray(self.joint_ids == self._tip_joint)

    @property
    def tip_local(self) -> np.ndarray:
        """(r, 3) m: centres of the ``tip_rigid`` spheres in the tip frame."""
        t, r = self._tip_place
        return np.asarray((self.local[self.tip_rigid] - t) @ r)

    def __len__(self) -> int:
        return len(self.spheres)

    def tip_centers(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """World centres (r, 3) m of the spheres rigid with the tip (``tip_rigid``) at a tip pose.

        ``position`` (3,) m and ``rotation`` (3, 3) are the tip frame's in the world.
        """
        return np.asarray(position, dtype=float) + self.tip_local @ np.asarray(rotation).T

    def centers(self, q: np.ndarray) -> np.ndarray:
        """World centres (m, 3) in m of the spheres at joint angles ``q`` (n,) rad."""
        kin = self.kin
        pin.forwardKinematics(kin.model, kin.data, kin.to_pin(q))
        # One pose per joint (a handful) rather than per sphere (two dozen): the Python calls
        # into pinocchio were most of the cost.
        joints, slot = self._joint_slots()
        rot = np.empty((len(joints), 3, 3))
        pos = np.empty((len(joints), 3))
        for k, j in enumerate(joints):
            m = kin.data.oMi[int(j)]
            rot[k], pos[k] = m.rotation, m.translation
        return np.einsum("ikl,il->ik", rot[slot], self.local) + pos[slot]

    def link_array(self) -> np.ndarray:
        """``links`` as an array (m,) of str, kept until ``links`` is replaced."""
        cached = getattr(self, "_link_array", None)
        if cached is None or cached[0] is not self.links:
            cached = (self.links, np.asarray(self.links))
            self._link_array = cached
        return cached[1]

    def _joint_slots(self) -> tuple[np.ndarray, np.ndarray]:
        """The distinct joints of ``joint_ids`` and each sphere's index into them, kept until
        ``joint_ids`` is replaced (:func:`skills.held.with_held_object` extends a copy's)."""
        cached = getattr(self, "_slots", None)
        if cached is None or cached[0] is not self.joint_ids:
            joints, slot = np.unique(self.joint_ids, return_inverse=True)
            cached = (self.joint_ids, joints, slot.reshape(-1))
            self._slots = cached
        return cached[1], cached[2]


def _links_below(urdf: str, joint: str | None) -> set[str]:
    """Links at or below the child of ``joint`` in the URDF tree (empty when None)."""
    if joint is None:
        return set()
    root = etree.parse(str(Path(urdf)), _PARSER).getroot()
    children: dict[str, list[str]] = {}
    start = None
    for j in root.iter("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            continue
        children.setdefault(str(parent.get("link")), []).append(str(child.get("link")))
        if j.get("name") == joint:
            start = str(child.get("link"))
    out: set[str] = set()
    stack = [start] if start else []
    while stack:
        link = stack.pop()
        out.add(link)
        stack += children.get(link, [])
    return out


_SPHERES: dict[Hashable, ArmSpheres] = {}


def arm_spheres(embodiment: EmbodimentSpec, arm: str) -> ArmSpheres:
    """The :class:`ArmSpheres` of ``arm``, built on first use and cached for the process."""
    kin = kinematics_for(embodiment)[arm]
    key = (kin.key, embodiment.collision.key())
    out = _SPHERES.get(key)
    if out is None:
        out = ArmSpheres(kin, embodiment.collision)
        _SPHERES[key] = out
    return out


# --------------------------------------------------------------------------- obstacles


ObstacleKind = Literal["box", "cylinder", "sphere"]


@dataclass(frozen=True)
class Obstacle:
    """A solid to keep clear of: ``kind`` with ``half`` sizes (3,) m at a pose.

    ``half`` is (x, y, z) half extents for a box, (r, r, h/2) for a cylinder
    (axis along its local z), (r, r, r) for a sphere; ``rotation`` (3, 3)
    turns local into world axes. ``name`` is how a message names it
    ("object 'box2'", "arm 'left' link panda_link5").
    """

    name: str
    kind: ObstacleKind
    center: np.ndarray
    rotation: np.ndarray
    half: np.ndarray


def object_obstacle(name: str, shape: str, size: Sequence[float], position: Sequence[float],
                    orientation: Sequence[float]) -> Obstacle:
    """The :class:`Obstacle` of a believed object (sizes as ``ObjectSpec.size``, m)."""
    if shape == "box":
        half = 0.5 * np.asarray(size[:3], dtype=float)
        kind: ObstacleKind = "box"
    elif shape == "cylinder":
        half = np.array([size[0], size[0], 0.5 * size[1]], dtype=float)
        kind = "cylinder"
    elif shape == "sphere":
        half = np.full(3, float(size[0]))
        kind = "sphere"
    else:
        raise ValueError(f"object_obstacle: shape of '{name}': expected box, cylinder or "
                         f"sphere, got {shape!r}")
    return Obstacle(f"object '{name}'", kind, np.asarray(position, dtype=float),
                    quat_to_matrix(orientation), half)


def world_obstacles(world: WorldInterface, exclude: Iterable[str] = ()) -> list[Obstacle]:
    """Every object the world believes present, except ``exclude``, as obstacles."""
    skip = set(exclude)
    out = []
    for n in world.object_names():
        if n in skip:
            continue
        b = world.object(n)
        out.append(object_obstacle(n, b.shape, b.size, b.pose.position, b.pose.orientation))
    return out


def other_arm_obstacles(embodiment: EmbodimentSpec, arm: str,
                        state: RobotState | None) -> list[Obstacle]:
    """The spheres of every other arm at its posture in ``state``, as obstacles."""
    out: list[Obstacle] = []
    if state is None:
        return out
    for a in embodiment.arms:
        if a.name == arm or a.name not in state.arms:
            continue
        sph = arm_spheres(embodiment, a.name)
        cs = sph.centers(np.asarray(state.arms[a.name].q, dtype=float))
        for s, c in zip(sph.spheres, cs, strict=True):
            out.append(Obstacle(f"arm '{a.name}' link {s.link}", "sphere", c, np.eye(3),
                                np.full(3, s.radius)))
    return out


def signed_distance(centers: np.ndarray, radii: np.ndarray, ob: Obstacle) -> np.ndarray:
    """Signed distances (m,) m between spheres and an obstacle (negative: overlap).

    Parameters
    ----------
    centers : (m, 3) array, m, world frame
    radii : (m,) array, m
    ob : Obstacle
    """
    local = (np.asarray(centers, dtype=float) - ob.center) @ ob.rotation
    if ob.kind == "sphere":
        d = np.linalg.norm(local, axis=1) - ob.half[0]
    elif ob.kind == "box":
        e = np.abs(local) - ob.half
        d = np.linalg.norm(np.maximum(e, 0.0), axis=1) + np.minimum(e.max(axis=1), 0.0)
    else:
        e = np.column_stack([np.linalg.norm(local[:, :2], axis=1) - ob.half[0],
                             np.abs(local[:, 2]) - ob.half[2]])
        d = np.linalg.norm(np.maximum(e, 0.0), axis=1) + np.minimum(e.max(axis=1), 0.0)
    return d - np.asarray(radii, dtype=float)


@dataclass(frozen=True)
class Hit:
    """The closest approach of an arm link to an obstacle: link, obstacle, clearance (m)."""

    link: str
    obstacle: str
    clearance: float

    def message(self) -> str:
        return (f"collision: arm link {self.link} with {self.obstacle} "
                f"(clearance {self.clearance * 1000:.0f} mm)")


def closest_hit(spheres: ArmSpheres, q: np.ndarray, obstacles: Sequence[Obstacle],
                table_z: float | None = None, mask: np.ndarray | None = None) -> Hit | None:
    """The sphere-obstacle pair with the smallest clearance at posture ``q`` (None: none).

    With ``table_z`` the arm links other than the gripper's are also checked
    against the table top (the gripper's reach to the table is the planner's
    table bound). ``mask`` (m,) bool limits the check to some spheres.
    """
    use = np.ones(len(spheres), dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if not use.any():
        return None
    return _closest(spheres, spheres.centers(q)[use], use, obstacles, table_z)


def tip_pose_hit(spheres: ArmSpheres, position: np.ndarray, rotation: np.ndarray,
                 obstacles: Sequence[Obstacle], table_z: float | None = None) -> Hit | None:
    """The closest approach of the spheres rigid with the tip when the tip is at a pose.

    No posture moves these spheres off where the tip pose puts them, so a
    clearance below the margin here means no posture with the tip at
    ``position`` (3,) m, ``rotation`` (3, 3) keeps clear (a certificate that
    Pa with eq. 9 is infeasible, no solve needed). ``table_z`` as for
    :func:`closest_hit`.
    """
    if not spheres.tip_rigid.any():
        return None
    return _closest(spheres, spheres.tip_centers(position, rotation), spheres.tip_rigid,
                    obstacles, table_z)


def _closest(spheres: ArmSpheres, cs: np.ndarray, use: np.ndarray,
             obstacles: Sequence[Obstacle], table_z: float | None) -> Hit | None:
    """:func:`closest_hit` of the spheres ``use`` (m,) bool whose centres are ``cs`` (k, 3).

    The sphere obstacles (another arm's spheres: a few dozen on a two-armed robot)
    are measured together as one (k, p) array, the same arithmetic as
    :func:`signed_distance` per obstacle; ties go to the first obstacle in
    ``obstacles`` and the first sphere, as one obstacle after another would.
    """
    radii = spheres.radii[use]
    links = spheres.link_array()[use]
    lows = np.full(len(obstacles), np.inf)  # each obstacle's smallest clearance
    which = np.zeros(len(obstacles), dtype=int)  # and the sphere (index into cs) there
    balls = [k for k, ob in enumerate(obstacles) if ob.kind == "sphere"]
    if balls:
        oc = np.array([obstacles[k].center for k in balls], dtype=float)
        orad = np.array([obstacles[k].half[0] for k in balls], dtype=float)
        d = (np.linalg.norm(cs[:, None, :] - oc[None, :, :], axis=2) - orad) - radii[:, None]
        which[balls] = np.argmin(d, axis=0)
        lows[balls] = d[which[balls], np.arange(len(balls))]
    for k, ob in enumerate(obstacles):
        if ob.kind != "sphere":
            d1 = signed_distance(cs, radii, ob)
            which[k] = int(np.argmin(d1))
            lows[k] = d1[which[k]]
    best: Hit | None = None
    if len(obstacles):
        k = int(np.argmin(lows))
        best = Hit(str(links[which[k]]), obstacles[k].name, float(lows[k]))
    arm_only = ~spheres.gripper[use]
    if table_z is not None and arm_only.any():
        d = cs[arm_only, 2] - radii[arm_only] - table_z
        i = int(np.argmin(d))
        if best is None or d[i] < best.clearance:
            best = Hit(str(links[arm_only][i]), "the table", float(d[i]))
    return best


def scene_obstacles(embodiment: EmbodimentSpec, world: WorldInterface, arm: str,
                    state: RobotState | None, exclude: Iterable[str] = ()
                    ) -> tuple[list[Obstacle], ArmSpheres]:
    """What a movement of ``arm`` must keep clear of, and the arm's spheres.

    Every believed object but ``exclude`` and those the arm's gripper already
    touches or holds at ``state`` (within the margin: they move with the hand
    or are being let go), plus the spheres of every other arm at its posture.
    """
    spheres = arm_spheres(embodiment, arm)
    obstacles = world_obstacles(world, exclude)
    if state is not None and arm in state.arms:
        q = np.asarray(state.arms[arm].q, dtype=float)
        cs = spheres.centers(q)[spheres.gripper]
        radii = spheres.radii[spheres.gripper]
        obstacles = [o for o in obstacles
                     if not len(radii)
                     or float(np.min(signed_distance(cs, radii, o))) >= spheres.margin]
    return obstacles + other_arm_obstacles(embodiment, arm, state), spheres
