"""One driver per robot: the claim a robot node keeps, and what it does when it ends.

A robot node (:mod:`architecture.bus.server`) takes commands from one driver
at a time (issue 9, "one driver per robot"). The driver claims the robot
with a ``claim`` query naming its id (its zenoh session id: zenoh does not
tell a queryable who sent a query, ``Query.source_info`` is only what the
sender chose to put there); the node answers with a :class:`Claim`'s token.
From then on every mutating request (``step``, ``release``, ``shutdown``)
must carry that token, and every step the next sequence number; anything
else is denied (:class:`~architecture.bus.codec.Denied`). Reads stay open.

The token is random from :mod:`secrets`, never from an episode's numpy
generators: drawing it must not change the episode, and it must not be
guessable from the seed.

When the claim ends (the driver releases it, or its liveliness token
vanishes because it died), the node holds the robot (:func:`hold_command`)
if that driver stepped it; a driver that never stepped it changed nothing,
so there is nothing to hold. Either way the robot can be claimed again.
"""

from __future__ import annotations

import secrets
import threading
import time
from dataclasses import dataclass, field

from forethought.architecture.bus.session import LivelinessWatch
from forethought.architecture.interfaces import ArmCommand, RobotCommand, RobotState

#: s a claim waits for the driver's liveliness token to be seen (it is declared first).
TOKEN_WAIT = 2.0


def new_token() -> str:
    """A fresh claim token: 128 random bits from :mod:`secrets`, as 32 hex digits."""
    return secrets.token_hex(16)


def tokens_match(given: str | None, expected: str) -> bool:
    """Whether ``given`` is the claim token, compared in constant time."""
    return given is not None and secrets.compare_digest(given.encode(), expected.encode())


@dataclass
class Claim:
    """The robot's current driver, its token, and the last step sequence number applied.

    ``seq`` is the sequence number of the last step request the node took
    (applied, or refused by the robot's own checks: either way that number is
    used up); the next step must carry ``seq + 1``. ``ended`` is set when the
    claim ends (its driver's requests are refused from then on), ``released``
    once the node has held the robot and can be claimed again.
    """

    driver: str
    token: str
    watch: LivelinessWatch
    seq: int = 0
    since: float = field(default_factory=time.monotonic)
    ended: threading.Event = field(default_factory=threading.Event)
    released: threading.Event = field(default_factory=threading.Event)


def hold_command(state: RobotState) -> RobotCommand:
    """The safe hold of a robot whose driver is gone: arms stay, grippers keep their grip.

    Every arm's joint targets become its measured joint positions (no velocity
    feed-forward), so a robot that tracks its last target between steps (one
    running in real time) stops where it is instead of finishing a motion the
    lost driver started. The command names no gripper: each keeps its current
    command, that is its width target and force limit, so an object in the
    hand stays gripped with the force the driver chose.

    Parameters
    ----------
    state : RobotState
        The robot's latest reading; ``state.arms[a].q`` has shape (n_a,), rad.
    """
    return RobotCommand(
        arms={name: ArmCommand(q=arm.q.copy()) for name, arm in state.arms.items()},
        grippers={},
    )


def describe_hold(state: RobotState) -> str:
    """What the hold keeps, for the node's log line (arms and grippers by name)."""
    arms = sorted(state.arms)
    held = (f"arm '{arms[0]}' at its posture" if len(arms) == 1 else
            "arms " + ", ".join(f"'{a}'" for a in arms) + " at their posture" if arms else
            "no arm")
    grips = "".join(
        f", gripper '{g}' keeping its command (width {s.width:.4f} m, effort {s.effort:.1f} N)"
        for g, s in sorted(state.grippers.items()))
    return held + grips


class Throttle:
    """At most ``burst`` log lines, then one per ``interval`` s; counts the ones left out.

    A flood of refused requests must not flood the log: :meth:`allow` says
    whether to log this one and how many were left out since the last line.
    """

    def __init__(self, burst: int = 5, interval: float = 1.0) -> None:
        if burst < 1 or not interval > 0.0:
            raise ValueError(f"Throttle: expected burst >= 1 and interval > 0 s, got "
                             f"burst={burst}, interval={interval}")
        self.burst = burst
        self.interval = interval
        self._allowance = float(burst)
        self._last = time.monotonic()
        self._skipped = 0
        self._lock = threading.Lock()

    def allow(self) -> int | None:
        """``None``: leave this line out; else the number of lines left out before it."""
        with self._lock:
            now = time.monotonic()
            self._allowance = min(float(self.burst),
                                  self._allowance + (now - self._last) / self.interval)
            self._last = now
            if self._allowance < 1.0:
                self._skipped += 1
                return None
            self._allowance -= 1.0
            skipped, self._skipped = self._skipped, 0
            return skipped
