"""A plain (non-editable) install: one top-level package, its data files, and it runs.

The wheel is built once from this checkout. The quick test reads its file
list; the slow one installs it into a fresh virtual environment (its
dependencies seen from this test's environment, which .ci/setup installed at
the pinned versions of .ci/constraints.txt) and, from a folder outside the repository,
imports ``forethought``, lists its files with ``pip show -f`` and runs the
user-folder checks of tests/test_user_folder.py against that installation.
"""

from __future__ import annotations

import os
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest
from test_user_folder import _user_folder

REPO = Path(__file__).resolve().parents[1]
CONSTRAINTS = REPO / ".ci" / "constraints.txt"


def _clean_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--disable-pip-version-check",
         "--no-deps", "-w", str(out), str(REPO)],
        env=_clean_env(), capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    (built,) = out.glob("forethought-*.whl")
    return built


def _tops(names: list[str]) -> set[str]:
    return {n.split("/", 1)[0] for n in names}


def test_the_wheel_holds_one_package_and_its_data(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    dist_info = next(t for t in _tops(names) if t.endswith(".dist-info"))
    assert _tops(names) == {"forethought", dist_info}, sorted(_tops(names))
    for needed in ("forethought/__init__.py", "forethought/__main__.py", "forethought/py.typed",
                   "forethought/architecture/cli.py",
                   "forethought/statemachines/task.xsd",
                   "forethought/statemachines/pick_and_place.xml",
                   "forethought/architecture/embodiments/panda.toml",
                   "forethought/architecture/embodiments/iiwa_wsg50.urdf",
                   "forethought/simulator/scenarios/heavy_object.toml",
                   f"{dist_info}/licenses/LICENSE"):
        assert needed in names, f"{needed} missing from {wheel.name}"
    # The package's own top comes from architecture/_forethought, which is not a subpackage.
    assert not any(n.startswith("forethought/architecture/_forethought") for n in names)
    metadata = zipfile.ZipFile(wheel).read(f"{dist_info}/METADATA").decode()
    assert "License-Expression: MIT" in metadata


@pytest.mark.slow
def test_a_fresh_venv_install_works_outside_the_repository(wheel: Path, tmp_path: Path) -> None:
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    env = _clean_env()
    # The dependencies come from this test run's environment, appended after the fresh
    # venv's own site-packages: installing casadi, pinocchio and pybullet anew took 3 of
    # CI's 15 minutes, and .ci/setup already installs them at the pinned versions. A
    # path line in a .pth file runs no .pth file of that folder, so the development
    # install's editable finder stays out: `forethought` can only come from the wheel.
    (site,) = (env_dir / "lib").glob("python3*/site-packages")
    (site / "zz_test_dependencies.pth").write_text(
        "".join(f"{p}\n" for p in sys.path if p.endswith("site-packages")))
    install = subprocess.run(
        [str(py), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
         "--no-index", "--no-build-isolation", "-c", str(CONSTRAINTS), str(wheel)],
        env=env, capture_output=True, text=True, timeout=900, check=False)
    assert install.returncode == 0, install.stderr

    outside = tmp_path / "elsewhere"
    outside.mkdir()

    def run(*args: str, cwd: Path = outside) -> subprocess.CompletedProcess[str]:
        return subprocess.run([str(py), *args], cwd=cwd, env=env, capture_output=True,
                              text=True, timeout=300, check=False)

    where = run("-c", "import forethought; print(forethought.__file__, forethought.__version__)")
    assert where.returncode == 0, where.stderr
    assert str(env_dir) in where.stdout and str(REPO) not in where.stdout, where.stdout

    show = run("-m", "pip", "show", "-f", "forethought")
    assert show.returncode == 0, show.stderr
    files = show.stdout.split("Files:", 1)[1].split()
    assert files, show.stdout
    for f in files:
        top = f.split("/", 1)[0]
        assert top == "forethought" or top.endswith(".dist-info") or f.startswith("../"), f
    assert all(f.endswith("bin/forethought") for f in files if f.startswith("../")), files

    (tmp_path / "user").mkdir()
    folder = _user_folder(tmp_path / "user")
    script = run(str(folder / "user_script.py"), cwd=folder)
    assert script.returncode == 0, script.stderr
    assert script.stdout.startswith("user user forethought "), script.stdout
    episode = run("-m", "forethought", "run", "pick_and_place", "--embodiment", "panda",
                  "--quiet", cwd=folder)
    assert episode.returncode == 0, episode.stdout + episode.stderr
    assert "result: SUCCESS" in episode.stdout
