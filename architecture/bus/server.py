"""The server side of the robot protocol: serves one robot (any RobotInterface) on the bus.

:class:`RobotNode` is the counterpart of :class:`~architecture.bus.remote.RemoteRobot`
(the client); both speak the payloads of :mod:`architecture.bus.codec` on the
key expressions of :mod:`architecture.bus.keys`. What it serves is the caller's:
``forethought sim`` serves the simulator's reality, a test a MockRobot, a
driver a real robot. It runs as its own process (``forethought sim``) or as a
thread of the episode's process (``runner.local_robot``, tests). Per robot
name it declares:

* queryables ``step``, ``state``, ``observe``, ``info`` and ``shutdown``,
  each answered on a worker thread of the bus, the robot itself guarded by a
  lock so that a watcher's ``state`` query never interleaves with a step;
* the liveliness token ``alive``, which vanishes when the node stops or dies;
* the publication ``telemetry``: the state after every step, congestion
  Drop at low priority, for watchers.

Exceptions the robot raises become error replies carrying their kind
(``rejected`` for CommandRejected, ``fault`` for RuntimeFault, ...) and
message; the node goes on serving. Nothing here decides what a command may
do: checking commands is the robot's job (the control arbitrator).
"""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Callable, Mapping, Sequence
from importlib import metadata
from types import FrameType
from typing import Any

from forethought.architecture.bus import codec
from forethought.architecture.bus.config import LEASE, BusConfig
from forethought.architecture.bus.keys import robot_keys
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
                self.bus.serve(k.step, self._on_step, echo=self._telemetry),
                self.bus.serve(k.state, self._on_state),
                self.bus.serve(k.observe, self._on_observe),
                self.bus.serve(k.info, self._on_info),
                self.bus.serve(k.shutdown, self._on_shutdown),
            ]
            # The token last: whoever sees it can query at once.
            self._token = self.bus.declare_token(k.alive)
        log.info("robot node %r serving on %s", self.name, self.bus.zid)
        return self

    def stop(self) -> None:
        """Withdraw the token first (clients see the node go), then the services."""
        with self._state_lock:
            token, self._token = self._token, None
            services, self._services = self._services, []
            telemetry, self._telemetry = self._telemetry, None
        if token is not None:
            self.bus.release(token)
        for s in services:
            self.bus.release(s)
        if telemetry is not None:
            self.bus.release(telemetry)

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
        wake = threading.Event()

        def on_signal(signum: int, _frame: FrameType | None) -> None:
            reason.append(signal.Signals(signum).name)
            wake.set()

        previous: dict[signal.Signals, Any] = {}
        if handle_signals and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                previous[sig] = signal.signal(sig, on_signal)
        try:
            while not wake.is_set():
                if self.shutdown_requested.is_set():
                    reason.append("shutdown query")
                    break
                if stop_event is not None and stop_event.is_set():
                    reason.append("stop event")
                    break
                wake.wait(0.05)  # short waits: signal handlers run between them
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

    def _on_step(self, request: Any) -> Any:
        command, n = codec.step_request_from_dict(request, self.keys.step,
                                                  self.info["max_step_periods"])
        state = self._call("step", lambda: self.robot.step(command, n))
        self.steps += 1
        return codec.state_to_dict(state)

    def _on_state(self, _request: Any) -> Any:
        return codec.state_to_dict(self._call("read_state", self.robot.read_state))

    def _on_observe(self, _request: Any) -> Any:
        return codec.observations_to_dict(self._call("observe_objects", self.robot.observe_objects))

    def _on_info(self, _request: Any) -> Any:
        return self.info

    def _on_shutdown(self, _request: Any) -> Any:
        self.shutdown_requested.set()
        # Stop from another thread: this one must first send the reply.
        threading.Thread(target=self.stop, name="robot-node-stop", daemon=True).start()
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
