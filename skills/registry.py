"""The skill registry: skill classes by name, the shipped ones and the user's.

The shipped skills (:data:`skills.library.SHIPPED`) are registered when this
module is imported; a user's skill is registered with one call::

    from forethought.skills import registry
    registry.register(MySkill)

:func:`register` checks the class's spec (outcomes, unique parameter and
signal names). Looking up an unknown name raises :class:`KeyError` whose
message lists the known skills and suggests the closest one.
"""

from __future__ import annotations

from typing import TypeVar

from forethought.architecture.interfaces import TIMED_OUT, SkillSpec
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.skills.base import Skill
from forethought.skills.library import SHIPPED

_REGISTRY: dict[str, type[Skill]] = {}

S = TypeVar("S", bound=type[Skill])


def register(cls: S) -> S:
    """Add the skill class ``cls`` under ``cls.spec.name``; returns ``cls`` (usable as a decorator).

    Raises TypeError when the class has no :class:`SkillSpec`, its outcomes lack
    ``success`` or ``failure``, parameter or signal names repeat (or a signal
    takes the framework's ``timed_out``), or another class has the name.
    """
    spec = getattr(cls, "spec", None)
    if not isinstance(spec, SkillSpec):
        raise TypeError(f"{cls.__name__}: a skill class needs a class attribute 'spec: SkillSpec'")
    if "success" not in spec.outcomes or "failure" not in spec.outcomes:
        raise TypeError(f"{cls.__name__}: spec.outcomes must include 'success' and 'failure'")
    names = [p.name for p in spec.params]
    if len(set(names)) != len(names):
        raise TypeError(f"{cls.__name__}: duplicate parameter names in {names}")
    signals = [s.name for s in spec.signals]
    if len(set(signals)) != len(signals) or TIMED_OUT.name in signals:
        raise TypeError(f"{cls.__name__}: signal names must be unique and not "
                        f"'{TIMED_OUT.name}' (the framework's), got {signals}")
    if spec.name in _REGISTRY and _REGISTRY[spec.name] is not cls:
        raise TypeError(f"skill '{spec.name}' is registered twice")
    _REGISTRY[spec.name] = cls
    return cls


def unregister(name: str) -> None:
    """Remove the skill registered as ``name`` (for tests and interactive use)."""
    get(name)  # the KeyError for an unknown name
    del _REGISTRY[name]


def get(name: str) -> type[Skill]:
    """The skill class registered as ``name``."""
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY))
        raise KeyError(
            f"unknown skill '{name}'{did_you_mean(name, _REGISTRY)}; known skills: {known}"
        ) from None


def specs() -> dict[str, SkillSpec]:
    """Name -> spec of every registered skill, sorted by name."""
    return {name: cls.spec for name, cls in sorted(_REGISTRY.items())}


for _cls in SHIPPED:
    register(_cls)
