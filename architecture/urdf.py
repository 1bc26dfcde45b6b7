"""Read robot model files (URDF): joints, links and limits, safely.

Forethought reads only what it checks an embodiment config against
(:class:`UrdfModel`): joint names, types, parent and child links, origins, axes
and limits; link masses; and the collision shapes of each link (boxes,
cylinders, spheres, meshes as the bounding box of their vertices), from which
:mod:`architecture.gripper_model` derives a gripper's finger geometry.
Parsing refuses DTDs, entities and network access. :func:`file_limits` states
the URDF defaults for limits a file leaves out. (URDF-convention roll, pitch,
yaw become a quaternion by ``architecture.interfaces.geometry.quat_from_rpy``.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from lxml import etree

PYBULLET_DATA_PREFIX = "pybullet_data:"
MAX_MODEL_BYTES = 20_000_000
# A continuous joint has no position limits in its model file; unless the config narrows
# them it gets +-2 pi, so that every limit stays finite (midpoints, clipping, IK bounds).
CONTINUOUS_DEFAULT_RANGE = 2.0 * math.pi


@dataclass(frozen=True)
class UrdfJoint:
    """One ``<joint>`` of a URDF; limits are ``None`` where the file gives none."""

    name: str
    type: str
    parent: str
    child: str
    lower: float | None
    upper: float | None
    velocity: float | None
    effort: float | None
    origin_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, in the parent link
    origin_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)  # rad
    axis: tuple[float, float, float] = (1.0, 0.0, 0.0)  # in the child (joint) frame; URDF default
    line: int = 0  # of the <joint> element in the model file

    @property
    def movable(self) -> bool:
        return self.type in ("revolute", "continuous", "prismatic")

    @property
    def unit(self) -> str:
        return "m" if self.type == "prismatic" else "rad"


@dataclass(frozen=True)
class UrdfShape:
    """One ``<collision>`` of a link: its origin in the link frame and its corner points.

    ``points`` (k, 3) m, link frame: the 8 corners of the shape's bounding box
    (a box's own corners; a cylinder's or sphere's bounding box; a mesh's
    vertices' bounding box, scaled). ``kind`` is ``box``, ``cylinder``,
    ``sphere`` or ``mesh``.
    """

    kind: str
    points: np.ndarray


@dataclass(frozen=True)
class UrdfModel:
    """The names and limits Forethought checks in a model file."""

    path: Path
    joints: Mapping[str, UrdfJoint]
    links: frozenset[str]
    parent_joint: Mapping[str, str] = field(default_factory=dict)  # child link -> joint
    masses: Mapping[str, float] = field(default_factory=dict)  # link -> kg (0 if not given)
    collisions: Mapping[str, tuple[UrdfShape, ...]] = field(default_factory=dict)
    problems: Mapping[str, str] = field(default_factory=dict)  # link -> unreadable shape

    def is_at_or_below(self, link: str, ancestor: str) -> bool:
        """Whether ``link`` is ``ancestor`` or lies further from the root than it."""
        seen: set[str] = set()
        while link not in seen:
            if link == ancestor:
                return True
            seen.add(link)
            joint = self.parent_joint.get(link)
            if joint is None:
                return False
            link = self.joints[joint].parent
        return False


def read_urdf(path: Path) -> UrdfModel:
    """Parse the joints, links and limits of a URDF, safely (no DTD, entities, network).

    Raises ``ValueError`` with a message (without the file name) on any problem.
    """
    size = path.stat().st_size
    if size > MAX_MODEL_BYTES:
        raise ValueError(f"model file is {size} bytes; at most {MAX_MODEL_BYTES} are read")
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             huge_tree=False, remove_comments=True)
    try:
        tree = etree.parse(str(path), parser)
    except etree.XMLSyntaxError as exc:
        raise ValueError(f"model file is not well-formed XML: {exc}") from None
    if tree.docinfo.doctype:
        raise ValueError("model file has a DOCTYPE; Forethought refuses DTDs in model files")
    root = tree.getroot()
    if root.tag != "robot":
        raise ValueError(f"model file's root element is <{root.tag}>, expected <robot> (URDF)")
    links = frozenset(str(e.get("name")) for e in root.findall("link") if e.get("name"))
    joints: dict[str, UrdfJoint] = {}
    parent_joint: dict[str, str] = {}
    for e in root.findall("joint"):  # direct children only: <transmission> has <joint> too
        name = e.get("name")
        if not name:
            raise ValueError(f"model file line {e.sourceline}: a <joint> has no name")
        parent, child = e.find("parent"), e.find("child")
        limit = e.find("limit")
        joints[name] = UrdfJoint(
            name=name,
            type=e.get("type", ""),
            parent=parent.get("link", "") if parent is not None else "",
            child=child.get("link", "") if child is not None else "",
            lower=_urdf_float(limit, "lower", e.sourceline),
            upper=_urdf_float(limit, "upper", e.sourceline),
            velocity=_urdf_float(limit, "velocity", e.sourceline),
            effort=_urdf_float(limit, "effort", e.sourceline),
            origin_xyz=_triple(e.find("origin"), "xyz", (0.0, 0.0, 0.0), e.sourceline),
            origin_rpy=_triple(e.find("origin"), "rpy", (0.0, 0.0, 0.0), e.sourceline),
            axis=_triple(e.find("axis"), "xyz", (1.0, 0.0, 0.0), e.sourceline),
            line=int(e.sourceline or 0),
        )
        parent_joint[joints[name].child] = name
    masses: dict[str, float] = {}
    collisions: dict[str, tuple[UrdfShape, ...]] = {}
    problems: dict[str, str] = {}
    for e in root.findall("link"):
        link = str(e.get("name") or "")
        mass = e.find("inertial/mass")
        masses[link] = _urdf_float(mass, "value", e.sourceline) or 0.0
        shapes = []
        for c in e.findall("collision"):
            try:
                shapes.append(_shape(c, path.parent))
            except ValueError as exc:
                problems[link] = f"line {c.sourceline}: {exc}"
        collisions[link] = tuple(shapes)
    return UrdfModel(path, joints, links, parent_joint, masses, collisions, problems)


def _triple(element: Any, attr: str, default: tuple[float, float, float],
            line: int | None) -> tuple[float, float, float]:
    if element is None or element.get(attr) is None:
        return default
    try:
        v = [float(x) for x in str(element.get(attr)).split()]
    except ValueError:
        v = []
    if len(v) != 3:
        raise ValueError(f"model file line {line}: {attr}='{element.get(attr)}' is not three "
                         "numbers")
    return (v[0], v[1], v[2])


def rpy_matrix(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF roll, pitch, yaw (rad) as a rotation matrix (3, 3): Rz(yaw) · Ry(pitch) · Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def transform(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> np.ndarray:
    """Homogeneous transform (4, 4) of a URDF ``<origin xyz rpy>``."""
    t = np.eye(4)
    t[:3, :3] = rpy_matrix(rpy)
    t[:3, 3] = xyz
    return t


def _box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


#: Largest mesh file (bytes) read for its bounding box.
MAX_MESH_BYTES = 50_000_000


def _mesh_bounds(filename: str, base: Path) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box of an OBJ mesh's vertices (``package://`` resolved as PyBullet does)."""
    rel = filename.removeprefix("package://")
    candidates = [base / rel]
    if "/" in rel:
        candidates.append(base / rel.split("/", 1)[1])
    found = next((c for c in candidates if c.is_file()), None)
    if found is None:
        raise ValueError(f"mesh '{filename}' not found next to the model file")
    if found.suffix.lower() != ".obj":
        raise ValueError(f"mesh '{filename}': only OBJ meshes are read for their extent")
    if found.stat().st_size > MAX_MESH_BYTES:
        raise ValueError(f"mesh '{filename}' is larger than {MAX_MESH_BYTES} bytes")
    vs = []
    with found.open(encoding="utf-8", errors="replace") as f:
        for line in f:
            if line.startswith("v "):
                vs.append([float(x) for x in line.split()[1:4]])
    if not vs:
        raise ValueError(f"mesh '{filename}' has no vertices")
    a = np.asarray(vs)
    return a.min(axis=0), a.max(axis=0)


def _shape(c: Any, base: Path) -> UrdfShape:
    """One ``<collision>`` element as its bounding corners in the link frame."""
    origin = transform(_triple(c.find("origin"), "xyz", (0.0, 0.0, 0.0), c.sourceline),
                       _triple(c.find("origin"), "rpy", (0.0, 0.0, 0.0), c.sourceline))
    g = c.find("geometry")
    child = g[0] if g is not None and len(g) else None
    if child is None:
        raise ValueError("<collision> has no geometry")
    kind = str(child.tag)
    if kind == "box":
        size = np.asarray(_triple(child, "size", (0.0, 0.0, 0.0), c.sourceline))
        lo, hi = -size / 2.0, size / 2.0
    elif kind == "cylinder":
        r, h = _urdf_float(child, "radius", c.sourceline), _urdf_float(child, "length",
                                                                         c.sourceline)
        if r is None or h is None:
            raise ValueError("<cylinder> needs radius and length")
        lo, hi = np.array([-r, -r, -h / 2.0]), np.array([r, r, h / 2.0])
    elif kind == "sphere":
        r = _urdf_float(child, "radius", c.sourceline)
        if r is None:
            raise ValueError("<sphere> needs a radius")
        lo, hi = np.full(3, -r), np.full(3, r)
    elif kind == "mesh":
        lo, hi = _mesh_bounds(str(child.get("filename") or ""), base)
        scale = np.asarray(_triple(child, "scale", (1.0, 1.0, 1.0), c.sourceline))
        lo, hi = np.minimum(lo * scale, hi * scale), np.maximum(lo * scale, hi * scale)
    else:
        raise ValueError(f"unknown collision geometry <{kind}>")
    corners = _box_corners(lo, hi)
    return UrdfShape(kind, corners @ origin[:3, :3].T + origin[:3, 3])


def link_pose(model: UrdfModel, link: str, q: Mapping[str, float] | None = None) -> np.ndarray:
    """Transform (4, 4) of ``link`` in the model's root link frame, joints at ``q`` (default 0).

    Revolute and continuous joints rotate about their axis, prismatic ones
    translate along it (m); fixed joints and joints missing from ``q`` stay at 0.
    """
    q = q or {}
    t = np.eye(4)
    seen: set[str] = set()
    while link in model.parent_joint and link not in seen:
        seen.add(link)
        j = model.joints[model.parent_joint[link]]
        motion = np.eye(4)
        value = float(q.get(j.name, 0.0))
        axis = np.asarray(j.axis, dtype=float)
        axis = axis / (np.linalg.norm(axis) or 1.0)
        if j.type == "prismatic":
            motion[:3, 3] = axis * value
        elif j.type in ("revolute", "continuous"):
            k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                          [-axis[1], axis[0], 0.0]])
            motion[:3, :3] = np.eye(3) + math.sin(value) * k + (1 - math.cos(value)) * (k @ k)
        t = transform(j.origin_xyz, j.origin_rpy) @ motion @ t
        link = j.parent
    return t


