"""The KUKA iiwa 7 with a Schunk WSG-50 (architecture/embodiments/iiwa_wsg50.*): config only.

The robot is a TOML file and a model file; nothing in the code knows it. Here:
its config loads with the model file's limits; the skills' pinocchio kinematics
agree with PyBullet on the combined model; the gripper's width convention and
tip frame follow the skills' top-down convention; a scripted grasp holds a cube
through a lift and a carry; an off-centre grasp of a heavy cube slides it
between the pads instead of tipping it; and the shipped pick_and_place runs on
it end to end (slow).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet
import pytest
from _panda_spec import cube, periods
from lxml import etree
from pybullet_utils.bullet_client import BulletClient
from skills_support import random_q

from forethought.architecture.cli import main
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    ArmCommand,
    EmbodimentSpec,
    GripperCommand,
    MarkerSpec,
    Pose,
    RobotCommand,
    RobotState,
    SceneSpec,
)
from forethought.architecture.interfaces.geometry import max_joint_steps
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.architecture.trace import read_trace
from forethought.simulator.physics import PhysicsWorld
from forethought.skills import registry
from forethought.skills.base import SkillContext, run_skill
from forethought.skills.kinematics import ArmKinematics, kinematics_for, quat_to_matrix
from forethought.skills.motion import minimum_jerk_shape
from forethought.skills.posture import grasp_rotation, solver_for

URDF = Path(__file__).parents[1] / "architecture" / "embodiments" / "iiwa_wsg50.urdf"
G = 9.81
#: The pick_and_place scene's cube and goal (statemachines/pick_and_place.xml).
CUBE_XY = (0.1, 0.0)
GOAL = (0.1, 0.25, 0.0)


@pytest.fixture(scope="module")
def emb() -> EmbodimentSpec:
    return load_embodiment("iiwa_wsg50")


@pytest.fixture(scope="module")
def kin(emb: EmbodimentSpec) -> ArmKinematics:
    return kinematics_for(emb)["arm"]


def urdf_joints() -> dict[str, dict[str, str]]:
    """Joint name -> its <limit> attributes (and 'type'), read straight from the model file."""
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    root = etree.parse(str(URDF), parser).getroot()
    out = {}
    for j in root.iter("joint"):
        limit = j.find("limit")
        out[j.get("name")] = {"type": j.get("type"), **(dict(limit.attrib) if limit is not None
                                                       else {})}
    return out


# --------------------------------------------------------------------------- the config


def test_config_takes_position_limits_from_the_model_file(emb):
    joints = urdf_joints()
    arm = emb.arm("arm")
    assert len(arm.joints) == 7
    for i, name in enumerate(arm.joints):
        assert joints[name]["type"] == "revolute"
        assert arm.lower[i] == float(joints[name]["lower"])
        assert arm.upper[i] == float(joints[name]["upper"])
        # The config narrows velocity and effort to the data sheet, never widens them.
        assert 0.0 < arm.velocity_limits[i] <= float(joints[name]["velocity"])
        assert 0.0 < arm.effort_limits[i] <= float(joints[name]["effort"])
    assert arm.velocity_limits[0] < float(joints[arm.joints[0]]["velocity"]), "narrowed"
    assert joints[arm.wrist_joint]["type"] == "fixed"
    assert all(lo < h < up for lo, h, up in zip(arm.lower, arm.home, arm.upper, strict=True))


def test_gripper_stroke_matches_the_finger_joints(emb):
    joints = urdf_joints()
    g = emb.gripper_of("arm")
    fingers = [joints[j] for j in g.joints]
    assert [f["type"] for f in fingers] == ["prismatic", "prismatic"]
    assert [float(f["lower"]) for f in fingers] == [0.0, 0.0]
    # Width = sum of the finger joints (simulator/sensors.py): 2 x 55 mm = the WSG-50's 110 mm.
    assert g.max_width == pytest.approx(sum(float(f["upper"]) for f in fingers))
    assert g.max_force <= min(float(f["effort"]) for f in fingers)
    assert set(g.tactile_links) == set(g.finger_links)
    # The same skills compile for it as for the Panda.
    assert emb.capabilities == load_embodiment("panda").capabilities


def test_home_holds_the_hand_above_the_table_pointing_down(emb, kin):
    p, r = kin.fk(np.array(emb.arm("arm").home))
    assert p[2] > 0.3
    np.testing.assert_allclose(r[:, 2], [0.0, 0.0, -1.0], atol=0.02)
    # The finger links (clearance points of the planner) are above the tip, well clear too.
    assert kin.clearance_points(np.array(emb.arm("arm").home))[:, 2].min() > 0.3


def test_wrist_sensor_carries_the_whole_gripper(kin):
    # Housing 1.0 kg + two 0.1 kg fingers (the WSG-50's 1.2 kg); the tip frame is massless.
    assert kin.wrist_mass == pytest.approx(1.2)


# --------------------------------------------------------------------------- kinematics


@pytest.fixture(scope="module")
def bullet(emb):
    """The combined model alone in a PyBullet DIRECT world at its base pose."""
    client = BulletClient(connection_mode=pybullet.DIRECT)
    base = emb.models[0].base_pose
    body = client.loadURDF(emb.models[0].urdf, base.position, base.orientation,
                           useFixedBase=True)
    joints, links = {}, {}
    for j in range(client.getNumJoints(body)):
        info = client.getJointInfo(body, j)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    yield client, body, joints, links
    client.disconnect()


def _bullet_pose(bullet, joint_values, link):
    client, body, joints, links = bullet
    for name, v in joint_values.items():
        client.resetJointState(body, joints[name], float(v))
    s = client.getLinkState(body, links[link], computeForwardKinematics=True)
    return np.array(s[4]), quat_to_matrix(s[5])


def test_pinocchio_fk_matches_pybullet_for_random_postures(emb, kin, bullet):
    rng = np.random.default_rng(11)
    arm = emb.arm("arm")
    g = emb.gripper_of("arm")
    for _ in range(25):
        q = random_q(emb, rng)
        values = dict(zip(arm.joints, q, strict=True)) | dict.fromkeys(g.joints, 0.0)
        p, r = kin.fk(q)
        pb, rb = _bullet_pose(bullet, values, arm.tip_frame)
        np.testing.assert_allclose(p, pb, atol=1e-6)
        np.testing.assert_allclose(r, rb, atol=1e-6)
        for frame in ("wsg50_base", *g.finger_links):
            np.testing.assert_allclose(kin.frame_positions(q, [frame])[0],
                                       _bullet_pose(bullet, values, frame)[0], atol=1e-6)


def test_fingers_open_symmetrically_along_the_tip_y_axis(emb, kin, bullet):
    """The finger frames (the pads' inner faces) part by the width, along the tip frame's y.

    That the pads' faces are at those frames, the grasp tests below show: the
    fingers stop on a 5 cm cube at a width of 5 cm.
    """
    arm, g = emb.arm("arm"), emb.gripper_of("arm")
    q = np.array(arm.home)
    _, r_tip = kin.fk(q)
    for width in (0.02, 0.05, 0.11):
        values = dict(zip(arm.joints, q, strict=True)) | dict.fromkeys(g.joints, width / 2)
        tip, _ = _bullet_pose(bullet, values, arm.tip_frame)
        left, right = (_bullet_pose(bullet, values, f)[0] for f in g.finger_links)
        np.testing.assert_allclose(left - right, width * r_tip[:, 1], atol=1e-6)
        np.testing.assert_allclose(0.5 * (left + right) - tip, -0.055 * r_tip[:, 2], atol=1e-6)


def test_top_down_grasp_postures_exist_over_the_workspace(kin, emb):
    """Pa (seed 000 eq. 6-10) reaches the task's cube and goal poses from home, both yaws."""
    solver = solver_for(kin)
    home = np.array(emb.arm("arm").home)
    for x, y, z in ((*CUBE_XY, 0.025), (*CUBE_XY, 0.145), (GOAL[0], GOAL[1], 0.225)):
        for yaw in (0.0, math.pi / 2):
            res = solver.final_posture(home, np.array([x, y, z]), grasp_rotation(yaw))
            assert res.success, res.message
            assert np.all(res.q >= kin.lower) and np.all(res.q <= kin.upper)


# --------------------------------------------------------------------------- grasping


def move_tip(world: PhysicsWorld, kin: ArmKinematics, target, duration: float,
             each=None) -> RobotState:
    """Straight minimum-jerk tip line to ``target`` keeping the orientation (test scripting).

    One damped-least-squares solve per control period from the last target,
    the step clipped to 90 % of the arbitrator's rate limit; ``each()`` after
    every period.
    """
    spec = world.embodiment
    limit = 0.9 * np.array(max_joint_steps(spec.arms[0], spec.controller))
    q = world.arbitrator.targets["arm"].q.copy()
    p0, r0 = kin.fk(q)
    goal = np.asarray(target, dtype=float)
    n = periods(duration, world.control_dt)
    s, _, _ = minimum_jerk_shape(np.arange(1, n + 1) / n)
    state = world.read_state()
    for sk in np.ravel(s):
        ik = kin.ik_dls(q, p0 + float(sk) * (goal - p0), r0, max_iterations=10)
        q = q + np.clip(ik.q - q, -limit, limit)
        state = world.step(RobotCommand(arms={"arm": ArmCommand(q)}))
        if each is not None:
            each()
    return state


def in_hand(w: PhysicsWorld) -> np.ndarray:
    """The cube's position in the tip frame, m (3,)."""
    tip = w.tip_pose("arm")
    r = quat_to_matrix(tip.orientation)
    return r.T @ (np.array(w.object_pose("cube").position) - np.array(tip.position))


def test_scripted_grasp_lift_and_carry_holds_without_slip(emb, kin):
    mass = 0.5
    x, y = CUBE_XY
    scene = SceneSpec(objects=(cube(x=x, y=y, size=0.05, mass=mass, friction=1.0),))
    with PhysicsWorld(emb, scene) as w:
        home = np.array(emb.arm("arm").home)
        above = kin.ik_dls(home, np.array([x, y, 0.12]), grasp_rotation(math.pi),
                           max_iterations=200)
        assert above.converged
        w.set_arm_joints("arm", above.q)
        z0 = w.object_pose("cube").position[2]
        move_tip(w, kin, (x, y, 0.025), 1.0)
        before = w.step(None, periods(0.3, w.control_dt))
        assert before.grippers["arm"].tactile == (0.0, 0.0)  # around the cube, not touching
        closed = w.step(RobotCommand(grippers={"arm": GripperCommand(0.0, 0.05, 20.0)}),
                        periods(1.5, w.control_dt))
        g = closed.grippers["arm"]
        assert g.width == pytest.approx(0.05, abs=1e-3)  # the pads' faces meet the cube's
        assert min(g.tactile) > 10.0
        assert w.held_objects("arm") == {"cube"}
        rel0 = in_hand(w)
        assert np.linalg.norm(rel0[:2]) < 0.005  # between the pads, centred

        slips: list[float] = []

        def record_slip() -> None:
            slips.append(float(np.linalg.norm(in_hand(w) - rel0)))

        move_tip(w, kin, (x, y, 0.175), 1.5, each=record_slip)
        move_tip(w, kin, (x, y + 0.2, 0.175), 1.5, each=record_slip)
        held = w.step(None, periods(0.5, w.control_dt))
        assert w.object_pose("cube").position[2] - z0 > 0.1
        assert len(slips) == 2 * periods(1.5, w.control_dt)
        assert max(slips) < 0.01
        assert w.contacts("cube") == {"arm.finger"}
        # The wrist F/T sensor feels the held weight.
        df = held.arms["arm"].wrist_wrench[:3] - before.arms["arm"].wrist_wrench[:3]
        assert df[2] == pytest.approx(-mass * G, abs=0.3)
        assert np.linalg.norm(df[:2]) < 0.3


@pytest.mark.parametrize("dy", [-0.004, 0.004])
def test_off_centre_heavy_cube_slides_between_the_pads(emb, dy):
    """One finger meets a 0.5 kg cube first: it must slide the cube, not tip it (pad height).

    The hand misses the cube's centre by 4 mm, as a noisy first look may
    make it in the heavy_object scenario; haptic_grasp closes with 5 N.
    """
    scene = SceneSpec(objects=(cube(x=CUBE_XY[0], y=CUBE_XY[1], size=0.05, mass=0.5,
                                    friction=1.0),),
                      markers=(MarkerSpec("goal", Pose(GOAL)),))
    world = SceneWorld(scene, position_std=0.001)
    with PhysicsWorld(emb, scene) as w:
        def run(name: str, **params):
            ctx = SkillContext(arm="arm", embodiment=emb, world=world,
                               kinematics=kinematics_for(emb), rng=np.random.default_rng(0),
                               path=f"test/{name}")
            return run_skill(registry.get(name)(params, ctx), w)

        for name, params in (("reach", {"target": "cube", "offset": (0.0, dy, 0.12)}),
                             ("reach", {"target": "cube", "offset": (0.0, dy, 0.0)}),
                             ("haptic_grasp", {"object": "cube"}),
                             ("lift", {"object": "cube"})):
            res = run(name, **params)
            assert res.outcome == "success", f"{name}: {res.message}"
        o = w.object_pose("cube").orientation
        tilt = 2.0 * math.asin(min(1.0, math.hypot(o[0], o[1])))
        assert tilt < math.radians(2.0)
        assert res.signals["load"] == pytest.approx(0.5 * G, abs=0.2)


# --------------------------------------------------------------------------- end to end


def _outcomes(trace: Path) -> list[dict]:
    return [e for e in read_trace(trace).events if e["event"] == "outcome" and not e["skipped"]]


@pytest.mark.slow
def test_pick_and_place_runs_on_the_iiwa_without_surprises(tmp_path, capsys):
    trace = tmp_path / "t.jsonl"
    code = main(["run", "pick_and_place", "--embodiment", "iiwa_wsg50", "--trace", str(trace),
                 "--quiet"])
    assert code == 0, capsys.readouterr().out
    events = read_trace(trace).events
    assert events[0]["embodiment"] == "iiwa_wsg50"
    assert [e for e in events if e["event"] == "surprise"] == []
    assert events[-1]["success"] is True
    # What was perceived at the end: the cube rests on the goal marker, flat on the table.
    outcomes = _outcomes(trace)
    first = np.array(outcomes[0]["signals"]["object_position:cube"])
    last = np.array(outcomes[-1]["signals"]["object_position:cube"])
    assert np.linalg.norm(last[:2] - np.array(GOAL[:2])) < 0.03
    assert last[2] == pytest.approx(0.025, abs=0.01)
    assert np.linalg.norm(last[:2] - first[:2]) > 0.2
    assert outcomes[-1]["signals"]["tactile:arm"] == pytest.approx([0.0, 0.0], abs=0.5)


@pytest.mark.slow
@pytest.mark.parametrize(("scenario", "channel"), [
    ("heavy_object", "skill:load"),
    ("displaced_object", "object_position:cube"),
])
def test_perturbed_scenarios_surprise_on_the_iiwa_too(tmp_path, scenario, channel):
    trace = tmp_path / "t.jsonl"
    code = main(["run", "pick_and_place", "--embodiment", "iiwa_wsg50", "--scenario", scenario,
                 "--trace", str(trace), "--quiet"])
    events = read_trace(trace).events
    surprises = [e for e in events if e["event"] == "surprise"]
    assert any(s["channel"] == channel and s["level"] == 1 for s in surprises), surprises
    assert code == 0 and events[-1]["success"] is True
