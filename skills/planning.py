"""Motion planning of the shipped skills: joint-space plans to a tip pose that clear obstacles.

:func:`plan_to_pose` puts together the final posture (:mod:`skills.posture`,
problem Pa, with the obstacle constraints of :mod:`skills.avoidance` when
there are obstacles), the minimum-jerk movement (:mod:`skills.motion`) and,
when the direct path dips below the table margin or brings an arm sphere
within the collision margin of an obstacle (:mod:`skills.collision`), a
bounce (problem Pb), within the joint speeds the robot's arbitrator allows
(:func:`planning_speed`). A path no bounce clears fails with a message that
names the link and what it would hit.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from forethought.architecture.interfaces.geometry import max_joint_steps
from forethought.skills.avoidance import (
    avoiding_solver_for,
    collision_free_posture,
    split_obstacles,
)
from forethought.skills.base import SkillContext
from forethought.skills.collision import ArmSpheres, Hit, Obstacle, closest_hit
from forethought.skills.kinematics import ArmKinematics, aimed_start
from forethought.skills.motion import JointTrajectory, minimum_duration
from forethought.skills.posture import PostureResult, solver_for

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
                 clearance: float = 0.0, hit: Hit | None = None) -> None:
        self.trajectory = trajectory
        self.message = message
        self.notes = list(notes)
        self.lengthened = lengthened
        self.bounced = bounced
        self.clearance = clearance  # m, lowest margin of the path above the table bounds
        self.hit = hit  # closest approach of an arm sphere to an obstacle along the path
        self.bounce_times: list[float] = []  # s, wall time of each Pb solve
        # The failure is the hand or fingers hitting something at the goal pose itself.
        self.grasp_pose_hit = False


#: Samples (including both ends) at which a planned path is checked against the table.
PATH_SAMPLES = 21
#: How far (m) above the higher end of a movement the raised via-posture of a bounce goes.
BOUNCE_RAISE = 0.15
#: Extra clearance (m) Pb aims for beyond what the path check demands, tried in turn: its
#: obstacle samples are sparser than the check's.
BOUNCE_SLACK = (0.005, 0.02, 0.04)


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


def path_hit(spheres: ArmSpheres, trajectory: JointTrajectory, obstacles: Sequence[Obstacle],
             table_z: float, samples: int = PATH_SAMPLES) -> Hit | None:
    """The closest approach of an arm sphere to an obstacle (or the table) along a path."""
    qs, _ = trajectory.sample(np.linspace(0.0, trajectory.duration, samples))
    worst: Hit | None = None
    for q in qs:
        h = closest_hit(spheres, q, obstacles, table_z)
        if h is not None and (worst is None or h.clearance < worst.clearance):
            worst = h
    return worst


def _allowed(spheres: ArmSpheres, q0: np.ndarray, qf: np.ndarray,
             obstacles: Sequence[Obstacle], table_z: float, margin: float) -> float:
    """Clearance (m) a path must keep: the margin, or 1 mm less than at a closer end."""
    ends = [closest_hit(spheres, q, obstacles, table_z) for q in (q0, qf)]
    return min([margin] + [h.clearance - 0.001 for h in ends if h is not None])


def _final_posture(kin: ArmKinematics, q0: np.ndarray, position: np.ndarray,
                   rotation: np.ndarray, obstacles: Sequence[Obstacle],
                   spheres: ArmSpheres | None, table_z: float) -> PostureResult:
    if spheres is None:
        return solver_for(kin).final_posture(q0, position, rotation)
    res, _ = collision_free_posture(kin, spheres, q0, position, rotation, obstacles,
                                    table_z=table_z, margin=spheres.margin)
    return res


def plan_to_pose(ctx: SkillContext, kin: ArmKinematics, q0: np.ndarray, position: np.ndarray,
                 rotation: np.ndarray, duration: float, *, table_z: float,
                 margin: float = TABLE_MARGIN, obstacles: Sequence[Obstacle] = (),
                 spheres: ArmSpheres | None = None) -> MotionPlan:
    """Plan a collision-free movement of the tip to a pose (seed 000 eq. 3-15).

    1. Solve the final posture (Pa) from ``q0``; with ``spheres``, keeping
       ``spheres.margin`` from ``obstacles`` and the table (eq. 9).
    2. Minimum-jerk joint trajectory over ``duration``, lengthened if a joint
       would exceed :func:`planning_speed`.
    3. Check the tip and fingers against the table, and with ``spheres`` the
       arm's spheres against the obstacles, at :data:`PATH_SAMPLES` instants;
       if the path dips below or comes too close, add a bounce (eq. 5) whose
       posture solves Pb (with eq. 13 against the obstacles), starting from a
       raised via-posture found by IK, and check again.
    4. With obstacles, when no final posture near ``q0`` keeps clear, or no
       bounce clears the path to it, Pa is solved once more from
       :func:`aimed_start` (the first joint turned toward the target) and
       steps 2-3 repeated from ``q0``; the first plan that clears is kept,
       otherwise the first attempt's reason is reported.
    """
    q0 = np.clip(np.asarray(q0, dtype=float), kin.lower, kin.upper)
    first = _plan_from(ctx, kin, q0, q0, position, rotation, duration, table_z=table_z,
                       margin=margin, obstacles=obstacles, spheres=spheres)
    if first.trajectory is not None or spheres is None or not obstacles or first.grasp_pose_hit:
        return first
    aim = aimed_start(kin, q0, position)
    if aim is None:
        return first
    second = _plan_from(ctx, kin, q0, aim, position, rotation, duration, table_z=table_z,
                        margin=margin, obstacles=obstacles, spheres=spheres)
    if second.trajectory is None:
        first.bounce_times += second.bounce_times
        return first
    second.notes.insert(0, f"final posture from the first joint turned toward the target "
                           f"({first.message})")
    second.bounce_times = first.bounce_times + second.bounce_times
    return second


def _plan_from(ctx: SkillContext, kin: ArmKinematics, q0: np.ndarray, start: np.ndarray,
               position: np.ndarray, rotation: np.ndarray, duration: float, *,
               table_z: float, margin: float, obstacles: Sequence[Obstacle],
               spheres: ArmSpheres | None) -> MotionPlan:
    """Steps 1-3 of :func:`plan_to_pose`, Pa solved from ``start``, the movement from ``q0``."""
    pa = _final_posture(kin, start, position, rotation, obstacles, spheres, table_z)
    if not pa.success:
        plan = MotionPlan(None, f"no final posture puts the tip at "
                                f"({position[0]:.3f}, {position[1]:.3f}, {position[2]:.3f}) m: "
                                f"{pa.message}")
        # The hand rides on the tip pose: no other posture moves it off what it would hit.
        plan.grasp_pose_hit = "gripper would hit" in pa.message
        return plan
    notes = [f"final posture by DLS ({pa.message})"] if pa.method == "dls" else []
    if pa.extra.get("constrained"):
        notes.append("final posture moved away from an obstacle (eq. 9)")
    qf = pa.q
    speed = planning_speed(ctx, kin)
    need = minimum_duration(q0, qf, speed)
    lengthened = need > duration
    traj = JointTrajectory(q0, qf, max(duration, need, ctx.control_dt))
    bounds = clearance_bounds(kin, q0, qf, table_z, margin)
    low = path_clearance(kin, traj, bounds)
    allowed, hit = 0.0, None
    if spheres is not None:
        allowed = _allowed(spheres, q0, qf, obstacles, table_z, spheres.margin)
        hit = path_hit(spheres, traj, obstacles, table_z)
    collides = hit is not None and hit.clearance < allowed - 1e-4
    if low >= 0.0 and not collides:
        return _done(traj, notes, duration, lengthened, False, low, hit)
    p0, _ = kin.fk(q0)
    via_p = 0.5 * (p0 + np.asarray(position))
    via_p[2] = max(p0[2], float(position[2])) + BOUNCE_RAISE
    via = kin.ik_dls(0.5 * (q0 + qf), via_p, rotation, max_iterations=100).q
    guess = np.clip(via + 0.5 * q0 - 0.5 * qf, kin.lower, kin.upper)
    # Slack: Pb holds at its samples, the check also looks between them; more if needed.
    pb_times = []
    for extra in BOUNCE_SLACK:
        pb = _bounce(kin, spheres, q0, qf, bounds + 0.003, guess, obstacles, table_z,
                     allowed + extra)
        pb_times.append(pb.solve_time)
        thetab = pb.q if pb.success else guess
        need = minimum_duration(q0, qf, speed, thetab)
        traj = JointTrajectory(q0, qf, max(duration, need), thetab)
        low = path_clearance(kin, traj, bounds)
        hit = None if spheres is None else path_hit(spheres, traj, obstacles, table_z)
        if low >= -1e-3 and (hit is None or hit.clearance >= allowed - 1e-3):
            break
        guess = thetab
    lengthened = lengthened or need > duration
    if low < -1e-3:
        return MotionPlan(None, f"the direct path dips {-low * 1000:.0f} mm below the table "
                                f"margin and no bounce posture clears it ({pb.message})",
                          clearance=low)
    if hit is not None and hit.clearance < allowed - 1e-3:
        plan = MotionPlan(None, f"the direct path would collide and no bounce posture "
                                f"clears it ({pb.message or 'Pb solved at its samples'}): "
                                f"{hit.message()}", clearance=low, hit=hit)
        plan.bounce_times = pb_times
        return plan
    notes.append("bounce posture added to clear " + ("the table" if not collides else
                                                      f"{hit.obstacle if hit else 'an obstacle'}")
                 + ("" if pb.success else " (raised via-posture; Pb failed)"))
    plan = _done(traj, notes, duration, lengthened, True, low, hit)
    plan.bounce_times = pb_times
    return plan


def _bounce(kin: ArmKinematics, spheres: ArmSpheres | None, q0: np.ndarray, qf: np.ndarray,
            heights: np.ndarray, guess: np.ndarray, obstacles: Sequence[Obstacle],
            table_z: float, aim: float) -> PostureResult:
    """Pb: against the table only, or with the obstacles near the path (eq. 13)."""
    if spheres is None or not obstacles:
        return solver_for(kin).bounce_posture(q0, qf, heights, guess)
    mid = JointTrajectory(q0, qf, 1.0).sample(np.linspace(0.0, 1.0, 5))[0]
    near = np.vstack([spheres.centers(q) for q in mid])
    shapes, points = split_obstacles(obstacles, near)
    solver = avoiding_solver_for(kin, spheres, len(shapes), len(points))
    return solver.bounce_posture(q0, qf, heights, guess, shapes, points, table_z=table_z,
                                 margin=max(aim, 0.0))


def _done(traj: JointTrajectory, notes: list[str], duration: float, lengthened: bool,
          bounced: bool, low: float, hit: Hit | None) -> MotionPlan:
    if lengthened:
        notes.append(f"duration lengthened from {duration:.2f} s to {traj.duration:.2f} s "
                     f"to respect the joint velocity limits")
    return MotionPlan(traj, notes=notes, lengthened=lengthened, bounced=bounced, clearance=low,
                      hit=hit)
