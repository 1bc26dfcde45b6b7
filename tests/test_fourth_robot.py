"""A new robot is a config file: a Panda variant written here runs the shipped task.

This is the worked example of docs/embodiments.md ("Adding a robot"): the Panda
mounted 8 cm higher on a pedestal, turned by 0.25 rad, with grippier fingers,
needs nothing but its TOML file.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from forethought.architecture.cli import main
from forethought.architecture.embodiment import load_embodiment
from forethought.architecture.trace import read_trace

PANDA = Path(__file__).parents[1] / "architecture" / "embodiments" / "panda.toml"


def write_variant(folder: Path) -> Path:
    text = PANDA.read_text()
    edits = [
        (r'^name = "panda"', 'name = "panda_pedestal"'),
        (r"^base_position = \[.*?\]", "base_position = [-0.45, 0.0, 0.08]"),
        (r"^base_rpy = \[.*?\]", "base_rpy = [0.0, 0.0, 0.25]"),
        (r"^finger_friction = .*$", "finger_friction = 2.0"),
    ]
    for pattern, new in edits:
        text, count = re.subn(pattern, new, text, count=1, flags=re.M)
        assert count == 1, f"test setup: {pattern!r} not found in panda.toml"
    path = folder / "panda_pedestal.toml"
    path.write_text(text)
    return path


def test_variant_loads_with_its_own_mount(tmp_path):
    spec = load_embodiment(write_variant(tmp_path))
    assert spec.name == "panda_pedestal"
    assert spec.models[0].base_pose.position == (-0.45, 0.0, 0.08)
    assert spec.grippers[0].finger_friction == 2.0
    assert spec.capabilities == load_embodiment("panda").capabilities


@pytest.mark.slow
def test_variant_runs_pick_and_place_without_surprises(tmp_path, capsys):
    config = write_variant(tmp_path)
    trace = tmp_path / "t.jsonl"
    code = main(["run", "pick_and_place", "--embodiment", str(config), "--trace", str(trace),
                 "--quiet"])
    assert code == 0, capsys.readouterr().out
    events = read_trace(trace).events
    assert events[0]["embodiment"] == "panda_pedestal"
    assert not [e for e in events if e["event"] == "surprise"]
    assert events[-1]["success"] is True
