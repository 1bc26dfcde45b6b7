"""Helpers shared by the shipped skills: parameters, sensors, limits, targets, motions.

Nothing here talks to a robot: the motion classes turn a plan into the
:class:`~architecture.interfaces.RobotCommand` of each control period, which a
skill's ``step`` returns.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from forethought.architecture.interfaces import (
    ArmCommand,
    GripperSpec,
    ObjectBelief,
    ParamSpec,
    RobotCommand,
    RobotState,
    SkillSpec,
    WorldInterface,
)
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.interfaces.geometry import max_joint_steps
from forethought.skills.base import Done, Skill, SkillContext
from forethought.skills.kinematics import ArmKinematics, kinematics_for, rotation_error, yaw_of
from forethought.skills.motion import JointTrajectory, cartesian_minimum_jerk, minimum_duration
from forethought.skills.posture import solver_for

#: Fraction of a joint's velocity limit a planned movement may use at its peak.
SPEED_FRACTION = 0.8
#: A tactile finger reading below this (N) means the finger touches nothing.
NO_CONTACT = 0.5
#: Height (m) above the table the tip and fingers keep while moving (reach, place).
TABLE_MARGIN = 0.02

HAND_PARAM = ParamSpec("hand", "hand", default="primary",
                       doc="the hand role that acts (the embodiment maps it to an arm)")


# --------------------------------------------------------------------------- parameters


def param(spec: SkillSpec, params: Mapping[str, Any], name: str) -> Any:
    """The value of parameter ``name``: given, or the spec's default; KeyError if required."""
    p = spec.param(name)
    if name in params:
        return params[name]
    if p.required:
        raise KeyError(f"skill '{spec.name}': required parameter '{name}' is missing")
    return p.default


def vec3(value: Any, name: str) -> np.ndarray:
    """A 3-vector from a tuple/list/array or an ``"x y z"`` string."""
    if isinstance(value, str):
        parts = value.replace(",", " ").split()
        value = [float(v) for v in parts]
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"parameter '{name}': expected three finite numbers, got {value!r}")
    return v


# --------------------------------------------------------------------------- context


def arm_kinematics(ctx: SkillContext) -> ArmKinematics:
    """The :class:`ArmKinematics` of ``ctx.arm``: from ``ctx.kinematics`` or built (cached)."""
    kin = ctx.kinematics.get(ctx.arm) if ctx.kinematics else None
    if not isinstance(kin, ArmKinematics):
        kin = kinematics_for(ctx.embodiment)[ctx.arm]
    return kin


def gripper_of(ctx: SkillContext) -> GripperSpec:
    try:
        return ctx.embodiment.gripper_of(ctx.arm)
    except KeyError:
        raise KeyError(f"{ctx.path}: arm '{ctx.arm}' has no gripper") from None


def planning_speed(ctx: SkillContext, kin: ArmKinematics) -> np.ndarray:
    """Joint speeds (n,) rad/s a plan may reach: within the velocity and per-period step limits.

    The arbitrator rejects a per-period step above
    :func:`~architecture.interfaces.geometry.max_joint_steps`; a plan keeps to
    ``SPEED_FRACTION`` of the smaller of that rate and the velocity limit.
    """
    dt = ctx.control_dt
    step = np.asarray(max_joint_steps(kin.arm, ctx.embodiment.controller))
    return SPEED_FRACTION * np.minimum(kin.velocity_limits, step / dt)


def max_step(ctx: SkillContext, kin: ArmKinematics) -> np.ndarray:
    """Largest per-period joint change (n,) rad a skill commands (below the arbitrator's)."""
    return planning_speed(ctx, kin) * ctx.control_dt


def hold(arm: str, q: np.ndarray) -> RobotCommand:
    """Hold an arm at ``q`` (rad) with zero velocity; grippers keep their command."""
    q = np.asarray(q, dtype=float)
    return RobotCommand(arms={arm: ArmCommand(q=q.copy(), dq=np.zeros_like(q))})


def arm_command(arm: str, q: np.ndarray, dq: np.ndarray) -> RobotCommand:
    return RobotCommand(arms={arm: ArmCommand(q=np.asarray(q, dtype=float).copy(),
                                              dq=np.asarray(dq, dtype=float).copy())})


# --------------------------------------------------------------------------- sensors


def wrist_force(state: RobotState, arm: str) -> np.ndarray:
    """Force part (3,) N, world frame, of the wrist wrench (what the hand exerts on the arm)."""
    return np.asarray(state.arms[arm].wrist_wrench, dtype=float)[:3].copy()


def tactile(state: RobotState, arm: str) -> np.ndarray:
    """Tactile readings (k,) N of the arm's gripper, one per tactile finger."""
    return np.asarray(state.grippers[arm].tactile, dtype=float)


# --------------------------------------------------------------------------- world


