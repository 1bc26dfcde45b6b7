"""Loading valid tasks: the shipped files, the typed model, includes, locating files."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest
from conftest_taskformat import DATA, skill_specs
from lxml import etree

from forethought.architecture.interfaces import Condition
from forethought.architecture.interfaces.errors import TaskFormatError
from forethought.architecture.taskformat import (
    Location,
    Task,
    load_task,
    parse_task_bytes,
    validate_files,
)
from forethought.architecture.taskformat.checks import composite_outcomes
from forethought.statemachines import schema_path, shipped_tasks, task_path

SPECS = skill_specs()


@pytest.fixture(scope="module")
def pick() -> Task:
    return load_task(task_path("pick_and_place"), SPECS)


@pytest.fixture(scope="module")
def fallback() -> Task:
    return load_task(task_path("grasp_fallback"), SPECS)


# ----------------------------------------------------------------------------- locating


def test_shipped_tasks_and_schema_are_located():
    shipped = shipped_tasks()
    assert {"pick_and_place", "grasp_fallback"} <= set(shipped)
    assert all(p.is_file() and p.suffix == ".xml" for p in shipped.values())
    assert task_path("pick_and_place") == shipped["pick_and_place"]
    assert task_path("grasp_fallback.xml") == shipped["grasp_fallback"]
    assert schema_path().is_file()
    etree.XMLSchema(etree.parse(str(schema_path())))  # a valid XSD


def test_task_path_prefers_an_existing_file_and_suggests_names(tmp_path: Path):
    mine = tmp_path / "pick_and_place"
    mine.write_text("<task/>")
    assert task_path(mine) == mine
    with pytest.raises(FileNotFoundError, match="did you mean 'pick_and_place'"):
        task_path("pick_and_plce")


def test_every_shipped_task_validates_against_the_contract():
    assert validate_files(shipped_tasks().values(), SPECS) == []


def test_shipped_tasks_validate_against_the_xsd_alone():
    xsd = etree.XMLSchema(etree.parse(str(schema_path())))
    for path in shipped_tasks().values():
        assert xsd.validate(etree.parse(str(path))), (path, xsd.error_log)


# ----------------------------------------------------------------------------- pick_and_place


def test_pick_and_place_scene(pick: Task):
    cube = pick.scene.object("cube")
    assert cube.shape == "box" and cube.size == (0.05, 0.05, 0.05)
    assert (cube.mass, cube.friction) == (0.1, 1.0)
    assert cube.pose.position == (0.1, 0.0, 0.025)
    assert cube.pose.orientation == (0.0, 0.0, 0.0, 1.0)
    assert cube.color == (0.8, 0.2, 0.2, 1.0)
    goal = pick.scene.marker("goal")
    assert goal.pose.position == (0.1, 0.25, 0.0) and goal.size == (0.08, 0.08)
    assert pick.hands == ("primary",)
    assert pick.name == "pick_and_place" and pick.description.startswith("Pick up a 5 cm cube")


def test_pick_and_place_machine(pick: Task):
    assert pick.initial == "pick"
    paths = [p for p, _ in pick.walk()]
    assert paths == ["pick", "pick/approach", "pick/descend", "pick/grasp", "pick/picked",
                     "pick/failed", "lift", "carry", "put_down", "release", "retreat", "done",
                     "failed"]
    composite = pick.state("pick")
    assert composite.kind == "composite" and composite.initial == "approach"
    assert composite_outcomes(composite) == ("success", "failure")
    assert composite.transition("success").target == "lift"
    assert composite.transition("failure").target == "failed"
    order = ["lift", "carry", "put_down", "release", "retreat", "done"]
    for a, b in itertools.pairwise(order):
        assert pick.state(a).transition("success").target == b
    assert pick.state("done").outcome == "success" and pick.state("failed").outcome == "failure"
    skills = {p: s.skill for p, s in pick.walk() if s.kind == "action"}
    assert skills == {"pick/approach": "reach", "pick/descend": "reach",
                      "pick/grasp": "haptic_grasp", "lift": "lift", "carry": "reach",
                      "put_down": "place", "release": "release", "retreat": "retreat"}


def test_params_are_typed_and_defaults_filled(pick: Task):
    approach = pick.state("pick").children[0]
    assert approach.params == {"target": "cube", "offset": (0.0, 0.0, 0.12), "yaw": 0.0,
                               "grasp": "auto",
                               "duration": 2.0, "guarded": False, "contact_force": 8.0,
                               "tolerance": 0.01, "hand": "primary"}
    descend = pick.state("pick").children[1]
    assert descend.params["guarded"] is False and descend.params["offset"] == (0.0, 0.0, 0.0)
    assert pick.state("lift").params == {"object": "cube", "height": 0.15, "duration": 1.5,
                                         "hand": "primary"}
    assert pick.state("carry").params["target"] == "goal"
    assert pick.state("carry").params["offset"] == (0.0, 0.0, 0.2)
    put = pick.state("put_down").params
    assert (put["target"], put["object"], put["clearance"]) == ("goal", "cube", 0.05)


def test_locations_point_at_start_tags(pick: Task):
    text = task_path("pick_and_place").read_text().splitlines()
    for _, s in pick.walk():
        line = text[s.loc.line - 1]
        assert line[s.loc.col - 1:].startswith(("<state", "<composite", "<final"))
        assert f'id="{s.id}"' in line
        for t in s.transitions:
            assert text[t.loc.line - 1][t.loc.col - 1:].startswith(f'<on outcome="{t.outcome}"')
        for name, loc in s.param_locs.items():
            tag = text[loc.line - 1][loc.col - 1:]
            assert tag.startswith((f'<param name="{name}"', "<state"))
    assert str(pick.loc) == f"{task_path('pick_and_place')}:{pick.loc.line}:1"


def test_success_condition(pick: Task):
    assert pick.success == Condition("all", {}, (
        Condition("at", {"object": "cube", "target": "goal", "tolerance": 0.03}),
        Condition("not", {}, (Condition("holding", {"object": "cube", "hand": "primary"}),)),
    ))
    assert pick.failure is None


# ----------------------------------------------------------------------------- grasp_fallback


def test_grasp_fallback_takes_the_failure_path_to_a_second_approach(fallback: Task):
    bar = fallback.scene.object("bar")
    assert bar.size == (0.14, 0.04, 0.05) and bar.mass == 0.15
    first = fallback.state("descend_lengthwise")
    assert first.params["guarded"] is True
    assert math.isclose(first.params["yaw"], math.pi / 2, abs_tol=1e-4)
    assert first.transition("contact").target == "back_off"
    assert first.transition("failure").target == "back_off"
    assert fallback.state("back_off").transition("success").target == "approach_across"
    second = fallback.state("approach_across")
    assert second.params["yaw"] == 0.0
    assert fallback.state("descend_across").params["yaw"] == second.params["yaw"]
    path, state = ["approach_across"], second
    while state.kind != "final":
        state = fallback.state(state.transition("success").target)
        path.append(state.id)
    assert path[-1] == "done" and "grasp_across" in path and "put_down" in path


# ----------------------------------------------------------------------------- scene parsing


def _one_object(obj: str, marker: str = '<marker name="m" position="0 0 0"/>') -> bytes:
    return f"""<task format="1" name="t"><hands><hand role="primary"/></hands>
