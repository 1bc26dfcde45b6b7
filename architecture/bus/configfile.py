"""Bus config files: the user's zenoh settings, read, checked and located (``--bus-config``).

A bus config file is one JSON5 object in zenoh's own config format (zenoh's
DEFAULT_CONFIG.json5 documents every setting; docs/bus-access.md has worked
examples): user/password authentication, TLS or mutual TLS, access-control
rules. :func:`load_bus_config` reads it into a
:class:`~architecture.bus.config.BusConfig`, which
:func:`~architecture.bus.config.make_config` merges over Forethought's safe
defaults. Every problem is reported before any session opens, each located
``FILE:LINE:COL`` at the offending key: syntax (:mod:`architecture.bus.json5`),
settings Forethought manages itself, missing files, and whatever zenoh refuses.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import zenoh

from forethought.architecture.bus import json5
from forethought.architecture.bus.config import (
    LEASE,
    USRPWD_DICTIONARY,
    BusConfig,
    get_setting,
    merge_settings,
    safe_defaults,
    zenoh_message,
)
from forethought.architecture.interfaces.errors import Diagnostic, InputError, did_you_mean

#: Settings Forethought makes itself, which a bus config file may not set, and why.
MANAGED: dict[tuple[str, ...], str] = {
    ("listen", "endpoints"): "endpoints come from --listen (Bus(listen=...)), not the file",
    ("connect", "endpoints"): "endpoints come from --connect (Bus(connect=...)), not the file",
    ("adminspace",): "Forethought keeps the admin space on and read-only: it reads back the "
                     "ports it bound there, and write access would let peers change the "
                     "configuration at run time",
}

#: Settings that name files; a relative path is taken from the config file's folder.
FILE_SETTINGS: tuple[tuple[str, ...], ...] = (
    ("transport", "auth", "usrpwd", "dictionary_file"),
    ("transport", "auth", "pubkey", "public_key_file"),
    ("transport", "auth", "pubkey", "private_key_file"),
    ("transport", "auth", "pubkey", "known_keys_file"),
    *(("transport", "link", "tls", key) for key in (
        "root_ca_certificate", "listen_private_key", "listen_certificate",
        "connect_private_key", "connect_certificate")),
)

MAX_CONFIG_BYTES = 1 << 20  # a bus config is a few kB; refuse to read a huge file


def load_bus_config(path: str | os.PathLike[str], *, insecure_listen: bool = False) -> BusConfig:
    """Read a bus config file (JSON5 or JSON; see :func:`parse_bus_config`).

    Raises
    ------
    InputError
        The file cannot be read, is larger than :data:`MAX_CONFIG_BYTES`, or
        any problem of :func:`parse_bus_config`, each ``FILE:LINE:COL: ...``.
    """
    source = os.fspath(path)
    try:
        with open(source, "rb") as f:
            data = f.read(MAX_CONFIG_BYTES + 1)
    except OSError as err:
        raise InputError(f"{source}: cannot read the bus config: {err.strerror or err}") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise InputError(f"{source}: bus config larger than {MAX_CONFIG_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"{source}: bus config is not UTF-8 text (byte {err.start})") from None
    return parse_bus_config(text, source, base_dir=Path(source).parent,
                            insecure_listen=insecure_listen)


def parse_bus_config(
    text: str,
    source: str = "<bus config>",
    *,
    base_dir: str | os.PathLike[str] | None = None,
    insecure_listen: bool = False,
) -> BusConfig:
    """Check a JSON5 zenoh config fragment and make a :class:`BusConfig` of it.

    The fragment is one object in zenoh's config format (zenoh's
    DEFAULT_CONFIG.json5 documents every setting), for example
    ``{transport: {auth: {usrpwd: {dictionary_file: "users.txt"}}}}``. It
    may not set :data:`MANAGED` settings, and ``mode`` only to ``"peer"``.
    Relative file names in :data:`FILE_SETTINGS` are taken from ``base_dir``
    (default: the working directory) and must name existing files. zenoh
    itself then checks every setting, and opens a session that listens
    nowhere with them, which checks the access-control rules and the users file.

    Raises
    ------
    InputError
        Every problem, one Diagnostic each, located ``source:LINE:COL`` at
        the offending key (syntax errors at the offending character).
    """
    doc = json5.loads(text, source)
    if not isinstance(doc.value, dict):
        got = type(doc.value).__name__
        raise InputError("", [Diagnostic(source, 1, 1, "expected an object of zenoh settings "
                                                        f"{{...}}, got {got}")])
    settings: dict[str, Any] = doc.value
    problems = [doc.locate(key, f"{_dotted(key)}: {why}") for key, why in MANAGED.items()
                if get_setting(settings, key, _MISSING) is not _MISSING]
    mode = settings.get("mode", "peer")
    if mode != "peer":
        problems.append(doc.locate(("mode",), f"mode: Forethought sessions are zenoh peers; "
                                              f"expected 'peer', got {mode!r}"))
    base = Path(base_dir) if base_dir is not None else Path()
    for key in FILE_SETTINGS:
        name = get_setting(settings, key)
        if name is None:
            continue
        if not isinstance(name, str) or not name:
            problems.append(doc.locate(key, f"{_dotted(key)}: expected a file name, got "
                                            f"{name!r}"))
            continue
        file = base / name
        if not file.is_file():
            problems.append(doc.locate(key, f"{_dotted(key)}: no such file: {str(file)!r}"
                                            " (relative names are taken from the config "
                                            "file's folder)"))
            continue
        _set(settings, key, str(file.resolve()))
        if key == USRPWD_DICTIONARY and not _has_users(file):
            problems.append(doc.locate(key, f"{_dotted(key)}: {str(file)!r} has no "
                                            "'user:password' line: zenoh would then "
                                            "authenticate nobody and let every peer in"))
    if problems:
        raise InputError("", sorted(problems))
    problems = _zenoh_problems(doc, settings)
    if problems:
        raise InputError("", problems)
    return BusConfig(settings, source, insecure_listen)


# --------------------------------------------------------------------------- zenoh's checks


def _zenoh_problems(doc: json5.Document, settings: dict[str, Any]) -> list[Diagnostic]:
    """What zenoh refuses in ``settings`` (merged over our defaults), located at the key."""
    base = safe_defaults([], [], LEASE)

    def refusal(value: Mapping[str, Any]) -> str | None:
        try:
            zenoh.Config.from_json5(json.dumps(merge_settings(base, value)))
        except zenoh.ZError as exc:
            return zenoh_message(exc)
        return None

    def walk(path: tuple[str, ...], value: Any) -> list[Diagnostic]:
        # The deepest key that zenoh refuses on its own is the place to point at.
        message = refusal(_nest(path, value))
        if message is None:
            return []
        unknown = re.search(r"unknown field `([^`]*)`, expected one of (.*)", message)
        if unknown and unknown.group(1) == path[-1]:  # this very key is unknown
            known = re.findall(r"`([^`]*)`", unknown.group(2))
            message = (f"unknown setting{did_you_mean(path[-1], known)}; known: "
                       f"{', '.join(known)}")
        elif isinstance(value, dict):
            deeper = [d for k, v in value.items() for d in walk((*path, k), v)]
            if deeper:
                return deeper
        return [doc.locate(path, f"{_dotted(path)}: zenoh refused it: {message}")]

    problems = [d for key, value in settings.items() for d in walk((key,), value)]
    if problems:
        return problems
    if refusal(settings) is not None:  # only the combination fails
        return [Diagnostic(doc.source, 0, 0, f"zenoh refused the settings: {refusal(settings)}")]
    # Access-control rules and the users file are checked when a session opens: open one
    # that reaches nothing (no endpoints, no scouting whatever the file says).
    private = {"listen": {"endpoints": []}, "connect": {"endpoints": []},
               "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}}}
    trial = merge_settings(merge_settings(base, settings), private)
    try:
        session = zenoh.open(zenoh.Config.from_json5(json.dumps(trial)))
    except zenoh.ZError as exc:
        message = zenoh_message(exc)
        where = next((path for word, path in _OPEN_ERRORS if word in message), ())
        return [doc.locate(where, f"{_dotted(where) or 'bus config'}: zenoh refused it: "
                                  f"{message}")]
    session.close()
    return []


def _has_users(file: Path) -> bool:
    """Whether a users file has an entry, read as zenoh reads it (``user:password`` lines)."""
    try:
        with open(file, encoding="utf-8", errors="replace") as f:
            lines = f.read(MAX_CONFIG_BYTES).splitlines()
    except OSError:
        return False
    for line in lines:
        user, colon, password = line.strip().partition(":")
        if colon and user.strip() and password.strip():
            return True
    return False


#: Words of zenoh's session-open errors and the settings they are about.
_OPEN_ERRORS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Access control", ("access_control",)),
    ("UsrPwd", ("transport", "auth", "usrpwd")),
    ("PubKey", ("transport", "auth", "pubkey")),
    ("TLS", ("transport", "link", "tls")),
)


_MISSING = object()


def _set(tree: dict[str, Any], path: tuple[str, ...], value: Any) -> None:
    node = tree
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value


def _nest(path: tuple[str, ...], value: Any) -> dict[str, Any]:
    out: Any = value
    for key in reversed(path):
        out = {key: out}
    return dict(out)


def _dotted(path: tuple[str | int, ...]) -> str:
    return ".".join(str(p) for p in path)