def _urdf_float(element: Any, attr: str, line: int | None) -> float | None:
    if element is None or element.get(attr) is None:
        return None
    try:
        return float(element.get(attr))
    except ValueError:
        raise ValueError(f"model file line {line}: <limit {attr}="
                         f"'{element.get(attr)}'> is not a number") from None


def resolve_model_path(urdf: str, config_dir: Path) -> Path:
    """``pybullet_data:`` paths resolve in the pybullet_data package, others against the config."""
    if urdf.startswith(PYBULLET_DATA_PREFIX):
        import pybullet_data

        return Path(pybullet_data.getDataPath()) / urdf[len(PYBULLET_DATA_PREFIX):]
    p = Path(urdf).expanduser()
    return (p if p.is_absolute() else config_dir / p).resolve()


def file_limits(j: UrdfJoint) -> dict[str, tuple[float | None, float | None, bool]]:
    """Per limit key: (the model file's bound, the default when the config is silent, is upper).

    URDF: ``lower``/``upper`` default to 0 on revolute and prismatic joints; a
    continuous joint has none (unbounded; default +-2 pi). A velocity or effort
    of 0 or less counts as not given.
    """
    if j.type == "continuous":
        has = j.lower is not None and j.upper is not None and j.lower < j.upper
        lo = j.lower if has and j.lower is not None else -math.inf
        hi = j.upper if has and j.upper is not None else math.inf
        lo_default = max(lo, -CONTINUOUS_DEFAULT_RANGE)
        hi_default = min(hi, CONTINUOUS_DEFAULT_RANGE)
    else:
        lo = lo_default = j.lower if j.lower is not None else 0.0
        hi = hi_default = j.upper if j.upper is not None else 0.0
    v = j.velocity if j.velocity is not None and j.velocity > 0 else None
    e = j.effort if j.effort is not None and j.effort > 0 else None
    return {"lower": (lo, lo_default, False), "upper": (hi, hi_default, True),
            "velocity_limits": (v, v, True), "effort_limits": (e, e, True)}


def urdf_label(model: UrdfModel) -> str:
    """A short name of a model file for messages, e.g. ``franka_panda/panda.urdf``."""
    return "/".join(model.path.parts[-2:])
