"""Capability checks with the shipped skills: robots that lack what a task's skills need.

Every unmet need of every state is reported at once, each at the state's
FILE:LINE:COL, before anything is built or run.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from forethought.architecture.cli import main
from forethought.architecture.compiler import compile_task
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.interfaces.errors import CompileError
from forethought.architecture.taskformat import load_task
from forethought.statemachines import task_path

PANDA = (Path(__file__).parents[1] / "architecture" / "embodiments" / "panda.toml").read_text()


def variant(tmp_path: Path, name: str, *edits: tuple[str, str]) -> Path:
    text = PANDA
    for pattern, new in ((r'^name = "panda"', f'name = "{name}"'), *edits):
        text, count = re.subn(pattern, new, text, count=1, flags=re.M | re.S)
        assert count == 1, f"test setup: {pattern!r} not in panda.toml"
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_missing_tactile_and_wrist_sensor_are_both_reported(tmp_path):
    robot = load_embodiment(variant(
        tmp_path, "numb",
        (r'^tactile_links = \[.*?\]', "tactile_links = []"),
        (r'^wrist_joint = ".*?"\n', ""),
    ))
    assert "tactile" not in robot.capabilities and "wrist_wrench" not in robot.capabilities
    task = load_task(task_path("pick_and_place"))
    with pytest.raises(CompileError) as err:
        compile_task(task, robot)
    lines = [str(d) for d in err.value.diagnostics]
    file = task.file
    grasp, put_down = task.state("pick").children[2], task.state("put_down")
    assert f"{file}:{grasp.loc.line}:{grasp.loc.col}: state 'grasp' (haptic_grasp) needs " \
           f"'tactile'; embodiment 'numb' does not have it" in lines
    assert f"{file}:{put_down.loc.line}:{put_down.loc.col}: state 'put_down' (place) needs " \
           f"'wrist_wrench'; embodiment 'numb' does not have it" in lines
    assert len(lines) == 2


def test_robot_without_gripper_cannot_grasp_or_release(tmp_path, capsys):
    robot = variant(tmp_path, "stump", (r"^\[\[grippers\]\].*?(?=^\[sensors\])", ""))
    assert main(["compile", "pick_and_place", "--embodiment", str(robot)]) == 2
    err = capsys.readouterr().err
    assert "state 'grasp' (haptic_grasp) needs a parallel gripper; embodiment 'stump' has none" \
        in err
    assert "state 'release' (release) needs a parallel gripper" in err
    assert all(re.match(r"^.+pick_and_place\.xml:\d+:\d+: state '", ln)
               for ln in err.strip().splitlines())


def test_skill_mapped_to_an_implementation_that_is_not_registered(tmp_path, capsys):
    robot = variant(tmp_path, "noplace", (r"^\[controller\]", '[skills]\nplace = "plaec"\n\n'
                                                               "[controller]"))
    assert main(["compile", "pick_and_place", "--embodiment", str(robot)]) == 2
    err = capsys.readouterr().err.strip()
    assert re.fullmatch(rf"{re.escape(str(robot))}:\d+:\d+: skills\.place: 'plaec' is not a "
                        r"registered skill \(did you mean 'place'\?\); registered: .*", err), err
