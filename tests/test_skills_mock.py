"""The six shipped skills against MockRobot: the contract, every outcome, the commands they send."""

from __future__ import annotations

import numpy as np
import pytest
from skills_support import panda, pick_place_scene

from forethought.architecture.interfaces import REQUIRED, RobotCommand, RobotState
from forethought.architecture.interfaces.geometry import max_joint_steps
from forethought.architecture.interfaces.mock_robot import MockRobot
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.skills import registry
from forethought.skills.base import SkillContext, run_skill
from forethought.skills.kinematics import kinematics_for
from forethought.skills.planning import clearance_bounds

G = 9.81

# The contract of the shipped skills, the one test-side copy (the task-format tests use the
# registry): name -> (outcomes, needs, params, signals), params as
# name -> (type, unit, default, minimum), signals as name -> (kind, unit). Traces record
# these signals and the world model compares them by kind: a change here changes both.
CONTRACT = {
    "reach": (("success", "failure", "contact"), {"arms>=1"}, {
        "target": ("target", "", REQUIRED, None), "offset": ("vec3", "m", (0.0, 0.0, 0.0), None),
        "yaw": ("float", "rad", 0.0, None), "grasp": ("str", "", "auto", None),
        "duration": ("float", "s", 2.0, 0.1),
        "guarded": ("bool", "", False, None), "contact_force": ("float", "N", 8.0, None),
        "tolerance": ("float", "m", 0.01, None), "hand": ("hand", "", "primary", None)}, {
        "tip_error": ("tip", "m"), "planned_duration": ("duration", "s"),
        "lengthened": ("recorded", ""), "bounce": ("recorded", "")}),
    "haptic_grasp": (("success", "failure"), {"arms>=1", "gripper:parallel", "tactile"}, {
        "object": ("object", "", REQUIRED, None), "force": ("float", "N", 20.0, 0.0),
        "speed": ("float", "m/s", 0.05, None), "contact_force": ("float", "N", 1.0, None),
        "grasp": ("str", "", "auto", None),
        "safety": ("float", "", 2.0, 1.0), "carry_acceleration": ("float", "m/s^2", 3.0, 0.0),
        "hand": ("hand", "", "primary", None)}, {
        "grasp_width": ("width", "m"), "grip_force": ("tactile", "N"),
        "squeeze": ("recorded", "N"), "squeeze_needed": ("recorded", "N"),
        "centring": ("recorded", "m"), "yield": ("recorded", "m")}),
    "lift": (("success", "failure"), {"arms>=1"}, {
        "object": ("object", "", REQUIRED, None), "height": ("float", "m", 0.15, None),
        "duration": ("float", "s", 1.5, None), "hand": ("hand", "", "primary", None)}, {
        "tip_error": ("tip", "m"), "load": ("load", "N")}),
    "place": (("success", "failure"), {"arms>=1", "wrist_wrench"}, {
        "target": ("target", "", REQUIRED, None), "object": ("object", "", REQUIRED, None),
        "clearance": ("float", "m", 0.05, None), "speed": ("float", "m/s", 0.04, None),
        "contact_force": ("float", "N", 3.0, None), "keep_orientation": ("bool", "", False, None),
        "hand": ("hand", "", "primary", None)}, {
        "touchdown_height": ("recorded", "m"), "touchdown_force": ("recorded", "N")}),
    "release": (("success", "failure"), {"gripper:parallel"}, {
        "width": ("float", "m", 0.08, None), "speed": ("float", "m/s", 0.1, None),
        "object": ("str", "", "", None), "settle_speed": ("float", "m/s", 0.01, 0.0),
        "settle_time": ("float", "s", 2.0, 0.0), "roll_tolerance": ("float", "m", 0.02, 0.0),
        "hand": ("hand", "", "primary", None)}, {
        "final_width": ("recorded", "m"), "rest_position": ("position", "m"),
        "roll": ("recorded", "m")}),
    "retreat": (("success", "failure"), {"arms>=1"}, {
        "distance": ("float", "m", 0.12, None), "duration": ("float", "s", 1.5, None),
        "hand": ("hand", "", "primary", None)}, {"tip_error": ("tip", "m")}),
}


