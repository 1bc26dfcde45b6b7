"""Whole episodes: the demo task end to end, scenarios, determinism, two processes, faults.

These run real physics in two PyBullet worlds over zenoh, so they are marked
slow; each episode takes a few seconds.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from forethought.architecture.cli import main
from forethought.architecture.runner import load_all, local_robot, run_episode
from forethought.architecture.trace import read_trace, strip_wall

pytestmark = pytest.mark.slow


def run_cli(*args: str) -> int:
    return main(list(args))


def events(path: Path) -> list[dict]:
    trace = read_trace(path)
    assert not trace.truncated, f"{path} is truncated"
    return trace.events


def test_pick_and_place_nominal_succeeds_without_surprises(tmp_path, capsys):
    trace = tmp_path / "t.jsonl"
    code = run_cli("run", "pick_and_place", "--embodiment", "panda", "--trace", str(trace))
    out = capsys.readouterr().out
    assert code == 0, out
    assert "result: SUCCESS" in out
    evs = events(trace)
    kinds = [e["event"] for e in evs]
    assert kinds[0] == "episode_start" and kinds[-1] == "episode_end"
    for name in ("state_enter", "prediction", "outcome", "state_exit"):
        assert name in kinds
    assert "surprise" not in kinds
    end = evs[-1]
    assert end["success"] is True and end["sim_time"] > 5.0
    # The cube really moved in the (simulated) real world: its perceived final position
    # is on the goal marker, 0.25 m from where it started.
    outcomes = [e for e in evs if e["event"] == "outcome" and not e["skipped"]]
    first = outcomes[0]["signals"]["object_position:cube"]
    last = outcomes[-1]["signals"]["object_position:cube"]
    assert abs(last[1] - first[1]) > 0.2
    # Every action state was predicted before it was acted.
    predicted = [e["path"] for e in evs if e["event"] == "prediction"]
    acted = [e["path"] for e in outcomes]
    assert predicted == acted


@pytest.mark.parametrize(("scenario", "channel"), [
    ("heavy_object", "skill:load"),
    ("displaced_object", "object_position:cube"),
])
def test_perturbed_scenarios_raise_surprise_and_update_belief(tmp_path, scenario, channel):
    trace = tmp_path / "t.jsonl"
    run_cli("run", "pick_and_place", "--embodiment", "panda", "--scenario", scenario,
            "--trace", str(trace), "--quiet")
    evs = events(trace)
    surprises = [e for e in evs if e["event"] == "surprise"]
    assert any(s["channel"] == channel and s["level"] == 1 for s in surprises), surprises
    updates = [e for e in evs if e["event"] == "belief_update"]
    field = "mass" if scenario == "heavy_object" else "position"
    assert any(u["field"] == field and u["object"] == "cube" for u in updates), updates


def test_same_seed_same_trace_apart_from_wall_fields(tmp_path):
    loaded = load_all("pick_and_place", "panda", "displaced_object")
    traces = []
    for k in range(2):
        path = tmp_path / f"{k}.jsonl"
        with local_robot(loaded, seed=7) as (_bus, robot, _timed):
            run_episode(loaded, robot, seed=7, trace_path=path)
        traces.append(strip_wall(events(path)))
    assert traces[0] == traces[1]


def test_predicted_failure_takes_the_alternative(tmp_path):
    trace = tmp_path / "t.jsonl"
    code = run_cli("run", "grasp_fallback", "--embodiment", "panda", "--trace", str(trace),
                   "--quiet")
    evs = events(trace)
    skipped = [e for e in evs if e["event"] == "outcome" and e["skipped"]]
    assert skipped, "the first grasp attempt should have been predicted to fail and skipped"
    assert skipped[0]["outcome"] != "success"
    assert code == 0
    assert evs[-1]["success"] is True


def _start_sim(*extra: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "forethought", "sim", "--task", "pick_and_place",
         "--embodiment", "panda", "--listen", "tcp/127.0.0.1:0", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    assert proc.stdout is not None
    endpoint = None
    for line in proc.stdout:
        m = re.search(r"listening on (tcp/127\.0\.0\.1:\d+)", line)
        if m:
            endpoint = m.group(1)
            break
    if endpoint is None:
        _stop(proc, signal.SIGKILL)
        pytest.fail("the sim process did not report its endpoint")
    return proc, endpoint


def _stop(proc: subprocess.Popen, sig: int = signal.SIGTERM) -> None:
    """End the sim process and close its pipe (an open pipe is a ResourceWarning)."""
    if proc.poll() is None:
        proc.send_signal(sig)
    proc.wait(timeout=10)
    if proc.stdout is not None:
        proc.stdout.close()


def test_two_processes_give_the_same_episode_as_one(tmp_path):
    one = tmp_path / "one.jsonl"
    assert run_cli("run", "pick_and_place", "--embodiment", "panda", "--seed", "3",
                   "--trace", str(one), "--quiet") == 0
    proc, endpoint = _start_sim("--seed", "3")
    try:
        two = tmp_path / "two.jsonl"
        code = run_cli("run", "pick_and_place", "--embodiment", "panda", "--seed", "3",
                       "--connect", endpoint, "--trace", str(two), "--quiet")
        assert code == 0
    finally:
        _stop(proc)
    assert strip_wall(events(one)) == strip_wall(events(two))


def test_robot_node_killed_mid_episode_ends_in_fault_with_trace(tmp_path):
    proc, endpoint = _start_sim()
    trace = tmp_path / "t.jsonl"
    result: dict[str, int] = {}

    def run() -> None:
        result["code"] = run_cli("run", "pick_and_place", "--embodiment", "panda",
                                 "--connect", endpoint, "--trace", str(trace), "--quiet")

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    # Kill the node once the episode is under way (a prediction has been traced).
    for _ in range(200):
        if trace.exists() and '"prediction"' in trace.read_text():
            break
        worker.join(timeout=0.05)
    _stop(proc, signal.SIGKILL)
    worker.join(timeout=15)
    assert not worker.is_alive(), "the episode hung after its robot node died"
    assert result["code"] == 3
    trace_events = read_trace(trace).events
    end = trace_events[-1]
    assert end["event"] == "episode_end" and end["success"] is False
    assert "gone" in end["fault"] or "BusError" in end["fault"]
    assert any(e["event"] == "prediction" for e in trace_events)


def _free_loopback_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_an_outside_client_watches_a_run_live(tmp_path):
    """``run --listen`` lets a plain zenoh client (here: our Bus) watch events and telemetry.

    It is a watch feed only: the robot's keys are not served there (issue 9).
    """
    from forethought.architecture.bus import Bus
    from forethought.architecture.interfaces.errors import BusError

    endpoint = f"tcp/127.0.0.1:{_free_loopback_port()}"
    result: dict[str, int] = {}

    def run() -> None:
        result["code"] = run_cli("run", "pick_and_place", "--embodiment", "panda", "--listen",
                                 endpoint, "--trace", str(tmp_path / "t.jsonl"), "--quiet")

    with Bus(connect=[endpoint]) as watcher:
        events = watcher.subscribe("forethought/episode/*/events")
        telemetry = watcher.subscribe("forethought/robot/*/telemetry")
        worker = threading.Thread(target=run, daemon=True)
        worker.start()
        seen: list[dict] = []
        probed = False
        while worker.is_alive() or len(seen) == 0:
            got = events.get(timeout=0.5)
            if got is None and not worker.is_alive():
                break
            if got is not None:
                seen.append(got[1])
            if got is not None and not probed:
                # The robot is not served on the watch feed: an outside client can't drive it.
                probed = True
                assert not watcher.alive_tokens("forethought/robot/*/alive")
                for leaf in ("step", "shutdown", "info"):
                    with pytest.raises(BusError, match="no reply"):
                        watcher.query(f"forethought/robot/robot/{leaf}", {"n": 1}, timeout=0.3)
        worker.join(timeout=30)
        states = telemetry.get(timeout=0.5)
    assert probed
    assert result.get("code") == 0
    names = {e["event"] for e in seen}
    assert {"prediction", "outcome", "state_exit"} <= names, names
    assert seen[-1]["event"] == "episode_end" and seen[-1]["success"] is True
    assert states is not None and "arms" in states[1]


def test_connecting_to_a_node_of_another_episode_is_refused(tmp_path, capsys):
    proc, endpoint = _start_sim("--seed", "3", "--scenario", "heavy_object")
    try:
        code = run_cli("run", "pick_and_place", "--embodiment", "panda", "--seed", "4",
                       "--connect", endpoint, "--trace", str(tmp_path / "t.jsonl"), "--quiet")
        err = capsys.readouterr().err
    finally:
        _stop(proc)
    assert code == 2
    assert "the robot node serves scenario 'heavy_object', this run expects 'nominal'" in err
    assert "the robot node serves seed 3, this run expects 4" in err
    assert not (tmp_path / "t.jsonl").exists()
