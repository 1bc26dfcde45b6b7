"""Clearance of a carried object and the arms from obstacles: spheres that contain them.

The two-hand carrying skills (:mod:`skills.library.bimanual_transport`) record the
least distance between the obstacles they know and what moves: the arms, as the
spheres of :func:`skills.collision.arm_spheres` (seed 000 §2.3: arms as spheres),
and the carried object, as spheres fitted to its believed shape here. Every sphere
contains its link or the object, so the distance is a lower bound of the true one.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from forethought.skills.collision import Obstacle, fit_spheres, signed_distance

#: Points per side of the grid on a box's faces the object's spheres are fitted to, at
#: least; and their largest spacing, m.
GRID = 5
SPACING = 0.01


def object_spheres(shape: str, size: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Spheres that contain an object, in its own frame: centres (k, 3) m and radii (k,) m.

    Sizes as ``ObjectSpec.size``. Fitted (:func:`skills.collision.fit_spheres`) to
    points on the object's surface: a box's faces on a grid (at least ``GRID`` points
    a side, at most ``SPACING`` apart), a cylinder's rims at heights as far apart, a
    sphere's six extremes.
    """
    if shape == "box":
        h = 0.5 * np.asarray(size[:3], dtype=float)
        # At least every SPACING along each side: no slice of fit_spheres falls between points.
        axes = [np.linspace(-1.0, 1.0, max(GRID, int(np.ceil(2 * e / SPACING)) + 1)) for e in h]
        cube = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        pts = cube[np.abs(cube).max(axis=1) == 1.0] * h
    elif shape == "cylinder":
        r, half = float(size[0]), 0.5 * float(size[1])
        a = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
        pts = np.vstack([np.column_stack([ring, np.full(16, z)])
                         for z in np.linspace(-half, half, max(
                             GRID, int(np.ceil(2 * half / SPACING)) + 1))])
    elif shape == "sphere":
        r = float(size[0])
        pts = np.vstack([np.eye(3) * r, -np.eye(3) * r])
    else:
        raise ValueError(f"object_spheres: shape: expected box, cylinder or sphere, got "
                         f"{shape!r}")
    fitted = fit_spheres(pts)
    return (np.array([c for c, _ in fitted], dtype=float).reshape(-1, 3),
            np.array([r for _, r in fitted], dtype=float))


def least_clearance(centers: np.ndarray, radii: np.ndarray,
                    obstacles: Mapping[str, Obstacle]) -> tuple[float, str]:
    """Least distance (m; negative: overlap) of spheres ``centers`` (k, 3) m, ``radii`` (k,) m
    from any of ``obstacles`` (name -> shape), and the name of the nearest ('' if none)."""
    best, name = float("inf"), ""
    for n, ob in obstacles.items():
        d = float(np.min(signed_distance(centers, radii, ob)))
        if d < best:
            best, name = d, n
    return best, name
