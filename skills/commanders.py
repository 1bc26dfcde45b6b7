"""Commanders: what a skill's ``step`` returns, one control period at a time.

Nothing here talks to a robot: :func:`hold` and :func:`arm_command` build one
:class:`~architecture.interfaces.RobotCommand`; :class:`JointMotion` and
:class:`CartesianLine` turn a planned movement into the command of each
control period.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from forethought.architecture.interfaces import ArmCommand, RobotCommand
from forethought.skills.kinematics import ArmKinematics, rotation_error
from forethought.skills.motion import JointTrajectory, cartesian_minimum_jerk, minimum_jerk_shape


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

    The tip position follows ``p0 + (p1 − p0) s(t/T)`` with the minimum-jerk
    profile ``s`` of eq. 4 applied to the path parameter; the orientation
    turns from the start's to ``r1`` (if given) about one fixed axis with the
    same profile. Each period solves a few damped-least-squares iterations
    from the last commanded posture toward the next point of the line and
    clips the joint step to ``step_limit`` (counted in ``clipped``). A target
    closer than ``position_tol`` (m) to the last commanded tip is not moved to
    (the IK's tolerance): a line of micrometre steps needs a finer one.
    """

    def __init__(self, arm: str, kin: ArmKinematics, q0: np.ndarray, p1: np.ndarray,
                 duration: float, dt: float, step_limit: np.ndarray,
                 r1: np.ndarray | None = None, position_tol: float = 1e-4) -> None:
        self.arm = arm
        self.position_tol = position_tol
        self.kin = kin
        self.q = np.asarray(q0, dtype=float).copy()
        self.p0, self.r0 = kin.fk(self.q)
        self.p1 = np.asarray(p1, dtype=float)
        self.turn = (np.zeros(3) if r1 is None
                     else rotation_error(np.asarray(r1, dtype=float), self.r0))
        self.duration = duration
        self.dt = dt
        self.step_limit = step_limit
        self.periods = int(np.ceil(duration / dt - 1e-9))
        self.clipped = 0

    def pose_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Tip position (3,) m and rotation (3, 3) of the line at time ``t`` s (clamped)."""
        tau = min(max(t / self.duration, 0.0), 1.0)
        s = float(minimum_jerk_shape(tau)[0])
        p, _ = cartesian_minimum_jerk(self.p0, self.p1, self.duration, t)
        return p, np.asarray(pin.exp3(self.turn * s)) @ self.r0

    def command(self, k: int) -> RobotCommand:
        t = min((k + 1) * self.dt, self.duration)
        p, r = self.pose_at(t)
        return self.toward(p, r)

    def toward(self, p: np.ndarray, r: np.ndarray | None = None) -> RobotCommand:
        """Command one period's step toward tip position ``p`` (m), rotation ``r`` (start's)."""
        ik = self.kin.ik_dls(self.q, p, self.r0 if r is None else r, max_iterations=4,
                             position_tol=self.position_tol)
        dq = ik.q - self.q
        big = np.abs(dq) > self.step_limit
        if big.any():
            self.clipped += 1
            dq = np.clip(dq, -self.step_limit, self.step_limit)
        self.q = self.q + dq
        return arm_command(self.arm, self.q, dq / self.dt)

    def finished(self, k: int) -> bool:
        return k >= self.periods


class Chain:
    """Run commanders one after the other (for example a joint movement, then a straight line).

    ``command(k)`` and ``finished(k)`` count periods over the whole chain; after
    the last part ends, the last part's final command repeats (it holds).
    """

    def __init__(self, parts: list[JointMotion | CartesianLine]) -> None:
        if not parts:
            raise ValueError("Chain: expected at least one part, got none")
        self.parts = parts
        self.starts = np.cumsum([0] + [p.periods for p in parts[:-1]]).tolist()
        self.periods = int(sum(p.periods for p in parts))

    def command(self, k: int) -> RobotCommand:
        for part, start in zip(reversed(self.parts), reversed(self.starts), strict=True):
            if k >= start:
                return part.command(k - start)
        return self.parts[0].command(k)

    def finished(self, k: int) -> bool:
        return k >= self.periods
