"""PhysicsWorld: construction, sensors, determinism, snapshots, contacts, pushes, reality."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest
from _panda_spec import HOME, basic_scene, cube, move_tip, panda_spec, periods, teleport_tip

from forethought.architecture.interfaces import (
    ArmCommand,
    GripperCommand,
    ObjectPerturbation,
    Pose,
    Push,
    RobotCommand,
    RobotInterface,
    RobotState,
    Scenario,
    SceneSpec,
    SensorNoise,
)
from forethought.architecture.interfaces.errors import EmbodimentError, InputError
from forethought.architecture.interfaces.geometry import max_joint_steps
from forethought.simulator.physics import PhysicsWorld
from forethought.simulator.reality import apply_scenario, build_reality

SPEC = panda_spec()
G = 9.81


@pytest.fixture
def world() -> Iterator[PhysicsWorld]:
    w = PhysicsWorld(SPEC, basic_scene())
    yield w
    w.close()


def grasp_scene(mass: float = 0.5) -> SceneSpec:
    return SceneSpec(objects=(cube(x=0.1, mass=mass),))


def close_on_cube(w: PhysicsWorld, force: float = 20.0, duration: float = 0.75) -> RobotState:
    """Teleport the open hand around the cube at (0.1, 0) and close it for ``duration`` s."""
    teleport_tip(w, (0.1, 0.0, 0.02))
    w.step(None, periods(0.08))
    return w.step(
        RobotCommand(grippers={"arm": GripperCommand(0.0, 0.1, force)}), periods(duration)
    )


def fingerprint(w: PhysicsWorld, s: RobotState) -> tuple[object, ...]:
    """Everything that must repeat bit for bit."""
    a, g = s.arms["arm"], s.grippers["arm"]
    objects = tuple(
        (w.object_pose(n), np.concatenate(w.object_velocity(n)).tobytes()) for n in w.object_names()
    )
    return (
        s.time,
        a.q.tobytes(),
        a.dq.tobytes(),
        a.tau.tobytes(),
        a.wrist_wrench.tobytes(),
        g.width,
        g.velocity,
        g.effort,
        g.tactile,
        objects,
    )


def wiggle(k: int, around: np.ndarray | tuple[float, ...] = HOME, k0: int = 0) -> RobotCommand:
    """A deterministic command sequence: moves the arm about ``around``, works the gripper.

    ``k`` counts control periods; the motion is defined in seconds (3 rad/s
    phase rate, 1 s ramp from period ``k0``, a gripper command every 1/3 s,
    closing on every fourth) so that its speed does not depend on the rate.
    """
    dt = SPEC.controller.control_dt
    t, t0 = k * dt, k0 * dt
    q = np.array(around) + 0.25 * np.sin(np.arange(7) + 3.0 * t) * min(1.0, (t - t0) / 1.0)
    every = periods(1.0 / 3.0)
    grippers = (
        {"arm": GripperCommand(0.02 if (k // every) % 4 == 3 else 0.08, 0.08, 15.0)}
        if k % every == 0
        else {}
    )
    return RobotCommand(arms={"arm": ArmCommand(q)}, grippers=grippers)


# ----------------------------------------------------------------------------- construction


def test_construction(world: PhysicsWorld) -> None:
    assert isinstance(world, RobotInterface)
    assert world.object_names() == ("cube", "can", "ball")
    for spec in basic_scene().objects:
        assert world.object_pose(spec.name) == spec.pose
    assert world.object_dynamics("can") == pytest.approx((0.3, 0.6))
    assert world.time == 0.0
    c = SPEC.controller
    assert world.control_dt == pytest.approx(c.physics_dt * c.control_substeps)
    s = world.read_state()
    np.testing.assert_allclose(s.arms["arm"].q, HOME)
    assert s.grippers["arm"].width == pytest.approx(0.08)
    # Markers are visual only.
    assert world.client.getCollisionShapeData(world.markers["goal"], -1) == ()
    # Objects rest on the table top (z = 0) instead of falling or jumping.
    world.step(None, periods(0.5))
    for spec in basic_scene().objects:
        assert world.object_pose(spec.name).position[2] == pytest.approx(
            spec.pose.position[2], abs=5e-4
        )
        assert world.contacts(spec.name) == {"table"}


def test_embodiment_limits_are_the_ones_pybullet_enforces(world: PhysicsWorld) -> None:
    h = world.arm_handles("arm")
    arm = SPEC.arms[0]
    for i, j in enumerate(h.joints):
        info = world.client.getJointInfo(h.body, j)
        assert info[1].decode() == arm.joints[i]
        assert arm.lower[i] >= info[8] and arm.upper[i] <= info[9]
        assert arm.effort_limits[i] <= info[10] and arm.velocity_limits[i] <= info[11]


def test_read_state_shapes(world: PhysicsWorld) -> None:
    s = world.step(None)
    assert set(s.arms) == {"arm"} and set(s.grippers) == {"arm"}
    a, g = s.arms["arm"], s.grippers["arm"]
    assert a.q.shape == a.dq.shape == a.tau.shape == (7,)
    assert a.wrist_wrench.shape == (6,)
    assert len(g.tactile) == 2
    assert all(isinstance(v, float) for v in (g.width, g.velocity, g.effort, *g.tactile))
    assert s.time == pytest.approx(world.control_dt)


def test_step_advances_n_control_periods(world: PhysicsWorld) -> None:
    world.step(None, 3)
    assert world.time == 3 * SPEC.controller.control_substeps * SPEC.controller.physics_dt
    with pytest.raises(ValueError, match="n must be an int >= 1"):
        world.step(None, 0)


def test_arm_tracks_its_targets_and_holds_them(world: PhysicsWorld) -> None:
    q = np.array(HOME)
    step = np.array([0.03, 0.02, -0.02, 0.03, 0.03, -0.03, 0.03])  # rad per period
    limit = np.array(max_joint_steps(SPEC.arms[0], SPEC.controller))
    assert (np.abs(step) <= limit).all(), "test setup: steps beyond the arbitrator's rate limit"
    for _ in range(10):
        q = q + step
        world.step(RobotCommand(arms={"arm": ArmCommand(q)}))
    s = world.step(None, periods(1.0))  # absent arms hold their last target
    np.testing.assert_allclose(s.arms["arm"].q, q, atol=2e-3)
    assert np.abs(s.arms["arm"].dq).max() < 1e-2


def test_teleports_reset_the_motor_targets(world: PhysicsWorld) -> None:
    q = np.array([0.3, -0.1, 0.2, -1.9, 0.1, 1.7, 0.5])
    world.set_arm_joints("arm", q)
    world.set_gripper_width("arm", 0.03)
    s = world.step(None, periods(0.5))
    np.testing.assert_array_equal(world.arbitrator.targets["arm"].q, q)
    np.testing.assert_allclose(s.arms["arm"].q, q, atol=1e-3)
    assert s.grippers["arm"].width == pytest.approx(0.03, abs=5e-4)
    with pytest.raises(ValueError, match="outside"):
        world.set_gripper_width("arm", 0.1)


def test_gripper_moves_at_the_commanded_speed(world: PhysicsWorld) -> None:
    n = periods(0.2)
    s = world.step(RobotCommand(grippers={"arm": GripperCommand(0.02, 0.05, 20.0)}), n)
    assert s.grippers["arm"].width == pytest.approx(0.08 - 0.05 * s.time, abs=3e-3)
    assert s.grippers["arm"].velocity == pytest.approx(-0.05, rel=0.1)
    s = world.step(None, periods(1.0))
    assert s.grippers["arm"].width == pytest.approx(0.02, abs=1e-3)
    # The fingers stay symmetric (gear constraint).
    h = world.arm_handles("arm")
    left, right = (world.client.getJointState(h.body, j)[0] for j in (9, 10))
    assert left == pytest.approx(right, abs=1e-4)


def test_bad_names_and_values() -> None:
    with pytest.raises(InputError, match="used twice"):
        PhysicsWorld(SPEC, SceneSpec(objects=(cube(), cube())))
    bad_arm = replace(SPEC.arms[0], joints=(*SPEC.arms[0].joints[:6], "panda_jiont7"))
    with pytest.raises(
        EmbodimentError, match=r"arms.arm.joints: 'panda_jiont7'.*did you mean 'panda_joint7'"
    ):
        PhysicsWorld(replace(SPEC, arms=(bad_arm,)), SceneSpec())
    with PhysicsWorld(SPEC, basic_scene()) as w:
        with pytest.raises(KeyError, match="did you mean 'cube'"):
            w.object_pose("cub")
        with pytest.raises(ValueError, match="expected 7 finite values"):
            w.set_arm_joints("arm", HOME[:6])
        with pytest.raises(ValueError, match="mass must be > 0"):
            w.set_object_dynamics("cube", mass=0.0)


# ----------------------------------------------------------------------------- determinism


def test_same_commands_give_bit_identical_worlds() -> None:
    worlds = [PhysicsWorld(SPEC, basic_scene()) for _ in range(2)]
    for w in worlds:
        w.apply_push(Push("ball", 0.5, (2.0, 0.0, 0.0), 0.2))
    try:
        n = periods(2.5)
        traces = [[fingerprint(w, w.step(wiggle(k))) for k in range(1, n)] for w in worlds]
        assert traces[0] == traces[1]
        # The sequence really moved things (otherwise equality proves little).
        assert traces[0][0] != traces[0][-1]
        assert worlds[0].object_pose("ball").position[0] > 0.21
    finally:
        for w in worlds:
            w.close()


def test_restore_is_exact_and_continues_bit_identically() -> None:
    with PhysicsWorld(SPEC, grasp_scene()) as w:
        close_on_cube(w)
        assert w.held_objects("arm") == {"cube"}
        w.apply_push(Push("cube", w.time + 0.3, (0.0, 5.0, 0.0), 0.2))  # pending at the snapshot
        before = fingerprint(w, w.read_state())
        contacts = w.contacts("cube")
        targets = w.arbitrator.targets["arm"].q.copy()
        sid = w.save()
        k0, n = periods(5.0 / 3.0), periods(1.0)
        first = [fingerprint(w, w.step(wiggle(k, targets, k0))) for k in range(k0 + 1, k0 + n)]
        w.apply_push(Push("cube", w.time, (0.0, 0.0, 50.0), 1.0))  # after the snapshot: forgotten
        w.set_gripper_width("arm", 0.08)
        w.restore(sid)
        assert fingerprint(w, w.read_state()) == before
        assert w.contacts("cube") == contacts
        np.testing.assert_array_equal(w.arbitrator.targets["arm"].q, targets)
        second = [fingerprint(w, w.step(wiggle(k, targets, k0))) for k in range(k0 + 1, k0 + n)]
        assert second == first
        assert first[0] != first[-1]
        w.discard(sid)
        with pytest.raises(KeyError, match="no saved state"):
            w.restore(sid)


def test_snapshot_context_restores_and_discards(world: PhysicsWorld) -> None:
    world.step(None, periods(0.08))
    before = fingerprint(world, world.read_state())
    with world.snapshot():
        for k in range(1, periods(0.5)):
            world.step(wiggle(k))
        world.set_object_pose("cube", Pose((0.3, 0.3, 0.3)))
        assert fingerprint(world, world.read_state()) != before
    assert fingerprint(world, world.read_state()) == before
    assert world._saved == {}


# ----------------------------------------------------------------------------- sensors


def test_tactile_zero_when_open_and_positive_on_both_fingers_when_closed() -> None:
    with PhysicsWorld(SPEC, grasp_scene()) as w:
        teleport_tip(w, (0.1, 0.0, 0.02))
        s = w.step(None, periods(0.08))
        assert s.grippers["arm"].tactile == (0.0, 0.0)
        assert w.held_objects("arm") == set()
        s = close_on_cube(w, force=20.0)
        g = s.grippers["arm"]
        assert min(g.tactile) > 10.0
        assert g.tactile == pytest.approx((20.0, 20.0), abs=3.0)  # grip force = commanded force
        assert g.effort == pytest.approx(20.0, rel=0.05)  # the motor 'current'
        assert g.width == pytest.approx(0.04, abs=2e-3)  # stopped on the 4 cm cube
        assert w.held_objects("arm") == {"cube"}
        assert w.contacts("cube") == {"table", "arm.finger"}


def _hand_load(w: PhysicsWorld) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg) of hand and fingers, their centre of mass and the wrist joint origin (world)."""
    h = w.arm_handles("arm")
    assert h.wrist_joint is not None
    links = [h.wrist_joint, *w._grippers["arm"].finger_links]
    masses = np.array([w.client.getDynamicsInfo(h.body, i)[0] for i in links])
    states = [w.client.getLinkState(h.body, i, computeForwardKinematics=True) for i in links]
    com = sum(m * np.array(s[0]) for m, s in zip(masses, states, strict=True)) / masses.sum()
    return float(masses.sum()), com, np.array(states[0][4])


