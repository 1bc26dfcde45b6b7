"""Set-based task-priority control at the velocity level (seed 004 §II-B, Fig. 2, eq. 6).

Seed 004 (004_21fd4cf6308f1d5e.txt) controls a bimanual robot with the
Cooperative Set-Based Task-Priority scheme (CoSTP): tasks in a strict order,
each lower task acting only in the nullspace of all the tasks above it. Fig. 2's
"P" block is the projection ``o = (I − M^# M) v`` of a vector ``v`` onto the
nullspace of the stacked higher Jacobians ``M``; eq. 6a sums the projected task
velocities; "set-based" tasks (joint limits, a tilt cone) enter the hierarchy
only when their variable is at or beyond the border of its allowed set.

Two choices made here, and why:

* **Exact projectors, damped task inverses.** Seed 004 writes the robust
  pseudo-inverse ``M^# = Mᵀ (M Mᵀ + λ I)⁻¹`` and uses it in the projector too.
  A damped projector leaks: ``M (I − M^# M) = λ (M Mᵀ + λ I)⁻¹ M ≠ 0``, so a lower
  task would disturb the higher ones by about ``λ/σ²`` of its velocity
  (``1e-3`` for λ = 1e-4, σ = 0.3). The projectors here are built from the
  eigen-decomposition of ``M Mᵀ`` with singular values below ``rank_tol``
  dropped, so they are exact orthogonal projectors (the higher task velocities
  change by round-off only; ``tests/test_task_priority.py`` checks 1e-9); the
  damping is applied only where a task's velocity is solved for.
* **Damping rule** (variable damping, Nakamura & Hanafusa 1986; Chiaverini 1997):
  ``λ² = λ_max² (1 − (σ_min/ε)²)`` when the smallest singular value ``σ_min`` of
  the (projected) task Jacobian is below ``ε``, else ``λ² = 0``. Away from
  singularities the inverse is exact; approaching one (or a conflict with a
  higher task: an "algorithmic" singularity of the projected Jacobian), the
  damping rises smoothly to ``λ_max²`` and bounds the joint velocity.

Schemes. ``"recursive"`` (the default; Siciliano & Slotine 1991) solves each
task for what the tasks above have not already done: ``q̇ += (J_k P_{k−1})^#
(ẋ_k − J_k q̇)``. ``"projected"`` is seed 004 eq. 6a literally: ``q̇ += P_{k−1}
J_k^# ẋ_k``. Both leave the higher tasks undisturbed; the recursive one tracks
the lower tasks better when they couple with the higher ones.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import eigenpy
import numpy as np

#: One task: Jacobian (m, n) and desired task velocity (m,); None = inactive this step.
Task = tuple[np.ndarray, np.ndarray] | None


@dataclass(frozen=True)
class Damping:
    """Damping rule of the task inverses (see module docstring).

    Attributes
    ----------
    epsilon : float
        ``ε``: the singular value (task units per rad) below which damping starts.
    lambda_max : float
        ``λ_max``: the damping at a singularity (same units).
    rank_tol : float
        Singular values at or below it count as zero: their directions neither get
        a velocity nor leave the nullspace.
    """

    epsilon: float = 0.04
    lambda_max: float = 0.04
    rank_tol: float = 1e-7

    def __post_init__(self) -> None:
        for name in ("epsilon", "lambda_max", "rank_tol"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"Damping.{name}: expected > 0, got {getattr(self, name)}")

    def lambda_sq(self, sigma_min_sq: float) -> float:
        """``λ²`` for a smallest squared singular value ``σ_min²``."""
        ratio = max(sigma_min_sq, 0.0) / (self.epsilon * self.epsilon)
        return 0.0 if ratio >= 1.0 else self.lambda_max * self.lambda_max * (1.0 - ratio)


def damped_pseudo_inverse(m: np.ndarray, damping: Damping = Damping()) -> np.ndarray:
    """Robust pseudo-inverse ``M^# = Mᵀ (M Mᵀ + λ² I)⁻¹`` (n, k) of ``m`` (k, n) (seed 004 §II-B).

    ``λ²`` follows :meth:`Damping.lambda_sq`; directions with singular value at or
    below ``rank_tol`` are left out.
    """
    w, u = np.linalg.eigh(m @ m.T)
    return m.T @ (u * _inverse_weights(w, damping)) @ u.T


def nullspace_projector(m: np.ndarray, rank_tol: float = Damping.rank_tol) -> np.ndarray:
    """Exact orthogonal projector ``I − M⁺ M`` (n, n) onto the nullspace of ``m`` (k, n)."""
    w, u = np.linalg.eigh(m @ m.T)
    keep = w > rank_tol * rank_tol
    z = m.T @ (u[:, keep] / np.sqrt(w[keep]))
    return np.eye(m.shape[1]) - z @ z.T


def project(m: np.ndarray, v: np.ndarray, rank_tol: float = Damping.rank_tol) -> np.ndarray:
    """Fig. 2's "P" block: ``o = (I − M⁺ M) v`` (n,), ``v`` (n,) onto the nullspace of ``m``."""
    return nullspace_projector(m, rank_tol) @ v


def _inverse_weights(w: np.ndarray, damping: Damping) -> np.ndarray:
    """``1 / (σ² + λ²)`` per eigenvalue ``σ²`` of ``M Mᵀ``; 0 for directions of rank zero."""
    lam2 = damping.lambda_sq(float(w[0]))
    tol2 = damping.rank_tol * damping.rank_tol
    out = np.zeros_like(w)
    keep = w > tol2
    out[keep] = 1.0 / (w[keep] + lam2)
    return out


