"""Read robot model files (URDF): joints, links and limits, safely.

Forethought reads only what it checks an embodiment config against
(:class:`UrdfModel`): joint names, types, parent and child links, and limits.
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

    @property
    def movable(self) -> bool:
        return self.type in ("revolute", "continuous", "prismatic")

    @property
    def unit(self) -> str:
        return "m" if self.type == "prismatic" else "rad"


@dataclass(frozen=True)
class UrdfModel:
    """The names and limits Forethought checks in a model file."""

    path: Path
    joints: Mapping[str, UrdfJoint]
    links: frozenset[str]
    parent_joint: Mapping[str, str] = field(default_factory=dict)  # child link -> joint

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
        )
        parent_joint[joints[name].child] = name
    return UrdfModel(path, joints, links, parent_joint)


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
