"""The Forethought bus: the one class that owns a zenoh session.

Rules it enforces (DESIGN.md "Bus", LIBRARY-NOTES "eclipse-zenoh"):

* Zenoh callbacks only hand data over: queries go to a bounded queue read by
  a worker thread this module owns (:meth:`Bus.serve`); samples and
  liveliness changes are put on a Python queue or flip an event. No callback
  blocks, sleeps or publishes. The one exception is a query refused on
  arrival (too large, or the queue full): its short error reply is sent from
  the callback, so that the payload is let go at once (:class:`Service`).
* Control traffic (queries) travels at interactive priority, express;
  publications (telemetry, episode events) use congestion control ``Drop`` at
  data priorities, so a slow watcher can never stall the robot loop.
* :meth:`Bus.close` is bounded in time: it undeclares queryables (and joins
  their workers), subscribers and tokens first, then closes the session on a
  helper thread and waits at most ``close_timeout`` seconds. Open buses are
  also closed at interpreter exit, because a callback subscriber still
  declared at exit has deadlocked zenoh-python (issue 434).

Payloads are JSON (:mod:`architecture.bus.codec`): callers pass and receive
JSON-able objects; the domain types are converted by the robot node and the
remote robot.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import logging
import os
import queue
import threading
import time
import weakref
from collections.abc import Callable, Sequence
from typing import Any, Literal, TypeVar

import zenoh

from forethought.architecture.bus import codec
from forethought.architecture.bus.config import LEASE, BusConfig, make_config
from forethought.architecture.bus.configfile import load_bus_config
from forethought.architecture.interfaces.errors import BusError, InputError

log = logging.getLogger("forethought.bus")

Priority = Literal["control", "data", "low"]
_PRIORITY = {
    "control": zenoh.Priority.INTERACTIVE_HIGH,
    "data": zenoh.Priority.DATA,
    "low": zenoh.Priority.DATA_LOW,
}
_JSON = zenoh.Encoding.APPLICATION_JSON

Handler = Callable[[Any], Any]


class Publisher:
    """A declared publication on one key: ``put(obj)`` encodes and sends, never blocks."""

    def __init__(self, session: zenoh.Session, key: str, priority: Priority) -> None:
        self.key = key
        self._pub = session.declare_publisher(
            key, encoding=_JSON, congestion_control=zenoh.CongestionControl.DROP,
            priority=_PRIORITY[priority])

    def put(self, obj: Any) -> None:
        self.put_bytes(codec.dumps(obj))

    def put_bytes(self, data: bytes) -> None:
        try:
            self._pub.put(data)
        except zenoh.ZError as exc:  # session closing: a lost sample is fine for watchers
            log.debug("publish on %s failed: %s", self.key, exc)

    def close(self) -> None:
        with contextlib.suppress(zenoh.ZError):
            self._pub.undeclare()


class Service:
    """A queryable on one key whose queries a worker thread answers with ``handler``.

    The handler gets the decoded request payload (``None`` if the query had
    none) and returns a JSON-able reply. If it raises, the querier receives an
    error reply ``{"kind", "type", "message"}`` (codec.error_to_dict) and the
    service keeps serving. ``echo`` (optional) also publishes every successful
    reply payload, after the reply has gone out.

    Bounded input (issue 9): zenoh hands each query to :meth:`_on_query` on
    the thread of the link it came in on. There a payload longer than
    ``max_bytes`` (default :data:`codec.MAX_REQUEST_BYTES`) is refused at
    once, by its length, without being copied or parsed, and so is a query
    that finds ``capacity`` queries already waiting; only the rest are
    queued for the worker, which decodes each within the codec's limits. A
    flood of hostile queries therefore costs the worker at most ``capacity``
    decodes of at most ``max_bytes`` each ahead of a legitimate query, and
    ``refused`` counts what was turned away in the callback.
    """

    def __init__(self, session: zenoh.Session, key: str, handler: Handler, *,
                 echo: Publisher | None = None, capacity: int = 64,
                 max_bytes: int = codec.MAX_REQUEST_BYTES) -> None:
        if capacity < 1:
            raise ValueError(f"capacity: expected at least 1 waiting query, got {capacity}")
        if max_bytes < 1:
            raise ValueError(f"max_bytes: expected at least 1 byte, got {max_bytes}")
        self.key = key
        self.capacity = capacity
        self.max_bytes = max_bytes
        self.refused = {"oversized": 0, "busy": 0}
        self.refusal_max_s = 0.0  # longest refusal in the callback, s (for bench_bus)
        self._handler = handler
        self._echo = echo
        self._closing = False
        self._close_lock = threading.Lock()
        # Unbounded as a Queue so that close() can always add its sentinel; the
        # capacity is enforced in _on_query.
        self._queue: queue.Queue[zenoh.Query | None] = queue.Queue()
        self._queryable = session.declare_queryable(key, self._on_query, complete=True)
        self._thread = threading.Thread(target=self._run, name=f"bus-serve {key}", daemon=True)
        self._thread.start()

    def _on_query(self, query: zenoh.Query) -> None:
        """zenoh's thread: queue the query, or refuse it at once by its size or the queue's.

        A refusal is answered here, not queued, because a queued query keeps
        its payload (up to whatever zenoh accepted) alive until answered. The
        error reply is a few hundred bytes, sent on the querier's own link.
        """
        t0 = time.perf_counter()
        try:
            payload = query.payload
            size = 0 if payload is None else len(payload)
            if size > self.max_bytes:
                self.refused["oversized"] += 1
                _reply_error(query, BusError(codec.payload_too_large(self.key, size,
                                                                     self.max_bytes)), self.key)
            elif self._queue.qsize() >= self.capacity:
                self.refused["busy"] += 1
                _reply_error(query, codec.Busy(
                    f"{self.key}: busy: {self.capacity} queries are already waiting; "
                    "try again later"), self.key)
            else:
                self._queue.put_nowait(query)
                return
        except Exception as exc:  # never raise into zenoh
            log.warning("query on %s dropped: %s", self.key, exc)
        self.refusal_max_s = max(self.refusal_max_s, time.perf_counter() - t0)

    def _run(self) -> None:
        while True:
            query = self._queue.get()
            if query is None:  # close() was called
                return
            with query:  # dropping the query finalizes it for the querier
                self._answer(query)

    def _answer(self, query: zenoh.Query) -> None:
        try:
            if self._closing:
                raise BusError(f"{self.key}: the service is stopping")
            payload = query.payload
            request = None if payload is None or len(payload) == 0 else codec.loads(
                payload.to_bytes(), self.key, root="request", max_bytes=self.max_bytes)
            data = codec.dumps(self._handler(request))
        except Exception as exc:  # every failure goes back to the querier, not up
            _reply_error(query, exc, self.key)
            return
        try:
            query.reply(self.key, data, encoding=_JSON)
        except zenoh.ZError as exc:
            log.debug("reply on %s failed: %s", self.key, exc)
            return
        if self._echo is not None:
            self._echo.put_bytes(data)

    def close(self, timeout: float = 2.0) -> None:
        """Stop accepting queries, answer the queued ones with an error, join the worker.

        Safe to call from several threads (a node stopping itself after a
        ``shutdown`` query while its bus closes): the first undeclares, the
        others return; two concurrent undeclares fail with pyo3's "Already
        borrowed".
        """
        with self._close_lock:
            if self._closing:
                return
            self._closing = True
            with contextlib.suppress(zenoh.ZError):
                self._queryable.undeclare()
        self._queue.put(None)
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)
            if self._thread.is_alive():
                log.warning("worker of %s still busy after %.1f s; left behind", self.key,
                            timeout)


def _reply_error(query: zenoh.Query, exc: BaseException, key: str) -> None:
    try:
        query.reply_err(codec.dumps(codec.error_to_dict(exc)), encoding=_JSON)
    except zenoh.ZError as zexc:
        log.debug("error reply on %s failed: %s", key, zexc)


class Subscription:
    """Samples of one key expression, queued (bounded; extra samples are dropped)."""

    def __init__(self, session: zenoh.Session, key: str, capacity: int) -> None:
        self.key = key
        self.dropped = 0
        self._queue: queue.Queue[tuple[str, bytes]] = queue.Queue(maxsize=capacity)
        self._sub = session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:  # zenoh thread: hand over only
        try:
            self._queue.put_nowait((str(sample.key_expr), sample.payload.to_bytes()))
        except queue.Full:
            self.dropped += 1

    def get(self, timeout: float | None = None) -> tuple[str, Any] | None:
        """The next ``(key, decoded payload)``, or ``None`` if none came within ``timeout``."""
        try:
            key, data = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        return key, codec.loads(data, key, root="sample")

    def close(self) -> None:
        with contextlib.suppress(zenoh.ZError):
            self._sub.undeclare()


class LivelinessWatch:
    """Whether a liveliness token on ``key`` is present, kept up to date by zenoh."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.key = key
        self._present = threading.Event()
        self._gone = threading.Event()  # set once seen present and then vanished
        self._sub = session.liveliness().declare_subscriber(key, self._on_sample, history=True)

    def _on_sample(self, sample: zenoh.Sample) -> None:  # zenoh thread: flip events only
        if sample.kind == zenoh.SampleKind.PUT:
            self._present.set()
        else:
            self._present.clear()
            self._gone.set()

    @property
    def present(self) -> bool:
        return self._present.is_set()

    @property
    def lost(self) -> bool:
        """True once the token has vanished at least once (it may be back since)."""
        return self._gone.is_set()

    def wait_present(self, timeout: float) -> bool:
        return self._present.wait(timeout)

    def wait_lost(self, timeout: float) -> bool:
        return self._gone.wait(timeout)

    def close(self) -> None:
        with contextlib.suppress(zenoh.ZError):
            self._sub.undeclare()