@pytest.mark.parametrize("tip", [(0.2, 0.0, 0.3), None])
def test_wrist_wrench_at_rest_is_the_hand_weight_on_the_arm(
    tip: tuple[float, float, float] | None,
) -> None:
    """Sign, frame and reference point of the wrist wrench (simulator.sensors docstring)."""
    with PhysicsWorld(SPEC, SceneSpec()) as w:
        if tip is None:  # tilted, so that gravity also loads the finger joints
            w.set_arm_joints("arm", (0.4, -0.2, 0.3, -1.6, 0.9, 1.1, 0.2))
        else:
            teleport_tip(w, tip)
        s = w.step(None, periods(0.5))
        mass, com, origin = _hand_load(w)
        assert mass == pytest.approx(1.01)  # panda.urdf: hand 0.81 + fingers 2 x 0.1
        weight = np.array([0.0, 0.0, -mass * G])
        f, m = s.arms["arm"].wrist_wrench[:3], s.arms["arm"].wrist_wrench[3:]
        np.testing.assert_allclose(f, weight, atol=0.01)
        expected_moment = np.cross(com - origin, weight)
        np.testing.assert_allclose(m, expected_moment, atol=0.002)
        if tip is None:
            assert np.linalg.norm(expected_moment) > 0.3  # the moment check means something here


