"""The absolute-pose reference of a cooperative transport: a pose on a minimum-jerk path.

Seed 000 (000_6e7853b1a6163d39.txt, eq. 4) gives the direct movement
``θ(τ) = θ_0 + (θ_f − θ_0) s(τ)`` with the minimum-jerk profile
``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵``, ``τ = t / T``. :class:`PosePath` moves a position
on a straight line and a rotation about one fixed axis with that profile; the
cooperative controller (:mod:`skills.cooperative_control`) samples it once per
control period, so :meth:`PosePath.sample` is on the controller's hot path.

Speed. The arguments are checked once, at construction; the rotation path's
axis-angle ``log(R_0ᵀ R_1)`` and the fixed products are computed there too, and
a sample is the profile in plain floats plus, for a path that turns, one
``exp3`` and one product: about ten small operations, where numpy's per-call
cost (about 1 us a call on this machine) and not arithmetic decides the time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin


class Reference(NamedTuple):
    """Absolute-pose reference at one instant: ``p`` (3,) m, ``r`` (3, 3), ``v`` (3,) m/s and
    ``w`` (3,) rad/s in world axes (what :meth:`PosePath.sample` returns)."""

    p: np.ndarray
    r: np.ndarray
    v: np.ndarray
    w: np.ndarray


def minimum_jerk_scalar(tau: float) -> tuple[float, float]:
    """The minimum-jerk profile of seed 000 eq. 4 and its slope, in plain floats.

    Parameters
    ----------
    tau : float
        Normalised time; clamped to [0, 1] (the path holds its ends).

    Returns
    -------
    s, ds : float
        ``s = 10τ³ − 15τ⁴ + 6τ⁵`` and ``ds/dτ = 30τ²(1 − τ)²`` (dimensionless).
        The same profile as :func:`skills.motion.minimum_jerk_shape` (arrays, with
        the second derivative), for one scalar at a time on the controller's hot
        path, where numpy's call overhead costs more than the polynomial.
    """
    t = 0.0 if tau < 0.0 else (1.0 if tau > 1.0 else tau)
    u = 1.0 - t
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t)), 30.0 * t * t * u * u


@dataclass(frozen=True)
class PosePath:
    """A pose moving on a minimum-jerk path (seed 000 eq. 4).

    The position follows a straight line; the rotation turns about one fixed axis,
    ``R(t) = R_0 exp(s(τ) log(R_0ᵀ R_1))``, with the same profile ``s``.

    Attributes
    ----------
    p0, p1 : (3,) ndarray, m
    r0, r1 : (3, 3) ndarray
    duration : float, s
    """

    p0: np.ndarray
    r0: np.ndarray
    p1: np.ndarray
    r1: np.ndarray
    duration: float
    _w: np.ndarray = field(init=False, repr=False)
    # Fixed parts of sample(), as floats: p0 and p1 - p0 (m), R0 w (rad), whether it turns.
    _lin: tuple[float, ...] = field(init=False, repr=False)
    _r0w: tuple[float, float, float] = field(init=False, repr=False)
    _turns: bool = field(init=False, repr=False)

    def __post_init__(self) -> None:
        duration = float(self.duration)
        if not (math.isfinite(duration) and duration > 0.0):
            raise ValueError(f"PosePath.duration: expected a finite number > 0 s, got "
                             f"{self.duration!r}")
        for name, shape in (("p0", (3,)), ("p1", (3,)), ("r0", (3, 3)), ("r1", (3, 3))):
            value = np.array(getattr(self, name), dtype=float)  # a copy: the path owns it
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ValueError(f"PosePath.{name}: expected finite numbers of shape {shape}, "
                                 f"got shape {value.shape}")
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "duration", duration)
        w = np.asarray(pin.log3(self.r0.T @ self.r1))
        w.flags.writeable = False
        object.__setattr__(self, "_w", w)
        object.__setattr__(self, "_lin", (*self.p0.tolist(), *(self.p1 - self.p0).tolist()))
        x, y, z = (self.r0 @ w).tolist()
        object.__setattr__(self, "_r0w", (x, y, z))
        # A rotation below 1e-12 rad (R_0 = R_1 up to round-off) is no turn: R(t) = R_0.
        object.__setattr__(self, "_turns", bool(np.linalg.norm(w) > 1e-12))

    def sample(self, t: float) -> Reference:
        """Pose and twist at time ``t`` s (clamped to the path), world axes.

        The arrays returned are new (the caller may keep or change them).
        """
        T = self.duration
        s, ds = minimum_jerk_scalar(t / T)
        k = ds / T
        x0, y0, z0, dx, dy, dz = self._lin
        p = np.array((x0 + dx * s, y0 + dy * s, z0 + dz * s))
        v = np.array((dx * k, dy * k, dz * k))
        if not self._turns:
            return Reference(p, self.r0.copy(), v, np.zeros(3))
        # R(t) = R0 exp(s w): the world angular velocity is R0 w ds/dt (w is its own axis).
        wx, wy, wz = self._r0w
        return Reference(p, self.r0.dot(pin.exp3(s * self._w)), v,
                         np.array((wx * k, wy * k, wz * k)))
