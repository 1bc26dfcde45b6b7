"""Forethought beside the user's own code: no name of ours is at the top of sys.path.

A researcher's project commonly has its own ``skills/``, ``simulator/`` or
``architecture/`` package. Installed, Forethought is the one package
``forethought``, so running it from inside such a folder, and importing both
the user's ``skills`` and ``forethought`` in one script, must work.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

#: Packages a user's project might have, named like our rooms.
USER_PACKAGES = ("skills", "simulator", "architecture", "world_model", "statemachines")

SCRIPT = """\
import skills                      # the user's own package, first on sys.path
import forethought
from forethought.skills import registry

assert skills.OWNER == "user", skills.__file__
assert "reach" in registry.specs()
task = forethought.load_task("pick_and_place")
robot = forethought.load_embodiment("panda")
tree = forethought.compile_task(task, robot)
print("user", skills.OWNER, "forethought", forethought.__version__, tree.root.name)
"""


def _user_folder(root: Path) -> Path:
    for name in USER_PACKAGES:
        pkg = root / name
        pkg.mkdir()
        (pkg / "__init__.py").write_text(f'OWNER = "user"\nNAME = "{name}"\n')
    # A module name of ours inside the user's package, to catch any bare import of it.
    (root / "skills" / "registry.py").write_text('raise ImportError("the user\'s registry")\n')
    (root / "user_script.py").write_text(SCRIPT)
    return root


def _run(cwd: Path, *args: str, timeout: float = 180.0) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, text=True,
                          capture_output=True, timeout=timeout, check=False)


def test_a_user_script_imports_its_own_skills_and_forethought(tmp_path: Path) -> None:
    folder = _user_folder(tmp_path)
    done = _run(folder, "user_script.py")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("user user forethought "), done.stdout


def test_python_m_forethought_version_from_a_user_folder(tmp_path: Path) -> None:
    done = _run(_user_folder(tmp_path), "-m", "forethought", "--version")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().startswith("forethought "), done.stdout


@pytest.mark.slow
def test_python_m_forethought_runs_an_episode_from_a_user_folder(tmp_path: Path) -> None:
    folder = _user_folder(tmp_path)
    done = _run(folder, "-m", "forethought", "run", "pick_and_place", "--embodiment", "panda",
                "--quiet")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "result: SUCCESS" in done.stdout, done.stdout
    # The default trace lands in the user's folder, not in ours.
    assert (folder / "traces" / "pick_and_place-panda-nominal-seed0.jsonl").is_file()


def test_the_user_folder_shadows_nothing(tmp_path: Path) -> None:
    """The folder really does shadow a bare ``skills`` import (so the tests above mean it)."""
    folder = _user_folder(tmp_path)
    probe = textwrap.dedent("""\
        import skills, simulator, architecture
        print(skills.OWNER, simulator.OWNER, architecture.OWNER)
    """)
    done = _run(folder, "-c", probe)
    assert done.stdout.split() == ["user"] * 3, done.stderr
