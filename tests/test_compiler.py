"""Compiler structure and state-machine semantics, with a scripted runtime.

The runtime scripts each state's outcome and how many ticks its Act takes;
the tests write down the expected root status per tick (py_trees style).
"""

from __future__ import annotations

import pytest
from py_trees.common import Status

from forethought.architecture.compiler import CompiledState, check, compile_task
from forethought.architecture.interfaces import (
    ArmSpec,
    EmbodimentSpec,
    GripperSpec,
    ModelSpec,
    ParamSpec,
    Pose,
    SceneSpec,
    SkillSpec,
)
from forethought.architecture.interfaces.errors import CompileError, RuntimeFault
from forethought.architecture.taskformat.model import Location, State, Task, Transition

SPECS = {
    "reach": SkillSpec("reach", "", (ParamSpec("hand", "hand", default="primary"),),
                       needs=frozenset({"arms>=1"}), outcomes=("success", "failure", "contact")),
    "grasp": SkillSpec("grasp", "", (ParamSpec("hand", "hand", default="primary"),),
                       needs=frozenset({"arms>=1", "tactile"})),
    "carry2": SkillSpec("carry2", "", (), needs=frozenset({"arms>=2"})),
}


def emb(caps=frozenset({"arms:1", "arms>=1", "tactile"}), skills=None) -> EmbodimentSpec:
    arm = ArmSpec("arm", "m", ("j1",), "tip", None, (-1.0,), (1.0,), (1.0,), (1.0,), (0.0,))
    grip = GripperSpec("g", "arm", "parallel", ("f1",), ("l",), ("l",), 0.08, 0.0, 20.0, 0.1)
    return EmbodimentSpec(
        name="robo", source="robo.toml", models=(ModelSpec("m", "/x.urdf", Pose((0, 0, 0))),),
        arms=(arm,), grippers=(grip,), roles={"primary": "arm"},
        # Only what differs from the identity mapping: reach and grasp run by their names.
        skills=skills if skills is not None else {"carry": "carry2"},
        capabilities=caps,
    )


def L(line: int) -> Location:
    return Location("t.xml", line, 5)


def action(sid, skill, line, **tr) -> State:
    return State(id=sid, kind="action", loc=L(line), skill=skill, params={"hand": "primary"},
                 transitions=tuple(Transition(o, t, L(line)) for o, t in tr.items()))


def final(sid, outcome, line=90) -> State:
    return State(id=sid, kind="final", loc=L(line), outcome=outcome)


def task(states, initial="a") -> Task:
    return Task(name="t", file="t.xml", loc=L(1), scene=SceneSpec(), hands=("primary",),
                initial=initial, states=tuple(states))


class Scripted:
    """Each action state ends with the next outcome of its script after `ticks` Act ticks."""

    def __init__(self, script: dict[str, list[str]], ticks: int = 1) -> None:
        self.script = {k: list(v) for k, v in script.items()}
        self.ticks = ticks
        self.log: list[tuple[str, ...]] = []
        self._left = 0

    def enter(self, path, kind, cs):
        self.log.append(("enter", path))

    def predict(self, cs: CompiledState):
        self.log.append(("predict", cs.path))

    def act_start(self, cs):
        self._left = self.ticks

    def act_tick(self, cs):
        self._left -= 1
        return self._left <= 0

    def act_halt(self, cs):
        self.log.append(("halt", cs.path))

    def perceive(self, cs):
        return self.script[cs.path].pop(0)

    def exit(self, path, outcome, target, bound=None):
        self.log.append(("exit", path, outcome, str(target)))
        if bound is not None:
            self.log.append(("bound", path, bound.count, bound.max, bound.exhausted))


def run(ct, rt, max_ticks=50) -> list[Status]:
    ct.bind(rt)
    statuses = []
    for _ in range(max_ticks):
        ct.root.tick_once()
        statuses.append(ct.root.status)
        if ct.root.status != Status.RUNNING:
            break
    return statuses


def test_linear_machine_status_per_tick():
    t = task([action("a", "reach", 3, success="b", failure="bad"),
              action("b", "grasp", 7, success="done", failure="bad"),
              final("done", "success"), final("bad", "failure")])
    ct = compile_task(t, emb(), SPECS)
    rt = Scripted({"a": ["success"], "b": ["success"]}, ticks=2)
    R, S = Status.RUNNING, Status.SUCCESS
    # a: act tick 1 running, tick 2 done -> transition; b the same; then the final state.
    assert run(ct, rt) == [R, R, R, R, S]
    assert ct.outcome() == "success"
    assert ("exit", "a", "success", "b") in rt.log


