"""Unforeseen obstacles (issue 8): scenario format, vision range, bus codec, surprise, belief.

Fast. A scenario's ``[[obstacle]]`` is built fixed in the real world; vision reports
it, with its shape and size, only while a robot link is within its ``seen_within``;
the observation crosses the bus; an object seen that the belief does not hold is a
level-3 surprise and the belief update adds it as a fixed obstacle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forethought.architecture.bus import codec
from forethought.architecture.cli import main
from forethought.architecture.interfaces import (
    EmbodimentSpec,
    ObjectObservation,
    ObjectSpec,
    Pose,
    Scenario,
    SceneSpec,
    UnforeseenObject,
)
from forethought.architecture.interfaces.errors import BusError, EmbodimentError
from forethought.architecture.scenario import load_scenario
from forethought.simulator.reality import build_reality
from forethought.world_model import BeliefWorld, Tolerances, collect_signals, compare
from forethought.world_model.update import update_belief

CUBE = ObjectSpec("cube", "box", (0.05, 0.05, 0.05), 0.2, 0.8, Pose((0.5, 0.0, 0.025)))
SCENE = SceneSpec(objects=(CUBE,))

OBSTACLES = """format = 1
name = "clutter"

[[obstacle]]
name = "post"
shape = "cylinder"
size = [0.03, 0.25]
position = [0.3, -0.2]

[[obstacle]]
name = "ball"
shape = "sphere"
size = [0.05]
position = [0.2, 0.3, 0.4]
rpy = [0.0, 0.0, 1.0]
seen_within = 1.5
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scn.toml"
    path.write_text(text, encoding="utf-8")
    return path


# --------------------------------------------------------------------------- the format


def test_shipped_scenario_stands_a_mug_on_the_table() -> None:
    s = load_scenario("unforeseen_obstacle")
    assert s.perturbations == () and s.pushes == ()
    (mug,) = s.obstacles
    assert (mug.name, mug.shape, mug.size) == ("mug", "cylinder", (0.04, 0.10))
    assert mug.position == pytest.approx((0.40, 0.0, 0.05))  # half its height: on the table
    assert mug.seen_within >= 0.4  # at least seed 004's d_max


def test_obstacle_positions_on_the_table_or_in_the_air(tmp_path: Path) -> None:
    post, ball = load_scenario(write(tmp_path, OBSTACLES)).obstacles
    assert post.position == pytest.approx((0.3, -0.2, 0.125))
    assert post.seen_within == 0.5  # the default
    assert ball.position == (0.2, 0.3, 0.4) and ball.seen_within == 1.5
    assert ball.orientation == pytest.approx((0.0, 0.0, np.sin(0.5), np.cos(0.5)))


def test_every_obstacle_error_at_once_with_its_line(tmp_path: Path) -> None:
    text = (OBSTACLES.replace('shape = "cylinder"', 'shape = "cylindre"')
            .replace("size = [0.05]", "size = [0.05, 0.1]")
            .replace("position = [0.2, 0.3, 0.4]", "position = [0.2, 0.3, 0.4, 1.0]")
            .replace("seen_within = 1.5", "seen_within = -1\nsen_within = 2")
            .replace('name = "ball"', 'name = "post"'))
    with pytest.raises(EmbodimentError) as info:
        load_scenario(write(tmp_path, text))
    found = {d.message.split(":")[0]: d for d in info.value.diagnostics}
    assert set(found) == {"obstacle[0].shape", "obstacle[1].name", "obstacle[1].size",
                          "obstacle[1].position", "obstacle[1].seen_within",
                          "obstacle[1].sen_within"}, [str(d) for d in found.values()]
    assert "expected one of box, cylinder, sphere, got 'cylindre'" in \
        found["obstacle[0].shape"].message
    assert "already declared at obstacle[0]" in found["obstacle[1].name"].message
    assert "expected 1 values (radius in m), got 2" in found["obstacle[1].size"].message
    assert "expected 2 values" in found["obstacle[1].position"].message
    assert "must be >= 0 m" in found["obstacle[1].seen_within"].message
    lines = text.splitlines()
    d = found["obstacle[1].size"]
    assert lines[d.line - 1] == "size = [0.05, 0.1]"
    assert str(d).startswith(f"{tmp_path / 'scn.toml'}:{d.line}:")


