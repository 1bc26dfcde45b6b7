"""The control arbitrator: every command is checked here before an actuator sees it.

Seed 003 §3.4: the high-level controller's primitive controllers emit the
same signals as on the real robot, and the control arbitrator routes them to
the (simulated) actuators. Here it also guards them (DESIGN.md "Determinism,
time and faults"): finite numbers, inside the joint limits, inside the rate
limit (:func:`~architecture.interfaces.geometry.max_joint_steps`, the one skills
plan for), and gripper commands inside the gripper's width, force and speed
ranges. A violation raises :class:`~architecture.interfaces.errors.CommandRejected`
whose message names the arm, the joint, the value and the limit. Accepted
targets go to the motors through :func:`send_arm_targets` and
:func:`send_gripper_command`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pybullet

from forethought.architecture.interfaces import (
    ArmCommand,
    ControllerSpec,
    EmbodimentSpec,
    GripperCommand,
    GripperSpec,
    RobotCommand,
)
from forethought.architecture.interfaces.errors import CommandRejected, did_you_mean
from forethought.architecture.interfaces.geometry import max_joint_steps

if TYPE_CHECKING:
    from forethought.simulator.scene_builder import ArmHandles, GripperHandles

#: Slack on limits for floating point round-off, in the command's unit.
LIMIT_SLACK = 1e-9


@dataclass
class ArmTarget:
    """The motor targets an arm currently holds: position (rad) and velocity (rad/s)."""

    q: np.ndarray
    dq: np.ndarray

    def copy(self) -> ArmTarget:
        return ArmTarget(self.q.copy(), self.dq.copy())


class ControlArbitrator:
    """Checks commands against an embodiment's limits and remembers the accepted targets.

    ``targets`` holds, per arm, the last accepted (or reset) joint targets, and
    ``grippers`` the last accepted gripper command; absent arms and grippers
    keep them. The physics world reads both to drive its motors.
    """

    def __init__(self, embodiment: EmbodimentSpec) -> None:
        self.embodiment = embodiment
        c = embodiment.controller
        self._margin = c.rate_margin
        self._arms = {a.name: a for a in embodiment.arms}
        self._grippers = {g.arm: g for g in embodiment.grippers}
        self._lower = {a.name: np.asarray(a.lower, dtype=float) for a in embodiment.arms}
        self._upper = {a.name: np.asarray(a.upper, dtype=float) for a in embodiment.arms}
        self._vel = {a.name: np.asarray(a.velocity_limits, dtype=float) for a in embodiment.arms}
        self._step = {a.name: np.asarray(max_joint_steps(a, c)) for a in embodiment.arms}
        self.targets: dict[str, ArmTarget] = {
            a.name: ArmTarget(np.asarray(a.home, dtype=float), np.zeros(len(a.joints)))
            for a in embodiment.arms
        }
        self.grippers: dict[str, GripperCommand] = {
            g.arm: GripperCommand(width=g.max_width, speed=g.max_speed, force=g.max_force)
            for g in embodiment.grippers
        }

    # ------------------------------------------------------------------ checks

    def check(self, command: RobotCommand, measured_q: Mapping[str, np.ndarray]) -> None:
        """Validate ``command`` and, only if all of it is valid, adopt its targets.

        ``measured_q`` maps arm names to measured joint positions (n,) rad; a
        joint step is allowed if it is within the rate limit of either the
        previous target or the measured position (so a skill may replan from
        where a blocked arm really is).
        """
        arms: dict[str, ArmTarget] = {}
        for name, c in command.arms.items():
            if name not in self._arms:
                raise self._unknown("arm", name, self._arms)
            arms[name] = self._check_arm(name, c, measured_q[name])
        grippers: dict[str, GripperCommand] = {}
        for name, gc in command.grippers.items():
            if name not in self._grippers:
                raise self._unknown("gripper of arm", name, self._grippers)
            grippers[name] = self._check_gripper(name, gc)
        self.targets.update(arms)
        self.grippers.update(grippers)

    @staticmethod
    def _unknown(what: str, name: str, known: Mapping[str, object]) -> CommandRejected:
        return CommandRejected(
            f"command rejected: unknown {what} '{name}'{did_you_mean(name, known)}; "
            f"known: {', '.join(sorted(known))}"
        )

    def _check_arm(self, name: str, cmd: ArmCommand, measured: np.ndarray) -> ArmTarget:
        arm = self._arms[name]
        n = len(arm.joints)
        q = _as_vector(cmd.q, arm.joints, f"arm '{name}' target q")
        dq = np.zeros(n) if cmd.dq is None else _as_vector(cmd.dq, arm.joints, f"arm '{name}' dq")
        for i, joint in enumerate(arm.joints):
            lo, hi = self._lower[name][i], self._upper[name][i]
            if not lo - LIMIT_SLACK <= q[i] <= hi + LIMIT_SLACK:
                raise CommandRejected(
                    f"command rejected: arm '{name}' joint '{joint}': target {q[i]:.6g} rad is "
                    f"outside its limits [{lo:.6g}, {hi:.6g}] rad"
                )
            vmax = self._vel[name][i] * self._margin
            if abs(dq[i]) > vmax + LIMIT_SLACK:
                raise CommandRejected(
                    f"command rejected: arm '{name}' joint '{joint}': velocity {dq[i]:.6g} rad/s "
                    f"exceeds {vmax:.6g} rad/s ({self._margin} x velocity limit)"
                )
        prev = self.targets[name].q
        step = self._step[name]
        too_fast = (np.abs(q - prev) > step + LIMIT_SLACK) & (
            np.abs(q - measured) > step + LIMIT_SLACK
        )
        if too_fast.any():
            i = int(np.argmax(too_fast))
            raise CommandRejected(
                f"command rejected: arm '{name}' joint '{arm.joints[i]}': target {q[i]:.6g} rad "
                f"moves {abs(q[i] - prev[i]):.6g} rad from the previous target {prev[i]:.6g} rad "
                f"(measured {measured[i]:.6g} rad) in one control period; the limit is "
                f"{step[i]:.6g} rad per period"
            )
        return ArmTarget(q, dq)

    def _check_gripper(self, arm: str, cmd: GripperCommand) -> GripperCommand:
        g: GripperSpec = self._grippers[arm]
        prefix = f"command rejected: gripper '{g.name}' of arm '{arm}'"
        values = {"width": cmd.width, "speed": cmd.speed, "force": cmd.force}
        for key, v in values.items():
            if not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
                raise CommandRejected(f"{prefix}: {key} must be a finite number, got {v!r}")
        width, speed, force = float(cmd.width), float(cmd.speed), float(cmd.force)
        if not g.min_width - LIMIT_SLACK <= width <= g.max_width + LIMIT_SLACK:
            raise CommandRejected(
                f"{prefix}: width {width:.6g} m is outside [{g.min_width:.6g}, {g.max_width:.6g}] m"
            )
        if not 0.0 < force <= g.max_force + LIMIT_SLACK:
            raise CommandRejected(
                f"{prefix}: force {force:.6g} N is outside (0, {g.max_force:.6g}] N"
            )
        if not 0.0 < speed <= g.max_speed + LIMIT_SLACK:
            raise CommandRejected(
                f"{prefix}: speed {speed:.6g} m/s is outside (0, {g.max_speed:.6g}] m/s"
            )
        width = min(max(width, g.min_width), g.max_width)
        return GripperCommand(
            width=width, speed=min(speed, g.max_speed), force=min(force, g.max_force)
        )

    # ------------------------------------------------------------------ resets and bookkeeping

    def reset_arm(self, arm: str, q: np.ndarray) -> None:
        """Targets jump to ``q`` (used when the world teleports an arm)."""
        self.targets[arm] = ArmTarget(np.asarray(q, dtype=float).copy(), np.zeros(len(q)))

    def reset_gripper_width(self, arm: str, width: float) -> None:
        c = self.grippers[arm]
        self.grippers[arm] = GripperCommand(width=width, speed=c.speed, force=c.force)

    def save(self) -> tuple[dict[str, ArmTarget], dict[str, GripperCommand]]:
        return ({k: v.copy() for k, v in self.targets.items()}, dict(self.grippers))

    def restore(self, saved: tuple[dict[str, ArmTarget], dict[str, GripperCommand]]) -> None:
        targets, grippers = saved
        self.targets = {k: v.copy() for k, v in targets.items()}
        self.grippers = dict(grippers)


def _as_vector(values: Any, joints: tuple[str, ...], what: str) -> np.ndarray:
    """``values`` as a finite float (n,) array, one per joint; else CommandRejected saying why."""
    n = len(joints)
    try:
        v = np.array(values, dtype=float, copy=True).reshape(-1)
    except (TypeError, ValueError) as e:
        raise CommandRejected(f"command rejected: {what} is not a numeric array ({e})") from None
    if v.shape != (n,) or np.ndim(values) != 1:
        raise CommandRejected(
            f"command rejected: {what} must have shape ({n},), got {np.shape(values)}"
        )
    bad = ~np.isfinite(v)
    if bad.any():
        i = int(np.argmax(bad))
        raise CommandRejected(
            f"command rejected: {what}: joint '{joints[i]}' value is {v[i]} (must be finite)"
        )
    return v


# --------------------------------------------------------------------------- actuators


def send_arm_targets(client: Any, h: ArmHandles, t: ArmTarget, ctl: ControllerSpec) -> None:
    """Route accepted arm targets to the joint motors (POSITION_CONTROL, effort-limited)."""
    n = len(h.joints)
    client.setJointMotorControlArray(
        h.body,
        h.joints,
        pybullet.POSITION_CONTROL,
        targetPositions=t.q.tolist(),
        targetVelocities=t.dq.tolist(),
        forces=list(h.spec.effort_limits),
        positionGains=[ctl.position_gain] * n,
        velocityGains=[ctl.velocity_gain] * n,
    )


def send_gripper_command(
    client: Any, g: GripperHandles, c: GripperCommand, ctl: ControllerSpec
) -> None:
    """Route an accepted gripper command to the finger motors.

    Each of the k fingers moves toward ``width / k`` at most at ``speed / k``
    and pushes with at most ``force``: blocked by an object, it holds that force.
    """
    k = len(g.joints)
    for j in g.joints:
        client.setJointMotorControl2(
            g.body,
            j,
            pybullet.POSITION_CONTROL,
            targetPosition=c.width / k,
            force=c.force,
            maxVelocity=c.speed / k,
            positionGain=ctl.position_gain,
            velocityGain=ctl.velocity_gain,
        )
