"""Lexical values of the task format: numbers, vectors, booleans, names, and rpy angles.

Every parser here takes the attribute text and returns the value or raises
:class:`ValueError` whose message says what was expected; the loader turns
that into a located diagnostic. Numbers are plain decimals (``1``, ``-0.25``,
``1e-3``): no ``inf``, no ``nan``, no ``1_000``, nothing Python's ``float``
accepts beyond XML Schema's lexical form, so the XSD and the loader agree.
"""

from __future__ import annotations

import math
import re

from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.interfaces.geometry import quat_from_rpy

NUMBER_RE = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
INTEGER_RE = re.compile(r"[+-]?[0-9]+")
NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*")

_TRUE = ("true", "1")
_FALSE = ("false", "0")


def parse_number(text: str) -> float:
    """A finite decimal number.

    Parameters
    ----------
    text : str
        The attribute value, surrounding whitespace allowed.

    Returns
    -------
    float
    """
    s = text.strip()
    if not NUMBER_RE.fullmatch(s):
        raise ValueError(f"expected a number such as 0.05, got '{short(text)}'")
    value = float(s)
    if not math.isfinite(value):
        raise ValueError(f"number '{short(text)}' is too large")
    return value


def parse_integer(text: str) -> int:
    """A decimal integer (no sign-less fraction, no underscores)."""
    s = text.strip()
    if not INTEGER_RE.fullmatch(s) or len(s) > 18:
        raise ValueError(f"expected an integer such as 3, got '{short(text)}'")
    return int(s)


def parse_bool(text: str) -> bool:
    """``true``/``false`` (or ``1``/``0``, as in XML Schema's boolean)."""
    s = text.strip()
    if s in _TRUE:
        return True
    if s in _FALSE:
        return False
    raise ValueError(f"expected true or false, got '{short(text)}'")


def parse_vector(text: str, count: int | tuple[int, ...]) -> tuple[float, ...]:
    """Numbers separated by whitespace.

    Parameters
    ----------
    text : str
        For example ``"0.1 0.0 0.025"``.
    count : int or tuple of int
        The allowed numbers of components.

    Returns
    -------
    tuple of float, shape (n,)
    """
    allowed = (count,) if isinstance(count, int) else count
    parts = text.split()
    if len(parts) not in allowed:
        want = " or ".join(str(n) for n in allowed)
        raise ValueError(
            f"expected {want} numbers separated by spaces, got {len(parts)} in '{short(text)}'"
        )
    return tuple(parse_number(p) for p in parts)


def parse_vec3(text: str) -> tuple[float, float, float]:
    """Three numbers ``"x y z"``."""
    v = parse_vector(text, 3)
    return (v[0], v[1], v[2])


def rpy_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion ``(x, y, z, w)``, ``w >= 0``, of URDF's fixed-axis rpy: one implementation,
    :func:`architecture.interfaces.geometry.quat_from_rpy`."""
    return quat_from_rpy((roll, pitch, yaw))


def short(text: str, limit: int = 40) -> str:
    """The value for a message, shortened so that a huge attribute cannot flood the output."""
    text = " ".join(text.split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


class Names:
    """The names a task declares, and the messages for names it does not.

    Objects and markers share one namespace (a ``target`` may be either);
    hand roles are separate.
    """

    def __init__(self, objects: tuple[str, ...], markers: tuple[str, ...],
                 hands: tuple[str, ...]) -> None:
        self.objects = objects
        self.markers = markers
        self.hands = hands

    def object_error(self, name: str) -> str | None:
        """``None`` if ``name`` is a scene object, else the message saying what to do."""
        if name in self.objects:
            return None
        if name in self.markers:
            return f"'{name}' is a marker, not an object; name one of the objects: " + _listing(
                self.objects)
        return (f"unknown object '{short(name)}'{did_you_mean(name, self.objects)}; "
                f"the scene's objects are: {_listing(self.objects)}")

    def marker_error(self, name: str) -> str | None:
        if name in self.markers:
            return None
        if name in self.objects:
            return f"'{name}' is an object, not a marker; name one of the markers: " + _listing(
                self.markers)
        return (f"unknown marker '{short(name)}'{did_you_mean(name, self.markers)}; "
                f"the scene's markers are: {_listing(self.markers)}")

    def target_error(self, name: str) -> str | None:
        if name in self.objects or name in self.markers:
            return None
        both = self.objects + self.markers
        return (f"unknown target '{short(name)}'{did_you_mean(name, both)}: it is neither an "
                f"object ({_listing(self.objects)}) nor a marker ({_listing(self.markers)}) "
                "of the scene")

    def hand_error(self, role: str) -> str | None:
        if role in self.hands or not self.hands:
            return None  # no hands at all: that one mistake is reported where <hands> is
        return (f"unknown hand role '{short(role)}'{did_you_mean(role, self.hands)}; the task "
                f"declares: {_listing(self.hands)}; add <hand role=\"{short(role)}\"/> to <hands> "
                "or use a declared role")


def _listing(names: tuple[str, ...]) -> str:
    return ", ".join(names) if names else "none"
