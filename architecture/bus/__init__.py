"""The bus: the one package that wraps zenoh (DESIGN.md, "Bus").

Public API::

    make_config(listen=(), connect=(), *, lease=1.0, extra=None) -> zenoh.Config
    check_endpoint(endpoint, option="endpoint") -> str
    load_bus_config(path, *, insecure_listen=False) -> BusConfig  # docs/bus-access.md
    check_listen(listen, config=None)   # no unauthenticated listening beyond loopback
    Bus(listen=(), connect=(), *, lease=1.0, close_timeout=2.0, config=None)  # context manager
        .publish(key, obj, *, priority="data")    .publisher(key, *, priority) -> Publisher
        .subscribe(key, *, capacity=1024) -> Subscription   (.get(timeout) -> (key, obj) | None)
        .serve(key, handler, *, echo=None, capacity=64, max_bytes=65536) -> Service
        .query(key, obj=None, *, timeout=1.0) -> obj
        .declare_token(key) -> Token   .watch(key) -> LivelinessWatch   .alive_tokens(key)
        .locators() -> list[str]   .peers() -> list[str]   .release(obj)   .close()
    RemoteRobot(bus, robot="robot", timeout=1.0, *, wait=5.0, claim=True)  # RobotInterface
        .release()  .close()  .shutdown_node()     # the client, the robot's one driver
    RobotNode(bus, robot, name="robot", info=None)  # serves any RobotInterface (the server)
        .start()  .stop()  .run_forever(stop_event=None)   # context manager
    Denied (BusError): a request the node refused   StepMismatch (RuntimeFault): bad reply
    serve_robot(robot, *, listen=(), connect=(), name="robot", ...) -> str  # open, serve, close
    robot_keys(robot) -> RobotKeys   episode_events(episode_id) -> str   check_name(value, what)
    episode_history(episode_id) -> str             # the events so far, for late joiners
    codec: JSON payloads (state/command/observation/pose/error <-> dict, dumps/loads)

The robot protocol is all here, side by side: client (``remote``), server
(``server``), payloads (``codec``) and key expressions (``keys``); docs/bus.md
lists every key expression and payload. The bus knows robots only through
``architecture.interfaces``: it never imports the simulator.
"""

from forethought.architecture.bus import codec
from forethought.architecture.bus.codec import Busy, Denied
from forethought.architecture.bus.config import (
    LEASE,
    BusConfig,
    check_endpoint,
    check_listen,
    make_config,
)
from forethought.architecture.bus.configfile import load_bus_config
from forethought.architecture.bus.keys import (
    ALL_EPISODE_EVENTS,
    ALL_ROBOTS_ALIVE,
    ALL_TELEMETRY,
    PREFIX,
    RobotKeys,
    check_name,
    episode_events,
    episode_history,
    robot_keys,
)
from forethought.architecture.bus.remote import RemoteRobot, StepMismatch
from forethought.architecture.bus.server import RobotNode, serve_robot
from forethought.architecture.bus.session import (
    Bus,
    LivelinessWatch,
    Publisher,
    Service,
    Subscription,
    Token,
)

__all__ = [
    "ALL_EPISODE_EVENTS",
    "ALL_ROBOTS_ALIVE",
    "ALL_TELEMETRY",
    "LEASE",
    "PREFIX",
    "Bus",
    "BusConfig",
    "Busy",
    "Denied",
    "LivelinessWatch",
    "Publisher",
    "RemoteRobot",
    "RobotKeys",
    "RobotNode",
    "Service",
    "StepMismatch",
    "Subscription",
    "Token",
    "check_endpoint",
    "check_listen",
    "check_name",
    "codec",
    "episode_events",
    "episode_history",
    "load_bus_config",
    "make_config",
    "robot_keys",
    "serve_robot",
]