@pytest.fixture(scope="module")
def emb():
    return panda()


@pytest.fixture(scope="module")
def kin(emb):
    return kinematics_for(emb)


@pytest.fixture(scope="module")
def world():
    return SceneWorld(pick_place_scene())


def make(emb, kin, world, name, **params):
    ctx = SkillContext(arm="arm", embodiment=emb, world=world, kinematics=kin,
                       rng=np.random.default_rng(0), path=f"test/{name}")
    return registry.get(name)(params, ctx)


def tip(kin, q):
    return kin["arm"].fk(np.asarray(q))[0]


def grasp_pose(emb, kin, world, robot):
    """Drive the mock to the grasp pose at the cube (reach above, then descend)."""
    assert run_skill(make(emb, kin, world, "reach", target="cube", offset=(0, 0, 0.1)),
                     robot).outcome == "success"
    assert run_skill(make(emb, kin, world, "reach", target="cube", duration=1.0),
                     robot).outcome == "success"


def arm_steps(emb, robot):
    """Per-period joint changes of every arm command the mock received, (m, 7) rad."""
    qs = [np.array(emb.arm("arm").home)]
    for c in robot.commands:
        if c is not None and "arm" in c.arms:
            qs.append(np.asarray(c.arms["arm"].q))
    return np.abs(np.diff(np.array(qs), axis=0))


def assert_within_rate_limits(emb, robot):
    arm, ctl = emb.arm("arm"), emb.controller
    limit = np.array(max_joint_steps(arm, ctl))
    steps = arm_steps(emb, robot)
    assert steps.size and np.all(steps <= limit + 1e-9), f"max step {steps.max(axis=0)}"
    for c in robot.commands:
        if c is not None and "arm" in c.arms and c.arms["arm"].dq is not None:
            assert np.all(np.abs(c.arms["arm"].dq)
                          <= ctl.rate_margin * np.array(arm.velocity_limits))


# --------------------------------------------------------------------------- the contract


def test_registry_specs_match_the_contract():
    specs = registry.specs()
    assert set(CONTRACT) <= set(specs)
    for name, (outcomes, needs, params, signals) in CONTRACT.items():
        s = specs[name]
        assert s.outcomes == outcomes, name
        assert s.needs == frozenset(needs), name
        assert {g.name: (g.kind, g.unit) for g in s.signals} == signals, name
        assert [p.name for p in s.params] == list(params), name
        for p in s.params:
            ptype, unit, default, minimum = params[p.name]
            assert (p.type, p.unit) == (ptype, unit), (name, p.name)
            assert p.required == (default is REQUIRED), (name, p.name)
            if default is not REQUIRED:
                assert p.default == default, (name, p.name)
            if minimum is not None:
                assert p.minimum == minimum, (name, p.name)
        assert s.timeout > 0


def test_unknown_skill_lists_the_known_ones():
    with pytest.raises(KeyError, match="did you mean 'reach'"):
        registry.get("reech")


# --------------------------------------------------------------------------- reach


def test_reach_success_moves_the_tip_top_down_within_rate_limits(emb, kin, world):
    robot = MockRobot(emb)
    res = run_skill(make(emb, kin, world, "reach", target="cube", offset=(0, 0, 0.1)), robot)
    assert res.outcome == "success", res.message
    q = robot.read_state().arms["arm"].q
    p, r = kin["arm"].fk(q)
    np.testing.assert_allclose(p, [0.1, 0.0, 0.125], atol=0.01)
    assert r[2, 2] < -0.999, "the tip z axis points down"
    assert res.duration == pytest.approx(2.0, abs=0.1)
    assert_within_rate_limits(emb, robot)
    assert all(not c.grippers for c in robot.commands if c is not None), "no gripper command"


def test_reach_lengthens_a_too_fast_movement_and_says_so(emb, kin, world):
    robot = MockRobot(emb)
    res = run_skill(make(emb, kin, world, "reach", target="goal", offset=(0, 0, 0.05),
                         duration=0.1), robot)
    assert res.outcome == "success", res.message
    assert "lengthened" in res.message
    assert res.signals["lengthened"] == 1.0 and res.signals["planned_duration"] > 0.1
    assert_within_rate_limits(emb, robot)