class Token:
    """A declared liveliness token; it vanishes when undeclared or when its session dies."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.key = key
        self._token = session.liveliness().declare_token(key)

    def close(self) -> None:
        with contextlib.suppress(zenoh.ZError):
            self._token.undeclare()


_Closable = Service | Subscription | LivelinessWatch | Token | Publisher
_C = TypeVar("_C", Service, Subscription, LivelinessWatch, Token, Publisher)
_OPEN: weakref.WeakSet[Bus] = weakref.WeakSet()


class Bus:
    """One zenoh session configured by :func:`~architecture.bus.config.make_config`.

    Parameters
    ----------
    listen, connect : sequence of str
        Endpoints (see ``make_config``); both empty = a bus private to this
        process, which reaches nothing outside it.
    lease : float
        s, how long a silent peer lives on.
    close_timeout : float
        s, the most :meth:`close` waits for zenoh.
    config : BusConfig or path, optional
        The user's zenoh settings (authentication, TLS, access control;
        docs/bus-access.md), merged over ours, or the path of a JSON5 file of
        them (:func:`~architecture.bus.configfile.load_bus_config`). Without one,
        listening beyond loopback is refused (:func:`~architecture.bus.config.check_listen`).

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, listen: Sequence[str] = (), connect: Sequence[str] = (), *,
                 lease: float = LEASE, close_timeout: float = 2.0,
                 config: BusConfig | str | os.PathLike[str] | None = None) -> None:
        self.config = _bus_config(config)
        zconfig = make_config(listen, connect, lease=lease, extra=self.config)
        self.listen = tuple(listen)
        self.connect = tuple(connect)
        self.close_timeout = close_timeout
        try:
            self._session = zenoh.open(zconfig)
        except zenoh.ZError as exc:
            with_config = f", bus config {self.config.source}" if self.config.source else ""
            raise BusError(f"cannot open the zenoh session (listen={list(listen)}, "
                           f"connect={list(connect)}{with_config}): {exc}") from None
        self._lock = threading.Lock()
        self._owned: list[_Closable] = []
        self._closed = False
        self.zid = str(self._session.zid())
        _OPEN.add(self)

    # ----------------------------------------------------------------- lifecycle

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        return self._closed

    def _own(self, obj: _C) -> _C:
        with self._lock:
            if self._closed:
                obj.close()
                raise BusError("the bus is closed")
            self._owned.append(obj)
        return obj

    def release(self, obj: _Closable) -> None:
        """Close one thing this bus declared (a service, subscription, watch, token...)."""
        with self._lock:
            if obj in self._owned:
                self._owned.remove(obj)
        obj.close()

    def close(self) -> None:
        """Undeclare everything, then close the session.

        Returns within ``max(close_timeout, 0.5)`` s: a service worker still busy
        in its handler, or a session zenoh cannot close in time, is left behind
        (daemon threads) with a warning rather than waited for.
        """
        with self._lock:
            if self._closed:
                return
            self._closed = True
            owned, self._owned = self._owned, []
        # Tokens first, so that peers see us go before our services stop answering;
        # services before publishers, because their workers may still publish.
        deadline = time.monotonic() + self.close_timeout
        order = (Token, Service, Subscription, LivelinessWatch, Publisher)
        for kind in order:
            for obj in owned:
                if isinstance(obj, kind):
                    try:
                        if isinstance(obj, Service):
                            obj.close(max(0.0, deadline - time.monotonic()))
                        else:
                            obj.close()
                    except Exception as exc:  # keep closing the rest
                        log.warning("closing %s failed: %s", obj.key, exc)
        closer = threading.Thread(target=self._close_session, name="bus-close", daemon=True)
        closer.start()
        # A stuck service worker may have used the budget; zenoh still gets a moment.
        closer.join(max(0.5, deadline - time.monotonic()))
        if closer.is_alive():
            log.warning("zenoh session %s did not close within %.1f s; left behind",
                        self.zid, self.close_timeout)
        _OPEN.discard(self)

    def _close_session(self) -> None:
        try:
            self._session.close()
        except zenoh.ZError as exc:  # e.g. "close operation timed out" with a frozen peer
            log.debug("zenoh session close: %s", exc)

    def _check_open(self) -> None:
        if self._closed:
            raise BusError("the bus is closed")

    # ----------------------------------------------------------------- introspection

    def locators(self, timeout: float = 1.0) -> list[str]:
        """The endpoints this session actually listens on (ports resolved); ``[]`` if none."""
        self._check_open()
        key = f"@/{self.zid}/peer"
        for reply in self._session.get(key, timeout=timeout):
            if reply.ok is not None:
                info = json.loads(reply.ok.payload.to_bytes())
                return [str(loc) for loc in info.get("locators", [])]
        raise BusError(f"{key}: the admin space did not answer within {timeout} s")

    def peers(self) -> list[str]:
        """Zenoh ids of the peers this session has a transport with."""
        self._check_open()
        return [str(z) for z in self._session.info.peers_zid()]

    # ----------------------------------------------------------------- publish / subscribe

    def publisher(self, key: str, *, priority: Priority = "data") -> Publisher:
        """Declare a publication (congestion control Drop) on ``key``."""
        self._check_open()
        return self._own(Publisher(self._session, key, priority))

    def publish(self, key: str, obj: Any, *, priority: Priority = "data") -> None:
        """Publish one JSON-able object on ``key`` (Drop on congestion; never blocks)."""
        self._check_open()
        data = codec.dumps(obj)
        try:
            self._session.put(key, data, encoding=_JSON, priority=_PRIORITY[priority],
                              congestion_control=zenoh.CongestionControl.DROP)
        except zenoh.ZError as exc:
            raise BusError(f"{key}: publish failed: {exc}") from None

    def subscribe(self, key: str, *, capacity: int = 1024) -> Subscription:
        """Queue every sample published on ``key`` (may contain ``*``/``**``)."""
        self._check_open()
        return self._own(Subscription(self._session, key, capacity))

    # ----------------------------------------------------------------- query / serve

    def serve(self, key: str, handler: Handler, *, echo: Publisher | None = None,
              capacity: int = 64, max_bytes: int = codec.MAX_REQUEST_BYTES) -> Service:
        """Answer queries on ``key`` with ``handler`` on a worker thread (see :class:`Service`).

        At most ``capacity`` queries wait; a request payload over ``max_bytes``
        is refused unread with a ``bus`` error reply.
        """
        self._check_open()
        return self._own(Service(self._session, key, handler, echo=echo, capacity=capacity,
                                 max_bytes=max_bytes))

    def query(self, key: str, obj: Any = None, *, timeout: float = 1.0) -> Any:
        """Send ``obj`` (JSON-able, or ``None`` for no payload) to ``key``; return the reply.

        Raises
        ------
        CommandRejected, RuntimeFault
            The remote handler raised one (same message).
        BusError
            No queryable answered, none within ``timeout`` s, the remote side
            failed otherwise (its text is in the message), the reply is not
            JSON, or the bus is closed.
        """
        self._check_open()
        payload = None if obj is None else codec.dumps(obj)
        try:
            replies = self._session.get(
                key, payload=payload, encoding=_JSON if payload is not None else None,
                timeout=timeout, consolidation=zenoh.ConsolidationMode.NONE,
                priority=_PRIORITY["control"], express=True)
            reply = replies.recv()
        except zenoh.ZError:  # finalized without any reply: nobody serves the key (any more)
            raise BusError(f"{key}: no reply (no robot node or service answers this key, "
                           "or it went away during the query)") from None
        if reply.ok is not None:
            return codec.loads(reply.ok.payload.to_bytes(), key, root="reply")
        err = reply.err
        data = b"" if err is None else err.payload.to_bytes()
        if data == b"Timeout":  # zenoh's own error reply when the query timed out
            raise BusError(f"{key}: no reply within {timeout:g} s")
        raise codec.error_from_payload(data, key)

    def query_bytes(self, key: str, payload: bytes | None = None, *,
                    timeout: float = 1.0) -> tuple[bool, bytes]:
        """Send raw ``payload`` bytes to ``key``: ``(ok, reply payload)``, nothing decoded.

        For tests and benchmarks that speak to a service as an arbitrary
        (perhaps hostile) client would; ``ok`` is False for an error reply.
        Raises BusError if no reply came.
        """
        self._check_open()
        try:
            reply = self._session.get(
                key, payload=payload, timeout=timeout,
                consolidation=zenoh.ConsolidationMode.NONE,
                priority=_PRIORITY["control"], express=True).recv()
        except zenoh.ZError:
            raise BusError(f"{key}: no reply") from None
        if reply.ok is not None:
            return True, reply.ok.payload.to_bytes()
        return False, b"" if reply.err is None else reply.err.payload.to_bytes()

    # ----------------------------------------------------------------- liveliness

    def declare_token(self, key: str) -> Token:
        """Declare a liveliness token on ``key``; others see it until it is closed or we die."""
        self._check_open()
        return self._own(Token(self._session, key))

    def watch(self, key: str) -> LivelinessWatch:
        """Follow whether a liveliness token on ``key`` exists (see :class:`LivelinessWatch`)."""
        self._check_open()
        return self._own(LivelinessWatch(self._session, key))

    def alive_tokens(self, key: str, timeout: float = 0.5) -> list[str]:
        """Key expressions of the liveliness tokens matching ``key`` now (one per token)."""
        self._check_open()
        found = []
        try:
            for reply in self._session.liveliness().get(key, timeout=timeout):
                if reply.ok is not None:
                    found.append(str(reply.ok.key_expr))
        except zenoh.ZError as exc:
            raise BusError(f"{key}: liveliness query failed: {exc}") from None
        return found


def _bus_config(config: BusConfig | str | os.PathLike[str] | None) -> BusConfig:
    """``Bus(config=...)``: a BusConfig as given, a path loaded, ``None`` the defaults."""
    if config is None:
        return BusConfig()
    if isinstance(config, BusConfig):
        return config
    if isinstance(config, str | os.PathLike):
        return load_bus_config(config)
    raise InputError(f"config: expected a BusConfig or the path of a bus config file, got "
                     f"{type(config).__name__} {config!r}")


@atexit.register
def _close_open_buses() -> None:
    for bus in list(_OPEN):
        bus.close()