def test_failure_transition_and_retry_cycle():
    t = task([action("a", "reach", 3, success="b", contact="a", failure="bad"),
              action("b", "grasp", 7, success="done", failure="bad"),
              final("done", "success"), final("bad", "failure")])
    ct = compile_task(t, emb(), SPECS)
    rt = Scripted({"a": ["contact", "success"], "b": ["failure"]})
    statuses = run(ct, rt)
    assert statuses[-1] == Status.FAILURE
    assert ct.outcome() == "failure"
    enters = [e[1] for e in rt.log if e[0] == "enter"]
    assert enters == ["a", "a", "b", "bad"]


def test_a_bounded_transition_is_taken_max_times_then_the_exhausted_target():
    retry = Transition("failure", "a", L(3), max=2, exhausted="bad")
    a = State(id="a", kind="action", loc=L(3), skill="reach", params={"hand": "primary"},
              transitions=(Transition("success", "done", L(3)), retry))
    t = task([a, final("done", "success"), final("bad", "failure")])
    ct = compile_task(t, emb(), SPECS)
    rt = Scripted({"a": ["failure", "failure", "failure"]}, ticks=2)
    R, F = Status.RUNNING, Status.FAILURE
    # Each try of a: act tick 1 running, tick 2 done -> transition; three tries, then 'bad'.
    assert run(ct, rt) == [R, R, R, R, R, R, F]
    assert ct.outcome() == "failure"
    assert [e for e in rt.log if e[0] in ("exit", "bound")] == [
        ("exit", "a", "failure", "a"), ("bound", "a", 1, 2, False),
        ("exit", "a", "failure", "a"), ("bound", "a", 2, 2, False),
        ("exit", "a", "failure", "bad"), ("bound", "a", 2, 2, True),
        ("exit", "bad", "failure", "None")]
    assert "failure->a (max 2, then bad)" in ct.render()


def test_a_retry_that_succeeds_stops_counting_and_unbounded_ones_are_not_counted():
    retry = Transition("failure", "a", L(3), max=3, exhausted="bad")
    a = State(id="a", kind="action", loc=L(3), skill="reach", params={"hand": "primary"},
              transitions=(Transition("success", "done", L(3)), retry))
    t = task([a, final("done", "success"), final("bad", "failure")])
    ct = compile_task(t, emb(), SPECS)
    rt = Scripted({"a": ["failure", "success"]})
    assert run(ct, rt)[-1] == Status.SUCCESS
    assert [e for e in rt.log if e[0] == "bound"] == [("bound", "a", 1, 3, False)]


def test_bounds_count_per_run_of_their_machine():
    # pick retries its grasp once; the task retries pick once. Each new run of pick
    # starts its count again: 2 x 2 grasps before the task gives up.
    inner = Transition("failure", "g", L(4), max=1, exhausted="ko")
    g = State(id="g", kind="action", loc=L(4), skill="grasp", params={"hand": "primary"},
              transitions=(Transition("success", "ok", L(4)), inner))
    pick = State(id="pick", kind="composite", loc=L(2), initial="g",
                 children=(g, final("ok", "success"), final("ko", "failure")),
                 transitions=(Transition("success", "done", L(2)),
                              Transition("failure", "pick", L(2), max=1, exhausted="bad")))
    t = task([pick, final("done", "success"), final("bad", "failure")], initial="pick")
    ct = compile_task(t, emb(), SPECS)
    rt = Scripted({"pick/g": ["failure"] * 4})
    assert run(ct, rt)[-1] == Status.FAILURE
    assert [e[1] for e in rt.log if e[0] == "enter"] == [
        "pick", "pick/g", "pick/g", "pick/ko", "pick", "pick/g", "pick/g", "pick/ko", "bad"]
    assert [e[1:] for e in rt.log if e[0] == "bound"] == [
        ("pick/g", 1, 1, False), ("pick/g", 1, 1, True), ("pick", 1, 1, False),
        ("pick/g", 1, 1, False), ("pick/g", 1, 1, True), ("pick", 1, 1, True)]


def test_composite_outcome_drives_parent_transition():
    pick = State(id="pick", kind="composite", loc=L(2), initial="a",
                 children=(action("a", "reach", 3, success="ok", failure="ko"),
                           final("ok", "success"), final("ko", "failure")),
                 transitions=(Transition("success", "done", L(2)),
                              Transition("failure", "bad", L(2))))
    t = task([pick, final("done", "success"), final("bad", "failure")], initial="pick")
    ct = compile_task(t, emb(), SPECS)
    assert "pick/a" in ct.states
    rt = Scripted({"pick/a": ["failure"]})
    assert run(ct, rt)[-1] == Status.FAILURE
    assert ct.outcomes["pick"] == "failure"
    exits = [e for e in rt.log if e[0] == "exit"]
    assert exits == [("exit", "pick/a", "failure", "ko"), ("exit", "pick/ko", "failure", "None"),
                     ("exit", "pick", "failure", "bad"), ("exit", "bad", "failure", "None")]


