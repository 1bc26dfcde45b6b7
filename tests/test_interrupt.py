"""Clean ends (issue 9, item 6): Ctrl-C or SIGTERM of `run` ends the episode as a recorded
fault, with `episode_end` in the trace and exit 3; `run --connect` to nothing gives up after
`--connect-timeout`; `sim` without an endpoint is an input error."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from forethought.architecture.cli import EXIT_FAULT, EXIT_INPUT, main


def _events(trace: Path) -> list[dict]:
    if not trace.exists():
        return []
    lines = trace.read_text().splitlines()
    return [json.loads(line) for line in lines if line.endswith("}")]


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_a_signal_ends_the_episode_as_a_recorded_fault(tmp_path: Path, sig: signal.Signals
                                                        ) -> None:
    trace = tmp_path / "t.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "forethought", "run", "pick_and_place", "--embodiment", "panda",
         "--quiet", "--trace", str(trace)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        deadline = time.monotonic() + 120
        # Mid-episode: a state entered, the episode not over. Only the new bytes are read:
        # parsing the whole growing trace each time took seconds on a loaded machine, and
        # the episode had ended before the signal went.
        seen = b""
        while b'"event":"state_enter"' not in seen:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the episode never entered a state"
            time.sleep(0.02)
            if trace.exists():
                with trace.open("rb") as f:
                    f.seek(len(seen))
                    seen += f.read()
        assert proc.poll() is None, "the episode ended before the signal could be sent"
        sent = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
        ended = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == EXIT_FAULT, (out, err)
    # Not a hang (issue 9 asks for 2 s; 0.11-0.14 s on an idle machine: a bound for a
    # shared, loaded one, not a timing test).
    assert ended < 10.0, f"took {ended:.2f} s to end after {sig.name}"
    events = _events(trace)
    end = events[-1]
    assert end["event"] == "episode_end", end
    assert end["success"] is False
    assert f"interrupted by {sig.name}" in end["fault"]
    assert end["fault_cause"] == "KeyboardInterrupt"
    assert end["fault_path"], end  # located at the state that was running
    assert f"interrupted by {sig.name}" in out + err


def test_run_connect_to_nothing_gives_up_after_the_timeout(capsys) -> None:
    t0 = time.monotonic()
    # A loopback port nobody listens on: the first port of a socket we close at once.
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = main(["run", "pick_and_place", "--embodiment", "panda",
                 "--connect", f"tcp/127.0.0.1:{port}", "--connect-timeout", "1"])
    took = time.monotonic() - t0
    out, err = capsys.readouterr()
    assert code == EXIT_FAULT
    assert f"waiting up to 1 s for the robot node at tcp/127.0.0.1:{port}" in out
    assert "robot node 'robot' not found" in err
    assert took < 15, took


def test_sim_without_an_endpoint_is_an_input_error(capsys) -> None:
    code = main(["sim", "--task", "pick_and_place", "--embodiment", "panda"])
    assert code == EXIT_INPUT
    assert "sim: give --listen ENDPOINT" in capsys.readouterr().err
