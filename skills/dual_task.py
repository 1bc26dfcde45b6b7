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
``ArmSpec.joints``; poses are in the world frame of both arms' models. The two arms
as one system, evaluating all of this per control period, are
:class:`skills.dual_arm.DualArm` and its :class:`~skills.dual_arm.CooperativeState`.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

#: Largest relative rotation angle (rad) for which the absolute orientation is defined:
#: at π the axis of ``log R_r`` flips sign, so the halfway rotation jumps.
MAX_RELATIVE_ANGLE = np.pi - 1e-3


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
    check_relative_angle(phi)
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


def half_rotation_axis(phi: np.ndarray, r2: np.ndarray) -> tuple[float, float, float]:
    """The vector ``a = R_2 u``, ``u = tan(|φ|/4) φ/|φ|``, of :func:`absolute_rotation_map` (3
    floats) for the relative rotation vector ``φ = log(R_2ᵀ R_1)`` (3,) rad and hand 2's
    rotation ``r2`` (3, 3); zero when ``φ`` is."""
    x, y, z = r2.dot(phi).tolist()
    n = math.sqrt(x * x + y * y + z * z)  # |R_2 phi| = |phi|
    if n == 0.0:
        return 0.0, 0.0, 0.0
    k = math.tan(0.25 * n) / n
    return x * k, y * k, z * k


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
    check_relative_angle(phi)
    r_a = r2 @ np.asarray(pin.exp3(0.5 * phi))
    return r_a, 0.5 * (np.eye(3) - skew(np.array(half_rotation_axis(phi, r2))))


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


def check_relative_angle(phi: np.ndarray) -> None:
    """ValueError when the relative rotation vector ``phi`` (3,) rad is too close to π."""
    angle = float(np.linalg.norm(phi))
    if angle > MAX_RELATIVE_ANGLE:
        raise ValueError(
            f"relative rotation of the hands: expected an angle below {MAX_RELATIVE_ANGLE:.4f} "
            f"rad, got {angle:.4f} rad; the absolute orientation is undefined there: give "
            f"the hands grasp offsets onto the object frame (dual_task.grasp_offsets)")
