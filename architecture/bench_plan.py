"""``forethought bench-plan``: speed and success of the posture problems Pa and Pb (issue 7).

Random top-down grasp targets in front of the arm (0.35-0.7 m from the base,
3-25 cm above the table, any yaw) among 0-3 obstacles (boxes and cylinders
10-25 cm from the target; on a two-armed robot also the other arm at home).
For each target:

* **Pa** (seed 000 eq. 6-10 with eq. 9,
  :func:`skills.avoidance.collision_free_posture`) from the arm's home
  posture: wall time of the solve (solver construction excluded: each program
  is built once per arm and obstacle count and its build time is reported
  apart), success (tip within 1 mm and 0.01 rad, every arm sphere at least the
  margin clear by the exact distances).
* **Feasibility oracle**: the target counts as feasible when Pa from home or
  from any of :data:`STARTS` random postures (one ``numpy.random.Generator``
  per target, from the seed) finds such a posture, the random starts without
  Pa's reach test (:func:`skills.kinematics.reach_gap`), so a target the test
  refused wrongly still counts as feasible. Pa's single-shot success is
  reported over the feasible targets.
* **Pb** (eq. 11-15 with eq. 13): the movement from the previous posture to
  the target is planned (:func:`skills.planning.plan_to_pose`); each bounce
  solve is timed.
* **PyBullet's** ``calculateInverseKinematics`` on the same target, in its own
  DIRECT client, from home with the joint limits and home as rest posture: time
  per call, position and orientation error (the half turn of a parallel gripper
  accepted, as for Pa) and whether the posture collides (``getClosestPoints``
  below 0 m) with an obstacle or the table.

Times are wall clock; on a shared machine the process time beside them (CPU)
shows what load does not inflate. Nothing is asserted: these are figures (the
project's rule for speed targets).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    ArmState,
    EmbodimentSpec,
    RobotState,
    SceneSpec,
)
from forethought.architecture.interfaces.errors import InputError
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.simulator.scene_builder import load_robot_model
from forethought.skills import avoidance, kinematics, posture
from forethought.skills.avoidance import collision_free_posture
from forethought.skills.base import SkillContext
from forethought.skills.collision import (
    ArmSpheres,
    Obstacle,
    arm_spheres,
    object_obstacle,
    other_arm_obstacles,
)
from forethought.skills.kinematics import (
    ArmKinematics,
    kinematics_for,
    reach_bounds_for,
    rotation_error,
)
from forethought.skills.planning import plan_to_pose
from forethought.skills.posture import grasp_rotation

#: Random initial postures per target tried by the feasibility oracle (besides home).
STARTS = 8
POSITION_TOL = 1e-3  # m
ROTATION_TOL = 1e-2  # rad
_FLIP = np.diag([-1.0, -1.0, 1.0])


@dataclass
class CountFigures:
    """Figures of the targets with one obstacle count (times in s)."""

    obstacles: int
    pa_times: list[float] = field(default_factory=list)
    pa_cpu: list[float] = field(default_factory=list)  # process time: what load does not inflate
    pa_ok: list[bool] = field(default_factory=list)
    feasible: list[bool] = field(default_factory=list)
    ik_times: list[float] = field(default_factory=list)
    ik_position_errors: list[float] = field(default_factory=list)  # m
    ik_rotation_errors: list[float] = field(default_factory=list)  # rad
    ik_collides: list[bool] = field(default_factory=list)


@dataclass
class BenchFigures:
    """Everything :func:`run_bench_plan` measured."""

    embodiment: str
    arm: str
    problems: int
    seed: int
    counts: dict[int, CountFigures]
    pb_times: list[float] = field(default_factory=list)
    pb_cpu: list[float] = field(default_factory=list)
    moves: int = 0
    bounced: int = 0
    refused: int = 0
    build_times: dict[str, float] = field(default_factory=dict)  # solver name -> s
    other_arm: bool = False
    failures: list[str] = field(default_factory=list)  # why Pa failed on feasible targets


def parse_obstacle_range(text: str) -> tuple[int, int]:
    """``"0-3"`` or ``"2"`` -> (lowest, highest) obstacle count, each in 0..3."""
    parts = text.split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) <= 2 else (-1, -1)
    except ValueError:
        lo, hi = -1, -1
    if not (0 <= lo <= hi <= 3):
        raise InputError(f"--obstacles: expected a count or a range within 0-3 such as "
                         f"'0-3' or '2', got {text!r}")
    return lo, hi


def random_obstacles(rng: np.random.Generator, target: np.ndarray, k: int) -> list[Obstacle]:
    """``k`` boxes (5 x 5 cm) or cylinders (r 3 cm), 5-25 cm tall, 10-25 cm from ``target``."""
    out = []
    for i in range(k):
        a, d = rng.uniform(0, 2 * np.pi), rng.uniform(0.10, 0.25)
        h = rng.uniform(0.05, 0.25)
        xy = (target[0] + d * np.cos(a), target[1] + d * np.sin(a))
        if rng.uniform() < 0.5:
            out.append(object_obstacle(f"o{i}", "box", (0.05, 0.05, h), (*xy, h / 2),
                                       (0, 0, 0, 1)))
        else:
            out.append(object_obstacle(f"o{i}", "cylinder", (0.03, h), (*xy, h / 2),
                                       (0, 0, 0, 1)))
    return out


# --------------------------------------------------------------------------- PyBullet's IK


class PyBulletIk:
    """The arm in its own DIRECT client, for ``calculateInverseKinematics`` and contacts."""

    def __init__(self, emb: EmbodimentSpec, kin: ArmKinematics, table_z: float) -> None:
        with posture._quiet_stdout():  # PyBullet prints its argv when it connects
            self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self.kin = kin
        self.body = load_robot_model(self.client, emb.model(kin.arm.model))
        c = self.client
        names: dict[str, int] = {}
        links: dict[str, int] = {}
        self.movable: list[int] = []
        for j in range(c.getNumJoints(self.body)):
            info = c.getJointInfo(self.body, j)
            names[info[1].decode()] = j
            links[info[12].decode()] = j
            if info[2] != pybullet.JOINT_FIXED:
                self.movable.append(j)
        self.joints = [names[n] for n in kin.arm.joints]
        self.dof = [self.movable.index(j) for j in self.joints]  # positions in the IK answer
        self.tip = links[kin.arm.tip_frame]
        # Links that move with the arm: those below its first joint (the base sits on the table).
        first = min(self.joints)
        self.moving = [j for j in range(c.getNumJoints(self.body)) if j >= first]
        self.home = np.asarray(kin.arm.home, dtype=float)
        lower = np.zeros(len(self.movable))
        upper = np.zeros(len(self.movable))
        rest = np.zeros(len(self.movable))
        for i, j in enumerate(self.movable):
            info = c.getJointInfo(self.body, j)
            lower[i], upper[i] = info[8], info[9]
        for i, d in enumerate(self.dof):
            lower[d], upper[d], rest[d] = kin.lower[i], kin.upper[i], self.home[i]
        self.lower, self.upper, self.rest = lower, upper, rest
        half = (2.0, 2.0, 0.05)
        col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        self.table = int(c.createMultiBody(0.0, col, -1, basePosition=(0, 0, table_z - half[2])))
        self.obstacles: list[int] = []

    def set_obstacles(self, obstacles: Sequence[Obstacle]) -> None:
        c = self.client
        for b in self.obstacles:
            c.removeBody(b)
        self.obstacles = []
        for o in obstacles:
            if o.kind == "box":
                col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=list(o.half))
            elif o.kind == "cylinder":
                col = c.createCollisionShape(pybullet.GEOM_CYLINDER, radius=float(o.half[0]),
                                             height=float(2 * o.half[2]))
            else:
                col = c.createCollisionShape(pybullet.GEOM_SPHERE, radius=float(o.half[0]))
            quat = _quat_of(o.rotation)
            self.obstacles.append(int(c.createMultiBody(0.0, col, -1,
                                                        basePosition=list(o.center),
                                                        baseOrientation=quat)))

    def _set(self, q: np.ndarray) -> None:
        for j, v in zip(self.joints, q, strict=True):
            self.client.resetJointState(self.body, j, float(v))

    def solve(self, position: np.ndarray, rotation: np.ndarray
              ) -> tuple[float, np.ndarray, float, float, bool]:
        """(wall time s, q (n,), position error m, rotation error rad, collides)."""
        c = self.client
        self._set(self.home)
        t0 = time.perf_counter()
        sol = c.calculateInverseKinematics(
            self.body, self.tip, list(position), _quat_of(rotation),
            lowerLimits=list(self.lower), upperLimits=list(self.upper),
            jointRanges=list(self.upper - self.lower), restPoses=list(self.rest),
            maxNumIterations=100, residualThreshold=1e-6)
        elapsed = time.perf_counter() - t0
        q = np.array([sol[d] for d in self.dof], dtype=float)
        self._set(q)
        state = c.getLinkState(self.body, self.tip, computeForwardKinematics=True)
        p = np.asarray(state[4])
        r = np.asarray(c.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        ep = float(np.linalg.norm(p - position))
        er = min(float(np.linalg.norm(rotation_error(rotation, r))),
                 float(np.linalg.norm(rotation_error(rotation @ _FLIP, r))))
        collides = False
        for other in [self.table, *self.obstacles]:
            for link in self.moving:
                pts = c.getClosestPoints(self.body, other, 0.0, linkIndexA=link)
                if any(pt[8] < 0.0 for pt in pts):
                    collides = True
        return elapsed, q, ep, er, collides

    def close(self) -> None:
        self.client.disconnect()


def _quat_of(rot: np.ndarray) -> list[float]:
    """(x, y, z, w) quaternion of a rotation matrix (3, 3)."""
    import pinocchio as pin

    q = pin.Quaternion(np.asarray(rot, dtype=float))
    q.normalize()
    return [float(q.x), float(q.y), float(q.z), float(q.w)]


# --------------------------------------------------------------------------- the benchmark


def _clear(res: posture.PostureResult, margin: float) -> bool:
    return bool(res.success and res.extra.get("clearance", np.inf) >= margin - 1e-3)


def _built() -> dict[Any, Any]:
    return {**{("pa", k): v for k, v in posture._SOLVERS.items()},
            **{("avoid", k): v for k, v in avoidance._SOLVERS.items()}}


def _timed_pa(figs: BenchFigures, kin: ArmKinematics, sph: ArmSpheres, q0: np.ndarray,
              target: np.ndarray, rot: np.ndarray, obs: Sequence[Obstacle],
              reach_test: bool = True) -> tuple[posture.PostureResult, float, float]:
    """Pa with eq. 9, its wall and process time less building any solver built meanwhile."""
    before = _built()
    c0 = time.process_time()
    res, _ = collision_free_posture(kin, sph, q0, target, rot, obs, table_z=0.0,
                                    margin=sph.margin, reach_test=reach_test)
    cpu = time.process_time() - c0
    build = 0.0
    for key, solver in _built().items():
        if key not in before:
            build += solver.build_time
            cpu -= solver.build_cpu
            name = ("Pa/Pb without obstacles" if key[0] == "pa"
                    else f"Pa/Pb with {key[1][2]} shapes, {key[1][3]} spheres")
            figs.build_times[name] = solver.build_time
    return res, res.solve_time - build, cpu


def _pb_cpu() -> dict[Any, int]:
    """How many Pb solves each built solver has done so far."""
    return {k: len(v._pb.cpu_times) for k, v in _built().items()}


def run_bench_plan(embodiment: str, problems: int, seed: int,
                   obstacles: tuple[int, int] = (0, 3)) -> BenchFigures:
    """Run the benchmark of the module docstring; ``obstacles`` the (lowest, highest) count."""
    emb = load_embodiment(embodiment)
    arm = emb.arms[-1].name
    kin, sph = kinematics_for(emb)[arm], arm_spheres(emb, arm)
    ctx = SkillContext(arm, emb, SceneWorld(SceneSpec()), kinematics_for(emb),
                       np.random.default_rng(seed))
    rng = np.random.default_rng(seed)
    base = np.asarray(kin.model_spec.base_pose.position)
    home = np.asarray(kin.arm.home, dtype=float)
    yaw0 = float(np.arctan2(*np.asarray(kin.fk(home)[0] - base)[1::-1]))
    others: list[Obstacle] = []
    if len(emb.arms) > 1:
        z = np.zeros(7)
        state = RobotState(0.0, {a.name: ArmState(np.asarray(a.home), z, z, np.zeros(6))
                                 for a in emb.arms}, {})
        others = other_arm_obstacles(emb, arm, state)
    lo, hi = obstacles
    figs = BenchFigures(embodiment, arm, problems, seed,
                        {k: CountFigures(k) for k in range(lo, hi + 1)}, other_arm=bool(others))
    # The reach bounds are a property of the arm, computed once like a solver's build.
    if kin.key not in kinematics._REACH:
        t_reach = time.perf_counter()
        reach_bounds_for(kin)
        figs.build_times["reach bounds"] = time.perf_counter() - t_reach
    ik = PyBulletIk(emb, kin, 0.0)
    q = home.copy()
    try:
        for i in range(problems):
            r, a = rng.uniform(0.35, 0.7), yaw0 + rng.uniform(-0.9, 0.9)
            target = base + np.array([r * np.cos(a), r * np.sin(a), 0.0])
            target[2] = rng.uniform(0.03, 0.25)
            k = lo + i % (hi - lo + 1)
            obs = random_obstacles(rng, target, k) + others
            rot = grasp_rotation(rng.uniform(-np.pi, np.pi))
            cf = figs.counts[k]
            res, elapsed, cpu = _timed_pa(figs, kin, sph, home, target, rot, obs)
            cf.pa_times.append(elapsed)
            cf.pa_cpu.append(cpu)
            ok = _clear(res, sph.margin)
            cf.pa_ok.append(ok)
            feasible = ok
            starts = np.random.default_rng([seed, i])
            for _ in range(STARTS):
                if feasible:
                    break
                q_start = starts.uniform(kin.lower, kin.upper)
                # Without Pa's reach test: a target it refused wrongly counts as feasible.
                alt, _, _ = _timed_pa(figs, kin, sph, q_start, target, rot, obs,
                                      reach_test=False)
                feasible = _clear(alt, sph.margin)
            cf.feasible.append(feasible)
            if feasible and not ok:
                figs.failures.append(f"target {i} ({k} obstacles): {res.message}")
            ik.set_obstacles(obs)
            t_ik, _, ep, er, hit = ik.solve(target, rot)
            cf.ik_times.append(t_ik)
            cf.ik_position_errors.append(ep)
            cf.ik_rotation_errors.append(er)
            cf.ik_collides.append(hit)
            if not ok:
                continue
            done = _pb_cpu()
            plan = plan_to_pose(ctx, kin, q, target, rot, 2.0, table_z=0.0, obstacles=obs,
                                spheres=sph)
            for key, solver in _built().items():
                figs.pb_cpu += solver._pb.cpu_times[done.get(key, 0):]
            figs.moves += 1
            figs.pb_times += plan.bounce_times
            if plan.trajectory is None:
                figs.refused += 1
                continue
            figs.bounced += plan.bounced
            q = plan.trajectory.thetaf
    finally:
        ik.close()
    return figs


def _ms(values: Sequence[float], cpu: Sequence[float] | None = None) -> str:
    if not values:
        return "median - ms, p95 - ms"
    t = np.asarray(values) * 1e3
    out = f"median {np.median(t):.2f} ms, p95 {np.percentile(t, 95):.2f} ms"
    if cpu:
        c = np.asarray(cpu) * 1e3
        out += f" (CPU median {np.median(c):.2f} ms, p95 {np.percentile(c, 95):.2f} ms)"
    return out


def report(figs: BenchFigures) -> str:
    """The figures as the lines ``forethought bench-plan`` prints."""
    lines = [f"bench-plan: embodiment {figs.embodiment} (arm {figs.arm}), {figs.problems} "
             f"problems, seed {figs.seed}"
             + (", the other arm at home as obstacle" if figs.other_arm else "")]
    for name, t in figs.build_times.items():
        what = "computed once" if name == "reach bounds" else "solver built once"
        lines.append(f"  {what}: {name} in {t:.2f} s")
    for k, cf in figs.counts.items():
        n = len(cf.pa_ok)
        if not n:
            continue
        feas = sum(cf.feasible)
        hit = sum(ok for ok, f in zip(cf.pa_ok, cf.feasible, strict=True) if f)
        rate = f"{100.0 * hit / feas:.1f} %" if feas else "-"
        ep, er = np.asarray(cf.ik_position_errors) * 1e3, np.asarray(cf.ik_rotation_errors)
        within = int(np.sum((ep <= POSITION_TOL * 1e3) & (er <= ROTATION_TOL)))
        lines.append(f"  obstacles {k}: targets {n}, feasible {feas}")
        lines.append(f"    Pa: {_ms(cf.pa_times, cf.pa_cpu)}, solved {sum(cf.pa_ok)}/{n}, "
                     f"solved {hit}/{feas} feasible ({rate})")
        on = [t for t, f in zip(cf.pa_times, cf.feasible, strict=True) if f]
        on_cpu = [t for t, f in zip(cf.pa_cpu, cf.feasible, strict=True) if f]
        lines.append(f"    Pa on the feasible targets: {_ms(on, on_cpu)}")
        lines.append(f"    PyBullet IK: {_ms(cf.ik_times)}, position error median "
                     f"{np.median(ep):.2f} mm max {np.max(ep):.2f} mm, rotation error median "
                     f"{np.median(er):.4f} rad max {np.max(er):.4f} rad, within tolerance "
                     f"{within}/{n}, colliding {sum(cf.ik_collides)}/{n}")
    lines += [f"  Pa failed on feasible {f}" for f in figs.failures]
    lines.append(f"  Pb: {len(figs.pb_times)} solves, {_ms(figs.pb_times, figs.pb_cpu)}")
    lines.append(f"  movements planned {figs.moves}: {figs.bounced} with a bounce, "
                 f"{figs.refused} refused by name")
    return "\n".join(lines)


def bench_plan(embodiment: str, problems: int, seed: int, obstacles: str = "0-3") -> int:
    """CLI entry: run and print; exit code 0."""
    figs = run_bench_plan(embodiment, problems, seed, parse_obstacle_range(obstacles))
    print(report(figs), flush=True)
    return 0
