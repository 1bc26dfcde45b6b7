"""Two-hand skills: hand ports in the task format, the compiler's arms, substitution, conditions.

Fast (no physics): the loader's reading of ``hands="a b"`` and its located
errors, the compiler mapping ports to distinct arms (and refusing one arm for
two ports), the capability error of a two-hand task on one arm, the one-arm
substitution of regrasp with mapped parameters on panda and iiwa_wsg50, the
CLI exit codes, and ``holding`` by two hands.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from forethought.architecture.cli import main
from forethought.architecture.compiler import compile_task
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.embodiment_info import with_roles
from forethought.architecture.interfaces import (
    Condition,
    GripperSpec,
    Params,
    ParamSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.errors import (
    CompileError,
    EmbodimentError,
    SkillError,
    TaskFormatError,
)
from forethought.architecture.taskformat import load_task, parse_task_bytes
from forethought.statemachines import task_path
from forethought.world_model.conditions import WorldView, evaluate

HEAD = """<?xml version="1.0"?>
<task format="1" name="t">
  <hands><hand role="left"/><hand role="right"/></hands>
  <scene>
    <object name="bar" shape="box" size="0.05 0.3 0.06" mass="0.5" position="0.15 0.1 0.03"/>
  </scene>
  <states initial="a">
"""
TAIL = """
    <final id="done" outcome="success"/>
    <final id="failed" outcome="failure"/>
  </states>
