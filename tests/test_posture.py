"""skills.posture: casadi kinematics, the final-posture problem Pa and the bounce problem Pb."""

from __future__ import annotations

import itertools

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from skills_support import panda, random_q

from forethought.skills.kinematics import kinematics_for
from forethought.skills.motion import JointTrajectory
from forethought.skills.planning import clearance_bounds, path_clearance
from forethought.skills.posture import grasp_rotation, sample_bounds, solver_for, symbolic_frames


@pytest.fixture(scope="module")
def emb():
    return panda()


@pytest.fixture(scope="module")
def kin(emb):
    return kinematics_for(emb)["arm"]


@pytest.fixture(scope="module")
def solver(kin):
    s = solver_for(kin)
    print(f"\nposture solver built in {s.build_time * 1e3:.0f} ms")
    return s


def test_casadi_kinematics_match_pinocchio(emb, kin, solver):
    rng = np.random.default_rng(1)
    x = ca.SX.sym("q", kin.n)
    frames = ["panda_grasptarget", "panda_hand", "panda_leftfinger", "panda_link4"]
    fun = ca.Function("f", [x], [e for pr in symbolic_frames(kin, x, frames) for e in pr])
    for _ in range(20):
        q = random_q(emb, rng)
        pin.framesForwardKinematics(kin.model, kin.data, kin.to_pin(q))
        out = fun(q)
        for i, f in enumerate(frames):
            m = kin.data.oMf[kin.model.getFrameId(f)]
            np.testing.assert_allclose(np.array(out[2 * i]).ravel(), m.translation, atol=1e-12)
            np.testing.assert_allclose(np.array(out[2 * i + 1]), m.rotation, atol=1e-12)
        p, _ = solver.fk_function(q)
        np.testing.assert_allclose(np.array(p).ravel(), kin.fk(q)[0], atol=1e-12)


def test_grasp_rotation_points_down_with_yaw():
    r = grasp_rotation(0.0)
    np.testing.assert_allclose(r, np.diag([1.0, -1.0, -1.0]), atol=1e-15)
    r = grasp_rotation(np.pi / 2)
    np.testing.assert_allclose(r[:, 2], [0, 0, -1], atol=1e-15)
    np.testing.assert_allclose(r[:, 0], [0, 1, 0], atol=1e-15)  # x turned onto world y
    np.testing.assert_allclose(r[:, 1], [1, 0, 0], atol=1e-15)  # fingers close along world x


def test_final_posture_reaches_targets_within_limits(emb, kin, solver):
    rng = np.random.default_rng(2)
    q0 = np.array(emb.arm("arm").home)
    times = []
    for i in range(20):
        target = np.array([0.1, 0.0, 0.025 + 0.1 * (i % 2)]) + rng.uniform(-0.05, 0.05, 3)
        rot = grasp_rotation(rng.uniform(-1.0, 1.0))
        res = solver.final_posture(q0, target, rot, symmetric=False)
        times.append(res.solve_time)
        assert res.success and res.method == "nlp" and res.solver == "sqp", res.message
        p, r = kin.fk(res.q)
        assert np.linalg.norm(p - target) < 1e-3
        np.testing.assert_allclose(r, rot, atol=1e-3)
        assert np.all(res.q >= kin.lower - 1e-7) and np.all(res.q <= kin.upper + 1e-7)
    print(f"\nSQP final posture (Pa): median {np.median(times) * 1e3:.2f} ms, "
          f"max {np.max(times) * 1e3:.2f} ms over {len(times)} solves")


def test_final_posture_is_the_one_nearest_the_start(emb, kin, solver):
    """Pa's cost (eq. 6): no other feasible posture found from random starts is nearer θ0."""
    rng = np.random.default_rng(4)
    q0 = np.array(emb.arm("arm").home)
    target, rot = np.array([0.15, 0.1, 0.1]), grasp_rotation(0.3)
    best = solver.final_posture(q0, target, rot, symmetric=False)
    assert best.success
    d_best = np.sum((best.q - q0) ** 2)
    others = 0
    for _ in range(15):
        alt = kin.ik_dls(random_q(emb, rng), target, rot, max_iterations=300, damping=0.05)
        if alt.converged:
            others += 1
            assert d_best <= np.sum((alt.q - q0) ** 2) + 1e-6
    assert others >= 3, "the comparison needs a few other feasible postures"


