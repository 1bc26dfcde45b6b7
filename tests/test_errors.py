"""The error hierarchy: built-in bases, and runtime faults that keep their place as attributes."""

from __future__ import annotations

import pickle

import pytest

from forethought.architecture.interfaces.errors import (
    BusError,
    CommandRejected,
    CompileError,
    Diagnostic,
    EmbodimentError,
    ForethoughtError,
    InputError,
    RuntimeFault,
    SkillError,
    TaskFormatError,
)


@pytest.mark.parametrize(("cls", "builtin"), [
    (InputError, ValueError), (TaskFormatError, ValueError), (EmbodimentError, ValueError),
    (CompileError, ValueError), (RuntimeFault, RuntimeError), (SkillError, RuntimeError),
    (CommandRejected, RuntimeError), (BusError, ConnectionError),
])
def test_every_error_is_ours_and_a_builtin(cls: type[Exception], builtin: type[Exception]):
    assert issubclass(cls, ForethoughtError) and issubclass(cls, builtin)


def test_skill_errors_and_rejected_commands_are_runtime_faults():
    assert issubclass(SkillError, RuntimeFault) and issubclass(CommandRejected, RuntimeFault)
    assert not issubclass(BusError, RuntimeFault)


def test_input_error_keeps_its_diagnostics_and_prints_them_one_a_line():
    rows = [Diagnostic("t.xml", 3, 5, "bad"), Diagnostic("e.toml", 0, 0, "arms[0]: worse")]
    err = TaskFormatError("", rows)
    assert err.diagnostics == tuple(rows)
    assert str(err) == "t.xml:3:5: bad\ne.toml: arms[0]: worse"


def test_the_place_is_attributes_and_str_puts_it_first():
    fault = RuntimeFault("timed out", path="pick/grasp", skill="haptic_grasp")
    assert (fault.path, fault.state, fault.skill, fault.cause) == (
        "pick/grasp", "grasp", "haptic_grasp", None)
    assert fault.message == "timed out" and fault.args == ("timed out",)
    assert str(fault) == "pick/grasp (haptic_grasp): timed out"
    assert fault.describe() == "pick/grasp (haptic_grasp): RuntimeFault: timed out"
    assert RuntimeFault("x", path="a").where() == "a"
    assert RuntimeFault("x", skill="reach").where() == "(reach)"


def test_a_fault_without_a_place_prints_only_its_message():
    fault = CommandRejected("arm 'a': joint 2 target 9.0 above limit 2.9")
    assert fault.where() == "" and fault.state is None
    assert str(fault) == "arm 'a': joint 2 target 9.0 above limit 2.9"
    assert fault.describe() == "CommandRejected: arm 'a': joint 2 target 9.0 above limit 2.9"


def test_located_fills_in_only_what_is_unknown():
    fault = RuntimeFault("stalled")
    assert fault.located(path="pick/grasp", skill="haptic_grasp") is fault
    assert (fault.path, fault.state, fault.skill) == ("pick/grasp", "grasp", "haptic_grasp")
    fault.located(path="pick/grasp", skill="other")
    assert fault.skill == "haptic_grasp"  # the innermost place wins
    named = RuntimeFault("no transition", path="pick")
    named.located(path="pick/ko", skill="reach")  # another state's place: not taken
    assert (named.path, named.state, named.skill) == ("pick", "pick", None)
    same = RuntimeFault("budget", path="pick/a")
    same.located(path="pick/a", skill="reach")  # its own state: the skill is added
    assert same.skill == "reach"


def test_wrap_locates_a_fault_in_place_and_wraps_anything_else():
    rejected = CommandRejected("not finite")
    assert RuntimeFault.wrap(rejected, path="a", skill="reach") is rejected
    assert (rejected.path, rejected.skill, rejected.kind) == ("a", "reach", "CommandRejected")

    lost = BusError("robot node 'robot' is gone")
    fault = RuntimeFault.wrap(lost, path="a/b", skill="reach")
    assert type(fault) is RuntimeFault and fault.cause is lost
    assert (fault.path, fault.state, fault.skill, fault.kind) == ("a/b", "b", "reach", "BusError")
    assert str(fault) == "a/b (reach): robot node 'robot' is gone"
    assert fault.describe() == "a/b (reach): BusError: robot node 'robot' is gone"

    crash = SkillError.wrap(KeyError("cube"), path="a", skill="reach")
    assert isinstance(crash, SkillError) and isinstance(crash.cause, KeyError)
    assert crash.describe() == "a (reach): KeyError: 'cube'"


def test_a_located_fault_survives_pickling_with_its_place():
    fault = SkillError.wrap(ValueError("bad outcome"), path="pick/grasp", skill="haptic_grasp")
    back = pickle.loads(pickle.dumps(fault))
    assert type(back) is SkillError
    assert (back.path, back.state, back.skill, back.kind) == (
        "pick/grasp", "grasp", "haptic_grasp", "ValueError")
    assert str(back) == str(fault)
