"""retreat: move the tip straight up along world z.

Same straight Cartesian minimum-jerk move as lift
(:class:`~skills.library.vertical.VerticalMove`), without holds and without
watching the grip; success when the tip is within 1 cm of its goal (after up
to 0.5 s of settling), else failure giving the error.
"""

from __future__ import annotations

from forethought.architecture.interfaces import ParamSpec, RobotState, SkillSpec
from forethought.skills.library.vertical import VerticalMove
from forethought.skills.ports import HAND_PARAM, TIP_ERROR


class Retreat(VerticalMove):
    """Move the tip straight up by ``distance`` (see module docstring)."""

    spec = SkillSpec(
        name="retreat",
        doc="move the tip straight up along world z",
        params=(
            ParamSpec("distance", "float", "m", 0.12, "straight up along world z", minimum=0.0),
            ParamSpec("duration", "float", "s", 1.5, "minimum-jerk movement time", minimum=0.1),
            HAND_PARAM,
        ),
        signals=(TIP_ERROR,),
        needs=frozenset({"arms>=1"}),
        timeout=10.0,
    )

    def on_start(self, state: RobotState) -> None:
        self._start(state, self.params.distance, self.params.duration)
