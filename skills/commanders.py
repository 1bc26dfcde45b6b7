"""Commanders: what a skill's ``step`` returns, one control period at a time.

Nothing here talks to a robot: :func:`hold` and :func:`arm_command` build one
:class:`~architecture.interfaces.RobotCommand`; :class:`JointMotion` and
:class:`CartesianLine` turn a planned movement into the command of each
control period.
"""

from __future__ import annotations

import numpy as np

from forethought.architecture.interfaces import ArmCommand, RobotCommand
from forethought.skills.kinematics import ArmKinematics
from forethought.skills.motion import JointTrajectory, cartesian_minimum_jerk


def hold(arm: str, q: np.ndarray) -> RobotCommand:
    """Hold an arm at ``q`` (rad) with zero velocity; grippers keep their command."""
    q = np.asarray(q, dtype=float)
    return RobotCommand(arms={arm: ArmCommand(q=q.copy(), dq=np.zeros_like(q))})


def arm_command(arm: str, q: np.ndarray, dq: np.ndarray) -> RobotCommand:
    return RobotCommand(arms={arm: ArmCommand(q=np.asarray(q, dtype=float).copy(),
                                              dq=np.asarray(dq, dtype=float).copy())})


class JointMotion:
    """Command a planned :class:`JointTrajectory`, then hold its end posture while settling.

    ``command(k)`` gives the command of control period ``k`` (0-based): the
    trajectory's position and velocity at ``(k + 1) * dt`` (the state that
    period should reach), and after the end the final posture at rest.

    With ``lower`` and ``upper`` (n,) rad the commanded positions are clipped to
    them: a bounce trajectory (seed 000 eq. 5) keeps to the limits only at the
    samples of problem Pb, and a posture at a limit may overshoot it slightly
    in between, which the robot's arbitrator would reject.
    """

    def __init__(self, arm: str, trajectory: JointTrajectory, dt: float,
                 lower: np.ndarray | None = None, upper: np.ndarray | None = None) -> None:
        self.arm = arm
        self.trajectory = trajectory
        self.dt = dt
        self.periods = int(np.ceil(trajectory.duration / dt - 1e-9))
        self.lower = None if lower is None else np.asarray(lower, dtype=float)
        self.upper = None if upper is None else np.asarray(upper, dtype=float)

    def command(self, k: int) -> RobotCommand:
        if k >= self.periods:
            return hold(self.arm, self._clip(self.trajectory.thetaf))
        q, dq = self.trajectory.sample((k + 1) * self.dt)
        return arm_command(self.arm, self._clip(q), dq)

    def _clip(self, q: np.ndarray) -> np.ndarray:
        if self.lower is None and self.upper is None:
            return q
        return np.clip(q, self.lower, self.upper)

    def finished(self, k: int) -> bool:
        return k >= self.periods


class CartesianLine:
    """Move the tip on a straight minimum-jerk line (seed 000 eq. 4 in Cartesian space).

    Each period solves a few damped-least-squares iterations from the last
    commanded posture toward the next point of the line, keeping the start
    orientation, and clips the joint step to ``step_limit``.
    """

    def __init__(self, arm: str, kin: ArmKinematics, q0: np.ndarray, p1: np.ndarray,
                 duration: float, dt: float, step_limit: np.ndarray) -> None:
        self.arm = arm
        self.kin = kin
        self.q = np.asarray(q0, dtype=float).copy()
        self.p0, self.r0 = kin.fk(self.q)
        self.p1 = np.asarray(p1, dtype=float)
        self.duration = duration
        self.dt = dt
        self.step_limit = step_limit
        self.periods = int(np.ceil(duration / dt - 1e-9))
        self.clipped = 0

    def command(self, k: int) -> RobotCommand:
        t = min((k + 1) * self.dt, self.duration)
        p, _ = cartesian_minimum_jerk(self.p0, self.p1, self.duration, t)
        return self.toward(p)

    def toward(self, p: np.ndarray) -> RobotCommand:
        """Command one period's step toward tip position ``p`` (m) with the start orientation."""
        ik = self.kin.ik_dls(self.q, p, self.r0, max_iterations=4)
        dq = ik.q - self.q
        big = np.abs(dq) > self.step_limit
        if big.any():
            self.clipped += 1
            dq = np.clip(dq, -self.step_limit, self.step_limit)
        self.q = self.q + dq
        return arm_command(self.arm, self.q, dq / self.dt)

    def finished(self, k: int) -> bool:
        return k >= self.periods
