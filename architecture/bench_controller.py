"""Benchmark of the cooperative transport controller's step (issue 8: median <= 200 us).

Runs :class:`forethought.skills.cooperative_control.CooperativeController` in a
closed loop in numpy (joint velocities integrated with the kinematics, no
physics) on ``dual_panda`` (or a two-iiwa cell, ``--robot dual_iiwa``): both
hands hold a box between them, the absolute pose follows a minimum-jerk path
across the table and a sphere obstacle sits near the path, so the deflection
(seed 004 eq. 15-19) is active for part of the run. It times, per step, the
full controller step (Jacobians, the four priority levels, deflection, velocity
scaling), the reference path's sample, their sum (``period``: the controller's work
in one control period) and each part on its own, and prints median and p95 in
microseconds,
both wall-clock and thread CPU time (the machine may be shared: CPU time leaves
out the time the thread waited for a core), plus the loop's relative drift,
tilt and obstacle clearance.

    python -m forethought.architecture.bench_controller --steps 2000 --seed 0

Also home to the set-ups the tests share: :func:`dual_iiwa_config` (a second
two-arm robot the controller was not tuned on) and :func:`hold_posture` (both
hands on a box's two sides).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from forethought.architecture.embodiment import EMBODIMENTS_DIR, load_embodiment
from forethought.architecture.interfaces import EmbodimentSpec
from forethought.skills.cooperative_control import (
    CooperativeController,
    CooperativeSettings,
    relative_drift,
)
from forethought.skills.deflection import Deflector, Sphere, min_clearance
from forethought.skills.dual_arm import CooperativeState, DualArm
from forethought.skills.dual_task import grasp_offsets, tilt
from forethought.skills.kinematics import ArmKinematics, kinematics_for
from forethought.skills.pose_path import PosePath
from forethought.skills.task_priority import Task, joint_limit_task

#: Tip rotation pointing straight down (x along world x): the home hand of both robots.
DOWN = np.diag([1.0, -1.0, -1.0])


def dual_iiwa_config(folder: Path) -> Path:
    """Write a two-iiwa cell: two iiwa_wsg50 arms facing each other across a 1.4 m table.

    Bases at x = -0.55 m (yaw 0) and x = +0.55 m (yaw π), y = +0.25 and -0.25 m: not
    the dual Panda's side-by-side mount, so code tuned on that one is tested elsewhere.
    """
    src = (EMBODIMENTS_DIR / "iiwa_wsg50.toml").read_text()
    arm = src[src.index("[[arms]]"):src.index("[[grippers]]")]
    grip = src[src.index("[[grippers]]"):src.index("[sensors]")]
    tail = src[src.index("[sensors]"):src.index("[roles]")]
    urdf = (EMBODIMENTS_DIR / "iiwa_wsg50.urdf").as_posix()
    parts = ['format = 1\nname = "dual_iiwa"\n'
             'description = "Two iiwa 7 arms with WSG-50 grippers facing each other"\n']
    for side, x, y, yaw in (("a", -0.55, 0.25, 0.0), ("b", 0.55, -0.25, np.pi)):
        parts.append(f'[[models]]\nname = "iiwa_{side}"\nurdf = "{urdf}"\n'
                     f"base_position = [{x}, {y}, 0.0]\nbase_rpy = [0.0, 0.0, {yaw!r}]\n\n")
    for side in ("a", "b"):
        parts.append(arm.replace('name = "arm"', f'name = "{side}"')
                     .replace('model = "iiwa"', f'model = "iiwa_{side}"'))
        parts.append(grip.replace('name = "wsg50"', f'name = "wsg50_{side}"')
                     .replace('arm = "arm"', f'arm = "{side}"'))
    parts.append(tail)
    parts.append('[roles]\nleft = "a"\nright = "b"\nprimary = "a"\n\n')
    parts.append(src[src.index("[controller]"):].replace("[1.2, 0.9, 0.05]", "[1.4, 1.0, 0.05]"))
    path = folder / "dual_iiwa.toml"
    path.write_text("".join(parts))
    return path


def hold_posture(
    kin1: ArmKinematics, kin2: ArmKinematics, home1: np.ndarray, home2: np.ndarray,
    center: np.ndarray, half_width: float, axis: np.ndarray,
) -> np.ndarray:
    """Joint angles (n1 + n2,) rad with both tips pointing down at ``center ± half_width axis``.

    Hand 1 goes to ``+``, hand 2 to ``−``; solved by DLS IK from the homes. RuntimeError
    when either is not reached within 1 mm and 0.01 rad.
    """
    out = []
    for kin, home, sign in ((kin1, home1, 1.0), (kin2, home2, -1.0)):
        target = center + sign * half_width * axis
        res = kin.ik_dls(np.asarray(home, dtype=float), target, DOWN, max_iterations=300)
        if res.position_error > 1e-3 or res.rotation_error > 1e-2:
            raise RuntimeError(f"hold_posture: arm '{kin.arm.name}' does not reach "
                               f"{np.round(target, 3)} pointing down (error "
                               f"{res.position_error:.4f} m, {res.rotation_error:.4f} rad)")
        out.append(res.q)
    return np.concatenate(out)


@dataclass(frozen=True)
class Setup:
    """A bench/test case: the dual arm (offsets onto the box), start posture and path."""

    dual: DualArm
    q0: np.ndarray
    path: PosePath


def transport_setup(robot: EmbodimentSpec, arms: tuple[str, str], center: np.ndarray,
                    half_width: float, axis: np.ndarray, travel: np.ndarray,
                    duration: float) -> Setup:
    """Both hands on a box at ``center`` (hand 1 on the ``+axis`` side); the box to travel."""
    kins = kinematics_for(robot)
    k1, k2 = kins[arms[0]], kins[arms[1]]
    q0 = hold_posture(k1, k2, np.asarray(robot.arm(arms[0]).home),
                      np.asarray(robot.arm(arms[1]).home), center, half_width, axis)
    dual = DualArm(k1, k2)
    st = dual.state(q0)
    dual.set_offsets(grasp_offsets(((st.p1, st.r1), (st.p2, st.r2)), (st.p_a, np.eye(3))))
    st = dual.state(q0)
    path = PosePath(st.p_a, st.r_a, st.p_a + travel, st.r_a, duration)
    return Setup(dual, q0, path)


def _percentiles(samples_ns: list[int]) -> tuple[float, float]:
    a = np.asarray(samples_ns, dtype=float) / 1e3
    return float(np.median(a)), float(np.percentile(a, 95))


def _timed(fn: Callable[..., Any], args: tuple[Any, ...], wall: list[int],
           cpu: list[int]) -> Any:
    w0, c0 = time.perf_counter_ns(), time.thread_time_ns()
    out = fn(*args)
    cpu.append(time.thread_time_ns() - c0)
    wall.append(time.perf_counter_ns() - w0)
    return out


def run(robot_name: str, steps: int, seed: int, dt: float) -> int:
    """Run the closed loop and print the figures; returns the exit code."""
    rng = np.random.default_rng(seed)
    if robot_name == "dual_panda":
        robot = load_embodiment("dual_panda")
        arms = ("left", "right")
        center = np.array([0.30, 0.125, 0.20]) + rng.uniform(-0.02, 0.02, 3)
        axis, travel = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.30, 0.0])
    elif robot_name == "dual_iiwa":
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            robot = load_embodiment(dual_iiwa_config(Path(tmp)))
        arms = ("a", "b")
        center = np.array([0.0, 0.0, 0.35]) + rng.uniform(-0.02, 0.02, 3)
        axis, travel = np.array([-1.0, 0.0, 0.0]), np.array([0.0, 0.30, 0.0])
    else:
        print(f"bench_controller: --robot: expected dual_panda or dual_iiwa, got {robot_name!r}",
              file=sys.stderr)
        return 2
    duration = steps * dt * 0.8
    setup = transport_setup(robot, arms, center, 0.15, axis, travel, duration)
    mid = setup.path.sample(duration / 2).p
    obstacle = Sphere(mid + np.array([0.0, 0.0, -0.12]) + rng.uniform(-0.01, 0.01, 3), 0.03)
    deflector = Deflector(d_min=0.2, d_max=0.4, max_speed=0.25, obstacles=[obstacle])
    # Tilt cone of zero: the tilt level is active on every step (the worst case timed).
    ctl = CooperativeController(setup.dual, CooperativeSettings(tilt_on=0.0, tilt_off=0.0),
                                deflector)
    q = setup.q0.copy()
    ctl.start(q)
    st0 = setup.dual.state(q)
    p_r0, r_r0 = st0.p_r.copy(), st0.r_r.copy()
    names = ("step", "jacobians", "priority_solve", "deflection", "reference", "period")
    wall: dict[str, list[int]] = {k: [] for k in names}
    cpu: dict[str, list[int]] = {k: [] for k in names}
    drift_t = drift_r = worst_tilt = 0.0
    clearance = float("inf")
    limit_steps = 0
    up = np.array([0.0, 0.0, 1.0])
    for i in range(steps):
        t = i * dt
        ref = _timed(setup.path.sample, (t,), wall["reference"], cpu["reference"])
        qdot = _timed(ctl.step, (q, ref, dt), wall["step"], cpu["step"])
        # a control period's controller work: the reference sample and the step
        wall["period"].append(wall["reference"][-1] + wall["step"][-1])
        cpu["period"].append(cpu["reference"][-1] + cpu["step"][-1])
        # The parts, each timed on its own at the same state (not part of the loop).
        st = _timed(setup.dual.state, (q,), wall["jacobians"], cpu["jacobians"])
        probe = Deflector(0.2, 0.4, 0.25, obstacles=[obstacle])
        probe.reset(st.p_a)
        _timed(probe.goal, (st.p_a, ref.p, ref.p, dt), wall["deflection"], cpu["deflection"])
        tasks = _tasks_of(ctl, q, st)
        _timed(ctl.solver.solve, (tasks,), wall["priority_solve"], cpu["priority_solve"])
        limit_steps += ctl.limit_joints > 0
        q = q + np.asarray(qdot) * dt
        s = setup.dual.state(q)
        dt_, dr_ = relative_drift(p_r0, r_r0, s)
        drift_t, drift_r = max(drift_t, dt_), max(drift_r, dr_)
        worst_tilt = max(worst_tilt, tilt(s.r_a, up, up)[1])
        clearance = min(clearance, min_clearance(s.p_a, [obstacle]))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"bench_controller: {robot_name}, {steps} steps of {dt * 1e3:.1f} ms, seed {seed}, "
          f"{setup.dual.n} joints, load average {load:.1f} on {os.cpu_count()} cores")
    print(f"{'part':<16}{'wall median':>12}{'wall p95':>10}{'cpu median':>12}{'cpu p95':>10}  (us)")
    for k in names:
        wm, wp = _percentiles(wall[k])
        cm, cp = _percentiles(cpu[k])
        print(f"{k:<16}{wm:>12.1f}{wp:>10.1f}{cm:>12.1f}{cp:>10.1f}")
    # Calibration: one small numpy operation (a 3-vector sum) timed the same way; the step
    # is a few hundred such operations, so this says how loaded the machine was.
    v = np.ones(3)
    cal_w: list[int] = []
    cal_c: list[int] = []
    for _ in range(2000):
        _timed(np.add, (v, v), cal_w, cal_c)
    print(f"{'numpy 3-vec add':<16}{_percentiles(cal_w)[0]:>12.2f}{_percentiles(cal_w)[1]:>10.2f}"
          f"{_percentiles(cal_c)[0]:>12.2f}{_percentiles(cal_c)[1]:>10.2f}  (calibration)")
    med = _percentiles(cpu["step"])[0]
    per = _percentiles(cpu["period"])[0]
    print(f"step median {med:.1f} us CPU ({per:.1f} with the reference sample): target <= 200 us "
          f"{'met' if med <= 200.0 else 'NOT met'}")
    print(f"loop: relative drift {drift_t * 1e3:.3f} mm, {np.degrees(drift_r):.3f} deg; "
          f"tilt {np.degrees(worst_tilt):.3f} deg; obstacle clearance {clearance * 100:.1f} cm "
          f"(sphere r {obstacle.radius} m); joint-limit level active on {limit_steps} steps")
    return 0


def step_time(embodiment: str, steps: int = 300, dt: float = 1.0 / 30.0) -> tuple[float, float]:
    """Median CPU and wall time (us) of one controller step on ``embodiment``'s first two arms.

    The transport set-up of :func:`run` (both hands on a box, a 30 cm path, the tilt
    level always active), without the obstacle; for ``forethought bench``'s summary.
    """
    robot = load_embodiment(embodiment)
    if len(robot.arms) < 2:
        raise ValueError(f"embodiment '{embodiment}' has {len(robot.arms)} arm(s), needs 2")
    a, b = robot.arms[0].name, robot.arms[1].name
    base = [np.asarray(next(m.base_pose for m in robot.models if m.name == robot.arm(x).model)
                       .position, dtype=float) for x in (a, b)]
    mid = 0.5 * (base[0] + base[1])
    axis = base[0] - base[1]
    axis[2] = 0.0
    axis /= np.linalg.norm(axis)
    forward = np.cross(np.array([0.0, 0.0, 1.0]), axis)
    if forward @ (-mid) < 0.0:  # toward the table centre (the origin)
        forward = -forward
    center = mid + 0.55 * forward + np.array([0.0, 0.0, 0.25])
    setup = transport_setup(robot, (a, b), center, 0.15, axis, 0.3 * axis, steps * dt * 0.8)
    ctl = CooperativeController(setup.dual, CooperativeSettings(tilt_on=0.0, tilt_off=0.0))
    q = setup.q0.copy()
    ctl.start(q)
    wall: list[int] = []
    cpu: list[int] = []
    for i in range(steps):
        qdot = _timed(ctl.step, (q, setup.path.sample(i * dt), dt), wall, cpu)
        q = q + np.asarray(qdot) * dt
    return _percentiles(cpu)[0], _percentiles(wall)[0]


def _tasks_of(ctl: CooperativeController, q: np.ndarray, st: CooperativeState) -> list[Task]:
    """The four levels' tasks as the step builds them, for timing the solver alone."""
    s = ctl.settings
    ja = np.vstack([st.j_a[:3], s.world_up @ st.j_a[3:]])
    tilt_rows = (np.eye(2, 3) @ st.j_a[3:], np.zeros(2))
    margin = s.joint_margin * (ctl.dual.upper - ctl.dual.lower)
    jl = joint_limit_task(q, ctl.dual.lower, ctl.dual.upper, margin, s.joint_limit_gain)
    if jl is None:  # time all four levels: one joint-limit row even when none is near
        jl = (np.eye(1, ctl.dual.n), np.zeros(1))
    return [(st.j_r, np.zeros(6)), (ja, np.ones(4) * 0.01), tilt_rows, jl]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m forethought.architecture.bench_controller",
                                     description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--steps", type=int, default=2000, help="control steps (default 2000)")
    parser.add_argument("--seed", type=int, default=0, help="random seed of the set-up")
    parser.add_argument("--dt", type=float, default=0.001, help="control period, s (1 kHz)")
    parser.add_argument("--robot", default="dual_panda", help="dual_panda or dual_iiwa")
    args = parser.parse_args(argv)
    if args.steps < 10:
        print(f"bench_controller: --steps: expected >= 10, got {args.steps}", file=sys.stderr)
        return 2
    if not 0.0 < args.dt <= 0.05:
        print(f"bench_controller: --dt: expected in (0, 0.05] s, got {args.dt}", file=sys.stderr)
        return 2
    return run(args.robot, args.steps, args.seed, args.dt)


if __name__ == "__main__":
    sys.exit(main())
