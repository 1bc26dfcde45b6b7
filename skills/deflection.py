"""Reactive deflection of a reference path around obstacles (seed 004 §II-D.3-4, eq. 15-19).

Seed 004 (004_21fd4cf6308f1d5e.txt) deflects the nominal position ``p_n(t)`` of
a cooperative transport around obstacles it did not plan for:

* eq. 15: ``d_obs = min(|p − o_p|, |p_n − o_{p_n}|)``, the distance of the actual
  and the nominal position from the obstacle (``o_x``: the obstacle's surface
  point closest to ``x``);
* eq. 16: the blend ``β = max((d_obs − d_min)/(d_max − d_min), 0)``;
* eq. 17: ``d = β d_t + (1 − β) d_obs``, the convex blend of the task deflection
  ``d_t`` (seed 004 eq. 10-14, the demonstration-variance terms; zero here, as
  Forethought has no movement-primitive covariance) and the obstacle deflection;
* eq. 18: ``d_obs = (n × ṁ)/|n × ṁ| χ`` with ``n = p_n − o_{p_n}``, the path's
  step ``ṁ = p_n(t) − p_n(t − T)`` and the quintic ``χ = 10 s³ − 15 s⁴ + 6 s⁵``,
  ``s = 1 − d_obs/d_max``;
* eq. 19: the instantaneous goal ``p_i`` moves toward ``p_d = p_n + d`` at a
  bounded speed.

Where the equations as printed leave something open, the choices here:

* ``β`` is clipped to [0, 1] and ``χ`` is 0 beyond ``d_max`` (as printed,
  ``β > 1`` past ``d_max`` would extrapolate the blend).
* Eq. 18's unit vector times the unitless ``χ`` has no length scale; here it is
  multiplied by ``amplitude`` (m, default ``d_max``: a deflection as large as the
  sensing range when touching).
* The direction ``n × ṁ`` is perpendicular to both the way to the obstacle and
  the motion: the point is pushed sideways, tangentially to the obstacle, which
  adds to its distance (``|n + d|² = |n|² + |d|²``). For a sphere, ``n`` is taken
  from the centre (same direction as from the surface point outside, and it
  does not flip sign if the nominal path passes inside). When the path heads
  straight at the obstacle, ``n × ṁ`` vanishes; then the previous direction is
  kept, and without one the component of ``fallback`` (default world up: over
  the obstacle) perpendicular to the motion is used.
* The sign of ``n × ṁ`` depends only on which side of the motion the obstacle
  lies: beside a horizontal path on its right it points down, into the table.
  Both signs add the same distance, so the one kept is the one that continues
  the previous direction, and without one the one that does not point clearly
  against ``fallback`` (more than :data:`AGAINST_FALLBACK` of its length): a
  point passing an obstacle beside it goes over it, never under.
* Obstacles are spheres (:class:`Sphere`) or the skills' collision shapes
  (:class:`skills.collision.Obstacle`: box, cylinder, sphere at a pose); for
  those, ``o_x`` is the exact closest surface point (:func:`closest_point`)
  and ``n = x − o_x``, from the centre when ``x`` is inside.
* Eq. 18 needs the path's motion: where the nominal path stands still (before
  it starts, after it ends: ``ṁ = 0``) there is nothing to deflect and ``d = 0``,
  so the goal of eq. 19 comes back to the path's end at the bounded speed.

The functions are pure; :class:`Deflector` keeps the one piece of state (the
last direction) and the rate-limited goal of eq. 19.

Speed. :meth:`Deflector.goal` runs once per control period inside the
cooperative controller's step. Its arithmetic is on 3-vectors, where a numpy
call (about 1 us here) costs twenty times the multiplication it does, so the
geometry is written once, in plain floats (the ``_..._f`` functions: closest
point, distance, direction, goal), and the array functions below are thin
wrappers of those; the deflector turns each obstacle into floats once, when it
first sees it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from forethought.skills.collision import Obstacle, signed_distance
from forethought.skills.pose_path import minimum_jerk_scalar

#: A direction whose component along ``fallback`` is below minus this (of its unit
#: length) points against it and is turned round (when no previous direction decides).
AGAINST_FALLBACK = 0.1

Vec = tuple[float, float, float]
_ZERO: Vec = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Sphere:
    """A spherical obstacle: ``center`` (3,) m in the world, ``radius`` m (0 for a point)."""

    center: np.ndarray
    radius: float = 0.0

    def __post_init__(self) -> None:
        c = np.asarray(self.center, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"Sphere.center: expected 3 finite numbers, got {self.center!r}")
        if not self.radius >= 0.0:
            raise ValueError(f"Sphere.radius: expected >= 0 m, got {self.radius}")
        object.__setattr__(self, "center", c)


class _Shape:
    """An obstacle in plain floats: kind, centre (m), rotation rows, half sizes (m)."""

    __slots__ = ("center", "half", "kind", "rot", "source")

    def __init__(self, ob: Sphere | Obstacle) -> None:
        self.source = ob
        x, y, z = np.asarray(ob.center, dtype=float).tolist()
        self.center: Vec = (x, y, z)
        if isinstance(ob, Sphere):
            self.kind = "ball"  # distances from the centre (module docstring)
            self.half: Vec = (float(ob.radius),) * 3
            self.rot: tuple[Vec, Vec, Vec] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        else:
            self.kind = ob.kind
            hx, hy, hz = np.asarray(ob.half, dtype=float).tolist()
            self.half = (hx, hy, hz)
            (a, b, c), (d, e, f), (g, h, i) = np.asarray(ob.rotation, dtype=float).tolist()
            self.rot = ((a, b, c), (d, e, f), (g, h, i))


def _closest_f(x: Vec, sh: _Shape) -> tuple[Vec, bool]:
    """:func:`closest_point` in floats, for a shape of kind box, cylinder or sphere."""
    cx, cy, cz = sh.center
    dx, dy, dz = x[0] - cx, x[1] - cy, x[2] - cz
    (a, b, c), (d, e, f), (g, h, i) = sh.rot
    # local = R^T (x - c)
    lx, ly, lz = a * dx + d * dy + g * dz, b * dx + e * dy + h * dz, c * dx + f * dy + i * dz
    hx, hy, hz = sh.half
    if sh.kind == "box":
        qx, qy, qz = (min(max(lx, -hx), hx), min(max(ly, -hy), hy), min(max(lz, -hz), hz))
        if qx == lx and qy == ly and qz == lz:
            return x, True
    elif sh.kind == "cylinder":  # axis along local z
        rho = math.hypot(lx, ly)
        qz = min(max(lz, -hz), hz)
        if rho <= hx and qz == lz:
            return x, True
        k = min(1.0, hx / rho) if rho > 0.0 else 0.0
        qx, qy = lx * k, ly * k
    else:  # sphere
        r = math.sqrt(lx * lx + ly * ly + lz * lz)
        if r <= hx:
            return x, True
        k = hx / r
        qx, qy, qz = lx * k, ly * k, lz * k
    return ((cx + a * qx + b * qy + c * qz, cy + d * qx + e * qy + f * qz,
             cz + g * qx + h * qy + i * qz), False)


def _distance_f(x: Vec, sh: _Shape) -> tuple[float, Vec]:
    """:func:`obstacle_distance` in floats."""
    cx, cy, cz = sh.center
    if sh.kind == "ball":
        vx, vy, vz = x[0] - cx, x[1] - cy, x[2] - cz
        r = math.sqrt(vx * vx + vy * vy + vz * vz)
        if r < 1e-12:
            return 0.0, _ZERO
        return max(r - sh.half[0], 0.0), (vx / r, vy / r, vz / r)
    (ox, oy, oz), inside = _closest_f(x, sh)
    if inside:
        vx, vy, vz = x[0] - cx, x[1] - cy, x[2] - cz
    else:
        vx, vy, vz = x[0] - ox, x[1] - oy, x[2] - oz
    n = math.sqrt(vx * vx + vy * vy + vz * vz)
    return (0.0 if inside else n), ((vx / n, vy / n, vz / n) if n > 1e-12 else _ZERO)


def _vec(x: np.ndarray | Sequence[float]) -> Vec:
    a, b, c = np.asarray(x, dtype=float).tolist()
    return (a, b, c)


def sphere_distance(x: np.ndarray, sphere: Sphere) -> tuple[float, np.ndarray]:
    """Distance (m, >= 0; 0 inside) of point ``x`` (3,) from the sphere's surface, and the
    unit direction (3,) from the centre to ``x`` (``x − o_x`` of eq. 15, normalised)."""
    d, away = _distance_f(_vec(x), _Shape(sphere))
    return d, np.array(away)


def closest_point(x: np.ndarray, ob: Obstacle) -> tuple[np.ndarray, bool]:
    """The point ``o_x`` (3,) m of obstacle ``ob``'s surface closest to ``x`` (3,) m, and
    whether ``x`` is inside (then ``o_x`` is ``x`` itself)."""
    o, inside = _closest_f(_vec(x), _Shape(ob))
    return np.array(o), inside


def obstacle_distance(x: np.ndarray, ob: Sphere | Obstacle) -> tuple[float, np.ndarray]:
    """Distance (m, >= 0; 0 inside) of ``x`` (3,) from ``ob``'s surface, and the unit
    direction (3,) of ``x − o_x`` (from the centre for a :class:`Sphere`, or when inside)."""
    d, away = _distance_f(_vec(x), _Shape(ob))
    return d, np.array(away)


def blend_factor(d_obs: float, d_min: float, d_max: float) -> float:
    """``β`` of seed 004 eq. 16, clipped to [0, 1]: 0 at ``d_min`` and closer, 1 at ``d_max``."""
    return min(max((d_obs - d_min) / (d_max - d_min), 0.0), 1.0)


def quintic(s: float) -> float:
    """``χ`` of seed 004 eq. 18: ``10 s³ − 15 s⁴ + 6 s⁵`` on [0, 1] (0 below, 1 above).

    The same quintic as the minimum-jerk profile (seed 000 eq. 4,
    :func:`skills.pose_path.minimum_jerk_scalar`)."""
    return minimum_jerk_scalar(s)[0]


def _direction_f(away: Vec, step: Vec, previous: Vec | None, fallback: Vec) -> Vec:
    """:func:`deflection_direction` in floats."""
    ax, ay, az = away
    sx, sy, sz = step
    cx, cy, cz = ay * sz - az * sy, az * sx - ax * sz, ax * sy - ay * sx
    norm = math.sqrt(cx * cx + cy * cy + cz * cz)
    s2 = sx * sx + sy * sy + sz * sz
    scale = math.sqrt((ax * ax + ay * ay + az * az) * s2)
    fx, fy, fz = fallback
    if scale > 0.0 and norm > 1e-3 * scale:
        cx, cy, cz = cx / norm, cy / norm, cz / norm
        # Either sign adds the same distance: continue the previous side, else not
        # against the fallback (over an obstacle beside the path, not into the table).
        if previous is not None:
            px, py, pz = previous
            flip = cx * px + cy * py + cz * pz < 0.0
        else:
            fn = math.sqrt(fx * fx + fy * fy + fz * fz)
            flip = fn > 0.0 and cx * fx + cy * fy + cz * fz < -AGAINST_FALLBACK * fn
        return (-cx, -cy, -cz) if flip else (cx, cy, cz)
    if previous is not None:
        return previous
    if s2 > 0.0:
        k = (fx * sx + fy * sy + fz * sz) / s2
        fx, fy, fz = fx - k * sx, fy - k * sy, fz - k * sz
    fn = math.sqrt(fx * fx + fy * fy + fz * fz)
    return (fx / fn, fy / fn, fz / fn) if fn > 1e-9 else _ZERO


def deflection_direction(
    away: np.ndarray, step: np.ndarray, previous: np.ndarray | None, fallback: np.ndarray,
) -> np.ndarray:
    """Unit direction of seed 004 eq. 18: ``away × step`` normalised (3,).

    ``away`` (3,) points from the obstacle to the nominal position, ``step`` (3,) is
    the nominal path's last step (m). When the cross product is (nearly) zero, the
    ``previous`` direction is kept; without one, ``fallback``'s component
    perpendicular to ``step`` (zeros when that is degenerate too, or nothing moves).
    """
    return np.array(_direction_f(_vec(away), _vec(step),
                                 None if previous is None else _vec(previous), _vec(fallback)))


def obstacle_deflection(
    d_obs: float, direction: np.ndarray, d_max: float, amplitude: float,
) -> np.ndarray:
    """Obstacle deflection (3,) m of seed 004 eq. 18: ``direction χ(1 − d_obs/d_max) amplitude``."""
    return direction * (quintic(1.0 - d_obs / d_max) * amplitude)


def blended_deflection(
    task: np.ndarray, obstacle: np.ndarray, d_obs: float, d_min: float, d_max: float,
) -> np.ndarray:
    """``d = β d_t + (1 − β) d_obs`` (3,) m, seed 004 eq. 16-17."""
    beta = blend_factor(d_obs, d_min, d_max)
    return beta * task + (1.0 - beta) * obstacle


def _toward_f(p_i: Vec, p_d: Vec, max_step: float) -> Vec:
    """:func:`rate_limited_goal` in floats."""
    gx, gy, gz = p_d[0] - p_i[0], p_d[1] - p_i[1], p_d[2] - p_i[2]
    dist = math.sqrt(gx * gx + gy * gy + gz * gz)
    if dist <= max_step:
        return p_d
    k = max_step / dist
    return (p_i[0] + gx * k, p_i[1] + gy * k, p_i[2] + gz * k)


def rate_limited_goal(p_i: np.ndarray, p_d: np.ndarray, max_step: float) -> np.ndarray:
    """Seed 004 eq. 19: ``p_i`` (3,) moved toward ``p_d`` (3,) by at most ``max_step`` m."""
    return np.array(_toward_f(_vec(p_i), _vec(p_d), max_step))


@dataclass
class Deflector:
    """Eq. 15-19 over time for one controlled point and a set of sphere obstacles.

    Parameters
    ----------
    d_min, d_max : float, m
        Distances of full replacement by and onset of the obstacle deflection
        (seed 004 uses 0.2 and 0.4).
    max_speed : float, m/s
        Bound on the speed of the instantaneous goal (eq. 19; seed 004's ``v_max`` is 0.1).
    amplitude : float, m, optional
        Length scale of eq. 18; default ``d_max``.
    fallback : (3,) ndarray
        Preferred side when the path heads straight at an obstacle (default up).
    obstacles : list of Sphere or skills.collision.Obstacle
        What is known now; :meth:`add` appends one perceived during the motion.
    """

    d_min: float
    d_max: float
    max_speed: float
    amplitude: float | None = None
    fallback: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    obstacles: list[Sphere | Obstacle] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not 0.0 <= self.d_min < self.d_max:
            raise ValueError(f"Deflector: expected 0 <= d_min < d_max, got d_min={self.d_min}, "
                             f"d_max={self.d_max}")
        if not self.max_speed > 0.0:
            raise ValueError(f"Deflector.max_speed: expected > 0 m/s, got {self.max_speed}")
        if self.amplitude is None:
            self.amplitude = self.d_max
        self.fallback = np.asarray(self.fallback, dtype=float)
        self._fallback = _vec(self.fallback)
        self._direction: Vec | None = None
        self._goal: Vec | None = None
        self._shapes: list[_Shape] = []  # self.obstacles in floats (_shapes_now)
        self.d_obs = float("inf")

    def add(self, obstacle: Sphere | Obstacle) -> None:
        """Add an obstacle (for example one just perceived)."""
        self.obstacles.append(obstacle)

    def reset(self, p: np.ndarray) -> None:
        """Start at position ``p`` (3,) m: the goal is ``p``, no direction remembered."""
        self._goal = _vec(p)
        self._direction = None

    def _shapes_now(self) -> list[_Shape]:
        """The obstacles in floats, converted once each (``obstacles`` is a public list)."""
        shapes, obs = self._shapes, self.obstacles
        if len(shapes) != len(obs) or any(sh.source is not ob
                                          for sh, ob in zip(shapes, obs, strict=True)):
            shapes[:] = [sh if sh.source is ob else _Shape(ob)
                         for sh, ob in zip(shapes, obs, strict=False)]
            shapes.extend(_Shape(ob) for ob in obs[len(shapes):])
        return shapes

    def deflection_f(self, p: Vec, p_n: Vec, p_n_prev: Vec) -> Vec:
        """:meth:`deflection` on 3-tuples of floats (m)."""
        best = float("inf")
        away = _ZERO
        for sh in self._shapes_now():
            d_n, a_n = _distance_f(p_n, sh)
            d_p, _ = _distance_f(p, sh)
            d = d_n if d_n < d_p else d_p
            if d < best:
                best, away = d, a_n
        self.d_obs = best
        if best >= self.d_max:
            self._direction = None
            return _ZERO
        step = (p_n[0] - p_n_prev[0], p_n[1] - p_n_prev[1], p_n[2] - p_n_prev[2])
        if step == _ZERO:  # the path stands still: nothing to deflect (module docstring)
            return _ZERO
        direction = _direction_f(away, step, self._direction, self._fallback)
        if direction != _ZERO:
            self._direction = direction
        assert self.amplitude is not None
        # eq. 16-18 with the task deflection d_t = 0: d = (1 - beta) chi amplitude direction
        k = ((1.0 - blend_factor(best, self.d_min, self.d_max))
             * quintic(1.0 - best / self.d_max) * self.amplitude)
        return (direction[0] * k, direction[1] * k, direction[2] * k)

    def deflection(self, p: np.ndarray, p_n: np.ndarray, p_n_prev: np.ndarray) -> np.ndarray:
        """Deflection ``d`` (3,) m of eq. 15-18 for actual ``p``, nominal ``p_n`` and its last one.

        The nearest obstacle (eq. 15 over all of them) decides; ``self.d_obs`` keeps
        its distance. Zero when nothing is within ``d_max``.
        """
        return np.array(self.deflection_f(_vec(p), _vec(p_n), _vec(p_n_prev)))

    @property
    def current_goal(self) -> np.ndarray | None:
        """The instantaneous goal ``p_i`` (3,) m of the last :meth:`goal` (None before)."""
        return None if self._goal is None else np.array(self._goal)

    def goal_f(self, p: Vec, p_n: Vec, p_n_prev: Vec, dt: float) -> Vec:
        """:meth:`goal` on 3-tuples of floats (m): the controller's per-period call."""
        if self._goal is None:
            self._goal = p_n_prev
            self._direction = None
        dx, dy, dz = self.deflection_f(p, p_n, p_n_prev)
        self._goal = _toward_f(self._goal, (p_n[0] + dx, p_n[1] + dy, p_n[2] + dz),
                               self.max_speed * dt)
        return self._goal

    def goal(self, p: np.ndarray, p_n: np.ndarray, p_n_prev: np.ndarray,
             dt: float) -> np.ndarray:
        """The instantaneous goal ``p_i`` (3,) m after one period ``dt`` s (eq. 19)."""
        return np.array(self.goal_f(_vec(p), _vec(p_n), _vec(p_n_prev), dt))


def min_clearance(points: np.ndarray, obstacles: Sequence[Sphere | Obstacle]) -> float:
    """Smallest distance (m) of any of ``points`` (k, 3) from any obstacle's surface
    (negative inside a sphere or a collision shape)."""
    best = float("inf")
    pts = np.atleast_2d(points)
    for ob in obstacles:
        if isinstance(ob, Sphere):
            d = np.linalg.norm(pts - ob.center, axis=1) - ob.radius
        else:
            d = signed_distance(pts, np.zeros(len(pts)), ob)
        best = min(best, float(d.min()))
    return best
