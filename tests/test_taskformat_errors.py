"""Every check of the task loader: each mistake is found, located and explained.

Most cases start from the shipped ``pick_and_place.xml`` and change one thing,
then expect a diagnostic at the line and column of the changed element's
start tag (computed from the text, not hard-coded).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest_taskformat import DATA, skill_specs

from forethought.architecture.interfaces import ParamSpec, SkillSpec
from forethought.architecture.interfaces.errors import Diagnostic, TaskFormatError
from forethought.architecture.taskformat import load_task, parse_task_bytes, validate_files
from forethought.statemachines import task_path

SPECS = skill_specs()
PICK = task_path("pick_and_place").read_text(encoding="utf-8")
FILE = "task.xml"


def start_tag_pos(text: str, snippet: str, nth: int = 0) -> tuple[int, int]:
    """1-based line and column of the '<' of the start tag containing ``snippet``."""
    idx = -1
    for _ in range(nth + 1):
        idx = text.index(snippet, idx + 1)
    lt = text.rindex("<", 0, idx + 1) if not snippet.startswith("<") else idx
    line = text.count("\n", 0, lt) + 1
    col = lt - (text.rfind("\n", 0, lt) + 1) + 1
    return line, col


def errors_of(text: str, specs: dict[str, SkillSpec] | None = None) -> list[Diagnostic]:
    with pytest.raises(TaskFormatError) as info:
        parse_task_bytes(text.encode("utf-8"), FILE, SPECS if specs is None else specs)
    assert info.value.diagnostics, "a TaskFormatError must carry diagnostics"
    return list(info.value.diagnostics)


def mutate(old: str, new: str, text: str = PICK, count: int = 1) -> str:
    assert text.count(old) >= count, f"test setup: {old!r} not in the task text"
    return text.replace(old, new, count)


def only(diags: list[Diagnostic], phrase: str) -> Diagnostic:
    """The one diagnostic containing ``phrase`` (and say which ones there were if not)."""
    hits = [d for d in diags if phrase in d.message]
    assert len(hits) == 1, f"expected one diagnostic with {phrase!r}, got:\n" + "\n".join(
        map(str, diags))
    return hits[0]


def assert_at(d: Diagnostic, text: str, snippet: str, nth: int = 0) -> None:
    assert (d.line, d.col) == start_tag_pos(text, snippet, nth), str(d)
    assert d.file == FILE


# ----------------------------------------------------------------------------- one file, many


def test_several_mistakes_each_reported_on_its_own_line_with_its_own_position():
    path = DATA / "several_mistakes.xml"
    text = path.read_text(encoding="utf-8")
    with pytest.raises(TaskFormatError) as info:
        load_task(path, SPECS)
    diags = info.value.diagnostics
    expected = {
        "has no parameter 'ofset' (did you mean 'offset'?)": 'name="ofset"',
        "parameter 'force' of skill 'haptic_grasp' (in N): expected a number": 'value="strong"',
        "unknown skill 'reech' (did you mean 'reach'?)": 'skill="reech"',
        "undefined state 'dnoe' (did you mean 'done'?)": 'goto="dnoe"',
        "state 'wave' is unreachable": 'id="wave"',
        "unknown object 'cub' (did you mean 'cube'?)": 'object="cub"',
    }
    assert len(diags) == len(expected), "\n".join(map(str, diags))
    for phrase, snippet in expected.items():
        d = only(list(diags), phrase)
        assert (d.line, d.col) == start_tag_pos(text, snippet), str(d)
        assert d.file == str(path)
    positions = {(d.line, d.col) for d in diags}
    assert len(positions) == len(diags)
    lines = str(info.value).splitlines()
    assert lines == [str(d) for d in diags]
    for d, line in zip(diags, lines, strict=True):
        assert line.startswith(f"{path}:{d.line}:{d.col}: ")


def test_schema_and_semantic_mistakes_are_all_reported_together():
    path = DATA / "schema_and_semantic.xml"
    text = path.read_text(encoding="utf-8")
    with pytest.raises(TaskFormatError) as info:
        load_task(path, SPECS)
    diags = list(info.value.diagnostics)
    expected = {
        "attribute 'shape': 'cube' is not valid; expected box, cylinder or sphere": 'shape="cube"',
        'the size of a sphere is "radius"': 'name="ball"',
        "<marker> attribute 'position': '0.1 0.25' is not valid": 'name="goal"',
        "<state> has no attribute 'hnd' (did you mean 'hand'?)": 'hnd="primary"',
        "is 0.01 s, below its minimum 0.1 s": 'value="0.01"',
        "has no outcome 'sucess' (did you mean 'success'?)": 'outcome="sucess"',
        "<stat> is not allowed here (did you mean 'state'?)": "<stat ",
        "'broken' must be success or failure": 'outcome="broken"',
    }
    assert len(diags) == len(expected), "\n".join(map(str, diags))
    for phrase, snippet in expected.items():
        d = only(diags, phrase)
        assert (d.line, d.col) == start_tag_pos(text, snippet), str(d)


def test_validate_files_lists_every_problem_of_every_file():
    good = [task_path("pick_and_place"), task_path("grasp_fallback")]
    assert validate_files(good, SPECS) == []
    bad = [DATA / "several_mistakes.xml", DATA / "schema_and_semantic.xml"]
    diags = validate_files([*good, *bad], SPECS)
    assert {d.file for d in diags} == {str(p) for p in bad}
    assert len(diags) == 6 + 8


def test_missing_file_is_a_task_format_error(tmp_path: Path):
    with pytest.raises(TaskFormatError) as info:
        load_task(tmp_path / "nope.xml", SPECS)
    assert "cannot read" in str(info.value)
    assert validate_files([tmp_path / "nope.xml"], SPECS)[0].file == str(tmp_path / "nope.xml")


# ----------------------------------------------------------------------------- version, root


def test_wrong_format_version_is_one_clear_error():
    text = mutate('format="1"', 'format="2"')
    [d] = errors_of(text)
    assert "unsupported task format '2'" in d.message and 'format="1"' in d.message
    assert_at(d, text, "<task ")


def test_missing_format_version_is_reported_with_what_to_write():
    text = mutate('<task format="1" ', "<task ")
    d = only(errors_of(text), "format")
    assert 'write format="1"' in d.message
    assert_at(d, text, "<task ")


def test_root_element_must_be_task():
    [d] = errors_of('<?xml version="1.0"?>\n<tsk format="1"/>')
    assert "root element must be <task" in d.message and (d.line, d.col) == (2, 1)


def test_a_composite_fragment_is_not_a_task():
    with pytest.raises(TaskFormatError, match="composite for <include"):
        load_task(DATA / "include_pick.xml", SPECS)


def test_malformed_xml_is_located():
    text = mutate("</hands>", "</hand>")
    [d] = errors_of(text)
    assert "not well-formed XML" in d.message
    assert d.line == text[: text.index("</hand>\n")].count("\n") + 1


# ----------------------------------------------------------------------------- skills, params


def test_unknown_skill_with_did_you_mean_and_the_known_skills():
    text = mutate('skill="lift"', 'skill="lfit"')
    d = only(errors_of(text), "unknown skill 'lfit'")
    assert "(did you mean 'lift'?)" in d.message and "known skills: bimanual_grasp" in d.message
    assert_at(d, text, 'skill="lfit"')


def test_unknown_parameter_with_did_you_mean():
    text = mutate('name="height"', 'name="hieght"')
    d = only(errors_of(text), "no parameter 'hieght'")
    assert "(did you mean 'height'?)" in d.message
    assert_at(d, text, 'name="hieght"')


def test_misspelled_required_parameter_is_not_also_reported_missing():
    text = mutate('<param name="object" value="cube"/>\n      <param name="height"',
                  '<param name="objetc" value="cube"/>\n      <param name="height"')
    diags = errors_of(text)
    assert len(diags) == 1 and "(did you mean 'object'?)" in diags[0].message


def test_missing_required_parameter_says_what_to_add():
    text = mutate('      <param name="object" value="cube"/>\n      <param name="height"',
                  '      <param name="height"')
    d = only(errors_of(text), "needs the parameter 'object'")
    assert '<param name="object" value="..."/>' in d.message
    assert_at(d, text, 'id="lift"')


@pytest.mark.parametrize(
    ("old", "new", "phrase"),
    [
        ('name="height" value="0.15"', 'name="height" value="high"', "expected a number"),
        ('name="height" value="0.15"', 'name="height" value="inf"', "expected a number"),
        ('name="height" value="0.15"', 'name="height" value="1e999"', "too large"),
        ('name="guarded" value="false"', 'name="guarded" value="maybe"', "expected true or false"),
        ('name="offset" value="0 0 0.12"', 'name="offset" value="0 0.12"', "expected 3 numbers"),
        ('name="offset" value="0 0 0.12"', 'name="offset" value="0 0 x"', "expected a number"),
    ],
)
def test_mistyped_parameter_values(old: str, new: str, phrase: str):
    text = mutate(old, new)
    d = only(errors_of(text), phrase)
    assert_at(d, text, new)


def test_integer_parameter_and_range_limits():
    spec = SkillSpec("count", "test skill", (
        ParamSpec("n", "int", "", 1, minimum=1, maximum=5),
        ParamSpec("hand", "hand", default="primary"),
    ))
    specs = {**SPECS, "count": spec}
    base = mutate('skill="release" hand="primary">',
                  'skill="count" hand="primary">\n      <param name="n" value="N"/>')
    for value, phrase in [("2.5", "expected an integer"), ("0", "below its minimum 1"),
                          ("9", "above its maximum 5"), ("1_0", "expected an integer")]:
        text = base.replace('value="N"', f'value="{value}"')
        d = only(errors_of(text, specs), phrase)
        assert_at(d, text, f'value="{value}"')
    task = parse_task_bytes(base.replace('value="N"', 'value="3"').encode(), FILE, specs)
    assert task.state("release").params["n"] == 3


def test_a_parameter_with_choices_takes_only_those_and_all_wrong_ones_are_reported():
    # reach and haptic_grasp declare grasp = auto | top | side (their specs' choices).
    assert SPECS["reach"].param("grasp").choices == ("auto", "top", "side")
    assert SPECS["haptic_grasp"].param("grasp").choices == ("auto", "top", "side")
    text = mutate('<param name="offset" value="0 0 0.12"/>',
                  '<param name="offset" value="0 0 0.12"/>\n        '
                  '<param name="grasp" value="sidee"/>')
    text = mutate('<param name="object" value="cube"/>\n        <on outcome="success" '
                  'goto="picked"/>', '<param name="object" value="cube"/>\n        '
                  '<param name="grasp" value="Top"/>\n        <on outcome="success" '
                  'goto="picked"/>', text)
    text = mutate('<param name="offset" value="0 0 0.2"/>',
                  '<param name="offset" value="0 0 0.2"/>\n      '
                  '<param name="grasp" value="diagonal"/>', text)
    diags = errors_of(text)
    assert len(diags) == 3, "\n".join(map(str, diags))
    for snippet, skill, tail in [
            ('value="sidee"', "reach", " (did you mean 'side'?)"),
            ('value="Top"', "haptic_grasp", " (did you mean 'top'?)"),
            ('value="diagonal"', "reach", "")]:
        value = snippet.split('"')[1]
        d = only(diags, f"'{value}'")
        assert_at(d, text, snippet)
        state = {"sidee": "approach", "Top": "grasp", "diagonal": "carry"}[value]
        assert d.message == (f"state '{state}': parameter 'grasp' of skill '{skill}': "
                             f"'{value}' is not one of its values: auto, top, side{tail}"), d
    # Each choice loads, and the default is the first.
    for value in ("auto", "top", "side"):
        ok = mutate('<param name="offset" value="0 0 0.12"/>',
                    f'<param name="offset" value="0 0 0.12"/><param name="grasp" '
                    f'value="{value}"/>')
        states = dict(parse_task_bytes(ok.encode(), FILE, SPECS).walk())
        assert states["pick/approach"].params["grasp"] == value
    states = dict(parse_task_bytes(PICK.encode(), FILE, SPECS).walk())
    assert states["pick/grasp"].params["grasp"] == "auto"


def test_validate_exits_2_on_a_value_outside_the_choices(tmp_path: Path, capsys):
    from forethought.architecture.cli import main

    text = mutate('<param name="object" value="cube"/>\n        <on outcome="success" '
                  'goto="picked"/>', '<param name="object" value="cube"/>\n        '
                  '<param name="grasp" value="sideways"/>\n        <on outcome="success" '
                  'goto="picked"/>')
    path = tmp_path / "task.xml"
    path.write_text(text, encoding="utf-8")
    assert main(["validate", str(path)]) == 2
    line, col = start_tag_pos(text, 'value="sideways"')
    assert capsys.readouterr().err.strip() == (
        f"{path}:{line}:{col}: state 'grasp': parameter 'grasp' of skill 'haptic_grasp': "
        "'sideways' is not one of its values: auto, top, side (did you mean 'side'?)")


def test_choices_are_checked_where_a_spec_declares_them():
    with pytest.raises(ValueError, match="parameter 'mode': choices: expected only on type "
                                         "'str', got type 'float'"):
        ParamSpec("mode", "float", "", 1.0, choices=("a",))
    with pytest.raises(ValueError, match="parameter 'mode': default: expected one of a, b, "
                                         "got 'c'"):
        ParamSpec("mode", "str", "", "c", choices=("a", "b"))
    with pytest.raises(ValueError, match="expected distinct non-empty strings"):
        ParamSpec("mode", "str", "", "a", choices=("a", "a"))


def test_duplicate_parameter():
    text = mutate('<param name="height" value="0.15"/>',
                  '<param name="height" value="0.15"/><param name="height" value="0.2"/>')
    d = only(errors_of(text), "parameter 'height' is given twice")
    assert_at(d, text, 'value="0.2"')


def test_hand_is_an_attribute_not_a_param():
    text = mutate('<param name="height" value="0.15"/>',
                  '<param name="height" value="0.15"/>\n      <param name="hand" value="primary"/>')
    d = only(errors_of(text), "give the hand as the state's attribute")
    assert_at(d, text, 'name="hand"')


def test_unknown_hand_role_in_a_state():
    text = mutate('<state id="lift" skill="lift" hand="primary">',
                  '<state id="lift" skill="lift" hand="primry">')
    d = only(errors_of(text), "unknown hand role 'primry'")
    assert "(did you mean 'primary'?)" in d.message and "<hands>" in d.message
    assert_at(d, text, 'hand="primry"')


def test_default_hand_must_be_declared():
    text = PICK.replace(' hand="primary"', "").replace('role="primary"', 'role="left"')
    text = text.replace('<holding object="cube"/>', '<holding object="cube" hand="left"/>')
    diags = errors_of(text)
    assert len(diags) == 8  # one per state; the <holding hand="left"> is fine
    for d in diags:
        assert "unknown hand role 'primary'" in d.message
        assert "the skill's default; add a hand attribute" in d.message


def test_hand_attribute_on_a_skill_without_hand():
    spec = SkillSpec("wait", "test skill", (ParamSpec("duration", "float", "s", 1.0),))
    text = mutate('skill="release" hand="primary"', 'skill="wait" hand="primary"')
    d = only(errors_of(text, {**SPECS, "wait": spec}), "takes no hand")
    assert_at(d, text, 'skill="wait"')


@pytest.mark.parametrize(
    ("old", "new", "phrase"),
    [
        ('name="target" value="goal"', 'name="target" value="gaol"',
         "unknown target 'gaol' (did you mean 'goal'?)"),
        ('name="object" value="cube"', 'name="object" value="goal"',
         "'goal' is a marker, not an object"),
        ('name="object" value="cube"', 'name="object" value="cuub"',
         "unknown object 'cuub' (did you mean 'cube'?)"),
    ],
)
def test_unknown_scene_names_in_params(old: str, new: str, phrase: str):
    text = mutate(old, new)
    d = only(errors_of(text), phrase)
    assert_at(d, text, new)


def test_marker_parameter_refuses_an_object():
    spec = SkillSpec("point", "test skill", (ParamSpec("at", "marker"),
                                             ParamSpec("hand", "hand", default="primary")))
    text = mutate('skill="release" hand="primary">',
                  'skill="point" hand="primary">\n      <param name="at" value="cube"/>')
    d = only(errors_of(text, {**SPECS, "point": spec}), "'cube' is an object, not a marker")
    assert_at(d, text, 'name="at"')


# ----------------------------------------------------------------------------- transitions


def test_transition_to_undefined_state_with_did_you_mean():
    text = mutate('goto="put_down"', 'goto="put_dwon"')
    diags = errors_of(text)
    d = only(diags, "undefined state 'put_dwon' (did you mean 'put_down'?)")
    assert_at(d, text, 'goto="put_dwon"')
    assert len(diags) == 1, "a typo must not also make put_down 'unreachable'"


def test_transition_into_another_machine_explains_composites():
    text = mutate('<on outcome="success" goto="lift"/>', '<on outcome="success" goto="grasp"/>')
    d = only(errors_of(text), "undefined state 'grasp'")
    assert "is in pick" in d.message and "final states" in d.message
    assert_at(d, text, 'goto="grasp"/>\n      <on outcome="failure" goto="failed"/>\n    </comp')


def test_unreachable_state():
    text = mutate('<on outcome="success" goto="retreat"/>', '<on outcome="success" goto="done"/>')
    d = only(errors_of(text), "state 'retreat' is unreachable")
    assert_at(d, text, 'id="retreat"')


def test_state_without_path_to_a_final_state():
    # release <-> retreat with no way out (and so 'done' is never reached).
    text = mutate('<on outcome="success" goto="done"/>\n      '
                  '<on outcome="failure" goto="failed"/>',
                  '<on outcome="success" goto="release"/>\n      '
                  '<on outcome="failure" goto="release"/>')
    text = mutate('<on outcome="success" goto="retreat"/>\n      <on outcome="failure" '
                  'goto="failed"/>', '<on outcome="success" goto="retreat"/>\n      '
                  '<on outcome="failure" goto="retreat"/>', text)
    diags = errors_of(text)
    for sid in ("release", "retreat"):
        d = only(diags, f"state '{sid}' can never reach a final state")
        assert "retreat" in d.message and "release" in d.message
        assert_at(d, text, f'<state id="{sid}"')
    only(diags, "state 'done' is unreachable")
    assert len(diags) == 3


def test_duplicate_state_id_in_one_machine():
    text = mutate('<state id="carry"', '<state id="lift"')
    d = only(errors_of(text), "duplicate state id 'lift'")
    assert_at(d, text, '<state id="lift"', nth=1)


def test_same_id_in_different_machines_is_allowed():
    # 'failed' is a final state of the composite 'pick' and of the task.
    task = parse_task_bytes(PICK.encode(), FILE, SPECS)
    paths = [p for p, _ in task.walk()]
    assert "pick/failed" in paths and "failed" in paths


def test_undefined_initial_state():
    text = mutate('<composite id="pick" initial="approach">',
                  '<composite id="pick" initial="aproach">')
    d = only(errors_of(text), "initial state 'aproach' of composite 'pick' is not defined")
    assert "(did you mean 'approach'?)" in d.message
    assert_at(d, text, '<composite id="pick"')


def test_transition_on_an_outcome_the_skill_does_not_declare():
    text = mutate('<on outcome="failure" goto="failed"/>\n    </state>\n\n    <!-- Over',
                  '<on outcome="failure" goto="failed"/>\n      '
                  '<on outcome="slipped" goto="failed"/>\n    </state>\n\n    <!-- Over')
    d = only(errors_of(text), "skill 'lift' has no outcome 'slipped'")
    assert "its outcomes are success, failure" in d.message
    assert_at(d, text, 'outcome="slipped"')


def test_transition_on_an_outcome_the_composite_never_ends_with():
    text = mutate('<final id="failed" outcome="failure"/>\n      <on',
                  '<final id="failed" outcome="failure"/>\n      '
                  '<on outcome="contact" goto="failed"/>\n      <on')
    d = only(errors_of(text), "composite 'pick' never ends with outcome 'contact'")
    assert_at(d, text, 'outcome="contact" goto="failed"/>\n      <on')


def test_missing_transition_for_a_declared_outcome():
    text = mutate('<on outcome="contact" goto="failed"/>\n      '
                  '<on outcome="failure" goto="failed"/>\n    </state>\n\n    <state id="put_down"',
                  '<on outcome="failure" goto="failed"/>\n    </state>\n\n    <state id="put_down"')
    d = only(errors_of(text), "state 'carry' has no transition for outcome 'contact'")
    assert '<on outcome="contact"' in d.message
    assert_at(d, text, '<state id="carry"')


def test_missing_transition_of_a_composite():
    text = mutate('<on outcome="failure" goto="failed"/>\n    </composite>', "</composite>")
    d = only(errors_of(text), "state 'pick' has no transition for outcome 'failure'")
    assert_at(d, text, '<composite id="pick"')


def test_duplicate_transition():
    text = mutate('<on outcome="success" goto="carry"/>',
                  '<on outcome="success" goto="carry"/><on outcome="success" goto="failed"/>')
    d = only(errors_of(text), "two transitions for outcome 'success'")
    assert_at(d, text, '<on outcome="success" goto="failed"/>')


def test_composite_without_final_state():
    text = mutate('<final id="picked" outcome="success"/>\n      '
                  '<final id="failed" outcome="failure"/>\n', "")
    text = text.replace('goto="picked"', 'goto="approach"', 1)
    diags = errors_of(text)
    d = only(diags, "composite 'pick' has no final state")
    assert_at(d, text, '<composite id="pick"')


# ----------------------------------------------------------------------------- conditions


@pytest.mark.parametrize(
    ("old", "new", "phrase"),
    [
        ('<at object="cube" target="goal"', '<at object="cube" target="gol"',
         "unknown target 'gol' (did you mean 'goal'?)"),
        ('<holding object="cube" hand="primary"/>', '<holding object="cube" hand="right"/>',
         "unknown hand role 'right'"),
        ('<holding object="cube" hand="primary"/>', '<contact object="cube" with="tabel"/>',
         "(did you mean 'table'?)"),
        ('<holding object="cube" hand="primary"/>', '<lifted object="cub"/>',
         "unknown object 'cub'"),
    ],
)
def test_unknown_names_in_conditions(old: str, new: str, phrase: str):
    text = mutate(old, new)
    d = only(errors_of(text), phrase)
    assert_at(d, text, new.split(" ")[0] + " ")


def test_condition_structure_is_checked():
    text = mutate("<not><holding", "<not><gripper_closed/><holding")
    d = only(errors_of(text), "<not> takes exactly one condition")
    assert_at(d, text, '<holding object="cube"')
    text = mutate('<at object="cube"', '<near object="cube"')
    d = only(errors_of(text), "<near> is not allowed here")
    assert_at(d, text, "<near ")


# ----------------------------------------------------------------------------- scene


def test_scene_mistakes():
    cases = [
        ('size="0.05 0.05 0.05"', 'size="0.05 0.05"', "the size of a box is"),
        ('size="0.05 0.05 0.05"', 'size="0.05 -0.05 0.05"', "every size must be positive"),
        ('color="0.8 0.2 0.2 1"', 'color="0.8 0.2 2 1"', "must be in [0, 1]"),
        ('mass="0.1"', 'mass="-0.1"', "attribute 'mass': '-0.1' is not valid"),
        ('shape="box"', 'shape="bx"', "attribute 'shape': 'bx' is not valid"),
        ('<marker name="goal"', '<marker name="cube"', "duplicate scene name 'cube'"),
        ('<marker name="goal"', '<marker name="table"', "reserved for the table top"),
    ]
    for old, new, phrase in cases:
        text = mutate(old, new)
        d = only(errors_of(text), phrase)
        assert_at(d, text, new)


def test_duplicate_hand_role():
    text = mutate('<hand role="primary"/>', '<hand role="primary"/><hand role="primary"/>')
    d = only(errors_of(text), "hand role 'primary' is declared twice")
    assert_at(d, text, '<hand role="primary"/>', nth=1)


# ----------------------------------------------------------------------------- schema


def test_schema_error_on_a_multiline_start_tag_points_at_its_first_line():
    text = mutate('mass="0.1" friction="1.0"', 'mass="0.1" friction="rough"')
    d = only(errors_of(text), "attribute 'friction': 'rough' is not valid")
    assert "a number of at least 0" in d.message
    assert_at(d, text, '<object name="cube"')  # the tag spans two lines


def test_unknown_element_and_attribute_suggest_names():
    text = mutate("<success>", "<sucess>").replace("</success>", "</sucess>")
    d = only(errors_of(text), "<sucess> is not allowed here")
    assert "(did you mean 'success'?)" in d.message
    text = mutate('<final id="done" outcome="success"/>', '<final id="done" outcom="success"/>')
    d = only(errors_of(text), "no attribute 'outcom' (did you mean 'outcome'?)")
    assert_at(d, text, 'outcom="success"')


def test_missing_required_attribute_and_element():
    text = mutate('<on outcome="success" goto="carry"/>', '<on outcome="success"/>')
    d = only(errors_of(text), "'goto'")
    assert_at(d, text, '<on outcome="success"/>')
    text = mutate('<hands>\n    <hand role="primary"/>\n  </hands>', "")
    [d] = errors_of(text)  # and not also one per state for its now undeclared hand
    assert d.message.startswith("<task> needs a <hands> element; add <hands><hand")
    assert_at(d, text, "<task ")


def test_text_where_none_is_allowed():
    text = mutate('<state id="lift" skill="lift" hand="primary">',
                  '<state id="lift" skill="lift" hand="primary">oops')
    [d] = errors_of(text)
    assert d.message == "text is not allowed inside <state>; remove it (or put it in " \
        "<description>)"
    assert_at(d, text, 'id="lift"')

