"""Reachability up front: located warnings for targets out of reach, and arm="any".

The tasks are written here from the shipped pick_and_place, with the cube (and
goal) moved; the robots are the shipped ones.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from forethought.architecture.bench_grid import far_panda_config
from forethought.architecture.cli import main
from forethought.architecture.compiler import compile_task, reachability_warnings
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.reachability import arm_reaches
from forethought.architecture.taskformat import load_task
from forethought.statemachines import shipped_tasks, task_path

PICK = task_path("pick_and_place").read_text(encoding="utf-8")
CUBE = 'position="0.1 0.0 0.025"'
GOAL = 'position="0.1 0.25 0"'


def write(tmp_path: Path, cube: tuple[float, float], goal: tuple[float, float] = (0.1, 0.25),
          any_arm: bool = False, name: str = "t.xml") -> Path:
    text = PICK.replace(CUBE, f'position="{cube[0]} {cube[1]} 0.025"')
    text = text.replace(GOAL, f'position="{goal[0]} {goal[1]} 0"')
    if any_arm:
        text = text.replace('<hand role="primary"/>', '<hand role="primary" arm="any"/>')
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def dual():
    return load_embodiment("dual_panda")


def line_of(path: Path, snippet: str) -> int:
    text = path.read_text()
    return text.count("\n", 0, text.index(snippet)) + 1


# ----------------------------------------------------------------------------- the reach


@pytest.mark.parametrize("embodiment", ["panda", "iiwa_wsg50", "dual_panda"])
def test_the_link_bound_holds_for_every_posture(embodiment):
    # The sure bound is the triangle inequality: no posture puts the tip farther away.
    for reach in arm_reaches(load_embodiment(embodiment)).values():
        rng = np.random.default_rng(7)
        for _ in range(300):
            q = rng.uniform(reach.kin.lower, reach.kin.upper)
            tip, _ = reach.kin.fk(q)
            assert np.linalg.norm(tip - reach.origin) <= reach.bound + 1e-9


def test_a_point_the_arm_reached_is_reachable_and_one_beyond_its_links_is_not(panda):
    reach = arm_reaches(panda)["arm"]
    rng = np.random.default_rng(3)
    for _ in range(5):
        # Where a random posture puts the tip is reachable (for position at least; the
        # check asks for a grasp orientation, so take postures with the tip pointing down).
        q = np.array(panda.arms[0].home) + rng.normal(0.0, 0.15, 7)
        tip, rot = reach.kin.fk(np.clip(q, reach.kin.lower, reach.kin.upper))
        if rot[2, 2] > -0.95:
            continue
        assert reach.reach(tip).reachable, tip
    far = reach.origin + np.array([reach.bound + 0.01, 0.0, 0.0])
    result = reach.reach(far)
    assert not result.reachable and result.how == "beyond the link lengths"


# ----------------------------------------------------------------------------- warnings


@pytest.mark.parametrize("embodiment", ["panda", "iiwa_wsg50", "dual_panda"])
def test_the_shipped_tasks_get_no_reach_warning(embodiment):
    emb = load_embodiment(embodiment)
    for name, path in shipped_tasks().items():
        if name in ("bimanual_carry", "pick_then_carry") and len(emb.arms) < 2:
            continue  # a compile error on one arm (tests/test_matrix.py)
        assert reachability_warnings(compile_task(load_task(path), emb)) == []


def test_a_target_1_5_m_away_is_warned_at_each_state_that_needs_it(tmp_path, panda):
    # The Panda's base is at x = -0.45: a cube at x = 1.05 is 1.5 m away.
    path = write(tmp_path, (1.05, 0.0))
    warnings = reachability_warnings(compile_task(load_task(path), panda))
    states = [re.search(r"state '(\w+)'", d.message).group(1) for d in warnings]
    # Every state that acts on the cube; none for the goal, which the arm reaches.
    assert states == ["approach", "descend", "grasp", "lift", "put_down"]
    first = warnings[0]
    assert (first.file, first.line, first.col) == (
        str(path), line_of(path, '<state id="approach"'), 7)
    assert first.message.startswith("warning: state 'approach': target 'cube' at (1.05, 0.00, "
                                    "0.14) m is out of reach of arm 'arm' of 'panda' for every "
                                    "grasp (1.51 m from its first joint, beyond the ")
    assert "goal" not in " ".join(d.message for d in warnings)


def test_compile_and_validate_print_the_warning_and_still_succeed(tmp_path, capsys):
    path = write(tmp_path, (1.05, 0.0))
    assert main(["compile", str(path), "--embodiment", "panda"]) == 0
    out, err = capsys.readouterr()
    assert "pick_and_place on panda" in out
    line = line_of(path, '<state id="approach"')
    assert f"{path}:{line}:7: warning: state 'approach': target 'cube'" in err
    assert main(["validate", str(path), "--embodiment", "panda"]) == 0
    out, err = capsys.readouterr()
    assert "1 file(s) valid for embodiment 'panda'" in out
    assert len(err.strip().splitlines()) == 5
    assert main(["validate", str(path)]) == 0  # without an embodiment: no robot, no reach
    assert "warning" not in capsys.readouterr().err


def test_a_target_only_the_other_arm_reaches_names_it(tmp_path, dual):
    # dual_panda maps primary to left; a cube at the right edge is for the right arm.
    path = write(tmp_path, (0.1, -0.45))
    warnings = reachability_warnings(compile_task(load_task(path), dual))
    assert warnings and all("of arm 'left'" in d.message and "arm right reaches it" in d.message
                            for d in warnings)


# ----------------------------------------------------------------------------- arm="any"


@pytest.mark.parametrize("cube, goal, arm", [
    ((0.1, 0.7), (0.3, 0.6), "left"),     # the left edge of the table
    ((0.1, -0.45), (0.3, -0.4), "right"),  # the right edge
    ((0.1, 0.0), (0.1, 0.25), "left"),    # both reach: the embodiment's mapping
])
def test_arm_any_gives_the_role_to_the_arm_that_reaches(tmp_path, dual, cube, goal, arm):
    compiled = compile_task(load_task(write(tmp_path, cube, goal, any_arm=True)), dual)
    [choice] = compiled.role_choices
    assert (choice.role, choice.arm) == ("primary", arm)
    assert compiled.embodiment.roles["primary"] == arm
    assert {cs.arm for cs in compiled.states.values()} == {arm}
    assert reachability_warnings(compiled) == []
    other = "right" if arm == "left" else "left"
    if cube[1] in (0.7, -0.45):
        assert choice.reason == f"{arm} reaches cube, goal; {other} does not reach cube, goal"


def test_without_any_the_embodiment_mapping_stands(tmp_path, dual):
    compiled = compile_task(load_task(write(tmp_path, (0.1, -0.45), (0.3, -0.4))), dual)
    assert compiled.role_choices == [] and compiled.embodiment.roles["primary"] == "left"


def test_an_explicit_role_wins_over_any_and_the_choice_is_printed(tmp_path, capsys):
    path = write(tmp_path, (0.1, -0.45), (0.3, -0.4), any_arm=True)
    assert main(["compile", str(path), "--embodiment", "dual_panda"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith('role primary -> right (arm="any": right reaches cube, goal; left '
                          "does not reach cube, goal)\n")
    assert "approach: reach @right" in out and err == ""
    assert main(["compile", str(path), "--embodiment", "dual_panda", "--role",
                 "primary=left"]) == 0
    out, err = capsys.readouterr()
    assert not out.startswith("role") and "approach: reach @left" in out
    assert "of arm 'left'" in err and "arm right reaches it" in err


def test_two_any_roles_get_two_arms(tmp_path, dual):
    text = PICK.replace('<hand role="primary"/>',
                        '<hand role="primary" arm="any"/><hand role="secondary" arm="any"/>')
    text = text.replace(CUBE, 'position="0.1 -0.45 0.025"').replace(GOAL,
                                                                      'position="0.3 -0.4 0"')
    # The secondary hand only reaches the cube; it is not given the arm primary took.
    text = text.replace('<state id="release" skill="release" hand="primary">',
                        '<state id="release" skill="release" hand="secondary">')
    path = tmp_path / "two.xml"
    path.write_text(text)
    compiled = compile_task(load_task(path), dual)
    assert [(c.role, c.arm) for c in compiled.role_choices] == [
        ("primary", "right"), ("secondary", "left")]
    assert "no state of the role names a target" in compiled.role_choices[1].reason


@pytest.mark.slow
def test_the_choice_is_traced_and_the_episode_acts_with_the_chosen_arm(tmp_path, dual):
    from forethought.architecture.runner import load_all, reality_rng, run_episode
    from forethought.architecture.trace import read_trace
    from forethought.simulator.reality import build_reality

    text = PICK.replace('<hand role="primary"/>', '<hand role="primary" arm="any"/>')
    text = text.replace(CUBE, 'position="0.1 -0.45 0.025"')
    # Only the approach: over the cube at the right edge, then done.
    text = text.replace('<on outcome="success" goto="descend"/>',
                        '<on outcome="success" goto="picked"/>')
    text = re.sub(r'<state id="descend".*?</state>\s*<state id="grasp".*?</state>', "", text,
                  flags=re.S)
    text = re.sub(r"<success>.*?</success>", "", text, flags=re.S)
    text = text.replace('<on outcome="success" goto="lift"/>',
                        '<on outcome="success" goto="done"/>')
    text = re.sub(r'<state id="(lift|carry|put_down|release|retreat)".*?</state>', "", text,
                  flags=re.S)
    path = tmp_path / "approach.xml"
    path.write_text(text)
    loaded = load_all(str(path), "dual_panda")
    world = build_reality(loaded.embodiment, loaded.task.scene, loaded.scenario, reality_rng(0))
    try:
        result = run_episode(loaded, world, trace_path=tmp_path / "t.jsonl")
        tip = world.tip_pose("right").position
    finally:
        world.close()
    assert result.success, result
    events = read_trace(tmp_path / "t.jsonl").events
    start = events[0]
    assert start["roles"]["primary"] == "right"
    assert start["role_choices"] == {"primary": {
        "arm": "right", "reason": "right reaches cube; left does not reach cube"}}
    assert [e["arm"] for e in events if e["event"] == "state_enter" and "arm" in e] == ["right"]
    # The right hand is over the cube (offset 0.12 m) in physics.
    assert np.hypot(tip[0] - 0.1, tip[1] + 0.45) < 0.02 and abs(tip[2] - 0.145) < 0.03


def far_panda(tmp_path: Path):
    """A Panda on a 6 cm pedestal at the far edge of a larger table, facing -x."""
    return load_embodiment(far_panda_config(tmp_path))


def test_a_robot_mounted_the_other_way_round_gets_its_own_reach(tmp_path):
    robot = far_panda(tmp_path)
    near = write(tmp_path, (0.1, 0.0), (0.0, -0.2), name="near.xml")
    assert reachability_warnings(compile_task(load_task(near), robot)) == []
    # 1.5 m from this base is behind the single Panda's: x = -0.75.
    behind = write(tmp_path, (-0.75, 0.0), name="behind.xml")
    warnings = reachability_warnings(compile_task(load_task(behind), robot))
    assert warnings and all("'cube'" in d.message and "panda_far" in d.message
                            for d in warnings)