def test_reach_adds_a_bounce_to_clear_the_table(emb, kin, world):
    k = kin["arm"]
    robot = MockRobot(emb)
    # Start low at one side of the table ... (points given from the goal marker: a marker
    # target is reached top-down at its own yaw, whatever grasp an object would get)
    assert run_skill(make(emb, kin, world, "reach", target="goal", offset=(0.15, -0.55, 0.03)),
                     robot).outcome == "success"
    q0 = robot.read_state().arms["arm"].q
    start = len(robot.commands)
    # ... and reach low at the other: the direct joint path would sweep through the table.
    res = run_skill(make(emb, kin, world, "reach", target="goal", offset=(-0.2, 0.1, 0.03),
                         yaw=1.0),
                    robot)
    assert res.outcome == "success", res.message
    assert res.signals["bounce"] == 1.0 and "bounce" in res.message
    qf = robot.read_state().arms["arm"].q
    bounds = clearance_bounds(k, q0, qf, 0.0, 0.02)
    lowest = min(np.min(k.clearance_points(c.arms["arm"].q)[:, 2] - bounds)
                 for c in robot.commands[start:] if c is not None)
    assert lowest > -2e-3


def test_reach_guarded_stops_on_contact(emb, kin, world):
    def load(t, q):  # something pushes up on the hand from 0.5 s on
        return (0.0, 0.0, 12.0) if t > 0.5 else (0.0, 0.0, -9.9)

    robot = MockRobot(emb, wrist_load_fn=load)
    res = run_skill(make(emb, kin, world, "reach", target="cube", guarded=True), robot)
    assert res.outcome == "contact"
    assert "wrist force changed by 21.9 N" in res.message
    assert 0.5 < res.duration < 0.6
    # Unguarded, the same load does not stop it.
    robot = MockRobot(emb, wrist_load_fn=load)
    assert run_skill(make(emb, kin, world, "reach", target="cube"), robot).outcome == "success"


def test_reach_failures_say_why(emb, kin, world):
    res = run_skill(make(emb, kin, world, "reach", target="cube", offset=(1.5, 0, 0)),
                    MockRobot(emb))
    assert res.outcome == "failure" and "unreachable: no posture reaches any of the 6 grasps " \
        "that fit 'cube'" in res.message
    res = run_skill(make(emb, kin, world, "reach", target="goal", offset=(1.5, 0, 0)),
                    MockRobot(emb))
    assert res.outcome == "failure" and "no final posture" in res.message
    res = run_skill(make(emb, kin, world, "reach", target="cub"), MockRobot(emb))
    assert res.outcome == "failure" and "did you mean 'cube'" in res.message


def test_timeout_halts_holding_the_posture(emb, kin, world):
    robot = MockRobot(emb)
    res = run_skill(make(emb, kin, world, "reach", target="cube"), robot, timeout=0.5)
    assert res.outcome == "failure" and res.signals["timed_out"] == 1.0
    last = robot.commands[-1]
    assert isinstance(last, RobotCommand)
    np.testing.assert_allclose(last.arms["arm"].dq, 0.0)
    np.testing.assert_allclose(last.arms["arm"].q, robot.commands[-2].arms["arm"].q)


# --------------------------------------------------------------------------- haptic_grasp


def test_haptic_grasp_closes_until_contact_then_grips(emb, kin, world):
    robot = MockRobot(emb, object_width=0.05)
    res = run_skill(make(emb, kin, world, "haptic_grasp", object="cube"), robot)
    assert res.outcome == "success", res.message
    assert res.signals["grasp_width"] == pytest.approx(0.05, abs=1e-6)
    assert res.signals["grip_force"] == pytest.approx(20.0)
    forces = [c.grippers["arm"].force for c in robot.commands if c is not None]
    assert forces[0] == pytest.approx(5.0) and forces[-1] == pytest.approx(20.0)
    g = emb.gripper_of("arm")
    for c in robot.commands:
        gc = c.grippers["arm"]
        assert g.min_width <= gc.width <= g.max_width and 0 < gc.force <= g.max_force
        assert 0 < gc.speed <= g.max_speed
    # Closing from 8 cm to 5 cm at 5 cm/s, then 0.3 s of grip.
    assert res.duration == pytest.approx(0.6 + 0.3, abs=0.05)


