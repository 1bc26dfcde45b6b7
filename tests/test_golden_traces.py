"""Same seed, same trace: episodes compared event by event with traces recorded earlier.

The files in tests/data/golden_traces were recorded before the package was
restructured (issue 6), with the versions pinned in .ci/constraints.txt. Every
field but the wall-clock ones (and the dependency versions) must be identical.
A change that means to alter an episode re-records them with
``python tests/test_golden_traces.py --record`` and says so in its commit.

A ``samples`` event (the time series of a state's run, several kB each) is
kept and compared as a digest of each of its arrays, with its path, phase,
arms and length in the clear: the comparison stays exact (the arrays are
rounded, architecture/samples.py, so the digest of the same episode is the
same) while the golden files stay small. Where an episode departs, the
signals of its prediction and outcome events, kept in full, show how.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import pytest

import forethought as ft
from forethought.architecture.trace import strip_wall

GOLDEN = Path(__file__).parent / "data" / "golden_traces"
CASES = sorted(p.stem for p in GOLDEN.glob("*.jsonl"))


def _parse(stem: str) -> tuple[str, str, str, int]:
    task, embodiment, scenario, seed = stem.rsplit("-", 3)
    return task, embodiment, scenario, int(seed.removeprefix("seed"))


def digest(value: Any) -> str:
    """A short digest of a JSON value, as its compact text reads."""
    text = json.dumps(value, separators=(",", ":"), allow_nan=False)
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()[:16]


def _comparable(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = strip_wall(events)
    for e in out:
        e.pop("versions", None)
        if e.get("event") == "samples":
            e["time"] = digest(e["time"])
            e["q"] = {arm: digest(v) for arm, v in e["q"].items()}
            e["width"] = {arm: digest(v) for arm, v in e["width"].items()}
    return out


def _run(stem: str, trace: Path) -> list[dict[str, Any]]:
    task, embodiment, scenario, seed = _parse(stem)
    ft.run_episode(task, embodiment, scenario=scenario, seed=seed, trace=trace)
    # Through JSON once more, so floats compare as the recorded text reads back.
    return [json.loads(json.dumps(e)) for e in _comparable(ft.read_trace(trace).events)]


def test_there_are_golden_traces() -> None:
    assert len(CASES) >= 9, CASES


@pytest.mark.slow
@pytest.mark.parametrize("stem", CASES)
def test_episode_matches_its_golden_trace(stem: str, tmp_path: Path) -> None:
    recorded = [json.loads(line) for line in (GOLDEN / f"{stem}.jsonl").read_text().splitlines()]
    actual = _run(stem, tmp_path / "trace.jsonl")
    assert len(actual) == len(recorded), f"{stem}: {len(actual)} events, recorded {len(recorded)}"
    for got, want in zip(actual, recorded, strict=True):
        assert got == want, f"{stem}: event {want.get('seq')} ({want.get('event')}) differs"


if __name__ == "__main__" and sys.argv[1:] == ["--record"]:
    import tempfile

    for stem in CASES:
        with tempfile.TemporaryDirectory() as tmp:
            events = _run(stem, Path(tmp) / "t.jsonl")
        text = "".join(json.dumps(e, separators=(",", ":")) + "\n" for e in events)
        (GOLDEN / f"{stem}.jsonl").write_text(text)
        print(f"recorded {stem}")
