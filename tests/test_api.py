"""The public API of ``import forethought``: its names, and the example of docs/api.md."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import forethought as ft

DOC = Path(__file__).resolve().parents[1] / "docs" / "api.md"


def _example() -> str:
    """The script of the section "Example" of docs/api.md."""
    section = DOC.read_text().split("\n## Example\n", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) == 1, "the Example section of docs/api.md should have one python block"
    return blocks[0]


def test_the_top_level_names_resolve() -> None:
    for name in ft.__all__:
        assert getattr(ft, name) is not None, name
    assert set(dir(ft)) >= set(ft.__all__)
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", ft.__version__)
    with pytest.raises(AttributeError, match="no attribute 'load_robot'"):
        ft.load_robot  # noqa: B018


def test_importing_a_room_does_not_import_the_compiler() -> None:
    code = ("import sys, forethought.architecture.interfaces; "
            "print('forethought.architecture.compiler' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, check=True)
    assert done.stdout.strip() == "False"


def test_load_and_compile(tmp_path: Path) -> None:
    task = ft.load_task("pick_and_place")
    robot = ft.load_embodiment("dual_panda", roles=["primary=right"])
    assert robot.roles["primary"] == "right"
    text = ft.compile_task(task, robot).render("ascii")
    assert "approach" in text and "Predict" in text
    with pytest.raises(FileNotFoundError, match="did you mean 'pick_and_place'"):
        ft.load_task("pick_and_plase")
    bad = tmp_path / "bad.xml"
    bad.write_text('<task format="1" name="x"><hands/></task>\n')
    with pytest.raises(ft.InputError) as err:
        ft.load_task(bad)
    assert str(bad) in str(err.value)


@pytest.mark.slow
def test_the_docs_example_runs(tmp_path: Path) -> None:
    script = tmp_path / "example.py"
    script.write_text(_example())
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    lines = [ln for ln in done.stdout.splitlines() if "success=" in ln]
    assert len(lines) == 4, done.stdout
    assert all("success=True" in ln for ln in lines), done.stdout
    heavy = [ln for ln in lines if "heavy_object" in ln]
    assert all("surprises=0" not in ln for ln in heavy), done.stdout
    assert "skill:load" in done.stdout
