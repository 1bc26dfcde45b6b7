"""skills.task_priority: damping rule, exact projectors, and the nullspace property of the
hierarchy on random postures of two two-arm robots (issue 8: numerically, to 1e-9)."""

from __future__ import annotations

import numpy as np
import pytest

from forethought.architecture.bench_controller import dual_iiwa_config
from forethought.architecture.embodiment import load_embodiment
from forethought.skills.dual_arm import DualArm
from forethought.skills.dual_task import tilt_jacobian
from forethought.skills.kinematics import kinematics_for
from forethought.skills.task_priority import (
    Damping,
    TaskPriority,
    damped_pseudo_inverse,
    joint_limit_task,
    nullspace_projector,
    project,
    scale_to_limits,
)


@pytest.fixture(scope="module")
def duals(tmp_path_factory):
    iiwa = load_embodiment(dual_iiwa_config(tmp_path_factory.mktemp("dual_iiwa")))
    out = []
    for robot, a1, a2 in ((load_embodiment("dual_panda"), "left", "right"), (iiwa, "a", "b")):
        k = kinematics_for(robot)
        out.append(DualArm(k[a1], k[a2]))
    return out


def test_damping_rule_is_zero_away_from_singularities_and_lambda_max_at_one():
    d = Damping(epsilon=0.1, lambda_max=0.05)
    assert d.lambda_sq(0.1 ** 2) == 0.0
    assert d.lambda_sq(0.5) == 0.0
    assert d.lambda_sq(0.0) == pytest.approx(0.05 ** 2)
    assert d.lambda_sq(0.05 ** 2) == pytest.approx(0.05 ** 2 * 0.75)
    with pytest.raises(ValueError, match="epsilon"):
        Damping(epsilon=0.0)


def test_damped_inverse_is_the_pseudo_inverse_when_well_conditioned_and_damped_near_singular():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(6, 14))
    np.testing.assert_allclose(damped_pseudo_inverse(m), np.linalg.pinv(m), atol=1e-12)
    # One singular value at 0.01 (below epsilon 0.04): M^# = M^T (M M^T + λ² I)^-1.
    u, s, vt = np.linalg.svd(m, full_matrices=False)
    s[-1] = 0.01
    m2 = (u * s) @ vt
    d = Damping()
    lam2 = d.lambda_sq(0.01 ** 2)
    assert lam2 > 0.0
    want = m2.T @ np.linalg.inv(m2 @ m2.T + lam2 * np.eye(6))
    np.testing.assert_allclose(damped_pseudo_inverse(m2, d), want, atol=1e-9)
    assert np.linalg.norm(damped_pseudo_inverse(m2, d), 2) < np.linalg.norm(np.linalg.pinv(m2), 2)


def test_projector_is_exact_where_a_damped_one_leaks():
    rng = np.random.default_rng(1)
    m = rng.normal(size=(6, 14)) * 0.3
    p = nullspace_projector(m)
    np.testing.assert_allclose(m @ p, 0.0, atol=1e-12)
    np.testing.assert_allclose(p @ p, p, atol=1e-12)
    v = rng.normal(size=14)
    np.testing.assert_allclose(project(m, v), p @ v, atol=1e-12)
    # Seed 004's damped M^# in the projector (constant λ) would leave M (I - M^# M) v nonzero.
    leaky = np.eye(14) - m.T @ np.linalg.inv(m @ m.T + 1e-4 * np.eye(6)) @ m
    assert np.linalg.norm(m @ leaky @ v) > 1e-6


def _random_tasks(dual: DualArm, q: np.ndarray, rng: np.random.Generator):
    """The controller's four levels at q, with random task velocities and limit rows."""
    st = dual.state(q)
    up = np.array([0.0, 0.0, 1.0])
    ja = np.vstack([st.j_a[:3], up @ st.j_a[3:]])
    jt = tilt_jacobian(st.r_a, up, up, st.j_a[3:])
    margin = rng.uniform(0.05, 0.3) * (dual.upper - dual.lower)
    jl = joint_limit_task(q, dual.lower, dual.upper, margin, 2.0)
    if jl is None:
        idx = rng.choice(dual.n, 3, replace=False)
        jl = (np.eye(dual.n)[idx], rng.normal(size=3))
    return [(st.j_r, rng.normal(size=6)), (ja, rng.normal(size=4)),
            (jt, rng.normal(size=2)), jl]


