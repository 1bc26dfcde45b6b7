"""The bimanual embodiment ``dual_panda``: two Pandas at one table, defined only by its config.

Checks that the config loads as two independent arms (capabilities, roles), that both arms
reach the pick-and-place targets with margin, that the two robots are independent in the
physics world and in every per-arm reading (wrist, tactile, held objects, contact labels),
that the belief syncs each arm on its own, that conditions follow the role mapping, and
(slow) that the shipped pick_and_place succeeds on either arm while the other stays home.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from forethought.architecture.compiler import compile_task
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    ArmCommand,
    Condition,
    EmbodimentSpec,
    GripperCommand,
    MarkerSpec,
    ObjectSpec,
    Pose,
    RobotCommand,
    RobotState,
    SceneSpec,
)
from forethought.architecture.runner import Loaded, load_all, local_robot, run_episode
from forethought.skills.kinematics import kinematics_for
from forethought.skills.posture import grasp_rotation, solver_for
from forethought.world_model import BeliefWorld, evaluate, view_from_signals

ARMS = ("left", "right")
CUBE = (0.1, 0.0, 0.025)  # m, as statemachines/pick_and_place.xml declares them
GOAL = (0.1, 0.25, 0.0)


@pytest.fixture(scope="module")
def dual() -> EmbodimentSpec:
    return load_embodiment("dual_panda")


def scene() -> SceneSpec:
    cube = ObjectSpec(name="cube", shape="box", size=(0.05, 0.05, 0.05), mass=0.1,
                      friction=1.0, pose=Pose(CUBE))
    return SceneSpec(objects=(cube,), markers=(MarkerSpec(name="goal", pose=Pose(GOAL)),))


def other(arm: str) -> str:
    return "right" if arm == "left" else "left"


def periods(spec: EmbodimentSpec, seconds: float) -> int:
    return max(1, int(np.ceil(seconds / spec.controller.control_dt - 1e-9)))


@pytest.fixture
def world(dual: EmbodimentSpec) -> Iterator[Any]:
    from forethought.simulator.physics import PhysicsWorld

    w = PhysicsWorld(dual, scene())
    yield w
    w.close()


# --------------------------------------------------------------------------- the config


def test_config_loads_as_two_tactile_arms_with_wrist_sensors(dual: EmbodimentSpec) -> None:
    assert [a.name for a in dual.arms] == ["left", "right"]
    assert {"arms:2", "arms>=2", "arms>=1", "tactile", "wrist_wrench",
            "gripper:parallel"} <= dual.capabilities
    assert "arms:1" not in dual.capabilities
    assert dict(dual.roles) == {"left": "left", "right": "right", "primary": "left"}
    models = {a.name: dual.model(a.model) for a in dual.arms}
    assert models["left"].urdf == models["right"].urdf  # one model file, placed twice
    assert models["left"].urdf.endswith("franka_panda/panda.urdf")
    assert models["left"].base_pose.position != models["right"].base_pose.position
    for arm in ARMS:
        g = dual.gripper_of(arm)
        assert g.tactile_links and dual.arm(arm).wrist_joint == "panda_hand_joint"
    # Left is +y (the arms face +x): a mirror pair about the line between cube and goal.
    y = {arm: models[arm].base_pose.position[1] for arm in ARMS}
    assert y["left"] > GOAL[1] > CUBE[1] > y["right"]
    assert y["left"] + y["right"] == pytest.approx(CUBE[1] + GOAL[1])
    # The table is enlarged so that both bases stand on it.
    half = np.asarray(dual.workcell.table_size[:2]) / 2.0
    centre = np.asarray(dual.workcell.table_center_xy)
    for m in models.values():
        assert np.all(np.abs(np.asarray(m.base_pose.position[:2]) - centre) < half)


def test_primary_role_compiles_onto_either_arm(dual: EmbodimentSpec) -> None:
    loaded = load_all("pick_and_place", "dual_panda")
    for arm in ARMS:
        compiled = compile_task(loaded.task, dataclasses.replace(dual, roles={**dual.roles,
                                                                             "primary": arm}))
        assert {cs.arm for cs in compiled.states.values()} == {arm}


@pytest.mark.parametrize("arm", ARMS)
def test_each_arm_reaches_cube_and_goal_with_margin(dual: EmbodimentSpec, arm: str) -> None:
    """A top-down grasp posture exists at both targets up to 0.2 m above them, and still
    exists with each target pushed 0.1 m farther from the arm's base (the margin)."""
    kin = kinematics_for(dual)[arm]
    solver = solver_for(kin)
    home = np.asarray(dual.arm(arm).home)
    base = np.asarray(dual.model(dual.arm(arm).model).base_pose.position)
    for target in (CUBE, GOAL):
        p0 = np.array([target[0], target[1], 0.025])
        away = np.append((p0[:2] - base[:2]) / np.linalg.norm(p0[:2] - base[:2]), 0.0)
        up = np.array([0.0, 0.0, 0.2])
        for p in (p0, p0 + up, p0 + 0.1 * away, p0 + 0.1 * away + up):
            r = solver.final_posture(home, p, grasp_rotation(0.0))
            assert r.success, f"arm {arm}: no posture puts the tip at {np.round(p, 3)}: {r.message}"


