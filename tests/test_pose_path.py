"""skills.pose_path: the reference path of the cooperative transport (seed 000 eq. 4)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from forethought.skills.motion import cartesian_minimum_jerk, minimum_jerk_shape
from forethought.skills.pose_path import PosePath, minimum_jerk_scalar


def test_scalar_profile_is_motions_profile_and_clamps():
    taus = np.linspace(-0.2, 1.2, 57)
    for tau in taus:
        s, ds = minimum_jerk_scalar(float(tau))
        ref_s, ref_ds, _ = minimum_jerk_shape(min(max(float(tau), 0.0), 1.0))
        assert s == pytest.approx(float(ref_s), abs=1e-14)
        assert ds == pytest.approx(float(ref_ds), abs=1e-13)
    assert minimum_jerk_scalar(-1.0) == (0.0, 0.0)
    assert minimum_jerk_scalar(2.0) == (1.0, 0.0)


def test_sample_position_rotation_and_twist_against_finite_differences():
    rng = np.random.default_rng(3)
    p0, p1 = rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.5, 0.5, 3)
    r0 = np.asarray(pin.exp3(rng.normal(size=3)))
    r1 = r0 @ np.asarray(pin.exp3(np.array([0.4, -0.9, 0.3])))
    path = PosePath(p0, r0, p1, r1, 2.5)
    h = 1e-6
    for t in (0.0, 0.3, 1.25, 2.0, 2.5, 3.0):
        ref = path.sample(t)
        p, v = cartesian_minimum_jerk(p0, p1, 2.5, t)
        np.testing.assert_allclose(ref.p, p, atol=1e-15)
        np.testing.assert_allclose(ref.v, v, atol=1e-15)
        s, _, _ = minimum_jerk_shape(min(t / 2.5, 1.0))
        np.testing.assert_allclose(
            ref.r, r0 @ np.asarray(pin.exp3(float(s) * np.asarray(pin.log3(r0.T @ r1)))),
            atol=1e-12)
        if 0.0 < t < 2.5:
            a, b = path.sample(t - h), path.sample(t + h)
            np.testing.assert_allclose(np.asarray(pin.log3(b.r @ a.r.T)) / (2 * h), ref.w,
                                       atol=1e-6)
    np.testing.assert_allclose(path.sample(9.0).r, r1, atol=1e-12)


def test_path_owns_its_arrays_and_checks_its_arguments():
    p0 = np.zeros(3)
    path = PosePath(p0, np.eye(3), np.ones(3), np.eye(3), 1.0)
    p0[0] = 5.0  # the caller's array changes; the path does not
    assert path.sample(0.0).p[0] == 0.0
    ref = path.sample(0.5)
    ref.r[0, 0] = 7.0  # a sample's arrays are the caller's
    assert path.sample(0.5).r[0, 0] == 1.0 and not path.sample(0.5).w.any()
    with pytest.raises(ValueError, match=r"PosePath.duration: expected a finite number > 0"):
        PosePath(np.zeros(3), np.eye(3), np.ones(3), np.eye(3), 0.0)
    with pytest.raises(ValueError, match=r"PosePath.r1: expected finite numbers of shape"):
        PosePath(np.zeros(3), np.eye(3), np.ones(3), np.eye(4), 1.0)
    with pytest.raises(ValueError, match=r"PosePath.p0"):
        PosePath(np.array([0.0, np.nan, 0.0]), np.eye(3), np.ones(3), np.eye(3), 1.0)
