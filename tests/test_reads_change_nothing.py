"""Reads never change the world (issue 9, item 5): the simulated reality's sensors give
the same readings whether nobody, the executor or twenty watchers read them between steps.

Two realities of one seed get the same commands; one is read 20 times (state and vision)
after every step, the other only where the executor would read it. Cheap: no episode,
a few dozen control periods of physics per case.
"""

from __future__ import annotations

import numpy as np
import pytest

from forethought.architecture.interfaces import ArmCommand, GripperCommand, RobotCommand
from forethought.architecture.runner import load_all, reality_rng
from forethought.simulator.physics import vision_noise
from forethought.simulator.reality import build_reality

READS = 20


def _commands(world, steps: int) -> list[RobotCommand]:
    """A slow joint sweep of every arm with its gripper closing: real motion, no contact."""
    start = world.read_state()
    out = []
    for k in range(1, steps + 1):
        arms = {a: ArmCommand(q=s.q + 0.002 * k * np.sign(np.arange(len(s.q)) % 2 - 0.5))
                for a, s in start.arms.items()}
        grippers = {a: GripperCommand(width=0.02, speed=0.05, force=10.0)
                    for a in start.grippers}
        out.append(RobotCommand(arms=arms, grippers=grippers))
    return out


def _episode(embodiment: str, scenario: str, seed: int, reads: int) -> list:
    """Step a fresh reality through the commands; return what 'the executor' read."""
    loaded = load_all("pick_and_place", embodiment, scenario)
    world = build_reality(loaded.embodiment, loaded.task.scene, loaded.scenario,
                          reality_rng(seed))
    try:
        # The same first reading in both runs (the commands are built from it): a read
        # before any step is itself part of the test below.
        for _ in range(reads):
            world.observe_objects()
        commands = _commands(world, 24)
        seen = []
        for k, command in enumerate(commands):
            state = world.step(command, 2)
            for _ in range(reads):  # the watchers
                world.observe_objects()
                world.read_state()
            if k % 8 == 7:  # the executor, now and then
                seen.append((state, world.read_state(), world.observe_objects()))
        return seen
    finally:
        world.close()


def _same(a, b) -> None:
    assert len(a) == len(b)
    for (sa, ra, oa), (sb, rb, ob) in zip(a, b, strict=True):
        for x, y in ((sa, sb), (ra, rb)):
            assert x.time == y.time
            for arm in x.arms:
                assert np.array_equal(x.arms[arm].q, y.arms[arm].q)
                assert np.array_equal(x.arms[arm].wrist_wrench, y.arms[arm].wrist_wrench)
            assert x.grippers == y.grippers
        assert oa == ob


@pytest.mark.parametrize(("embodiment", "scenario", "seed"), [
    ("panda", "nominal", 0),
    ("iiwa_wsg50", "displaced_object", 5),
    ("dual_panda", "heavy_object", 11),
])
def test_watchers_reads_leave_the_readings_as_they_were(embodiment: str, scenario: str,
                                                         seed: int) -> None:
    quiet = _episode(embodiment, scenario, seed, reads=0)
    watched = _episode(embodiment, scenario, seed, reads=READS)
    _same(quiet, watched)
    # The noise is there (the comparison is not of noise-free readings): vision's
    # positions move between readings although the objects rest on the table.
    positions = {tuple(o.pose.position) for _, _, obs in quiet for o in obs.values() if o.visible}
    assert len(positions) == sum(len(obs) for _, _, obs in quiet)


def test_vision_noise_is_a_function_of_the_reading_alone() -> None:
    seed = np.random.SeedSequence(42).spawn(1)[0]
    a = vision_noise(seed, 7, 3, 0.002)
    assert a.shape == (3, 3)
    assert np.array_equal(a, vision_noise(seed, 7, 3, 0.002))  # read again: the same
    assert not np.array_equal(a, vision_noise(seed, 8, 3, 0.002))  # the next reading differs
    # an object added later leaves the others' rows as they were
    assert np.array_equal(vision_noise(seed, 7, 5, 0.002)[:3], a)
    assert 0.0005 < float(np.std(vision_noise(seed, 1, 4000, 0.002))) < 0.004
    assert np.array_equal(vision_noise(None, 7, 2, 0.002), np.zeros((2, 3)))
    assert np.array_equal(vision_noise(seed, 7, 2, 0.0), np.zeros((2, 3)))