def test_haptic_grasp_fails_when_closing_on_nothing(emb, kin, world):
    robot = MockRobot(emb, object_width=None)
    res = run_skill(make(emb, kin, world, "haptic_grasp", object="cube"), robot)
    assert res.outcome == "failure"
    assert "closed on nothing" in res.message
    assert "grasp_width" not in res.signals


# --------------------------------------------------------------------------- lift


def _weight_when_raised(kin, z_rest, mass):
    hand = kin["arm"].wrist_mass * G

    def load(t, q):
        raised = tip(kin, q["arm"])[2] > z_rest + 0.01
        return (0.0, 0.0, -hand - (mass * G if raised else 0.0))
    return load


def test_lift_rises_straight_and_measures_the_load(emb, kin, world):
    robot = MockRobot(emb, object_width=0.05)
    grasp_pose(emb, kin, world, robot)
    z_rest = tip(kin, robot.read_state().arms["arm"].q)[2]
    robot.wrist_load_fn = _weight_when_raised(kin, z_rest, 0.1)
    assert run_skill(make(emb, kin, world, "haptic_grasp", object="cube"),
                     robot).outcome == "success"
    start = len(robot.commands)
    res = run_skill(make(emb, kin, world, "lift", object="cube"), robot)
    assert res.outcome == "success", res.message
    assert res.signals["load"] == pytest.approx(0.1 * G, abs=1e-6)
    tips = np.array([tip(kin, c.arms["arm"].q) for c in robot.commands[start:]])
    np.testing.assert_allclose(tips[:, :2], np.tile([0.1, 0.0], (len(tips), 1)), atol=1e-3)
    assert tips[-1, 2] == pytest.approx(z_rest + 0.15, abs=1e-3)
    assert np.all(np.diff(tips[:, 2]) > -1e-4), "the tip only rises"
    assert_within_rate_limits(emb, robot)


def test_lift_fails_when_the_object_slips(emb, kin, world):
    robot = MockRobot(emb, object_width=0.05)
    grasp_pose(emb, kin, world, robot)
    assert run_skill(make(emb, kin, world, "haptic_grasp", object="cube"),
                     robot).outcome == "success"

    def drop(state: RobotState, command) -> None:
        if state.time > robot_t0 + 0.6:
            robot.object_width = None  # the object falls out of the fingers

    robot_t0 = robot.read_state().time
    res = run_skill(make(emb, kin, world, "lift", object="cube"), robot, on_step=drop)
    assert res.outcome == "failure"
    assert "slip: the object slipped out of the grip" in res.message, res.message
    assert "tactile [0.0, 0.0] N" in res.message


# --------------------------------------------------------------------------- place


def _table_below(kin, z_contact):
    def load(t, q):
        z = tip(kin, q["arm"])[2]
        return (0.0, 0.0, -10.9 + (5.0 if z < z_contact else 0.0))
    return load


def test_place_lowers_until_the_table_takes_the_load(emb, kin, world):
    robot = MockRobot(emb, object_width=0.05)
    assert run_skill(make(emb, kin, world, "reach", target="goal", offset=(0, 0, 0.2)),
                     robot).outcome == "success"
    # The cube's belief sits at the table; the tip is far above it: grasped at its centre.
    robot.wrist_load_fn = _table_below(kin, 0.026)
    res = run_skill(make(emb, kin, world, "place", target="goal", object="cube"), robot)
    assert res.outcome == "success", res.message
    # Resting tip height: marker z + half the cube (2.5 cm); contact felt within 3 periods.
    assert res.signals["touchdown_height"] == pytest.approx(0.025, abs=0.003)
    assert res.signals["touchdown_force"] > 3.0
    p = tip(kin, robot.read_state().arms["arm"].q)
    np.testing.assert_allclose(p[:2], [0.1, 0.25], atol=1e-3)
    # After touchdown the arm rose until it stopped pressing (the load vanished again).
    assert 0.026 <= p[2] < 0.026 + 0.005
    assert_within_rate_limits(emb, robot)