def test_wrist_wrench_in_slow_free_motion_stays_near_the_weight(world: PhysicsWorld) -> None:
    # 4 cm down in 1 s: peak acceleration 0.23 m/s^2, about 0.25 N on the 1 kg hand.
    teleport_tip(world, (0.1, 0.2, 0.2))
    world.step(None, periods(0.08))
    fz: list[float] = []
    move_tip(
        world,
        (0.1, 0.2, 0.16),
        1.0,
        settle_time=0.0,
        each=lambda: fz.append(float(world.read_state().arms["arm"].wrist_wrench[2])),
    )
    start = periods(0.05)  # the first periods start the motion
    assert max(abs(f + 1.01 * G) for f in fz[start:]) < 0.5


def test_noise_needs_an_rng_and_follows_its_deviation() -> None:
    noise = SensorNoise(vision_position=0.01, joint_position=0.01, force=0.5)
    with pytest.raises(ValueError, match="needs an rng"):
        PhysicsWorld(SPEC, basic_scene(), noise=noise)
    PhysicsWorld(
        SPEC, SceneSpec(), noise=SensorNoise(0.0, 0.0, 0.0)
    ).close()  # zero noise: no rng needed
    worlds = [
        PhysicsWorld(SPEC, basic_scene(), noise=noise, rng=np.random.default_rng(7))
        for _ in range(2)
    ]
    truth = PhysicsWorld(SPEC, basic_scene())
    try:
        for w in (*worlds, truth):
            w.step(None, periods(1.0 / 6.0))
        # One noisy reading per reading of the physics: reading again changes nothing.
        for w in worlds:
            first = w.read_state()
            assert np.array_equal(first.arms["arm"].q, w.read_state().arms["arm"].q)
            assert w.observe_objects() == w.observe_objects()
        reads, truths, obs, cubes = [], [], [], []
        for _ in range(300):  # the arm holds still: the noise is what differs from truth
            for w in (worlds[0], truth):
                w.step(None)
            reads.append(worlds[0].read_state())
            truths.append(truth.read_state())
            obs.append(worlds[0].observe_objects()["cube"])
            cubes.append(truth.object_pose("cube").position)
        dq = np.array([r.arms["arm"].q - t.arms["arm"].q for r, t in zip(reads, truths,
                                                                          strict=True)])
        df = np.array([r.arms["arm"].wrist_wrench - t.arms["arm"].wrist_wrench
                       for r, t in zip(reads, truths, strict=True)])
        assert dq.std() == pytest.approx(0.01, rel=0.1)
        assert df.std() == pytest.approx(0.5, rel=0.1)
        assert abs(dq.mean()) < 0.002
        assert min(min(r.grippers["arm"].tactile) for r in reads) >= 0.0  # clipped, never negative
        dp = np.array(
            [np.subtract(o.pose.position, c) for o, c in zip(obs, cubes, strict=True)
             if o.pose is not None]
        )
        assert dp.std() == pytest.approx(0.01, rel=0.1)
        assert obs[0].position_std == 0.01
        # Same seed, same calls: same noise.
        again = []
        for _ in range(300):
            worlds[1].step(None)
            again.append(worlds[1].read_state())
            worlds[1].observe_objects()
        assert all(
            np.array_equal(a.arms["arm"].q, b.arms["arm"].q)
            for a, b in zip(reads, again, strict=True)
        )
    finally:
        for w in (*worlds, truth):
            w.close()


