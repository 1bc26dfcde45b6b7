"""Benchmark of the collision-aware posture problems (issue 7 targets): prints figures.

    .venv/bin/python tests/bench_planning.py [--embodiment panda] [--problems 100] [--seed 0]

Random top-down grasp targets in front of the arm (0.35-0.7 m from the base,
3-25 cm above the table, any yaw) among 0-3 obstacles (boxes and cylinders
10-25 cm from the target). For each: Pa with eq. 9
(:func:`skills.avoidance.collision_free_posture`): wall time, success, and
exact clearance of the result; then a movement from the previous posture
(:func:`skills.planning.plan_to_pose`): whether it needed a bounce (Pb, eq.
13) and how long the Pb solves took. Nothing is asserted: these are figures.
"""

from __future__ import annotations

import argparse

import numpy as np

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import SceneSpec
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.skills.avoidance import collision_free_posture
from forethought.skills.base import SkillContext
from forethought.skills.collision import (
    Obstacle,
    arm_spheres,
    object_obstacle,
    other_arm_obstacles,
)
from forethought.skills.kinematics import kinematics_for
from forethought.skills.planning import plan_to_pose
from forethought.skills.posture import grasp_rotation


def _obstacles(rng: np.random.Generator, target: np.ndarray, k: int) -> list[Obstacle]:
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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--embodiment", default="panda")
    ap.add_argument("--problems", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    emb = load_embodiment(args.embodiment)
    arm = emb.arms[-1].name
    kin, sph = kinematics_for(emb)[arm], arm_spheres(emb, arm)
    ctx = SkillContext(arm, emb, SceneWorld(SceneSpec()), kinematics_for(emb),
                       np.random.default_rng(args.seed))
    rng = np.random.default_rng(args.seed)
    base = np.asarray(kin.model_spec.base_pose.position)
    yaw0 = float(np.arctan2(*np.asarray(kin.fk(np.asarray(kin.arm.home))[0] - base)[1::-1]))
    others: list[Obstacle] = []
    if len(emb.arms) > 1:
        from forethought.architecture.interfaces import ArmState, RobotState

        z = np.zeros(7)
        state = RobotState(0.0, {a.name: ArmState(np.asarray(a.home), z, z, np.zeros(6))
                                 for a in emb.arms}, {})
        others = other_arm_obstacles(emb, arm, state)
    q = np.asarray(kin.arm.home, dtype=float)
    pa_t: dict[int, list[float]] = {k: [] for k in range(4)}
    pa_ok: dict[int, int] = dict.fromkeys(range(4), 0)
    pa_clear: dict[int, int] = dict.fromkeys(range(4), 0)
    constrained = 0
    pb_t: list[float] = []
    bounces = moves = refused = 0
    for i in range(args.problems):
        r, a = rng.uniform(0.35, 0.7), yaw0 + rng.uniform(-0.9, 0.9)
        target = base + np.array([r * np.cos(a), r * np.sin(a), 0.0])
        target[2] = rng.uniform(0.03, 0.25)
        k = i % 4
        obs = _obstacles(rng, target, k) + others
        rot = grasp_rotation(rng.uniform(-np.pi, np.pi))
        res, hit = collision_free_posture(kin, sph, q, target, rot, obs, table_z=0.0,
                                          margin=sph.margin)
        pa_t[k].append(res.solve_time)
        pa_ok[k] += res.success
        pa_clear[k] += bool(res.success and (hit is None or hit.clearance >= sph.margin - 1e-3))
        constrained += int(res.extra.get("constrained", 0.0))
        if not res.success:
            continue
        plan = plan_to_pose(ctx, kin, q, target, rot, 2.0, table_z=0.0, obstacles=obs,
                            spheres=sph)
        moves += 1
        pb_t += plan.bounce_times
        if plan.trajectory is None:
            refused += 1
            continue
        bounces += plan.bounced
        q = plan.trajectory.thetaf
    print(f"embodiment {args.embodiment} (arm {arm}), {args.problems} problems, seed {args.seed}"
          f"{', the other arm at home as obstacle' if others else ''}")
    for k in range(4):
        t = np.asarray(pa_t[k]) * 1e3
        n = len(t)
        print(f"  Pa with {k} obstacles: median {np.median(t):.1f} ms, p95 "
              f"{np.percentile(t, 95):.1f} ms, solved {pa_ok[k]}/{n}, solved and >= margin "
              f"clear {pa_clear[k]}/{n}")
    print(f"  Pa with eq. 9 active (constrained program solved): {constrained}")
    if pb_t:
        t = np.asarray(pb_t) * 1e3
        print(f"  Pb solves: {len(t)}, median {np.median(t):.1f} ms, p95 "
              f"{np.percentile(t, 95):.1f} ms")
    print(f"  movements planned {moves}: {bounces} with a bounce, {refused} refused by name")


if __name__ == "__main__":
    main()
