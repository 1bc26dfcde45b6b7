"""The command line: exit codes, every input error on its own line with its location."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from forethought.architecture.cli import main
from forethought.architecture.interfaces.errors import BusError, RuntimeFault, SkillError
from forethought.statemachines import task_path

DATA = Path(__file__).parent / "data" / "tasks"


def test_validate_shipped_tasks_exit_0(capsys):
    files = [str(task_path("pick_and_place")), str(task_path("grasp_fallback"))]
    assert main(["validate", *files]) == 0
    assert "2 file(s) valid" in capsys.readouterr().out


def test_validate_reports_every_mistake_of_every_file_one_a_line(capsys):
    bad = DATA / "several_mistakes.xml"
    other = DATA / "schema_and_semantic.xml"
    assert main(["validate", str(bad), str(other)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    located = [ln for ln in lines if re.match(r"^.+\.xml:\d+:\d+: ", ln)]
    assert located == lines
    assert sum(1 for ln in lines if ln.startswith(str(bad))) >= 6
    assert sum(1 for ln in lines if ln.startswith(str(other))) >= 5
    text = "\n".join(lines)
    for fragment in ("unknown skill 'reech' (did you mean 'reach'?)", "'ofset'",
                     "'dnoe' (did you mean 'done'?)", "unreachable", "'cub'"):
        assert fragment in text


def test_compile_prints_the_tree(capsys):
    assert main(["compile", "pick_and_place", "--embodiment", "panda"]) == 0
    out = capsys.readouterr().out
    assert "pick_and_place on panda" in out
    assert "{-} grasp: haptic_grasp @arm [success->picked | failure->failed]" in out
    assert "pick (composite) [success->lift | failure->failed]" in out
    assert out.count("Predict") == out.count("Act") == out.count("Perceive") >= 8
    assert main(["compile", "pick_and_place", "--embodiment", "panda", "--format", "dot"]) == 0
    assert capsys.readouterr().out.startswith("digraph")


def test_bad_inputs_are_all_reported_and_nothing_runs(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = main(["run", "pick_and_plaice", "--embodiment", "pandaa", "--scenario", "heavy"])
    assert code == 2
    err = capsys.readouterr().err
    assert "did you mean 'pick_and_place'?" in err
    assert "did you mean 'panda'?" in err
    assert "unknown scenario 'heavy'" in err
    assert not (tmp_path / "traces").exists()  # nothing half-done


def test_broken_embodiment_file_names_file_and_key(tmp_path, capsys):
    text = (Path(__file__).parents[1] / "architecture" / "embodiments" / "panda.toml").read_text()
    bad = tmp_path / "robot.toml"
    bad.write_text(text.replace('tip_frame = "panda_grasptarget"',
                                'tip_frame = "panda_grasptargte"'))
    assert main(["compile", "pick_and_place", "--embodiment", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "arms[0].tip_frame" in err
    assert "did you mean 'panda_grasptarget'?" in err


def test_embodiments_lists_capabilities(capsys):
    from forethought.architecture.embodiment import shipped_embodiments

    assert main(["embodiments"]) == 0
    out = capsys.readouterr().out
    for name in shipped_embodiments():
        assert re.search(rf"^{name}: ", out, re.M), f"{name} is not listed"
    assert out.count("capabilities:") == len(shipped_embodiments())
    assert "tactile" in out


def test_task_failing_on_capabilities_is_a_compile_error(tmp_path, capsys):
    src = task_path("pick_and_place")
    shutil.copy(src, tmp_path / "t.xml")
    text = (Path(__file__).parents[1] / "architecture" / "embodiments" / "panda.toml").read_text()
    robot = tmp_path / "notouch.toml"
    robot.write_text(text.replace(
        'tactile_links = ["panda_leftfinger", "panda_rightfinger"]', "tactile_links = []"))
    assert main(["compile", str(tmp_path / "t.xml"), "--embodiment", str(robot)]) == 2
    err = capsys.readouterr().err
    assert re.search(r"t\.xml:\d+:\d+: state 'grasp' \(haptic_grasp\) needs 'tactile'", err), err


@pytest.mark.parametrize("argv", [["run"], ["bench", "pick_and_place"], ["frobnicate"]])
def test_usage_errors_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as ex:
        main(argv)
    assert ex.value.code == 2


def test_role_override_maps_a_hand_to_another_arm(capsys):
    assert main(["compile", "pick_and_place", "--embodiment", "panda", "--role",
                 "primary=arm"]) == 0
    assert "haptic_grasp @arm" in capsys.readouterr().out
    assert main(["compile", "pick_and_place", "--embodiment", "panda", "--role",
                 "primary=arn", "--role", "oops"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith(
        "--role primary=arn: embodiment 'panda' has no arm 'arn' (did you mean 'arm'?)")
    assert err[1].startswith("--role oops: expected ROLE=ARM")


def test_condition_hand_the_robot_does_not_map_is_a_compile_error(tmp_path, capsys):
    text = task_path("pick_and_place").read_text()
    text = text.replace('<hand role="primary"/>', '<hand role="primary"/><hand role="helper"/>')
    text = text.replace('<holding object="cube" hand="primary"/>',
                        '<holding object="cube" hand="helper"/>')
    task = tmp_path / "t.xml"
    task.write_text(text)
    assert main(["compile", str(task), "--embodiment", "panda"]) == 2
    err = capsys.readouterr().err
    assert re.search(rf"^{re.escape(str(task))}:\d+:\d+: <holding>: hand role 'helper' is not "
                     r"mapped to an arm by embodiment 'panda'", err, re.M), err


def test_scenario_naming_an_unknown_object_is_an_input_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scenario = tmp_path / "odd.toml"
    scenario.write_text('format = 1\nname = "odd"\n[[perturb]]\nobject = "cueb"\n'
                        "mass_scale = 2.0\n")
    assert main(["run", "pick_and_place", "--embodiment", "panda", "--scenario",
                 str(scenario)]) == 2
    err = capsys.readouterr().err
    assert "perturb[0].object: 'cueb' is not an object of task 'pick_and_place' " \
           "(did you mean 'cube'?)" in err
    assert not (tmp_path / "traces").exists()


def test_unwritable_trace_is_an_input_error(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["run", "pick_and_place", "--embodiment", "panda", "--quiet",
                 "--trace", str(blocker / "t.jsonl")]) == 2
    assert f"--trace {blocker / 't.jsonl'}: cannot write the trace" in capsys.readouterr().err


def test_negative_seed_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as ex:
        main(["run", "pick_and_place", "--embodiment", "panda", "--seed", "-1"])
    assert ex.value.code == 2
    assert "--seed: expected an integer >= 0, got -1" in capsys.readouterr().err


@pytest.mark.parametrize(("error", "printed"), [
    (RuntimeFault("stalled", path="pick/grasp", skill="haptic_grasp"),
     "fault: pick/grasp (haptic_grasp): stalled"),
    (SkillError.wrap(KeyError("cube"), path="pick/approach", skill="reach"),
     "fault: pick/approach (reach): 'cube'"),
    (BusError("forethought/robot/robot/step: no reply within 2 s"),
     "fault: forethought/robot/robot/step: no reply within 2 s"),
])
def test_a_fault_outside_an_episode_exits_3_with_its_place(error, printed, capsys, monkeypatch):
    from forethought.architecture import cli

    def fail(args):
        raise error

    monkeypatch.setattr(cli, "cmd_embodiments", fail)
    assert main(["embodiments"]) == 3
    assert capsys.readouterr().err.splitlines() == [printed]


def test_a_task_stuck_in_a_loop_is_a_task_failure_exit_1_naming_the_loop(tmp_path, capsys):
    loop = Path(__file__).parent / "data" / "episodes" / "loop.xml"
    code = main(["run", str(loop), "--embodiment", "panda", "--quiet", "--max-states", "3",
                 "--trace", str(tmp_path / "t.jsonl")])
    out = capsys.readouterr().out
    assert code == 1, out
    assert "result: FAILED" in out and "fault:" not in out
    assert "failure: stuck in a loop: more than 3 states entered without reaching a final " \
           "state; the states poke repeated" in out