def test_noise_free_vision_reports_truth_and_hides_what_is_gone(world: PhysicsWorld) -> None:
    world.step(None, periods(1.0 / 30.0))
    obs = world.observe_objects()
    assert set(obs) == {"cube", "can", "ball"}
    assert obs["cube"].visible and obs["cube"].pose == world.object_pose("cube")
    assert obs["cube"].position_std == 1e-3
    world.set_object_pose("ball", Pose((0.0, 0.0, -0.2)))
    sid = world.save()
    world.remove_object("cube")
    obs = world.observe_objects()
    assert not obs["ball"].visible and obs["ball"].pose is None
    assert not obs["cube"].visible and obs["cube"].pose is None
    assert world.object_names() == ("can", "ball")
    with pytest.raises(KeyError, match="was removed"):
        world.object_pose("cube")
    world.step(None, periods(1.0 / 6.0))
    world.restore(sid)  # the snapshot predates the removal
    assert "cube" in world.object_names()
    assert world.observe_objects()["cube"].visible
    assert world.object_dynamics("cube")[0] == pytest.approx(0.2)
    world.step(None, periods(0.5))
    assert world.contacts("cube") == {"table"}
    # A snapshot taken after a removal keeps the object removed.
    world.remove_object("cube")
    sid = world.save()
    world.step(None, periods(0.08))
    world.restore(sid)
    assert "cube" not in world.object_names() and not world.observe_objects()["cube"].visible