</task>
"""


def one_state(attrs: str, skill: str = "bimanual_grasp") -> bytes:
    return (HEAD + f"""    <state id="a" skill="{skill}" {attrs}>
      <param name="object" value="bar"/>
      <on outcome="success" goto="done"/>
      <on outcome="failure" goto="failed"/>
    </state>""" + TAIL).encode()


def errors(data: bytes) -> list[str]:
    with pytest.raises(TaskFormatError) as e:
        parse_task_bytes(data, "t.xml")
    return [str(d) for d in e.value.diagnostics]


# ----------------------------------------------------------------------------- task format


def test_hands_name_one_role_per_port_in_the_specs_order():
    t = parse_task_bytes(one_state('hands="right left"'), "t.xml")
    s = t.state("a")
    assert (s.params["first"], s.params["second"]) == ("right", "left")
    assert "hand" not in s.params


@pytest.mark.parametrize("attrs, expected", [
    ('hands="left right left"', "t.xml:8:5: state 'a': skill 'bimanual_grasp' uses 2 hands "
     "(first, second): hands=\"left right left\" names 3 role(s); expected 2"),
    ('hands="left rihgt"', "t.xml:8:5: state 'a': unknown hand role 'rihgt' (did you mean "
     "'right'?)"),
    ('hands="left left"', "t.xml:8:5: state 'a': skill 'bimanual_grasp' uses 2 hands (first, "
     "second): hand role 'left' is given for two ports"),
    ('hand="left"', "t.xml:8:5: state 'a': skill 'bimanual_grasp' uses 2 hands (first, "
     "second): name one hand role for each with hands=\"<first> <second>\" instead of "
     "hand=\"left\""),
])
def test_bad_hands_are_located_with_what_to_write(attrs, expected):
    assert any(m.startswith(expected) for m in errors(one_state(attrs))), errors(one_state(attrs))


def test_a_single_role_is_refused_by_the_schema_with_its_line():
    msgs = errors(one_state('hands="left"'))
    assert any(m.startswith("t.xml:8:5:") and "hands" in m for m in msgs), msgs


def test_hands_on_a_one_hand_skill_says_use_hand():
    msgs = errors(one_state('hands="left right"', skill="lift"))
    assert any(m.startswith("t.xml:8:5: state 'a': skill 'lift' uses one hand; write "
                            "hand=\"...\" instead of hands=\"left right\"") for m in msgs), msgs


def test_holding_by_two_hands_reads_as_all_of_one_per_hand():
    data = one_state('hands="left right"').replace(
        b"</task>", b"""<success><holding object="bar" hands="left right"/></success></task>""")
    cond = parse_task_bytes(data, "t.xml").success
    assert cond is not None and cond.kind == "all"
    assert [(c.kind, c.args["hand"]) for c in cond.children] == [("holding", "left"),
                                                                 ("holding", "right")]
    bad = data.replace(b'hands="left right"/>', b'hands="left rihgt"/>')
    assert any("rihgt" in m and "did you mean 'right'" in m for m in errors(bad))


# ----------------------------------------------------------------------------- compiler


def test_the_compiler_maps_both_ports_to_distinct_arms_and_shows_them():
    t = load_task(task_path("bimanual_carry"))
    ct = compile_task(t, load_embodiment("dual_panda"))
    cs = ct.states["grasp"]
    assert cs.hand_arms == (("first", "left"), ("second", "right"))
    assert cs.arms == ("left", "right") and cs.arm == "left"
    assert "grasp: bimanual_grasp @first=left second=right" in ct.render()


def test_two_ports_on_one_arm_is_a_compile_error_naming_the_state():
    t = load_task(task_path("bimanual_carry"))
    emb = with_roles(load_embodiment("dual_panda"), ["right=left"])
    with pytest.raises(CompileError) as e:
        compile_task(t, emb)
    msgs = [str(d) for d in e.value.diagnostics]
    assert any(":31:5: state 'grasp' (bimanual_grasp): hands first='left', second='right' "
               "all map to arm 'left'" in m for m in msgs), msgs


def test_a_two_hand_task_on_one_arm_names_state_line_and_capability():
    t = load_task(task_path("bimanual_carry"))
    with pytest.raises(CompileError) as e:
        compile_task(t, load_embodiment("panda"))
    msgs = [str(d) for d in e.value.diagnostics]
    f = str(task_path("bimanual_carry"))
    assert (f"{f}:31:5: state 'grasp' (bimanual_grasp) needs 2 arms (capability 'arms>=2'); "
            "embodiment 'panda' has 1") in msgs
    assert any(m.startswith(f"{f}:38:5: state 'lift' (bimanual_lift) needs 2 arms") for m in msgs)
    assert any(m.startswith(f"{f}:45:5: state 'carry' (bimanual_transport) needs 2 arms")
               for m in msgs)


def test_cli_validate_and_compile_exit_codes(capsys):
    assert main(["validate", str(task_path("bimanual_carry")), str(task_path("handover")),
                 str(task_path("pick_then_carry"))]) == 0
    assert main(["compile", "bimanual_carry", "--embodiment", "dual_panda"]) == 0
    assert main(["compile", "pick_then_carry", "--embodiment", "dual_panda"]) == 0
    capsys.readouterr()
    # One hand, then two: the first two-hand state is the located error.
    assert main(["compile", "pick_then_carry", "--embodiment", "panda"]) == 2
    assert "pick_then_carry.xml:95:5: state 'grasp_both' (bimanual_grasp) needs 2 arms " \
           "(capability 'arms>=2'); embodiment 'panda' has 1" in capsys.readouterr().err
    assert main(["compile", "bimanual_carry", "--embodiment", "panda"]) == 2
    err = capsys.readouterr().err
    assert "bimanual_carry.xml:31:5: state 'grasp' (bimanual_grasp) needs 2 arms (capability " \
           "'arms>=2'); embodiment 'panda' has 1" in err


@pytest.mark.parametrize("robot, arm", [("panda", "arm"), ("iiwa_wsg50", "arm")])
def test_handover_on_one_arm_compiles_through_the_declared_substitution(robot, arm, capsys):
    ct = compile_task(load_task(task_path("handover")), load_embodiment(robot))
    steps = {p: cs for p, cs in ct.states.items() if p.startswith("handover/")}
    assert [cs.implementation for cs in steps.values()] == [
        "place", "release", "retreat", "reach", "reach", "haptic_grasp", "lift"]
    place = steps["handover/1_place"].state.params
    assert (place["target"], place["object"]) == ("regrasp_spot", "column")
    approach = steps["handover/4_reach"].state.params
    assert approach["target"] == "column"
    np.testing.assert_allclose(approach["offset"], (0.0, 0.0, 0.12))
    assert steps["handover/7_lift"].state.params["height"] == 0.1
    assert all(cs.arm == arm for cs in steps.values())
    assert main(["compile", "handover", "--embodiment", robot]) == 0
    assert "regrasp substituted: place -> release" in capsys.readouterr().out


def test_a_substitution_naming_what_the_state_lacks_is_located(tmp_path: Path):
    emb = load_embodiment("panda")
    steps = ({"skill": "place", "target": "$drop_here", "object": "$object"},
             {"skill": "lift", "object": "$object", "height": "high"})
    emb = dataclasses.replace(emb, substitutions={"regrasp": ("place", "lift")},
                              substitution_params={"regrasp": steps})
    with pytest.raises(CompileError) as e:
        compile_task(load_task(task_path("handover")), emb)
    msgs = [str(d) for d in e.value.diagnostics]
    assert any("state 'handover' (regrasp, substituted by place -> lift on 'panda'): step 1 "
               "(place): parameter 'target' = \"$drop_here\": the state gives no 'drop_here'"
               in m for m in msgs), msgs
    assert any("step 2 (lift): parameter 'height' = \"high\":" in m for m in msgs), msgs


def test_substitution_steps_may_be_tables_in_the_embodiment_file(tmp_path: Path):
    text = Path(load_embodiment("panda").source).read_text()
    text = text.replace("[substitutions]", "[substitutions]\nodd = [\"place\", 3]")
    bad = tmp_path / "p.toml"
    bad.write_text(text.replace('urdf = "pybullet_data:', 'urdf = "pybullet_data:'))
    with pytest.raises(EmbodimentError) as e:
        load_embodiment(str(bad))
    assert any("substitutions.odd[1]: expected a skill name or an inline table" in str(d)
               for d in e.value.diagnostics)
    spec = load_embodiment("panda")
    assert spec.substitution_params["regrasp"][0] == {"target": "$set_down",
                                                      "object": "$object", "hand": "$giver"}


# ----------------------------------------------------------------------------- ports


def test_hand_ports_arrive_as_roles_and_may_not_clash_with_parameters():
    spec = SkillSpec("two", "", (ParamSpec("object", "object"),), hands=("giver", "taker"))
    p = Params(spec, {"object": "bar", "giver": "left", "taker": "right"})
    assert (p.giver, p.taker) == ("left", "right")
    with pytest.raises(SkillError, match="hand port 'taker': expected a hand role"):
        Params(spec, {"object": "bar", "giver": "left"})
    with pytest.raises(ValueError, match="clash with a parameter"):
        SkillSpec("bad", "", (ParamSpec("giver", "str"),), hands=("giver", "taker"))
    with pytest.raises(ValueError, match="two or more distinct"):
        SkillSpec("bad", "", (), hands=("only",))


# ----------------------------------------------------------------------------- conditions


def _view(tactile_right: tuple[float, float]) -> WorldView:
    g = GripperSpec(name="g", arm="", type="parallel", joints=("a", "b"), finger_links=("a", "b"),
                    tactile_links=("a", "b"), max_width=0.08, min_width=0.0, max_force=40.0,
                    max_speed=0.1)
    return WorldView(
        positions={"bar": (0.15, 0.1, 0.08)}, visible={"bar": True},
        extents={"bar": (0.05, 0.30, 0.06)}, start_z={"bar": 0.03}, markers={},
        gripper_width={"left": 0.05, "right": 0.05},
        tactile={"left": (8.0, 8.0), "right": tactile_right},
        roles={"left": "left", "right": "right"},
        grippers={"left": dataclasses.replace(g, arm="left"),
                  "right": dataclasses.replace(g, arm="right")},
        # The tips at the bar's two ends, 13 cm from its centre: held by each all the same.
        tips={"left": (0.15, 0.23, 0.08), "right": (0.15, -0.03, 0.08)})


def test_a_long_object_held_at_its_two_ends_is_held_by_both_hands():
    both = Condition("all", {}, (Condition("holding", {"object": "bar", "hand": "left"}),
                                 Condition("holding", {"object": "bar", "hand": "right"})))
    assert evaluate(both, _view((8.0, 8.0)))
    assert not evaluate(both, _view((0.0, 0.0))), "the right hand let go"
    far = dataclasses.replace(_view((8.0, 8.0)), tips={"left": (0.15, 0.5, 0.08),
                                                       "right": (0.15, -0.03, 0.08)})
    assert not evaluate(both, far), "a tip 25 cm beyond the bar's end holds nothing"