def test_cli_refuses_an_obstacle_inside_an_object_with_exit_2(tmp_path: Path, capsys,
                                                              monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    # pick_and_place's cube stands at x 0.1, y 0: the obstacle would stand in it.
    path = write(tmp_path, 'format = 1\nname = "inside"\n[[obstacle]]\nname = "block"\n'
                           'shape = "box"\nsize = [0.1, 0.1, 0.1]\nposition = [0.1, 0.0]\n')
    code = main(["run", "pick_and_place", "--embodiment", "panda", "--scenario", str(path),
                 "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "scenario 'inside', obstacle 'block'" in err and "inside cube" in err, err
    assert not (tmp_path / "traces").exists()


# --------------------------------------------------------------------------- vision


def _distance_to_robot(world: object, name: str) -> float:
    w = world  # the real PhysicsWorld: its PyBullet client and bodies
    body = w._objects[name].body  # type: ignore[attr-defined]
    return min(p[8] for rb in w._robot_bodies  # type: ignore[attr-defined]
               for p in w.client.getClosestPoints(body, rb, 5.0))  # type: ignore[attr-defined]


def test_vision_sees_an_unforeseen_object_only_within_its_range(panda: EmbodimentSpec) -> None:
    near = UnforeseenObject("near", "cylinder", (0.03, 0.2), (0.3, -0.3, 0.1))
    world = build_reality(panda, SCENE, Scenario("probe", obstacles=(near,)),
                          np.random.default_rng(0))
    with world:
        d = _distance_to_robot(world, "near")
    assert 0.05 < d < 1.0
    for within, seen in ((d + 0.01, True), (d - 0.01, False)):
        ob = UnforeseenObject("post", "cylinder", (0.03, 0.2), (0.3, -0.3, 0.1),
                              seen_within=within)
        with build_reality(panda, SCENE, Scenario("s", obstacles=(ob,)),
                           np.random.default_rng(0)) as real:
            obs = real.observe_objects()
            assert obs["cube"].shape is None and obs["cube"].size is None
            assert ("post" in obs) == seen, (within, d)
            signals = collect_signals(real, None, ["arm"])
            assert ("object_visible:post" in signals) == seen
            if seen:
                assert obs["post"].visible and obs["post"].shape == "cylinder"
                assert obs["post"].size == (0.03, 0.2)
                assert signals["object_shape:post"] == "cylinder"
                assert signals["object_size:post"] == [0.03, 0.2]
                assert len(signals["object_orientation:post"]) == 4
            # Fixed in place: a second of physics does not move it.
            before = real.object_pose("post").position
            real.step(None, int(1.0 / real.control_dt))
            assert real.object_pose("post").position == pytest.approx(before, abs=1e-9)


# --------------------------------------------------------------------------- the bus


def test_codec_round_trips_shape_and_size_and_leaves_declared_objects_alone() -> None:
    seen = ObjectObservation("post", True, Pose((0.1, 0.2, 0.3), (0.0, 0.0, 0.6, 0.8)),
                             0.002, "box", (0.1, 0.2, 0.3))
    plain = ObjectObservation("cube", False, None, 0.001)
    payload = codec.dumps(codec.observations_to_dict({"post": seen, "cube": plain}))
    back = codec.observations_from_dict(codec.loads(payload, "k"), "k")
    assert back == {"post": seen, "cube": plain}
    assert set(codec.observation_to_dict(plain)) == {"name", "visible", "pose", "position_std"}
    d = codec.observation_to_dict(seen)
    for change, fragment in (({"size": None}, "'shape' and 'size' come together"),
                             ({"shape": "cone"}, "observation.shape: expected one of box"),
                             ({"size": [0.1, 0.2]}, "observation.size: expected 3 numbers")):
        bad = {k: v for k, v in {**d, **change}.items() if v is not None}
        with pytest.raises(BusError, match=fragment):
            codec.observation_from_dict(bad, "k")


# --------------------------------------------------------------------------- the belief


def _seen_post(position: tuple[float, float, float]) -> dict[str, object]:
    return {"object_visible:cube": True, "object_position:cube": [0.5, 0.0, 0.025],
            "object_visible:post": True, "object_position:post": list(position),
            "object_shape:post": "cylinder", "object_size:post": [0.03, 0.2],
            "object_orientation:post": [0.0, 0.0, 0.0, 1.0]}


def test_an_object_the_belief_does_not_hold_is_a_level_3_surprise(panda: EmbodimentSpec) -> None:
    tol = Tolerances.from_embodiment(panda)
    predicted = {"object_visible:cube": True, "object_position:cube": [0.5, 0.0, 0.025]}
    (s,) = compare("carry", predicted, _seen_post((0.3, -0.3, 0.1)), tol)
    assert (s.level, s.channel, s.expected, s.observed) == (3, "object_visible:post", False,
                                                            True)
    assert "not known at all" in s.message
    # Reported as not visible (or not at all), it is no surprise.
    assert compare("carry", predicted, {**predicted, "object_visible:post": False}, tol) == []
    assert compare("carry", predicted, predicted, tol) == []


def test_the_update_adds_it_as_a_fixed_obstacle_once(panda: EmbodimentSpec) -> None:
    with BeliefWorld(panda, SCENE) as belief:
        observed = _seen_post((0.3, -0.3, 0.1))
        surprises = compare("s", belief.signals(), observed, Tolerances.from_embodiment(panda))
        events = update_belief(belief, observed, surprises)
        assert {"object": "post", "field": "visible", "old": False, "new": True,
                "reason": "object_visible:post", "how": "added"} in events
        post = belief.object("post")
        assert (post.shape, post.size) == ("cylinder", (0.03, 0.2))
        assert post.pose.position == pytest.approx((0.3, -0.3, 0.1))
        assert post.position_std == pytest.approx(panda.noise.vision_position)
        assert belief.object_names() == ("cube", "post")
        # The belief's physics holds it where it was seen, fixed: it predicts it there.
        belief.physics.step(None, 30)
        assert belief.physics.object_pose("post").position == pytest.approx((0.3, -0.3, 0.1))
        assert belief.signals()["object_visible:post"] is True
        # Seen again: fused like any known object, not added twice.
        again = update_belief(belief, _seen_post((0.302, -0.3, 0.1)), [])
        assert [e["how"] for e in again if e["object"] == "post"] == ["fused"]
        # No body may be added while a prediction holds a snapshot of the old set.
        sid = belief.physics.save()
        with pytest.raises(RuntimeError, match="snapshot"):
            belief.add_obstacle("other", "sphere", (0.05,), Pose((0.0, 0.5, 0.3)), 0.002)
        belief.physics.discard(sid)
        with pytest.raises(ValueError, match="already holds"):
            belief.add_obstacle("post", "sphere", (0.05,), Pose((0.0, 0.5, 0.3)), 0.002)
