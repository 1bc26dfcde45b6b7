"""Time series of a skill's run at the control rate: recorded where the skill's loop runs.

The executor runs every skill through a :class:`RecordingRobot`: the belief
robot during the prediction, the (remote) robot while acting. It passes every
call on unchanged and keeps each :class:`~architecture.interfaces.RobotState`
the skill is handed (the one ``read_state`` returns at the start, then one per
``step``), so the recorded series is exactly what the skill's control loop
read, on both sides (the GRASP rule: the same code runs both), and recording
costs the remote robot no bus round trip of its own.

Per state and phase (``predicted`` in the belief, ``acted`` on the robot) one
``samples`` trace event carries, as arrays per channel:

* ``time`` (n,) s, the robot's simulated clock;
* ``q`` {arm: (n, joints)} rad, the measured joint positions of each arm the
  skill commanded (and the state's own arm), ordered as ``ArmSpec.joints``;
* ``width`` {arm: (n,)} m, the gripper width of those arms that have one.

Values are rounded (:data:`DECIMALS`: 1 µs, 10 µrad, 1 µm) so the event stays
compact: 10 µrad on a 1 m arm is 10 µm at the hand, far below what a plot
or a speed profile shows. The hand (tip frame) pose is not recorded: it is the
forward kinematics of ``q`` (:mod:`skills.kinematics`), computed when it is
needed (:mod:`architecture.plot`), which keeps the event at 7 floats a
sample per arm instead of 14 (with position and quaternion) and the
executor free of a kinematics call per period.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from forethought.architecture.interfaces import (
    ObjectObservation,
    RobotCommand,
    RobotInterface,
    RobotState,
)

#: The trace event that carries one phase of one state's samples.
SAMPLES_EVENT = "samples"
#: The phases a state's samples are recorded in: the prediction and the action.
PHASES: tuple[str, ...] = ("predicted", "acted")
#: Decimals kept of each channel: time 1 µs, joint positions 10 µrad, width 1 µm.
DECIMALS: Mapping[str, int] = {"time": 6, "q": 5, "width": 6}


@dataclass(frozen=True)
class Samples:
    """One phase of one state's run, one row per control period.

    ``time`` (n,) s; ``q`` arm -> (n, joints) rad; ``width`` arm -> (n,) m.
    """

    path: str
    phase: str
    time: np.ndarray
    q: Mapping[str, np.ndarray]
    width: Mapping[str, np.ndarray]

    def __post_init__(self) -> None:
        if self.phase not in PHASES:
            raise ValueError(f"samples of '{self.path}': phase must be one of {PHASES}, "
                             f"got {self.phase!r}")
        n = len(self.time)
        for channel, series in (("q", self.q), ("width", self.width)):
            for arm, values in series.items():
                if len(values) != n:
                    raise ValueError(f"samples of '{self.path}' ({self.phase}): {channel} of "
                                     f"arm '{arm}' has {len(values)} rows, time has {n}")

    @property
    def n(self) -> int:
        return len(self.time)

    def fields(self) -> dict[str, Any]:
        """The ``samples`` event's fields, arrays rounded to :data:`DECIMALS`."""

        def rounded(values: np.ndarray, channel: str) -> np.ndarray:
            return np.round(np.asarray(values, dtype=float), DECIMALS[channel])

        return {
            "path": self.path,
            "phase": self.phase,
            "n": self.n,
            "time": rounded(self.time, "time"),
            "q": {arm: rounded(v, "q") for arm, v in self.q.items()},
            "width": {arm: rounded(v, "width") for arm, v in self.width.items()},
        }

    @classmethod
    def from_event(cls, event: Mapping[str, Any]) -> Samples:
        """A ``samples`` event read back (:func:`architecture.trace.read_trace`) as arrays.

        Raises ``ValueError`` naming the event's ``seq`` and field when it is not one.
        """
        where = f"samples event {event.get('seq', '?')}"
        try:
            time = _floats(event["time"])
            q = {str(a): _floats(v) for a, v in dict(event["q"]).items()}
            width = {str(a): _floats(v) for a, v in dict(event["width"]).items()}
            return cls(str(event["path"]), str(event["phase"]), time, q, width)
        except KeyError as err:
            raise ValueError(f"{where}: missing field {err}") from None
        except (TypeError, ValueError) as err:
            raise ValueError(f"{where}: {err}") from None


def _floats(values: Any) -> np.ndarray:
    """A JSON array (nested lists) of numbers as a float array.

    numpy reads the trace's strings for the non-finite floats ('NaN',
    'Infinity', '-Infinity', :mod:`architecture.interfaces.json_floats`) as those floats.
    """
    return np.asarray(values, dtype=float)


def samples_of(events: Iterable[Mapping[str, Any]]) -> list[Samples]:
    """Every ``samples`` event of a trace's events, in order, as :class:`Samples`."""
    return [Samples.from_event(e) for e in events if e.get("event") == SAMPLES_EVENT]


class RecordingRobot:
    """A :class:`RobotInterface` that keeps every state it hands on; ``inner`` does the work.

    Every call goes to ``inner`` unchanged (other attributes too, as the belief's
    robot passes its own through). A state at the same or an earlier time
    than the last one kept (a second ``read_state`` within a period) is not
    kept again. The arms named in a command (arm or gripper) are remembered:
    they are the arms the skill moves.
    """

    def __init__(self, inner: RobotInterface) -> None:
        self.inner = inner
        self.commanded: set[str] = set()
        self._time: list[float] = []
        self._q: dict[str, list[np.ndarray]] = {}
        self._width: dict[str, list[float]] = {}

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    @property
    def control_dt(self) -> float:
        return float(self.inner.control_dt)

    def read_state(self) -> RobotState:
        return self._keep(self.inner.read_state())

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState:
        if command is not None:
            self.commanded.update(command.arms)
            self.commanded.update(command.grippers)
        return self._keep(self.inner.step(command, n))

    def observe_objects(self) -> dict[str, ObjectObservation]:
        return self.inner.observe_objects()

    def _keep(self, state: RobotState) -> RobotState:
        if self._time and state.time <= self._time[-1]:
            return state
        if not self._time:
            self._q = {arm: [] for arm in state.arms}
            self._width = {arm: [] for arm in state.grippers}
        self._time.append(float(state.time))
        for arm, arm_state in state.arms.items():
            if arm in self._q:
                self._q[arm].append(np.array(arm_state.q, dtype=float))
        for arm, gripper in state.grippers.items():
            if arm in self._width:
                self._width[arm].append(float(gripper.width))
        return state

    def samples(self, path: str, phase: str, arms: Sequence[str] = ()) -> Samples:
        """What was kept, for the arms commanded and ``arms``, in the robot's arm order."""
        wanted = self.commanded | set(arms)
        order = [a for a in self._q if a in wanted]
        return Samples(
            path=path,
            phase=phase,
            time=np.asarray(self._time, dtype=float),
            q={a: np.asarray(self._q[a], dtype=float) for a in order},
            width={a: np.asarray(self._width[a], dtype=float) for a in order if a in self._width},
        )
