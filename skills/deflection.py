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
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from forethought.skills.collision import Obstacle, signed_distance

#: A direction whose component along ``fallback`` is below minus this (of its unit
#: length) points against it and is turned round (when no previous direction decides).
AGAINST_FALLBACK = 0.1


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


def sphere_distance(x: np.ndarray, sphere: Sphere) -> tuple[float, np.ndarray]:
    """Distance (m, >= 0; 0 inside) of point ``x`` (3,) from the sphere's surface, and the
    unit direction (3,) from the centre to ``x`` (``x − o_x`` of eq. 15, normalised)."""
    v = x - sphere.center
    r = float(np.sqrt(v @ v))
    if r < 1e-12:
        return 0.0, np.zeros(3)
    return max(r - sphere.radius, 0.0), v / r


def closest_point(x: np.ndarray, ob: Obstacle) -> tuple[np.ndarray, bool]:
    """The point ``o_x`` (3,) m of obstacle ``ob``'s surface closest to ``x`` (3,) m, and
    whether ``x`` is inside (then ``o_x`` is ``x`` itself)."""
    local = ob.rotation.T @ (np.asarray(x, dtype=float) - ob.center)
    if ob.kind == "sphere":
        r = float(np.linalg.norm(local))
        if r <= ob.half[0]:
            return np.asarray(x, dtype=float).copy(), True
        q = local * (ob.half[0] / r)
    elif ob.kind == "box":
        q = np.clip(local, -ob.half, ob.half)
        if np.array_equal(q, local):
            return np.asarray(x, dtype=float).copy(), True
    else:  # cylinder, axis along local z
        rho = float(np.hypot(local[0], local[1]))
        z = min(max(float(local[2]), -ob.half[2]), ob.half[2])
        if rho <= ob.half[0] and z == local[2]:
            return np.asarray(x, dtype=float).copy(), True
        k = min(1.0, ob.half[0] / rho) if rho > 0.0 else 0.0
        q = np.array([local[0] * k, local[1] * k, z])
    return ob.center + ob.rotation @ q, False


def obstacle_distance(x: np.ndarray, ob: Sphere | Obstacle) -> tuple[float, np.ndarray]:
    """Distance (m, >= 0; 0 inside) of ``x`` (3,) from ``ob``'s surface, and the unit
    direction (3,) of ``x − o_x`` (from the centre for a :class:`Sphere`, or when inside)."""
    if isinstance(ob, Sphere):
        return sphere_distance(x, ob)
    o, inside = closest_point(x, ob)
    v = (x - ob.center) if inside else (x - o)
    n = float(np.sqrt(v @ v))
    d = 0.0 if inside else n
    return d, (v / n if n > 1e-12 else np.zeros(3))


def blend_factor(d_obs: float, d_min: float, d_max: float) -> float:
    """``β`` of seed 004 eq. 16, clipped to [0, 1]: 0 at ``d_min`` and closer, 1 at ``d_max``."""
    return min(max((d_obs - d_min) / (d_max - d_min), 0.0), 1.0)


def quintic(s: float) -> float:
    """``χ`` of seed 004 eq. 18: ``10 s³ − 15 s⁴ + 6 s⁵`` on [0, 1] (0 below, 1 above)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def deflection_direction(
    away: np.ndarray, step: np.ndarray, previous: np.ndarray | None, fallback: np.ndarray,
) -> np.ndarray:
    """Unit direction of seed 004 eq. 18: ``away × step`` normalised (3,).

    ``away`` (3,) points from the obstacle to the nominal position, ``step`` (3,) is
    the nominal path's last step (m). When the cross product is (nearly) zero, the
    ``previous`` direction is kept; without one, ``fallback``'s component
    perpendicular to ``step`` (zeros when that is degenerate too, or nothing moves).
    """
    ax, ay, az = away.tolist()
    sx, sy, sz = step.tolist()
    c = np.array([ay * sz - az * sy, az * sx - ax * sz, ax * sy - ay * sx])
    norm = float(np.sqrt(c @ c))
    scale = float(np.sqrt((away @ away) * (step @ step)))
    if scale > 0.0 and norm > 1e-3 * scale:
        c /= norm
        # Either sign adds the same distance: continue the previous side, else not
        # against the fallback (over an obstacle beside the path, not into the table).
        if previous is not None:
            return -c if float(c @ previous) < 0.0 else c
        fn = float(np.sqrt(fallback @ fallback))
        return -c if fn > 0.0 and float(c @ fallback) < -AGAINST_FALLBACK * fn else c
    if previous is not None:
        return previous
    s2 = float(step @ step)
    f = fallback - (fallback @ step) / s2 * step if s2 > 0.0 else fallback
    fn = float(np.sqrt(f @ f))
    return f / fn if fn > 1e-9 else np.zeros(3)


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


def rate_limited_goal(p_i: np.ndarray, p_d: np.ndarray, max_step: float) -> np.ndarray:
    """Seed 004 eq. 19: ``p_i`` (3,) moved toward ``p_d`` (3,) by at most ``max_step`` m."""
    gap = p_d - p_i
    dist = float(np.sqrt(gap @ gap))
    if dist <= max_step:
        return p_d.copy()
    return p_i + gap * (max_step / dist)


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
        self._direction: np.ndarray | None = None
        self._goal: np.ndarray | None = None
        self.d_obs = float("inf")

    def add(self, obstacle: Sphere | Obstacle) -> None:
        """Add an obstacle (for example one just perceived)."""
        self.obstacles.append(obstacle)

    def reset(self, p: np.ndarray) -> None:
        """Start at position ``p`` (3,) m: the goal is ``p``, no direction remembered."""
        self._goal = np.asarray(p, dtype=float).copy()
        self._direction = None

    def deflection(self, p: np.ndarray, p_n: np.ndarray, p_n_prev: np.ndarray) -> np.ndarray:
        """Deflection ``d`` (3,) m of eq. 15-18 for actual ``p``, nominal ``p_n`` and its last one.

        The nearest obstacle (eq. 15 over all of them) decides; ``self.d_obs`` keeps
        its distance. Zero when nothing is within ``d_max``.
        """
        best = float("inf")
        away = np.zeros(3)
        for ob in self.obstacles:
            d_n, a_n = obstacle_distance(p_n, ob)
            d_p, _ = obstacle_distance(p, ob)
            d = min(d_n, d_p)
            if d < best:
                best, away = d, a_n
        self.d_obs = best
        if best >= self.d_max:
            self._direction = None
            return np.zeros(3)
        step = p_n - p_n_prev
        if not step.any():  # the path stands still: nothing to deflect (module docstring)
            return np.zeros(3)
        direction = deflection_direction(away, step, self._direction, self.fallback)
        if direction.any():
            self._direction = direction
        assert self.amplitude is not None
        obstacle = obstacle_deflection(best, direction, self.d_max, self.amplitude)
        return blended_deflection(np.zeros(3), obstacle, best, self.d_min, self.d_max)

    @property
    def current_goal(self) -> np.ndarray | None:
        """The instantaneous goal ``p_i`` (3,) m of the last :meth:`goal` (None before)."""
        return self._goal

    def goal(self, p: np.ndarray, p_n: np.ndarray, p_n_prev: np.ndarray,
             dt: float) -> np.ndarray:
        """The instantaneous goal ``p_i`` (3,) m after one period ``dt`` s (eq. 19)."""
        if self._goal is None:
            self.reset(p_n_prev)
        assert self._goal is not None
        p_d = p_n + self.deflection(p, p_n, p_n_prev)
        self._goal = rate_limited_goal(self._goal, p_d, self.max_speed * dt)
        return self._goal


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
