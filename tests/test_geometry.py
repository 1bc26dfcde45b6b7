"""architecture.interfaces.geometry: rotations, object half extents, the command rate limit."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from _panda_spec import panda_spec
from hypothesis import given, settings
from hypothesis import strategies as st

from forethought.architecture.interfaces import ControllerSpec
from forethought.architecture.interfaces.geometry import (
    max_joint_steps,
    object_half_extents,
    quat_conjugate,
    quat_from_rpy,
    quat_multiply,
    quat_rotate,
    quat_to_matrix,
)

SPEC = panda_spec()
ARM = SPEC.arms[0]

unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.tuples(unit, unit, unit, unit).filter(lambda q: np.linalg.norm(q) > 1e-3),
       st.floats(0.1, 10.0))
def test_quat_to_matrix_is_a_rotation_and_ignores_the_scale(q, scale) -> None:
    r = quat_to_matrix(q)
    assert r.shape == (3, 3)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(quat_to_matrix(np.asarray(q) * scale), r, atol=1e-12)


def test_quat_to_matrix_of_a_quarter_turn_about_x() -> None:
    s = np.sqrt(0.5)
    np.testing.assert_allclose(quat_to_matrix((s, 0.0, 0.0, s)),
                               [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-15)
    with pytest.raises(ValueError, match="non-zero quaternion"):
        quat_to_matrix((0.0, 0.0, 0.0, 0.0))


def test_object_half_extents_per_shape() -> None:
    np.testing.assert_array_equal(object_half_extents("box", (0.04, 0.06, 0.1)),
                                  [0.02, 0.03, 0.05])
    np.testing.assert_array_equal(object_half_extents("cylinder", (0.02, 0.1)),
                                  [0.02, 0.02, 0.05])
    np.testing.assert_array_equal(object_half_extents("sphere", (0.03,)), [0.03, 0.03, 0.03])


def test_object_half_extents_rejects_unknown_shapes_and_wrong_sizes() -> None:
    with pytest.raises(ValueError,
                       match=r"shape: expected one of box, cylinder, sphere, got 'cone'"):
        object_half_extents("cone", (0.1,))
    with pytest.raises(ValueError, match=r"size of a cylinder: expected 2 number\(s\) "
                                         r"\(radius, height\), got \(0\.1,\)"):
        object_half_extents("cylinder", (0.1,))


def test_max_joint_steps_is_the_smaller_of_the_velocity_step_and_the_cap() -> None:
    dt = ControllerSpec().control_dt
    v = np.asarray(ARM.velocity_limits)
    # A cap above every velocity step: the velocity step times the margin binds.
    loose = ControllerSpec(max_joint_step=10.0, rate_margin=1.25)
    np.testing.assert_allclose(max_joint_steps(ARM, loose), v * dt * 1.25, rtol=1e-15)
    # A cap below every velocity step binds instead.
    tight = replace(loose, max_joint_step=1e-3)
    assert max_joint_steps(ARM, tight) == (1e-3,) * len(ARM.joints)
    assert isinstance(max_joint_steps(ARM, tight), tuple)


def test_quat_from_rpy_picks_the_quaternion_with_w_at_least_zero() -> None:
    # yaw 3 pi / 2: the half-angle formula gives w = cos(3 pi / 4) < 0, the same rotation as -q.
    q = quat_from_rpy((0.0, 0.0, 1.5 * math.pi))
    h = math.sqrt(0.5)
    np.testing.assert_allclose(q, (0.0, 0.0, -h, h), atol=1e-12)
    assert q[3] >= 0.0


def test_quat_rotate_and_multiply_compose_rotations() -> None:
    quarter_z = quat_from_rpy((0.0, 0.0, 0.5 * math.pi))
    np.testing.assert_allclose(quat_rotate(quarter_z, (1.0, 0.0, 0.0)), (0.0, 1.0, 0.0),
                               atol=1e-12)
    half_z = quat_multiply(quarter_z, quarter_z)
    np.testing.assert_allclose(quat_rotate(half_z, (1.0, 2.0, 3.0)), (-1.0, -2.0, 3.0),
                               atol=1e-12)
    np.testing.assert_allclose(quat_multiply(quarter_z, quat_conjugate(quarter_z)),
                               (0.0, 0.0, 0.0, 1.0), atol=1e-12)