def lookup_target(world: WorldInterface,
                  name: str) -> tuple[np.ndarray, float, ObjectBelief | None]:
    """Position (3,) m, yaw (rad) and belief (None for a marker) of an object or marker ``name``."""
    if name in world.object_names():
        b = world.object(name)
        return np.asarray(b.pose.position, dtype=float), yaw_of(b.pose.orientation), b
    try:
        m = world.marker(name)
    except KeyError:
        known = list(world.object_names())
        raise KeyError(f"target '{name}' is neither an object nor a marker the world knows"
                       f"{did_you_mean(name, known)}") from None
    return np.asarray(m.pose.position, dtype=float), yaw_of(m.pose.orientation), None


# --------------------------------------------------------------------------- motions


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


def tip_error(kin: ArmKinematics, q: np.ndarray, position: np.ndarray,
              rotation: np.ndarray | None = None) -> tuple[float, float]:
    """Position (m) and rotation (rad) error of the tip at ``q`` against a target."""
    p, r = kin.fk(q)
    er = 0.0 if rotation is None else float(np.linalg.norm(rotation_error(rotation, r)))
    return float(np.linalg.norm(np.asarray(position) - p)), er


def mean_recent(values: Sequence[float], n: int) -> float:
    """Mean of the last ``n`` values (all when fewer)."""
    tail = list(values)[-n:]
    return float(np.mean(tail)) if tail else 0.0


# --------------------------------------------------------------------------- joint-space plans


class MotionPlan:
    """A planned joint-space movement to a tip pose, or why there is none.

    ``trajectory`` is None when planning failed (``message`` says why);
    ``notes`` lists what the planner changed (a longer duration, a bounce).
    """

    def __init__(self, trajectory: JointTrajectory | None, message: str = "",
                 notes: Sequence[str] = (), *, lengthened: bool = False, bounced: bool = False,
                 clearance: float = 0.0) -> None:
        self.trajectory = trajectory
        self.message = message
        self.notes = list(notes)
        self.lengthened = lengthened
        self.bounced = bounced
        self.clearance = clearance  # m, lowest margin of the path above the table bounds

    @property
    def ok(self) -> bool:
        return self.trajectory is not None


#: Samples (including both ends) at which a planned path is checked against the table.
PATH_SAMPLES = 21
#: How far (m) above the higher end of a movement the raised via-posture of a bounce goes.
BOUNCE_RAISE = 0.15


def clearance_bounds(kin: ArmKinematics, q0: np.ndarray, qf: np.ndarray, table_z: float,
                     margin: float) -> np.ndarray:
    """Lowest allowed z (k,) m of each clearance point along a movement from ``q0`` to ``qf``.

    ``table_z + margin``, lowered for a point that starts or ends below it (a
    low target, such as a grasp near the table) to 5 mm under its lower end.
    """
    z0 = kin.clearance_points(q0)[:, 2]
    zf = kin.clearance_points(qf)[:, 2]
    return np.minimum(table_z + margin, np.minimum(z0, zf) - 0.005)


def path_clearance(kin: ArmKinematics, trajectory: JointTrajectory, bounds: np.ndarray,
                   samples: int = PATH_SAMPLES) -> float:
    """Lowest margin (m) of the clearance points above ``bounds`` over ``samples`` instants."""
    qs, _ = trajectory.sample(np.linspace(0.0, trajectory.duration, samples))
    return float(min(np.min(kin.clearance_points(q)[:, 2] - bounds) for q in qs))


def plan_to_pose(ctx: SkillContext, kin: ArmKinematics, q0: np.ndarray, position: np.ndarray,
                 rotation: np.ndarray, duration: float, *, table_z: float,
                 margin: float = TABLE_MARGIN) -> MotionPlan:
    """Plan a table-clear movement of the tip to a pose (seed 000 eq. 3-15).

    1. Solve the final posture (Pa) from ``q0``.
    2. Minimum-jerk joint trajectory over ``duration``, lengthened if a joint
       would exceed :func:`planning_speed`.
    3. Check the tip and fingers against the table at :data:`PATH_SAMPLES`
       instants; if they dip below, add a bounce (eq. 5) whose posture solves
       Pb, starting from a raised via-posture found by IK, and check again.
    """
    solver = solver_for(kin)
    q0 = np.clip(np.asarray(q0, dtype=float), kin.lower, kin.upper)
    pa = solver.final_posture(q0, position, rotation)
    if not pa.success:
        return MotionPlan(None, f"no final posture puts the tip at "
                                f"({position[0]:.3f}, {position[1]:.3f}, {position[2]:.3f}) m: "
                                f"{pa.message}")
    notes = [] if pa.method == "ipopt" else [f"final posture by DLS ({pa.message})"]
    qf = pa.q
    speed = planning_speed(ctx, kin)
    need = minimum_duration(q0, qf, speed)
    lengthened = need > duration
    traj = JointTrajectory(q0, qf, max(duration, need, ctx.control_dt))
    bounds = clearance_bounds(kin, q0, qf, table_z, margin)
    low = path_clearance(kin, traj, bounds)
    bounced = False
    if low < 0.0:
        bounced = True
        p0, _ = kin.fk(q0)
        via_p = 0.5 * (p0 + np.asarray(position))
        via_p[2] = max(p0[2], float(position[2])) + BOUNCE_RAISE
        via = kin.ik_dls(0.5 * (q0 + qf), via_p, rotation, max_iterations=100).q
        guess = np.clip(via + 0.5 * q0 - 0.5 * qf, kin.lower, kin.upper)
        # A few mm of slack: Pb holds at its samples, the check also looks between them.
        pb = solver.bounce_posture(q0, qf, bounds + 0.003, guess)
        thetab = pb.q if pb.success else guess
        need = minimum_duration(q0, qf, speed, thetab)
        lengthened = lengthened or need > duration
        traj = JointTrajectory(q0, qf, max(duration, need), thetab)
        low = path_clearance(kin, traj, bounds)
        if low < -1e-3:
            return MotionPlan(None, f"the direct path dips {-low * 1000:.0f} mm below the table "
                                    f"margin and no bounce posture clears it ({pb.message})",
                              clearance=low)
        notes.append("bounce posture added to clear the table"
                     + ("" if pb.success else " (raised via-posture; Pb failed)"))
    if lengthened:
        notes.append(f"duration lengthened from {duration:.2f} s to {traj.duration:.2f} s "
                     f"to respect the joint velocity limits")
    return MotionPlan(traj, notes=notes, lengthened=lengthened, bounced=bounced, clearance=low)