<scene>{obj}{marker}</scene>
<states initial="r"><state id="r" skill="release"><on outcome="success" goto="d"/>
<on outcome="failure" goto="d"/></state><final id="d" outcome="success"/></states></task>
""".encode()


def test_shapes_rpy_and_defaults():
    task = parse_task_bytes(_one_object(
        '<object name="c" shape="cylinder" size="0.03 0.1" mass="0.2" position="0 0 0.05"'
        ' rpy="0 0 1.5707963267948966"/>'
        '<object name="s" shape="sphere" size="0.02" mass="0.05" position="0.1 0 0.02"/>'),
        "t.xml", SPECS)
    c, s = task.scene.objects
    assert c.size == (0.03, 0.1) and s.size == (0.02,)
    half = math.sqrt(0.5)
    assert c.pose.orientation == pytest.approx((0.0, 0.0, half, half))
    assert s.friction == 1.0 and s.color == (0.8, 0.2, 0.2, 1.0)
    m = task.scene.marker("m")
    assert m.size == (0.08, 0.08) and m.color == (0.1, 0.7, 0.2, 1.0)
    assert task.success is None


def test_specs_none_uses_the_skill_registry(monkeypatch: pytest.MonkeyPatch):
    import forethought.skills.registry

    assert load_task(task_path("pick_and_place")).name == "pick_and_place"
    monkeypatch.setattr(forethought.skills.registry, "specs", dict)
    with pytest.raises(TaskFormatError, match="no skills are registered"):
        load_task(task_path("pick_and_place"))


def test_non_bytes_input_is_a_type_error():
    with pytest.raises(TypeError, match="expected bytes"):
        parse_task_bytes("<task/>", "t.xml", SPECS)  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- includes


def test_include_of_the_same_composite_twice():
    task = load_task(DATA / "include_main.xml", SPECS)
    first, second = task.state("first_try"), task.state("second_try")
    assert first.kind == second.kind == "composite"
    assert [c.id for c in first.children] == ["approach", "descend", "grasp", "picked", "failed"]
    assert first.children == second.children
    assert first.transition("failure").target == "second_try"
    assert first.description == "Approach, descend, grasp."
    assert first.loc.file == str(DATA / "include_main.xml")
    assert first.children[0].loc == Location(str(DATA / "include_pick.xml"), 5, 3)
    assert first.children[0].params["target"] == "cube"


def test_include_cycle_is_an_error():
    with pytest.raises(TaskFormatError) as info:
        load_task(DATA / "include_cycle_main.xml", SPECS)
    [d] = info.value.diagnostics
    assert "include cycle: include_cycle_main.xml -> include_cycle_b.xml -> " \
           "include_cycle_c.xml -> include_cycle_b.xml" in d.message
    assert d.file.endswith("include_cycle_c.xml") and (d.line, d.col) == (3, 3)


def test_include_problems_are_located(tmp_path: Path):
    (tmp_path / "frag.xml").write_text(
        '<composite format="1" id="f" initial="a">\n'
        '  <state id="a" skill="reech"><on outcome="success" goto="ok"/></state>\n'
        '  <final id="ok" outcome="success"/>\n</composite>')
    (tmp_path / "task.xml").write_text(
        '<task format="1" name="t"><hands><hand role="primary"/></hands>\n'
        '<states initial="f">\n'
        '  <include href="frag.xml"><on outcome="success" goto="g"/></include>\n'
        '  <include href="missing.xml" id="g"><on outcome="success" goto="end"/></include>\n'
        '  <final id="end" outcome="success"/>\n</states></task>')
    with pytest.raises(TaskFormatError) as info:
        load_task(tmp_path / "task.xml", SPECS)
    diags = info.value.diagnostics
    assert [(Path(d.file).name, d.line, d.col) for d in diags] == [
        ("task.xml", 4, 3), ("frag.xml", 2, 3)]
    assert "no such file" in diags[0].message
    assert "unknown skill 'reech'" in diags[1].message
    assert "unreachable" not in str(info.value)