# --------------------------------------------------------------------------- physics


def _fingerprint(s: RobotState, arm: str) -> np.ndarray:
    a, g = s.arms[arm], s.grippers[arm]
    return np.concatenate([a.q, a.dq, a.wrist_wrench, [g.width, g.velocity], g.tactile])


@pytest.mark.parametrize("moving", ARMS)
def test_commanding_one_arm_leaves_the_other_untouched(dual: EmbodimentSpec,
                                                       moving: str) -> None:
    """One world moves an arm (joints and fingers); a second holds still: the other arm's
    state, wrist wrench and tactile readings are the same in both, period by period."""
    from forethought.simulator.physics import PhysicsWorld

    idle = other(moving)
    home = np.asarray(dual.arm(moving).home)
    outward = 1.0 if moving == "left" else -1.0  # turn away from the other arm
    with PhysicsWorld(dual, scene()) as busy, PhysicsWorld(dual, scene()) as still:
        for k in range(periods(dual, 1.0)):
            q = home.copy()
            q[0] += outward * 0.03 * (k + 1)  # 0.9 rad/s about the base axis
            q[3] += 0.02 * (k + 1)
            cmd = RobotCommand(arms={moving: ArmCommand(q=q)},
                               grippers={moving: GripperCommand(0.0, 0.1, 20.0)})
            s_busy = busy.step(cmd)
            s_still = still.step(None)
            np.testing.assert_allclose(_fingerprint(s_busy, idle), _fingerprint(s_still, idle),
                                       rtol=0.0, atol=1e-9)
        assert np.max(np.abs(s_busy.arms[moving].q - home)) > 0.5  # it did move
        assert s_busy.grippers[moving].width < 0.02  # and closed its fingers
        assert np.max(np.abs(s_busy.arms[idle].q - np.asarray(dual.arm(idle).home))) < 1e-3


def _grasp_posture(dual: EmbodimentSpec, arm: str, tip: tuple[float, float, float]) -> np.ndarray:
    kin = kinematics_for(dual)[arm]
    r = solver_for(kin).final_posture(np.asarray(dual.arm(arm).home), np.asarray(tip),
                                      grasp_rotation(0.0))
    assert r.success, r.message
    return r.q


@pytest.mark.parametrize("arm", ARMS)
def test_grasp_is_felt_and_held_by_that_arm_only(dual: EmbodimentSpec, world: Any,
                                                 arm: str) -> None:
    idle = other(arm)
    world.step(None, periods(dual, 0.5))  # the arms settle at home
    world.set_arm_joints(arm, _grasp_posture(dual, arm, (0.1, 0.0, 0.02)))
    before = world.step(None, periods(dual, 0.1))
    assert world.held_objects(arm) == set() and before.grippers[arm].tactile == (0.0, 0.0)
    s = world.step(RobotCommand(grippers={arm: GripperCommand(0.0, 0.1, 20.0)}),
                   periods(dual, 0.75))
    assert min(s.grippers[arm].tactile) > 10.0
    assert s.grippers[arm].width == pytest.approx(0.05, abs=3e-3)  # stopped on the 5 cm cube
    assert s.grippers[idle].tactile == (0.0, 0.0)
    assert world.held_objects(arm) == {"cube"} and world.held_objects(idle) == set()
    assert world.contacts("cube") == {"table", f"{arm}.finger"}
    # The idle arm's wrist still reads its own hand's weight (its motors hold it within a
    # few mN of rest; the independence test above shows the grasp adds exactly nothing).
    hand = kinematics_for(dual)[idle].wrist_mass * 9.81
    np.testing.assert_allclose(s.arms[idle].wrist_wrench[:3], [0.0, 0.0, -hand], atol=0.01)
    np.testing.assert_allclose(s.arms[idle].wrist_wrench, before.arms[idle].wrist_wrench,
                               atol=0.01)


# --------------------------------------------------------------------------- the belief


