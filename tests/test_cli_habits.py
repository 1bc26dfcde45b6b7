"""Command-line habits (issue 11, item 5): listings, shipped names, -v / -q, --version."""

from __future__ import annotations

import logging

import pytest

import forethought
from forethought.architecture.cli import main
from forethought.architecture.scenario import shipped_scenarios
from forethought.statemachines import shipped_tasks


def test_tasks_lists_every_shipped_task_with_its_file(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tasks"]) == 0
    out = capsys.readouterr().out
    for name, path in shipped_tasks().items():
        assert f"{name}" in out and str(path) in out
    assert "Pick up a 5 cm cube" in out  # each with its description


def test_scenarios_lists_every_shipped_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name, path in shipped_scenarios().items():
        assert name in out and str(path) in out
    assert "five times heavier" in out


def test_validate_takes_shipped_names_and_suggests_the_closest(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", "handover", "pick_and_place"]) == 0
    assert "2 file(s) valid" in capsys.readouterr().out
    assert main(["validate", "handovr", "pick_and_place"]) == 2
    err = capsys.readouterr().err
    assert "handovr: error: no task file 'handovr'" in err
    assert "did you mean 'handover'?" in err


@pytest.mark.parametrize(("argv", "level"), [
    (["embodiments"], None),
    (["-v", "embodiments"], logging.INFO),
    (["embodiments", "-vv"], logging.DEBUG),
    (["-q", "embodiments"], logging.ERROR),
])
def test_verbosity_sets_the_forethought_loggers_for_the_command(
        argv: list[str], level: int | None, capsys: pytest.CaptureFixture[str]) -> None:
    from forethought.architecture.cli import build_parser, configure_logging

    logger = logging.getLogger("forethought")
    before = logger.getEffectiveLevel()
    args = build_parser().parse_args(argv)
    restore = configure_logging(args.verbose, int(args.quiet))
    try:
        assert logger.getEffectiveLevel() == (before if level is None else level)
        logging.getLogger("forethought.bus.server").info("an info line")
        err = capsys.readouterr().err
        assert ("an info line" in err) == (level is not None and level <= logging.INFO)
    finally:
        restore()
    assert logger.getEffectiveLevel() == before
    assert main(argv) == 0  # and main leaves no setting behind
    assert logger.getEffectiveLevel() == before and logger.propagate


def test_run_quiet_still_means_summary_only_and_errors_only() -> None:
    from forethought.architecture.cli import build_parser

    args = build_parser().parse_args(["run", "pick_and_place", "--embodiment", "panda", "--quiet"])
    assert args.quiet and args.verbose == 0
    args = build_parser().parse_args(["run", "pick_and_place", "--embodiment", "panda", "-q"])
    assert args.quiet


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.strip() == f"forethought {forethought.__version__}"