def test_missing_transition_is_a_runtime_fault_with_path():
    t = task([action("a", "reach", 3, success="done"), final("done", "success")])
    ct = compile_task(t, emb(), SPECS)
    with pytest.raises(RuntimeFault, match=r"^a: no transition for outcome 'failure'$") as err:
        run(ct, Scripted({"a": ["failure"]}))
    assert (err.value.path, err.value.state, err.value.skill) == ("a", "a", None)
    assert err.value.message == "no transition for outcome 'failure'"


def test_a_composite_without_a_transition_names_the_composite_not_its_last_state():
    pick = State(id="pick", kind="composite", loc=L(2), initial="a",
                 children=(action("a", "reach", 3, success="ok", failure="ko"),
                           final("ok", "success"), final("ko", "failure")),
                 transitions=(Transition("success", "done", L(2)),))
    t = task([pick, final("done", "success")], initial="pick")
    ct = compile_task(t, emb(), SPECS)
    with pytest.raises(RuntimeFault) as err:
        run(ct, Scripted({"pick/a": ["failure"]}))
    # The executor locates faults at the state entered last (pick/ko) only where the
    # fault has no place of its own: this one keeps the composite's.
    fault = err.value.located(path="pick/ko", skill="reach")
    assert (fault.path, fault.state, fault.skill) == ("pick", "pick", None)
    assert str(fault) == "pick: no transition for outcome 'failure'"


def test_an_unbound_tree_is_a_fault_at_the_first_state():
    t = task([action("a", "reach", 3, success="done"), final("done", "success")])
    ct = compile_task(t, emb(), SPECS)
    with pytest.raises(RuntimeFault, match=r"^a: the tree is not bound to a runtime") as err:
        ct.root.tick_once()
    assert err.value.path == "a"


def test_halt_reaches_running_act():
    t = task([action("a", "reach", 3, success="done"), final("done", "success")])
    ct = compile_task(t, emb(), SPECS)
    rt = Scripted({"a": ["success"]}, ticks=10)
    ct.bind(rt)
    ct.root.tick_once()
    ct.root.tick_once()
    ct.root.stop(Status.INVALID)
    assert ("halt", "a") in rt.log


def test_capability_errors_are_all_reported_with_location():
    t = task([action("a", "carry", 14, success="b"),
              action("b", "grasp", 20, success="done"),
              action("c", "fly", 25, success="done"),
              final("done", "success")])
    problems, _ = check(t, emb(caps=frozenset({"arms:1", "arms>=1"})), SPECS)
    text = [str(p) for p in problems]
    assert ("t.xml:14:5: state 'a' (carry) needs 2 arms (capability 'arms>=2'); embodiment "
            "'robo' has 1") in text
    assert any(s.startswith("t.xml:20:5: state 'b' (grasp) needs 'tactile'") for s in text)
    assert any(s.startswith("t.xml:25:5: state 'c': embodiment 'robo' has no implementation "
                            "of skill 'fly'") for s in text)
    with pytest.raises(CompileError) as err:
        compile_task(t, emb(caps=frozenset({"arms:1", "arms>=1"})), SPECS)
    assert len(err.value.diagnostics) == 3


def test_unmapped_hand_role_and_unregistered_implementation():
    s = State(id="a", kind="action", loc=L(4), skill="reach", params={"hand": "primery"},
              transitions=(Transition("success", "done", L(4)),))
    t = task([s, final("done", "success")])
    problems, _ = check(t, emb(skills={"reach": "raech"}), SPECS)
    msgs = " ".join(str(p) for p in problems)
    assert ("maps skill 'reach' to 'raech', which is not a registered skill "
            "(did you mean 'reach'?)") in msgs
    problems, _ = check(t, emb(), SPECS)
    assert "hand role 'primery' is not mapped" in str(problems[0])
    assert "(did you mean 'primary'?)" in str(problems[0])


def test_printed_tree_shows_states_transitions_and_leaves():
    t = task([action("a", "reach", 3, success="done", failure="bad"),
              final("done", "success"), final("bad", "failure")])
    text = compile_task(t, emb(), SPECS).render("ascii")
    assert "a: reach @arm [success->done | failure->bad]" in text
    for leaf in ("Predict", "Act", "Perceive", "done (final: success)"):
        assert leaf in text
    from forethought.architecture.tree_export import to_dot

    dot = to_dot(compile_task(t, emb(), SPECS))
    assert dot.startswith("digraph")


