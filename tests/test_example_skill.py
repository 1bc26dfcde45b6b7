"""The example skill of docs/skills.md, taken from the page, runs in episodes and is compared.

The skill module and the task are the page's code blocks (marked
``<!-- example-skill: ... -->`` and ``<!-- example-task: ... -->``), written to
``tmp_path`` with a scenario; nothing of the project is edited. Nominal: the
declared signal ``squeeze_width`` is predicted, observed and within tolerance.
With a cube 20 % smaller than believed, it is a surprise on that signal, in
the spec's unit.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

import forethought as ft
from forethought.skills import registry

DOC = Path(__file__).resolve().parents[1] / "docs" / "skills.md"
CHANNEL = "skill:squeeze_width"


def doc_block(marker: str) -> tuple[str, str]:
    """(file name, code) of the fenced block right after ``<!-- marker: NAME -->`` in the page."""
    text = DOC.read_text(encoding="utf-8")
    found = re.search(rf"<!-- {marker}: (\S+) -->\n```\w+\n(.*?)\n```", text, flags=re.S)
    assert found, f"{DOC}: no code block after <!-- {marker}: ... -->"
    return found.group(1), found.group(2) + "\n"


def import_file(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture()
def example(tmp_path: Path) -> Iterator[Path]:
    """The page's skill registered and its task written; yields the task's path."""
    skill_name, skill_code = doc_block("example-skill")
    task_name, task_code = doc_block("example-task")
    (tmp_path / skill_name).write_text(skill_code, encoding="utf-8")
    (tmp_path / task_name).write_text(task_code, encoding="utf-8")
    module = import_file(tmp_path / skill_name)
    registry.register(module.Squeeze)
    try:
        yield tmp_path / task_name
    finally:
        registry.unregister("squeeze")
        sys.modules.pop(module.__name__, None)


def test_the_example_is_one_module_with_one_declared_signal(example: Path) -> None:
    spec = registry.get("squeeze").spec
    assert [(s.name, s.kind, s.unit) for s in spec.signals] == [("squeeze_width", "width", "m")]


def test_the_example_skill_runs_and_its_signal_is_compared(example: Path,
                                                           tmp_path: Path) -> None:
    trace = tmp_path / "nominal.jsonl"
    result = ft.run_episode(example, "panda", seed=0, trace=trace)
    assert result.success, result.fault
    assert [r.path for r in result.states] == ["approach", "descend", "feel"]
    events = ft.read_trace(trace)
    (predicted,) = [e for e in events.of("prediction") if e["path"] == "feel"]
    (observed,) = [e for e in events.of("outcome") if e["path"] == "feel"]
    width = predicted["signals"][CHANNEL]
    assert 0.045 < width < 0.055  # the 5 cm cube, fingers touching
    assert observed["signals"][CHANNEL] == pytest.approx(width, abs=0.002)
    assert not [s for s in result.surprises if s.channel == CHANNEL]

    smaller = tmp_path / "smaller_cube.toml"
    smaller.write_text('format = 1\nname = "smaller_cube"\n'
                       'description = "The cube is 20 % smaller than believed."\n'
                       '[[perturb]]\nobject = "cube"\nsize_scale = 0.8\n', encoding="utf-8")
    result = ft.run_episode(example, "panda", scenario=smaller, seed=0)
    (surprise,) = [s for s in result.surprises if s.channel == CHANNEL]
    assert (surprise.state, surprise.level) == ("feel", 1)
    assert surprise.observed == pytest.approx(0.04, abs=0.003)
    assert surprise.expected == pytest.approx(width, abs=0.002)
    assert re.match(r"skill:squeeze_width: observed 0\.0\d+ m, predicted 0\.0\d+ m "
                    r"\(difference [\d.e-]+ > [\d.e-]+ m\)", surprise.message), surprise.message
