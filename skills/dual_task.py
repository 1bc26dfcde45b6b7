"""Cooperative dual-task space of two hands: relative and absolute pose and their Jacobians.

Seed 004 (004_21fd4cf6308f1d5e.txt, §II-B) writes the cooperative variables of
two end effectors with poses ``x_1``, ``x_2`` (unit dual quaternions) as

* eq. 4: relative pose ``x_r = x_2* x_1`` and absolute pose ``x_a = x_2 x_{r/2}``,
  where ``x_{r/2}`` is half of the rotation angle of ``x_r`` about its axis and
  half of its translation (footnote 5: ``x_{r/2} = exp(½ log x_r)`` with the
  dual-quaternion logarithm ``log x = ½(φ n + ε p)``);
* eq. 5a/5b: their Jacobians from the arms' Jacobians, through Hamilton operators;
* Table I: the tilt of a body axis ``l_z = r k r*`` against a line ``l``.

**Formulation used here, and why it deviates.** The same variables are written
with rotation matrices and positions, and the Jacobians map joint velocities to
*twists* (linear velocity of a point, angular velocity; 6 rows) instead of
dual-quaternion derivatives (8 rows). The reasons: pinocchio gives geometric
(twist) Jacobians directly; an 8-row dual-quaternion Jacobian has rank 6 at most,
so its damped pseudo-inverse and the nullspace projectors of the task hierarchy
(:mod:`skills.task_priority`) would carry two structurally empty rows and
depend on how the unit-norm constraint is weighted; and a twist error has units
(m, rad) that the drift criteria (mm, degrees) use directly. The variables are
the same: ``tests/test_dual_task.py`` computes eq. 4 in dual-quaternion algebra
and checks the poses here against it, and checks every Jacobian by finite
differences. In this form, eq. 4 is

* relative pose: ``R_r = R_2ᵀ R_1``, ``p_r = R_2ᵀ (p_1 − p_2)`` (hand 1 in hand 2's frame);
* absolute pose: ``p_a = (p_1 + p_2) / 2`` (the translation of ``x_2 x_{r/2}``
  is ``p_2 + R_2 p_r / 2``, the midpoint) and ``R_a = R_2 exp(½ log R_r)``.

Twists. A hand's twist is ``(v, ω)``: the velocity (m/s) of the hand frame's
origin and the angular velocity (rad/s), both in world axes (pinocchio's
``LOCAL_WORLD_ALIGNED``). The relative twist is ``(ṗ_r, ω_r)`` in hand 2's axes,
with ``Ṙ_r = [ω_r]× R_r``; the absolute twist is ``(ṗ_a, ω_a)`` in world axes.

Grasp offsets. When two hands hold one object from opposite sides, their frames
face each other and ``R_r`` is a rotation by about π, where ``log R_r`` (and so
``R_a``) is ill-defined. Seed 004 (§II-C, eq. 7) maps grasps through constant
transforms; here each hand frame is post-multiplied by a constant offset
(:func:`grasp_offsets` gives the offsets that make both hand frames coincide
with the object frame, so that ``R_r ≈ I``, ``p_r ≈ 0`` and the absolute pose
is the object's pose).

Joint vectors are ``q = [q_1; q_2]`` with each arm's joints ordered as its
``ArmSpec.joints``; poses are in the world frame of both arms' models.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
import pinocchio as pin

#: Largest relative rotation angle (rad) for which the absolute orientation is defined:
#: at π the axis of ``log R_r`` flips sign, so the halfway rotation jumps.
MAX_RELATIVE_ANGLE = np.pi - 1e-3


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


def skew(v: np.ndarray) -> np.ndarray:
    """The (3, 3) cross-product matrix ``[v]×`` of a (3,) vector, so ``[v]× w = v × w``."""
    x, y, z = v.tolist()  # Python floats: cheaper than nine numpy scalar look-ups
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def offset_frame(
    p: np.ndarray, r: np.ndarray, jac: np.ndarray, g_p: np.ndarray, g_r: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose and Jacobian of a frame fixed to a hand at offset ``(g_p, g_r)`` in the hand's frame.

    Parameters
    ----------
    p : (3,) ndarray, m
        Hand position, world frame.
    r : (3, 3) ndarray
        Hand rotation.
    jac : (6, n) ndarray
        Hand Jacobian, rows ``(v, ω)`` in world axes at the hand origin (m/rad, rad/rad).
    g_p : (3,) ndarray, m
        Offset position in the hand frame.
    g_r : (3, 3) ndarray
        Offset rotation in the hand frame.

    Returns
    -------
    p', r', jac' : (3,), (3, 3), (6, n) ndarray
        ``p + r g_p``, ``r g_r`` and the Jacobian at the new origin (``v' = v + ω × r g_p``).
    """
    arm = r @ g_p
    out = jac.copy()
    out[:3] -= skew(arm) @ jac[3:]
    return p + arm, r @ g_r, out


