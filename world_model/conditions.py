"""Evaluate a task's declarative conditions on what the robot perceives or believes.

A :class:`WorldView` gathers the facts a condition may use: object positions
and visibility (vision), per-arm gripper width and tactile forces (gripper
sensors), the tip positions (forward kinematics of measured joints) when the
caller has them, and contacts when the view comes from the belief's physics.
:func:`view_from_signals` builds one from perceived (or predicted) signals,
:func:`view_from_belief` from the belief world; :func:`evaluate` decides a
:class:`~architecture.interfaces.Condition` on it.

Leaves, kept to what sensors can tell (``thr`` is ``contact_threshold``, N):

``holding(object, hand)``
    every tactile finger of the hand's gripper reads at least ``thr``; the
    width is above ``min_width + closed_margin`` (the fingers did not close on
    nothing); the width fits the object (at most its widest horizontal chord
    plus ``closed_margin``); the object is visible and, when tip positions are
    known, the hand's tip is within ``holding_distance`` of the object's
    bounding box (not of its centre: a long box held at its two ends by two
    hands is held by each, though its centre is far from both tips).
``at(object, target, tolerance)``
    the object's xy distance to the target (marker or object) is at most
    ``tolerance`` and it rests on it: its bottom is within ``rest_tolerance``
    of the target's top (a marker's is the table height).
``lifted(object, height)``
    the object's bottom is at least ``height`` above where it started
    (``start_z``: its centre height at the start of the episode).
``contact(object, with)``
    from the belief's contacts when the view has them; otherwise estimated:
    ``with="table"``: the object's bottom is within ``rest_tolerance`` of the
    table; another object: their bounding boxes are at most
    ``rest_tolerance / 2`` apart along every axis; a hand role: a tactile finger reads at
    least ``thr`` and (tips known) the object is within ``holding_distance``.
``gripper_closed(hand)``
    the width is at most ``min_width + closed_margin``, or every tactile
    finger reads at least ``thr`` (closed on an object).

An object that is not visible is not held, not at anything, not lifted and
in contact with nothing. Boxes and cylinders are taken as upright
(axis-aligned bounding boxes); ``all``/``any``/``not`` combine leaves.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from forethought.architecture.interfaces import (
    Condition,
    EmbodimentSpec,
    GripperSpec,
    ObjectSpec,
    SceneSpec,
    Vec3,
)
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.interfaces.geometry import object_half_extents
from forethought.world_model.signals import channel

if TYPE_CHECKING:
    from forethought.world_model.belief import BeliefWorld

TABLE = "table"


def object_extents(spec: ObjectSpec) -> Vec3:
    """Full axis-aligned extents (x, y, z) of an upright object, m: twice its half extents."""
    try:
        half = object_half_extents(spec.shape, spec.size)
    except ValueError as e:
        raise ValueError(f"object '{spec.name}': {e}") from None
    return (2.0 * float(half[0]), 2.0 * float(half[1]), 2.0 * float(half[2]))


@dataclass(frozen=True)
class WorldView:
    """Perceived (or believed) facts a condition is decided on; see the module docstring."""

    positions: Mapping[str, Vec3]  # m, visible objects only
    visible: Mapping[str, bool]
    extents: Mapping[str, Vec3]  # m, full extents of each object
    start_z: Mapping[str, float]  # m, centre height of each object at the start
    markers: Mapping[str, Vec3]  # m
    gripper_width: Mapping[str, float]  # arm -> m
    tactile: Mapping[str, tuple[float, ...]]  # arm -> N per tactile finger
    roles: Mapping[str, str]  # hand role -> arm
    grippers: Mapping[str, GripperSpec]  # arm -> spec
    table_height: float = 0.0
    tips: Mapping[str, Vec3] | None = None  # arm -> tip position, m
    contacts: Mapping[str, frozenset[str]] | None = None  # object -> labels (belief only)
    contact_threshold: float = 1.0  # N
    closed_margin: float = 0.002  # m
    holding_distance: float = 0.1  # m
    rest_tolerance: float = 0.02  # m

    # ------------------------------------------------------------------ lookups

    def arm_of(self, hand: str) -> str:
        if hand in self.roles:
            return self.roles[hand]
        raise ValueError(f"condition: unknown hand role '{hand}'{did_you_mean(hand, self.roles)}; "
                         f"hands: {', '.join(self.roles)}")

    def _known(self, name: str) -> None:
        if name not in self.extents:
            raise ValueError(f"condition: unknown object '{name}'"
                             f"{did_you_mean(name, self.extents)}; "
                             f"objects: {', '.join(self.extents)}")

    def position(self, name: str) -> np.ndarray | None:
        """(3,) m, or None when the object is not visible."""
        self._known(name)
        if not self.visible.get(name, False) or name not in self.positions:
            return None
        return np.asarray(self.positions[name], dtype=float)

    def bottom(self, name: str) -> float | None:
        p = self.position(name)
        return None if p is None else float(p[2] - self.extents[name][2] / 2.0)

    def touching_fingers(self, arm: str) -> int:
        return sum(1 for f in self.tactile.get(arm, ()) if f >= self.contact_threshold)


# --------------------------------------------------------------------------- builders


def _roles(embodiment: EmbodimentSpec, roles: Mapping[str, str] | None) -> dict[str, str]:
    return dict(embodiment.roles if roles is None else roles)


def _scene_facts(scene: SceneSpec) -> tuple[dict[str, Vec3], dict[str, float], dict[str, Vec3]]:
    extents = {o.name: object_extents(o) for o in scene.objects}
    start_z = {o.name: float(o.pose.position[2]) for o in scene.objects}
    markers = {m.name: m.pose.position for m in scene.markers}
    return extents, start_z, markers


def view_from_signals(
    signals: Mapping[str, Any],
    embodiment: EmbodimentSpec,
    roles: Mapping[str, str] | None,
    world: SceneSpec | BeliefWorld,
    *,
    tips: Mapping[str, Vec3] | None = None,
    start_z: Mapping[str, float] | None = None,
    table_height: float = 0.0,
    contact_threshold: float = 1.0,
) -> WorldView:
    """A view of perceived (or predicted) signals (``world_model.signals`` channels).

    ``roles`` maps hand roles to arms (None: the embodiment's). ``world`` is
    the task's scene, or the belief world: either gives object sizes, marker
    positions and (unless ``start_z`` is given) the objects' declared start
    heights. ``tips`` are the arms' tip positions (m); by default, when
    ``world`` is the belief, the tips of its robot (forward kinematics of the
    joints last synced from the measured state). Contacts are never taken
    from the belief here: the view is of what was sensed.
    """
    if isinstance(world, SceneSpec):
        scene = world
    else:
        scene = world.scene
        if tips is None:
            tips = {a.name: world.physics.tip_pose(a.name).position for a in embodiment.arms}
    extents, z0, markers = _scene_facts(scene)
    positions: dict[str, Vec3] = {}
    visible: dict[str, bool] = {}
    for name in extents:
        vis = bool(signals.get(channel("object_visible", name), False))
        visible[name] = vis
        p = signals.get(channel("object_position", name))
        if vis and p is not None:
            positions[name] = (float(p[0]), float(p[1]), float(p[2]))
    widths: dict[str, float] = {}
    tactile: dict[str, tuple[float, ...]] = {}
    grippers = {g.arm: g for g in embodiment.grippers}
    for arm in grippers:
        w = signals.get(channel("gripper_width", arm))
        if w is not None:
            widths[arm] = float(w)
        t = signals.get(channel("tactile", arm))
        if t is not None:
            tactile[arm] = tuple(float(v) for v in t)
    return WorldView(
        positions=positions, visible=visible, extents=extents,
        start_z=dict(z0 if start_z is None else start_z), markers=markers,
        gripper_width=widths, tactile=tactile, roles=_roles(embodiment, roles),
        grippers=grippers, table_height=table_height, tips=dict(tips) if tips else None,
        contact_threshold=contact_threshold,
    )


def view_from_belief(
    belief: BeliefWorld,
    roles: Mapping[str, str] | None = None,
    *,
    start_z: Mapping[str, float] | None = None,
    contact_threshold: float = 1.0,
) -> WorldView:
    """A view of the belief world: its object poses, gripper sensors, tip poses and contacts."""
    view = view_from_signals(
        belief.signals(), belief.embodiment, roles, belief,
        start_z=start_z, table_height=belief.table_height(), contact_threshold=contact_threshold,
    )
    present = belief.object_names()
    contacts = {n: frozenset(belief.contacts(n)) for n in present}
    return replace(view, contacts=contacts)


# --------------------------------------------------------------------------- evaluation


def _arg(cond: Condition, key: str, default: Any = None) -> Any:
    if key in cond.args:
        return cond.args[key]
    if default is None:
        raise ValueError(
            f"condition {cond.kind}: missing argument '{key}' (args: {dict(cond.args)})")
    return default


def evaluate(cond: Condition, view: WorldView) -> bool:
    """Whether ``cond`` holds in ``view`` (see the module docstring for each leaf).

    Raises ValueError for an unknown kind, a ``not`` without exactly one child,
    or an unknown object, target or hand (the task loader rules these out).
    """
    kind = cond.kind
    if kind == "all":
        return all(evaluate(c, view) for c in cond.children)
    if kind == "any":
        return any(evaluate(c, view) for c in cond.children)
    if kind == "not":
        if len(cond.children) != 1:
            raise ValueError(f"condition not: expected exactly one child, got {len(cond.children)}")
        return not evaluate(cond.children[0], view)
    leaf = _LEAVES.get(kind)
    if leaf is None:
        known = ["all", "any", "not", *_LEAVES]
        raise ValueError(f"unknown condition kind '{kind}'{did_you_mean(str(kind), known)}; "
                         f"known: {', '.join(known)}")
    return leaf(cond, view)


def _holding(cond: Condition, view: WorldView) -> bool:
    name = str(_arg(cond, "object"))
    arm = view.arm_of(str(_arg(cond, "hand", "primary")))
    p = view.position(name)
    g = view.grippers.get(arm)
    if p is None or g is None or arm not in view.gripper_width:
        return False
    fingers = view.tactile.get(arm, ())
    if not fingers or view.touching_fingers(arm) < len(fingers):
        return False
    width = view.gripper_width[arm]
    ex, ey, _ = view.extents[name]
    if width <= g.min_width + view.closed_margin or width > math.hypot(ex, ey) + view.closed_margin:
        return False
    return _near_tip(view, arm, p, name)


def _near_tip(view: WorldView, arm: str, p: np.ndarray, name: str | None = None) -> bool:
    """The arm's tip is within ``holding_distance`` of the object (its box, if ``name``)."""
    if view.tips is None or arm not in view.tips:
        return True
    tip = np.asarray(view.tips[arm], dtype=float)
    half = np.asarray(view.extents[name], dtype=float) / 2.0 if name else np.zeros(3)
    outside = np.maximum(np.abs(tip - p) - half, 0.0)  # distance to the upright box
    return float(np.linalg.norm(outside)) <= view.holding_distance


def _support_top(view: WorldView, target: str) -> tuple[np.ndarray, float] | None:
    """(xy position, top height) of a marker or object target, or None if not visible."""
    if target in view.markers:
        m = np.asarray(view.markers[target], dtype=float)
        return m[:2], view.table_height
    if target in view.extents:
        p = view.position(target)
        if p is None:
            return None
        return p[:2], float(p[2] + view.extents[target][2] / 2.0)
    known = [*view.markers, *view.extents]
    raise ValueError(f"condition at: unknown target '{target}'{did_you_mean(target, known)}; "
                     f"targets: {', '.join(known)}")


def _at(cond: Condition, view: WorldView) -> bool:
    name = str(_arg(cond, "object"))
    target = str(_arg(cond, "target"))
    tol = float(_arg(cond, "tolerance", 0.03))
    p = view.position(name)
    support = _support_top(view, target)
    if p is None or support is None:
        return False
    xy, top = support
    bottom = float(p[2] - view.extents[name][2] / 2.0)
    return bool(np.linalg.norm(p[:2] - xy) <= tol and abs(bottom - top) <= view.rest_tolerance)


def _lifted(cond: Condition, view: WorldView) -> bool:
    name = str(_arg(cond, "object"))
    height = float(_arg(cond, "height", 0.05))
    p = view.position(name)
    if p is None:
        return False
    return float(p[2]) - float(view.start_z[name]) >= height


def _contact(cond: Condition, view: WorldView) -> bool:
    name = str(_arg(cond, "object"))
    other = str(_arg(cond, "with"))
    view._known(name)
    hand_arm = view.roles.get(other)
    if other != TABLE and hand_arm is None:
        view._known(other)
    if view.contacts is not None:
        labels = view.contacts.get(name, frozenset())
        if hand_arm is not None:
            return f"{hand_arm}.finger" in labels or f"{hand_arm}.robot" in labels
        return other in labels
    p = view.position(name)
    if p is None:
        return False
    if other == TABLE:
        bottom = float(p[2] - view.extents[name][2] / 2.0)
        return abs(bottom - view.table_height) <= view.rest_tolerance
    if hand_arm is not None:
        return view.touching_fingers(hand_arm) >= 1 and _near_tip(view, hand_arm, p, name)
    q = view.position(other)
    if q is None:
        return False
    half = (np.asarray(view.extents[name]) + np.asarray(view.extents[other])) / 2.0
    return bool(np.all(np.abs(p - q) <= half + view.rest_tolerance / 2.0))


def _gripper_closed(cond: Condition, view: WorldView) -> bool:
    arm = view.arm_of(str(_arg(cond, "hand", "primary")))
    g = view.grippers.get(arm)
    if g is None or arm not in view.gripper_width:
        return False
    if view.gripper_width[arm] <= g.min_width + view.closed_margin:
        return True
    fingers = view.tactile.get(arm, ())
    return bool(fingers) and view.touching_fingers(arm) == len(fingers)


_LEAVES = {
    "holding": _holding,
    "at": _at,
    "lifted": _lifted,
    "contact": _contact,
    "gripper_closed": _gripper_closed,
}