# ----------------------------------------------------------------------------- substitutions

TWO_ARM = {**SPECS, "handover": SkillSpec(
    "handover", "", (ParamSpec("hand", "hand", default="primary"),),
    needs=frozenset({"arms>=2"}))}


def one_arm_with_substitution(steps=("reach", "grasp")) -> EmbodimentSpec:
    import dataclasses

    return dataclasses.replace(emb(), substitutions={"handover": steps},
                               skills={"reach": "reach", "grasp": "grasp"})


def test_substitution_runs_the_steps_in_a_row_and_shows_in_the_tree():
    t = task([action("a", "handover", 3, success="done", failure="bad"),
              final("done", "success"), final("bad", "failure")])
    ct = compile_task(t, one_arm_with_substitution(), TWO_ARM)
    assert set(ct.states) == {"a/1_reach", "a/2_grasp"}
    assert all(cs.arm == "arm" for cs in ct.states.values())
    text = ct.render()
    assert "a (handover substituted: reach -> grasp) [success->done | failure->bad]" in text
    rt = Scripted({"a/1_reach": ["success"], "a/2_grasp": ["success"]})
    assert run(ct, rt)[-1] == Status.SUCCESS
    assert [e[1] for e in rt.log if e[0] == "predict"] == ["a/1_reach", "a/2_grasp"]
    assert ("exit", "a", "success", "done") in rt.log


def test_a_failing_step_fails_the_substituted_state():
    t = task([action("a", "handover", 3, success="done", failure="bad"),
              final("done", "success"), final("bad", "failure")])
    ct = compile_task(t, one_arm_with_substitution(), TWO_ARM)
    rt = Scripted({"a/1_reach": ["contact"]})
    assert run(ct, rt)[-1] == Status.FAILURE
    assert [e[1] for e in rt.log if e[0] == "predict"] == ["a/1_reach"]
    assert ("exit", "a", "failure", "bad") in rt.log


def test_substitution_steps_are_checked_too():
    t = task([action("a", "handover", 9, success="done"), final("done", "success")])
    problems, _ = check(t, one_arm_with_substitution(("reach", "carry2", "graps")), TWO_ARM)
    text = [str(p) for p in problems]
    prefix = ("t.xml:9:5: state 'a' (handover, substituted by reach -> carry2 -> graps on "
              "'robo'): ")
    assert prefix + ("step 2 (carry2) needs 2 arms (capability 'arms>=2'); embodiment 'robo' "
                     "has 1") in text
    assert prefix + "step 3 'graps' is not a registered skill (did you mean 'grasp'?)" in text


def test_substitution_steps_take_only_their_parameters_choices():
    """A step's value outside its spec's choices (mapped, or the state's by name) is located."""
    import dataclasses

    choosy = SkillSpec("grasp", "", (ParamSpec("hand", "hand", default="primary"),
                                     ParamSpec("grasp", "str", "", "auto",
                                               choices=("auto", "top", "side"))),
                       needs=frozenset({"arms>=1", "tactile"}))
    loose = SkillSpec("handover", "", (ParamSpec("hand", "hand", default="primary"),
                                       ParamSpec("grasp", "str", "", "")),
                      needs=frozenset({"arms>=2"}))
    specs = {**TWO_ARM, "grasp": choosy, "handover": loose}
    state = dataclasses.replace(action("a", "handover", 9, success="done"),
                                params={"hand": "primary", "grasp": "diagonal"})
    t = task([state, final("done", "success")])
    embodiment = dataclasses.replace(
        one_arm_with_substitution(("grasp", "grasp")),
        substitution_params={"handover": ({}, {"grasp": "sid"})})
    problems, _ = check(t, embodiment, specs)
    prefix = "t.xml:9:5: state 'a' (handover, substituted by grasp -> grasp on 'robo'): "
    problems_sorted = sorted(str(p) for p in problems)
    assert problems_sorted == [
        prefix + "step 1 (grasp): parameter 'grasp': 'diagonal' is not one of its values: "
                 "auto, top, side",
        prefix + "step 2 (grasp): parameter 'grasp': 'sid' is not one of its values: auto, "
                 "top, side (did you mean 'side'?)"]
    # The state's own value fits; the embodiment's mapped one still does not.
    fine = task([dataclasses.replace(state, params={"hand": "primary", "grasp": "top"}),
                 final("done", "success")])
    assert [str(p) for p in check(fine, embodiment, specs)[0]] == [problems_sorted[1]]
    mapped = dataclasses.replace(embodiment,
                                 substitution_params={"handover": ({}, {"grasp": "side"})})
    assert check(fine, mapped, specs)[0] == []