def grasp_offsets(
    hands: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    obj: tuple[np.ndarray, np.ndarray],
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Offsets ``(g_p, g_r)`` per hand that map each hand frame onto the object frame.

    ``hands`` are the two hands' ``(position (3,) m, rotation (3, 3))`` in the world
    and ``obj`` the object's; returns ``T_i⁻¹ T_obj`` for each hand as (position, rotation).
    """
    p_o, r_o = np.asarray(obj[0], dtype=float), np.asarray(obj[1], dtype=float)
    out = []
    for p, r in hands:
        r = np.asarray(r, dtype=float)
        out.append((r.T @ (p_o - np.asarray(p, dtype=float)), r.T @ r_o))
    return out[0], out[1]


def relative_pose(
    p1: np.ndarray, r1: np.ndarray, p2: np.ndarray, r2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Relative pose ``x_r = x_2* x_1`` (seed 004 eq. 4): hand 1 in hand 2's frame.

    Returns ``p_r = R_2ᵀ (p_1 − p_2)`` (3,) in m and ``R_r = R_2ᵀ R_1`` (3, 3).
    """
    return r2.T @ (p1 - p2), r2.T @ r1


def absolute_pose(
    p1: np.ndarray, r1: np.ndarray, p2: np.ndarray, r2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Absolute pose ``x_a = x_2 x_{r/2}`` (seed 004 eq. 4 and footnote 5).

    Returns ``p_a = (p_1 + p_2) / 2`` (3,) in m and ``R_a = R_2 exp(½ log(R_2ᵀ R_1))`` (3, 3).
    ValueError when the hands' relative rotation is within 1e-3 rad of π (see module
    docstring: use grasp offsets).
    """
    phi = np.asarray(pin.log3(r2.T @ r1))
    _check_relative_angle(phi)
    return 0.5 * (p1 + p2), r2 @ np.asarray(pin.exp3(0.5 * phi))


def relative_jacobian(
    p1: np.ndarray, jac1: np.ndarray, p2: np.ndarray, r2: np.ndarray, jac2: np.ndarray
) -> np.ndarray:
    """Relative-pose Jacobian (seed 004 eq. 5a), twist form: (6, n1 + n2).

    Rows are ``(ṗ_r, ω_r)`` in hand 2's axes (see module docstring); ``jac1``,
    ``jac2`` (6, n_i) are the hands' world-axes Jacobians at their origins ``p1``,
    ``p2`` (m); ``r2`` is hand 2's rotation. With ``d = p_1 − p_2``:
    ``ṗ_r = R_2ᵀ (v_1 − v_2 + [d]× ω_2)`` and ``ω_r = R_2ᵀ (ω_1 − ω_2)``.
    """
    n1 = jac1.shape[1]
    out = np.empty((6, n1 + jac2.shape[1]))
    rt = r2.T
    out[:3, :n1] = rt @ jac1[:3]
    out[3:, :n1] = rt @ jac1[3:]
    out[:3, n1:] = rt @ (skew(p1 - p2) @ jac2[3:] - jac2[:3])
    out[3:, n1:] = -(rt @ jac2[3:])
    return out


def half_rotation_axis(phi: Sequence[float], r2: np.ndarray) -> tuple[float, float, float]:
    """The vector ``a = R_2 u``, ``u = tan(|φ|/4) φ/|φ|``, of :func:`absolute_rotation_map` (3
    floats) for the relative rotation vector ``φ = log(R_2ᵀ R_1)`` (3 floats, rad) and hand
    2's rotation ``r2`` (3, 3); zero when ``φ`` is."""
    x, y, z = phi
    n = math.sqrt(x * x + y * y + z * z)
    if n == 0.0:
        return 0.0, 0.0, 0.0
    k = math.tan(0.25 * n) / n
    a, b, c = r2.dot((x * k, y * k, z * k)).tolist()
    return a, b, c


def absolute_rotation_map(r1: np.ndarray, r2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Absolute rotation ``R_a`` and the (3, 3) map ``B`` with ``ω_a = ω_2 + B (ω_1 − ω_2)``.

    ``R_a = R_2 R_h`` with ``R_h = exp(φ/2)``, ``φ = log(R_2ᵀ R_1)``, so ``R_r = R_h R_h``
    and ``R_1 = R_a R_h``. The body rates: ``Ω_r = R_1ᵀ (ω_1 − ω_2) = (I + R_hᵀ) Ω_h``, so
    ``ω_a = ω_2 + R_a Ω_h`` gives ``B = R_a (I + R_hᵀ)⁻¹ R_1ᵀ = R_a (I + R_h)⁻¹ R_aᵀ``.
    For a rotation by ``θ`` about the unit ``k``, ``(I + R)⁻¹ = ½ (I − tan(θ/2) [k]×)``
    (on the eigenvalues: ``1/(1 + e^{iθ}) = ½ (1 − i tan(θ/2))``), and ``R_a`` (like
    ``R_2``) maps ``φ``'s axis as ``R_2`` does, so

        ``B = ½ (I − [a]×)``,  ``a = R_2 u``,  ``u = tan(|φ|/4) φ/|φ|``

    (:func:`half_rotation_axis`). Near ``R_r = I``, ``B ≈ I/2``. It equals
    ``½ R_a J_exp(φ/2) J_log(R_r) R_1ᵀ`` from pinocchio's right Jacobians of exp3 and
    log3 (``tests/test_dual_task.py``), at a fraction of the cost.
    """
    r_r = r2.T @ r1
    phi = np.asarray(pin.log3(r_r))
    _check_relative_angle(phi)
    r_a = r2 @ np.asarray(pin.exp3(0.5 * phi))
    return r_a, 0.5 * (np.eye(3) - skew(np.array(half_rotation_axis(phi.tolist(), r2))))


def absolute_jacobian(
    r1: np.ndarray, jac1: np.ndarray, r2: np.ndarray, jac2: np.ndarray
) -> np.ndarray:
    """Absolute-pose Jacobian (seed 004 eq. 5b), twist form: (6, n1 + n2).

    Rows are ``(ṗ_a, ω_a)`` in world axes; ``ṗ_a = (v_1 + v_2)/2`` and
    ``ω_a = B ω_1 + (I − B) ω_2`` with ``B`` from :func:`absolute_rotation_map`.
    """
    _, b = absolute_rotation_map(r1, r2)
    n1 = jac1.shape[1]
    out = np.empty((6, n1 + jac2.shape[1]))
    out[:3, :n1] = 0.5 * jac1[:3]
    out[:3, n1:] = 0.5 * jac2[:3]
    out[3:, :n1] = b @ jac1[3:]
    out[3:, n1:] = (np.eye(3) - b) @ jac2[3:]
    return out


def tilt_basis(up: np.ndarray) -> np.ndarray:
    """(2, 3): two orthonormal rows perpendicular to the unit vector ``up``."""
    u = np.asarray(up, dtype=float) / np.linalg.norm(up)
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1)
    return np.vstack([e1, np.cross(u, e1)])


def tilt(r_a: np.ndarray, axis: np.ndarray, up: np.ndarray,
         basis: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Tilt of an object's axis against a line (seed 004 Table I, "Rel/Abs tilt").

    Parameters
    ----------
    r_a : (3, 3) ndarray
        Object (absolute) rotation.
    axis : (3,) ndarray
        Unit axis in the object frame that should point along ``up`` (``k̂`` in seed 004).
    up : (3,) ndarray
        Unit line direction ``l`` in the world (usually ``(0, 0, 1)``).
    basis : (2, 3) ndarray, optional
        ``tilt_basis(up)``, when the caller has it already.

    Returns
    -------
    y : (2,) ndarray
        Components of ``l_z = R_a axis`` across ``up`` (:func:`tilt_basis` rows); zero when level.
    angle : float
        ``φ = arccos(⟨l_z, l⟩)`` in rad.
    """
    lz = r_a.dot(axis)
    e = tilt_basis(up) if basis is None else basis
    return e.dot(lz), math.acos(min(max(float(lz.dot(up)), -1.0), 1.0))


def tilt_jacobian(r_a: np.ndarray, axis: np.ndarray, up: np.ndarray,
                  jac_angular: np.ndarray, basis: np.ndarray | None = None) -> np.ndarray:
    """(2, n) Jacobian of :func:`tilt`'s ``y``: ``ẏ = E (ω_a × l_z) = −E [l_z]× J_ω q̇``.

    ``jac_angular`` (3, n) is the angular part of the absolute Jacobian. Seed 004's
    Table I gives the 1-row form ``−2 (l − l_z)ᵀ J``; the two rows here keep full
    rank at ``l_z = l``, where the 1-row form vanishes.
    """
    e = tilt_basis(up) if basis is None else basis
    return -(e.dot(skew(r_a.dot(axis)))).dot(jac_angular)


def _check_relative_angle(phi: np.ndarray) -> None:
    angle = float(np.linalg.norm(phi))
    if angle > MAX_RELATIVE_ANGLE:
        raise ValueError(
            f"relative rotation of the hands: expected an angle below {MAX_RELATIVE_ANGLE:.4f} "
            f"rad, got {angle:.4f} rad; the absolute orientation is undefined there: give "
            f"the hands grasp offsets onto the object frame (dual_task.grasp_offsets)")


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
    absolute pose ``p_a, r_a`` and ``a`` (3 floats, :func:`half_rotation_axis`). Computed
    on first use: ``d = p1 − p2``, the relative position ``p_r``, the map ``b`` (3, 3) of
    :func:`absolute_rotation_map`, and the Jacobians ``j_r`` and ``j_a`` (6, n1 + n2)
    (twist rows as in :func:`relative_jacobian` and :func:`absolute_jacobian`; the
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
        """Relative position (3,) m, hand 1 in hand 2's frame (:func:`relative_pose`)."""
        if self._p_r is None:
            self._p_r = self.r2.T.dot(self.d)
        return self._p_r

    @property
    def b(self) -> np.ndarray:
        """The map (3, 3) of :func:`absolute_rotation_map`: ``½ (I − [a]×)``."""
        if self._b is None:
            self._b = 0.5 * (np.eye(3) - skew(np.array(self.a)))
        return self._b

    @property
    def j_r(self) -> np.ndarray:
        """Relative Jacobian (6, n1 + n2), seed 004 eq. 5a (:func:`relative_jacobian`)."""
        if self._j_r is None:
            self._j_r = relative_jacobian(self.p1, self.j1, self.p2, self.r2, self.j2)
        return self._j_r

    @property
    def j_a(self) -> np.ndarray:
        """Absolute Jacobian (6, n1 + n2), seed 004 eq. 5b (:func:`absolute_jacobian`)."""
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

        The same quantities as :func:`relative_pose`, :func:`absolute_pose`,
        :func:`relative_jacobian` and :func:`absolute_jacobian`, with fewer small-matrix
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
        x, y, z = phi.tolist()
        angle_sq = x * x + y * y + z * z
        if angle_sq > MAX_RELATIVE_ANGLE * MAX_RELATIVE_ANGLE:
            _check_relative_angle(phi)
        # a = R_2 u of half_rotation_axis, from R_2 phi (one product instead of a tuple's)
        if angle_sq > 0.0:
            n = math.sqrt(angle_sq)
            k = math.tan(0.25 * n) / n
            ax, ay, az = r2.dot(phi).tolist()
            a = (ax * k, ay * k, az * k)
        else:
            a = (0.0, 0.0, 0.0)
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
          (:func:`absolute_rotation_map`) a row ``k`` gives ``½ (k − k × a)`` and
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
