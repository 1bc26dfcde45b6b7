"""The server side of the robot protocol: serves one robot (any RobotInterface) on the bus.

:class:`RobotNode` is the counterpart of :class:`~architecture.bus.remote.RemoteRobot`
(the client); both speak the payloads of :mod:`architecture.bus.codec` on the
key expressions of :mod:`architecture.bus.keys`. What it serves is the caller's:
``forethought sim`` serves the simulator's reality, a test a MockRobot, a
driver a real robot. It runs as its own process (``forethought sim``) or as a
thread of the episode's process (``runner.local_robot``, tests). Per robot
name it declares:

* queryables ``claim``, ``release``, ``step``, ``state``, ``observe``,
  ``info`` and ``shutdown``, each answered on a worker thread of the bus, the
  robot itself guarded by a lock so that a watcher's ``state`` query never
  interleaves with a step;
* the liveliness token ``alive``, which vanishes when the node stops or dies;
* the publication ``telemetry``: every step reply (the state after the
  step and its ``seq``; ``seq`` 0 for the node's own hold), congestion Drop
  at low priority, for watchers.

One driver at a time (:mod:`architecture.bus.claim`): a driver claims the
robot and gets a token; ``step``, ``release`` and ``shutdown`` are denied
(error kind ``denied``, one throttled log line each) unless they carry it,
and a step unless its ``seq`` is the last one plus 1, so a replayed or
skipped step is never applied. ``state``, ``observe`` and ``info`` stay open
to every session. The node watches the driver's liveliness token; when it
vanishes (the driver died) or the driver releases the robot, the node holds
the robot (:func:`~architecture.bus.claim.hold_command`, one control period
stepped by the node), logs it, and can be claimed again.

Exceptions the robot raises become error replies carrying their kind
(``rejected`` for CommandRejected, ``fault`` for RuntimeFault, ...) and
message; the node goes on serving. Nothing here decides what a command may
do: checking commands is the robot's job (the control arbitrator).
"""

from __future__ import annotations

import logging
import signal
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from importlib import metadata
from types import FrameType
from typing import Any

from forethought.architecture.bus import codec
from forethought.architecture.bus.claim import (
    TOKEN_WAIT,
    Claim,
    Throttle,
    describe_hold,
    hold_command,
    new_token,
    tokens_match,
)
from forethought.architecture.bus.codec import Denied
from forethought.architecture.bus.config import LEASE, BusConfig
from forethought.architecture.bus.keys import check_name, robot_keys
from forethought.architecture.bus.session import Bus, Publisher, Service, Token
from forethought.architecture.interfaces import RobotInterface
from forethought.architecture.interfaces.errors import BusError, ForethoughtError

log = logging.getLogger("forethought.bus.server")

NODE_KIND = "forethought-sim"


def _version() -> str:
    try:
        return metadata.version("forethought")
    except metadata.PackageNotFoundError:
        return "unknown"


