"""Every key expression Forethought uses; all start with ``forethought/``.

=================================================  ===========  ==========================
key expression                                     kind         payload (JSON, see codec)
=================================================  ===========  ==========================
``forethought/robot/{robot}/step``                 query        ``{"command": RobotCommand
                                                                 | null, "n": int, "token",
                                                                 "seq"}`` -> RobotState and
                                                                 seq
``forethought/robot/{robot}/state``                query        none -> RobotState
``forethought/robot/{robot}/observe``              query        none -> ``{name:
                                                                 ObjectObservation}``
``forethought/robot/{robot}/info``                 query        none -> info dict
``forethought/robot/{robot}/shutdown``             query        ``{"token"}`` -> ``{"ok":
                                                                 true}``, then the node stops
``forethought/robot/{robot}/claim``                query        ``{"driver": id}`` -> claim
                                                                 (token, seq 0, time)
``forethought/robot/{robot}/release``              query        ``{"token"}`` -> ``{"ok":
                                                                 true}``: hold, unclaimed
``forethought/robot/{robot}/driver/{driver}``      liveliness   the driver's token (no
                                                                 payload) while it drives
``forethought/robot/{robot}/alive``                liveliness   (token, no payload)
``forethought/robot/{robot}/telemetry``            publication  each step reply (RobotState
                                                                 and seq)
``forethought/episode/{episode_id}/events``        publication  one trace event dict
``forethought/episode/{episode_id}/history``       query        ``{"since": seq}`` | none
                                                                 -> list of events so far
=================================================  ===========  ==========================

docs/bus.md has the full payload reference and plain zenoh-python examples.
"""

from __future__ import annotations

from dataclasses import dataclass

from forethought.architecture.interfaces.errors import InputError

PREFIX = "forethought"

#: Characters with a meaning in zenoh key expressions (or selectors), never part of a name.
FORBIDDEN = "/*$#?"

ALL_ROBOTS_ALIVE = f"{PREFIX}/robot/*/alive"  # liveliness: which robot nodes are up
ALL_TELEMETRY = f"{PREFIX}/robot/*/telemetry"
ALL_EPISODE_EVENTS = f"{PREFIX}/episode/*/events"


def check_name(value: str, what: str = "robot name") -> str:
    """Return ``value`` if it can be one chunk of a key expression, else raise InputError.

    A name is a non-empty string without ``/``, ``*``, ``$``, ``#``, ``?``,
    whitespace or control characters, and not starting with ``@`` (zenoh's
    verbatim chunks, for example the admin space ``@/...``).
    """
    if not isinstance(value, str) or not value:
        raise InputError(f"{what}: expected a non-empty string, got {value!r}")
    bad = sorted({c for c in value if c in FORBIDDEN or c.isspace() or not c.isprintable()})
    if bad:
        raise InputError(f"{what} {value!r}: must not contain {' '.join(map(repr, bad))} "
                         f"(characters {FORBIDDEN!r}, whitespace and control characters "
                         "have a meaning in zenoh key expressions)")
    if value.startswith("@"):
        raise InputError(f"{what} {value!r}: must not start with '@' (reserved by zenoh)")
    return value


@dataclass(frozen=True)
class RobotKeys:
    """The key expressions of one robot node, named ``robot`` on the bus."""

    robot: str

    def __post_init__(self) -> None:
        check_name(self.robot, "robot name")

    def _key(self, leaf: str) -> str:
        return f"{PREFIX}/robot/{self.robot}/{leaf}"

    @property
    def step(self) -> str:
        return self._key("step")

    @property
    def state(self) -> str:
        return self._key("state")

    @property
    def observe(self) -> str:
        return self._key("observe")

    @property
    def info(self) -> str:
        return self._key("info")

    @property
    def shutdown(self) -> str:
        return self._key("shutdown")

    @property
    def claim(self) -> str:
        return self._key("claim")

    @property
    def release(self) -> str:
        return self._key("release")

    def driver(self, driver: str) -> str:
        """The liveliness key of the driver ``driver`` (its id, a key chunk) while it drives."""
        return self._key(f"driver/{check_name(driver, 'driver id')}")

    @property
    def alive(self) -> str:
        return self._key("alive")

    @property
    def telemetry(self) -> str:
        return self._key("telemetry")


def robot_keys(robot: str) -> RobotKeys:
    """The key expressions of the robot node called ``robot`` (validated)."""
    return RobotKeys(robot)


def episode_events(episode_id: str) -> str:
    """``forethought/episode/{episode_id}/events``, where an episode's trace events go."""
    return f"{PREFIX}/episode/{check_name(episode_id, 'episode id')}/events"


def episode_history(episode_id: str) -> str:
    """``forethought/episode/{episode_id}/history``: the events so far, for late joiners."""
    return f"{PREFIX}/episode/{check_name(episode_id, 'episode id')}/history"
