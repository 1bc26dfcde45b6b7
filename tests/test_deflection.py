"""skills.deflection: seed 004 eq. 15-19, and >= 12 cm clearance around an obstacle on the path."""

from __future__ import annotations

import numpy as np
import pytest

from forethought.skills.deflection import (
    Deflector,
    Sphere,
    blend_factor,
    deflection_direction,
    min_clearance,
    quintic,
    rate_limited_goal,
)
from forethought.skills.motion import cartesian_minimum_jerk


def test_blend_and_quintic_end_values():
    assert blend_factor(0.1, 0.2, 0.4) == 0.0
    assert blend_factor(0.3, 0.2, 0.4) == pytest.approx(0.5)
    assert blend_factor(0.9, 0.2, 0.4) == 1.0
    assert quintic(0.0) == 0.0 and quintic(1.0) == 1.0 and quintic(0.5) == pytest.approx(0.5)
    h = 1e-5  # zero slope at both ends (seed 004: "0 derivative ... at 0 and 1")
    assert abs(quintic(h) - quintic(0.0)) / h < 1e-6
    assert abs(quintic(1.0) - quintic(1.0 - h)) / h < 1e-6


def test_direction_is_perpendicular_to_motion_and_obstacle_and_adds_distance():
    rng = np.random.default_rng(4)
    for _ in range(20):
        away, step = rng.normal(size=3), rng.normal(size=3)
        d = deflection_direction(away, step, None, np.array([0.0, 0.0, 1.0]))
        assert abs(d @ away) < 1e-12 and abs(d @ step) < 1e-12
        assert np.linalg.norm(d) == pytest.approx(1.0)
        # |away + s d|^2 = |away|^2 + s^2: a sideways push never brings the point closer.
        assert np.linalg.norm(away + 0.1 * d) > np.linalg.norm(away)


def test_head_on_uses_fallback_then_keeps_the_side():
    step = np.array([0.01, 0.0, 0.0])
    d = deflection_direction(-step, step, None, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(d, [0.0, 0.0, 1.0])
    prev = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(deflection_direction(-step, step, prev, np.array([0, 0, 1.0])),
                               prev)


def test_no_deflection_beyond_d_max_and_rate_limited_goal():
    defl = Deflector(d_min=0.2, d_max=0.4, max_speed=0.1, obstacles=[Sphere(np.zeros(3), 0.05)])
    p = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(defl.deflection(p, p, p - [0.01, 0, 0]), 0.0)
    g = rate_limited_goal(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.01)
    np.testing.assert_allclose(g, [0.01, 0.0, 0.0])
    with pytest.raises(ValueError, match="d_min < d_max"):
        Deflector(d_min=0.4, d_max=0.2, max_speed=0.1)


@pytest.mark.parametrize("offset", [np.zeros(3), np.array([0.0, 0.0, -0.04]),
                                    np.array([0.0, 0.03, 0.02])],
                         ids=["head_on", "below", "side"])
def test_point_following_the_goal_keeps_12cm_from_an_obstacle_on_the_path(offset):
    """A point that follows eq. 19's goal, past a 5 cm sphere on (or just off) a 1 m path."""
    p0, p1 = np.array([-0.5, 0.1, 0.3]), np.array([0.5, 0.1, 0.3])
    sphere = Sphere((p0 + p1) / 2 + offset, 0.05)
    nominal_clearance = min_clearance(np.array([(p0 + p1) / 2]), [sphere])
    assert nominal_clearance < 0.05  # the undeflected path would touch or pierce it
    defl = Deflector(d_min=0.2, d_max=0.4, max_speed=0.15, obstacles=[sphere])
    dt, duration = 0.005, 8.0
    p = p0.copy()
    defl.reset(p)
    prev = p0
    worst = np.inf
    for i in range(int(duration / dt) + 400):
        p_n, _ = cartesian_minimum_jerk(p0, p1, duration, i * dt)
        p = defl.goal(p, p_n, prev, dt).copy()
        prev = p_n
        worst = min(worst, min_clearance(p, [sphere]))
    assert worst >= 0.12, f"clearance {worst:.3f} m"
    # The goal is beyond d_max from the sphere: there the deflection is gone.
    np.testing.assert_allclose(p, p1, atol=1e-6)


@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere"])
def test_obstacle_distance_agrees_with_the_collision_models_signed_distance(kind):
    """The deflector's closest point (plain floats) against skills.collision.signed_distance
    (numpy) for a turned shape, from points outside and inside."""
    from forethought.architecture.interfaces.geometry import quat_from_rpy
    from forethought.skills.collision import object_obstacle, signed_distance
    from forethought.skills.deflection import closest_point, obstacle_distance

    size = {"box": (0.2, 0.1, 0.3), "cylinder": (0.05, 0.2), "sphere": (0.07,)}[kind]
    ob = object_obstacle("post", kind, size, (0.3, -0.2, 0.4), quat_from_rpy((0.3, -0.5, 1.1)))
    rng = np.random.default_rng(8)
    for x in rng.uniform(-0.3, 0.3, (200, 3)) + ob.center:
        d, away = obstacle_distance(x, ob)
        true = float(signed_distance(x[None, :], np.zeros(1), ob)[0])
        assert d == pytest.approx(max(true, 0.0), abs=1e-12)
        o, inside = closest_point(x, ob)
        assert inside == (true <= 0.0)
        if not inside:
            np.testing.assert_allclose(x - o, d * away, atol=1e-12)
