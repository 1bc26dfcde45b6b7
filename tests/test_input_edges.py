"""Input at the edges (issue 9, item 7): each is a located exit 2 or a quiet end, never a
traceback, a hang or a task run on the wrong arm."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from test_embodiment import assigned, edited
from test_embodiment import errors_of as embodiment_errors
from test_embodiment import has as embodiment_has

from forethought.architecture.cli import EXIT_BROKEN_PIPE, EXIT_INPUT, main
from forethought.architecture.interfaces.errors import EmbodimentError
from forethought.architecture.scenario import load_scenario

SCENARIO = """format = 1
name = "big"

[[perturb]]
object = "*"
mass_scale = {value}
"""


def _scenario_error(tmp_path: Path, value: str) -> tuple[str, int, int, str]:
    path = tmp_path / "big.toml"
    path.write_text(SCENARIO.format(value=value), encoding="utf-8")
    with pytest.raises(EmbodimentError) as info:
        load_scenario(path)
    (d,) = info.value.diagnostics
    return d.file, d.line, d.col, d.message


def test_an_integer_too_big_for_a_float_is_a_located_error(tmp_path: Path) -> None:
    file, line, col, message = _scenario_error(tmp_path, "1" + "0" * 400)
    assert file.endswith("big.toml") and (line, col) == (6, 1)
    assert message.startswith("perturb[0].mass_scale: must be a number a float can hold")
    assert "an integer of 401 digits" in message


def test_a_number_too_long_for_toml_points_at_the_number(tmp_path: Path) -> None:
    _, line, col, message = _scenario_error(tmp_path, "1" + "0" * 5000)
    assert (line, col) == (6, len("mass_scale = ") + 1)
    assert message == "invalid TOML: a number of 5001 digits (at most 4300 can be read)"


def test_an_embodiment_number_too_big_for_a_float_names_its_key(tmp_path: Path) -> None:
    msgs = embodiment_errors(tmp_path, edited(assigned("max_force", "9" * 320)))
    assert embodiment_has(msgs, "grippers[0].max_force", "float can hold", "of 320 digits")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "forethought", *args], capture_output=True,
                          text=True, timeout=60, check=False)


def test_validate_of_a_fifo_or_a_directory_is_located_and_does_not_block(
        tmp_path: Path) -> None:
    fifo = tmp_path / "task.xml"
    os.mkfifo(fifo)
    # In a subprocess with a timeout: a regression would block on opening the FIFO.
    done = _cli("validate", str(fifo))
    assert done.returncode == EXIT_INPUT, done.stderr
    assert f"{fifo}:1:1: cannot read the task file: it is not a regular file" in done.stderr
    done = _cli("validate", str(tmp_path))
    assert done.returncode == EXIT_INPUT, done.stderr
    assert f"{tmp_path}:1:1: cannot read the task file: it is a directory" in done.stderr


def test_an_unknown_role_is_an_input_error_listing_the_task_roles(capsys) -> None:
    code = main(["run", "pick_and_place", "--embodiment", "dual_panda",
                 "--role", "primay=right", "--quiet"])
    assert code == EXIT_INPUT
    err = capsys.readouterr().err
    assert ("--role primay=right: task 'pick_and_place' has no hand role 'primay' "
            "(did you mean 'primary'?); its roles: primary") in err


def test_a_known_role_still_maps_the_arm() -> None:
    from forethought.architecture.runner import load_all

    loaded = load_all("pick_and_place", "dual_panda", roles=["primary=right"])
    assert loaded.embodiment.roles["primary"] == "right"


def test_a_closed_pipe_ends_quietly() -> None:
    # The reader is gone before the compiler prints: `forethought compile ... | head`.
    read, write = os.pipe()
    os.close(read)
    done = subprocess.run([sys.executable, "-m", "forethought", "compile", "pick_and_place",
                           "--embodiment", "panda"], stdout=write, stderr=subprocess.PIPE,
                          text=True, timeout=60, check=False)
    os.close(write)
    assert done.returncode == EXIT_BROKEN_PIPE
    assert done.stderr == ""
