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

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import Pose
from forethought.skills.kinematics import (
    ArmKinematics,
    carried_mass,
    kinematics_for,
    quat_to_matrix,
    reach_bounds,
    reach_gap,
    yaw_of,
)
from forethought.skills.posture import grasp_rotation, solver_for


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


def _wrist_distance(kin, bounds, q):
    """Distance (m) of the bounds' wrist point from their shoulder point at posture q."""
    p, r = kin.fk(q)
    return float(np.linalg.norm(p + r @ bounds.wrist - bounds.shoulder))


def test_iiwa_reach_bounds_are_the_elbow_law_of_cosines():
    """On the iiwa (a spherical wrist, joints in line) the wrist-shoulder distance is set by
    the elbow alone: sqrt(a² + b² + 2ab cos q4), smallest at q4's limit, largest at 0."""
    kin = kinematics_for(load_embodiment("iiwa_wsg50"))["arm"]
    b = reach_bounds(kin)
    assert b is not None
    assert (b.shoulder_joint, b.wrist_joint) == ("lbr_iiwa_joint_2", "lbr_iiwa_joint_6")
    model = kin.model
    a = np.linalg.norm(model.jointPlacements[3].translation)
    a += np.linalg.norm(model.jointPlacements[4].translation)  # joint 2 -> joint 4
    c = np.linalg.norm(model.jointPlacements[5].translation)
    c += np.linalg.norm(model.jointPlacements[6].translation)  # joint 4 -> joint 6
    lim = min(abs(kin.lower[3]), abs(kin.upper[3]))
    assert b.low == pytest.approx(np.sqrt(a * a + c * c + 2 * a * c * np.cos(lim)), abs=2e-4)
    assert b.high == pytest.approx(a + c, abs=2e-4)


def test_reach_bounds_hold_on_a_robot_they_were_not_tuned_on(tmp_path):
    """The Panda on a pedestal, turned (tests/test_fourth_robot.py): every random posture keeps
    the wrist point inside the bounds; a pose just inside is solved, one beyond is refused."""
    from test_fourth_robot import write_variant

    emb = load_embodiment(write_variant(tmp_path))
    kin = kinematics_for(emb)["arm"]
    b = reach_bounds(kin)
    assert b is not None
    assert b.shoulder_joint == "panda_joint2" and b.wrist_joint == "panda_joint7"
    rng = np.random.default_rng(11)
    d = [_wrist_distance(kin, b, rng.uniform(kin.lower, kin.upper)) for _ in range(500)]
    assert b.low - 1e-9 <= min(d) and max(d) <= b.high + 1e-9
    assert max(d) > b.high - 0.05  # and the sampled range is not a loose over-estimate
    # A top-down pose whose wrist point lies 5 mm inside, then 30 mm beyond, the far end.
    rot = grasp_rotation(0.4)
    bearing = np.array([np.cos(0.25), np.sin(0.25), 0.0])
    solver = solver_for(kin)
    home = np.array(emb.arm("arm").home)
    for extra, ok in ((-0.005, True), (0.03, False)):
        # wrist = tip + rot @ wrist_local; choose the tip so the wrist sits along the bearing
        # at the shoulder's height, high + extra from the shoulder.
        wrist = b.shoulder + (b.high + extra) * bearing
        tip = wrist - rot @ b.wrist
        assert reach_gap(b, tip, rot) == pytest.approx(extra, abs=1e-9)
        res = solver.final_posture(home, tip, rot)
        assert res.success == ok, res.message
        if not ok:
            assert res.solver == "" and "beyond the arm's reach" in res.message