# ------------------------------------------------------------------ objects, contacts, pushes


def test_object_truth_setters(world: PhysicsWorld) -> None:
    world.set_object_dynamics("cube", mass=0.7, friction=0.3)
    assert world.object_dynamics("cube") == pytest.approx((0.7, 0.3))
    world.apply_push(Push("cube", 0.0, (5.0, 0.0, 0.0), 0.1))
    world.step(None, periods(0.05))
    assert np.linalg.norm(world.object_velocity("cube")[0]) > 0.01
    world.set_object_pose("cube", Pose((0.0, 0.3, 0.02)))
    assert world.object_pose("cube").position == (0.0, 0.3, 0.02)
    v, om = world.object_velocity("cube")
    assert not v.any() and not om.any()


def test_contacts_name_objects_table_and_robot() -> None:
    scene = SceneSpec(
        objects=(
            cube("bottom", x=0.2),
            replace(cube("top", x=0.2), pose=Pose((0.2, 0.0, 0.06))),
            cube("probe", x=-0.2, y=0.3),
        )
    )
    with PhysicsWorld(SPEC, scene) as w:
        w.step(None, periods(0.5))
        assert w.contacts("top") == {"bottom"}
        assert w.contacts("bottom") == {"table", "top"}
        # Put the probe inside the elbow link: contact with a robot link that is not a finger.
        h = w.arm_handles("arm")
        elbow = w.client.getLinkState(h.body, h.joints[3], computeForwardKinematics=True)[0]
        w.set_object_pose("probe", Pose(tuple(elbow)))
        w.step(None)
        assert "arm.robot" in w.contacts("probe")


