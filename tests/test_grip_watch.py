"""skills.sensors.GripWatch: slip signs, re-squeezes and the slip it cannot stop (no physics)."""

from __future__ import annotations

import numpy as np
import pytest

from forethought.architecture.interfaces import (
    ArmState,
    GripperSpec,
    GripperState,
    RobotCommand,
    RobotState,
)
from forethought.architecture.interfaces.geometry import GRAVITY
from forethought.skills.sensors import RESQUEEZE_SETTLE, GripWatch

GRIPPER = GripperSpec(name="g", arm="arm", type="parallel", joints=("a", "b"),
                      finger_links=("l", "r"), tactile_links=("l", "r"), max_width=0.08,
                      min_width=0.0, max_force=40.0, max_speed=0.1)
HAND = 0.7  # kg beyond the wrist


def state(tactile=(10.0, 10.0), width=0.05, held=0.0, effort=10.0, t=0.0) -> RobotState:
    """A state holding an object: ``held`` kg hangs from the hand (wrist force down)."""
    fz = -(HAND + held) * GRAVITY
    arm = ArmState(q=np.zeros(7), dq=np.zeros(7), tau=np.zeros(7),
                   wrist_wrench=np.array([0.0, 0.0, fz, 0.0, 0.0, 0.0]))
    return RobotState(time=t, arms={"arm": arm},
                      grippers={"arm": GripperState(width, 0.0, effort, tuple(tactile))})


def watch(**kw) -> GripWatch:
    return GripWatch("arm", GRIPPER, state(), hand_mass=HAND, **kw)


def test_a_steady_grip_raises_nothing() -> None:
    w = watch(friction=1.5)
    w.weigh = True
    for k in range(50):
        v = w.check(state(tactile=(10.0 + 0.2 * np.sin(k), 9.8), held=0.3))
        assert v.command is None and v.failure is None
    assert w.resqueezes == []


def test_a_tactile_drop_resqueezes_and_the_command_is_added() -> None:
    w = watch()
    assert w.check(state(tactile=(6.0, 6.0))).command is None  # one period: could be noise
    v = w.check(state(tactile=(6.0, 6.0)))
    assert v.command is not None and v.command.force == pytest.approx(20.0)
    assert v.command.width == GRIPPER.min_width
    cmd = w.apply(RobotCommand(), v)
    assert cmd.grippers["arm"].force == pytest.approx(20.0)
    assert "tactile fell to 6.0 N from 10.0 N" in w.resqueezes[0]


def test_a_width_change_is_a_sign_of_slip() -> None:
    w = watch()
    w.check(state(width=0.047))
    v = w.check(state(width=0.047))
    assert v.command is not None and "width moved -3.0 mm" in w.resqueezes[0]


def test_signs_that_persist_at_the_limit_fail_as_a_slip() -> None:
    w = watch()
    for _ in range(10):
        v = w.check(state(tactile=(3.0, 3.0)))
        if v.failure:
            break
        if v.command is None:
            continue
        for _ in range(RESQUEEZE_SETTLE):  # the reference follows the new squeeze
            w.check(state(tactile=(10.0, 10.0)))
    assert v.failure is not None and v.failure.startswith("slip:")
    assert "at the gripper's limit 40 N" in v.failure
    assert w.squeeze == pytest.approx(40.0)


def test_lost_contact_is_a_slip_out_of_the_grip() -> None:
    w = watch()
    verdicts = [w.check(state(tactile=(0.0, 9.0))) for _ in range(3)]
    assert verdicts[-1].failure is not None
    assert "slip: the object slipped out of the grip (tactile [0.0, 9.0] N" in verdicts[-1].failure


def test_the_weight_held_sets_the_squeeze_once_it_is_weighed() -> None:
    w = watch(friction=0.6, safety=2.0)  # 10 N squeeze
    # On the table (not weighing yet) a heavy reading changes nothing.
    assert all(w.check(state(held=1.0)).command is None for _ in range(5))
    w.weigh = True
    v = w.check(state(held=1.0))
    v = v if v.command else w.check(state(held=1.0))
    # 1 kg: safety 2 x 9.81 N / (2 x 0.6) = 16.4 N, more than 10 N, and at least 2 x 10 N.
    assert v.command is not None and v.command.force == pytest.approx(20.0)
    assert "the wrist weighs 9.81 N held" in w.resqueezes[0]


def test_a_weight_beyond_the_gripper_fails_and_names_the_numbers() -> None:
    w = watch(friction=0.45)
    w.weigh = True
    w.check(state(held=5.0))
    v = w.check(state(held=5.0))
    assert v.failure is not None
    assert "slip: the held object weighs 49.1 N; at pad friction 0.45 it needs 54.5 N per " \
           "finger, more than the gripper's 40 N" in v.failure
