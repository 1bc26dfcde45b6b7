"""Two arms as one cooperative system: the hands, their relative and absolute pose per step.

:class:`DualArm` evaluates the cooperative variables of seed 004
(004_21fd4cf6308f1d5e.txt, §II-B, eq. 4-5; the formulation and its deviations are
described in :mod:`skills.dual_task`, whose functions define them) at a joint
vector, in a form made for the controller's hot path
(:mod:`skills.cooperative_control`): one pinocchio call per arm for the hand's
placement and Jacobian, the absolute rotation's map ``B`` in closed form
(:func:`skills.dual_task.absolute_rotation_map`) and the stacked task rows as
one product (:meth:`DualArm.task_rows`). :func:`reach_chain` gives an arm's
shoulder-wrist reach for the controller's reach bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
import pinocchio as pin

from forethought.skills.dual_task import (
    MAX_RELATIVE_ANGLE,
    check_relative_angle,
    half_rotation_axis,
    relative_jacobian,
    skew,
)

#: |a|^2 of half_rotation_axis at MAX_RELATIVE_ANGLE: beyond it the state is refused.
_A_MAX_SQ = math.tan(0.25 * MAX_RELATIVE_ANGLE) ** 2


class ArmModel(Protocol):
    """What :class:`DualArm` needs of one arm (``skills.kinematics.ArmKinematics`` has it)."""

    model: pin.Model
    data: pin.Data
    tip_id: int
    perm: np.ndarray
    n: int
    lower: np.ndarray
    upper: np.ndarray
    velocity_limits: np.ndarray


def reach_chain(model: pin.Model, tip_id: int, elbow_range: tuple[float, float]
                ) -> tuple[int, int, float, float]:
    """Shoulder and wrist joints of the arm carrying frame ``tip_id``, and the range of
    their distance (m) while the elbow stays in ``elbow_range`` (rad).

    For arms like the Panda and the iiwa: the shoulder is the chain's second joint
    (the first turns about a vertical axis through its origin), the elbow the fourth,
    the wrist the one before the last. Joints 1-3 turn the arm rigidly about the
    shoulder and joint 5 about an axis through the wrist, so the shoulder-wrist
    distance depends on the elbow angle alone; it is sampled (61 angles, forward
    kinematics) over ``elbow_range``. Stretched, it is the arm's reach; folded to its
    limit, the nearest the wrist comes.

    Returns
    -------
    shoulder, wrist : int
        Pinocchio joint ids.
    near, far : float, m
        Least and largest shoulder-wrist distance.
    """
    chain = list(model.supports[model.frames[tip_id].parentJoint])  # universe first
    if len(chain) < 6:
        raise ValueError(f"reach_chain: expected an arm of at least 5 joints, got "
                         f"{len(chain) - 1} before frame {model.frames[tip_id].name!r}")
    shoulder, elbow, wrist = chain[2], chain[4], chain[-2]
    data = model.createData()
    q = pin.neutral(model)
    dist = []
    for angle in np.linspace(elbow_range[0], elbow_range[1], 61):
        q[model.joints[elbow].idx_q] = angle
        pin.forwardKinematics(model, data, q)
        dist.append(float(np.linalg.norm(data.oMi[wrist].translation
                                         - data.oMi[shoulder].translation)))
    return shoulder, wrist, min(dist), max(dist)


class CooperativeState:
    """The two hands and their cooperative variables at one joint vector (see :class:`DualArm`).

    Attributes: hands ``p1, r1, p2, r2`` (offsets applied) and their Jacobians ``j1``,
    ``j2`` (6, n_i) (world axes, at the offset frames), relative rotation ``r_r``,
    absolute pose ``p_a, r_a`` and ``a`` (3 floats, ``dual_task.half_rotation_axis``). Computed
    on first use: ``d = p1 − p2``, the relative position ``p_r``, the map ``b`` (3, 3) of
    ``dual_task.absolute_rotation_map``, and the Jacobians ``j_r`` and ``j_a`` (6, n1 + n2)
    (twist rows as in ``dual_task.relative_jacobian`` and ``dual_task.absolute_jacobian``; the
    controller stacks its rows with :meth:`DualArm.task_rows` instead).
    """

    __slots__ = ("_b", "_d", "_j_a", "_j_r", "_p_r", "a", "j1", "j2", "p1", "p2", "p_a", "r1",
                 "r2", "r_a", "r_r")

    def __init__(self, p1: np.ndarray, r1: np.ndarray, j1: np.ndarray, p2: np.ndarray,
                 r2: np.ndarray, j2: np.ndarray, r_r: np.ndarray, p_a: np.ndarray,
                 r_a: np.ndarray, a: tuple[float, float, float]) -> None:
        self.p1, self.r1, self.j1, self.p2, self.r2, self.j2 = p1, r1, j1, p2, r2, j2
        self.r_r, self.p_a, self.r_a, self.a = r_r, p_a, r_a, a
        self._d: np.ndarray | None = None
        self._p_r: np.ndarray | None = None
        self._b: np.ndarray | None = None
        self._j_r: np.ndarray | None = None
        self._j_a: np.ndarray | None = None

    @property
    def d(self) -> np.ndarray:
        """``p_1 − p_2`` (3,) m, world axes."""
        if self._d is None:
            self._d = self.p1 - self.p2
        return self._d

    @property
    def p_r(self) -> np.ndarray:
        """Relative position (3,) m, hand 1 in hand 2's frame (``dual_task.relative_pose``)."""
        if self._p_r is None:
            self._p_r = self.r2.T.dot(self.d)
        return self._p_r

    @property
    def b(self) -> np.ndarray:
        """The map (3, 3) of ``dual_task.absolute_rotation_map``: ``½ (I − [a]×)``."""
        if self._b is None:
            self._b = 0.5 * (np.eye(3) - skew(np.array(self.a)))
        return self._b

    @property
    def j_r(self) -> np.ndarray:
        """Relative Jacobian (6, n1 + n2), seed 004 eq. 5a (``dual_task.relative_jacobian``)."""
        if self._j_r is None:
            self._j_r = relative_jacobian(self.p1, self.j1, self.p2, self.r2, self.j2)
        return self._j_r

    @property
    def j_a(self) -> np.ndarray:
        """Absolute Jacobian (6, n1 + n2), seed 004 eq. 5b (``dual_task.absolute_jacobian``)."""
        if self._j_a is None:
            j1, j2, n1 = self.j1, self.j2, self.j1.shape[1]
            out = np.empty((6, n1 + j2.shape[1]))
            out[:3, :n1] = 0.5 * j1[:3]
            out[:3, n1:] = 0.5 * j2[:3]
            out[3:, :n1] = self.b.dot(j1[3:])
            out[3:, n1:] = (np.eye(3) - self.b).dot(j2[3:])
            self._j_a = out
        return self._j_a


