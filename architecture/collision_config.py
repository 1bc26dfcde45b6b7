"""The optional ``[collision]`` section of an embodiment: sphere overrides and the margin.

Read into :class:`~architecture.interfaces.CollisionSpec` (see its docstring and
docs/embodiments.md); every problem is reported located, as
``FILE:LINE:COL: collision.<key>: message``::

    [collision]
    margin = 0.01                      # m, clearance planned motion keeps
    ignore_links = ["panda_link0"]     # links without spheres
    [collision.spheres]                # replace a link's generated spheres
    panda_hand = [[0.0, 0.0, 0.04, 0.06]]   # x, y, z, radius (m), link frame

Link names are checked against the model files of the embodiment.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from typing import Any

from forethought.architecture.configcheck import ConfigChecker
from forethought.architecture.interfaces import CollisionSpec
from forethought.architecture.interfaces.errors import did_you_mean

_KEYS = ("margin", "spheres", "ignore_links")


def read_collision(check: ConfigChecker, data: Mapping[str, Any],
                   links: Collection[str] | None) -> CollisionSpec | None:
    """The :class:`CollisionSpec` of ``data['collision']`` (defaults when absent); None on error.

    ``links`` are the link names of the embodiment's model files (None: unknown,
    the names are not checked).
    """
    t = check.table(data, "collision", "")
    if t is None:
        return None
    check.unknown_keys(t, "collision", _KEYS)
    before = len(check.diagnostics)
    d = CollisionSpec()
    margin = check.number(t, "margin", "collision", d.margin, unit="m", ge=0)
    ignore = check.strings(t, "ignore_links", "collision", (), nonempty=False)
    for i, name in enumerate(ignore or ()):
        _known_link(check, f"collision.ignore_links[{i}]", name, links)
    spheres_t = check.table(t, "spheres", "collision")
    spheres: dict[str, tuple[tuple[float, float, float, float], ...]] = {}
    for link, rows in (spheres_t or {}).items():
        path = f"collision.spheres.{link}"
        _known_link(check, path, link, links)
        if not isinstance(rows, list) or not rows:
            check.error(path, "expected a non-empty array of [x, y, z, radius] arrays (m)")
            continue
        out = []
        for i, row in enumerate(rows):
            v = _sphere(check, f"{path}[{i}]", row)
            if v is not None:
                out.append(v)
        spheres[link] = tuple(out)
    if len(check.diagnostics) > before or margin is None or ignore is None or spheres_t is None:
        return None
    return CollisionSpec(margin=margin, spheres=spheres, ignore_links=ignore)


def _sphere(check: ConfigChecker, path: str,
            row: Any) -> tuple[float, float, float, float] | None:
    """One ``[x, y, z, radius]`` (m); reports and returns None when it is not one."""
    ok = (isinstance(row, list) and len(row) == 4
          and all(isinstance(x, int | float) and not isinstance(x, bool) for x in row))
    if not ok:
        check.error(path, f"expected [x, y, z, radius] (4 numbers, m, link frame), got {row!r}")
        return None
    x, y, z, r = (float(v) for v in row)
    if not all(math.isfinite(v) for v in (x, y, z, r)):
        check.error(path, f"must be finite, got {row!r}")
        return None
    if not r > 0.0:
        check.error(path, f"radius must be > 0 m, got {r:g}")
        return None
    return (x, y, z, r)


def _known_link(check: ConfigChecker, path: str, name: str,
                links: Collection[str] | None) -> None:
    if links is not None and name not in links:
        check.error(path, f"no link '{name}' in the model files{did_you_mean(name, links)}")
