"""skills.dual_task: eq. 4 against dual-quaternion algebra, every Jacobian by finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from forethought.architecture.bench_controller import dual_iiwa_config
from forethought.architecture.embodiment import load_embodiment
from forethought.skills.dual_arm import DualArm
from forethought.skills.dual_task import (
    absolute_jacobian,
    absolute_pose,
    absolute_rotation_map,
    grasp_offsets,
    relative_jacobian,
    relative_pose,
    tilt,
    tilt_jacobian,
)
from forethought.skills.kinematics import kinematics_for


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """(robot, arm 1, arm 2) for dual_panda and a two-iiwa cell it was not tuned on."""
    folder = tmp_path_factory.mktemp("dual_iiwa")
    return [(load_embodiment("dual_panda"), "left", "right"),
            (load_embodiment(dual_iiwa_config(folder)), "a", "b")]


def _dual(robot, a1, a2) -> DualArm:
    k = kinematics_for(robot)
    return DualArm(k[a1], k[a2])


def _random_q(dual: DualArm, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(dual.lower + 0.1, dual.upper - 0.1)


def _random_offset(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return rng.uniform(-0.15, 0.15, 3), np.asarray(pin.exp3(rng.uniform(-1.0, 1.0, 3)))


# ---------------------------------------------------------------- dual quaternions

def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of quaternions (w, x, y, z)."""
    w1, v1 = a[0], a[1:]
    w2, v2 = b[0], b[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def _qconj(a: np.ndarray) -> np.ndarray:
    return np.concatenate([[a[0]], -a[1:]])


def _dq(p: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit dual quaternion x = r + ½ ε p r (seed 004 eq. 3) of position p, rotation r."""
    q = pin.Quaternion(r)
    rq = np.array([q.w, q.x, q.y, q.z])
    return rq, 0.5 * _qmul(np.concatenate([[0.0], p]), rq)


def _dqmul(a, b):
    return _qmul(a[0], b[0]), _qmul(a[0], b[1]) + _qmul(a[1], b[0])


def _dqconj(a):
    return _qconj(a[0]), _qconj(a[1])


def _dq_pose(x) -> tuple[np.ndarray, np.ndarray]:
    """(position, rotation) of a unit dual quaternion: p = 2 D(x) P(x)*."""
    p = 2.0 * _qmul(x[1], _qconj(x[0]))[1:]
    w, v = x[0][0], x[0][1:]
    return p, np.asarray(pin.Quaternion(w, *v).toRotationMatrix())


def _dq_half(x):
    """x_{r/2} = exp(½ log x) with the dual-quaternion log ½(φ n + ε p) (seed 004 footnote 5)."""
    if x[0][0] < 0.0:
        # x and -x are the same pose; the log of the one with w >= 0 is the shorter rotation
        # (angle <= π), which is what "half of the angle φ_r" of eq. 4 means.
        x = (-x[0], -x[1])
    p, _ = _dq_pose(x)
    w, v = x[0][0], x[0][1:]
    angle = 2.0 * np.arctan2(np.linalg.norm(v), w)
    axis = v / np.linalg.norm(v)
    r_half = np.concatenate([[np.cos(angle / 4)], np.sin(angle / 4) * axis])
    # exp(P + ε D) for pure P, D: r + ε D r, with D = p/4 (half of log's dual part p/2).
    return r_half, _qmul(np.concatenate([[0.0], p / 4.0]), r_half)


def test_poses_equal_dual_quaternion_eq4():
    rng = np.random.default_rng(11)
    for _ in range(50):
        p1, p2 = rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)
        r1 = np.asarray(pin.exp3(rng.uniform(-2, 2, 3)))
        r2 = np.asarray(pin.exp3(rng.uniform(-2, 2, 3)))
        if np.linalg.norm(pin.log3(r2.T @ r1)) > 3.0:
            continue
        x1, x2 = _dq(p1, r1), _dq(p2, r2)
        xr = _dqmul(_dqconj(x2), x1)
        xa = _dqmul(x2, _dq_half(xr))
        pr, rr = relative_pose(p1, r1, p2, r2)
        pa, ra = absolute_pose(p1, r1, p2, r2)
        np.testing.assert_allclose(pr, _dq_pose(xr)[0], atol=1e-12)
        np.testing.assert_allclose(rr, _dq_pose(xr)[1], atol=1e-12)
        np.testing.assert_allclose(pa, _dq_pose(xa)[0], atol=1e-12)
        np.testing.assert_allclose(ra, _dq_pose(xa)[1], atol=1e-12)
        # Table I's line l_z = r k r* is the third column of the absolute rotation.
        lz = _qmul(_qmul(xa[0], np.array([0, 0, 0, 1.0])), _qconj(xa[0]))[1:]
        np.testing.assert_allclose(lz, ra[:, 2], atol=1e-12)


def test_absolute_pose_refuses_opposed_hands():
    r1 = np.asarray(pin.exp3(np.array([0.0, np.pi, 0.0])))
    with pytest.raises(ValueError, match="grasp offsets"):
        absolute_pose(np.zeros(3), r1, np.ones(3), np.eye(3))


def test_absolute_rotation_map_closed_form_equals_pinocchio_jacobians():
    """B = 1/2 (I - [R_2 u]x), u = tan(|phi|/4) phi/|phi| (the controller's form) against
    B = 1/2 R_a J_exp(phi/2) J_log(R_r) R_1^T from pinocchio's exp3/log3 Jacobians, for
    relative rotations from 0 up to near pi, and against a finite difference of R_a."""
    rng = np.random.default_rng(5)
    for angle in (0.0, 1e-9, 0.3, 1.5, 2.5, 3.1):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        r2 = np.asarray(pin.exp3(rng.uniform(-2, 2, 3)))
        r1 = r2 @ np.asarray(pin.exp3(angle * axis))
        r_a, b = absolute_rotation_map(r1, r2)
        phi = np.asarray(pin.log3(r2.T @ r1))
        ref = 0.5 * r_a @ np.asarray(pin.Jexp3(0.5 * phi)) @ np.asarray(pin.Jlog3(r2.T @ r1)) \
            @ r1.T
        np.testing.assert_allclose(b, ref, atol=1e-9)
        # omega_a = omega_2 + B (omega_1 - omega_2): turn hand 1 alone by a small rotation
        w1, h = rng.normal(size=3), 1e-6
        r_a2, _ = absolute_rotation_map(np.asarray(pin.exp3(h * w1)) @ r1, r2)
        np.testing.assert_allclose(np.asarray(pin.log3(r_a2 @ r_a.T)) / h, b @ w1, atol=1e-5)


# ---------------------------------------------------------------- Jacobians

def _fd_twists(dual: DualArm, q: np.ndarray, h: float = 1e-6):
    """Central finite differences of (p_r, R_r) and (p_a, R_a): two (6, n) matrices."""
    jr = np.empty((6, dual.n))
    ja = np.empty((6, dual.n))
    for j in range(dual.n):
        dq = np.zeros(dual.n)
        dq[j] = h
        sp, sm = dual.state(q + dq), dual.state(q - dq)
        jr[:3, j] = (sp.p_r - sm.p_r) / (2 * h)
        jr[3:, j] = pin.log3(sp.r_r @ sm.r_r.T) / (2 * h)
        ja[:3, j] = (sp.p_a - sm.p_a) / (2 * h)
        ja[3:, j] = pin.log3(sp.r_a @ sm.r_a.T) / (2 * h)
    return jr, ja


@pytest.mark.parametrize("which", [0, 1], ids=["dual_panda", "dual_iiwa"])
def test_cooperative_jacobians_match_finite_differences(robots, which):
    robot, a1, a2 = robots[which]
    rng = np.random.default_rng(5 + which)
    dual = _dual(robot, a1, a2)
    checked = 0
    while checked < 6:
        q = _random_q(dual, rng)
        offsets = (_random_offset(rng), _random_offset(rng)) if checked % 2 else None
        dual.set_offsets(offsets or ((np.zeros(3), np.eye(3)), (np.zeros(3), np.eye(3))))
        st = dual.state(q)
        if np.linalg.norm(pin.log3(st.r_r)) > 2.8:
            continue  # too near the π where the absolute orientation is undefined
        jr, ja = _fd_twists(dual, q)
        np.testing.assert_allclose(st.j_r, jr, atol=1e-6)
        np.testing.assert_allclose(st.j_a, ja, atol=1e-6)
        # The pure functions give the same as the fused DualArm.state.
        _, _, j1 = dual.hand(0, q[:dual.n1])
        _, _, j2 = dual.hand(1, q[dual.n1:])
        np.testing.assert_allclose(relative_jacobian(st.p1, j1, st.p2, st.r2, j2), st.j_r,
                                   atol=1e-12)
        np.testing.assert_allclose(absolute_jacobian(st.r1, j1, st.r2, j2), st.j_a, atol=1e-12)
        pa, ra = absolute_pose(st.p1, st.r1, st.p2, st.r2)
        np.testing.assert_allclose(pa, st.p_a, atol=1e-12)
        np.testing.assert_allclose(ra, st.r_a, atol=1e-12)
        checked += 1


def test_hand_offsets_move_the_frame_and_its_jacobian(robots):
    robot, a1, a2 = robots[0]
    rng = np.random.default_rng(2)
    dual = _dual(robot, a1, a2)
    q = _random_q(dual, rng)
    bare = dual.state(q)
    g = (_random_offset(rng), _random_offset(rng))
    dual.set_offsets(g)
    st = dual.state(q)
    np.testing.assert_allclose(st.p1, bare.p1 + bare.r1 @ g[0][0], atol=1e-12)
    np.testing.assert_allclose(st.r2, bare.r2 @ g[1][1], atol=1e-12)
    # Offsets onto one object frame: the hands coincide there, the absolute pose is the object's.
    obj = (np.array([0.3, 0.1, 0.2]), np.asarray(pin.exp3(np.array([0.1, -0.2, 0.3]))))
    dual.set_offsets(grasp_offsets(((bare.p1, bare.r1), (bare.p2, bare.r2)), obj))
    st = dual.state(q)
    np.testing.assert_allclose(st.p_r, 0.0, atol=1e-12)
    np.testing.assert_allclose(st.r_r, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(st.p_a, obj[0], atol=1e-12)
    np.testing.assert_allclose(st.r_a, obj[1], atol=1e-12)


def test_tilt_and_its_jacobian(robots):
    robot, a1, a2 = robots[1]
    rng = np.random.default_rng(9)
    dual = _dual(robot, a1, a2)
    up = np.array([0.0, 0.0, 1.0])
    axis = np.array([0.0, 0.0, 1.0])
    for _ in range(4):
        q = _random_q(dual, rng)
        st = dual.state(q)
        if np.linalg.norm(pin.log3(st.r_r)) > 2.8:
            continue
        y, angle = tilt(st.r_a, axis, up)
        assert angle == pytest.approx(np.arccos(st.r_a[2, 2]), abs=1e-12)
        assert np.linalg.norm(y) == pytest.approx(np.sin(angle), abs=1e-12)
        jt = tilt_jacobian(st.r_a, axis, up, st.j_a[3:])
        h = 1e-6
        for j in range(dual.n):
            dq = np.zeros(dual.n)
            dq[j] = h
            fd = (tilt(dual.state(q + dq).r_a, axis, up)[0]
                  - tilt(dual.state(q - dq).r_a, axis, up)[0]) / (2 * h)
            np.testing.assert_allclose(jt[:, j], fd, atol=1e-6)


def test_state_checks_q_shape(robots):
    robot, a1, a2 = robots[0]
    with pytest.raises(ValueError, match=r"q: expected shape \(14,\)"):
        _dual(robot, a1, a2).state(np.zeros(7))


@pytest.mark.parametrize("which", [0, 1], ids=["dual_panda", "dual_iiwa"])
def test_task_rows_are_the_cooperative_jacobians_stacked(robots, which):
    """DualArm.task_rows (the controller's one product) against j_r and j_a (checked by
    finite differences above): relative rows turned into world axes, absolute linear rows,
    and K times the absolute angular rows."""
    robot, a1, a2 = robots[which]
    rng = np.random.default_rng(21 + which)
    dual = _dual(robot, a1, a2)
    for _ in range(4):
        dual.set_offsets((_random_offset(rng), _random_offset(rng)))
        st = dual.state(_random_q(dual, rng))
        if np.linalg.norm(pin.log3(st.r_r)) > 2.8:
            continue
        for k in (0, 1, 3):
            angular = rng.normal(size=(k, 3))
            rows = dual.task_rows(st, angular)
            assert rows.shape == (9 + k, dual.n)
            np.testing.assert_allclose(rows[:3], st.r2 @ st.j_r[:3], atol=1e-12)
            np.testing.assert_allclose(rows[3:6], st.r2 @ st.j_r[3:], atol=1e-12)
            np.testing.assert_allclose(rows[6:9], st.j_a[:3], atol=1e-12)
            np.testing.assert_allclose(rows[9:], angular @ st.j_a[3:], atol=1e-12)


def test_reach_chain_is_the_law_of_cosines_for_the_iiwa(robots):
    """The iiwa's links between shoulder, elbow and wrist are collinear at zero: the
    shoulder-wrist distance is sqrt(a² + b² + 2ab cos θ) with a, b the upper arm and the
    forearm; reach_chain samples it by forward kinematics over the elbow's range."""
    robot, a1, a2 = robots[1]
    dual = _dual(robot, a1, a2)
    model = dual.arms[0].model
    chain = list(model.supports[model.frames[dual.arms[0].tip_id].parentJoint])
    length = [float(np.linalg.norm(model.jointPlacements[j].translation)) for j in chain[3:-1]]
    a, b = length[0] + length[1], length[2] + length[3]
    shoulder, wrist, near, far = dual.reach_chain(0, (-1.5, 1.5))
    assert (shoulder, wrist) == (chain[2], chain[-2])
    assert far == pytest.approx(a + b, abs=1e-9)  # stretched (0 is among the samples)
    assert near == pytest.approx(np.sqrt(a * a + b * b + 2 * a * b * np.cos(1.5)), abs=1e-9)
    assert dual.fixed_joint_position(0, shoulder) is not None  # joint 1 turns about it
    assert dual.fixed_joint_position(0, wrist) is None
