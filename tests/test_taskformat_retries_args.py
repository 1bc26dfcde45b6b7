"""Format additions of issue 7: bounded transitions and includes with arguments.

Each mistake is located at the start tag it is about (computed from the text).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest_taskformat import skill_specs
from test_taskformat_errors import assert_at, errors_of, mutate, only, start_tag_pos

from forethought.architecture.interfaces.errors import TaskFormatError
from forethought.architecture.taskformat import load_task

SPECS = skill_specs()
EPISODES = Path(__file__).parent / "data" / "episodes"

LIFT_FAIL = '<state id="lift" skill="lift" hand="primary">'


def bounded(attrs: str) -> str:
    """pick_and_place with the lift's failure transition given ``attrs``."""
    old = '''      <param name="height" value="0.15"/>
      <on outcome="success" goto="carry"/>
      <on outcome="failure" goto="failed"/>'''
    new = f'''      <param name="height" value="0.15"/>
      <on outcome="success" goto="carry"/>
      <on outcome="failure" goto="pick" {attrs}/>'''
    return mutate(old, new)


# ----------------------------------------------------------------------------- bounded


def test_a_bounded_transition_is_loaded_with_its_bound():
    from forethought.architecture.taskformat import parse_task_bytes

    task = parse_task_bytes(bounded('max="3" exhausted="failed"').encode(), "t.xml", SPECS)
    t = task.state("lift").transition("failure")
    assert (t.target, t.max, t.exhausted) == ("pick", 3, "failed")
    # Unbounded transitions stay unbounded.
    assert task.state("lift").transition("success").max is None


@pytest.mark.parametrize("attrs, phrase", [
    ('max="3"', "needs the attribute 'exhausted'"),
    ('exhausted="failed"', "attribute 'exhausted' needs 'max'"),
    ('max="0" exhausted="failed"', "expected an integer of at least 1"),
    ('max="-2" exhausted="failed"', "expected an integer of at least 1"),
    ('max="three" exhausted="failed"', "expected an integer of at least 1"),
    ('max="2.5" exhausted="failed"', "expected an integer of at least 1"),
])
def test_a_bound_needs_a_positive_max_and_an_exhausted_target(attrs, phrase):
    text = bounded(attrs)
    d = only(errors_of(text), phrase)
    assert_at(d, text, 'goto="pick"')


def test_an_undefined_exhausted_target_is_located_with_did_you_mean():
    text = bounded('max="2" exhausted="faild"')
    diags = errors_of(text)
    d = only(diags, "exhausted target (after max=2) to undefined state 'faild'")
    assert "did you mean 'failed'?" in d.message
    assert_at(d, text, 'goto="pick"')
    assert len(diags) == 1, diags  # the typo is not also blamed as a state that cannot end


def test_an_exhausted_target_must_be_in_the_same_machine():
    text = bounded('max="2" exhausted="grasp"')
    d = only(errors_of(text), "exhausted target (after max=2) to undefined state 'grasp'")
    assert "'grasp' is in pick" in d.message


def test_the_exhausted_edge_lets_a_loop_end():
    # A loop whose only way out is the exhausted target is no "trap": it loads.
    old = ('<state id="retreat" skill="retreat" hand="primary">\n'
           '      <on outcome="success" goto="done"/>\n'
           '      <on outcome="failure" goto="failed"/>')
    new = ('<state id="retreat" skill="retreat" hand="primary">\n'
           '      <on outcome="success" goto="retreat"/>\n'
           '      <on outcome="failure" goto="retreat" max="2" exhausted="done"/>')
    text = mutate(old, new)
    from forethought.architecture.taskformat import parse_task_bytes

    assert parse_task_bytes(text.encode(), "t.xml", SPECS).state("lift") is not None


# ----------------------------------------------------------------------------- arguments


def test_one_fragment_for_two_objects():
    task = load_task(EPISODES / "pick_two.xml", SPECS)
    a, b = task.state("move_a"), task.state("move_b")
    grasp_a = next(s for p, s in task.walk() if p == "move_a/pick/grasp")
    grasp_b = next(s for p, s in task.walk() if p == "move_b/pick/grasp")
    assert grasp_a.params["object"] == "cube_a" and grasp_b.params["object"] == "cube_b"
    carry = {p: s.params["target"] for p, s in task.walk() if p.endswith("/carry")}
    assert carry == {"move_a/carry": "goal_a", "move_b/carry": "goal_b"}
    # The default of the third argument, and the fragment's bounded transition.
    assert {s.params["hand"] for p, s in task.walk() if s.kind == "action"} == {"primary"}
    pick = next(c for c in a.children if c.id == "pick")
    t = pick.transition("failure")
    assert (t.target, t.max, t.exhausted) == ("back_off", 2, "failed")
    assert a.children[0].loc.file == b.children[0].loc.file == str(EPISODES / "move_object.xml")


FRAGMENT = '''<composite format="1" id="grab" initial="g">
  <arg name="object"/>
  <arg name="hand" default="primary"/>
  <state id="g" skill="haptic_grasp" hand="${hand}">
    <param name="object" value="${object}"/>
    <on outcome="success" goto="ok"/>
    <on outcome="failure" goto="no"/>
  </state>
  <final id="ok" outcome="success"/>
  <final id="no" outcome="failure"/>
</composite>
'''


