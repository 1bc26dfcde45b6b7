"""The executor's control flow on real physics, in process (no bus): fast episodes.

The robot is a PhysicsWorld (the same class the robot node serves), the
belief a BeliefWorld; tasks are small ones in tests/data/episodes/.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from forethought.architecture.compiler import compile_task
from forethought.architecture.executor import Episode, EpisodeOptions
from forethought.architecture.interfaces import Scenario
from forethought.architecture.interfaces.errors import (
    BusError,
    CommandRejected,
    RuntimeFault,
    SkillError,
)
from forethought.architecture.taskformat import load_task
from forethought.simulator.reality import build_reality
from forethought.skills.kinematics import kinematics_for
from forethought.world_model import BeliefWorld

DATA = Path(__file__).parent / "data" / "episodes"


class Recorder:
    def __init__(self) -> None:
        self.events: list[tuple[str, dict]] = []

    def __call__(self, event: str, **fields) -> None:
        self.events.append((event, fields))

    def of(self, name: str) -> list[dict]:
        return [f for e, f in self.events if e == name]


def episode(panda, task_file: str, robot=None, **options):
    task = load_task(DATA / task_file)
    compiled = compile_task(task, panda)
    world = robot or build_reality(panda, task.scene, Scenario("nominal"),
                                   np.random.default_rng(0))
    belief = BeliefWorld(panda, task.scene)
    sink = Recorder()
    ep = Episode(compiled, world, belief, kinematics_for(panda), sink=sink,
                 options=EpisodeOptions(**options))
    try:
        return ep.run(), sink, world
    finally:
        belief.close()


def test_predicted_contact_is_skipped_and_the_alternative_taken(panda):
    result, sink, world = episode(panda, "guarded_fallback.xml")
    try:
        assert result.success and result.fault is None and result.error is None
        # No fault, no fault fields: a nominal episode_end is what it always was.
        assert not [k for k in sink.of("episode_end")[0] if k.startswith("fault_")]
        poke = next(r for r in result.states if r.path == "poke")
        assert poke.skipped and poke.predicted == "contact" and poke.actual == "contact"
        # Skipped means not acted: the real arm never went down to the cube; it only
        # retreated, from its home posture, by 5 cm.
        outcomes = sink.of("outcome")
        assert [o["path"] for o in outcomes] == ["poke", "back_off"]
        assert outcomes[0]["skipped"] is True
        exits = [(x["path"], x["outcome"], x["next"]) for x in sink.of("state_exit")]
        assert exits == [("poke", "contact", "back_off"), ("back_off", "success", "done"),
                         ("done", "success", None)]
    finally:
        world.close()


def test_without_prediction_the_action_is_tried_for_real(panda):
    result, sink, world = episode(panda, "guarded_fallback.xml", predict=False)
    try:
        poke = next(r for r in result.states if r.path == "poke")
        assert not poke.skipped and poke.predicted is None and poke.actual == "contact"
        assert not sink.of("prediction")
        assert result.success
    finally:
        world.close()


def test_a_task_that_loops_without_progress_ends_as_a_task_failure_naming_the_loop(panda):
    result, sink, world = episode(panda, "loop.xml", max_state_entries=4)
    try:
        assert not result.success
        # Not a fault: the task's own loop, so the run exits 1 (failed), not 3 (fault).
        assert result.fault is None and result.error is None
        assert result.failure == (
            "stuck in a loop: more than 4 states entered without reaching a final state; "
            "the states poke repeated (5 times); bound the transition that closes the loop "
            "(<on ... max=\"3\" exhausted=\"...\"/>) or give it a way out")
        assert sink.events[-1][0] == "episode_end"
        end = sink.events[-1][1]
        assert end["failure"] == result.failure and end["fault"] is None
        assert not [k for k in end if k.startswith("fault_")]
        # The fifth entry of poke hit the budget: it is neither recorded as entered nor
        # predicted.
        assert [e["path"] for e in sink.of("state_enter")] == ["poke"] * 4
        assert len(sink.of("prediction")) == 4
    finally:
        world.close()


class RejectingWorld:
    """The real world, but its arbitrator refuses every command after a few steps."""

    def __init__(self, inner, after: int, error: Exception | None = None) -> None:
        self.inner, self.after, self.steps = inner, after, 0
        self.error = error or CommandRejected("arm: joint 'panda_joint1' step too large "
                                              "(scripted)")

    @property
    def control_dt(self):
        return self.inner.control_dt

    def read_state(self):
        return self.inner.read_state()

    def observe_objects(self):
        return self.inner.observe_objects()

    def step(self, command, n=1):
        self.steps += 1
        if self.steps > self.after:
            raise self.error
        return self.inner.step(command, n)

    def close(self):
        self.inner.close()


@pytest.mark.parametrize("predict", [True, False])
def test_a_rejected_command_is_a_fault_with_the_state_and_a_complete_record(panda, predict):
    task = load_task(DATA / "guarded_fallback.xml")
    real = build_reality(panda, task.scene, Scenario("nominal"), np.random.default_rng(0))
    robot = RejectingWorld(real, after=3)
    result, sink, _ = episode(panda, "guarded_fallback.xml", robot=robot, predict=predict)
    try:
        error = result.error
        assert isinstance(error, CommandRejected) and error is robot.error  # located, not wrapped
        assert (error.path, error.skill) in (("poke", "reach"), ("back_off", "retreat"))
        assert error.state == error.path
        assert result.fault == (f"{error.path} ({error.skill}): CommandRejected: arm: joint "
                                "'panda_joint1' step too large (scripted)")
        end = sink.events[-1]
        assert end[0] == "episode_end" and end[1]["success"] is False
        assert end[1]["sim_time"] > 0.0
        assert end[1]["fault"] == result.fault
        assert (end[1]["fault_type"], end[1]["fault_path"], end[1]["fault_skill"]) == (
            "CommandRejected", error.path, error.skill)
    finally:
        robot.close()


def test_a_lost_robot_is_a_fault_located_at_the_state_with_the_bus_error_as_cause(panda):
    task = load_task(DATA / "guarded_fallback.xml")
    real = build_reality(panda, task.scene, Scenario("nominal"), np.random.default_rng(0))
    lost = BusError("robot node 'robot' is gone (scripted)")
    robot = RejectingWorld(real, after=3, error=lost)
    result, sink, _ = episode(panda, "guarded_fallback.xml", robot=robot, predict=False)
    try:
        error = result.error
        assert type(error) is RuntimeFault and error.cause is lost
        assert (error.path, error.state, error.skill, error.kind) == (
            "poke", "poke", "reach", "BusError")
        assert result.fault == "poke (reach): BusError: robot node 'robot' is gone (scripted)"
        end = sink.events[-1][1]
        assert (end["fault_type"], end["fault_cause"]) == ("RuntimeFault", "BusError")
    finally:
        robot.close()


@pytest.mark.parametrize("predict", [True, False])
def test_a_skill_that_crashes_is_a_skill_error_at_its_state(panda, predict, monkeypatch):
    from forethought.architecture import executor

    reach = executor.registry.get("reach")

    class Crashing(reach):
        def step(self, state):
            raise ZeroDivisionError("scripted crash")

    monkeypatch.setattr(executor.registry, "get", lambda name: Crashing)
    result, sink, world = episode(panda, "guarded_fallback.xml", predict=predict)
    try:
        error = result.error
        assert isinstance(error, SkillError) and isinstance(error.cause, ZeroDivisionError)
        assert (error.path, error.skill, error.kind) == ("poke", "reach", "ZeroDivisionError")
        assert result.fault == "poke (reach): ZeroDivisionError: scripted crash"
        assert not sink.of("outcome")  # the first state never finished
        end = sink.events[-1][1]
        assert (end["fault_type"], end["fault_cause"]) == ("SkillError", "ZeroDivisionError")
    finally:
        world.close()


def test_a_bounded_retry_ends_in_its_exhausted_state_with_the_counts_traced(panda):
    result, sink, world = episode(panda, "bounded_poke.xml")
    try:
        # The poke ends in contact every time (predicted, so skipped): two retries, then
        # the bound sends the task to 'gave_up', a final failure: a task failure, no fault.
        assert not result.success and result.outcome == "failure"
        assert result.fault is None and result.failure is None
        exits = [(x["path"], x["next"], x.get("count"), x.get("max"), x.get("exhausted"))
                 for x in sink.of("state_exit")]
        assert exits == [("poke", "poke", 1, 2, False), ("poke", "poke", 2, 2, False),
                         ("poke", "gave_up", 2, 2, True), ("gave_up", None, None, None, None)]
        assert all(r.skipped and r.actual == "contact" for r in result.states)
    finally:
        world.close()


@pytest.mark.slow
def test_one_fragment_moves_two_objects_in_an_episode(panda):
    result, sink, world = episode(panda, "pick_two.xml")
    try:
        assert result.success, (result.fault, result.failure, result.conditions)
        assert result.surprises == []
        grasped = [e["params"]["object"] for e in sink.of("state_enter")
                   if e.get("skill") == "haptic_grasp"]
        assert grasped == ["cube_a", "cube_b"]
        # Moved in physics: the robot's vision (2 mm noise) sees each cube on its marker.
        seen = world.observe_objects()
        for cube, goal in (("cube_a", (0.1, 0.25)), ("cube_b", (0.25, 0.05))):
            x, y, _ = seen[cube].pose.position
            assert np.hypot(x - goal[0], y - goal[1]) < 0.03, (cube, x, y)
    finally:
        world.close()
