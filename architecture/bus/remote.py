"""The remote robot: :class:`~architecture.interfaces.RobotInterface` over the bus.

Every call is one query to the robot node (architecture/bus/server.py) named
``robot``; a liveliness watch on ``forethought/robot/{robot}/alive`` notices
the node vanishing. Once the node has been seen gone, every later call
raises :class:`BusError` at once: a node that comes back is a new robot
whose state does not continue this one's, so the episode must end
(DESIGN.md, "Determinism, time and faults"). A call in progress when the
node dies ends within about a lease (1 s) too, because zenoh finalizes a
query whose replier's transport closes.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from forethought.architecture.bus import codec
from forethought.architecture.bus.keys import robot_keys
from forethought.architecture.bus.session import Bus
from forethought.architecture.interfaces import ObjectObservation, RobotCommand, RobotState
from forethought.architecture.interfaces.errors import BusError, CommandRejected, RuntimeFault


class RemoteRobot:
    """A robot served by a robot node on ``bus`` under the name ``robot``.

    Parameters
    ----------
    bus : Bus
        An open bus that reaches the node (same process, or connected to it).
    robot : str
        The node's robot name (validated as a key-expression chunk).
    timeout : float
        s of wall time each query may take (a step of ``n`` periods gets
        ``n * control_dt`` more, for nodes that run in real time).
    wait : float
        s to wait at construction for the node's liveliness token.

    Attributes
    ----------
    info : dict
        The node's info reply (embodiment, control_dt, arms, node, version).
    bus_seconds : float
        Wall seconds spent in queries so far.
    round_trips : int
        Number of queries made so far (including the info query).

    Raises
    ------
    BusError
        At construction, if no node named ``robot`` appears within
        ``wait``; later, as described in the module docstring.
    """

    def __init__(self, bus: Bus, robot: str = "robot", timeout: float = 1.0, *,
                 wait: float = 5.0) -> None:
        self.keys = robot_keys(robot)
        self.robot = robot
        self.bus = bus
        self.timeout = timeout
        self.bus_seconds = 0.0
        self.round_trips = 0
        self._watch = bus.watch(self.keys.alive)
        try:
            if not self._watch.wait_present(wait):
                raise BusError(f"robot node {robot!r} not found: no liveliness token on "
                               f"{self.keys.alive} within {wait:g} s (is "
                               f"'forethought sim' running, and is this bus connected to it? "
                               f"listen={list(bus.listen)}, connect={list(bus.connect)})")
            info = self._query(self.keys.info, None)
            if not isinstance(info, Mapping) or "control_dt" not in info:
                raise BusError(f"{self.keys.info}: expected an object with 'control_dt', "
                               f"got {info!r}")
            self.info: dict[str, Any] = dict(info)
            self._control_dt = codec.read_float(info["control_dt"], self.keys.info,
                                                "info.control_dt")
        except BaseException:
            bus.release(self._watch)
            raise

    @property
    def control_dt(self) -> float:
        return self._control_dt

    def _query(self, key: str, obj: Any, timeout: float | None = None) -> Any:
        if self._watch.lost:
            raise self._gone()
        t0 = time.perf_counter()
        try:
            return self.bus.query(key, obj, timeout=self.timeout if timeout is None else timeout)
        except (CommandRejected, RuntimeFault):
            raise
        except BusError as exc:
            # No reply may mean the node just died; its token's removal comes from the
            # same closed transport, so give it a moment to say so.
            if self._watch.lost or self._watch.wait_lost(0.2):
                raise self._gone() from exc
            raise
        finally:
            self.bus_seconds += time.perf_counter() - t0
            self.round_trips += 1

    def _gone(self) -> BusError:
        return BusError(f"robot node {self.robot!r} is gone (its liveliness token "
                        f"{self.keys.alive} vanished); the episode cannot continue")

    @property
    def alive(self) -> bool:
        """Whether the node is up and has not vanished since this client connected."""
        return self._watch.present and not self._watch.lost

    def read_state(self) -> RobotState:
        return codec.state_from_dict(self._query(self.keys.state, None), self.keys.state)

    def step(self, command: RobotCommand | None, n: int = 1) -> RobotState:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"n: expected an integer >= 1 (control periods), got {n!r}")
        # A real-time node takes n control periods of wall time; lockstep ones far less.
        reply = self._query(self.keys.step, codec.step_request_to_dict(command, n),
                            timeout=self.timeout + n * self._control_dt)
        return codec.state_from_dict(reply, self.keys.step)

    def observe_objects(self) -> dict[str, ObjectObservation]:
        return codec.observations_from_dict(self._query(self.keys.observe, None),
                                            self.keys.observe)

    def shutdown_node(self) -> None:
        """Ask the node to stop (it replies, then shuts down)."""
        self._query(self.keys.shutdown, None)

    def close(self) -> None:
        """Stop watching the node (the bus stays open)."""
        self.bus.release(self._watch)