def test_sync_robot_moves_only_the_arm_that_differs(dual: EmbodimentSpec) -> None:
    with BeliefWorld(dual, scene()) as belief:
        measured = belief.physics.read_state()
        q_left = measured.arms["left"].q.copy()
        measured.arms["right"].q = measured.arms["right"].q + np.array([0.1, -0.05, 0, 0, 0, 0, 0])
        assert belief.sync_robot(measured) == ["right"]
        now = belief.physics.read_state()
        np.testing.assert_allclose(now.arms["right"].q, measured.arms["right"].q, atol=1e-12)
        np.testing.assert_array_equal(now.arms["left"].q, q_left)
        # A left gripper at rest at another width: only the left fingers are set.
        measured = belief.physics.read_state()
        measured.grippers["left"].width = 0.03
        assert belief.sync_robot(measured) == ["left"]
        now = belief.physics.read_state()
        assert now.grippers["left"].width == pytest.approx(0.03, abs=1e-6)
        assert now.grippers["right"].width == pytest.approx(0.08, abs=1e-6)
        assert belief.sync_robot(now) == []


# --------------------------------------------------------------------------- conditions


@pytest.mark.parametrize("holder", ARMS)
def test_holding_and_gripper_closed_follow_the_role_mapping(dual: EmbodimentSpec,
                                                            holder: str) -> None:
    """Signals of one arm holding the cube: the condition on hand 'primary' is true exactly
    when primary maps to that arm; the named roles 'left' and 'right' always mean their arm."""
    lifted = (0.1, 0.0, 0.2)
    signals = {
        "object_visible:cube": True, "object_position:cube": list(lifted),
        f"gripper_width:{holder}": 0.049, f"tactile:{holder}": [19.5, 20.3],
        f"gripper_width:{other(holder)}": 0.08, f"tactile:{other(holder)}": [0.0, 0.0],
    }
    tips = {holder: lifted, other(holder): (0.3, 0.6, 0.4)}
    for primary in ARMS:
        roles = {**dual.roles, "primary": primary}
        view = view_from_signals(signals, dual, roles, scene(), tips=tips)
        for hand in ("primary", "left", "right"):
            expected = roles[hand] == holder
            holding = Condition("holding", {"object": "cube", "hand": hand})
            closed = Condition("gripper_closed", {"hand": hand})
            assert evaluate(holding, view) is expected, (primary, hand)
            assert evaluate(closed, view) is expected, (primary, hand)


# --------------------------------------------------------------------------- episodes


def _with_primary(loaded: Loaded, arm: str) -> Loaded:
    emb = dataclasses.replace(loaded.embodiment, roles={**loaded.embodiment.roles,
                                                        "primary": arm})
    return dataclasses.replace(loaded, embodiment=emb, compiled=compile_task(loaded.task, emb))


@pytest.mark.slow
@pytest.mark.parametrize("primary", ARMS)
def test_pick_and_place_on_either_arm_while_the_other_stays_home(tmp_path, primary: str) -> None:
    from forethought.architecture.trace import read_trace

    loaded = _with_primary(load_all("pick_and_place", "dual_panda", "nominal"), primary)
    idle = other(primary)
    home = np.asarray(loaded.embodiment.arm(idle).home)
    trace = tmp_path / "t.jsonl"
    seen = {"periods": 0, "touching": 0, "idle_q": 0.0}
    with local_robot(loaded, seed=0) as (_bus, robot, timed):
        world = timed.inner  # the simulated real world, in this process
        left, right = (world.arm_handles(a).body for a in ARMS)
        step = robot.step

        def watched(command: RobotCommand | None, n: int = 1) -> RobotState:
            s = step(command, n)
            seen["periods"] += n
            seen["touching"] += len(world.client.getContactPoints(bodyA=left, bodyB=right))
            seen["idle_q"] = max(seen["idle_q"], float(np.max(np.abs(s.arms[idle].q - home))))
            return s

        robot.step = watched  # type: ignore[method-assign]
        result = run_episode(loaded, robot, seed=0, trace_path=trace)
        cube = np.asarray(world.object_pose("cube").position)
        final_idle = world.read_state().arms[idle].q
    assert result.success and result.fault is None, result
    assert result.surprises == [], [s.as_dict() for s in result.surprises]
    assert np.linalg.norm(cube[:2] - np.asarray(GOAL[:2])) < 0.03 and abs(cube[2] - 0.025) < 3e-3
    assert seen["periods"] > 300 and seen["touching"] == 0  # the arms never touched
    assert seen["idle_q"] < 1e-3 and np.max(np.abs(final_idle - home)) < 1e-3
    entered = [e for e in read_trace(trace).events if e["event"] == "state_enter" and "arm" in e]
    assert entered and {e["arm"] for e in entered} == {primary}