def test_symmetric_gripper_accepts_the_half_turn(emb, kin, solver):
    q0 = np.array(emb.arm("arm").home)
    target = np.array([0.1, 0.0, 0.1])
    # Yaw 3 rad from a hand at yaw 0: the half-turn branch (yaw - π) is far nearer.
    sym = solver.final_posture(q0, target, grasp_rotation(3.0), symmetric=True)
    strict = solver.final_posture(q0, target, grasp_rotation(3.0), symmetric=False)
    assert sym.success and strict.success
    _, r_sym = kin.fk(sym.q)
    _, r_strict = kin.fk(strict.q)
    assert r_strict[:, 0] @ grasp_rotation(3.0)[:, 0] > 0.99
    assert r_sym[:, 0] @ grasp_rotation(3.0)[:, 0] < -0.99
    assert np.sum((sym.q - q0) ** 2) < np.sum((strict.q - q0) ** 2)


def test_unreachable_target_reports_failure_honestly(emb, solver):
    q0 = np.array(emb.arm("arm").home)
    target = np.array([1.5, 0.0, 0.1])  # 1.95 m from the base: beyond any Panda posture
    res = solver.final_posture(q0, target, grasp_rotation(0.0))
    assert not res.success and res.solver == ""  # refused by the reach test, no solver ran
    assert res.message.startswith("out of reach: the tip pose is beyond the arm's reach")
    assert "joint panda_joint7 would be" in res.message and "tip error" not in res.message
    assert res.extra["reach_gap"] > 1.0
    # Without the reach test the solvers run and fail, and so does the DLS fallback.
    res = solver.final_posture(q0, target, grasp_rotation(0.0), reach_test=False)
    assert not res.success
    assert res.method == "dls" and res.solver == "dls"
    assert "the solvers did not solve" in res.message and "did not either" in res.message


def test_bounce_posture_clears_the_table(emb, kin, solver):
    """Low start and low goal far apart: the direct path dips below the table margin."""
    q0 = np.array(emb.arm("arm").home)
    start = solver.final_posture(q0, np.array([0.25, -0.3, 0.03]), grasp_rotation(0.0)).q
    goal = solver.final_posture(start, np.array([-0.1, 0.35, 0.03]), grasp_rotation(1.0)).q
    bounds = clearance_bounds(kin, start, goal, 0.0, 0.02)
    direct = path_clearance(kin, JointTrajectory(start, goal, 2.0), bounds, 201)
    assert direct < -0.01, "this case must need a bounce"
    pb = solver.bounce_posture(start, goal, bounds, start)
    assert pb.success, pb.message
    assert np.all(pb.q >= kin.lower) and np.all(pb.q <= kin.upper)
    bounced = path_clearance(kin, JointTrajectory(start, goal, 2.0, pb.q), bounds, 201)
    assert bounced > -1e-3
    print(f"\n{pb.solver} bounce posture (Pb): {pb.solve_time * 1e3:.1f} ms, clearance "
          f"{direct * 1e3:.0f} mm -> {bounced * 1e3:.1f} mm")
    with pytest.raises(ValueError, match="min_heights"):
        solver.bounce_posture(start, goal, np.zeros(1), start)


def test_solver_is_built_once_per_arm(kin, solver):
    assert solver_for(kin) is solver


