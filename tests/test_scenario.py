"""The scenario loader: shipped scenarios, the format, and its errors."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from forethought.architecture.interfaces import (
    ExpectedSurprise,
    ObjectPerturbation,
    Push,
    Scenario,
    SensorNoise,
)
from forethought.architecture.interfaces.errors import EmbodimentError
from forethought.architecture.scenario import load_scenario, shipped_scenarios

FULL = """format = 1
name = "busy"
description = "everything at once"

[noise]
vision_position = 0.004
force = 0.5
joint_position = 0.001

[[perturb]]
object = "*"
mass_scale = 2.0

[[perturb]]
object = "cube"
friction_scale = 0.5
size_scale = 1.1
position_offset = [0.01, -0.02, 0.0]

[[perturb]]
object = "ghost"
missing = true

[[push]]
object = "cube"
time = 3.0
force = [0, 5, 0]
duration = 0.2

[[push]]
object = "cube"
time = 4
force = [1.5, 0.0, 0.0]
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scn.toml"
    path.write_text(text, encoding="utf-8")
    return path


def errors_of(tmp_path: Path, text: str) -> list[str]:
    with pytest.raises(EmbodimentError) as info:
        load_scenario(write(tmp_path, text))
    assert all(d.file.endswith("scn.toml") for d in info.value.diagnostics)
    return [d.message for d in info.value.diagnostics]


def has(messages: list[str], key_path: str, *fragments: str) -> bool:
    return any(m.startswith(f"{key_path}: ") and all(f in m for f in fragments)
               for m in messages)


def test_shipped_scenarios() -> None:
    assert set(shipped_scenarios()) >= {"nominal", "heavy_object", "displaced_object"}
    nominal = load_scenario("nominal")
    assert nominal == Scenario(name="nominal", description=nominal.description)
    assert nominal.noise == SensorNoise()
    heavy = load_scenario("heavy_object")
    assert heavy.perturbations == (ObjectPerturbation(object="*", mass_scale=5.0),)
    displaced = load_scenario("displaced_object")
    (p,) = displaced.perturbations
    assert p.object == "*"
    dx, dy, dz = p.position_offset
    assert dz == 0.0 and (dx * dx + dy * dy) ** 0.5 == pytest.approx(0.03)
    for name, path in shipped_scenarios().items():
        assert load_scenario(path).name == name  # each file's name matches its file


def test_full_format(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, FULL))
    assert s.name == "busy" and s.description == "everything at once"
    assert s.noise == SensorNoise(vision_position=0.004, joint_position=0.001, force=0.5)
    star, cube, ghost = s.perturbations
    assert star == ObjectPerturbation("*", mass_scale=2.0)
    assert cube == ObjectPerturbation("cube", friction_scale=0.5, size_scale=1.1,
                                      position_offset=(0.01, -0.02, 0.0))
    assert ghost.missing is True
    first, second = s.pushes
    assert (first.object, first.time, first.force, first.duration) == ("cube", 3.0,
                                                                        (0.0, 5.0, 0.0), 0.2)
    assert second.duration == 0.1 and second.time == 4.0
    ice = load_scenario(write(tmp_path, FULL.replace("friction_scale = 0.5",
                                                     "friction_scale = 0")))
    assert ice.perturbations[1].friction_scale == 0.0  # frictionless is a valid world


def test_unknown_name_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(EmbodimentError, match=r"unknown scenario 'heavy_objet' \(did you mean "
                                              r"'heavy_object'\?\)"):
        load_scenario("heavy_objet")
    with pytest.raises(EmbodimentError, match="file not found"):
        load_scenario(tmp_path / "absent.toml")


def test_every_error_at_once_with_key_paths(tmp_path: Path) -> None:
    text = (FULL.replace("mass_scale = 2.0", "mass_scale = 0.0\nmass_sclae = 3")
            .replace("vision_position = 0.004", "vision_position = -0.004")
            .replace("position_offset = [0.01, -0.02, 0.0]", "position_offset = [0.01, -0.02]")
            .replace("missing = true", 'missing = "yes"')
            .replace("force = [0, 5, 0]", "force = 5")
            .replace("duration = 0.2", "duration = 0")
            .replace('description = "everything at once"', 'descr = "x"'))
    msgs = errors_of(tmp_path, text)
    assert has(msgs, "perturb[0].mass_scale", "must be > 0, got 0")
    assert has(msgs, "perturb[0].mass_sclae", "unknown key (did you mean 'mass_scale'?)")
    assert has(msgs, "noise.vision_position", "must be >= 0 m")
    assert has(msgs, "perturb[1].position_offset", "expected 3 values (dx, dy, dz in m), got 2")
    assert has(msgs, "perturb[2].missing", "expected a boolean (true or false), got a string")
    assert has(msgs, "push[0].force", "expected an array of 3 numbers, got an integer (5)")
    assert has(msgs, "push[0].duration", "must be > 0 s")
    assert has(msgs, "descr", "unknown key (did you mean 'description'?)")
    assert len(msgs) == 8


def test_required_keys_and_format(tmp_path: Path) -> None:
    msgs = errors_of(tmp_path, 'format = 1\n[[perturb]]\nmass_scale = 2.0\n'
                               '[[push]]\nobject = "cube"\n')
    assert has(msgs, "name", "required key is missing")
    assert has(msgs, "perturb[0].object", "required key is missing")
    assert has(msgs, "push[0].time", "required key is missing")
    assert has(msgs, "push[0].force", "required key is missing")
    assert errors_of(tmp_path, 'format = 3\nname = "x"\n') == [
        "format: unsupported format 3; this Forethought reads format = 1"]


