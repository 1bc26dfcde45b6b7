"""The ``<hands>`` and ``<scene>`` of a task -> hand roles and a :class:`SceneSpec`.

Shapes and sizes (m): box ``size="x y z"`` (full extents), cylinder
``size="radius height"``, sphere ``size="radius"``. Poses are ``position="x y z"``
(m, world frame: origin at the centre of the table top, z up) and
``rpy="roll pitch yaw"`` (rad, fixed axes, applied x then y then z), stored as
an ``(x, y, z, w)`` quaternion. Objects and markers share one namespace, since
a ``target`` parameter may name either; ``table`` is reserved.
"""

from __future__ import annotations

from typing import Any

from forethought.architecture.interfaces import MarkerSpec, ObjectSpec, Pose, SceneSpec
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.taskformat.conditions import TABLE, child_elements
from forethought.architecture.taskformat.safe_xml import Reporter, SafeDocument
from forethought.architecture.taskformat.values import (
    NAME_RE,
    Names,
    parse_number,
    parse_vec3,
    parse_vector,
    rpy_to_quaternion,
    short,
)

DEFAULT_FRICTION = 1.0
DEFAULT_OBJECT_COLOR = (0.8, 0.2, 0.2, 1.0)
DEFAULT_MARKER_COLOR = (0.1, 0.7, 0.2, 1.0)
DEFAULT_MARKER_SIZE = (0.08, 0.08)  # m
SIZE_COUNTS = {"box": 3, "cylinder": 2, "sphere": 1}
SIZE_WORDS = {"box": '"x y z" (full extents)', "cylinder": '"radius height"',
              "sphere": '"radius"'}

FAILED: Any = object()  # an attribute that could not be read (already reported)


class Reader:
    """Reads elements of one document, reporting problems at their start tags."""

    def __init__(self, doc: SafeDocument, reporter: Reporter) -> None:
        self.doc = doc
        self.reporter = reporter

    def error(self, element: Any, message: str, covered: bool = False) -> None:
        self.reporter.add(self.doc.loc(element), message, covered)

    def attr(self, element: Any, name: str, parse: Any = None, default: Any = FAILED) -> Any:
        """Attribute ``name`` parsed by ``parse``; ``default`` if absent (and optional).

        Returns :data:`FAILED` after reporting a problem. Missing required
        attributes and lexical errors are covered by the XSD.
        """
        text = element.get(name)
        if text is None:
            if default is FAILED:
                self.error(element, f"<{element.tag}> needs the attribute '{name}'", True)
            return default
        if parse is None:
            return text
        try:
            return parse(text)
        except ValueError as e:
            self.error(element, f"<{element.tag}> attribute '{name}': {e}", True)
            return FAILED


