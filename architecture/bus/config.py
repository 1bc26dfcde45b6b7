"""The zenoh configuration every Forethought session uses, and what a user may add to it.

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

Access control is zenoh's own (docs/bus-access.md): a :class:`BusConfig`,
read from a JSON5 file by
:func:`~architecture.bus.configfile.load_bus_config` (``--bus-config FILE``), adds
user/password authentication, TLS/mTLS and access-control rules. The file is
merged *over* these safe defaults, so what it does not mention stays as above
(a file copied from zenoh's examples cannot turn multicast scouting back on
unless it says so), and :func:`check_listen` refuses to listen beyond loopback
unless something authenticates who connects, or the user waives it
(``insecure_listen``, ``--insecure-listen``).
"""

from __future__ import annotations

import ipaddress
import json
import logging
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import zenoh

from forethought.architecture.interfaces.errors import InputError

log = logging.getLogger("forethought.bus")

LEASE = 1.0  # s, transport lease: a silent peer is dropped after this long
HANDSHAKE_TIMEOUT = 1.0  # s, open/accept of one transport (also bounds close)
CONNECT_RETRY = (0.2, 1.0)  # s, first and longest wait between connection attempts
#: bytes: zenoh drops any received message larger than this before it is buffered whole
#: (its default is 1 GiB: one 100 MB query made a node's memory grow 5.6x before our own
#: size check could refuse it). Our largest message, an event or a reply, is a few kB;
#: requests above ``codec.MAX_REQUEST_BYTES`` but below this get a located ``bus`` error.
RX_MAX_MESSAGE = 1 << 20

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


def safe_defaults(listen: list[str], connect: list[str], lease: float) -> dict[str, Any]:
    """Forethought's settings, nested as in a zenoh config file (see :func:`make_config`)."""
    return {
        "mode": "peer",
        "scouting": {"multicast": {"enabled": False},
                     "gossip": {"enabled": bool(listen or connect)}},
        "listen": {"endpoints": listen},
        "connect": {"endpoints": connect, "retry": {
            "period_init_ms": int(CONNECT_RETRY[0] * 1000),
            "period_max_ms": int(CONNECT_RETRY[1] * 1000),
            "period_increase_factor": 2,
        }},
        "transport": {
            "link": {"tx": {"lease": max(1, round(lease * 1000))},
                     "rx": {"max_message_size": RX_MAX_MESSAGE}},
            "unicast": {"open_timeout": int(HANDSHAKE_TIMEOUT * 1000),
                        "accept_timeout": int(HANDSHAKE_TIMEOUT * 1000)},
        },
        "adminspace": {"enabled": True, "permissions": {"read": True, "write": False}},
    }


