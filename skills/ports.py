"""Port specs several skills share: the hand parameter and the final tip error signal."""

from __future__ import annotations

from forethought.architecture.interfaces import ParamSpec, SignalSpec

#: The hand role a skill acts with; the embodiment maps it to an arm (``SkillContext.arm``).
HAND_PARAM = ParamSpec("hand", "hand", default="primary",
                       doc="the hand role that acts (the embodiment maps it to an arm)")

#: Final tip position error of a motion (reach, lift, retreat).
TIP_ERROR = SignalSpec("tip_error", "tip", "m", "tip position error against the goal at the end")
