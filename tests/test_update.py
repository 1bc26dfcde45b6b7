"""Belief updates: fusion maths, snapping on surprise, held objects, mass, missing objects."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces import (
    ArmState,
    EmbodimentSpec,
    GripperState,
    MarkerSpec,
    ObjectObservation,
    ObjectSpec,
    Pose,
    RobotState,
    SceneSpec,
    SignalSpec,
    Surprise,
)
from forethought.architecture.interfaces.geometry import GRAVITY
from forethought.world_model.belief import BeliefWorld
from forethought.world_model.update import (
    MIN_MASS,
    fuse_position,
    grow_std,
    kalman_gain,
    mass_from_load,
    mass_from_wrist_force,
    mass_std,
    update_belief,
)

CUBE = ObjectSpec("cube", "box", (0.05, 0.05, 0.05), 0.1, 1.0, Pose((0.1, 0.0, 0.025)))
PEG = ObjectSpec("peg", "cylinder", (0.02, 0.08), 0.05, 0.8, Pose((0.2, 0.1, 0.04)))
SCENE = SceneSpec(objects=(CUBE, PEG), markers=(MarkerSpec("goal", Pose((0.1, 0.25, 0.0))),))
#: A skill signal of kind load, declared as lift declares its weighing.
LOAD = (SignalSpec("load", "load", "N", "weight of the held object"),)


@pytest.fixture(scope="module")
def panda() -> EmbodimentSpec:
    return load_embodiment("panda")


class FakePhysics:
    """The part of PhysicsWorld the update uses, as plain data (no PyBullet)."""

    def __init__(self, scene: SceneSpec) -> None:
        self.poses = {o.name: o.pose for o in scene.objects}
        self.dynamics = {o.name: (o.mass, o.friction) for o in scene.objects}
        self.held: dict[str, set[str]] = {"arm": set()}
        self.touching: dict[str, set[str]] = {o.name: {"table"} for o in scene.objects}
        self.removed: set[str] = set()
        self.wrist_force = (0.0, 0.0, -9.92)  # N, the hand's weight

    def read_state(self) -> RobotState:
        arm = ArmState(q=np.zeros(7), dq=np.zeros(7), tau=np.zeros(7),
                       wrist_wrench=np.array([*self.wrist_force, 0.0, 0.0, 0.0]))
        grip = GripperState(width=0.05, velocity=0.0, effort=0.0, tactile=(0.0, 0.0))
        return RobotState(time=0.0, arms={"arm": arm}, grippers={"arm": grip})

    def observe_objects(self) -> dict[str, ObjectObservation]:
        return {}

    def object_names(self) -> tuple[str, ...]:
        return tuple(n for n in self.poses if n not in self.removed)

    def object_pose(self, name: str) -> Pose:
        return self.poses[name]

    def set_object_pose(self, name: str, pose: Pose) -> None:
        self.poses[name] = pose

    def object_dynamics(self, name: str) -> tuple[float, float]:
        return self.dynamics[name]

    def set_object_dynamics(self, name: str, *, mass: float | None = None,
                            friction: float | None = None) -> None:
        m, f = self.dynamics[name]
        self.dynamics[name] = (m if mass is None else mass, f if friction is None else friction)

    def remove_object(self, name: str) -> None:
        self.removed.add(name)

    def held_objects(self, arm: str) -> set[str]:
        return set(self.held[arm])

    def contacts(self, name: str) -> set[str]:
        return set(self.touching[name])


def fake_belief(panda: EmbodimentSpec, std: float = 0.005) -> tuple[BeliefWorld, FakePhysics]:
    physics = FakePhysics(SCENE)
    return BeliefWorld(panda, SCENE, position_std=std, physics=physics), physics  # type: ignore[arg-type]


def surprise(channel: str, expected: object, observed: object, level: int = 1) -> Surprise:
    return Surprise("s", level, channel, expected, observed, 1.0, 0.5, "test")


# --------------------------------------------------------------------------- maths


def test_kalman_gain_and_fusion_of_5mm_belief_with_2mm_vision() -> None:
    k = kalman_gain(0.005, 0.002)
    assert k == pytest.approx(25.0 / 29.0)
    pos, std = fuse_position([0.0, 0.0, 0.0], 0.005, [0.01, -0.01, 0.0], 0.002)
    np.testing.assert_allclose(pos, [0.01 * k, -0.01 * k, 0.0])
    assert std == pytest.approx(math.sqrt(0.005**2 * 0.002**2 / (0.005**2 + 0.002**2)))
    assert kalman_gain(0.0, 0.0) == 1.0


@given(
    b=st.floats(1e-4, 0.05), o=st.floats(1e-4, 0.05),
    x=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
    y=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3),
)
def test_fusion_lies_between_and_shrinks_the_std(b: float, o: float, x: list[float],
                                                 y: list[float]) -> None:
    pos, std = fuse_position(x, b, y, o)
    assert std <= min(b, o) + 1e-12
    # On the segment from belief to observation, closer to the more certain one.
    d_b = np.linalg.norm(pos - np.asarray(x))
    d_o = np.linalg.norm(pos - np.asarray(y))
    assert d_b + d_o == pytest.approx(np.linalg.norm(np.subtract(x, y)), abs=1e-9)
    if b < o:
        assert d_b <= d_o + 1e-12


def test_grow_std_adds_in_quadrature() -> None:
    assert grow_std(0.003, 0.004) == pytest.approx(0.005)
    with pytest.raises(ValueError, match=r"\(3,\)"):
        fuse_position([0.0, 0.0], 0.01, [0.0, 0.0, 0.0], 0.01)


def test_mass_from_load() -> None:
    assert mass_from_load(4.905) == pytest.approx(0.5)
    # Unbiased prediction: the difference form equals load / g.
    assert mass_from_load(4.905, 0.981, 0.1) == pytest.approx(0.5)
    # A bias independent of the mass (1.3 N here) cancels.
    assert mass_from_load(4.905 + 1.3, 0.981 + 1.3, 0.1) == pytest.approx(0.5)
    assert mass_from_load(0.0, 5.0, 0.1) == MIN_MASS
    with pytest.raises(ValueError, match="finite"):
        mass_from_load(float("nan"))


# --------------------------------------------------------------------------- update


def test_nominal_observation_is_fused_and_keeps_the_resting_height(panda: EmbodimentSpec) -> None:
    belief, _ = fake_belief(panda)
    obs = {"object_visible:cube": True, "object_position:cube": [0.104, -0.002, 0.027],
           "object_visible:peg": True, "object_position:peg": [0.2, 0.1, 0.04]}
    events = update_belief(belief, obs, [], process_std=0.001)
    prior = grow_std(0.005, 0.001)
    k = kalman_gain(prior, 0.002)
    cube = belief.object("cube")
    np.testing.assert_allclose(cube.pose.position, [0.1 + 0.004 * k, -0.002 * k, 0.025])
    assert cube.position_std == pytest.approx(math.sqrt((1 - k) * prior**2))
    assert cube.pose.orientation == CUBE.pose.orientation
    ev = events[0]
    assert (ev["object"], ev["field"], ev["how"], ev["reason"]) == (
        "cube", "position", "fused", "object_position:cube")
    assert ev["old"] == [0.1, 0.0, 0.025] and ev["new"] == list(cube.pose.position)
    assert [e["object"] for e in events] == ["cube", "peg"]


def test_large_height_difference_is_believed(panda: EmbodimentSpec) -> None:
    belief, _ = fake_belief(panda)
    obs = {"object_visible:cube": True, "object_position:cube": [0.1, 0.0, 0.075]}
    update_belief(belief, obs, [surprise("object_position:cube", [0.1, 0.0, 0.025],
                                         [0.1, 0.0, 0.075])])
    assert belief.object("cube").pose.position == pytest.approx((0.1, 0.0, 0.075))


def test_position_surprise_snaps_to_the_observation(panda: EmbodimentSpec) -> None:
    belief, _ = fake_belief(panda)
    obs = {"object_visible:cube": True, "object_position:cube": [0.13, 0.001, 0.026]}
    events = update_belief(belief, obs, [surprise("object_position:cube", [0.1, 0.0, 0.025],
                                                  obs["object_position:cube"])])
    cube = belief.object("cube")
    assert cube.pose.position == pytest.approx((0.13, 0.001, 0.025))  # z kept: resting
    assert cube.position_std == pytest.approx(panda.noise.vision_position)
    assert events[0]["how"] == "snapped"


def test_held_object_moves_only_on_surprise(panda: EmbodimentSpec) -> None:
    belief, physics = fake_belief(panda)
    physics.held["arm"] = {"cube"}
    obs = {"object_visible:cube": True, "object_position:cube": [0.101, 0.001, 0.176]}
    physics.poses["cube"] = Pose((0.1, 0.0, 0.175))
    assert update_belief(belief, obs, []) == []
    assert belief.object("cube").pose.position == (0.1, 0.0, 0.175)
    # The held set can also be passed in (for example measured before sync_robot).
    events = update_belief(belief, obs, [surprise("object_position:cube", [0.1, 0.0, 0.175],
                                                  obs["object_position:cube"])],
                           held={"arm": {"cube"}})
    assert belief.object("cube").pose.position == pytest.approx((0.101, 0.001, 0.176))
    assert [e["how"] for e in events] == ["snapped"]


def test_mass_from_wrist_force() -> None:
    # The hand weighs 9.92 N; 0.1 kg believed, 0.5 kg real.
    assert mass_from_wrist_force(0.1, [-10.9], [-9.92 - 0.5 * GRAVITY]) == pytest.approx(
        0.5, abs=2e-3)
    # Two arms share the load.
    assert mass_from_wrist_force(0.2, [-10.9, -10.9], [-12.9, -12.9]) == pytest.approx(
        0.2 + 4.0 / GRAVITY)
    assert mass_from_wrist_force(0.1, [-10.9], [0.0]) == MIN_MASS
    with pytest.raises(ValueError, match="equal shape"):
        mass_from_wrist_force(0.1, [-10.9], [-10.9, -1.0])


def test_load_surprise_is_preferred_then_the_wrist_force(panda: EmbodimentSpec) -> None:
    # Both a load and a wrist-force surprise: lift's weighing (the load) wins.
    belief, physics = fake_belief(panda)
    physics.held["arm"] = {"cube"}
    physics.touching["cube"] = {"arm.finger"}
    wrist = surprise("wrist_force:arm", [0.0, 0.0, -10.9], [0.1, -0.2, -14.8])
    events = update_belief(belief, {"outcome": "success"}, [surprise("skill:load", 2.0, 8.0),
                                                            wrist], signals=LOAD)
    assert belief.object("cube").mass == pytest.approx(0.1 + 6.0 / GRAVITY)
    assert [(e["field"], e["reason"]) for e in events] == [("mass", "skill:load")]
    # Only a wrist-force surprise on a hanging object: the predicted wrist force is
    # given, or read from the belief (after adopt, its readings are the prediction's).
    for passed in (True, False):
        belief, physics = fake_belief(panda)
        physics.held["arm"] = {"cube"}
        physics.touching["cube"] = {"arm.finger"}
        physics.wrist_force = (0.0, 0.0, -10.9)
        events = update_belief(
            belief, {"outcome": "success", "wrist_force:arm": [0.0, 0.0, -14.8]},
            [surprise("wrist_force:arm", [0.0, 0.0, -10.9], [0.0, 0.0, -14.8])],
            predicted={"wrist_force:arm": [0.0, 0.0, -10.9]} if passed else None)
        assert belief.object("cube").mass == pytest.approx(0.1 + 3.9 / GRAVITY)
        assert [(e["field"], e["reason"]) for e in events] == [("mass", "wrist_force:arm")]


def test_no_weighing_without_a_surprise_about_it(panda: EmbodimentSpec) -> None:
    belief, physics = fake_belief(panda)
    physics.held["arm"] = {"cube"}
    physics.touching["cube"] = {"arm.finger"}
    obs = {"outcome": "success", "wrist_force:arm": [0.0, 0.0, -10.95]}
    assert update_belief(belief, obs, [], predicted={"wrist_force:arm": [0.0, 0.0, -10.9]}) == []
    assert belief.object("cube").mass == 0.1


def test_load_surprise_sets_the_mass_of_a_held_resting_object(panda: EmbodimentSpec) -> None:
    belief, physics = fake_belief(panda)
    physics.held["arm"] = {"cube"}  # still touching the table: the wrist force is no weight
    load = surprise("skill:load", 2.31, 7.72)
    events = update_belief(belief, {"outcome": "success", "skill:load": 7.72}, [load],
                           signals=LOAD)
    expected = 0.1 + (7.72 - 2.31) / GRAVITY
    assert physics.dynamics["cube"][0] == pytest.approx(expected)
    assert belief.object("cube").mass == pytest.approx(expected)
    assert events == [{"object": "cube", "field": "mass", "old": 0.1,
                       "new": pytest.approx(expected), "reason": "skill:load", "how": "estimated",
                       "std": pytest.approx(mass_std([load.tolerance]))}]


def test_load_surprise_is_ignored_when_the_skill_failed_or_nothing_is_held(
        panda: EmbodimentSpec) -> None:
    belief, physics = fake_belief(panda)
    load = surprise("skill:load", 2.31, 7.72)
    assert update_belief(belief, {"outcome": "success"}, [load], signals=LOAD) == []
    physics.held["arm"] = {"cube"}
    assert update_belief(belief, {"outcome": "failure"}, [load], signals=LOAD) == []
    assert physics.dynamics["cube"][0] == 0.1


def test_only_a_signal_declared_as_a_load_weighs(panda: EmbodimentSpec) -> None:
    belief, physics = fake_belief(panda)
    physics.held["arm"] = {"cube"}
    load = surprise("skill:load", 2.31, 7.72)
    # Not declared by the skill that ran, or declared as another kind: not a weighing.
    assert update_belief(belief, {"outcome": "success"}, [load]) == []
    other = (SignalSpec("load", "force", "N", "a push, not a weight"),)
    assert update_belief(belief, {"outcome": "success"}, [load], signals=other) == []
    assert physics.dynamics["cube"][0] == 0.1
    weight = surprise("skill:weight", 2.31, 7.72)
    (event,) = update_belief(belief, {"outcome": "success"}, [weight],
                             signals=(SignalSpec("weight", "load", "N", "my weighing"),))
    assert (event["field"], event["reason"]) == ("mass", "skill:weight")


def test_missing_object_is_removed(panda: EmbodimentSpec) -> None:
    belief, physics = fake_belief(panda)
    obs = {"object_visible:cube": False, "object_visible:peg": True,
           "object_position:peg": [0.2, 0.1, 0.04]}
    events = update_belief(belief, obs, [surprise("object_visible:cube", True, False, level=3)])
    assert events[0] == {"object": "cube", "field": "visible", "old": True, "new": False,
                         "reason": "object_visible:cube", "how": "removed"}
    assert physics.removed == {"cube"}
    assert belief.object_names() == ("peg",)
    assert not belief.is_present("cube")
    with pytest.raises(KeyError, match="missing"):
        belief.object("cube")
    # A second update does not remove it again nor report it again.
    assert [e["object"] for e in update_belief(belief, obs, [])] == ["peg"]


def test_process_noise_grows_the_std_of_unobserved_objects(panda: EmbodimentSpec) -> None:
    belief, _ = fake_belief(panda, std=0.003)
    assert update_belief(belief, {}, [], process_std=0.004) == []
    assert belief.position_std("cube") == pytest.approx(0.005)
    assert belief.position_stds() == {"cube": pytest.approx(0.005), "peg": pytest.approx(0.005)}


def test_update_on_the_physics_belief_moves_bodies_and_sets_dynamics(panda: EmbodimentSpec) -> None:
    with BeliefWorld(panda, SCENE) as belief:
        obs = {"object_visible:cube": True, "object_position:cube": [0.15, 0.02, 0.025],
               "object_visible:peg": True, "object_position:peg": [0.2, 0.1, 0.04]}
        update_belief(belief, obs, [surprise("object_position:cube", [0.1, 0.0, 0.025],
                                             obs["object_position:cube"])],
                      held={"arm": {"cube"}})
        assert belief.physics.object_pose("cube").position == pytest.approx((0.15, 0.02, 0.025))
        load = surprise("skill:load", 0.981, 2.943)
        update_belief(belief, {"outcome": "success"}, [load], held={"arm": {"cube"}},
                      signals=LOAD)
        assert belief.physics.object_dynamics("cube")[0] == pytest.approx(0.3)
        update_belief(belief, {"object_visible:peg": False}, [])
        assert "peg" not in belief.physics.object_names()
        assert belief.physics.observe_objects()["peg"].visible is False


def test_mass_std_adds_the_force_differences_spreads_in_quadrature() -> None:
    # One load compared at a 1.28 N tolerance (k = 4): sigma 0.32 N, 0.0326 kg.
    assert mass_std([1.28]) == pytest.approx(1.28 / 4.0 / GRAVITY)
    assert mass_std([3.0, 4.0], k=5.0) == pytest.approx(1.0 / GRAVITY)
    with pytest.raises(ValueError, match="mass_std"):
        mass_std([])


def test_a_mass_estimate_carries_its_std(panda: EmbodimentSpec) -> None:
    belief, physics = fake_belief(panda)
    physics.held["arm"] = {"cube"}
    physics.touching["cube"] = {"arm.finger"}
    load = surprise("skill:load", 2.0, 8.0)
    (event,) = update_belief(belief, {"outcome": "success"}, [load], signals=LOAD)
    assert event["field"] == "mass" and event["std"] == pytest.approx(mass_std([load.tolerance]))
    assert set(event) == {"object", "field", "old", "new", "reason", "how", "std"}
