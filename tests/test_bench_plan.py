"""``forethought bench-plan``: its output parses, its counts add up, its figures are sane.

No timing is asserted (speed targets belong in the benchmark's printed figures).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from forethought.architecture.bench_plan import parse_obstacle_range, run_bench_plan
from forethought.architecture.cli import main
from forethought.architecture.interfaces.errors import InputError

_MS = r"median (?P<{0}med>[\d.]+) ms, p95 (?P<{0}p95>[\d.]+) ms"
_CPU = r" \(CPU median (?P<{0}cmed>[\d.]+) ms, p95 (?P<{0}cp95>[\d.]+) ms\)"
COUNT = re.compile(r"^  obstacles (?P<k>\d): targets (?P<n>\d+), feasible (?P<feas>\d+)$")
PA = re.compile(r"^    Pa: " + _MS.format("pa") + _CPU.format("pa")
                + r", solved (?P<ok>\d+)/(?P<n>\d+), solved "
                r"(?P<okf>\d+)/(?P<feas>\d+) feasible \((?P<rate>[\d.]+ %|-)\)$")
IK = re.compile(r"^    PyBullet IK: " + _MS.format("ik") + r", position error median "
                r"(?P<epmed>[\d.]+) mm max (?P<epmax>[\d.]+) mm, rotation error median "
                r"(?P<ermed>[\d.]+) rad max (?P<ermax>[\d.]+) rad, within tolerance "
                r"(?P<within>\d+)/(?P<n>\d+), colliding (?P<hit>\d+)/(?P<n2>\d+)$")
PB = re.compile(r"^  Pb: (?P<solves>\d+) solves, (" + _MS.format("pb") + _CPU.format("pb")
                + r"|median - ms, p95 - ms)$")
MOVES = re.compile(r"^  movements planned (?P<moves>\d+): (?P<bounced>\d+) with a bounce, "
                   r"(?P<refused>\d+) refused by name$")
FAILED = re.compile(r"^  Pa failed on feasible target \d+ \(\d obstacles\): .+$")
BUILT = re.compile(r"^  (solver built|computed) once: .+ in (?P<t>[\d.]+) s$")


def test_bench_plan_prints_figures_that_parse_and_add_up(capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    problems = 8
    assert main(["bench-plan", "--embodiment", "panda", "--problems", str(problems),
                 "--seed", "3", "--obstacles", "0-1"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("bench-plan: "))
    assert lines[start] == "bench-plan: embodiment panda (arm arm), 8 problems, seed 3"
    body = lines[start + 1:]
    built = [m for ln in body if (m := BUILT.match(ln))]
    # A "built once" line per solver the process had not built yet (other tests may have).
    assert all(float(m["t"]) > 0 for m in built)
    rest = [ln for ln in body if not BUILT.match(ln) and not FAILED.match(ln)]
    feasible_times = [ln for ln in rest if ln.startswith("    Pa on the feasible targets: ")]
    rest = [ln for ln in rest if ln not in feasible_times]
    assert len(feasible_times) == 2
    assert all(re.match(r"^    Pa on the feasible targets: (" + _MS.format("f") + _CPU.format("f")
                        + r"|median - ms, p95 - ms)$", ln) for ln in feasible_times)
    assert len(rest) == 2 * 3 + 2, rest  # two obstacle counts of three lines, Pb, movements
    targets = solved = missed = 0
    for j, k in enumerate((0, 1)):
        c, pa, ik = (COUNT.match(rest[3 * j]), PA.match(rest[3 * j + 1]),
                     IK.match(rest[3 * j + 2]))
        assert c and pa and ik, rest[3 * j: 3 * j + 3]
        n, feas = int(c["n"]), int(c["feas"])
        assert int(c["k"]) == k and n == int(pa["n"]) == int(ik["n"]) == int(ik["n2"]) == 4
        assert int(pa["feas"]) == feas <= n
        # A target Pa solved is feasible, so every single-shot success is one of the feasible.
        assert int(pa["okf"]) == int(pa["ok"]) <= feas
        assert 0 < float(pa["pamed"]) <= float(pa["pap95"])
        assert 0 < float(pa["pacmed"]) <= float(pa["pacp95"])
        assert 0 < float(ik["ikmed"]) <= float(ik["ikp95"])
        assert 0 <= float(ik["epmed"]) <= float(ik["epmax"])
        assert 0 <= float(ik["ermed"]) <= float(ik["ermax"]) <= np.pi
        assert int(ik["within"]) <= n and int(ik["hit"]) <= n
        targets += n
        solved += int(pa["ok"])
        missed += feas - int(pa["okf"])
    assert targets == problems
    assert sum(1 for ln in body if FAILED.match(ln)) == missed  # each miss says why
    pb, moves = PB.match(rest[6]), MOVES.match(rest[7])
    assert pb and moves, rest[6:]
    # A movement is planned for every target Pa solved; each bounce solves Pb at least once.
    assert int(moves["moves"]) == solved
    assert int(moves["bounced"]) + int(moves["refused"]) <= int(moves["moves"])
    assert int(pb["solves"]) >= int(moves["bounced"])
    if int(pb["solves"]):
        assert 0 < float(pb["pbmed"]) <= float(pb["pbp95"])
        assert 0 < float(pb["pbcmed"]) <= float(pb["pbcp95"])


def test_same_seed_same_outcomes_and_errors() -> None:
    a = run_bench_plan("panda", 4, 5, (1, 1))
    b = run_bench_plan("panda", 4, 5, (1, 1))
    fa, fb = a.counts[1], b.counts[1]
    assert fa.pa_ok == fb.pa_ok and fa.feasible == fb.feasible
    assert fa.ik_position_errors == fb.ik_position_errors
    assert fa.ik_collides == fb.ik_collides
    assert (a.moves, a.bounced, a.refused) == (b.moves, b.bounced, b.refused)


def test_obstacle_range_is_checked() -> None:
    assert parse_obstacle_range("0-3") == (0, 3)
    assert parse_obstacle_range("2") == (2, 2)
    for bad in ("4", "3-1", "a", "0-2-3", "-1"):
        with pytest.raises(InputError, match="--obstacles"):
            parse_obstacle_range(bad)


def test_bad_input_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench-plan", "--embodiment", "panda", "--obstacles", "5"]) == 2
    assert "--obstacles" in capsys.readouterr().err
    assert main(["bench-plan", "--embodiment", "no_such_robot", "--problems", "1"]) == 2
    assert "no_such_robot" in capsys.readouterr().err