def make_config(
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    *,
    lease: float = LEASE,
    extra: BusConfig | None = None,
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
    extra : BusConfig, optional
        The user's settings (authentication, TLS, access control...), merged
        over ours; what they do not mention stays ours.

    Returns
    -------
    zenoh.Config
        Peer mode, multicast scouting off, gossip scouting on only when
        there is an endpoint (gossip travels over established links only and
        lets peers of a common peer, e.g. a watcher and the executor both
        connected to the robot node, find each other's listen endpoints),
        the admin space readable (so that a session can read back its own
        locators), lease and handshake timeouts shortened; then ``extra``.

    Raises
    ------
    InputError
        An endpoint is malformed (the message names ``listen``/``connect``
        and the value), ``lease`` is not positive, or an endpoint listens
        beyond loopback with nothing authenticating peers (:func:`check_listen`).
    """
    listen = [check_endpoint(e, "listen") for e in _as_list(listen, "listen")]
    connect = [check_endpoint(e, "connect") for e in _as_list(connect, "connect")]
    if not lease > 0:
        raise InputError(f"lease: expected a positive number of seconds, got {lease!r}")
    extra = extra if extra is not None else BusConfig()
    check_listen(listen, extra)
    merged = merge_settings(safe_defaults(listen, connect, lease), extra.settings)
    if get_setting(merged, ("scouting", "multicast", "enabled")) is not False:
        log.warning("%s: multicast scouting is on: this session announces itself to, and "
                    "is found by, every zenoh peer on the local network", extra.source)
    try:
        return zenoh.Config.from_json5(json.dumps(merged))
    except zenoh.ZError as exc:  # zenoh checks endpoint syntax too
        raise InputError(f"zenoh rejected the configuration: {zenoh_message(exc)}"
                         f"{f' (with {extra.source})' if extra.source else ''}") from None


# --------------------------------------------------------------------------- the user's part


USRPWD_DICTIONARY = ("transport", "auth", "usrpwd", "dictionary_file")
TLS_MTLS = ("transport", "link", "tls", "enable_mtls")
TLS_ROOT_CA = ("transport", "link", "tls", "root_ca_certificate")
TLS_LISTEN = ("transport", "link", "tls", "listen_certificate")
#: Link protocols that carry TLS, whose peers mutual TLS can authenticate.
TLS_PROTOCOLS = ("tls", "quic")


@dataclass(frozen=True)
class BusConfig:
    """The user's additions to a session's zenoh config.

    Attributes
    ----------
    settings : mapping
        Nested zenoh settings as in a zenoh config file (paths of files made
        absolute), merged over :func:`make_config`'s; ``{}`` adds nothing.
    source : str
        Where they come from (the file path), for messages; ``""`` if nowhere.
    insecure_listen : bool
        Allow listening beyond loopback without authentication
        (``--insecure-listen``); see :func:`check_listen`.
    """

    settings: Mapping[str, Any] = field(default_factory=dict)
    source: str = ""
    insecure_listen: bool = False

    @property
    def summary(self) -> str:
        """What these settings add, in a few words (for a start-up line); ``""`` if nothing."""
        parts = []
        user = get_setting(self.settings, ("transport", "auth", "usrpwd", "user"))
        if get_setting(self.settings, USRPWD_DICTIONARY):
            parts.append("user/password authentication of peers")
        elif user:
            parts.append(f"as user {user!r}")
        if get_setting(self.settings, TLS_MTLS) is True:
            parts.append("mutual TLS")
        elif get_setting(self.settings, ("transport", "link", "tls")):
            parts.append("TLS")
        if get_setting(self.settings, ("access_control", "enabled")) is True:
            parts.append("access control")
        if self.insecure_listen:
            parts.append("insecure listen allowed")
        return ", ".join(parts)

    @property
    def authenticates(self) -> tuple[str, ...]:
        """Link protocols whose peers these settings authenticate (``"*"``: all)."""
        if get_setting(self.settings, USRPWD_DICTIONARY):
            return ("*",)
        tls = [get_setting(self.settings, key) for key in (TLS_MTLS, TLS_ROOT_CA, TLS_LISTEN)]
        if tls[0] is True and all(tls[1:]):  # a TLS listener that requires client certificates
            return TLS_PROTOCOLS
        return ()


def check_listen(listen: Sequence[str], config: BusConfig | None = None, *,
                 option: str = "listen") -> None:
    """Refuse listen endpoints beyond loopback that nothing authenticates.

    Anyone who can reach such a port could watch the robot and, where the
    robot node is served, command it. An endpoint is fine if it is a loopback
    address (``127.0.0.0/8``, ``[::1]``, ``localhost``) or a Unix socket, if
    ``config`` authenticates peers (a user/password dictionary for every
    protocol; for ``tls``/``quic``, mutual TLS: ``enable_mtls`` with a root
    CA and a listen certificate), or if
    ``config.insecure_listen`` waives the check (then it logs a warning).
    ``option`` names the setting in messages (``"--listen"`` for the CLI).

    Raises
    ------
    InputError
        Naming the endpoint, why it is refused and what to do.
    """
    config = config if config is not None else BusConfig()
    for endpoint in _as_list(listen, option):
        if _is_local(check_endpoint(endpoint, option)):
            continue
        proto = endpoint.partition("/")[0]
        if "*" in config.authenticates or proto in config.authenticates:
            continue
        if config.insecure_listen:
            log.warning("%s %s: reachable beyond this machine without authentication "
                        "(insecure listen allowed)", option, endpoint)
            continue
        raise InputError(
            f"{option}: refusing {endpoint!r}: it is reachable beyond this machine and nothing "
            "authenticates who connects, so anyone who can reach the port could watch the "
            "robot and, where the robot node is served (forethought sim), command it (step, "
            "shutdown). Give a --bus-config file with user/password authentication "
            "(transport.auth.usrpwd.dictionary_file) or mutual TLS (a tls/ endpoint with "
            "transport.link.tls.enable_mtls and root_ca_certificate), see docs/bus-access.md; "
            "or listen on a loopback address such as tcp/127.0.0.1:7447; or pass "
            "--insecure-listen (BusConfig(insecure_listen=True)) to accept the risk")


def _is_local(endpoint: str) -> bool:
    """Whether an endpoint (already checked) can only be reached from this machine."""
    proto, _, rest = endpoint.partition("/")
    if proto == "unixsock-stream":
        return True
    host = re.split(r"[?#]", rest, maxsplit=1)[0].rpartition(":")[0]
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1].split("%")[0]
    if host.lower() == "localhost":
        return True
    try:
        ip = ipaddress.ip_address(host)
    except ValueError:
        return False  # a host name: it may resolve to any interface
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        ip = ip.ipv4_mapped
    return ip.is_loopback


def zenoh_message(exc: Exception) -> str:
    """zenoh's error text without its Rust source locations and debug wrapping."""
    text = str(exc)
    inner = re.search(r'msg: "(.*?)", location', text)
    if inner:
        text = inner.group(1)
    text = re.sub(r'^Str\("(.*)"\)', r"\1", text)
    text = re.sub(r" at \S+\.rs:\d+\.?", "", text)
    return text.strip().rstrip(".") or type(exc).__name__


# --------------------------------------------------------------------------- nested dicts


def get_setting(tree: Mapping[str, Any], path: tuple[str, ...], default: Any = None) -> Any:
    """The value at ``path`` in nested settings, or ``default`` if a key is missing."""
    node: Any = tree
    for key in path:
        if not isinstance(node, Mapping) or key not in node:
            return default
        node = node[key]
    return node


def merge_settings(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` deep-merged on top (objects merge, anything else replaces)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge_settings(out[key], value)
        else:
            out[key] = value
    return out


def _as_list(endpoints: Sequence[str], option: str) -> list[str]:
    if isinstance(endpoints, str):  # a lone string would be split into characters
        raise InputError(f"{option}: expected a list of endpoints, got the string "
                         f"{endpoints!r} (write [{endpoints!r}])")
    return list(endpoints)
