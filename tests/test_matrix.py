"""Every shipped task compiles for every shipped embodiment (the matrix grows with both)."""

from __future__ import annotations

import pytest

from forethought.architecture.compiler import compile_task
from forethought.architecture.embodiment import load_embodiment, shipped_embodiments
from forethought.architecture.interfaces.errors import CompileError
from forethought.architecture.taskformat import load_task
from forethought.statemachines import shipped_tasks

TASKS = sorted(shipped_tasks())
EMBODIMENTS = sorted(shipped_embodiments())
#: Shipped tasks that need two arms (one-arm robots declare no substitution for them).
TWO_ARMS_ONLY = {"bimanual_carry", "pick_then_carry"}


@pytest.mark.parametrize("embodiment", EMBODIMENTS)
@pytest.mark.parametrize("task", TASKS)
def test_every_task_compiles_for_every_embodiment(task, embodiment):
    spec = load_embodiment(embodiment)
    if task in TWO_ARMS_ONLY and len(spec.arms) < 2:
        # A task of two-hand skills with no one-arm substitution: a located compile error.
        with pytest.raises(CompileError, match=r"needs 2 arms \(capability 'arms>=2'\)"):
            compile_task(load_task(shipped_tasks()[task]), spec)
        return
    compiled = compile_task(load_task(shipped_tasks()[task]), spec)
    arms = {a.name for a in spec.arms}
    assert compiled.states, "a compiled task has action states"
    for path, cs in compiled.states.items():
        assert cs.arm in arms, f"{path}: hand mapped to {cs.arm}, not an arm of {embodiment}"
        assert cs.implementation == spec.implementation(cs.state.skill)
