"""skills.kinematics: pinocchio FK against PyBullet, Jacobian, DLS IK, joint order, caching."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pinocchio as pin
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient
from skills_support import panda, random_q

from forethought.architecture.interfaces import Pose
from forethought.skills.kinematics import (
    ArmKinematics,
    carried_mass,
    kinematics_for,
    quat_to_matrix,
    yaw_of,
)


@pytest.fixture(scope="module")
def emb():
    return panda()


@pytest.fixture(scope="module")
def kin(emb):
    return kinematics_for(emb)["arm"]


@pytest.fixture(scope="module")
def bullet(emb):
    """A PyBullet DIRECT world with the Panda at its base pose: (client, body, joint ids, links)."""
    client = BulletClient(connection_mode=pybullet.DIRECT)
    base = emb.models[0].base_pose
    body = client.loadURDF(emb.models[0].urdf, base.position, base.orientation, useFixedBase=True)
    joints, links = {}, {}
    for j in range(client.getNumJoints(body)):
        info = client.getJointInfo(body, j)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    yield client, body, joints, links
    client.disconnect()


def _bullet_pose(bullet, arm, q, link):
    client, body, joints, links = bullet
    for name, v in zip(arm.joints, q, strict=True):
        client.resetJointState(body, joints[name], float(v))
    s = client.getLinkState(body, links[link], computeForwardKinematics=True)
    return np.array(s[4]), quat_to_matrix(s[5])


def test_fk_matches_pybullet_for_random_postures(emb, kin, bullet):
    rng = np.random.default_rng(7)
    arm = emb.arm("arm")
    for _ in range(25):
        q = random_q(emb, rng)
        p, r = kin.fk(q)
        pb, rb = _bullet_pose(bullet, arm, q, arm.tip_frame)
        np.testing.assert_allclose(p, pb, atol=1e-6)
        np.testing.assert_allclose(r, rb, atol=1e-6)
        # Other frames too (the finger links are clearance points).
        pf = kin.frame_positions(q, ["panda_hand"])[0]
        np.testing.assert_allclose(pf, _bullet_pose(bullet, arm, q, "panda_hand")[0], atol=1e-6)


def test_home_tip_points_down_in_front_of_the_base(emb, kin):
    p, r = kin.fk(np.array(emb.arm("arm").home))
    assert p[2] > 0.2, "the home tip is above the table"
    np.testing.assert_allclose(r[:, 2], [0.0, 0.0, -1.0], atol=1e-3)


def test_jacobian_matches_finite_differences(emb, kin):
    rng = np.random.default_rng(3)
    q = random_q(emb, rng)
    jac = kin.jacobian(q)
    assert jac.shape == (6, 7)
    h = 1e-6
    p0, r0 = kin.fk(q)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        p1, r1 = kin.fk(q + dq)
        np.testing.assert_allclose((p1 - p0) / h, jac[:3, i], atol=1e-5)
        # Angular column: r1 = exp([w] h) r0.
        w = (r1 @ r0.T - np.eye(3)) / h
        np.testing.assert_allclose([w[2, 1], w[0, 2], w[1, 0]], jac[3:, i], atol=1e-5)


def test_dls_ik_reaches_small_steps_within_limits(emb, kin):
    rng = np.random.default_rng(11)
    q0 = np.array(emb.arm("arm").home)
    p0, r0 = kin.fk(q0)
    times = []
    for _ in range(20):
        target = p0 + rng.uniform(-0.02, 0.02, 3)
        t = time.perf_counter()
        res = kin.ik_dls(q0, target, r0)
        times.append(time.perf_counter() - t)
        assert res.converged, res
        p, _ = kin.fk(res.q)
        assert np.linalg.norm(p - target) < 1e-4
        assert np.all(res.q >= kin.lower) and np.all(res.q <= kin.upper)
    print(f"\nDLS IK, 2 cm steps: median {np.median(times) * 1e3:.2f} ms")


def test_ik_position_only_and_unreachable_target(emb, kin):
    q0 = np.array(emb.arm("arm").home)
    p0, _ = kin.fk(q0)
    res = kin.ik_dls(q0, p0 + np.array([0.0, 0.03, 0.0]))
    assert res.converged and res.rotation_error == 0.0
    far = kin.ik_dls(q0, np.array([3.0, 0.0, 0.5]), max_iterations=30)
    assert not far.converged and far.position_error > 1.0


def test_joint_order_follows_the_arm_spec(emb, kin):
    arm = emb.arm("arm")
    perm = [6, 0, 5, 1, 4, 2, 3]

    def pick(values):
        return tuple(values[i] for i in perm)

    shuffled = dataclasses.replace(arm, joints=pick(arm.joints), lower=pick(arm.lower),
                                   upper=pick(arm.upper), velocity_limits=pick(arm.velocity_limits),
                                   effort_limits=pick(arm.effort_limits), home=pick(arm.home))
    emb2 = dataclasses.replace(emb, arms=(shuffled,))
    kin2 = ArmKinematics(emb2, "arm")
    q = random_q(emb, np.random.default_rng(5))
    np.testing.assert_allclose(kin2.fk(q[perm])[0], kin.fk(q)[0], atol=1e-12)
    np.testing.assert_allclose(kin2.jacobian(q[perm]), kin.jacobian(q)[:, perm], atol=1e-12)


def test_base_pose_is_applied(emb, kin):
    turn = (0.0, 0.0, float(np.sin(0.25)), float(np.cos(0.25)))
    moved = dataclasses.replace(emb.models[0], base_pose=Pose((0.0, 0.5, 0.1), turn))
    kin2 = ArmKinematics(dataclasses.replace(emb, models=(moved,)), "arm")
    q = np.array(emb.arm("arm").home)
    p, r = kin.fk(q)
    p2, r2 = kin2.fk(q)
    rz = quat_to_matrix(moved.base_pose.orientation)
    base = np.array(emb.models[0].base_pose.position)
    np.testing.assert_allclose(p2, rz @ (p - base) + [0.0, 0.5, 0.1], atol=1e-12)
    np.testing.assert_allclose(r2, rz @ r, atol=1e-12)


def test_kinematics_for_caches_per_arm(emb):
    a = kinematics_for(emb)
    b = kinematics_for(emb)
    assert set(a) == {"arm"} and a["arm"] is b["arm"]


def test_errors_name_what_is_wrong(emb, kin):
    with pytest.raises(KeyError, match="'leg'"):
        ArmKinematics(emb, "leg")
    bad = dataclasses.replace(emb.arm("arm"), joints=(*emb.arm("arm").joints[:6], "panda_joint99"))
    with pytest.raises(ValueError, match="panda_joint99"):
        ArmKinematics(dataclasses.replace(emb, arms=(bad,)), "arm")
    with pytest.raises(ValueError, match=r"expected shape \(7,\)"):
        kin.fk(np.zeros(6))


def test_quaternion_helpers():
    yaw = 0.7
    q = (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2))
    assert yaw_of(q) == pytest.approx(yaw)
    r = quat_to_matrix(q)
    np.testing.assert_allclose(r, [[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0],
                                   [0, 0, 1]], atol=1e-12)
    with pytest.raises(ValueError, match="non-zero"):
        quat_to_matrix((0, 0, 0, 0))


def test_wrist_mass_is_what_the_wrist_carries(emb, kin, bullet):
    client, body, _, links = bullet
    distal = ["panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_grasptarget"]
    expected = sum(client.getDynamicsInfo(body, links[n])[0] for n in distal)
    assert kin.wrist_mass == pytest.approx(expected)
    model = pin.buildModelFromUrdf(emb.models[0].urdf)
    assert carried_mass(model, "panda_finger_joint1") == pytest.approx(0.1)
    # A moving joint carries its own link and everything after it.
    assert carried_mass(model, "panda_joint7") == pytest.approx(
        expected + client.getDynamicsInfo(body, links["panda_link7"])[0])
    with pytest.raises(ValueError, match="not a joint"):
        carried_mass(model, "no_such_joint")
    with pytest.raises(ValueError, match="not a joint"):
        carried_mass(model, "panda_link7")  # a link, not a joint
