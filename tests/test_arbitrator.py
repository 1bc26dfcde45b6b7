"""The control arbitrator rejects unsafe commands with messages that say what and where."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from _panda_spec import panda_spec

from forethought.architecture.interfaces import ArmCommand, GripperCommand, RobotCommand, SceneSpec
from forethought.architecture.interfaces.errors import CommandRejected, RuntimeFault
from forethought.architecture.interfaces.geometry import max_joint_steps
from forethought.simulator.arbitrator import ControlArbitrator

SPEC = panda_spec()
ARM = SPEC.arms[0]
HOME = np.array(ARM.home)


@pytest.fixture
def arb() -> ControlArbitrator:
    return ControlArbitrator(SPEC)


def arm_cmd(q: object, dq: object = None) -> RobotCommand:
    return RobotCommand(arms={"arm": ArmCommand(q, dq)})  # type: ignore[arg-type]


def grip(width: float = 0.04, speed: float = 0.05, force: float = 20.0) -> RobotCommand:
    return RobotCommand(grippers={"arm": GripperCommand(width, speed, force)})


def check(arb: ControlArbitrator, cmd: RobotCommand, measured: np.ndarray = HOME) -> None:
    arb.check(cmd, {"arm": measured})


def test_command_rejected_is_a_runtime_fault() -> None:
    assert issubclass(CommandRejected, RuntimeFault)


def test_starts_at_home_with_the_gripper_open(arb: ControlArbitrator) -> None:
    np.testing.assert_array_equal(arb.targets["arm"].q, HOME)
    assert arb.grippers["arm"].width == SPEC.grippers[0].max_width


def test_small_step_is_accepted_and_becomes_the_target(arb: ControlArbitrator) -> None:
    q = HOME + 0.02
    check(arb, arm_cmd(q))
    np.testing.assert_array_equal(arb.targets["arm"].q, q)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_target_names_the_joint(arb: ControlArbitrator, bad: float) -> None:
    q = HOME.copy()
    q[2] = bad
    with pytest.raises(CommandRejected, match=r"arm 'arm'.*joint 'panda_joint3'.*must be finite"):
        check(arb, arm_cmd(q))


def test_out_of_limits_names_joint_value_and_limit(arb: ControlArbitrator) -> None:
    q = HOME.copy()
    q[3] = 0.01  # panda_joint4's upper limit is 0.0
    with pytest.raises(CommandRejected) as err:
        check(arb, arm_cmd(q), measured=q)
    msg = str(err.value)
    assert "arm 'arm'" in msg and "joint 'panda_joint4'" in msg
    assert "0.01" in msg and "[-3.1416, 0]" in msg


def test_too_fast_names_joint_step_and_limit(arb: ControlArbitrator) -> None:
    limit = np.array(max_joint_steps(ARM, SPEC.controller))
    q = HOME.copy()
    q[0] += limit[0] * 1.2
    with pytest.raises(
        CommandRejected, match=r"joint 'panda_joint1'.*in one control period.*limit is"
    ) as err:
        check(arb, arm_cmd(q))
    assert f"{limit[0]:.6g}" in str(err.value)
    q[0] = HOME[0] + limit[0] * 0.99
    check(arb, arm_cmd(q))  # just inside is fine


def test_rate_limit_is_the_smaller_of_velocity_and_max_joint_step() -> None:
    limit = np.array(max_joint_steps(ARM, SPEC.controller))
    by_velocity = (np.array(ARM.velocity_limits) * SPEC.controller.control_dt
                   * SPEC.controller.rate_margin)
    np.testing.assert_allclose(limit, np.minimum(by_velocity, SPEC.controller.max_joint_step))
    assert (limit <= by_velocity).all()


def test_the_controllers_rate_margin_sets_both_limits(arb: ControlArbitrator) -> None:
    strict = ControlArbitrator(replace(SPEC, controller=replace(SPEC.controller, rate_margin=1.0)))
    by_velocity = ARM.velocity_limits[0] * SPEC.controller.control_dt  # rad per period at 1.0 x
    assert by_velocity < SPEC.controller.max_joint_step, "test setup: the margin must matter"
    q = HOME.copy()
    q[0] += 0.5 * (by_velocity + min(by_velocity * 1.5, SPEC.controller.max_joint_step))
    check(arb, arm_cmd(q))  # inside the default margin of 1.5
    with pytest.raises(CommandRejected,
                       match=rf"joint 'panda_joint1'.*limit is {re.escape(f'{by_velocity:.6g}')}"):
        check(strict, arm_cmd(q))
    dq = np.zeros(7)
    dq[6] = 1.2 * ARM.velocity_limits[6]  # rad/s: within 1.5 x the velocity limit, beyond 1.0 x
    check(ControlArbitrator(SPEC), arm_cmd(HOME, dq))
    with pytest.raises(CommandRejected, match=r"velocity .* exceeds .* \(1\.0 x velocity limit\)"):
        check(strict, arm_cmd(HOME, dq))


def test_step_near_the_measured_position_is_accepted(arb: ControlArbitrator) -> None:
    # The arm was blocked 0.3 rad short of its target; a skill may replan from where it is.
    measured = HOME.copy()
    measured[1] += 0.3
    check(arb, arm_cmd(measured + 0.01), measured=measured)
    np.testing.assert_allclose(arb.targets["arm"].q, measured + 0.01)


def test_targets_walk_within_the_rate_limit(arb: ControlArbitrator) -> None:
    limit = np.array(max_joint_steps(ARM, SPEC.controller))
    step = 0.8 * limit.min()  # rad per period, whatever the control rate
    q = HOME.copy()
    for _ in range(20):
        q = q + step  # far from the start after 20 periods, but each step is small
        q[3] = min(q[3], -0.1)
        check(arb, arm_cmd(q), measured=HOME)
    np.testing.assert_allclose(arb.targets["arm"].q, q)


def test_velocity_feed_forward_is_checked(arb: ControlArbitrator) -> None:
    dq = np.zeros(7)
    dq[6] = 2.61 * 1.6
    with pytest.raises(CommandRejected, match=r"joint 'panda_joint7'.*velocity .* exceeds"):
        check(arb, arm_cmd(HOME, dq))


def test_wrong_shape_is_rejected(arb: ControlArbitrator) -> None:
    with pytest.raises(CommandRejected, match=r"must have shape \(7,\), got \(6,\)"):
        check(arb, arm_cmd(HOME[:6]))
    with pytest.raises(CommandRejected, match="not a numeric array"):
        check(arb, arm_cmd(["a"] * 7))


def test_unknown_arm_suggests_the_known_one(arb: ControlArbitrator) -> None:
    with pytest.raises(CommandRejected, match=r"unknown arm 'arms' \(did you mean 'arm'\?\)"):
        arb.check(RobotCommand(arms={"arms": ArmCommand(HOME)}), {})


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"force": 0.0}, r"force 0 N is outside \(0, 40\] N"),
        ({"force": -5.0}, r"force -5 N is outside"),
        ({"force": 41.0}, r"force 41 N is outside \(0, 40\] N"),
        ({"force": float("nan")}, r"force must be a finite number"),
        ({"speed": 0.0}, r"speed 0 m/s is outside \(0, 0.1\] m/s"),
        ({"speed": 0.2}, r"speed 0.2 m/s is outside"),
        ({"width": 0.09}, r"width 0.09 m is outside \[0, 0.08\] m"),
        ({"width": -0.001}, r"width -0.001 m is outside"),
    ],
)
def test_bad_gripper_commands(
    arb: ControlArbitrator, kwargs: dict[str, float], pattern: str
) -> None:
    with pytest.raises(CommandRejected, match=r"gripper 'hand' of arm 'arm': " + pattern):
        check(arb, grip(**kwargs))


def test_gripper_command_is_adopted(arb: ControlArbitrator) -> None:
    check(arb, grip(0.01, 0.05, 15.0))
    g = arb.grippers["arm"]
    assert (g.width, g.speed, g.force) == (0.01, 0.05, 15.0)


def test_a_rejected_command_changes_nothing(arb: ControlArbitrator) -> None:
    # Arm part valid, gripper part invalid: neither may be adopted.
    cmd = RobotCommand(
        arms={"arm": ArmCommand(HOME + 0.01)}, grippers={"arm": GripperCommand(0.02, 0.05, 0.0)}
    )
    with pytest.raises(CommandRejected):
        check(arb, cmd)
    np.testing.assert_array_equal(arb.targets["arm"].q, HOME)
    assert arb.grippers["arm"].width == SPEC.grippers[0].max_width


def test_world_rejects_before_advancing() -> None:
    from forethought.simulator.physics import PhysicsWorld

    with PhysicsWorld(SPEC, SceneSpec()) as world:
        world.step(None)
        t = world.time
        q = HOME.copy()
        q[4] = np.nan
        with pytest.raises(CommandRejected, match="panda_joint5"):
            world.step(arm_cmd(q))
        assert world.time == t
        np.testing.assert_array_equal(world.arbitrator.targets["arm"].q, HOME)
