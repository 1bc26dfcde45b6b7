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

import math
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
    shortcut : bool
        False solves level by level always (for comparisons; see :meth:`solve_stacked`).

    After :meth:`solve`, ``sigma_min`` holds the smallest singular value of each
    level's (projected) Jacobian (nan for an inactive level), ``rank`` its rank and
    ``stacked`` the number of leading levels solved through the shortcut.

    Speed. A control step is a few hundred small-matrix operations, each costing
    its Python call more than its arithmetic, so the recursive scheme first tries
    one that needs a dozen (:meth:`solve_stacked`): when no level needs damping,
    the hierarchy's solution is the minimum-norm solution of the stacked tasks.
    """

    def __init__(self, n: int, damping: Damping = Damping(),
                 scheme: Literal["recursive", "projected"] = "recursive",
                 shortcut: bool = True) -> None:
        if n < 1:
            raise ValueError(f"n: expected >= 1 joints, got {n}")
        if scheme not in ("recursive", "projected"):
            raise ValueError(f"scheme: expected 'recursive' or 'projected', got {scheme!r}")
        self.n = n
        self.damping = damping
        self.scheme = scheme
        self.shortcut = shortcut
        self._eye = np.eye(n)
        # Eigen's solvers through eigenpy (pinocchio's binding): about 4 us for a 6 x 6
        # eigen-decomposition here, against about 18 us for numpy.linalg.eigh's wrapper.
        self._eig = eigenpy.SelfAdjointEigenSolver(np.eye(1))
        self._eig_projected = eigenpy.SelfAdjointEigenSolver(np.eye(1))
        self._llt = eigenpy.LLT(np.eye(1))
        self._check = eigenpy.LLT(np.eye(1))
        self._masks: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}
        self._plans: dict[tuple[int, ...], tuple[int, int, int]] = {}  # _plan, per sizes
        self._sizes: tuple[int, ...] = ()
        self._llt_sigma = eigenpy.LLT(np.eye(1))
        self._gram: np.ndarray | None = None  # A A^T of the levels solved stacked
        self.stacked = 0  # leading levels the last solve took through the shortcut
        self._sigma: list[float] = []
        self.rank: list[int] = []

    @property
    def sigma_min(self) -> list[float]:
        """Smallest singular value of each level's projected Jacobian in the last solve."""
        if self._gram is not None:  # levels solved stacked: from their Cholesky blocks
            self._llt_sigma.compute(self._gram)
            chol = self._llt_sigma.matrixL()
            head = []
            i = 0
            for m in self._sizes[:self.stacked]:
                if m == 0:
                    head.append(float("nan"))
                    continue
                block = chol[i:i + m, i:i + m]
                self._eig.compute(block.dot(block.T))
                head.append(math.sqrt(max(self._eig.eigenvalues().item(0), 0.0)))
                i += m
            self._sigma = head + self._sigma
            self._gram = None
        return self._sigma

    def solve(self, tasks: Sequence[Task]) -> np.ndarray:
        """Joint velocities (n,) for ``tasks`` in priority order (highest first).

        Each task is ``(J (m, n), ẋ (m,))`` in consistent units (for example m/s and
        rad/s against m/rad and rad/rad), or None when a set-based task is inactive.
        """
        n = self.n
        sizes = []
        jacs = []
        rates = []
        for i, task in enumerate(tasks):
            if task is None:
                sizes.append(0)
                continue
            jac, xdot = task
            if jac.ndim != 2 or jac.shape[1] != n or xdot.shape != (jac.shape[0],):
                raise ValueError(f"tasks[{i}]: expected J (m, {n}) and xdot (m,), got "
                                 f"{jac.shape} and {xdot.shape}")
            sizes.append(jac.shape[0])
            jacs.append(jac)
            rates.append(xdot)
        if not jacs:
            self._sizes, self._gram, self._sigma = tuple(sizes), None, [float("nan")] * len(sizes)
            self.rank = [0] * len(sizes)
            return np.zeros(n)
        return self.solve_stacked(np.concatenate(jacs), np.concatenate(rates), tuple(sizes))

    def solve_stacked(self, jac: np.ndarray, xdot: np.ndarray,
                      sizes: tuple[int, ...]) -> np.ndarray:
        """:meth:`solve` for the tasks stacked: ``jac`` (m, n), ``xdot`` (m,), and the number
        of rows of each level in priority order (0 for an inactive level), summing to m.

        The shortcut. Stack the active levels' Jacobians as ``A`` (m, n) and write
        ``A Aᵀ = L Lᵀ`` (Cholesky). With ``A = L Q`` (``Q = L⁻¹ A``, orthonormal rows),
        the projected Jacobian of level k is ``J_k P_{k−1} = L_kk Q_k``, so its
        singular values are those of the diagonal block ``L_kk``. When every
        ``σ(L_kk) > ε`` (one more Cholesky, of ``blockdiag(L_kk L_kkᵀ) − ε² I``,
        succeeds), no level is damped or rank-deficient, each level is solved
        exactly in the nullspace of those above, and the recursive scheme's result
        is then the one velocity in the row space of ``A`` that meets every task:
        ``q̇ = Aᵀ (A Aᵀ)⁻¹ ẋ``, equal to the level-by-level solution up to round-off.
        When that fails, the same is tried without the last active level (a
        joint-limit row in conflict with the motion, typically), which is then solved
        on its own with the projector ``P = I − Aᵀ (A Aᵀ)⁻¹ A`` of those above; when
        that fails too, and for the projected scheme, level by level.
        """
        plan = self._plans.get(sizes)
        if plan is None:
            plan = self._plans[sizes] = self._plan(sizes)
        m, head, rows = plan
        if jac.shape != (m, self.n) or xdot.shape != (m,):
            raise ValueError(f"solve_stacked: expected jac (m, {self.n}), xdot (m,) and sizes "
                             f"summing to m, got {jac.shape}, {xdot.shape} and {sizes}")
        self._sizes = sizes
        self._gram = None
        self._sigma = []
        self.rank = []
        if head:  # the shortcut, first with every active level (the controller's usual case)
            if rows <= self.n and self._exact(jac if rows == m else jac[:rows], sizes[:head]):
                return self._stacked(jac, xdot, sizes, head, rows)
            head -= 1  # once more without the last active level
            while head and sizes[head - 1] == 0:
                head -= 1
            rows = sum(sizes[:head])
            if 0 < rows <= self.n and self._exact(jac[:rows], sizes[:head]):
                return self._stacked(jac, xdot, sizes, head, rows)
        self.stacked = 0
        return self._levels(jac, xdot, sizes, np.zeros(self.n), None)

    def _plan(self, sizes: tuple[int, ...]) -> tuple[int, int, int]:
        """Rows ``m`` of ``sizes``, and the levels and rows of the shortcut's first try (the
        active levels up to the last; 0 levels where the shortcut does not apply)."""
        head = len(sizes)
        while head and sizes[head - 1] == 0:
            head -= 1
        rows = sum(sizes[:head])
        if not (self.shortcut and self.scheme == "recursive"):
            head = 0
        return sum(sizes), head, rows

    def _stacked(self, jac: np.ndarray, xdot: np.ndarray, sizes: tuple[int, ...], head: int,
                 rows: int) -> np.ndarray:
        """The first ``head`` levels (``rows`` rows) solved at once (``self._llt`` holds their
        factor, :meth:`_exact`), the rest level by level in their nullspace."""
        self.stacked = head
        self.rank = list(sizes[:head])
        m = jac.shape[0]
        a = jac if rows == m else jac[:rows]
        y = self._llt.solve(xdot if rows == m else xdot[:rows])
        qdot = a.T.dot(y if y.ndim == 1 else y.reshape(rows))  # eigenpy: 1 -> (1, 1)
        if rows == m:  # only inactive levels after the stack
            tail = len(sizes) - head
            if tail:
                self._sigma = [float("nan")] * tail
                self.rank += [0] * tail
            return qdot
        p = self._eye - a.T.dot(self._llt.solve(a))
        return self._levels(jac[rows:], xdot[rows:], sizes[head:], qdot, p)

    def _exact(self, a: np.ndarray, sizes: tuple[int, ...]) -> bool:
        """Whether every level of the stack ``a`` (m, n) has σ_min > ε (see
        :meth:`solve_stacked`); leaves the Cholesky factor of ``a aᵀ`` in ``self._llt``.

        First a sufficient test that needs no factor: a Cholesky of ``a aᵀ − ε² I``.
        Its block-k Schur complement is ``S_k(ε) = G_kk − ε² I − G_k< (G_<< − ε² I)⁻¹
        G_<k ⪯ S_k − ε² I`` (``(G_<< − ε² I)⁻¹ ⪰ G_<<⁻¹``), where ``S_k = L_kk L_kkᵀ``; so if
        it succeeds, every ``S_k ≻ ε² I``. If not, the exact test on the blocks ``L_kk``.
        """
        m = a.shape[0]
        masks = self._masks.get(sizes)
        if masks is None:
            masks = self._masks[sizes] = (_block_mask(sizes), self.damping.epsilon ** 2
                                          * np.eye(m))
        g = a.dot(a.T)
        llt, check = self._llt, self._check
        check.compute(g - masks[1])
        if check.info() == _SUCCESS:
            llt.compute(g)  # positive definite: g - eps^2 I is
            self._gram = g
            return True
        llt.compute(g)
        if llt.info() != _SUCCESS:
            return False
        chol = llt.matrixL()
        lb = chol * masks[0]
        g = lb.dot(lb.T)
        g -= masks[1]
        check.compute(g)
        if check.info() != _SUCCESS:
            return False
        self._gram = chol.dot(chol.T)
        return True

    def _levels(self, jac: np.ndarray, xdot: np.ndarray, sizes: tuple[int, ...],
                qdot: np.ndarray, p: np.ndarray | None) -> np.ndarray:
        """The levels of ``sizes`` one by one, after those that gave ``qdot`` and ``p``."""
        last = max((k for k, size in enumerate(sizes) if size), default=-1)
        i = 0
        for k, size in enumerate(sizes):
            if size == 0:
                self._sigma.append(float("nan"))
                self.rank.append(0)
                continue
            p = self._level(jac[i:i + size], xdot[i:i + size], qdot, p, k != last)
            i += size
        return qdot

    def _level(self, jac: np.ndarray, xdot: np.ndarray, qdot: np.ndarray,
               p: np.ndarray | None, update: bool) -> np.ndarray | None:
        """Add one level's velocity to ``qdot`` (n,) in place, given the projector ``p``
        (n, n) of the levels above (None: the identity); the projector after it.

        ``.dot`` rather than ``@`` throughout: for these small matrices numpy's matmul
        ufunc costs about 2.5 times the ndarray method (3.0 against 1.2 us here).
        """
        damping = self.damping
        tol2 = damping.rank_tol * damping.rank_tol
        eig = self._eig
        m = jac if p is None else jac.dot(p)
        eig.compute(m.dot(m.T))
        w = eig.eigenvalues()
        u = eig.eigenvectors()
        w0 = w.item(0)  # ascending: the smallest
        self._sigma.append(math.sqrt(w0) if w0 > 0.0 else 0.0)
        # V = M^T U: its columns are sigma_j times the orthonormal row-space basis of M.
        v = m.T.dot(u)
        lam2 = damping.lambda_sq(w0)
        keep = w > tol2
        self.rank.append(int(np.count_nonzero(keep)))
        inv = np.divide(1.0, w + lam2, out=np.zeros_like(w), where=keep)
        if self.scheme == "recursive":
            r = xdot if p is None else xdot - jac.dot(qdot)
            qdot += v.dot(inv * u.T.dot(r))
        elif p is None:
            qdot += v.dot(inv * u.T.dot(xdot))
        else:
            # Its own solver: w and u above are views into self._eig's buffers.
            eig2 = self._eig_projected
            eig2.compute(jac.dot(jac.T))
            wj = np.maximum(eig2.eigenvalues(), 0.0)
            uj = eig2.eigenvectors()
            invj = np.divide(1.0, wj + damping.lambda_sq(float(wj[0])),
                             out=np.zeros_like(wj), where=wj > tol2)
            qdot += p.dot(jac.T.dot(uj.dot(invj * uj.T.dot(xdot))))
        if not update:
            return p
        # P_k = P_{k-1} - Z Z^T with Z = V / sigma (dropped directions weigh 0).
        iw = np.divide(1.0, w, out=np.zeros_like(w), where=keep)
        if p is None:
            return self._eye - (v * iw).dot(v.T)
        p -= (v * iw).dot(v.T)
        return p


_SUCCESS = eigenpy.ComputationInfo.Success


def _block_mask(sizes: tuple[int, ...]) -> np.ndarray:
    """(m, m): ones on the diagonal blocks of the levels' sizes, zeros elsewhere."""
    m = sum(sizes)
    out = np.zeros((m, m))
    i = 0
    for size in sizes:
        out[i:i + size, i:i + size] = 1.0
        i += size
    return out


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
    peak = max((abs(qdot) / limits).tolist())  # a list's max: ndarray.max costs 3 us here
    if peak <= 1.0:
        return qdot, 1.0
    return qdot / peak, 1.0 / peak
