"""A scripted mock robot: the test seam for skills, the executor and the bus.

Like httpx's ``MockTransport``, it replaces the robot without monkeypatching.
It lives beside the interface it implements, :class:`~architecture.interfaces.RobotInterface`,
and like it imports nothing but the interfaces and numpy. Its kinematics are simple,
deterministic kinematics:

* arm joints reach their position targets exactly and at once: the state a
  ``step`` returns already has the commanded ``q`` (no lag; no rate or joint
  limits are enforced, a test checks ``commands`` for those), and ``dq`` is
  that step's joint change over its duration;
* each gripper's width moves toward its target at the commanded speed;
* tactile readings come from ``object_width``: when the width reaches the
  width of a (virtual) object between the fingers, each finger reads the
  commanded force and the width stops there. ``object_width=None`` means the
  fingers close on nothing;
* wrist wrench is ``wrist_load`` (N, world frame) plus zero torque, or, when
  ``wrist_load_fn`` is given, ``wrist_load_fn(time, q)`` with ``q`` the arms'
  joint angles (arm name -> (n,) rad): a scripted load, for example one that
  appears when the hand rises (a lift) or descends onto the table (a place);
* ``observe_objects`` returns ``objects`` as given.

The matching test seam for :class:`~architecture.interfaces.WorldInterface`
is :class:`~architecture.interfaces.mock_world.SceneWorld`.

Scripted faults: ``fail_after`` steps raises the given exception, to test the
fault paths of whatever drives the robot.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from forethought.architecture.interfaces import (
    ArmState,
    EmbodimentSpec,
    GripperState,
    ObjectObservation,
    RobotCommand,
    RobotState,
)

WristLoadFn = Callable[[float, Mapping[str, np.ndarray]], Sequence[float]]


class MockRobot:
    """Deterministic scripted robot for tests (see module docstring)."""

    def __init__(
        self,
        embodiment: EmbodimentSpec,
        *,
        object_width: float | None = None,
        wrist_load: tuple[float, float, float] = (0.0, 0.0, 0.0),
        objects: Mapping[str, ObjectObservation] | None = None,
        fail_after: int | None = None,
        fault: Exception | None = None,
        wrist_load_fn: WristLoadFn | None = None,
    ) -> None:
        self.embodiment = embodiment
        self.object_width = object_width
        self.wrist_load = np.asarray(wrist_load, dtype=float)
        self.wrist_load_fn = wrist_load_fn
        self.objects = dict(objects or {})
        self.fail_after = fail_after
        self.fault = fault or RuntimeError("scripted fault")
        self.steps = 0
        self.commands: list[RobotCommand | None] = []
        self._time = 0.0
        self._q = {a.name: np.asarray(a.home, dtype=float) for a in embodiment.arms}
        self._dq = {a.name: np.zeros(len(a.joints)) for a in embodiment.arms}
        self._width = {g.arm: g.max_width for g in embodiment.grippers}
        self._wvel = {g.arm: 0.0 for g in embodiment.grippers}
        self._gcmd = {g.arm: (g.max_width, g.max_speed, 0.0) for g in embodiment.grippers}

    @property
    def control_dt(self) -> float:
        return self.embodiment.controller.control_dt

    def read_state(self) -> RobotState:
        load = self.wrist_load
        if self.wrist_load_fn is not None:
            q = {k: v.copy() for k, v in self._q.items()}
            load = np.asarray(self.wrist_load_fn(self._time, q), dtype=float).reshape(3)
        arms = {
            name: ArmState(
                q=q.copy(),
                dq=self._dq[name].copy(),
                tau=np.zeros_like(q),
                wrist_wrench=np.concatenate([load, np.zeros(3)]),
            )
            for name, q in self._q.items()
        }
        grippers = {}
        for g in self.embodiment.grippers:
            width = self._width[g.arm]
            touching = self.object_width is not None and width <= self.object_width + 1e-9
            force = self._gcmd[g.arm][2] if touching else 0.0
            grippers[g.arm] = GripperState(
                width=width,
                velocity=self._wvel[g.arm],
                effort=force,
                tactile=tuple(force for _ in g.tactile_links),
            )
        return RobotState(time=self._time, arms=arms, grippers=grippers)

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState:
        self.commands.append(command)
        self.steps += 1
        if self.fail_after is not None and self.steps > self.fail_after:
            raise self.fault
        dt = self.control_dt * n
        if command is not None:
            for arm, c in command.arms.items():
                q = np.asarray(c.q, dtype=float)
                self._dq[arm] = (q - self._q[arm]) / dt
                self._q[arm] = q.copy()
            for arm, gc in command.grippers.items():
                self._gcmd[arm] = (gc.width, gc.speed, gc.force)
        for g in self.embodiment.grippers:
            target, speed, _ = self._gcmd[g.arm]
            target = min(max(target, g.min_width), g.max_width)
            if self.object_width is not None:
                target = max(target, self.object_width)
            w = self._width[g.arm]
            move = float(np.clip(target - w, -speed * dt, speed * dt))
            self._width[g.arm] = w + move
            self._wvel[g.arm] = move / dt
        self._time += dt
        return self.read_state()

    def observe_objects(self) -> dict[str, ObjectObservation]:
        return dict(self.objects)
