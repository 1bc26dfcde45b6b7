"""The remote robot: :class:`~architecture.interfaces.RobotInterface` over the bus.

Every call is one query to the robot node (architecture/bus/server.py) named
``robot``; a liveliness watch on ``forethought/robot/{robot}/alive`` notices
the node vanishing. Once the node has been seen gone, every later call
raises :class:`BusError` at once: a node that comes back is a new robot
whose state does not continue this one's, so the episode must end
(DESIGN.md, "Determinism, time and faults"). A call in progress when the
node dies ends within about a lease (1 s) too, because zenoh finalizes a
query whose replier's transport closes.

The remote robot is the robot's one driver (architecture/bus/claim.py): at
construction it declares its liveliness token
``forethought/robot/{robot}/driver/{id}`` (``id`` is its bus's zenoh id) and
claims the robot, one round trip; every step then carries the claim token
and the next sequence number (two small fields, no extra round trip), and
every reply is checked: its ``seq`` must be the one sent and the robot's
clock must have advanced by exactly ``n`` control periods, else the step
raises :class:`StepMismatch` (a :class:`RuntimeFault`, which ends the
episode as a fault naming the cause). :meth:`RemoteRobot.release` (also done
by :meth:`close`) hands the robot back; the node then holds it.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from forethought.architecture.bus import codec
from forethought.architecture.bus.codec import Busy, Denied
from forethought.architecture.bus.keys import robot_keys
from forethought.architecture.bus.session import Bus, Token
from forethought.architecture.interfaces import ObjectObservation, RobotCommand, RobotState
from forethought.architecture.interfaces.errors import BusError, CommandRejected, RuntimeFault

#: s: how far the robot's clock may be from ``n`` control periods later (float rounding;
#: far below any physics step).
CLOCK_TOLERANCE = 1e-9


class StepMismatch(RuntimeFault):
    """A step reply that does not continue the episode: wrong ``seq`` or wrong clock."""


#: s between tries of a query the node refused "busy" (its queue full), within the timeout.
BUSY_RETRY = 0.01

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
    claim : bool
        Claim the robot at construction (default): this client is its driver.
        ``False``: a reader, whose steps the node denies.
    clock_tolerance : float
        s, how far the clock in a step reply may be from the clock before it
        plus ``n * control_dt`` (lockstep nodes: float rounding only).

    Attributes
    ----------
    info : dict
        The node's info reply (embodiment, control_dt, arms, node, version).
    bus_seconds : float
        Wall seconds spent in queries so far.
    round_trips : int
        Number of queries made so far (including the info and claim queries).
    driver : str
        This driver's id (its bus's zenoh id), as the node knows it.

    Raises
    ------
    BusError
        At construction, if no node named ``robot`` appears within
        ``wait``; later, as described in the module docstring.
    Denied
        At construction, if another driver holds the robot; later, if the
        node refuses a request (for example after the claim was lost).
    """

    def __init__(self, bus: Bus, robot: str = "robot", timeout: float = 1.0, *,
                 wait: float = 5.0, claim: bool = True,
                 clock_tolerance: float = CLOCK_TOLERANCE) -> None:
        self.keys = robot_keys(robot)
        self.robot = robot
        self.bus = bus
        self.timeout = timeout
        self.clock_tolerance = clock_tolerance
        self.bus_seconds = 0.0
        self.round_trips = 0
        self.busy_retries = 0  # queries sent again after the node's queue refused them "busy"
        self.driver = bus.zid
        self._claim_token: str | None = None
        self._liveliness: Token | None = None
        self._seq = 0
        self._clock: float | None = None  # the robot's clock after the last step; None: unknown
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
            if claim:
                self.claim()
        except BaseException:
            if self._liveliness is not None:
                bus.release(self._liveliness)
            bus.release(self._watch)
            raise

    def claim(self) -> None:
        """Claim the robot (done at construction unless ``claim=False``): one round trip.

        Raises Denied if another driver holds it.
        """
        if self._claim_token is not None:
            return
        # The token first: the node watches it from the claim on, to notice us going.
        if self._liveliness is None:
            self._liveliness = self.bus.declare_token(self.keys.driver(self.driver))
        reply = self._query(self.keys.claim, {"driver": self.driver})
        token, _driver, clock = codec.claim_from_dict(reply, self.keys.claim)
        self._claim_token, self._seq, self._clock = token, 0, clock

    @property
    def claimed(self) -> bool:
        """Whether this client holds the robot's claim (it has not released it)."""
        return self._claim_token is not None

    @property
    def control_dt(self) -> float:
        return self._control_dt

    def _query(self, key: str, obj: Any, timeout: float | None = None) -> Any:
        if self._watch.lost:
            raise self._gone()
        t0 = time.perf_counter()
        wait = self.timeout if timeout is None else timeout
        try:
            while True:
                try:
                    return self.bus.query(key, obj, timeout=wait)
                except Busy:
                    # The node's queue for this key was full (a flood from other sessions)
                    # and it refused the query unread, before it was queued or counted, so
                    # sending it again is safe, a step included.
                    if wait - (time.perf_counter() - t0) <= BUSY_RETRY:
                        raise
                    self.busy_retries += 1
                    time.sleep(BUSY_RETRY)
        except (CommandRejected, RuntimeFault, Denied):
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
        if self._claim_token is None:
            request = codec.step_request_to_dict(command, n)  # a reader: the node denies it
        else:
            if self._clock is None:  # after a failed step: re-anchor the clock check
                self._clock = self.read_state().time
            self._seq += 1
            request = codec.driven_step_request(command, n, self._claim_token, self._seq)
        before, self._clock = self._clock, None
        # A real-time node takes n control periods of wall time; lockstep ones far less.
        reply = self._query(self.keys.step, request, timeout=self.timeout + n * self._control_dt)
        state, seq = codec.step_reply_from_dict(reply, self.keys.step)
        self._check_step(state, seq, n, before)
        self._clock = state.time
        return state

    def _check_step(self, state: RobotState, seq: int, n: int, before: float | None) -> None:
        """Raise StepMismatch unless the reply is the step sent, ``n`` periods on."""
        if self._claim_token is not None and seq != self._seq:
            raise StepMismatch(f"robot node {self.robot!r}: step reply carries seq {seq}, this "
                               f"driver sent seq {self._seq}: a reply to another step")
        if before is None:
            return
        expected = before + n * self._control_dt
        if abs(state.time - expected) > self.clock_tolerance:
            raise StepMismatch(
                f"robot node {self.robot!r}: step seq {seq} (n={n}) moved the robot's clock "
                f"from {before:.6f} s to {state.time:.6f} s, expected {expected:.6f} s "
                f"({n} control period(s) of {self._control_dt:g} s): the robot was stepped "
                "by someone else, or did not advance as asked")

    def observe_objects(self) -> dict[str, ObjectObservation]:
        return codec.observations_from_dict(self._query(self.keys.observe, None),
                                            self.keys.observe)

    def _token_request(self) -> dict[str, str] | None:
        return None if self._claim_token is None else {"token": self._claim_token}

    def shutdown_node(self) -> None:
        """Ask the node to stop (it replies, then shuts down); the claim's token goes along."""
        self._query(self.keys.shutdown, self._token_request())
        self._claim_token = None

    def release(self, timeout: float | None = None) -> None:
        """Hand the robot back: the node holds it (arms at their posture, grippers keep
        their grip) and can be claimed again. Does nothing when not claimed."""
        if self._claim_token is None:
            return
        request = self._token_request()
        self._claim_token = None
        try:
            self._query(self.keys.release, request, timeout=timeout)
        finally:
            if self._liveliness is not None:
                self.bus.release(self._liveliness)
                self._liveliness = None

    def close(self) -> None:
        """Release the robot if it is still claimed and the node is up, then stop watching
        the node (the bus stays open)."""
        try:
            if self._claim_token is not None and self.alive:
                self.release(timeout=min(self.timeout, 1.0))
        except (BusError, RuntimeFault):
            pass  # the node went, or refused: its own liveliness watch ends the claim
        finally:
            self._claim_token = None
            if self._liveliness is not None:
                self.bus.release(self._liveliness)
                self._liveliness = None
            self.bus.release(self._watch)
