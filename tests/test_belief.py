"""The belief world on PyBullet: prediction forks and restores exactly, adopt, sync, signals."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    ArmCommand,
    ArmState,
    EmbodimentSpec,
    GripperCommand,
    GripperState,
    MarkerSpec,
    ObjectSpec,
    Pose,
    Push,
    RobotCommand,
    RobotInterface,
    RobotState,
    SceneSpec,
    SensorNoise,
    SignalSpec,
    SkillResult,
    WorldInterface,
)
from forethought.architecture.interfaces.geometry import quat_multiply
from forethought.simulator.physics import PhysicsWorld
from forethought.world_model import BeliefWorld, Tolerances, collect_signals, compare, update_belief
from forethought.world_model.belief import compose_pose, relative_pose

CUBE = ObjectSpec("cube", "box", (0.05, 0.05, 0.05), 0.1, 1.0, Pose((0.1, 0.0, 0.025)))
SCENE = SceneSpec(objects=(CUBE,), markers=(MarkerSpec("goal", Pose((0.1, 0.25, 0.0))),))
DOWN = (1.0, 0.0, 0.0, 0.0)  # tip z axis pointing down


@pytest.fixture(scope="module")
def panda() -> EmbodimentSpec:
    return load_embodiment("panda")


@pytest.fixture
def belief(panda: EmbodimentSpec) -> Any:
    with BeliefWorld(panda, SCENE) as b:
        b.physics.step(None, 10)  # settle the cube on the table
        yield b


def ik(world: PhysicsWorld, position: tuple[float, float, float]) -> np.ndarray:
    """Arm joints (7,) putting the tip at ``position`` pointing down (test code: PyBullet IK)."""
    h = world.arm_handles("arm")
    lower, upper = [*h.spec.lower, 0.0, 0.0], [*h.spec.upper, 0.04, 0.04]
    q = world.client.calculateInverseKinematics(
        h.body, h.tip_link, list(position), DOWN, lowerLimits=lower, upperLimits=upper,
        jointRanges=[u - lo for lo, u in zip(lower, upper, strict=True)],
        restPoses=[*h.spec.home, 0.04, 0.04], maxNumIterations=200, residualThreshold=1e-6)
    return np.array(q[:7])


def teleport_tip(world: PhysicsWorld, position: tuple[float, float, float]) -> None:
    for _ in range(5):
        world.set_arm_joints("arm", ik(world, position))


def fingerprint(world: PhysicsWorld) -> list[Any]:
    """Everything a restore must bring back, as exact values."""
    state = world.read_state()
    out: list[Any] = [world.time]
    for name in world.object_names():
        p = world.object_pose(name)
        v, w = world.object_velocity(name)
        out += [p.position, p.orientation, tuple(v), tuple(w)]
    for arm, a in state.arms.items():
        out += [arm, tuple(a.q), tuple(a.dq), tuple(a.tau), tuple(a.wrist_wrench)]
    for arm, g in state.grippers.items():
        out += [arm, g.width, g.velocity, g.effort, g.tactile]
    h = world.arm_handles("arm")
    out.append(tuple(s[:2] for s in world.client.getJointStates(h.body, range(
        world.client.getNumJoints(h.body)))))
    out.append(tuple(sorted((k, o.visible, o.pose) for k, o in world.observe_objects().items())))
    return out


def sweep_and_push(belief: BeliefWorld) -> Callable[[RobotInterface], SkillResult]:
    """A scripted 'skill': swing joint 1, close the gripper, push the cube 2 N for 0.1 s."""
    home = np.asarray(belief.embodiment.arm("arm").home, dtype=float)

    def run(robot: RobotInterface) -> SkillResult:
        t0 = robot.read_state().time
        q = home.copy()
        for _ in range(30):
            q[0] += 0.01
            robot.step(RobotCommand(arms={"arm": ArmCommand(q.copy())},
                                    grippers={"arm": GripperCommand(0.02, 0.05, 10.0)}))
        belief.physics.apply_push(Push("cube", belief.physics.time, (2.0, 0.0, 0.0), 0.1))
        state = robot.step(None, 20)
        return SkillResult("success", duration=state.time - t0, signals={"swing": float(q[0])})

    return run


# --------------------------------------------------------------------------- world interface


def test_belief_answers_the_world_interface(belief: BeliefWorld) -> None:
    assert isinstance(belief, WorldInterface)
    assert belief.object_names() == ("cube",)
    cube = belief.object("cube")
    assert (cube.shape, cube.size) == ("box", (0.05, 0.05, 0.05))
    assert (cube.mass, cube.friction) == (0.1, 1.0)
    assert cube.position_std == 0.003
    assert cube.pose.position == pytest.approx((0.1, 0.0, 0.025), abs=1e-3)
    assert belief.marker("goal").pose.position == (0.1, 0.25, 0.0)
    assert belief.table_height() == 0.0
    with pytest.raises(KeyError, match="did you mean 'cube'"):
        belief.object("cub")
    with pytest.raises(KeyError, match="did you mean 'goal'"):
        belief.marker("gaol")
    with pytest.raises(ValueError, match="position_std"):
        BeliefWorld(belief.embodiment, SCENE, position_std=0.0, physics=belief.physics)


# --------------------------------------------------------------------------- prediction


def test_predict_restores_the_world_bit_for_bit(belief: BeliefWorld) -> None:
    before = fingerprint(belief.physics)
    prediction = belief.predict(sweep_and_push(belief), ["arm"])
    # The run did move things: the arm swung, the fingers closed, the cube slid.
    moved = prediction.signals["object_position:cube"]
    assert moved[0] - 0.1 > 0.02
    assert prediction.signals["gripper_width:arm"] < 0.07
    assert prediction.end_time > prediction.start_time
    assert fingerprint(belief.physics) == before
    belief.discard(prediction)


def test_after_a_prediction_the_belief_continues_like_an_untouched_twin(
        panda: EmbodimentSpec, belief: BeliefWorld) -> None:
    with BeliefWorld(panda, SCENE) as twin:
        twin.physics.step(None, 10)
        belief.discard(belief.predict(sweep_and_push(belief)))
        q = np.asarray(panda.arm("arm").home) + 0.02
        for world in (belief.physics, twin.physics):
            world.step(RobotCommand(arms={"arm": ArmCommand(q)}), 15)
        assert fingerprint(belief.physics) == fingerprint(twin.physics)


def test_predicting_twice_gives_identical_signals(belief: BeliefWorld) -> None:
    first = belief.predict(sweep_and_push(belief), ["arm"])
    second = belief.predict(sweep_and_push(belief), ["arm"])
    assert first.signals == second.signals
    assert first.signals["skill:swing"] == pytest.approx(0.3)
    assert first.signals["outcome"] == "success"
    belief.discard(first)
    belief.discard(second)


def test_a_failing_run_restores_and_propagates(belief: BeliefWorld) -> None:
    before = fingerprint(belief.physics)

    def broken(robot: RobotInterface) -> SkillResult:
        robot.step(RobotCommand(grippers={"arm": GripperCommand(0.0, 0.1, 10.0)}), 20)
        raise RuntimeError("lost the plot")

    with pytest.raises(RuntimeError, match="lost the plot"):
        belief.predict(broken)
    assert fingerprint(belief.physics) == before


def test_adopt_makes_the_predicted_end_state_the_belief(belief: BeliefWorld) -> None:
    prediction = belief.predict(sweep_and_push(belief), ["arm"])
    belief.adopt(prediction)
    assert belief.physics.time == prediction.end_time
    assert list(belief.object("cube").pose.position) == prediction.signals["object_position:cube"]
    assert belief.signals(["arm"]) == {k: v for k, v in prediction.signals.items()
                                       if not k.startswith(("skill:", "outcome", "duration"))}
    with pytest.raises(ValueError, match="already adopted or discarded"):
        belief.adopt(prediction)
    with pytest.raises(ValueError, match="already adopted or discarded"):
        belief.discard(prediction)


# --------------------------------------------------------------------------- sync


def grasp_cube(belief: BeliefWorld) -> None:
    teleport_tip(belief.physics, (0.1, 0.0, 0.03))
    belief.physics.step(RobotCommand(grippers={"arm": GripperCommand(0.0, 0.05, 20.0)}), 60)
    assert belief.held_objects() == {"arm": {"cube"}}


def test_sync_robot_carries_the_held_object_with_the_tip(belief: BeliefWorld) -> None:
    grasp_cube(belief)
    world = belief.physics
    rel_before = relative_pose(world.tip_pose("arm"), world.object_pose("cube"))
    cube_before = np.array(world.object_pose("cube").position)
    measured = world.read_state()
    measured.arms["arm"].q = measured.arms["arm"].q + np.array([0.15, 0, 0, 0, 0, 0, 0])
    measured.grippers["arm"].width = 0.03  # a holding gripper keeps its own width and grip
    assert belief.sync_robot(measured) == ["arm"]
    np.testing.assert_array_equal(world.read_state().arms["arm"].q, measured.arms["arm"].q)
    rel_after = relative_pose(world.tip_pose("arm"), world.object_pose("cube"))
    np.testing.assert_allclose(rel_after.position, rel_before.position, atol=1e-9)
    assert np.linalg.norm(np.array(world.object_pose("cube").position) - cube_before) > 0.01
    world.step(None, 30)
    assert belief.held_objects() == {"arm": {"cube"}}
    assert world.read_state().grippers["arm"].width == pytest.approx(0.05, abs=0.003)


def test_sync_robot_leaves_a_matching_belief_alone(belief: BeliefWorld) -> None:
    before = fingerprint(belief.physics)
    assert belief.sync_robot(belief.physics.read_state()) == []
    assert fingerprint(belief.physics) == before
    measured = belief.physics.read_state()
    measured.grippers["arm"].width = 0.05  # a gripper at rest elsewhere: teleported
    assert belief.sync_robot(measured) == ["arm"]
    assert belief.physics.read_state().grippers["arm"].width == pytest.approx(0.05)


def test_sync_robot_lets_a_moving_gripper_finish_its_command(belief: BeliefWorld) -> None:
    world = belief.physics
    world.step(RobotCommand(grippers={"arm": GripperCommand(0.02, 0.1, 10.0)}), 40)
    state = world.step(RobotCommand(grippers={"arm": GripperCommand(0.08, 0.1, 10.0)}), 5)
    assert state.grippers["arm"].velocity > 0.01  # opening
    measured = world.read_state()
    measured.grippers["arm"].width -= 0.002  # the real gripper lags 2 mm behind
    assert belief.sync_robot(measured) == []
    world.step(None, 40)
    assert world.read_state().grippers["arm"].width == pytest.approx(0.08, abs=1e-3)


def test_pose_helpers_invert_each_other() -> None:
    frame = Pose((0.1, -0.2, 0.3), tuple(quat_multiply((0, 0, np.sin(0.3), np.cos(0.3)),
                                                       (np.sin(0.2), 0, 0, np.cos(0.2)))))
    pose = Pose((0.5, 0.4, -0.1), (0.0, 0.0, 0.0, 1.0))
    back = compose_pose(frame, relative_pose(frame, pose))
    np.testing.assert_allclose(back.position, pose.position, atol=1e-12)
    np.testing.assert_allclose(np.abs(back.orientation), np.abs(pose.orientation), atol=1e-12)


# --------------------------------------------------------------------------- belief vs reality


#: The signal the script reports, declared as a skill would (lift's kind and unit).
LOAD = SignalSpec("load", "load", "N", "weight of the held object")


def grasp_and_lift_script(belief: BeliefWorld) -> Callable[[RobotInterface], SkillResult]:
    """Fixed commands (computed once, so belief and reality get the same): close, lift 10 cm."""
    world = belief.physics
    q_grasp = world.read_state().arms["arm"].q.copy()
    q_lift = ik(world, (0.1, 0.0, 0.13))
    close = RobotCommand(grippers={"arm": GripperCommand(0.0, 0.05, 20.0)})

    def run(robot: RobotInterface) -> SkillResult:
        t0 = robot.read_state().time
        robot.step(close, 45)
        before = [robot.step(None).arms["arm"].wrist_wrench[2] for _ in range(6)]
        for s in np.linspace(0.0, 1.0, 60)[1:]:
            robot.step(RobotCommand(arms={"arm": ArmCommand(q_grasp + s * (q_lift - q_grasp))}))
        robot.step(None, 20)
        after = [robot.step(None).arms["arm"].wrist_wrench[2] for _ in range(12)]
        state = robot.read_state()
        return SkillResult("success", duration=state.time - t0,
                           signals={"load": float(np.mean(before) - np.mean(after))})

    return run


def belief_and_reality(panda: EmbodimentSpec, seed: int, mass_scale: float = 1.0
                       ) -> tuple[BeliefWorld, PhysicsWorld]:
    real_cube = replace(CUBE, mass=CUBE.mass * mass_scale)
    reality = PhysicsWorld(panda, SceneSpec(objects=(real_cube,)), noise=SensorNoise(),
                           rng=np.random.default_rng(seed))
    belief = BeliefWorld(panda, SCENE)
    for world in (belief.physics, reality):
        teleport_tip(world, (0.1, 0.0, 0.03))
        world.step(None, 10)
    return belief, reality


def perceive(belief: BeliefWorld, reality: PhysicsWorld, panda: EmbodimentSpec) -> list[Any]:
    run = grasp_and_lift_script(belief)
    prediction = belief.predict(run, ["arm"])
    observed = collect_signals(reality, run(reality), ["arm"])
    surprises = compare("lift", prediction.signals,
                        observed, Tolerances.from_embodiment(panda, belief.position_stds()),
                        signals=(LOAD,))
    belief.adopt(prediction)
    belief.sync_robot(reality.read_state())
    update_belief(belief, observed, surprises, signals=(LOAD,))
    return surprises


@pytest.mark.parametrize("seed", [0, 1])
def test_nominal_reality_raises_no_surprise(panda: EmbodimentSpec, seed: int) -> None:
    belief, reality = belief_and_reality(panda, seed)
    with belief, reality:
        assert perceive(belief, reality, panda) == []
        assert belief.held_objects() == {"arm": {"cube"}}


def test_a_heavier_real_cube_is_felt_and_weighed(panda: EmbodimentSpec) -> None:
    belief, reality = belief_and_reality(panda, 0, mass_scale=5.0)
    with belief, reality:
        surprises = perceive(belief, reality, panda)
        levels = {s.channel: s.level for s in surprises}
        assert levels.get("skill:load") == 1
        # Truth 0.5 kg, believed 0.1 kg; weighed by the wrist force of the hanging cube.
        assert belief.object("cube").mass == pytest.approx(0.5, abs=0.05)


class _TwoHandPhysics:
    """A stand-in for the belief's physics: two arms whose tip is at ``(q[0], y, 0.5)``,
    both holding one box (test seam for :meth:`BeliefWorld.sync_robot`)."""

    def __init__(self) -> None:
        zero = np.zeros(7)
        self.q = {"left": zero.copy(), "right": zero.copy()}
        self.y = {"left": 0.1, "right": -0.1}
        self.box = Pose((0.0, 0.0, 0.5))
        self.teleports: list[str] = []

    def read_state(self) -> RobotState:
        arms = {a: ArmState(q.copy(), np.zeros(7), np.zeros(7), np.zeros(6))
                for a, q in self.q.items()}
        grippers = {a: GripperState(0.05, 0.0, 20.0, (10.0, 10.0)) for a in self.q}
        return RobotState(0.0, arms, grippers)

    def tip_pose(self, arm: str) -> Pose:
        return Pose((float(self.q[arm][0]), self.y[arm], 0.5))

    def set_arm_joints(self, arm: str, q: np.ndarray) -> None:
        self.q[arm] = np.asarray(q, dtype=float).copy()
        self.teleports.append(arm)

    def object_pose(self, name: str) -> Pose:
        return self.box

    def set_object_pose(self, name: str, pose: Pose) -> None:
        self.box = pose

    def held_objects(self, arm: str) -> set[str]:
        return {"box"}


def test_sync_robot_moves_an_object_in_two_hands_once() -> None:
    dual = load_embodiment("dual_panda")
    box = ObjectSpec("box", "box", (0.3, 0.1, 0.06), 0.8, 1.0, Pose((0.0, 0.0, 0.5)))
    physics = _TwoHandPhysics()
    belief = BeliefWorld(dual, SceneSpec(objects=(box,)), physics=physics)  # type: ignore[arg-type]
    measured = physics.read_state()
    measured.arms["left"].q[0] = 0.01  # each hand 1 cm along x of the belief
    measured.arms["right"].q[0] = 0.01
    assert sorted(belief.sync_robot(measured)) == ["left", "right"]
    assert sorted(physics.teleports) == ["left", "right"]
    # Carried along by each hand in turn, the box moved 2 cm; it moves with the hands: 1 cm.
    np.testing.assert_allclose(physics.box.position, (0.01, 0.0, 0.5), atol=1e-12)


def test_sync_robot_gives_a_holding_gripper_the_measured_squeeze(belief: BeliefWorld) -> None:
    grasp_cube(belief)  # closed with 20 N
    world = belief.physics
    world.step(None, 30)  # fingers at rest on the cube
    measured = world.read_state()
    assert measured.grippers["arm"].effort == pytest.approx(20.0, abs=1.0)
    measured.grippers["arm"].effort = 20.0 + 1.5  # noise-sized: left alone
    assert belief.sync_robot(measured) == []
    measured.grippers["arm"].effort = 32.0  # the real gripper was re-squeezed
    assert belief.sync_robot(measured) == ["arm"]
    assert world.arbitrator.grippers["arm"].force == 32.0  # width and speed kept
    assert world.arbitrator.grippers["arm"].width == 0.0
    world.step(None, 20)
    # The fingers press harder (toward 32 N, at the pace the contact allows).
    assert world.read_state().grippers["arm"].effort > 23.5
    assert belief.held_objects() == {"arm": {"cube"}}


# --------------------------------------------------------------------------- re-prediction


def test_repredict_runs_the_state_again_from_its_start_with_what_was_learned(
        belief: BeliefWorld) -> None:
    masses: list[float] = []
    sweep = sweep_and_push(belief)

    def run(robot: RobotInterface) -> SkillResult:
        masses.append(belief.physics.object_dynamics("cube")[0])  # what the run sees
        return sweep(robot)

    prediction = belief.predict(run, ["arm"], keep_start=True)
    assert prediction.start_state is not None
    belief.adopt(prediction)  # the belief is at the predicted end now
    belief.set_mass("cube", 0.5)  # learned from perception (not part of any snapshot)
    after = fingerprint(belief.physics)
    again = belief.repredict(prediction, run)
    assert masses == [0.1, 0.5], "the re-run starts with the learned mass"
    # From the state's start, not from the end: the same sweep ends at the same joint angle,
    # and the time ran from the start's.
    assert again.start_time == prediction.start_time
    assert again.end_time == pytest.approx(prediction.end_time)
    assert again.signals["skill:swing"] == prediction.signals["skill:swing"]
    assert not again.open, "a re-prediction is for comparing, not for adopting"
    assert fingerprint(belief.physics) == after, "the belief is left as it was"
    belief.release(prediction)
    assert prediction.start_state is None
    with pytest.raises(ValueError, match="keep_start=True"):
        belief.repredict(prediction, run)


def test_a_prediction_keeps_its_start_only_when_asked(belief: BeliefWorld) -> None:
    held = len(belief.physics._saved)
    plain = belief.predict(sweep_and_push(belief), ["arm"])
    assert plain.start_state is None
    assert len(belief.physics._saved) == held + 1  # its end state only
    kept = belief.predict(sweep_and_push(belief), ["arm"], keep_start=True)
    assert len(belief.physics._saved) == held + 3
    belief.discard(plain)
    belief.discard(kept)  # frees both of its snapshots
    assert len(belief.physics._saved) == held