class TaskPriority:
    """Strict-priority velocity solver for ``n`` joints (see module docstring).

    Parameters
    ----------
    n : int
        Number of joints.
    damping : Damping
    scheme : {"recursive", "projected"}

    After :meth:`solve`, ``sigma_min`` holds the smallest singular value of each
    level's (projected) Jacobian (nan for an inactive level) and ``rank`` its rank.
    """

    def __init__(self, n: int, damping: Damping = Damping(),
                 scheme: Literal["recursive", "projected"] = "recursive") -> None:
        if n < 1:
            raise ValueError(f"n: expected >= 1 joints, got {n}")
        if scheme not in ("recursive", "projected"):
            raise ValueError(f"scheme: expected 'recursive' or 'projected', got {scheme!r}")
        self.n = n
        self.damping = damping
        self.scheme = scheme
        self._p = np.eye(n)
        self._eye = np.eye(n)
        # Eigen's self-adjoint solver through eigenpy (pinocchio's binding): about 8 us for
        # 6 x 6 here, against about 50 us for numpy.linalg.eigh's wrapper.
        self._eig = eigenpy.SelfAdjointEigenSolver(np.eye(1))
        self.sigma_min: list[float] = []
        self.rank: list[int] = []

    def solve(self, tasks: Sequence[Task]) -> np.ndarray:
        """Joint velocities (n,) for ``tasks`` in priority order (highest first).

        Each task is ``(J (m, n), ẋ (m,))`` in consistent units (for example m/s and
        rad/s against m/rad and rad/rad), or None when a set-based task is inactive.
        """
        n = self.n
        damping = self.damping
        tol2 = damping.rank_tol * damping.rank_tol
        eig = self._eig
        qdot = np.zeros(n)
        p = self._p
        fresh = True  # no level yet: P is the identity, so J P = J
        self.sigma_min = []
        self.rank = []
        active = [i for i, t in enumerate(tasks) if t is not None]
        last = active[-1] if active else -1
        for i, task in enumerate(tasks):
            if task is None:
                self.sigma_min.append(float("nan"))
                self.rank.append(0)
                continue
            jac, xdot = task
            if jac.ndim != 2 or jac.shape[1] != n or xdot.shape != (jac.shape[0],):
                raise ValueError(f"tasks[{i}]: expected J (m, {n}) and xdot (m,), got "
                                 f"{jac.shape} and {xdot.shape}")
            m = jac if fresh else jac @ p
            eig.compute(m @ m.T)
            w = np.maximum(eig.eigenvalues(), 0.0)
            u = eig.eigenvectors()
            keep = w > tol2
            w0 = float(w[0])
            self.sigma_min.append(float(np.sqrt(w0)))
            self.rank.append(int(np.count_nonzero(keep)))
            # V = M^T U: its columns are sigma_j times the orthonormal row-space basis of M.
            v = m.T @ u
            lam2 = damping.lambda_sq(w0)
            inv = np.divide(1.0, w + lam2, out=np.zeros_like(w), where=keep)
            if self.scheme == "recursive":
                qdot += v @ (inv * (u.T @ (xdot - jac @ qdot)))
            elif fresh:
                qdot += v @ (inv * (u.T @ xdot))
            else:
                eig.compute(jac @ jac.T)
                wj = np.maximum(eig.eigenvalues(), 0.0)
                uj = eig.eigenvectors()
                invj = np.divide(1.0, wj + damping.lambda_sq(float(wj[0])),
                                 out=np.zeros_like(wj), where=wj > tol2)
                qdot += p @ (jac.T @ (uj @ (invj * (uj.T @ xdot))))
            if i != last:
                # P_k = P_{k-1} - Z Z^T with Z = V / sigma (dropped directions weigh 0).
                iw = np.divide(1.0, w, out=np.zeros_like(w), where=keep)
                if fresh:
                    np.subtract(self._eye, (v * iw) @ v.T, out=p)
                else:
                    p -= (v * iw) @ v.T
                fresh = False
        return qdot


def joint_limit_task(
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    margin: np.ndarray,
    gain: float,
) -> Task:
    """Set-based joint-limit task (seed 004 Table I, "Joint limits"): active only near a limit.

    The allowed set of joint ``i`` is ``[lower_i + margin_i, upper_i − margin_i]``; a
    joint outside it gets a row ``e_iᵀ q̇ = gain (b_i − q_i)`` that drives it back to
    the border ``b_i`` it crossed. Joints inside the set are free (no row).

    Parameters
    ----------
    q, lower, upper, margin : (n,) ndarray, rad
    gain : float, 1/s

    Returns
    -------
    Task
        ``(J (k, n), ẋ (k,))`` with one selection row per active joint, or None.
    """
    lo = lower + margin
    hi = upper - margin
    below = q < lo
    above = q > hi
    active = below | above
    if not active.any():
        return None
    idx = np.flatnonzero(active)
    border = np.where(below[idx], lo[idx], hi[idx])
    jac = np.zeros((idx.size, q.size))
    jac[np.arange(idx.size), idx] = 1.0
    return jac, gain * (border - q[idx])


def scale_to_limits(qdot: np.ndarray, limits: np.ndarray) -> tuple[np.ndarray, float]:
    """``qdot`` (n,) scaled uniformly so each ``|qdot_i| <= limits_i`` (rad/s); also the factor.

    A common factor keeps the direction, so every task velocity is scaled alike and
    the priorities hold (a per-joint clip would not).
    """
    peak = float(np.max(np.abs(qdot) / limits))
    if peak <= 1.0:
        return qdot, 1.0
    return qdot / peak, 1.0 / peak
