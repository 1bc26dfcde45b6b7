"""The task-format tests use a copy of the skill contract; it must not drift from the registry.

tests/conftest_taskformat.py keeps the task format's tests independent of the
skills' code; this test is what keeps that copy honest: names, types, units,
defaults and minima of every parameter, outcomes and needs.
"""

from __future__ import annotations

from conftest_taskformat import contract_specs

from forethought.skills import registry


def test_contract_copy_matches_the_registry():
    real = registry.specs()
    for name, copy in contract_specs().items():
        assert name in real, f"skill '{name}' of the contract copy is not registered"
        spec = real[name]
        assert copy.outcomes == spec.outcomes, name
        assert copy.needs == spec.needs, name
        got = {p.name: (p.type, p.unit, p.default, p.minimum) for p in copy.params}
        want = {p.name: (p.type, p.unit, p.default, p.minimum) for p in spec.params}
        assert got == want, f"{name}: contract copy {got} != registry {want}"
