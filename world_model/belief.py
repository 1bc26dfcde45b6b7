"""The belief world: a noise-free PyBullet world holding the robot's best guess of the scene.

GRASP uses the simulator as the robot's memory: "the simulator models the
belief of the robotic agent about its best guess of the world", refined by
imprecise sensors during interaction (seed 003 §2.1). :class:`BeliefWorld`
is that simulator. It

* answers skills' planning questions (:class:`~architecture.interfaces.WorldInterface`);
* offers its robot (:attr:`BeliefWorld.robot`) to run skills on for a
  prediction: :meth:`BeliefWorld.predict` forks the world (``save``), runs the
  skill, records the signals, keeps the end state and restores the fork, so
  that the belief is bit-for-bit as before;
* takes the predicted end state as its prior after the action
  (:meth:`BeliefWorld.adopt`, the predict step of a Kalman filter), then the
  measured robot state (:meth:`BeliefWorld.sync_robot`) and the perception
  update (``world_model.update``).

Per object it tracks a position standard deviation (m), which the
comparison's tolerances and the fusion's gain use.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from forethought.architecture.interfaces import (
    EmbodimentSpec,
    MarkerSpec,
    ObjectBelief,
    ObjectSpec,
    Pose,
    RobotInterface,
    RobotState,
    SceneSpec,
    SensorNoise,
    Shape,
    SkillResult,
)
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.interfaces.geometry import quat_conjugate, quat_multiply, quat_rotate
from forethought.world_model.signals import collect_signals

if TYPE_CHECKING:
    from forethought.simulator.contacts import RobotContact
    from forethought.simulator.physics import PhysicsWorld

#: Joint differences (rad) below this are left alone by sync_robot, so a belief that
#: already matches the robot (a nominal prediction) is not teleported for nothing.
JOINT_SYNC_EPS = 1e-4
#: Gripper width differences (m) below this are left alone by sync_robot.
WIDTH_SYNC_EPS = 5e-4
#: A gripper whose width changes slower than this (m/s) is at rest.
WIDTH_REST_SPEED = 1e-3
#: N: a holding gripper whose measured squeeze (effort) differs from the belief's
#: by more than this takes the measured one. Sensor noise is tenths of a newton; a
#: grip watch re-squeezing a load heavier than believed changes it by newtons.
GRIP_SYNC_FORCE = 2.0
#: N: an unplanned robot contact (simulator.contacts.RobotContact) this strong during a
#: prediction is a collision: it is named in the predicted outcome's message, and a
#: predicted success becomes a predicted failure.
COLLISION_FORCE = 5.0


# --------------------------------------------------------------------------- pose maths


def relative_pose(frame: Pose, pose: Pose) -> Pose:
    """``pose`` expressed in ``frame``: ``frame^-1 * pose``."""
    inv = quat_conjugate(frame.orientation)
    p = quat_rotate(inv, np.asarray(pose.position) - np.asarray(frame.position))
    o = quat_multiply(inv, pose.orientation)
    return _pose(p, o)


def compose_pose(frame: Pose, local: Pose) -> Pose:
    """``frame * local``: a pose given in ``frame`` expressed in the world."""
    p = np.asarray(frame.position) + quat_rotate(frame.orientation, local.position)
    o = quat_multiply(frame.orientation, local.orientation)
    return _pose(p, o)


def _pose(p: np.ndarray, o: np.ndarray) -> Pose:
    o = o / np.linalg.norm(o)
    return Pose((float(p[0]), float(p[1]), float(p[2])),
                (float(o[0]), float(o[1]), float(o[2]), float(o[3])))


# --------------------------------------------------------------------------- prediction


@dataclass
class Prediction:
    """What running a skill on the belief predicted.

    ``end_state`` is a snapshot id of the belief's physics at the end of the
    run; it stays allocated until :meth:`BeliefWorld.adopt` or
    :meth:`BeliefWorld.discard` is called with this prediction.
    """

    result: SkillResult
    signals: dict[str, Any]
    end_state: int
    arms: tuple[str, ...]
    start_time: float  # s, belief time when the run started
    end_time: float  # s
    open: bool = True  # False once adopted or discarded
    #: The strongest unplanned robot contacts seen during the run (see :class:`_ContactWatch`).
    collisions: tuple[RobotContact, ...] = ()
    #: A snapshot of the belief where the run started, kept (``predict(keep_start=True)``)
    #: to re-predict the state from there (:meth:`BeliefWorld.repredict`); freed by
    #: :meth:`BeliefWorld.release` or :meth:`BeliefWorld.discard`.
    start_state: int | None = None

    @property
    def outcome(self) -> str:
        return self.result.outcome


# --------------------------------------------------------------------------- the belief


class BeliefWorld:
    """The robot's belief about the scene, on a noise-free :class:`~simulator.physics.PhysicsWorld`.

    Parameters
    ----------
    embodiment : EmbodimentSpec
        The robot (as loaded, absolute URDF paths).
    scene : SceneSpec
        The scene the task declares: the belief starts from it.
    position_std : float
        Initial position uncertainty of every object, m (the task's poses are
        a prior until vision confirms them). 3 mm: with the default 2 mm
        vision noise and the 3 mm model floor the first look's tolerance is
        4 sqrt(2² + 3² + 3²) = 18.8 mm, so a 3 cm misplacement stands out
        clearly while vision noise alone never does.
    physics : PhysicsWorld or None
        The world to hold the belief in; by default a new noise-free one (its
        own PyBullet client). Passing one is for tests.
    """

    def __init__(
        self,
        embodiment: EmbodimentSpec,
        scene: SceneSpec,
        *,
        position_std: float = 0.003,
        physics: PhysicsWorld | None = None,
    ) -> None:
        if not (math.isfinite(position_std) and position_std > 0.0):
            raise ValueError(
                f"BeliefWorld: position_std must be a finite value > 0 m, got {position_std!r}")
        if physics is None:
            # Imported here so that importing world_model (compare, conditions) needs no PyBullet.
            from forethought.simulator.physics import PhysicsWorld

            physics = PhysicsWorld(embodiment, scene, noise=SensorNoise(0.0, 0.0, 0.0))
        self.embodiment = embodiment
        self.scene = scene
        self.physics = physics
        self._specs = {o.name: o for o in scene.objects}
        self._std: dict[str, float] = {o.name: float(position_std) for o in scene.objects}
        self._present: set[str] = {o.name for o in scene.objects}

    # ------------------------------------------------------------------ WorldInterface

    @property
    def robot(self) -> RobotInterface:
        """The robot to predict on: the belief's physics world."""
        return self.physics

    def object_names(self) -> tuple[str, ...]:
        """Objects believed present (declared, not found missing), in scene order."""
        return tuple(o.name for o in self.scene.objects if o.name in self._present)

    def _check(self, name: str) -> None:
        if name not in self._specs:
            raise KeyError(f"object '{name}' is not in the scene{did_you_mean(name, self._specs)}; "
                           f"objects: {', '.join(self._specs)}")

    def is_present(self, name: str) -> bool:
        """Whether the belief holds ``name`` (False once it was found missing)."""
        self._check(name)
        return name in self._present

    def object(self, name: str) -> ObjectBelief:
        """The belief about ``name``: its pose, position_std, mass and friction.

        Raises KeyError for a name not in the scene, or one found missing
        (the message says so).
        """
        self._check(name)
        if name not in self._present:
            raise KeyError(f"object '{name}' is believed missing (it was not seen where predicted)")
        spec = self._specs[name]
        mass, friction = self.physics.object_dynamics(name)
        return ObjectBelief(
            name=name, shape=spec.shape, size=spec.size, pose=self.physics.object_pose(name),
            position_std=self._std[name], mass=mass, friction=friction,
        )

    def marker(self, name: str) -> MarkerSpec:
        try:
            return self.scene.marker(name)
        except KeyError:
            known = [m.name for m in self.scene.markers]
            raise KeyError(
                f"marker '{name}' is not in the scene{did_you_mean(name, known)}") from None

    def table_height(self) -> float:
        return 0.0

    # ------------------------------------------------------------------ uncertainty

    def position_std(self, name: str) -> float:
        """m, the belief's position standard deviation of ``name``."""
        self._check(name)
        return self._std[name]

    def position_stds(self) -> dict[str, float]:
        """Position std (m) of every object believed present."""
        return {n: self._std[n] for n in self.object_names()}

    def set_position_std(self, name: str, std: float) -> None:
        self._check(name)
        if not (math.isfinite(std) and std >= 0.0):
            raise ValueError(
                f"set_position_std('{name}'): expected a finite std >= 0 m, got {std!r}")
        self._std[name] = float(std)

    # ------------------------------------------------------------------ edits (used by update)

    def set_object_position(self, name: str, position: ArrayLike) -> None:
        """Teleport ``name`` to ``position`` (m) keeping its orientation; velocity becomes zero."""
        pose = self.physics.object_pose(name)
        p = tuple(float(v) for v in np.asarray(position, dtype=float).ravel())
        if len(p) != 3 or not all(math.isfinite(v) for v in p):
            raise ValueError(
                f"set_object_position('{name}'): expected 3 finite values, got {position!r}")
        self.physics.set_object_pose(name, Pose((p[0], p[1], p[2]), pose.orientation))

    def set_mass(self, name: str, mass: float) -> None:
        """Believed mass of ``name``, kg (> 0)."""
        self.physics.set_object_dynamics(name, mass=mass)

    def knows(self, name: str) -> bool:
        """Whether ``name`` is an object of the belief (declared or added), present or not."""
        return name in self._specs

    def add_obstacle(self, name: str, shape: Shape, size: Sequence[float], pose: Pose,
                     position_std: float) -> ObjectSpec:
        """Hold an object seen that the belief did not: fixed in place, as vision saw it.

        Vision gives its shape, size and pose, not its mass: the belief holds
        it as an obstacle that does not move (a static body), which every
        planner and prediction from now on keeps clear of. ``position_std``
        (m) is the vision noise it was seen with. Raises ValueError for a name
        the belief already holds, RuntimeError while a prediction is open
        (its snapshot could not be restored with another set of bodies).
        """
        if name in self._specs:
            raise ValueError(f"add_obstacle: the belief already holds an object '{name}'")
        spec = ObjectSpec(name, shape, tuple(float(v) for v in size), 0.0, 0.5, pose,
                          (0.2, 0.3, 0.8, 0.6))
        self.physics.add_object(spec, fixed=True)
        self.scene = replace(self.scene, objects=(*self.scene.objects, spec))
        self._specs[name] = spec
        self._present.add(name)
        self.set_position_std(name, position_std)
        return spec

    def remove(self, name: str) -> None:
        """The object is not there: take it out of the belief's physics."""
        self._check(name)
        if name in self._present:
            self.physics.remove_object(name)
            self._present.discard(name)

    def held_objects(self) -> dict[str, set[str]]:
        """Arm -> objects the belief's gripper on that arm holds (touching every finger)."""
        return {g.arm: self.physics.held_objects(g.arm) for g in self.embodiment.grippers}

    def contacts(self, name: str) -> set[str]:
        """What touches ``name`` in the belief ("table", objects, "<arm>.finger", "<arm>.robot")."""
        return self.physics.contacts(name)

    # ------------------------------------------------------------------ robot sync

    def sync_robot(self, state: RobotState) -> list[str]:
        """Put the belief robot's joints and fingers at the measured values.

        Joints: each arm whose measured ``q`` differs from the belief by more
        than :data:`JOINT_SYNC_EPS` rad is teleported (at rest, motor targets
        follow). An object the belief's gripper holds would stay behind and end
        up inside the fingers, so it is carried along: its pose relative to
        the tip frame is kept (of the first arm holding it, for one in two hands).

        Fingers: a teleport resets the gripper's target to "hold this width",
        so it is done only when that is what the real gripper does: nothing
        is held in the belief, both grippers are at rest (width rate below
        :data:`WIDTH_REST_SPEED` m/s) and the widths differ by more than
        :data:`WIDTH_SYNC_EPS` m. A moving gripper keeps its command, which is
        the real one (the same skill code sent it), and catches up by itself;
        a holding gripper keeps its width (set by the object between the
        fingers) but takes up the measured squeeze when it differs from the
        belief's by more than :data:`GRIP_SYNC_FORCE` (the real gripper was
        re-squeezed for a load heavier than believed).

        Returns the arms whose joints or fingers were moved.
        """
        moved = []
        held = self.held_objects()
        # An object in two hands follows one of them (the first that holds it): carried
        # along by each hand in turn, it would move by both hands' corrections.
        anchor: dict[str, str] = {}
        for arm in state.arms:
            for n in sorted(held.get(arm, set())):
                anchor.setdefault(n, arm)
        local = {n: relative_pose(self.physics.tip_pose(arm), self.physics.object_pose(n))
                 for n, arm in anchor.items()}
        teleported: set[str] = set()
        for arm, arm_state in state.arms.items():
            current = self.physics.read_state()
            q_now = current.arms[arm].q
            q = np.asarray(arm_state.q, dtype=float)
            changed = False
            if np.max(np.abs(q - q_now)) > JOINT_SYNC_EPS:
                self.physics.set_arm_joints(arm, q)
                teleported.add(arm)
                changed = True
            g_state = state.grippers.get(arm)
            g_belief = current.grippers.get(arm)
            # (No rest test here: a finger blocked by the object it holds reads a
            # joint velocity of millimetres per second in PyBullet while its width stays.)
            if (g_state is not None and g_belief is not None and held.get(arm)
                    and abs(g_state.effort - g_belief.effort) > GRIP_SYNC_FORCE):
                spec = self.embodiment.gripper_of(arm)
                self.physics.set_gripper_force(
                    arm, min(max(float(g_state.effort), 1e-3), spec.max_force))
                changed = True
            if (g_state is not None and g_belief is not None and not held.get(arm)
                    and abs(g_state.velocity) < WIDTH_REST_SPEED
                    and abs(g_belief.velocity) < WIDTH_REST_SPEED):
                spec = self.embodiment.gripper_of(arm)
                width = min(max(float(g_state.width), spec.min_width), spec.max_width)
                if abs(width - g_belief.width) > WIDTH_SYNC_EPS:
                    self.physics.set_gripper_width(arm, width)
                    changed = True
            if changed:
                moved.append(arm)
        for n, arm in anchor.items():
            if arm in teleported:
                self.physics.set_object_pose(n, compose_pose(self.physics.tip_pose(arm), local[n]))
        return moved

    # ------------------------------------------------------------------ prediction

    def signals(self, arms: Sequence[str] | None = None) -> dict[str, Any]:
        """The sensor channels of the belief as it is now (no skill result)."""
        return collect_signals(self.physics, None, self._arms(arms))

    def _arms(self, arms: Sequence[str] | None) -> tuple[str, ...]:
        return tuple(a.name for a in self.embodiment.arms) if arms is None else tuple(arms)

    def predict(
        self,
        run: Callable[[RobotInterface], SkillResult],
        arms: Sequence[str] | None = None,
        *,
        keep_start: bool = False,
    ) -> Prediction:
        """Fork the belief, run ``run(self.robot)`` in it, record the signals, restore the fork.

        ``run`` is typically ``lambda robot: run_skill(skill, robot)`` (the
        world model does not import skills). Afterwards the belief is exactly
        as before: object poses, velocities, joint states, motor targets and
        time (PyBullet restores bit-identically with deterministic overlapping
        pairs and sleeping off; ``PhysicsWorld.restore`` re-sends the motor
        targets, bullet3 4364). If ``run`` raises, the fork is restored and
        the error propagates.

        The end state stays saved in the returned :class:`Prediction`: pass it
        to :meth:`adopt` or :meth:`discard`. With ``keep_start`` the start
        state stays saved too (``Prediction.start_state``), for
        :meth:`repredict`; :meth:`release` (or :meth:`discard`) frees it.
        """
        arm_names = self._arms(arms)
        start = self.physics.save()
        try:
            result, signals, end, t0, t1, collisions = self._run(run, arm_names, start)
        except BaseException:
            self.physics.discard(start)
            raise
        if not keep_start:
            self.physics.discard(start)
        return Prediction(result=result, signals=signals, end_state=end, arms=arm_names,
                          start_time=t0, end_time=t1, collisions=collisions,
                          start_state=start if keep_start else None)

    def _run(self, run: Callable[[RobotInterface], SkillResult], arm_names: tuple[str, ...],
             start: int) -> tuple[SkillResult, dict[str, Any], int, float, float,
                                  tuple[RobotContact, ...]]:
        """Run from the saved ``start`` (the current state), save the end, restore ``start``."""
        t0 = self.physics.time
        watch = _ContactWatch(self.physics)
        try:
            result = watch.report(run(watch))
            signals = collect_signals(self.physics, result, arm_names)
            end = self.physics.save()
            t1 = self.physics.time
        finally:
            self.physics.restore(start)
        return result, signals, end, t0, t1, watch.collisions()

    def repredict(self, prediction: Prediction,
                  run: Callable[[RobotInterface], SkillResult]) -> Prediction:
        """Run the state of ``prediction`` again from its start, with the belief as it is now.

        What the belief has learned since (a mass, a size: the physics'
        dynamics and shapes, which snapshots do not hold) is in the new run;
        the bodies' poses and the robot are those of the start (seed 003
        §3.4: the prediction the robot would have made had it known). The
        belief is left exactly as it was; the returned prediction is closed
        (nothing to adopt). Needs ``predict(keep_start=True)``.
        """
        if prediction.start_state is None:
            raise ValueError("repredict: the prediction kept no start state "
                             "(predict with keep_start=True)")
        now = self.physics.save()
        try:
            self.physics.restore(prediction.start_state)
            result, signals, end, t0, t1, collisions = self._run(
                run, prediction.arms, prediction.start_state)
            self.physics.discard(end)
        finally:
            self.physics.restore(now)
            self.physics.discard(now)
        return Prediction(result=result, signals=signals, end_state=-1, arms=prediction.arms,
                          start_time=t0, end_time=t1, open=False, collisions=collisions)

    def release(self, prediction: Prediction) -> None:
        """Free the start state a prediction kept (no-op when it kept none)."""
        if prediction.start_state is not None:
            self.physics.discard(prediction.start_state)
            prediction.start_state = None

    def adopt(self, prediction: Prediction) -> None:
        """Make the predicted end state the belief (the prior before the perception update)."""
        self._close(prediction, "adopt")
        try:
            self.physics.restore(prediction.end_state)
        finally:
            self.physics.discard(prediction.end_state)
        # An object found missing after the fork was taken stays out of the belief.
        for name in self.physics.object_names():
            if name not in self._present:
                self.physics.remove_object(name)

    def discard(self, prediction: Prediction) -> None:
        """Forget a prediction without adopting it (frees its snapshots)."""
        self._close(prediction, "discard")
        self.physics.discard(prediction.end_state)
        self.release(prediction)

    @staticmethod
    def _close(prediction: Prediction, what: str) -> None:
        if not prediction.open:
            raise ValueError(f"{what}: this prediction (end state {prediction.end_state}) was "
                             "already adopted or discarded")
        prediction.open = False

    def close(self) -> None:
        """Disconnect the belief's physics client."""
        self.physics.close()

    def __enter__(self) -> BeliefWorld:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()