def _task(include: str) -> str:
    return ('<task format="1" name="t">\n'
            '  <hands><hand role="primary"/></hands>\n'
            '  <scene><object name="cube" shape="box" size="0.05 0.05 0.05" mass="0.1"'
            ' position="0 0 0.025"/></scene>\n'
            '  <states initial="grab">\n'
            f'    {include}\n'
            '    <final id="done" outcome="success"/>\n'
            '    <final id="failed" outcome="failure"/>\n'
            '  </states>\n</task>\n')


ON = '<on outcome="success" goto="done"/><on outcome="failure" goto="failed"/>'


def load_pair(tmp_path: Path, include: str, fragment: str = FRAGMENT):
    (tmp_path / "frag.xml").write_text(fragment)
    text = _task(include)
    (tmp_path / "task.xml").write_text(text)
    with pytest.raises(TaskFormatError) as info:
        load_task(tmp_path / "task.xml", SPECS)
    return text, info.value.diagnostics


def test_an_unknown_argument_is_located_with_did_you_mean(tmp_path: Path):
    text, diags = load_pair(tmp_path, f'<include href="frag.xml"><arg name="objct" value="cube"/>'
                            f'<arg name="object" value="cube"/>{ON}</include>')
    [d] = diags
    assert "the fragment has no argument 'objct' (did you mean 'object'?)" in d.message
    assert "its arguments are: object, hand" in d.message
    assert (Path(d.file).name, d.line, d.col) == ("task.xml", *start_tag_pos(text, 'name="objct"'))


def test_a_missing_argument_is_located_at_the_include(tmp_path: Path):
    text, diags = load_pair(tmp_path, f'<include href="frag.xml">{ON}</include>')
    [d] = diags
    assert "the fragment needs the argument 'object'" in d.message
    assert (Path(d.file).name, d.line, d.col) == ("task.xml", *start_tag_pos(text, "<include"))


def test_an_argument_given_twice_is_an_error(tmp_path: Path):
    _, diags = load_pair(tmp_path, f'<include href="frag.xml"><arg name="object" value="cube"/>'
                         f'<arg name="object" value="cube"/>{ON}</include>')
    [d] = diags
    assert "argument 'object' is given twice" in d.message


def test_an_undeclared_reference_in_the_fragment_is_located_there(tmp_path: Path):
    fragment = FRAGMENT.replace('value="${object}"', 'value="${obj}"')
    _, diags = load_pair(tmp_path, f'<include href="frag.xml"><arg name="object" value="cube"/>'
                         f'{ON}</include>', fragment)
    [d] = diags
    assert Path(d.file).name == "frag.xml" and (d.line, d.col) == (5, 5)
    assert "'${obj}' is not an argument of this fragment (did you mean 'object'?)" in d.message


def test_a_problem_after_substitution_names_the_include_and_its_arguments(tmp_path: Path):
    text, diags = load_pair(tmp_path, f'<include href="frag.xml" id="grab">'
                            f'<arg name="object" value="cueb"/>{ON}</include>')
    [d] = diags
    assert Path(d.file).name == "frag.xml" and (d.line, d.col) == (5, 5)
    assert "unknown object 'cueb' (did you mean 'cube'?)" in d.message
    line, col = start_tag_pos(text, "<include")
    assert d.message.endswith(f"(in 'grab', included at {tmp_path / 'task.xml'}:{line}:{col} "
                              "with object=cueb, hand=primary)")


def test_dollar_dollar_is_a_dollar_and_an_unclosed_reference_is_an_error(tmp_path: Path):
    fragment = FRAGMENT.replace('<state id="g"', '<state id="g$$"')
    _, diags = load_pair(tmp_path, f'<include href="frag.xml"><arg name="object" value="cube"/>'
                         f'{ON}</include>', fragment)
    # "g$" is not a name: the schema says so, about the substituted value.
    assert any("'g$' is not valid" in d.message for d in diags), diags
    fragment = FRAGMENT.replace('value="${object}"', 'value="${object"')
    _, diags = load_pair(tmp_path, f'<include href="frag.xml"><arg name="object" value="cube"/>'
                         f'{ON}</include>', fragment)
    [d] = diags
    assert "'${' is not closed" in d.message


def test_include_cycles_with_arguments_stay_an_error(tmp_path: Path):
    fragment = ('<composite format="1" id="f" initial="again">\n  <arg name="object"/>\n'
                '  <include href="frag.xml" id="again"><arg name="object" value="${object}"/>'
                '<on outcome="success" goto="ok"/></include>\n'
                '  <final id="ok" outcome="success"/>\n</composite>\n')
    _, diags = load_pair(tmp_path, f'<include href="frag.xml" id="grab">'
                         f'<arg name="object" value="cube"/>{ON}</include>', fragment)
    assert any("include cycle: task.xml -> frag.xml -> frag.xml" in d.message for d in diags), \
        diags
