"""Motion planning of the shipped skills: joint-space plans to a tip pose that clear the table.

:func:`plan_to_pose` puts together the final posture (:mod:`skills.posture`,
problem Pa), the minimum-jerk movement (:mod:`skills.motion`) and, when the
direct path dips below the table margin, a bounce (problem Pb), within the
joint speeds the robot's arbitrator allows (:func:`planning_speed`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from forethought.architecture.interfaces.geometry import max_joint_steps
from forethought.skills.base import SkillContext
from forethought.skills.kinematics import ArmKinematics
from forethought.skills.motion import JointTrajectory, minimum_duration
from forethought.skills.posture import solver_for

#: Fraction of a joint's velocity limit a planned movement may use at its peak.
SPEED_FRACTION = 0.8
#: Height (m) above the table the tip and fingers keep while moving (reach, place).
TABLE_MARGIN = 0.02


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