def test_place_fails_when_no_touchdown_is_felt(emb, kin, world):
    robot = MockRobot(emb, object_width=0.05)
    assert run_skill(make(emb, kin, world, "reach", target="goal", offset=(0, 0, 0.2)),
                     robot).outcome == "success"
    res = run_skill(make(emb, kin, world, "place", target="goal", object="cube"), robot)
    assert res.outcome == "failure"
    assert "no touchdown felt" in res.message
    assert tip(kin, robot.read_state().arms["arm"].q)[2] > 0.025 - 0.02 - 0.005


# --------------------------------------------------------------------------- release, retreat


def test_release_opens_and_lets_go(emb, kin, world):
    robot = MockRobot(emb, object_width=0.05)
    assert run_skill(make(emb, kin, world, "haptic_grasp", object="cube"),
                     robot).outcome == "success"
    res = run_skill(make(emb, kin, world, "release"), robot)
    assert res.outcome == "success", res.message
    assert res.signals["final_width"] >= 0.075
    assert robot.commands[-1].grippers["arm"].force == emb.gripper_of("arm").max_force


def test_release_fails_when_the_fingers_stay_in_contact(emb, kin, world):
    robot = MockRobot(emb, object_width=0.05)
    assert run_skill(make(emb, kin, world, "haptic_grasp", object="cube"),
                     robot).outcome == "success"
    robot.object_width = 0.09  # something wider than the opening stays between the fingers
    res = run_skill(make(emb, kin, world, "release"), robot)
    assert res.outcome == "failure" and "still touching" in res.message


def test_release_names_an_unknown_object(emb, kin, world):
    robot = MockRobot(emb, object_width=0.05)
    res = run_skill(make(emb, kin, world, "release", object="cub"), robot)
    assert res.outcome == "failure"
    assert "unknown object 'cub'" in res.message and "did you mean 'cube'" in res.message
    assert robot.commands == []  # nothing was opened


def test_retreat_moves_straight_up(emb, kin, world):
    robot = MockRobot(emb)
    assert run_skill(make(emb, kin, world, "reach", target="cube"), robot).outcome == "success"
    p0 = tip(kin, robot.read_state().arms["arm"].q)
    res = run_skill(make(emb, kin, world, "retreat"), robot)
    assert res.outcome == "success", res.message
    p1 = tip(kin, robot.read_state().arms["arm"].q)
    np.testing.assert_allclose(p1, p0 + np.array([0, 0, 0.12]), atol=1e-3)


def test_retreat_fails_beyond_the_workspace(emb, kin, world):
    robot = MockRobot(emb)
    res = run_skill(make(emb, kin, world, "retreat", distance=1.5), robot)
    assert res.outcome == "failure" and "from its goal" in res.message


# --------------------------------------------------------------------------- coverage of outcomes

REACHED = {
    ("reach", "success"): test_reach_success_moves_the_tip_top_down_within_rate_limits,
    ("reach", "contact"): test_reach_guarded_stops_on_contact,
    ("reach", "failure"): test_reach_failures_say_why,
    ("haptic_grasp", "success"): test_haptic_grasp_closes_until_contact_then_grips,
    ("haptic_grasp", "failure"): test_haptic_grasp_fails_when_closing_on_nothing,
    ("lift", "success"): test_lift_rises_straight_and_measures_the_load,
    ("lift", "failure"): test_lift_fails_when_the_object_slips,
    ("place", "success"): test_place_lowers_until_the_table_takes_the_load,
    ("place", "failure"): test_place_fails_when_no_touchdown_is_felt,
    ("release", "success"): test_release_opens_and_lets_go,
    ("release", "failure"): test_release_fails_when_the_fingers_stay_in_contact,
    ("retreat", "success"): test_retreat_moves_straight_up,
    ("retreat", "failure"): test_retreat_fails_beyond_the_workspace,
}


def test_every_declared_outcome_has_a_test_that_reaches_it():
    declared = {(n, o) for n, s in registry.specs().items() if n in CONTRACT for o in s.outcomes}
    assert declared == set(REACHED)
