"""A skill's ports: typed parameters in (Params), declared signals out (SignalSpec); registering."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import pytest
from skills_support import panda, pick_place_scene

from forethought.architecture.interfaces import (
    TIMED_OUT,
    Params,
    ParamSpec,
    RobotCommand,
    RobotState,
    SignalSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.errors import SkillError
from forethought.architecture.interfaces.mock_robot import MockRobot
from forethought.architecture.interfaces.mock_world import SceneWorld
from forethought.skills import registry
from forethought.skills.base import Done, Skill, SkillContext, run_skill

SPEC = SkillSpec(
    name="probe",
    doc="a skill for these tests",
    params=(
        ParamSpec("target", "target"),
        ParamSpec("offset", "vec3", "m", (0.0, 0.0, 0.1)),
        ParamSpec("speed", "float", "m/s", 0.05),
        ParamSpec("repeats", "int", "", 2),
        ParamSpec("guarded", "bool", "", False),
    ),
    signals=(SignalSpec("reading", "force", "N", "what the probe read"),),
)


class Probe(Skill):
    """Ends at once with the signals and outcome a test sets on the class."""

    spec = SPEC
    report: ClassVar[dict[str, Any]] = {"reading": 1.0}
    outcome = "success"
    steps = 0

    def step(self, state: RobotState) -> RobotCommand | Done:
        if self.steps:
            type(self).steps -= 1
            return RobotCommand()
        return Done(self.outcome)

    def signals(self) -> dict[str, Any]:
        return dict(self.report)


@pytest.fixture()
def ctx() -> SkillContext:
    return SkillContext(arm="arm", embodiment=panda(), world=SceneWorld(pick_place_scene()),
                        kinematics={}, rng=np.random.default_rng(0), path="test/probe")


@pytest.fixture()
def probe(monkeypatch: pytest.MonkeyPatch) -> type[Probe]:
    monkeypatch.setattr(Probe, "report", {"reading": 1.0})
    monkeypatch.setattr(Probe, "outcome", "success")
    monkeypatch.setattr(Probe, "steps", 0)
    return Probe


# --------------------------------------------------------------------------- Params


def test_params_are_typed_once_with_defaults_filled() -> None:
    p = Params(SPEC, {"target": "cube", "offset": (0, 0, 1), "speed": 1, "guarded": True})
    assert p.target == "cube" and p.guarded is True
    assert isinstance(p.speed, float) and p.speed == 1.0
    assert isinstance(p.repeats, int) and p.repeats == 2
    assert isinstance(p.offset, np.ndarray) and p.offset.dtype == float
    assert p.offset.tolist() == [0.0, 0.0, 1.0]
    assert Params(SPEC, {"target": "cube"}).offset.tolist() == [0.0, 0.0, 0.1]
    assert list(p.as_dict()) == ["target", "offset", "speed", "repeats", "guarded"]
    with pytest.raises(ValueError, match="read-only"):
        p.offset[0] = 5.0
    with pytest.raises(AttributeError, match="read-only"):
        p.speed = 2.0  # type: ignore[misc]


def test_params_reject_what_the_spec_does_not_declare() -> None:
    with pytest.raises(SkillError, match="required parameter 'target' is missing") as err:
        Params(SPEC, {})
    assert err.value.skill == "probe"
    with pytest.raises(SkillError, match=r"no parameter 'sped' \(did you mean 'speed'\?\)"):
        Params(SPEC, {"target": "cube", "sped": 1.0})
    with pytest.raises(AttributeError, match=r"skill 'probe' has no parameter 'sped' \(did you"):
        _ = Params(SPEC, {"target": "cube"}).sped


@pytest.mark.parametrize(("name", "value", "expected"), [
    ("speed", "0.05", "a number"),  # text is the loader's to parse, not the skill's
    ("speed", True, "a number"),
    ("repeats", 2.5, "an integer"),
    ("guarded", 1, "true or false"),
    ("offset", "0 0 1", "three finite numbers"),
    ("offset", (0.0, 1.0), "three finite numbers"),
    ("offset", (0.0, float("nan"), 1.0), "three finite numbers"),
    ("target", 3, "a name"),
])
def test_params_of_the_wrong_type_name_the_skill_and_parameter(name: str, value: Any,
                                                               expected: str) -> None:
    given = {"target": "cube", name: value}
    with pytest.raises(SkillError, match=f"parameter '{name}' .*expected {expected}") as err:
        Params(SPEC, given)
    assert err.value.skill == "probe"


def test_a_skill_reads_its_parameters_as_attributes(ctx: SkillContext) -> None:
    skill = Probe({"target": "cube", "speed": 0.2}, ctx)
    assert skill.params.speed == 0.2 and skill.params.offset.shape == (3,)
    with pytest.raises(SkillError, match=r"^test/probe \(probe\): parameter 'speed'") as err:
        Probe({"target": "cube", "speed": "fast"}, ctx)
    assert (err.value.path, err.value.state, err.value.skill) == ("test/probe", "probe", "probe")


# --------------------------------------------------------------------------- signals


def test_declared_signals_pass_through(ctx: SkillContext, probe: type[Probe]) -> None:
    res = run_skill(probe({"target": "cube"}, ctx), MockRobot(ctx.embodiment))
    assert (res.outcome, res.signals) == ("success", {"reading": 1.0})


def test_an_undeclared_signal_is_an_error_naming_the_skill(ctx: SkillContext,
                                                           probe: type[Probe]) -> None:
    probe.report = {"reading": 1.0, "readin": 2.0}
    with pytest.raises(SkillError, match=r"undeclared signal\(s\) \['readin'\].*declared: "
                                         r"reading") as err:
        run_skill(probe({"target": "cube"}, ctx), MockRobot(ctx.embodiment))
    assert (err.value.skill, err.value.path) == ("probe", "test/probe")
    assert str(err.value).startswith("test/probe (probe): returned undeclared signal")


def test_an_undeclared_outcome_is_an_error_naming_the_skill(ctx: SkillContext,
                                                            probe: type[Probe]) -> None:
    probe.outcome = "contact"
    with pytest.raises(SkillError, match=r"returned outcome 'contact', expected one of "
                                         r"\['success', 'failure'\]") as err:
        run_skill(probe({"target": "cube"}, ctx), MockRobot(ctx.embodiment))
    assert err.value.skill == "probe"


def test_the_framework_adds_timed_out_and_checks_the_skills_signals(
        ctx: SkillContext, probe: type[Probe]) -> None:
    probe.steps = 1000
    res = run_skill(probe({"target": "cube"}, ctx), MockRobot(ctx.embodiment), timeout=0.1)
    assert res.outcome == "failure"
    assert res.signals == {"reading": 1.0, TIMED_OUT.name: 1.0}
    assert SPEC.signal("timed_out") is TIMED_OUT and not TIMED_OUT.compared
    probe.steps, probe.report = 1000, {"bogus": 1.0}
    with pytest.raises(SkillError, match="undeclared signal"):
        run_skill(probe({"target": "cube"}, ctx), MockRobot(ctx.embodiment), timeout=0.1)


def test_every_shipped_signal_is_declared_with_a_unit_for_compared_kinds() -> None:
    for name, spec in registry.specs().items():
        assert spec.signals, name
        for s in spec.signals:
            assert s.doc, (name, s.name)
            assert s.unit or not s.compared, (name, s.name)


# --------------------------------------------------------------------------- registration


def test_register_a_skill_with_one_call_and_remove_it(ctx: SkillContext) -> None:
    assert "probe" not in registry.specs()
    assert registry.register(Probe) is Probe
    try:
        assert registry.get("probe") is Probe and registry.specs()["probe"] is SPEC
        assert registry.register(Probe) is Probe  # the same class again: no error
    finally:
        registry.unregister("probe")
    with pytest.raises(KeyError, match="unknown skill 'probe'"):
        registry.get("probe")


def _skill(spec: SkillSpec) -> type[Skill]:
    return type("Bad", (Skill,), {"spec": spec})


def test_register_checks_the_spec() -> None:
    with pytest.raises(TypeError, match="needs a class attribute 'spec: SkillSpec'"):
        registry.register(type("NoSpec", (Skill,), {}))
    with pytest.raises(TypeError, match="must include 'success' and 'failure'"):
        registry.register(_skill(SkillSpec("bad", "", (), outcomes=("success",))))
    two = (SignalSpec("a", "tip", "m"), SignalSpec("a", "tip", "m"))
    with pytest.raises(TypeError, match="signal names must be unique"):
        registry.register(_skill(SkillSpec("bad", "", (), signals=two)))
    with pytest.raises(TypeError, match="'timed_out' \\(the framework's\\)"):
        registry.register(_skill(SkillSpec("bad", "", (), signals=(TIMED_OUT,))))
    with pytest.raises(TypeError, match="skill 'reach' is registered twice"):
        registry.register(_skill(SkillSpec("reach", "", ())))
    assert "bad" not in registry.specs()
