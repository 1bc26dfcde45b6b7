"""Measure PhysicsWorld costs: ``.venv/bin/python tests/bench_physics.py [embodiment]``.

Prints wall-clock milliseconds for construction, one control step (physics
substeps + sensor read) with the arm idle, moving, and holding a cube, a
sensor read, and save/restore/discard; and, for the control steps, the
milliseconds per simulated second (the cost that sets an episode's duration).
Not a test (pytest does not collect it): timings depend on the machine. It
lives in tests/ because it needs the embodiment loader, which the simulator
room may not import.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    ArmCommand,
    EmbodimentSpec,
    GripperCommand,
    ObjectSpec,
    Pose,
    RobotCommand,
    SceneSpec,
)
from forethought.simulator.physics import PhysicsWorld


def _scene() -> SceneSpec:
    boxes = tuple(
        ObjectSpec(
            f"box{i}", "box", (0.04, 0.04, 0.04), 0.2, 0.8, Pose((0.1 + 0.08 * i, -0.2, 0.02))
        )
        for i in range(4)
    )
    held = ObjectSpec("cube", "box", (0.04, 0.04, 0.04), 0.5, 0.8, Pose((0.0, 0.0, 0.40)))
    return SceneSpec(objects=(held, *boxes))


def _ms(fn: Callable[[], object], repeat: int) -> float:
    t = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t) / repeat * 1e3


def bench(embodiment: EmbodimentSpec, repeat: int = 600) -> dict[str, float]:
    """Milliseconds per operation (see module docstring)."""
    out = {"construct": _ms(lambda: PhysicsWorld(embodiment, _scene()).close(), 5)}
    with PhysicsWorld(embodiment, _scene()) as w:
        arm = embodiment.arms[0]
        home = np.array(arm.home)
        out["control_step_idle"] = _ms(lambda: w.step(None), repeat)
        k = iter(range(10**9))
        dt = w.control_dt
        # 0.2 rad sine at 1.2 rad/s of phase, whatever the control rate.
        out["control_step_moving"] = _ms(
            lambda: w.step(
                RobotCommand(arms={arm.name: ArmCommand(home + 0.2 * np.sin(1.2 * dt * next(k)))})
            ),
            repeat,
        )
        w.set_arm_joints(arm.name, home)
        # Hold the cube: put it between the open fingers, then close on it.
        tip = w.tip_pose(arm.name)
        w.set_object_pose("cube", Pose(tip.position, tip.orientation))
        w.set_gripper_width(arm.name, 0.042)
        close = max(1, round(0.5 / dt))  # 0.5 s of closing
        w.step(RobotCommand(grippers={arm.name: GripperCommand(0.0, 0.1, 20.0)}), close)
        out["held_objects"] = float(len(w.held_objects(arm.name)))
        out["control_step_holding"] = _ms(lambda: w.step(None), repeat)

        def fresh_read() -> None:
            w._raw = None  # force a real sensor read instead of the cached one
            w.read_state()

        out["read_state"] = _ms(fresh_read, repeat)

        def cycle() -> None:
            sid = w.save()
            w.restore(sid)
            w.discard(sid)

        out["save_restore_discard"] = _ms(cycle, 100)
        sid = w.save()
        out["restore"] = _ms(lambda: w.restore(sid), 100)
        w.discard(sid)
        out["save_discard"] = _ms(lambda: w.discard(w.save()), 100)
    for key in ("control_step_idle", "control_step_moving", "control_step_holding"):
        out[f"{key}_per_sim_s"] = out[key] / dt
    return out


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    spec = load_embodiment(args[0] if args else "panda")
    c = spec.controller
    print(
        f"physics_dt {c.physics_dt:.6g} s x {c.control_substeps} = control_dt {c.control_dt:.6g} s"
    )
    for key, ms in bench(spec).items():
        unit = "" if key == "held_objects" else " ms"
        print(f"{key:32s} {ms:8.3f}{unit}")


if __name__ == "__main__":
    main()