# --------------------------------------------------------------------------- vertical moves

#: Consecutive periods a finger must read no contact before a held object counts as lost.
LOST_PERIODS = 3
#: Tip error (m) allowed at the end of a vertical move.
END_TOLERANCE = 0.01
#: Longest settle (s) after a vertical move without a post hold.
VERTICAL_SETTLE = 0.5


class VerticalMove(Skill):
    """A straight vertical tip move with optional still holds before and after (lift, retreat).

    Subclasses set ``spec``, ``pre_hold``/``post_hold`` (s) and ``watch_grip``
    and call :meth:`_start` from ``on_start``. While ``watch_grip``, any tactile
    finger below :data:`NO_CONTACT` for :data:`LOST_PERIODS` periods fails.
    """

    pre_hold = 0.0
    post_hold = 0.0
    watch_grip = False

    def _start(self, state: RobotState, rise: float, duration: float) -> None:
        arm = self.ctx.arm
        self.kin = arm_kinematics(self.ctx)
        self.q_last = np.asarray(state.arms[arm].q, dtype=float).copy()
        p0, _ = self.kin.fk(self.q_last)
        self.goal = p0 + np.array([0.0, 0.0, rise])
        self.line = CartesianLine(arm, self.kin, self.q_last, self.goal, max(duration, 1e-3),
                                  self.ctx.control_dt, max_step(self.ctx, self.kin))
        self.phase = "pre" if self.pre_hold > 0.0 else "move"
        self.phase_start = state.time
        self.k = 0
        self.fz_post: list[tuple[float, float]] = []
        self.lost = 0
        self.final_error = float("nan")

    def _grip_lost(self, state: RobotState) -> bool:
        if not self.watch_grip:
            return False
        touch = tactile(state, self.ctx.arm)
        self.lost = self.lost + 1 if bool(np.any(touch < NO_CONTACT)) else 0
        return self.lost >= LOST_PERIODS

    def step(self, state: RobotState) -> RobotCommand | Done:
        arm = self.ctx.arm
        q = np.asarray(state.arms[arm].q, dtype=float)
        self.q_last = q.copy()
        fz = float(wrist_force(state, arm)[2])
        if self._grip_lost(state):
            touch = np.round(tactile(state, arm), 2).tolist()
            return Done("failure", f"{self.ctx.path}: {self.spec.name}: tactile contact lost "
                                   f"(tactile {touch} N): the object slipped or dropped")
        t = state.time - self.phase_start
        if self.phase == "pre":
            if t >= self.pre_hold - 1e-9:
                self.phase, self.phase_start = "move", state.time
            else:
                return hold(arm, self.line.q)
        if self.phase == "move":
            if not self.line.finished(self.k):
                cmd = self.line.command(self.k)
                self.k += 1
                return cmd
            self.phase, self.phase_start = "post", state.time
            t = 0.0
        self.final_error, _ = tip_error(self.kin, q, self.goal)
        if self.post_hold > 0.0:
            if t < self.post_hold - 1e-9:
                self.fz_post.append((t, fz))
                return hold(arm, self.line.q)
        elif self.final_error > END_TOLERANCE and t < VERTICAL_SETTLE - 1e-9:
            return hold(arm, self.line.q)
        if self.final_error > END_TOLERANCE:
            return Done("failure", f"{self.ctx.path}: {self.spec.name}: tip ended "
                                   f"{self.final_error * 1000:.1f} mm from its goal "
                                   f"(tolerance {END_TOLERANCE * 1000:.0f} mm)")
        return Done("success", "")

    def on_halt(self) -> RobotCommand | None:
        return hold(self.ctx.arm, self.q_last)

    def signals(self) -> dict[str, Any]:
        return {"tip_error": self.final_error} if np.isfinite(self.final_error) else {}