def test_push_acts_during_its_window_only() -> None:
    with PhysicsWorld(SPEC, grasp_scene(mass=0.2)) as w:
        w.apply_push(Push("cube", 0.2, (4.0, 0.0, 0.0), 0.1))
        with pytest.raises(InputError, match="unknown object 'cub'"):
            w.apply_push(Push("cub", 0.2, (1.0, 0.0, 0.0)))
        # The last whole period ending before the push starts at t = 0.2 s: not yet.
        s = w.step(None, periods(0.2) - 1)
        assert s.time < 0.2
        assert w.object_pose("cube").position[0] == pytest.approx(0.1, abs=1e-4)
        w.step(None, periods(1.0))  # pushed for 0.1 s and come to rest
        assert w.object_pose("cube").position[0] > 0.12
        assert np.linalg.norm(w.object_velocity("cube")[0]) < 1e-2


# ----------------------------------------------------------------------------- reality


def test_apply_scenario_perturbs_objects() -> None:
    scene = basic_scene()
    scenario = Scenario(
        "hidden",
        perturbations=(
            ObjectPerturbation(
                "cube", mass_scale=2.0, size_scale=1.5, position_offset=(0.01, 0.0, 0.0)
            ),
            ObjectPerturbation("*", friction_scale=0.5),
            ObjectPerturbation("ball", missing=True),
        ),
    )
    real = apply_scenario(scene, scenario)
    assert [o.name for o in real.objects] == ["cube", "can"]
    c = real.object("cube")
    assert c.mass == pytest.approx(0.4)
    assert c.size == pytest.approx((0.06, 0.06, 0.06))
    assert c.pose.position == pytest.approx((0.11, 0.0, 0.03))  # still resting on the table
    assert c.friction == pytest.approx(0.4)
    assert real.object("can").friction == pytest.approx(0.3)
    assert real.markers == scene.markers
    with pytest.raises(
        InputError, match=r"scenario 'typo'.*unknown object 'cueb'.*did you mean 'cube'"
    ):
        apply_scenario(
            scene, Scenario("typo", perturbations=(ObjectPerturbation("cueb", mass_scale=2.0),))
        )
    with pytest.raises(InputError, match="mass_scale must be > 0"):
        apply_scenario(
            scene, Scenario("zero", perturbations=(ObjectPerturbation("cube", mass_scale=0.0),))
        )


def test_build_reality_applies_noise_pushes_and_absence() -> None:
    scenario = Scenario(
        "pushed",
        perturbations=(
            ObjectPerturbation("ball", missing=True),
            ObjectPerturbation("cube", mass_scale=3.0),
        ),
        pushes=(Push("can", 0.1, (0.0, -20.0, 0.0), 0.1),),
        noise=SensorNoise(vision_position=0.005, joint_position=0.0, force=0.2),
    )
    with pytest.raises(InputError, match="scenario 'bad': push on unknown object 'box'"):
        build_reality(
            SPEC,
            basic_scene(),
            Scenario("bad", pushes=(Push("box", 0.0, (1, 0, 0)),)),
            np.random.default_rng(0),
        )
    with build_reality(SPEC, basic_scene(), scenario, np.random.default_rng(0)) as w:
        assert w.object_names() == ("cube", "can")
        assert w.object_dynamics("cube")[0] == pytest.approx(0.6)
        w.step(None, periods(1.0))
        assert w.object_pose("can").position[1] < 0.19
        obs = w.observe_objects()
        assert not obs["ball"].visible and obs["cube"].visible
        assert obs["cube"].position_std == 0.005
