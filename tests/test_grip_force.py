"""skills.grip_force: the friction-cone squeeze of a parallel gripper (seed 001 eq. 20)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from forethought.architecture.interfaces.geometry import GRAVITY
from forethought.skills.grip_force import min_normal_force, squeeze_for

Y = (0.0, 1.0, 0.0)


def test_weight_shared_by_two_pads_is_the_cone_limit() -> None:
    # 1 kg hanging between two pads closing along y: each pad carries m g / 2 tangentially.
    n = min_normal_force((0.0, 0.0, -GRAVITY), Y, (0.0, 0.0, 0.0), friction=0.5,
                         patch_radius=0.01)
    assert n == pytest.approx(GRAVITY / 2 / 0.5)
    # At exactly that normal force the tangential share sits on the cone's surface.
    assert (GRAVITY / 2) / n == pytest.approx(0.5)


def test_load_along_the_closing_axis_and_torque_add_to_the_need() -> None:
    base = min_normal_force((0.0, 0.0, -10.0), Y, (0.0, 0.0, 0.0), 1.0, 0.01)
    pushed = min_normal_force((0.0, 4.0, -10.0), Y, (0.0, 0.0, 0.0), 1.0, 0.01)
    assert pushed == pytest.approx(base + 2.0)
    # The centre of mass 3 cm beside the grasp point along x: torque 0.3 N m about y.
    offset = min_normal_force((0.0, 0.0, -10.0), Y, (0.03, 0.0, 0.0), 1.0, 0.01)
    assert offset == pytest.approx(base + 0.3 / (2 * 1.0 * 0.01))
    # An offset along the closing axis makes no torque about it.
    along = min_normal_force((0.0, 0.0, -10.0), Y, (0.0, 0.03, 0.0), 1.0, 0.01)
    assert along == pytest.approx(base)


def test_the_closing_axis_need_not_be_unit_or_world_aligned() -> None:
    axis = np.array([1.0, 1.0, 0.0])
    a = min_normal_force((0.0, 0.0, -5.0), axis * 7.0, (0.0, 0.0, 0.0), 0.8, 0.01)
    b = min_normal_force((0.0, 0.0, -5.0), axis / math.sqrt(2), (0.0, 0.0, 0.0), 0.8, 0.01)
    assert a == pytest.approx(b) == pytest.approx(5.0 / 1.6)


def test_squeeze_scales_with_mass_and_friction_and_is_capped() -> None:
    light = squeeze_for(0.1, 1.0, Y, limit=40.0, floor=3.0)
    heavy = squeeze_for(1.0, 1.0, Y, limit=40.0, floor=3.0)
    slippery = squeeze_for(1.0, 0.4, Y, limit=40.0, floor=3.0)
    assert light.holds and heavy.holds and slippery.holds
    assert light.commanded == 3.0  # the floor: 2 x 0.49 N is too light to feel
    assert heavy.commanded == pytest.approx(2.0 * GRAVITY / 2.0)
    assert slippery.commanded == pytest.approx(2.0 * GRAVITY / 0.8)
    # Accelerating upwards at 3 m/s^2 asks for more.
    lifting = squeeze_for(1.0, 1.0, Y, acceleration=(0.0, 0.0, 3.0), limit=40.0)
    assert lifting.needed == pytest.approx((GRAVITY + 3.0) / 2.0)
    capped = squeeze_for(2.0, 0.3, Y, limit=40.0)
    assert capped.holds and capped.commanded == 40.0 and capped.needed < 40.0


def test_an_object_the_gripper_cannot_hold_says_why() -> None:
    s = squeeze_for(5.0, 0.2, Y, limit=40.0)
    assert not s.holds
    assert s.needed == pytest.approx(5.0 * GRAVITY / 0.4)
    assert "needs 123 N per finger, more than the gripper's 40 N" in s.reason


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"friction": 0.0}, "friction: expected a finite number > 0"),
    ({"friction": float("nan")}, "friction: expected a finite number > 0"),
    ({"patch_radius": 0.0}, "patch_radius: expected a finite number > 0 m"),
])
def test_bad_contact_parameters_are_named(kwargs: dict, match: str) -> None:
    args = {"friction": 1.0, "patch_radius": 0.01, **kwargs}
    with pytest.raises(ValueError, match=match):
        min_normal_force((0.0, 0.0, -1.0), Y, (0.0, 0.0, 0.0), **args)


def test_bad_squeeze_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="mass: expected a finite number >= 0 kg"):
        squeeze_for(-1.0, 1.0, Y, limit=10.0)
    with pytest.raises(ValueError, match="safety: expected a factor >= 1"):
        squeeze_for(1.0, 1.0, Y, limit=10.0, safety=0.5)
    with pytest.raises(ValueError, match="closing_axis: expected a non-zero vector"):
        squeeze_for(1.0, 1.0, (0.0, 0.0, 0.0), limit=10.0)