class _ContactWatch:
    """The belief's robot during a prediction, watching for collisions after every step.

    It is the :class:`~simulator.physics.PhysicsWorld` itself for the skill
    (every attribute is passed through); after each ``step`` it records the
    unplanned robot contacts (``PhysicsWorld.robot_collisions``), keeping the
    largest force per (link, other) pair.
    """

    def __init__(self, physics: PhysicsWorld) -> None:
        self._physics = physics
        self._worst: dict[tuple[str, str, str], RobotContact] = {}

    def __getattr__(self, name: str) -> Any:
        return getattr(self._physics, name)

    def step(self, command: Any, n: int = 1) -> RobotState:
        state = self._physics.step(command, n)
        for c in self._physics.robot_collisions():
            key = (c.arm, c.link, c.other)
            if c.force >= COLLISION_FORCE and (key not in self._worst
                                               or c.force > self._worst[key].force):
                self._worst[key] = c
        return state

    def collisions(self) -> tuple[RobotContact, ...]:
        """The recorded collisions, strongest first."""
        return tuple(sorted(self._worst.values(), key=lambda c: -c.force))

    def report(self, result: SkillResult) -> SkillResult:
        """``result`` with the collisions named first in its message (success -> failure)."""
        found = self.collisions()
        if not found:
            return result
        text = "; ".join(c.message() for c in found[:3])
        more = f" (and {len(found) - 3} more)" if len(found) > 3 else ""
        outcome = "failure" if result.outcome == "success" else result.outcome
        message = f"{text}{more}" + (f"; {result.message}" if result.message else "")
        return replace(result, outcome=outcome, message=message)
