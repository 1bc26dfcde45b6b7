"""What the task-format tests share: the folder of test tasks and the skill specs.

The specs are the registry's (the shipped skills'): the one source of the
skills contract, pinned by ``tests/test_skills_mock.py``.
"""

from __future__ import annotations

from pathlib import Path

from forethought.architecture.interfaces import SkillSpec
from forethought.skills import registry

DATA = Path(__file__).parent / "data" / "tasks"


def skill_specs() -> dict[str, SkillSpec]:
    """Name -> spec of every registered skill (the six shipped ones)."""
    return registry.specs()