def test_sqp_and_ipopt_solve_the_same_program(emb, kin, solver):
    """The fast SQP is Pa itself: where both converge, IPOPT finds the same optimum (eq. 6)."""
    rng = np.random.default_rng(11)
    q0 = np.array(emb.arm("arm").home)
    lbg, ubg = np.array([0.0] * 6 + [0.0, -1.5]), np.array([0.0] * 6 + [1.5, 1.5])
    same = 0
    for _ in range(15):
        target = np.array([0.1, 0.0, 0.08]) + rng.uniform(-0.15, 0.15, 3)
        target[2] = max(target[2], 0.03)
        rot = grasp_rotation(rng.uniform(-np.pi, np.pi))
        par = np.concatenate([q0, target, rot.reshape(-1, order="F")])
        args = dict(x0=q0, p=par, lbx=kin.lower, ubx=kin.upper, lbg=lbg, ubg=ubg)
        a, b = solver._pa.sqp(**args), solver._pa.ipopt(**args)
        if solver._pa.sqp.stats()["success"] and solver._pa.ipopt.stats()["success"]:
            same += 1
            np.testing.assert_allclose(float(a["f"]), float(b["f"]), atol=1e-6)
            np.testing.assert_allclose(np.asarray(a["x"]), np.asarray(b["x"]), atol=1e-4)
    assert same >= 12, f"only {same} of 15 solved by both"


def test_sample_bounds_are_the_joint_limits_at_the_samples(emb, kin, solver):
    """Eq. 12 folded into bounds: a θb inside them keeps every sample within the limits,
    one just outside breaks a limit at some sample."""
    rng = np.random.default_rng(5)
    s, b = solver.bounce_s, solver.bounce_b
    for _ in range(20):
        q0, qf = random_q(emb, rng), random_q(emb, rng)
        lo, hi = sample_bounds(q0, qf, kin.lower, kin.upper, s, b)
        assert np.all(lo <= q0 + 1e-12) and np.all(q0 <= hi + 1e-12)
        def samples(qb, q0=q0, qf=qf):
            return q0 + np.outer(s, qf - q0) + np.outer(b, qb - q0)

        inside = lo + rng.uniform(0, 1, kin.n) * (hi - lo)
        qs = samples(inside)
        assert np.all(qs >= kin.lower - 1e-9) and np.all(qs <= kin.upper + 1e-9)
        k = int(rng.integers(kin.n))
        for edge, step in ((hi, 1e-3), (lo, -1e-3)):
            out = inside.copy()
            out[k] = edge[k] + step
            qs = samples(out)
            assert np.any(qs < kin.lower - 1e-9) or np.any(qs > kin.upper + 1e-9) or (
                out[k] < kin.lower[k] or out[k] > kin.upper[k])


def test_a_tip_pose_whose_hand_would_hit_fails_before_any_solve(emb, kin, solver):
    """The hand, fingers and last link ride on the tip pose: tip_pose_hit is where they are at
    every posture with the tip there, so a box around the grasp point rules out both half
    turns without solving Pa (collision_free_posture reports it, no solver ran)."""
    from forethought.skills.avoidance import collision_free_posture
    from forethought.skills.collision import arm_spheres, closest_hit, object_obstacle, tip_pose_hit

    sph = arm_spheres(emb, "arm")
    q0, target, rot = np.array(emb.arm("arm").home), np.array([0.1, 0.0, 0.1]), grasp_rotation(0.4)
    box = object_obstacle("block", "box", (0.12, 0.12, 0.06), tuple(target), (0, 0, 0, 1))
    free = solver.final_posture(q0, target, rot)
    assert free.success
    _, r_free = kin.fk(free.q)
    at_pose = tip_pose_hit(sph, target, r_free, [box], 0.0)
    exact = closest_hit(sph, free.q, [box], 0.0, sph.tip_rigid)
    assert at_pose is not None and exact is not None
    assert (at_pose.link, at_pose.obstacle) == (exact.link, exact.obstacle)
    assert abs(at_pose.clearance - exact.clearance) < 1e-6 and at_pose.clearance < 0
    res, hit = collision_free_posture(kin, sph, q0, target, rot, [box], table_z=0.0,
                                      margin=sph.margin)
    assert not res.success and res.solver == "" and res.extra["constrained"] == 0.0
    assert "the gripper would hit: collision: arm link panda_" in res.message
    assert "with object 'block'" in res.message and "at the other half turn" in res.message
    assert hit is not None and hit.clearance < 0


