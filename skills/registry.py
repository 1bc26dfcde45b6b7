"""The skill registry: skills register by name with :func:`register`.

Looking up an unknown name raises :class:`KeyError` whose message lists the
known skills and suggests the closest one.
"""

from __future__ import annotations

from forethought.architecture.interfaces import SkillSpec
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.skills.base import Skill

_REGISTRY: dict[str, type[Skill]] = {}


def register(cls: type[Skill]) -> type[Skill]:
    """Class decorator: add ``cls`` to the registry under ``cls.spec.name``."""
    spec = getattr(cls, "spec", None)
    if not isinstance(spec, SkillSpec):
        raise TypeError(f"{cls.__name__}: a skill class needs a class attribute 'spec: SkillSpec'")
    if "success" not in spec.outcomes or "failure" not in spec.outcomes:
        raise TypeError(f"{cls.__name__}: spec.outcomes must include 'success' and 'failure'")
    names = [p.name for p in spec.params]
    if len(set(names)) != len(names):
        raise TypeError(f"{cls.__name__}: duplicate parameter names in {names}")
    if spec.name in _REGISTRY and _REGISTRY[spec.name] is not cls:
        raise TypeError(f"skill '{spec.name}' is registered twice")
    _REGISTRY[spec.name] = cls
    return cls


def get(name: str) -> type[Skill]:
    """The skill class registered as ``name``."""
    _load_builtin()
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY))
        raise KeyError(
            f"unknown skill '{name}'{did_you_mean(name, _REGISTRY)}; known skills: {known}"
        ) from None


def specs() -> dict[str, SkillSpec]:
    """Name -> spec of every registered skill."""
    _load_builtin()
    return {name: cls.spec for name, cls in sorted(_REGISTRY.items())}


def _load_builtin() -> None:
    # Importing the package registers the shipped skills (each module uses @register).
    import forethought.skills.library  # noqa: F401