class SceneReader(Reader):
    """Hand roles and scene of a task."""

    def hands(self, root: Any) -> tuple[str, ...]:
        """The declared roles; none if one is invalid, so that uses are not blamed too."""
        roles: dict[str, Any] = {}
        self.any_hands: tuple[str, ...] = ()  # roles declared arm="any"
        invalid = False
        for hands in (c for c in child_elements(root) if c.tag == "hands"):
            for h in child_elements(hands):
                role = h.get("role")
                if h.tag != "hand":
                    continue  # the schema reports it
                if role is None or not NAME_RE.fullmatch(role):
                    invalid = True  # reported by the schema
                    continue
                if role in roles:
                    self.error(h, f"hand role '{role}' is declared twice (first at line "
                               f"{self.doc.loc(roles[role]).line}); remove one")
                else:
                    roles[role] = h
        if invalid:
            return ()
        self.any_hands = tuple(r for r, h in roles.items() if h.get("arm") == "any")
        return tuple(roles)

    def scene(self, root: Any) -> tuple[SceneSpec, Names]:
        """The scene, and the names it declares (also of entries with mistakes)."""
        objects: list[ObjectSpec] = []
        markers: list[MarkerSpec] = []
        first: dict[str, Any] = {}
        for scene in (c for c in child_elements(root) if c.tag == "scene"):
            for el in child_elements(scene):
                if el.tag not in ("object", "marker"):
                    continue  # the schema reports it
                name = el.get("name")
                if name is not None:
                    if name == TABLE:
                        self.error(el, f"the name '{TABLE}' is reserved for the table top "
                                   "(<contact with=\"table\"/>); choose another name")
                    elif name in first:
                        self.error(el, f"duplicate scene name '{name}' (first at line "
                                   f"{self.doc.loc(first[name]).line}); objects and markers "
                                   "share one namespace (a target may be either): rename one")
                        continue
                    first[name] = el
                if el.tag == "object":
                    obj = self.object(el)
                    if obj is not None:
                        objects.append(obj)
                else:
                    marker = self.marker(el)
                    if marker is not None:
                        markers.append(marker)
        names = Names(tuple(n for n, e in first.items() if e.tag == "object"),
                      tuple(n for n, e in first.items() if e.tag == "marker"), ())
        return SceneSpec(tuple(objects), tuple(markers)), names

    def pose(self, el: Any) -> Pose | None:
        position = self.attr(el, "position", parse_vec3)
        rpy = self.attr(el, "rpy", parse_vec3, default=(0.0, 0.0, 0.0))
        if position is FAILED or rpy is FAILED:
            return None
        return Pose(position, rpy_to_quaternion(*rpy))

    def color(self, el: Any, default: tuple[float, float, float, float]) -> Any:
        rgba = self.attr(el, "color", lambda t: parse_vector(t, 4), default=default)
        if rgba is not FAILED and not all(0.0 <= c <= 1.0 for c in rgba):
            self.error(el, f"<{el.tag}> attribute 'color': each of r g b a must be in [0, 1], "
                       f"got {' '.join(f'{c:g}' for c in rgba)}")
            return FAILED
        return rgba

    def object(self, el: Any) -> ObjectSpec | None:
        name = self.attr(el, "name")
        shape = self.attr(el, "shape")
        size = self.attr(el, "size", lambda t: parse_vector(t, (1, 2, 3)))
        mass = self.attr(el, "mass", parse_number)
        friction = self.attr(el, "friction", parse_number, default=DEFAULT_FRICTION)
        pose = self.pose(el)
        color = self.color(el, DEFAULT_OBJECT_COLOR)
        ok = FAILED not in (name, shape, size, mass, friction, color) and pose is not None
        if shape is not FAILED and shape not in SIZE_COUNTS:
            self.error(el, f"<object> attribute 'shape': '{short(shape)}' is not a shape"
                       f"{did_you_mean(shape, SIZE_COUNTS)}; use box, cylinder or sphere", True)
            ok = False
        elif shape is not FAILED and size is not FAILED:
            if len(size) != SIZE_COUNTS[shape]:
                self.error(el, f"<object name='{short(str(name))}'>: the size of a {shape} is "
                           f"{SIZE_WORDS[shape]} in m: {SIZE_COUNTS[shape]} number(s), got "
                           f"{len(size)}")
                ok = False
            elif min(size) <= 0.0:
                self.error(el, f"<object name='{short(str(name))}'>: every size must be "
                           "positive (m)")
                ok = False
        if mass is not FAILED and mass <= 0.0:
            self.error(el, "<object> attribute 'mass' must be positive (kg)", True)
            ok = False
        if friction is not FAILED and friction < 0.0:
            self.error(el, "<object> attribute 'friction' must be at least 0", True)
            ok = False
        if not ok or pose is None:
            return None
        return ObjectSpec(name, shape, size, mass, friction, pose, color)

    def marker(self, el: Any) -> MarkerSpec | None:
        name = self.attr(el, "name")
        size = self.attr(el, "size", lambda t: parse_vector(t, 2), default=DEFAULT_MARKER_SIZE)
        pose = self.pose(el)
        color = self.color(el, DEFAULT_MARKER_COLOR)
        if size is not FAILED and min(size) <= 0.0:
            self.error(el, f"<marker name='{short(str(name))}'>: both sizes must be positive (m)")
            size = FAILED
        if FAILED in (name, size, color) or pose is None:
            return None
        return MarkerSpec(name, pose, (size[0], size[1]), color)