def test_duplicates_and_star_pushes_are_errors(tmp_path: Path) -> None:
    text = FULL.replace('object = "ghost"', 'object = "cube"').replace(
        'object = "cube"\ntime = 4', 'object = "*"\ntime = 4')
    msgs = errors_of(tmp_path, text)
    assert has(msgs, "perturb[2].object", "object 'cube' is already perturbed at perturb[1]")
    assert has(msgs, "push[1].object", "a push at a time acts on one object", "with `within`")


def test_errors_carry_line_numbers(tmp_path: Path) -> None:
    text = FULL.replace("size_scale = 1.1", "size_scale = -1.1")
    with pytest.raises(EmbodimentError) as info:
        load_scenario(write(tmp_path, text))
    (d,) = info.value.diagnostics
    assert text.splitlines()[d.line - 1] == "size_scale = -1.1"
    assert str(d).startswith(f"{tmp_path / 'scn.toml'}:{d.line}:1: perturb[1].size_scale: ")


SUITE = """format = 1
name = "suite"

[[perturb]]
object = "cube"
yaw_offset = 0.5
fixed = true

[[push]]
object = "*"
within = 0.2
move = [0.0, 0.04, 0.0]
duration = 0.3

[[obstacle]]
name = "stranger"
shape = "box"
size = [0.04, 0.04, 0.04]
next_to = "cube"
position = [0.0, -0.09]

[[expect]]
level = 3
channel = "object_visible:*"
"""


def test_perturbation_suite_keys(tmp_path: Path) -> None:
    s = load_scenario(write(tmp_path, SUITE))
    (p,) = s.perturbations
    assert (p.yaw_offset, p.fixed, p.missing) == (0.5, True, False)
    (push,) = s.pushes
    assert push == Push(object="*", time=0.0, force=(0.0, 0.0, 0.0), duration=0.3,
                        within=0.2, move=(0.0, 0.04, 0.0))
    (o,) = s.obstacles
    assert o.next_to == "cube"
    assert o.position == pytest.approx((0.0, -0.09, 0.02))  # standing: z is its half height
    assert s.expect == (ExpectedSurprise(level=3, channel="object_visible:*"),)


def test_suite_scenarios_are_shipped_with_their_expectations() -> None:
    from forethought.architecture.bench_suite import PERTURBATIONS

    shipped = shipped_scenarios()
    for name in PERTURBATIONS:
        scenario = load_scenario(name)
        assert scenario.expect, f"{name}: no [[expect]]"
        header = shipped[name].read_text().split("format = 1")[0]
        assert "Should raise" in header and "Perturbs" in header, name
    assert load_scenario("rotated_object").perturbations[0].yaw_offset == pytest.approx(
        math.radians(30.0))
    assert load_scenario("stuck_object").perturbations[0].fixed is True
    assert load_scenario("missing_object").perturbations[0].missing is True
    (push,) = load_scenario("pushed_object").pushes
    assert push.move == (0.0, 0.04, 0.0) and push.within is not None


def test_suite_keys_errors_all_at_once(tmp_path: Path) -> None:
    text = (SUITE.replace("yaw_offset = 0.5", "yaw_offset = 30")
            .replace("fixed = true", "fixed = true\nmissing = true")
            .replace("within = 0.2", "within = 0")
            .replace("duration = 0.3", "duration = 0.3\nforce = [1.0, 0.0, 0.0]")
            .replace('position = [0.0, -0.09]', 'position = [0.0, -0.09, 0.1]')
            .replace("level = 3", "level = 4")
            .replace('name = "stranger"', 'name = "stranger"\ngap = -0.01')
            + '\n[[push]]\nobject = "cube"\ntime = 1.0\n'
            + '\n[[expect]]\nlevel = 1\nchanel = "x"\n')
    msgs = errors_of(tmp_path, text)
    assert has(msgs, "perturb[0].yaw_offset", "within [-pi, pi] rad, got 30 rad", "0.5236")
    assert has(msgs, "perturb[0].fixed", "both missing and fixed")
    assert has(msgs, "push[0].within", "must be > 0 m")
    assert has(msgs, "push[0].move", "either force (N) or move (m), not both")
    assert has(msgs, "push[1].force", "required key is missing", "move")
    assert has(msgs, "obstacle[0].position", "with next_to, expected 2 values", "got 3")
    assert has(msgs, "expect[0].level", "expected a surprise level 1, 2 or 3, got 4")
    assert has(msgs, "expect[1].chanel", "unknown key (did you mean 'channel'?)")
    assert has(msgs, "expect[1].channel", "required key is missing")
    assert has(msgs, "obstacle[0].gap", "must be >= 0 m")
    assert len(msgs) == 10, msgs
    alone = errors_of(tmp_path, SUITE.replace('next_to = "cube"', "gap = 0.04"))
    assert alone == ["obstacle[0].gap: a gap is from an object: give next_to too"]
    still = errors_of(tmp_path, SUITE.replace('next_to = "cube"', 'next_to = "cube"\ngap = 0.04')
                      .replace("position = [0.0, -0.09]", "position = [0, 0]"))
    assert still == ["obstacle[0].position: with gap, [dx, dy] is the direction from the "
                     "object; it must not be [0, 0]"]