@pytest.mark.parametrize("scheme", ["recursive", "projected"])
@pytest.mark.parametrize("which", [0, 1], ids=["dual_panda", "dual_iiwa"])
def test_lower_tasks_leave_higher_task_velocities_unchanged(duals, which, scheme):
    dual = duals[which]
    rng = np.random.default_rng(100 + which)
    solver = TaskPriority(dual.n, scheme=scheme)
    for _ in range(25):
        q = rng.uniform(dual.lower, dual.upper)
        tasks = _random_tasks(dual, q, rng)
        for k in range(1, len(tasks)):
            without = solver.solve(tasks[:k])
            with_lower = solver.solve(tasks[:k + 1])
            for high in tasks[:k]:
                assert high is not None
                np.testing.assert_allclose(high[0] @ with_lower, high[0] @ without,
                                           atol=1e-9, rtol=0.0)
            # The lower task did change the motion (the check above is not vacuous).
            assert np.linalg.norm(with_lower - without) > 1e-6


def test_top_task_is_solved_exactly_when_well_conditioned(duals):
    dual = duals[0]
    rng = np.random.default_rng(3)
    solver = TaskPriority(dual.n)
    q = dual.upper * 0.3 + dual.lower * 0.7
    tasks = _random_tasks(dual, q, rng)
    qdot = solver.solve(tasks)
    assert solver.sigma_min[0] > Damping().epsilon
    np.testing.assert_allclose(tasks[0][0] @ qdot, tasks[0][1], atol=1e-9)
    # The second level, too, when its projected Jacobian is well-conditioned.
    if solver.sigma_min[1] > Damping().epsilon:
        np.testing.assert_allclose(tasks[1][0] @ qdot, tasks[1][1], atol=1e-9)


def test_inactive_levels_are_skipped_and_bad_shapes_refused():
    solver = TaskPriority(3)
    qdot = solver.solve([None, (np.array([[1.0, 0.0, 0.0]]), np.array([2.0])), None])
    np.testing.assert_allclose(qdot, [2.0, 0.0, 0.0], atol=1e-12)
    assert solver.rank == [0, 1, 0]
    with pytest.raises(ValueError, match=r"tasks\[0\]"):
        solver.solve([(np.ones((2, 4)), np.ones(2))])


def test_joint_limit_task_rows_only_near_limits():
    lower, upper = np.full(4, -1.0), np.full(4, 1.0)
    margin = np.full(4, 0.1)
    assert joint_limit_task(np.zeros(4), lower, upper, margin, 2.0) is None
    jac, rate = joint_limit_task(np.array([0.95, 0.0, -0.97, 0.5]), lower, upper, margin, 2.0)
    np.testing.assert_array_equal(jac, [[1, 0, 0, 0], [0, 0, 1, 0]])
    np.testing.assert_allclose(rate, [2.0 * (0.9 - 0.95), 2.0 * (-0.9 + 0.97)])


def test_scale_to_limits_keeps_direction():
    qd, f = scale_to_limits(np.array([2.0, -0.5]), np.array([1.0, 1.0]))
    np.testing.assert_allclose(qd, [1.0, -0.25])
    assert f == 0.5
    qd, f = scale_to_limits(np.array([0.2, -0.5]), np.array([1.0, 1.0]))
    assert f == 1.0


@pytest.mark.parametrize("which", [0, 1], ids=["dual_panda", "dual_iiwa"])
def test_stacked_shortcut_gives_the_level_by_level_solution(duals, which):
    """solve_stacked's Cholesky shortcut (all levels, or all but the last, then that one
    on its own) against the levels solved one by one: same velocities, singular values
    and ranks, on random postures where each of the three ways is taken."""
    dual = duals[which]
    rng = np.random.default_rng(40 + which)
    fast = TaskPriority(dual.n)
    slow = TaskPriority(dual.n, shortcut=False)
    ways = {"all": 0, "all but the last": 0, "none": 0}
    for _ in range(30):
        q = rng.uniform(dual.lower, dual.upper)
        tasks = _random_tasks(dual, q, rng)
        for k in range(1, len(tasks) + 1):
            got, want = fast.solve(tasks[:k]), slow.solve(tasks[:k])
            np.testing.assert_allclose(got, want, atol=1e-9 * max(1.0, np.linalg.norm(want)),
                                       rtol=0.0)
            for a, b in zip(fast.sigma_min, slow.sigma_min, strict=True):
                # below rank_tol (1e-7) a direction is dropped: round-off, in both
                assert (a != a and b != b) or a == pytest.approx(b, rel=1e-7, abs=1e-7)
            assert fast.rank == slow.rank
            assert slow.stacked == 0
            ways["all" if fast.stacked == k else "none" if fast.stacked == 0
                 else "all but the last"] += 1
    assert min(ways.values()) > 0, ways