Offset = tuple[np.ndarray, np.ndarray]


class DualArm:
    """Two arms (two kinematic chains in one world frame) as one cooperative system.

    Parameters
    ----------
    arm1, arm2 : ArmModel
        Usually ``skills.kinematics.ArmKinematics`` of two arms of one embodiment; each
        model's base pose is already applied, so both hands are in the world frame.
        Hand 1 and hand 2 are ``x_1`` and ``x_2`` of seed 004 eq. 4.
    offsets : pair of (g_p (3,) m, g_r (3, 3)), optional
        Constant frame offsets in each hand's frame (see :func:`grasp_offsets`);
        identity when omitted.

    The DualArm keeps its own copy of each arm's pinocchio model, with the offset
    hand frame added to it as a frame on the tip's joint: pinocchio then gives that
    frame's pose and Jacobian directly (no lever arm to add per step), and the arms'
    own models and data are left as they were.
    """

    def __init__(self, arm1: ArmModel, arm2: ArmModel,
                 offsets: tuple[Offset, Offset] | None = None) -> None:
        self.arms = (arm1, arm2)
        self.n1, self.n2 = int(arm1.n), int(arm2.n)
        self.n = self.n1 + self.n2
        self.lower = np.concatenate([arm1.lower, arm2.lower])
        self.upper = np.concatenate([arm1.upper, arm2.upper])
        self.velocity_limits = np.concatenate([arm1.velocity_limits, arm2.velocity_limits])
        self._qp = [np.zeros(arm1.model.nq), np.zeros(arm2.model.nq)]
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        # Arms whose pinocchio order is the arm's order take q directly (no copy, no permute).
        self._direct = tuple(bool(a.model.nq == a.n and np.array_equal(a.perm, np.arange(a.n)))
                             for a in (arm1, arm2))
        self._models: list[pin.Model] = []
        self._datas: list[pin.Data] = []
        self._frames: list[int] = []
        for i, arm in enumerate(self.arms):
            model = pin.Model(arm.model)
            tip = model.frames[arm.tip_id]
            self._frames.append(int(model.addFrame(pin.Frame(
                f"forethought_dual_hand_{i}", tip.parentJoint, arm.tip_id, tip.placement,
                pin.FrameType.OP_FRAME), False)))
            self._models.append(model)
            self._datas.append(model.createData())
        # Pinocchio's placements of the hand frames, and (on first use, joint_position) the
        # translations of joints: live views into each arm's data, which every forward pass
        # (state, hand) overwrites in place; read once per step instead of indexed anew.
        self._hands = [d.oMf[f] for d, f in zip(self._datas, self._frames, strict=True)]
        self._joint_views: dict[tuple[int, int], np.ndarray] = {}
        # task_rows: T (rows, 12) maps the two hand twists (v1, w1, v2, w2) to the rows
        # (one per number of angular rows); blockdiag(J1, J2) (12, n) holds the Jacobians.
        self._blocks = np.zeros((12, self.n))
        self._t: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.offsets: tuple[Offset, Offset] = ((np.zeros(3), np.eye(3)),
                                               (np.zeros(3), np.eye(3)))
        if offsets is not None:
            self.set_offsets(offsets)

    def set_offsets(self, offsets: tuple[Offset, Offset]) -> None:
        """Replace the two hands' frame offsets (each (g_p (3,) m, g_r (3, 3)))."""
        checked = []
        for i, (g_p, g_r) in enumerate(offsets):
            g_p, g_r = np.asarray(g_p, dtype=float), np.asarray(g_r, dtype=float)
            if g_p.shape != (3,) or g_r.shape != (3, 3):
                raise ValueError(f"offsets[{i}]: expected ((3,), (3, 3)), got "
                                 f"({g_p.shape}, {g_r.shape})")
            if not np.allclose(g_r.T @ g_r, np.eye(3), atol=1e-9):
                raise ValueError(f"offsets[{i}]: rotation is not orthonormal")
            checked.append((g_p, g_r))
        self.offsets = (checked[0], checked[1])
        for arm, model, fid, (g_p, g_r) in zip(self.arms, self._models, self._frames, checked,
                                               strict=True):
            frame = model.frames[fid]
            frame.placement = arm.model.frames[arm.tip_id].placement * pin.SE3(g_r, g_p)
            model.frames[fid] = frame

    def split(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``q`` (n1 + n2,) -> (q1 (n1,), q2 (n2,)); ValueError on a wrong shape."""
        if q.shape != (self.n,):
            raise ValueError(f"q: expected shape ({self.n},) (arm 1 then arm 2), got {q.shape}")
        return q[:self.n1], q[self.n1:]

    def hand(self, i: int, q_i: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hand ``i`` (0 or 1) with its offset: position (3,) m, rotation (3, 3), Jacobian (6, n_i).

        One pinocchio call per arm: ``computeFrameJacobian`` runs the forward pass
        along the frame's support and updates the placement it returns the Jacobian of.
        The arrays returned are the caller's (copies, not views into pinocchio's data).
        """
        fid = self._frames[i]
        if self._direct[i]:
            qp = q_i
        else:
            qp = self._qp[i]
            qp[self.arms[i].perm] = q_i
        data = self._datas[i]
        jac = pin.computeFrameJacobian(self._models[i], data, qp, fid, self._lwa)
        if not self._direct[i]:
            jac = jac[:, self.arms[i].perm]
        m = data.oMf[fid]
        return m.translation.copy(), m.rotation.copy(), jac

    def state(self, q: np.ndarray) -> CooperativeState:
        """Hands, relative and absolute pose (and their Jacobians, on use) at ``q`` (n1 + n2,) rad.

        The same quantities as ``dual_task.relative_pose``, ``dual_task.absolute_pose``,
        ``dual_task.relative_jacobian`` and ``dual_task.absolute_jacobian``, with fewer small-matrix
        operations (the controller runs this every period; ``.dot`` rather than ``@``:
        numpy's matmul ufunc costs 2.5 times the method on 3 x 3).
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            self.split(q)  # the shape error
        n1 = self.n1
        if self._direct[0] and self._direct[1]:  # hand() twice, without its calls
            lwa, (m1, m2), (d1, d2), (f1, f2) = self._lwa, self._models, self._datas, self._frames
            j1 = pin.computeFrameJacobian(m1, d1, q[:n1], f1, lwa)
            j2 = pin.computeFrameJacobian(m2, d2, q[n1:], f2, lwa)
            # One copy of each placement (homogeneous: a new 4 x 4) instead of two attribute
            # views and two copies; the positions are views into it, the rotations contiguous
            # copies (numpy's dot on a strided 3 x 3 view costs half as much again).
            h1, h2 = self._hands[0].homogeneous, self._hands[1].homogeneous
            p1, r1, p2, r2 = h1[:3, 3], h1[:3, :3].copy(), h2[:3, 3], h2[:3, :3].copy()
        else:
            p1, r1, j1 = self.hand(0, q[:n1])
            p2, r2, j2 = self.hand(1, q[n1:])
        r_r = r2.T.dot(r1)
        phi = pin.log3(r_r)
        a = half_rotation_axis(phi, r2)
        x, y, z = a
        if x * x + y * y + z * z > _A_MAX_SQ:  # |a| = tan(|phi|/4) grows with the angle
            check_relative_angle(phi)
        phi *= 0.5
        return CooperativeState(p1, r1, j1, p2, r2, j2, r_r, 0.5 * (p1 + p2),
                                r2.dot(pin.exp3(phi)), a)

    def elbow_index(self, i: int) -> int:
        """Index in ``q`` (n1 + n2,) of arm ``i``'s elbow (fourth joint, :func:`reach_chain`)."""
        return 3 if i == 0 else self.n1 + 3

    def reach_chain(self, i: int, elbow_range: tuple[float, float]
                    ) -> tuple[int, int, float, float]:
        """:func:`reach_chain` of arm ``i`` (0 or 1)."""
        return reach_chain(self._models[i], self.arms[i].tip_id, elbow_range)

    def fixed_joint_position(self, i: int, joint: int) -> list[float] | None:
        """World position (m, 3 floats) of pinocchio joint ``joint`` of arm ``i`` when no joint
        before it moves it (checked at two postures of each), else None."""
        model = self._models[i]
        data = model.createData()
        out = []
        for turn in (0.0, 1.0):
            q = pin.neutral(model)
            for j in model.supports[joint][1:-1]:
                q[model.joints[j].idx_q] = turn
            pin.forwardKinematics(model, data, q)
            out.append(data.oMi[joint].translation.tolist())
        return out[0] if math.dist(out[0], out[1]) < 1e-12 else None

    def joint_position(self, i: int, joint: int) -> list[float]:
        """World position (m, as 3 floats) of pinocchio joint ``joint`` of arm ``i`` at the
        joint angles of the last :meth:`state` or :meth:`hand` (its forward pass)."""
        view = self._joint_views.get((i, joint))
        if view is None:
            view = self._joint_views[(i, joint)] = self._datas[i].oMi[joint].translation
        out: list[float] = view.tolist()
        return out

    def task_rows(self, st: CooperativeState,
                  angular: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """Stacked Jacobian ``[R̄_2 J_r; J_a,v; K J_a,ω]`` (9 + k, n) at state ``st``.

        Rows: the relative twist in *world* axes (6: :attr:`CooperativeState.j_r`
        turned by ``R̄_2 = blockdiag(R_2, R_2)``; a task-priority level is unchanged by an
        orthonormal change of its rows' basis, and in world axes its coefficients are
        constant but for the lever), the absolute linear velocity (3) and ``K ω_a`` for
        the given (k, 3) ``angular`` rows ``K`` (an array or k rows of 3 floats; for
        example ``up`` for the yaw rate, or tilt rows). All of it is one product
        ``T · blockdiag(J_1, J_2)`` of the hands' Jacobians with a (9 + k, 12) matrix of
        eq. 5a-5b's coefficients on the columns ``(v_1, ω_1, v_2, ω_2)``:

        * relative: ``[I, 0, −I, [d]×]`` and ``[0, I, 0, −I]`` (``d = p_1 − p_2``),
        * absolute linear: ``[½ I, 0, ½ I, 0]``,
        * angular: ``K [0, B, 0, I − B]``; with ``B = ½ (I − [a]×)``
          (``dual_task.absolute_rotation_map``) a row ``k`` gives ``½ (k − k × a)`` and
          ``½ (k + k × a)``, in floats.
        """
        rows = angular.tolist() if isinstance(angular, np.ndarray) else angular
        k = len(rows)
        cached = self._t.get(k)
        if cached is None:
            t = np.zeros((9 + k, 12))
            eye = np.eye(3)
            t[0:3, 0:3] = t[3:6, 3:6] = eye
            t[0:3, 6:9] = t[3:6, 9:12] = -eye
            t[6:9, 0:3] = t[6:9, 6:9] = 0.5 * eye
            # flat indices of the entries set per step: [d]x, then per angular row its B and
            # I - B parts (one put instead of three block assignments)
            flat = [r * 12 + c for r in range(3) for c in range(9, 12)]
            for r in range(9, 9 + k):
                flat += [r * 12 + c for c in (3, 4, 5, 9, 10, 11)]
            cached = self._t[k] = (t, np.array(flat, dtype=np.intp))
        t, idx = cached
        x, y, z = st.d.tolist()
        values = [0.0, -z, y, z, 0.0, -x, -y, x, 0.0]
        ax, ay, az = st.a
        for kx, ky, kz in rows:
            cx, cy, cz = ky * az - kz * ay, kz * ax - kx * az, kx * ay - ky * ax
            values += (0.5 * (kx - cx), 0.5 * (ky - cy), 0.5 * (kz - cz),
                       0.5 * (kx + cx), 0.5 * (ky + cy), 0.5 * (kz + cz))
        t.put(idx, values)
        blocks = self._blocks
        n1 = self.n1
        blocks[0:6, :n1] = st.j1
        blocks[6:12, n1:] = st.j2
        return t.dot(blocks)
