"""skills.motion: minimum-jerk (seed 000 eq. 4), bounce (eq. 5), their superposition (eq. 3)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from forethought.skills.motion import (
    JointTrajectory,
    bounce,
    bounce_shape,
    cartesian_minimum_jerk,
    minimum_duration,
    minimum_jerk,
    minimum_jerk_shape,
)

angles = st.lists(st.floats(-3.0, 3.0), min_size=1, max_size=7)


def _numeric_derivative(f, tau: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return (f(np.clip(tau + h, 0, 1)) - f(np.clip(tau - h, 0, 1))) / (
        np.clip(tau + h, 0, 1) - np.clip(tau - h, 0, 1))


def test_minimum_jerk_boundary_conditions():
    s, ds, dds = minimum_jerk_shape(np.array([0.0, 1.0]))
    np.testing.assert_allclose(s, [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(ds, [0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(dds, [0.0, 0.0], atol=1e-15)
    # Symmetric bell: half way at τ = 1/2, peak speed 1.875 there.
    s_half, ds_half, dds_half = minimum_jerk_shape(0.5)
    assert s_half == pytest.approx(0.5)
    assert ds_half == pytest.approx(1.875)
    assert dds_half == pytest.approx(0.0, abs=1e-12)


def test_minimum_jerk_shape_derivatives_match_finite_differences():
    tau = np.linspace(0.01, 0.99, 50)
    s, ds, dds = minimum_jerk_shape(tau)
    np.testing.assert_allclose(ds, _numeric_derivative(lambda t: minimum_jerk_shape(t)[0], tau),
                               atol=1e-6)
    np.testing.assert_allclose(dds, _numeric_derivative(lambda t: minimum_jerk_shape(t)[1], tau),
                               atol=1e-5)
    assert np.all(np.diff(s) > 0), "the direct movement is monotonic"


@settings(max_examples=40, deadline=None)
@given(angles, st.data())
def test_minimum_jerk_term_is_eq4(theta0, data):
    theta0 = np.array(theta0)
    thetaf = np.array(data.draw(st.lists(st.floats(-3.0, 3.0), min_size=len(theta0),
                                         max_size=len(theta0))))
    tau = data.draw(st.floats(0.0, 1.0))
    expected = (thetaf - theta0) * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)
    np.testing.assert_allclose(minimum_jerk(theta0, thetaf, tau), expected, atol=1e-12)
    np.testing.assert_allclose(theta0 + minimum_jerk(theta0, thetaf, 1.0), thetaf, atol=1e-12)
    np.testing.assert_allclose(minimum_jerk(theta0, thetaf, 0.0), 0.0, atol=1e-15)


def test_bounce_is_eq5_and_returns_to_start():
    theta0, thetab = np.array([0.2, -1.0]), np.array([0.7, -0.4])
    tau = np.linspace(0.0, 1.0, 11)
    out = bounce(theta0, thetab, tau)
    assert out.shape == (11, 2)
    np.testing.assert_allclose(out, (thetab - theta0) * np.sin(np.pi * tau)[:, None] ** 2,
                               atol=1e-15)
    # Zero at both ends (the bounce leaves θ0 and comes back), the full bounce half way.
    np.testing.assert_allclose(out[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(out[-1], 0.0, atol=1e-15)
    np.testing.assert_allclose(theta0 + bounce(theta0, thetab, 0.5), thetab, atol=1e-15)
    # Symmetric in time and at rest at both ends.
    np.testing.assert_allclose(out, out[::-1], atol=1e-15)
    _, db, _ = bounce_shape(np.array([0.0, 1.0]))
    np.testing.assert_allclose(db, 0.0, atol=1e-12)


def test_bounce_shape_derivatives_match_finite_differences():
    tau = np.linspace(0.01, 0.99, 50)
    _, db, ddb = bounce_shape(tau)
    np.testing.assert_allclose(db, _numeric_derivative(lambda t: bounce_shape(t)[0], tau),
                               atol=1e-6)
    np.testing.assert_allclose(ddb, _numeric_derivative(lambda t: bounce_shape(t)[1], tau),
                               atol=1e-5)


def test_tau_outside_unit_interval_is_rejected():
    message = r"tau: expected values in \[0, 1\], got min"
    with pytest.raises(ValueError, match=message):
        minimum_jerk([0.0], [1.0], 1.5)
    with pytest.raises(ValueError, match=message):
        bounce([0.0], [1.0], -0.2)
    with pytest.raises(ValueError, match=message):
        minimum_jerk_shape(np.array([0.5, 1.5]))
    with pytest.raises(ValueError, match=message):
        bounce_shape(-0.2)
    # Round-off just outside [0, 1] is the end point, not an error.
    assert minimum_jerk_shape(1.0 + 1e-13)[0] == 1.0
    assert bounce_shape(-1e-13)[0] == 0.0


def test_joint_trajectory_superposes_eq3():
    th0, thf, thb = np.array([0.0, 1.0, -0.5]), np.array([1.0, 0.0, 0.5]), np.array([0.3, 1.5, 0.0])
    tr = JointTrajectory(th0, thf, 2.0, thb)
    t = np.linspace(0.0, 2.0, 41)
    q, dq = tr.sample(t)
    tau = t / 2.0
    expected = th0 + minimum_jerk(th0, thf, tau) + bounce(th0, thb, tau)
    np.testing.assert_allclose(q, expected, atol=1e-12)
    np.testing.assert_allclose(q[0], th0, atol=1e-15)
    np.testing.assert_allclose(q[-1], thf, atol=1e-12)
    np.testing.assert_allclose(dq[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(dq[-1], 0.0, atol=1e-12)
    # Velocities are the time derivative of the positions.
    h = 1e-6
    qa, _ = tr.sample(t[1:-1] + h)
    qb, _ = tr.sample(t[1:-1] - h)
    np.testing.assert_allclose(dq[1:-1], (qa - qb) / (2 * h), atol=1e-5)
    # A scalar time gives one posture.
    q1, dq1 = tr.sample(1.0)
    assert q1.shape == (3,) and dq1.shape == (3,)


def test_joint_trajectory_checks_its_arguments():
    with pytest.raises(ValueError, match="duration"):
        JointTrajectory(np.zeros(2), np.ones(2), 0.0)
    with pytest.raises(ValueError, match="thetaf"):
        JointTrajectory(np.zeros(2), np.ones(3), 1.0)
    with pytest.raises(ValueError, match="thetab"):
        JointTrajectory(np.zeros(2), np.ones(2), 1.0, np.ones(3))


def test_minimum_duration_respects_speed_limits():
    th0, thf = np.array([0.0, 0.0, 0.0]), np.array([1.0, -2.0, 0.1])
    limits = np.array([1.0, 1.0, 0.01])
    t_min = minimum_duration(th0, thf, limits)
    # Direct movement: the peak speed is 1.875 |Δθ| / T; joint 3 binds.
    assert t_min == pytest.approx(1.875 * 0.1 / 0.01, rel=1e-3)
    peak = JointTrajectory(th0, thf, t_min).peak_speed(2001)
    assert np.all(peak <= limits * (1 + 1e-3))
    assert np.max(peak / limits) == pytest.approx(1.0, rel=1e-3)
    # With a bounce the binding speed is found too.
    thb = np.array([0.5, 0.5, 0.0])
    t_b = minimum_duration(th0, thf, limits, thb)
    assert np.all(JointTrajectory(th0, thf, t_b, thb).peak_speed(2001) <= limits * (1 + 1e-3))
    assert minimum_duration(th0, th0, limits) == 0.0
    with pytest.raises(ValueError, match="speed_limits"):
        minimum_duration(th0, thf, [1.0, 0.0, 1.0])


def test_cartesian_minimum_jerk_is_a_straight_line():
    p0, p1 = np.array([0.1, 0.0, 0.05]), np.array([0.1, 0.0, 0.25])
    points = [cartesian_minimum_jerk(p0, p1, 1.5, t)[0] for t in np.linspace(0, 1.5, 31)]
    np.testing.assert_allclose(points[0], p0)
    np.testing.assert_allclose(points[-1], p1)
    np.testing.assert_allclose(np.array(points)[:, :2], np.tile(p0[:2], (31, 1)), atol=1e-15)
    _, v_mid = cartesian_minimum_jerk(p0, p1, 1.5, 0.75)
    assert v_mid[2] == pytest.approx(1.875 * 0.2 / 1.5)
