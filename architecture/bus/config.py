"""The zenoh configuration every Forethought session uses.

Nothing leaves the machine by default: :func:`make_config` gives a *peer*
that neither scouts (multicast scouting off) nor listens (no listen
endpoint at all; zenoh's own default would listen on every interface,
LIBRARY-NOTES "eclipse-zenoh"). Traffic crosses a process boundary only
through endpoints the user names, for example ``listen=["tcp/127.0.0.1:7447"]``
in the robot node and ``connect=["tcp/127.0.0.1:7447"]`` in the executor.

Timing is shortened so that a lost peer is noticed in about a second
(DESIGN.md, "Determinism, time and faults"): the transport lease is
:data:`LEASE` (zenoh's default is 10 s), and the session handshake timeouts
are :data:`HANDSHAKE_TIMEOUT`, which also bounds ``Session.close`` when the
peer on the other end is frozen rather than dead (measured: 10 s with zenoh's
defaults, 1 s with these).
"""

from __future__ import annotations

import ipaddress
import json
import re
from collections.abc import Sequence

import zenoh

from forethought.architecture.interfaces.errors import InputError

LEASE = 1.0  # s, transport lease: a silent peer is dropped after this long
HANDSHAKE_TIMEOUT = 1.0  # s, open/accept of one transport (also bounds close)
CONNECT_RETRY = (0.2, 1.0)  # s, first and longest wait between connection attempts

#: Link protocols an endpoint may name; zenoh supports more, these are the ones built in
#: to the eclipse-zenoh wheel that make sense here.
PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws", "unixsock-stream")

_HOST = re.compile(r"^[A-Za-z0-9]([A-Za-z0-9.-]*[A-Za-z0-9])?$")


def check_endpoint(endpoint: str, option: str = "endpoint") -> str:
    """Return ``endpoint`` if it is a zenoh endpoint string, else raise InputError.

    The form is ``PROTOCOL/ADDRESS[?METADATA][#CONFIG]``; for the IP protocols
    ``ADDRESS`` is ``HOST:PORT`` with an IPv4 address, a bracketed IPv6
    address or a host name, and a port in 0..65535 (0 = pick a free one, for
    listening). ``option`` names the setting in the message, e.g. ``"--listen"``.
    """
    if not isinstance(endpoint, str):
        raise InputError(f"{option}: expected an endpoint string such as "
                         f"'tcp/127.0.0.1:7447', got {type(endpoint).__name__} {endpoint!r}")
    expected = "expected PROTOCOL/HOST:PORT such as 'tcp/127.0.0.1:7447'"
    proto, sep, rest = endpoint.partition("/")
    if not sep or not rest:
        raise InputError(f"{option}: bad endpoint {endpoint!r}: {expected}")
    if proto not in PROTOCOLS:
        raise InputError(f"{option}: bad endpoint {endpoint!r}: unknown protocol {proto!r}, "
                         f"expected one of {', '.join(PROTOCOLS)}")
    address = re.split(r"[?#]", rest, maxsplit=1)[0]
    if proto == "unixsock-stream":
        return endpoint
    host, colon, port = address.rpartition(":")
    if not colon or not host:
        raise InputError(f"{option}: bad endpoint {endpoint!r}: missing ':PORT'; {expected}")
    if not port.isdigit() or int(port) > 65535:
        raise InputError(f"{option}: bad endpoint {endpoint!r}: port {port!r} is not "
                         "an integer in 0..65535")
    if host.startswith("[") and host.endswith("]"):
        try:
            ipaddress.IPv6Address(host[1:-1].split("%")[0])
        except ValueError:
            raise InputError(f"{option}: bad endpoint {endpoint!r}: {host} is not an "
                             "IPv6 address") from None
    elif not _HOST.match(host):
        raise InputError(f"{option}: bad endpoint {endpoint!r}: {host!r} is not an IP "
                         "address or host name (IPv6 goes in brackets: 'tcp/[::1]:7447')")
    return endpoint


def make_config(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    *,
    lease: float = LEASE,
) -> zenoh.Config:
    """Build the zenoh config of one Forethought session.

    Parameters
    ----------
    listen : sequence of str
        Endpoints to accept connections on, exactly these; ``()`` (the
        default) listens nowhere. Use ``"tcp/127.0.0.1:0"`` for a free
        loopback port (read it back with ``Bus.locators()``).
    connect : sequence of str
        Endpoints of peers to connect to; retried in the background (every
        0.2 s growing to 1 s) until the peer is up.
    lease : float
        Seconds of silence after which a peer counts as gone (> 0).

    Returns
    -------
    zenoh.Config
        Peer mode, multicast scouting off, gossip scouting on only when
        there is an endpoint (gossip travels over established links only and
        lets peers of a common peer, e.g. a watcher and the executor both
        connected to the robot node, find each other's listen endpoints),
        the admin space readable (so that a session can read back its own
        locators), lease and handshake timeouts shortened.

    Raises
    ------
    InputError
        An endpoint is malformed (the message names ``listen``/``connect``
        and the value) or ``lease`` is not positive.
    """
    listen = [check_endpoint(e, "listen") for e in _as_list(listen, "listen")]
    connect = [check_endpoint(e, "connect") for e in _as_list(connect, "connect")]
    if not lease > 0:
        raise InputError(f"lease: expected a positive number of seconds, got {lease!r}")
    config = zenoh.Config()
    entries: dict[str, object] = {
        "mode": "peer",
        "scouting/multicast/enabled": False,
        "scouting/gossip/enabled": bool(listen or connect),
        "listen/endpoints": listen,
        "connect/endpoints": connect,
        "connect/retry": {
            "period_init_ms": int(CONNECT_RETRY[0] * 1000),
            "period_max_ms": int(CONNECT_RETRY[1] * 1000),
            "period_increase_factor": 2,
        },
        "transport/link/tx/lease": max(1, round(lease * 1000)),
        "transport/unicast/open_timeout": int(HANDSHAKE_TIMEOUT * 1000),
        "transport/unicast/accept_timeout": int(HANDSHAKE_TIMEOUT * 1000),
        "adminspace/enabled": True,
        "adminspace/permissions": {"read": True, "write": False},
    }
    for key, value in entries.items():
        try:
            config.insert_json5(key, json.dumps(value))
        except zenoh.ZError as exc:  # zenoh checks endpoint syntax too
            raise InputError(f"{key}: zenoh rejected {value!r}: {exc}") from None
    return config


def _as_list(endpoints: Sequence[str], option: str) -> list[str]:
    if isinstance(endpoints, str):  # a lone string would be split into characters
        raise InputError(f"{option}: expected a list of endpoints, got the string "
                         f"{endpoints!r} (write [{endpoints!r}])")
    return list(endpoints)
