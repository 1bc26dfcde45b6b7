"""Every shipped task compiles for every shipped embodiment (the matrix grows with both)."""

from __future__ import annotations

import pytest

from forethought.architecture.compiler import compile_task
from forethought.architecture.embodiment import load_embodiment, shipped_embodiments
from forethought.architecture.taskformat import load_task
from forethought.statemachines import shipped_tasks

TASKS = sorted(shipped_tasks())
EMBODIMENTS = sorted(shipped_embodiments())


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
@pytest.mark.parametrize("task", TASKS)
def test_every_task_compiles_for_every_embodiment(task, embodiment):
    spec = load_embodiment(embodiment)
    compiled = compile_task(load_task(shipped_tasks()[task]), spec)
    arms = {a.name for a in spec.arms}
    assert compiled.states, "a compiled task has action states"
    for path, cs in compiled.states.items():
        assert cs.arm in arms, f"{path}: hand mapped to {cs.arm}, not an arm of {embodiment}"
        assert cs.implementation == spec.implementation(cs.state.skill)
