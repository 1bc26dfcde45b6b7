"""Trace samples and ``forethought plot``: what the skill read is recorded, and plotted as is.

The fast tests run a short episode in process (tests/data/episodes/two_reaches.xml:
two 1 s reaches in a composite, about 120 control periods of physics in all)
once for the module; the slow ones run a reach around a wall (biphasic hand
speed) and a whole pick and place over the bus.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from forethought.architecture.cli import main
from forethought.architecture.compiler import compile_task
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.executor import Episode, EpisodeOptions
from forethought.architecture.interfaces import ArmCommand, GripperCommand, RobotCommand, Scenario
from forethought.architecture.interfaces.errors import InputError
from forethought.architecture.interfaces.mock_robot import MockRobot
from forethought.architecture.plot import EPISODE, hand_speed, plot_data
from forethought.architecture.samples import DECIMALS, RecordingRobot, Samples, samples_of
from forethought.architecture.taskformat import load_task
from forethought.architecture.trace import Trace, TraceWriter, read_trace
from forethought.simulator.reality import build_reality
from forethought.skills.kinematics import kinematics_for
from forethought.world_model import BeliefWorld

DATA = Path(__file__).parent / "data" / "episodes"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def peaks(speed: np.ndarray) -> int:
    """Local maxima of a speed profile above 15 % of its largest value (as in
    tests/test_collision_physics.py)."""
    s = np.asarray(speed)
    inner = (s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:]) & (s[1:-1] > 0.15 * s.max())
    return int(inner.sum())


def run_traced(task_file: str, trace: Path) -> tuple[Any, dict[str, np.ndarray]]:
    """Run ``task_file`` on the Panda in process, traced to ``trace``; (result, final q)."""
    panda = load_embodiment("panda")
    task = load_task(DATA / task_file)
    world = build_reality(panda, task.scene, Scenario("nominal"), np.random.default_rng(0))
    belief = BeliefWorld(panda, task.scene)
    try:
        with TraceWriter(trace) as writer:
            writer.write("episode_start", format="1", task=task.name, embodiment="panda",
                         seed=0, versions={})
            episode = Episode(compile_task(task, panda), world, belief, kinematics_for(panda),
                              sink=writer.write, options=EpisodeOptions())
            result = episode.run()
        final = {arm: s.q.copy() for arm, s in world.read_state().arms.items()}
        return result, final
    finally:
        belief.close()
        world.close()


@pytest.fixture(scope="module")
def reaches(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, np.ndarray]]:
    trace = tmp_path_factory.mktemp("plot") / "two_reaches.jsonl"
    result, final = run_traced("two_reaches.xml", trace)
    assert result.success, [(r.path, r.actual, r.message) for r in result.states]
    return trace, final


@pytest.fixture(scope="module")
def kin() -> dict[str, Any]:
    return kinematics_for(load_embodiment("panda"))


# --------------------------------------------------------------------------- recording


def test_the_recorder_keeps_each_state_handed_on_once_and_the_arms_commanded() -> None:
    dual = load_embodiment("dual_panda")
    robot = MockRobot(dual)
    rec = RecordingRobot(robot)
    first = rec.read_state()
    assert rec.read_state().time == first.time  # a second read in the same period...
    left_q = np.asarray(dual.arm("left").home) + 0.1
    after = rec.step(RobotCommand(arms={"left": ArmCommand(q=left_q)}))
    rec.step(RobotCommand(grippers={"left": GripperCommand(width=0.02, speed=0.1, force=5.0)}))
    last = rec.step(None)
    s = rec.samples("move", "acted")
    assert s.n == 4  # ...is kept once
    np.testing.assert_array_equal(s.time, [first.time, after.time, after.time + robot.control_dt,
                                           last.time])
    assert list(s.q) == ["left"] and list(s.width) == ["left"]  # the right arm never moved
    np.testing.assert_array_equal(s.q["left"][0], first.arms["left"].q)
    np.testing.assert_array_equal(s.q["left"][1:], [left_q] * 3)
    assert s.width["left"][-1] == pytest.approx(last.grippers["left"].width)
    assert s.width["left"][-1] < s.width["left"][0]
    # The state's own arm is recorded even when the skill commands nothing.
    assert list(rec.samples("move", "acted", ["right", "left"]).q) == ["left", "right"]


def test_samples_round_trip_through_the_trace_rounded_with_non_finite_values(
        tmp_path: Path) -> None:
    q = np.array([[0.1234567891, -2.0], [np.nan, np.inf]])
    s = Samples("pick/grasp", "predicted", np.array([1.0, 1.0333333333]), {"arm": q},
                {"arm": np.array([0.0800000123, 0.05])})
    with TraceWriter(tmp_path / "t.jsonl") as w:
        w.write("samples", **s.fields())
    line = json.loads((tmp_path / "t.jsonl").read_text())
    assert line["q"]["arm"][1] == ["NaN", "Infinity"] and line["n"] == 2
    (back,) = samples_of(read_trace(tmp_path / "t.jsonl").events)
    assert (back.path, back.phase) == ("pick/grasp", "predicted")
    np.testing.assert_array_equal(back.time, np.round(s.time, DECIMALS["time"]))
    np.testing.assert_array_equal(back.q["arm"], np.round(q, DECIMALS["q"]))
    np.testing.assert_array_equal(back.width["arm"], [0.08, 0.05])


def test_samples_refuse_series_of_another_length_or_an_unknown_phase() -> None:
    with pytest.raises(ValueError, match="q of arm 'arm' has 1 rows, time has 2"):
        Samples("s", "acted", np.zeros(2), {"arm": np.zeros((1, 7))}, {})
    with pytest.raises(ValueError, match="phase must be one of"):
        Samples("s", "planned", np.zeros(0), {}, {})
    with pytest.raises(ValueError, match="samples event 3: missing field 'q'"):
        Samples.from_event({"event": "samples", "seq": 3, "path": "s", "phase": "acted",
                            "time": []})


def test_hand_speed_is_the_norm_of_the_paths_derivative() -> None:
    t = np.array([0.0, 0.1, 0.3, 0.4])  # uneven spacing
    tip = np.outer(t, [0.3, 0.0, 0.4])  # a straight line at 0.5 m/s
    np.testing.assert_allclose(hand_speed(t, tip), 0.5)
    assert hand_speed(t[:1], tip[:1]).tolist() == [0.0]
    with pytest.raises(ValueError, match="strictly increasing"):
        hand_speed(np.array([0.0, 0.0]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"tip: expected shape \(4, 3\)"):
        hand_speed(t, tip[:, :2])


# --------------------------------------------------------------------------- an episode


def test_each_action_state_has_its_predicted_and_acted_samples_at_the_control_rate(
        reaches: tuple[Path, dict[str, np.ndarray]]) -> None:
    trace = read_trace(reaches[0])
    names = [(e["event"], e.get("path"), e.get("phase")) for e in trace.events
             if e["event"] in ("prediction", "samples", "outcome")]
    assert names == [(ev, p, ph) for p in ("go/to_a", "go/to_b")
                     for ev, ph in (("prediction", None), ("samples", "predicted"),
                                    ("outcome", None), ("samples", "acted"))]
    enter = {e["path"]: e["sim_time"] for e in trace.of("state_enter")}
    dt = load_embodiment("panda").controller.control_dt
    for s in samples_of(trace.events):
        assert list(s.q) == ["arm"] and s.q["arm"].shape == (s.n, 7)
        np.testing.assert_allclose(np.diff(s.time), dt, atol=2e-6)
        assert s.time[0] == pytest.approx(enter[s.path], abs=1e-6)
    acted = [s for s in samples_of(trace.events) if s.phase == "acted"]
    # The action's last sample is where the next state starts, and where the arm ended.
    assert acted[0].time[-1] == pytest.approx(enter["go/to_b"], abs=1e-6)
    np.testing.assert_allclose(acted[-1].q["arm"][-1], reaches[1]["arm"], atol=1e-5)


def test_the_plotted_arrays_are_the_traces(reaches: tuple[Path, dict[str, np.ndarray]],
                                           kin: dict[str, Any]) -> None:
    trace = read_trace(reaches[0])
    recorded = samples_of(trace.events)
    data = plot_data(trace, "go", kin)
    assert data.state == "go" and set(data.phases) == {"predicted", "acted"}
    for phase, series in data.phases.items():
        a, b = [s for s in recorded if s.phase == phase]
        # to_b starts where to_a ended: that sample is plotted once.
        assert b.time[0] == a.time[-1]
        np.testing.assert_array_equal(series.time, np.concatenate([a.time, b.time[1:]]))
        np.testing.assert_array_equal(series.q["arm"],
                                      np.concatenate([a.q["arm"], b.q["arm"][1:]]))
        np.testing.assert_array_equal(series.width["arm"],
                                      np.concatenate([a.width["arm"], b.width["arm"][1:]]))
        for i in (0, len(series.time) // 2, -1):
            np.testing.assert_allclose(series.tip["arm"][i], kin["arm"].fk(series.q["arm"][i])[0])
    acted = [s for s in recorded if s.phase == "acted"]
    assert data.boundaries == [(float(s.time[0]), s.path) for s in acted]
    # One state by the end of its path; the whole episode.
    one = plot_data(trace, "to_b", kin, ["acted"])
    np.testing.assert_array_equal(one.phases["acted"].q["arm"], acted[1].q["arm"])
    assert one.boundaries == []
    whole = plot_data(trace, EPISODE, kin).phases["acted"]
    assert len(whole.time) == len(data.phases["acted"].time)


def test_a_direct_reach_has_a_bell_shaped_hand_speed(reaches: tuple[Path, dict[str, np.ndarray]],
                                                     kin: dict[str, Any]) -> None:
    trace = read_trace(reaches[0])
    for path in ("go/to_a", "go/to_b"):
        for phase in ("predicted", "acted"):
            speed = plot_data(trace, path, kin, [phase]).phases[phase].speed["arm"]
            assert peaks(speed) == 1, (path, phase, np.round(speed, 3).tolist())
            top = speed.max()
            assert top > 0.1, f"{path} {phase}: peak {top:.3f} m/s"
            # Minimum jerk: it starts and ends at rest, the peak in the middle third.
            assert speed[0] < 0.1 * top and speed[-1] < 0.1 * top
            assert len(speed) / 3 < int(np.argmax(speed)) < 2 * len(speed) / 3


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def test_plot_writes_a_png_of_every_panel(reaches: tuple[Path, dict[str, np.ndarray]],
                                          tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                          ) -> None:
    out = tmp_path / "sub" / "go.png"
    assert main(["plot", str(reaches[0]), "--state", "go", "-o", str(out)]) == 0
    assert png_size(out) == (1500, 850)
    assert out.stat().st_size > 30_000  # five panels of lines, not an empty canvas
    printed = capsys.readouterr().out
    assert "go (predicted 66 samples, acted 66 samples)" in printed, printed


@pytest.mark.parametrize(("args", "message"), [
    (["--state", "go/to_bb"], "--state go/to_bb: no such state in the trace (did you mean "
                              "'go/to_b'?); its states: go, go/to_a, go/to_b, go/there, done"),
    (["--state", "there"], "no predicted/acted samples recorded for 'go/there' (a final state"),
    (["--state", "go", "--embodiment", "no_such_robot"], "cannot load the embodiment "
                                                         "'no_such_robot'"),
])
def test_a_state_without_samples_is_an_input_error_exit_2(
        reaches: tuple[Path, dict[str, np.ndarray]], tmp_path: Path,
        capsys: pytest.CaptureFixture[str], args: list[str], message: str) -> None:
    out = tmp_path / "x.png"
    assert main(["plot", str(reaches[0]), *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.startswith(str(reaches[0])), err
    assert not out.exists()


def test_a_trace_without_samples_or_no_trace_is_an_input_error_exit_2(
        reaches: tuple[Path, dict[str, np.ndarray]], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    old = tmp_path / "old.jsonl"
    old.write_text("".join(line for line in reaches[0].read_text().splitlines(keepends=True)
                           if '"event":"samples"' not in line))
    assert read_trace(old).of("prediction")  # an otherwise complete trace
    assert main(["plot", str(old), "--state", "go", "-o", str(tmp_path / "x.png")]) == 2
    assert "the trace has no 'samples' events" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "none.jsonl"), "--all", "-o", "x.png"]) == 2
    assert "none.jsonl: no such trace file" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:  # neither --state nor --all
        main(["plot", str(old), "-o", "x.png"])
    assert usage.value.code == 2
    assert "one of the arguments --state --all is required" in capsys.readouterr().err


def test_a_name_two_states_end_with_must_be_given_whole(kin: dict[str, Any]) -> None:
    events = [{"event": "state_enter", "path": p, "sim_time": 0.0} for p in ("a/x", "b/x")]
    events.append({"event": "samples", "path": "a/x", "phase": "acted", "time": [], "q": {},
                   "width": {}})
    with pytest.raises(InputError, match="more than one state ends so: a/x, b/x"):
        plot_data(Trace(events, False), "x", kin)


# --------------------------------------------------------------------------- slow


@pytest.mark.slow
def test_a_reach_around_a_wall_has_a_biphasic_hand_speed(tmp_path: Path,
                                                         kin: dict[str, Any]) -> None:
    """Seed 000 §3 and fig. 2: a movement through a bounce posture has two speed peaks."""
    result, _ = run_traced("around_wall.xml", tmp_path / "t.jsonl")
    assert result.success, [(r.path, r.actual, r.message) for r in result.states]
    to_b = next(r for r in result.states if r.path == "go/to_b")
    assert "bounce" in to_b.message, to_b.message
    trace = read_trace(tmp_path / "t.jsonl")
    for phase in ("predicted", "acted"):
        speed = plot_data(trace, "go/to_b", kin, [phase]).phases[phase].speed["arm"]
        assert peaks(speed) == 2, (phase, np.round(speed, 3).tolist())
    out = tmp_path / "wall.png"
    assert main(["plot", str(tmp_path / "t.jsonl"), "--state", "go", "-o", str(out)]) == 0
    assert png_size(out) == (1500, 850)


@pytest.mark.slow
def test_a_pick_and_place_over_the_bus_records_and_plots_every_state(
        tmp_path: Path, kin: dict[str, Any], capsys: pytest.CaptureFixture[str]) -> None:
    """The acted samples come through the remote robot: what the skill read over the bus."""
    trace = tmp_path / "t.jsonl"
    assert main(["run", "pick_and_place", "--embodiment", "panda", "--trace", str(trace),
                 "--quiet"]) == 0
    events = read_trace(trace)
    actions = [e["path"] for e in events.of("state_enter") if e["kind"] == "action"]
    recorded = samples_of(events.events)
    assert [(s.path, s.phase) for s in recorded] == [
        (p, ph) for p in actions for ph in ("predicted", "acted")]
    # Nominal: the belief simulates what the robot does; the arm follows the same path.
    # The grasp closes the loop on the real contact: it centres the hand on the first
    # finger's touch and yields to the table's push, so with the believed object about a
    # millimetre off (vision noise) it moves the arm by about a milliradian more or less
    # and may take a period or two longer. Every other state follows its plan.
    for pred, act in zip(recorded[::2], recorded[1::2], strict=True):
        closed_loop = pred.path.endswith("grasp")
        assert abs(pred.n - act.n) <= (2 if closed_loop else 0), (pred.path, pred.n, act.n)
        n = min(pred.n, act.n)
        bound = 5e-3 if closed_loop else 1e-3
        assert np.abs(pred.q["arm"][:n] - act.q["arm"][:n]).max() < bound, pred.path
    out = tmp_path / "all.png"
    assert main(["plot", str(trace), "--all", "--phase", "acted", "-o", str(out)]) == 0
    assert png_size(out) == (1500, 850)
    rows = sum(s.n for s in recorded if s.phase == "acted") - (len(actions) - 1)
    assert f"plot: (episode) (acted {rows} samples) -> {out}" in capsys.readouterr().out