def test_a_second_sqp_start_aimed_at_the_target_solves_where_the_first_stalls():
    """dual_panda's left arm from home to (0.1, -0.2, 0.05): the SQP from home stalls (no step
    from the linearised program) and IPOPT called it infeasible; from the first joint turned
    to the target (kinematics.aimed_start) the SQP solves Pa."""
    from forethought.architecture.embodiment import load_embodiment

    dual = load_embodiment("dual_panda")
    kin = kinematics_for(dual)["left"]
    home, target = np.asarray(dual.arm("left").home), np.array([0.1, -0.2, 0.05])
    res = solver_for(kin).final_posture(home, target, grasp_rotation(0.0))
    status = solver_for(kin)._pa.status
    assert res.success and res.method == "nlp" and res.solver == "sqp", res.message
    assert status.startswith("Search_Direction_Becomes_Too_Small, "), status
    assert res.position_error < 1e-3 and res.rotation_error < 1e-2


def test_pb_leaves_out_obstacles_far_from_both_paths(emb, kin, solver):
    """The broad phase of Pb: a box 1.5 m away changes nothing (the program without it gives
    the same θb), a box on the direct path is kept."""
    from forethought.skills.avoidance import PB_NEAR, avoiding_solver_for, near_path
    from forethought.skills.collision import arm_spheres, object_obstacle

    sph = arm_spheres(emb, "arm")
    q0 = np.array(emb.arm("arm").home)
    start = solver.final_posture(q0, np.array([0.25, -0.3, 0.03]), grasp_rotation(0.0)).q
    goal = solver.final_posture(start, np.array([-0.1, 0.35, 0.03]), grasp_rotation(1.0)).q
    bounds = clearance_bounds(kin, start, goal, 0.0, 0.02)
    mid, _ = kin.fk(JointTrajectory(start, goal, 1.0).sample(0.5)[0])
    far = object_obstacle("far", "box", (0.1, 0.1, 0.1), (1.5, 1.5, 0.05), (0, 0, 0, 1))
    on = object_obstacle("on", "box", (0.05, 0.05, 0.05), tuple(mid), (0, 0, 0, 1))
    kept, _ = near_path(sph, start, goal, start, [far, on], [], sph.margin + PB_NEAR)
    assert [o.name for o in kept] == ["object 'on'"]
    with_far = avoiding_solver_for(kin, sph, 1, 0).bounce_posture(
        start, goal, bounds, start, [far], [], table_z=0.0, margin=sph.margin)
    without = avoiding_solver_for(kin, sph, 0, 0).bounce_posture(
        start, goal, bounds, start, [], [], table_z=0.0, margin=sph.margin)
    assert with_far.success and without.success
    # (Equal but for the last bits: the QP solver starts from what its previous solve left.)
    np.testing.assert_allclose(with_far.q, without.q, rtol=0, atol=1e-12)


def test_a_bounce_does_not_depend_on_what_was_solved_before(emb, kin):
    """Determinism: Pb's QP solver keeps no state between solves (qpOASES hot-started from
    the previous solve's working set, which moved answers by up to 1e-5 rad). The same
    problem after other problems, and first in a fresh solver, gives the same bits."""
    from forethought.skills.posture import PostureSolver

    q0 = np.array(emb.arm("arm").home)
    rng = np.random.default_rng(21)
    used, fresh = PostureSolver(kin), PostureSolver(kin)
    goals = []
    for _ in range(4):
        target = np.array([rng.uniform(-0.2, 0.3), rng.uniform(-0.35, 0.35), 0.03])
        res = used.final_posture(q0, target, grasp_rotation(rng.uniform(-1.0, 1.0)))
        assert res.success, res.message
        goals.append(res.q)

    def bounce(solver, a, b):
        bounds = clearance_bounds(kin, a, b, 0.0, 0.02) + 0.05
        return solver.bounce_posture(a, b, bounds, 0.5 * (a + b) + 0.2)

    for a, b in itertools.pairwise(goals):
        bounce(used, a, b)  # a history for `used`
    last = bounce(used, goals[-1], goals[0])
    first = bounce(fresh, goals[-1], goals[0])
    assert last.success and last.solver == "sqp" and used._pb.status == "Solve_Succeeded"
    assert np.array_equal(last.q, first.q)