class RobotNode:
    """Serve ``robot`` on ``bus`` under ``name``.

    Parameters
    ----------
    bus : Bus
        The open bus to serve on; the node does not close it.
    robot : RobotInterface
        What the queries drive (the simulated reality, a driver, a MockRobot).
    name : str
        The robot name in the key expressions.
    info : mapping, optional
        Extra fields of the ``info`` reply; they override the defaults
        ``embodiment`` (``robot.embodiment.name`` if present), ``arms`` (from
        the robot's state), ``node`` and ``version``. ``control_dt`` is always
        the robot's.
    feed : Bus, optional
        The bus the telemetry goes out on (default ``bus``): a watch feed
        others may reach while the robot itself is served only on ``bus``.
    """

    def __init__(
        self,
        bus: Bus,
        robot: RobotInterface,
        name: str = "robot",
        info: Mapping[str, Any] | None = None,
        feed: Bus | None = None,
    ) -> None:
        self.keys = robot_keys(name)
        self.name = name
        self.bus = bus
        self.feed = bus if feed is None else feed
        self.robot = robot
        self.steps = 0
        self.shutdown_requested = threading.Event()
        #: Set once :meth:`stop` has withdrawn everything (after a shutdown query, too).
        self.stopped = threading.Event()
        self._stopper: threading.Thread | None = None
        self._robot_lock = threading.Lock()
        self._state_lock = threading.Lock()
        embodiment = getattr(getattr(robot, "embodiment", None), "name", None)
        self.info: dict[str, Any] = {
            "embodiment": embodiment,
            "arms": sorted(robot.read_state().arms),
            "node": NODE_KIND,
            "version": _version(),
        }
        self.info.update(info or {})
        self.info["control_dt"] = float(robot.control_dt)
        self.info["max_step_periods"] = codec.max_step_periods(float(robot.control_dt))
        self.info["robot"] = name
        self._services: list[Service] = []
        self._telemetry: Publisher | None = None
        self._token: Token | None = None
        self._claim: Claim | None = None
        self._claim_lock = threading.Lock()
        self._throttle = Throttle()
        #: Requests denied so far, and the robot holds done when a claim ended.
        self.denied = 0
        self.holds = 0

    # ----------------------------------------------------------------- lifecycle

    @property
    def running(self) -> bool:
        return self._token is not None

    def start(self) -> RobotNode:
        """Declare the queryables, the telemetry publication and then the liveliness token.

        Raises BusError if a node of the same name is already visible on the bus.
        """
        with self._state_lock:
            if self._token is not None:
                return self
            k = self.keys
            if self.bus.alive_tokens(k.alive):
                raise BusError(
                    f"a robot node named {self.name!r} is already serving "
                    f"({k.alive}); give each node its own name"
                )
            self._telemetry = self.feed.publisher(k.telemetry, priority="low")
            self._services = [
                self.bus.serve(k.claim, self._on_claim),
                self.bus.serve(k.release, self._on_release),
                self.bus.serve(k.step, self._on_step, echo=self._telemetry),
                self.bus.serve(k.state, self._on_state),
                self.bus.serve(k.observe, self._on_observe),
                self.bus.serve(k.info, self._on_info),
                self.bus.serve(k.shutdown, self._on_shutdown),
            ]
            # The token last: whoever sees it can query at once.
            self._token = self.bus.declare_token(k.alive)
            self.stopped.clear()
        log.info("robot node %r serving on %s", self.name, self.bus.zid)
        return self

    def stop(self) -> None:
        """Withdraw the token first (clients see the node go), then the services."""
        with self._state_lock:
            token, self._token = self._token, None
            services, self._services = self._services, []
            telemetry, self._telemetry = self._telemetry, None
        with self._claim_lock:
            claim, self._claim = self._claim, None
        if claim is not None:  # the node goes: no hold, nobody could claim it afterwards
            claim.ended.set()
            claim.released.set()
            self.bus.release(claim.watch)
        if token is not None:
            self.bus.release(token)
        for s in services:
            self.bus.release(s)
        if telemetry is not None:
            self.bus.release(telemetry)
        stopper = self._stopper
        if stopper is not None and stopper is not threading.current_thread():
            # A shutdown query's stop may still be undeclaring: the bus must not close
            # under it (two undeclares of one queryable at once fail in zenoh-python).
            stopper.join(2.0)
        self.stopped.set()

    def __enter__(self) -> RobotNode:
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.stop()

    def run_forever(
        self, stop_event: threading.Event | None = None, *, handle_signals: bool = True
    ) -> str:
        """Serve until a shutdown query, ``stop_event``, or SIGINT/SIGTERM; then stop.

        Signals are only caught when called from the main thread (Python's
        rule); the previous handlers are restored on return. Returns why it
        stopped: ``"shutdown query"``, ``"stop event"`` or the signal name.
        """
        self.start()
        reason: list[str] = []

        def on_signal(signum: int, _frame: FrameType | None) -> None:
            # Only record it: the handler runs on the main thread between two bytecodes,
            # possibly inside Event.wait holding the event's lock, so an Event.set() here
            # could wait for that lock forever (a sim once ignored two SIGTERMs so).
            reason.append(signal.Signals(signum).name)

        previous: dict[signal.Signals, Any] = {}
        if handle_signals and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, on_signal)
        try:
            while not reason:
                if self.shutdown_requested.is_set():
                    reason.append("shutdown query")
                    break
                if stop_event is not None and stop_event.is_set():
                    reason.append("stop event")
                    break
                time.sleep(0.05)  # short sleeps: the loop sees a signal within 50 ms
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            self.stop()
        return reason[0] if reason else "stopped"

    # ----------------------------------------------------------------- handlers

    def _call(self, what: str, fn: Callable[[], Any]) -> Any:
        with self._robot_lock:
            try:
                return fn()
            except ForethoughtError:
                raise
            except Exception:
                log.exception("robot %r: %s raised", self.name, what)
                raise

    # ----------------------------------------------------------------- the claim

    @property
    def driver(self) -> str | None:
        """The id of the driver holding the claim, or ``None``."""
        claim = self._claim
        return None if claim is None else claim.driver

    def _deny(self, what: str, why: str) -> Denied:
        """Count and log (throttled) one refused request; return the error to raise."""
        self.denied += 1
        skipped = self._throttle.allow()
        if skipped is not None:
            more = f" ({skipped} more refused requests not logged)" if skipped else ""
            log.warning("robot %r: denied %s: %s%s", self.name, what, why, more)
        return Denied(why)

    def _authorize(self, request: Any, what: str, *, step: bool = False
                   ) -> tuple[Any, int | None]:
        """Check a mutating request's token (and a step's seq); return (the rest, seq).

        Raises Denied, before anything of the request is decoded further.
        """
        rest, token, seq = codec.claimed_request(request)
        with self._claim_lock:
            claim = self._claim
            if claim is None or claim.ended.is_set():
                raise self._deny(what, f"robot {self.name!r} is not claimed: a driver claims it "
                                       f"first ({self.keys.claim}) and sends its token with "
                                       f"every {what}")
            if not tokens_match(token, claim.token):
                raise self._deny(what, (
                    f"robot {self.name!r} is driven by {claim.driver}; this {what} carries "
                    f"{'no' if token is None else 'a wrong'} claim token"))
            if step:
                if seq is None:
                    raise self._deny(what, f"step with no seq (an integer >= 1), expected "
                                           f"seq {claim.seq + 1}")
                if seq != claim.seq + 1:
                    kind = "replayed" if seq <= claim.seq else "skipped"
                    raise self._deny(what, f"step seq {seq}, expected {claim.seq + 1}: a "
                                           f"{kind} step is not applied")
                claim.seq = seq
        return rest, seq

    def _on_claim(self, request: Any) -> Any:
        driver = check_name(codec.claim_request_from_dict(request, self.keys.claim),
                            "request.driver (the driver's id)")
        ending = self._claim
        if ending is not None and ending.ended.is_set():  # being held: claimable in a moment
            ending.released.wait(TOKEN_WAIT)
        with self._claim_lock:
            if self._claim is not None:
                held = self._claim
                raise self._deny("claim", (
                    f"robot {self.name!r} is driven by {held.driver} (claimed "
                    f"{time.monotonic() - held.since:.1f} s ago); it can be claimed when "
                    "that driver releases it or its liveliness token vanishes"))
        # The driver declares its liveliness token before it claims: seeing it here means
        # the node will notice the driver going. Waited for outside the lock.
        watch = self.bus.watch(self.keys.driver(driver))
        if not watch.wait_present(TOKEN_WAIT):
            self.bus.release(watch)
            raise self._deny("claim", (
                f"no liveliness token on {self.keys.driver(driver)} within {TOKEN_WAIT:g} s: "
                "a driver declares it before it claims, so that the node notices it going"))
        time_now = self._call("read_state", self.robot.read_state).time
        with self._claim_lock:
            if self._claim is not None:  # another claim won while we waited
                self.bus.release(watch)
                raise self._deny("claim", f"robot {self.name!r} was claimed meanwhile by "
                                          f"{self._claim.driver}")
            claim = self._claim = Claim(driver=driver, token=new_token(), watch=watch)
        threading.Thread(target=self._follow_driver, args=(claim,), daemon=True,
                         name=f"robot-node-driver {driver}").start()
        log.info("robot %r: claimed by driver %s", self.name, driver)
        return codec.claim_to_dict(claim.token, driver, time_now)

    def _follow_driver(self, claim: Claim) -> None:
        """Thread: end the claim with a hold once the driver's liveliness token vanishes."""
        while not claim.ended.is_set():
            if claim.watch.wait_lost(0.1):
                self._end_claim(claim, f"driver {claim.driver} gone")
                return

    def _end_claim(self, claim: Claim, why: str, level: int = logging.WARNING) -> bool:
        """End ``claim`` if it is still the current one: hold the robot, then free it.

        Thread-safe. The claim is marked ended first (its requests are denied from
        then on) and dropped only after the hold, so that a new driver's claim,
        which waits for that, reads the clock after the hold.
        """
        with self._claim_lock:
            if self._claim is not claim or claim.ended.is_set():
                return False
            claim.ended.set()
        self.bus.release(claim.watch)
        try:
            if claim.seq == 0:  # it never stepped the robot: its commands are as they were
                log.log(level, "robot %r: %s before any step: nothing to hold; claimable "
                        "again", self.name, why)
                return True
            try:
                state = self._call("hold", self._hold)
            except Exception as exc:  # the robot keeps its last commands; say so
                log.warning("robot %r: %s: the hold command failed (%s: %s); the robot keeps "
                            "its last commands; claimable again", self.name, why,
                            type(exc).__name__, exc)
                return True
            self.holds += 1
            if self._telemetry is not None:  # seq 0: a step of the node's, not a driver's
                self._telemetry.put(codec.step_reply_to_dict(state, 0))
            # A driver that dies is worth a warning; one that releases the robot is not.
            log.log(level, "robot %r: %s: holding %s; claimable again", self.name, why,
                    describe_hold(state))
            return True
        finally:
            with self._claim_lock:
                if self._claim is claim:
                    self._claim = None
            claim.released.set()

    def _hold(self) -> Any:
        # Inside _call's robot lock: reading the posture and holding it are one act.
        return self.robot.step(hold_command(self.robot.read_state()), 1)

    # ----------------------------------------------------------------- handlers

    def _on_release(self, request: Any) -> Any:
        self._authorize(request, "release")
        claim = self._claim
        if claim is not None:
            self._end_claim(claim, f"driver {claim.driver} released the robot", logging.INFO)
        return {"ok": True}

    def _on_step(self, request: Any) -> Any:
        rest, seq = self._authorize(request, "step", step=True)
        command, n = codec.step_request_from_dict(rest, self.keys.step,
                                                  self.info["max_step_periods"])
        state = self._call("step", lambda: self.robot.step(command, n))
        self.steps += 1
        # Its encoded bytes also go out on telemetry (echo), after the reply.
        return codec.step_reply_to_dict(state, seq if seq is not None else 0)

    def _on_state(self, _request: Any) -> Any:
        return codec.state_to_dict(self._call("read_state", self.robot.read_state))

    def _on_observe(self, _request: Any) -> Any:
        return codec.observations_to_dict(self._call("observe_objects", self.robot.observe_objects))

    def _on_info(self, _request: Any) -> Any:
        return self.info

    def _on_shutdown(self, request: Any) -> Any:
        self._authorize(request, "shutdown")
        self.shutdown_requested.set()
        # Stop from another thread: this one must first send the reply.
        self._stopper = threading.Thread(target=self.stop, name="robot-node-stop", daemon=True)
        self._stopper.start()
        return {"ok": True}


def serve_robot(
    robot: RobotInterface,
    *,
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    name: str = "robot",
    info: Mapping[str, Any] | None = None,
    stop_event: threading.Event | None = None,
    on_ready: Callable[[RobotNode], None] | None = None,
    lease: float = LEASE,
    bus_config: BusConfig | None = None,
) -> str:
    """Open a bus, serve ``robot`` on it until shutdown/SIGINT/SIGTERM, close cleanly.

    ``on_ready(node)`` is called once the node serves; ``node.bus.locators()``
    gives the endpoints it actually listens on (e.g. to print them). Returns
    why it stopped (see :meth:`RobotNode.run_forever`). Raises InputError for
    bad endpoints or names and BusError if the session cannot be opened (for
    example the listen port is taken). ``bus_config``: the user's zenoh settings
    (authentication, TLS, access control; docs/bus-access.md).
    """
    with Bus(listen, connect, lease=lease, config=bus_config) as bus:
        node = RobotNode(bus, robot, name=name, info=info)
        node.start()
        try:
            if on_ready is not None:
                on_ready(node)
            return node.run_forever(stop_event)
        finally:
            node.stop()
