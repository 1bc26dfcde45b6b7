"""Helpers of the bus tests: a toy embodiment, robot wrappers, and a node process.

Run as a script it serves a MockRobot over the bus (the second process of
tests/test_bus_two_process.py)::

    python tests/bus_support.py --listen tcp/127.0.0.1:0 [--name robot] [--step-delay S]

It prints the endpoints it listens on as one JSON line, then serves until
SIGINT/SIGTERM or a shutdown query, then prints ``{"stopped": reason}``. With
``--step-delay`` every step first prints ``{"stepping": true}`` and sleeps.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import threading
from collections.abc import Callable
from typing import Any

import numpy as np

from forethought.architecture.interfaces import (
    ArmSpec,
    EmbodimentSpec,
    GripperSpec,
    ObjectObservation,
    Pose,
    RobotCommand,
    RobotState,
)
from forethought.architecture.interfaces.errors import CommandRejected
from forethought.architecture.interfaces.mock_robot import MockRobot


def toy_embodiment() -> EmbodimentSpec:
    """Two 3-joint arms with parallel grippers; no model files needed."""
    arms, grippers = [], []
    for side, home in (("left", (0.1, -0.2, 0.3)), ("right", (-0.1, 0.25, -0.3))):
        arms.append(ArmSpec(
            name=side, model="toy", joints=tuple(f"{side}_j{i}" for i in range(3)),
            tip_frame=f"{side}_tip", wrist_joint=f"{side}_wrist",
            lower=(-3.0,) * 3, upper=(3.0,) * 3, velocity_limits=(2.0,) * 3,
            effort_limits=(50.0,) * 3, home=home))
        grippers.append(GripperSpec(
            name=f"{side}_hand", arm=side, type="parallel",
            joints=(f"{side}_f1", f"{side}_f2"), finger_links=(f"{side}_a", f"{side}_b"),
            tactile_links=(f"{side}_a", f"{side}_b"), max_width=0.08, min_width=0.0,
            max_force=40.0, max_speed=0.1))
    return EmbodimentSpec(
        name="toy2", source="tests/bus_support.py", models=(), arms=tuple(arms),
        grippers=tuple(grippers), roles={"left": "left", "right": "right"}, skills={},
        capabilities=frozenset({"arms>=2", "gripper:parallel", "tactile"}))


OBJECTS = {
    "cube": ObjectObservation(
        "cube", True, Pose((0.1, -0.05, 0.025), (0.0, 0.0, 0.38268343236, 0.92387953251)), 0.002),
    "ghost": ObjectObservation("ghost", False, None, 0.05),
}


def make_mock(**kwargs: Any) -> MockRobot:
    kwargs.setdefault("object_width", 0.04)
    kwargs.setdefault("wrist_load", (0.5, -1.0, 9.81))
    kwargs.setdefault("objects", OBJECTS)
    return MockRobot(toy_embodiment(), **kwargs)


class RejectingRobot:
    """Wraps a robot; refuses commands holding non-finite numbers, like the arbitrator."""

    def __init__(self, inner: MockRobot) -> None:
        self.inner = inner
        self.embodiment = inner.embodiment

    @property
    def control_dt(self) -> float:
        return self.inner.control_dt

    def read_state(self) -> RobotState:
        return self.inner.read_state()

    def observe_objects(self) -> dict[str, ObjectObservation]:
        return self.inner.observe_objects()

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState:
        if command is not None:
            for arm, c in command.arms.items():
                bad = np.flatnonzero(~np.isfinite(np.asarray(c.q, dtype=float)))
                if bad.size:
                    raise CommandRejected(f"arm {arm!r}: joint {int(bad[0])} target "
                                          f"{c.q[bad[0]]} is not finite")
        return self.inner.step(command, n)


class SlowRobot(RejectingRobot):
    """Wraps a robot; every step first sleeps ``delay`` s (or until ``release`` is set)."""

    def __init__(self, inner: MockRobot, delay: float,
                 on_enter: Callable[[], None] | None = None) -> None:
        super().__init__(inner)
        self.delay = delay
        self.release = threading.Event()
        self.entered = threading.Event()
        self.on_enter = on_enter

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState:
        self.entered.set()
        if self.on_enter is not None:
            self.on_enter()
        self.release.wait(self.delay)
        return super().step(command, n)


def assert_states_equal(a: RobotState, b: RobotState) -> None:
    """Exact equality of two states (NaN equal to NaN)."""
    assert a.time == b.time or (math.isnan(a.time) and math.isnan(b.time))
    assert a.arms.keys() == b.arms.keys()
    for name in a.arms:
        for field in ("q", "dq", "tau", "wrist_wrench"):
            x, y = getattr(a.arms[name], field), getattr(b.arms[name], field)
            assert x.shape == y.shape, (name, field)
            assert np.array_equal(x, y, equal_nan=True), (name, field, x, y)
    assert a.grippers.keys() == b.grippers.keys()
    for name in a.grippers:
        ga, gb = a.grippers[name], b.grippers[name]
        for field in ("width", "velocity", "effort"):
            x, y = getattr(ga, field), getattr(gb, field)
            assert x == y or (math.isnan(x) and math.isnan(y)), (name, field, x, y)
        assert np.array_equal(np.array(ga.tactile), np.array(gb.tactile), equal_nan=True)


def start_call(fn: Callable[[], Any]) -> tuple[threading.Thread, dict[str, Any]]:
    """Start ``fn`` on a daemon thread; return the thread and a dict that gets
    ``"result"`` or ``"error"`` (the exception) when ``fn`` ends."""
    out: dict[str, Any] = {}

    def target() -> None:
        try:
            out["result"] = fn()
        except BaseException as exc:
            out["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    return t, out


def run_bounded(fn: Callable[[], Any], bound: float) -> tuple[bool, Any, BaseException | None]:
    """Run ``fn`` on a thread; return (finished within ``bound`` s, result, exception).

    A guard so that a regression that hangs fails the test instead of the suite.
    """
    t, out = start_call(fn)
    t.join(bound)
    return not t.is_alive(), out.get("result"), out.get("error")


def _main(argv: list[str]) -> int:
    from forethought.architecture.bus.server import serve_robot

    p = argparse.ArgumentParser()
    p.add_argument("--listen", action="append", default=[])
    p.add_argument("--name", default="robot")
    p.add_argument("--step-delay", type=float, default=0.0)
    args = p.parse_args(argv)
    robot: RejectingRobot = RejectingRobot(make_mock())
    if args.step_delay > 0:
        robot = SlowRobot(make_mock(), args.step_delay,
                          on_enter=lambda: print(json.dumps({"stepping": True}), flush=True))

    def ready(node: Any) -> None:
        print(json.dumps(node.bus.locators()), flush=True)

    reason = serve_robot(robot, listen=args.listen, name=args.name, on_ready=ready)
    print(json.dumps({"stopped": reason}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
