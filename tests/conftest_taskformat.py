"""Skill specs exactly as notes/skills-contract.md states them, for the task format tests.

The task format is tested against this contract rather than against the
registry, so that its tests do not depend on the skills being implemented.
"""

from __future__ import annotations

from pathlib import Path

from forethought.architecture.interfaces import ParamSpec, SkillSpec

DATA = Path(__file__).parent / "data" / "tasks"


def _hand() -> ParamSpec:
    return ParamSpec("hand", "hand", default="primary", doc="hand role the skill acts with")


def contract_specs() -> dict[str, SkillSpec]:
    """Name -> spec of the six shipped skills, per the contract."""
    reach = SkillSpec(
        "reach", "move the grasp point to a target",
        (
            ParamSpec("target", "target", doc="the object or marker to approach"),
            ParamSpec("offset", "vec3", "m", (0.0, 0.0, 0.0)),
            ParamSpec("yaw", "float", "rad", 0.0),
            ParamSpec("duration", "float", "s", 2.0, minimum=0.1),
            ParamSpec("guarded", "bool", "", False),
            ParamSpec("contact_force", "float", "N", 8.0, minimum=0.0),
            ParamSpec("tolerance", "float", "m", 0.01, minimum=0.0),
            _hand(),
        ),
        needs=frozenset({"arms>=1"}),
        outcomes=("success", "failure", "contact"),
    )
    haptic_grasp = SkillSpec(
        "haptic_grasp", "close the fingers until the tactile sensors feel the object",
        (
            ParamSpec("object", "object"),
            ParamSpec("force", "float", "N", 20.0, minimum=0.0),
            ParamSpec("speed", "float", "m/s", 0.05, minimum=0.0),
            ParamSpec("contact_force", "float", "N", 1.0, minimum=0.0),
            _hand(),
        ),
        needs=frozenset({"arms>=1", "gripper:parallel", "tactile"}),
        promises=("holding", "gripper_closed"),
    )
    lift = SkillSpec(
        "lift", "lift the held object",
        (
            ParamSpec("object", "object", doc="the held object (its load is measured)"),
            ParamSpec("height", "float", "m", 0.15, minimum=0.0),
            ParamSpec("duration", "float", "s", 1.5, minimum=0.1),
            _hand(),
        ),
        needs=frozenset({"arms>=1"}),
        promises=("lifted",),
    )
    place = SkillSpec(
        "place", "lower the held object until it touches down",
        (
            ParamSpec("target", "target", doc="where to put the object down"),
            ParamSpec("object", "object", doc="the held object"),
            ParamSpec("clearance", "float", "m", 0.05, minimum=0.0),
            ParamSpec("speed", "float", "m/s", 0.04, minimum=0.0),
            ParamSpec("contact_force", "float", "N", 3.0, minimum=0.0),
            _hand(),
        ),
        needs=frozenset({"arms>=1", "wrist_wrench"}),
        promises=("at",),
    )
    release = SkillSpec(
        "release", "open the fingers",
        (ParamSpec("width", "float", "m", 0.08, minimum=0.0),
         ParamSpec("speed", "float", "m/s", 0.1, minimum=0.0),
         _hand()),
        needs=frozenset({"gripper:parallel"}),
    )
    retreat = SkillSpec(
        "retreat", "move straight up",
        (ParamSpec("distance", "float", "m", 0.12, minimum=0.0),
         ParamSpec("duration", "float", "s", 1.5, minimum=0.1),
         _hand()),
        needs=frozenset({"arms>=1"}),
    )
    return {s.name: s for s in (reach, haptic_grasp, lift, place, release, retreat)}
