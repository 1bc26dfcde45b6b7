"""Checking of TOML configs (embodiments, scenarios): every problem at once, located.

:class:`ConfigChecker` collects :class:`Diagnostic` rows that read
``FILE[:LINE:COL]: key.path: message``; its typed getters report a missing key,
an unknown key (with "did you mean"), a wrong type (expected and actual) or a
value out of range, and return ``None`` so that a loader keeps going and reports
everything in one :class:`EmbodimentError`. Line numbers come from a cheap scan
of the source (:func:`toml_key_lines`), since ``tomllib`` keeps none.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from forethought.architecture.interfaces.errors import Diagnostic, EmbodimentError, did_you_mean

MAX_CONFIG_BYTES = 1_000_000

MISSING: Any = object()  # "no default": the key is required


def resolve_config(name_or_path: str | Path, shipped: Mapping[str, Path],
                   kind: str) -> tuple[Path, str]:
    """Resolve a bare shipped name or a path to ``(path, name shown in messages)``.

    A ``str`` with no ``/`` (or ``\\``) and no ``.toml`` suffix is a shipped
    name; anything else, and every :class:`~pathlib.Path`, is a path.
    """
    if isinstance(name_or_path, str) and _is_bare_name(name_or_path):
        if name_or_path not in shipped:
            known = ", ".join(sorted(shipped)) or "none"
            raise EmbodimentError("", [Diagnostic(
                name_or_path, 0, 0,
                f"unknown {kind} '{name_or_path}'{did_you_mean(name_or_path, shipped)}; "
                f"shipped: {known} (or give the path of a .toml file)")])
        path = shipped[name_or_path]
        return path, _display_path(path)
    path = Path(name_or_path)
    return path, str(name_or_path)


def _is_bare_name(s: str) -> bool:
    return "/" not in s and "\\" not in s and not s.endswith(".toml")


def _display_path(path: Path) -> str:
    """``path`` relative to the working directory when it lies below it, else absolute."""
    try:
        rel = os.path.relpath(path)
    except ValueError:  # another drive (Windows)
        return str(path)
    return str(path) if rel.startswith("..") else rel


def read_toml(path: Path, shown: str) -> tuple[str, dict[str, Any]]:
    """Read and parse one TOML file; raise :class:`EmbodimentError` with the location."""
    def fail(message: str, line: int = 0, col: int = 0) -> EmbodimentError:
        return EmbodimentError("", [Diagnostic(shown, line, col, message)])

    if not path.exists():
        raise fail("file not found")
    if not path.is_file():
        raise fail("not a file")
    size = path.stat().st_size
    if size > MAX_CONFIG_BYTES:
        raise fail(f"file is {size} bytes; a config may have at most {MAX_CONFIG_BYTES}")
    try:
        source = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise fail(f"not UTF-8 text: {exc}") from None
    try:
        data = tomllib.loads(source)
    except tomllib.TOMLDecodeError as exc:
        text = str(exc)
        m = re.search(r"\s*\(at line (\d+), column (\d+)\)\s*$", text)
        if m:
            raise fail(f"invalid TOML: {text[:m.start()]}", int(m[1]), int(m[2])) from None
        raise fail(f"invalid TOML: {text}") from None
    except ValueError as exc:  # tomllib's int(): more digits than Python converts (4300)
        long_number = re.search(r"\d{4000,}", source)
        if long_number is None:
            raise fail(f"invalid TOML: {exc}") from None
        raise fail(f"invalid TOML: a number of {len(long_number[0])} digits (at most 4300 "
                   "can be read)", *_line_col(source, long_number.start())) from None
    return source, data


def _line_col(source: str, offset: int) -> tuple[int, int]:
    """1-based line and column of a character offset into ``source``."""
    line = source.count("\n", 0, offset) + 1
    return line, offset - (source.rfind("\n", 0, offset) + 1) + 1


def toml_key_lines(source: str) -> dict[str, tuple[int, int]]:
    """Map key paths (``arms[0].joints``, ``workcell``) to ``(line, col)``, 1-based.

    A cheap scan of the source, not a parser: it understands table headers,
    arrays of tables, dotted keys and values spanning lines; it only feeds the
    line numbers of messages, so a miss costs a line number, nothing else.
    """
    lines: dict[str, tuple[int, int]] = {}
    arrays: dict[str, int] = {}  # resolved path of an array of tables -> tables seen
    current = ""
    depth = 0  # open brackets of a value that continues on the next line
    in_string = False  # inside a multi-line basic string
    for n, raw in enumerate(source.splitlines(), 1):
        if in_string or depth > 0:
            if in_string:
                if raw.count('"""') % 2 == 1:
                    in_string = False
                continue
            depth += _bracket_balance(raw)
            continue
        header = re.match(r"^\s*(\[\[?)\s*([^\[\]#]+?)\s*\]\]?\s*(#.*)?$", raw)
        if header:
            is_array = header[1] == "[["
            path = _resolve_header(_split_dotted(header[2]), arrays, is_array)
            lines.setdefault(path, (n, 1))
            if is_array:
                arrays[path] = arrays.get(path, 0) + 1
                path = f"{path}[{arrays[path] - 1}]"
                lines[path] = (n, 1)
            current = path
            continue
        key = re.match(r"""^(\s*)((?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*')"""
                       r"""(?:\s*\.\s*(?:[A-Za-z0-9_-]+|"[^"]*"|'[^']*'))*)\s*=(.*)$""", raw)
        if key:
            path = current
            for part in _split_dotted(key[2]):
                path = join_path(path, part)
            lines.setdefault(path, (n, len(key[1]) + 1))
            value = key[3]
            if value.count('"""') % 2 == 1:
                in_string = True
            else:
                depth = max(0, _bracket_balance(value))
    return lines


def _split_dotted(text: str) -> list[str]:
    parts = re.findall(r"""\s*("[^"]*"|'[^']*'|[^.\s]+)\s*(?:\.|$)""", text)
    return [p[1:-1] if p[:1] in "\"'" else p for p in parts]


def _resolve_header(parts: Sequence[str], arrays: Mapping[str, int], is_array: bool) -> str:
    path = ""
    for i, part in enumerate(parts):
        path = join_path(path, part)
        last = i == len(parts) - 1
        if path in arrays and not (last and is_array):
            path = f"{path}[{arrays[path] - 1}]"
    return path


def _bracket_balance(text: str) -> int:
    """Open minus closed brackets of ``text``, ignoring strings and a trailing comment."""
    balance = 0
    quote = ""
    escaped = False
    for ch in text:
        if quote:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            break
        elif ch in "[{":
            balance += 1
        elif ch in "]}":
            balance -= 1
    return balance


def join_path(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _parent_path(path: str) -> str:
    m = re.match(r"^(.*)(\[\d+\]|\.[^.\[\]]+)$", path)
    return m[1] if m else ""


def _toml_type(value: Any) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a float"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, dict):
        return "a table"
    return f"a {type(value).__name__}"


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def fmt_number(x: float) -> str:
    return f"{x:.6g}"


class ConfigChecker:
    """Collect every problem of one TOML config as :class:`Diagnostic` rows.

    Each row reads ``FILE[:LINE:COL]: key.path: message``. The typed getters
    return ``None`` (after recording the problem) when a value is missing or
    wrong, so a loader can keep checking and report everything at once.
    """

    def __init__(self, file: str, source: str) -> None:
        self.file = file
        self.diagnostics: list[Diagnostic] = []
        self._lines = toml_key_lines(source)

    # ------------------------------------------------------------------ reporting
    def error(self, path: str, message: str) -> None:
        line, col = self.locate(path)
        text = f"{path}: {message}" if path else message
        self.diagnostics.append(Diagnostic(self.file, line, col, text))

    def locate(self, path: str) -> tuple[int, int]:
        """The line of ``path``, or of its nearest enclosing key; ``(0, 0)`` if unknown."""
        while path:
            if path in self._lines:
                return self._lines[path]
            path = _parent_path(path)
        return (0, 0)

    def raise_if_errors(self) -> None:
        if self.diagnostics:
            raise EmbodimentError("", self.diagnostics)

    # ------------------------------------------------------------------ structure
    def unknown_keys(self, table: Mapping[str, Any], path: str, known: Sequence[str]) -> None:
        for key in table:
            if key not in known:
                hint = did_you_mean(key, known)
                if not hint:
                    hint = "; known keys: " + ", ".join(known)
                self.error(join_path(path, key), f"unknown key{hint}")

    def _get(self, table: Mapping[str, Any], key: str, path: str, default: Any) -> Any:
        if key in table:
            return table[key]
        if default is MISSING:
            self.error(join_path(path, key), "required key is missing")
        return MISSING

    def table(self, parent: Mapping[str, Any], key: str, path: str,
              required: bool = False) -> dict[str, Any] | None:
        """A sub-table; ``{}`` when optional and absent, ``None`` when wrong."""
        value = self._get(parent, key, path, MISSING if required else {})
        if value is MISSING:
            return None if required else {}
        if not isinstance(value, dict):
            self.error(join_path(path, key), f"expected a table, got {_toml_type(value)}")
            return None
        return value

    def tables(self, parent: Mapping[str, Any], key: str, path: str,
               required: bool = False) -> list[tuple[str, dict[str, Any]]]:
        """An array of tables as ``(key path, table)`` pairs; wrong entries are reported."""
        value = self._get(parent, key, path, MISSING if required else [])
        if value is MISSING:
            return []
        kp = join_path(path, key)
        if not isinstance(value, list):
            self.error(kp, f"expected an array of tables ([[{key}]]), got {_toml_type(value)}")
            return []
        out = []
        for i, item in enumerate(value):
            if isinstance(item, dict):
                out.append((f"{kp}[{i}]", item))
            else:
                self.error(f"{kp}[{i}]", f"expected a table, got {_toml_type(item)}")
        if required and not value:
            self.error(kp, "needs at least one entry")
        return out

    # ------------------------------------------------------------------ scalars
    def string(self, table: Mapping[str, Any], key: str, path: str,
               default: Any = MISSING, nonempty: bool = True) -> str | None:
        value = self._get(table, key, path, default)
        if value is MISSING:
            return None if default is MISSING else default
        if not isinstance(value, str):
            self.error(join_path(path, key), f"expected a string, got {_toml_type(value)} "
                                         f"({_show(value)})")
            return None
        if nonempty and not value.strip():
            self.error(join_path(path, key), "must not be empty")
            return None
        return value

    def boolean(self, table: Mapping[str, Any], key: str, path: str,
                default: Any = MISSING) -> bool | None:
        value = self._get(table, key, path, default)
        if value is MISSING:
            return None if default is MISSING else default
        if not isinstance(value, bool):
            self.error(join_path(path, key), f"expected a boolean (true or false), got "
                                         f"{_toml_type(value)} ({_show(value)})")
            return None
        return value

    def integer(self, table: Mapping[str, Any], key: str, path: str, default: Any = MISSING,
                *, ge: int | None = None) -> int | None:
        value = self._get(table, key, path, default)
        if value is MISSING:
            return None if default is MISSING else default
        if isinstance(value, bool) or not isinstance(value, int):
            self.error(join_path(path, key), f"expected an integer, got {_toml_type(value)} "
                                         f"({_show(value)})")
            return None
        if ge is not None and value < ge:
            self.error(join_path(path, key), f"must be >= {ge}, got {value}")
            return None
        return value

    def number(self, table: Mapping[str, Any], key: str, path: str, default: Any = MISSING,
               *, unit: str = "", gt: float | None = None,
               ge: float | None = None) -> float | None:
        """A finite float (TOML integers are accepted); ``gt``/``ge`` are lower bounds."""
        value = self._get(table, key, path, default)
        if value is MISSING:
            return None if default is MISSING else float(default)
        return self._number_value(value, join_path(path, key), unit, gt, ge)

    def _number_value(self, value: Any, path: str, unit: str, gt: float | None,
                      ge: float | None) -> float | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.error(path, f"expected a number, got {_toml_type(value)} ({_show(value)})")
            return None
        u = f" {unit}" if unit else ""
        try:
            x = float(value)
        except OverflowError:  # a TOML integer beyond a float's range (about 1.8e308)
            # (tomllib reads at most 4300 digits, so str() of it cannot fail)
            self.error(path, f"must be a number a float can hold (magnitude below 1.8e308), "
                             f"got an integer of {len(str(abs(value)))} digits")
            return None
        if not math.isfinite(x):
            self.error(path, f"must be finite, got {x}")
            return None
        if gt is not None and not x > gt:
            self.error(path, f"must be > {fmt_number(gt)}{u}, got {fmt_number(x)}{u}")
            return None
        if ge is not None and not x >= ge:
            self.error(path, f"must be >= {fmt_number(ge)}{u}, got {fmt_number(x)}{u}")
            return None
        return x

    # ------------------------------------------------------------------ arrays
    def numbers(self, table: Mapping[str, Any], key: str, path: str, default: Any = MISSING,
                *, length: int | None = None, what: str = "", unit: str = "",
                gt: float | None = None, ge: float | None = None) -> tuple[float, ...] | None:
        """An array of finite floats, of ``length`` if given (``what`` says why)."""
        value = self._get(table, key, path, default)
        if value is MISSING:
            return None if default is MISSING or default is None else tuple(
                float(x) for x in default)
        kp = join_path(path, key)
        n = f"{length} " if length is not None else ""
        if not isinstance(value, list):
            self.error(kp, f"expected an array of {n}numbers, got {_toml_type(value)} "
                           f"({_show(value)})")
            return None
        if length is not None and len(value) != length:
            why = f" ({what})" if what else ""
            self.error(kp, f"expected {length} values{why}, got {len(value)}")
            return None
        out = [self._number_value(v, f"{kp}[{i}]", unit, gt, ge) for i, v in enumerate(value)]
        if any(x is None for x in out):
            return None
        return tuple(x for x in out if x is not None)

    def strings(self, table: Mapping[str, Any], key: str, path: str, default: Any = MISSING,
                *, nonempty: bool = True) -> tuple[str, ...] | None:
        """An array of distinct non-empty strings (at least one if ``nonempty``)."""
        value = self._get(table, key, path, default)
        if value is MISSING:
            return None if default is MISSING or default is None else tuple(default)
        kp = join_path(path, key)
        if not isinstance(value, list):
            self.error(kp, f"expected an array of strings, got {_toml_type(value)} "
                           f"({_show(value)})")
            return None
        if nonempty and not value:
            self.error(kp, "needs at least one entry")
            return None
        ok = True
        seen: set[str] = set()
        for i, v in enumerate(value):
            if not isinstance(v, str):
                self.error(f"{kp}[{i}]", f"expected a string, got {_toml_type(v)} ({_show(v)})")
                ok = False
            elif not v.strip():
                self.error(f"{kp}[{i}]", "must not be empty")
                ok = False
            elif v in seen:
                self.error(f"{kp}[{i}]", f"'{v}' is listed twice")
                ok = False
            else:
                seen.add(v)
        return tuple(value) if ok else None

    def unique_name(self, name: str | None, path: str, seen: dict[str, str], what: str) -> None:
        """Record ``name`` in ``seen`` (name -> path); report a second use."""
        if name is None:
            return
        if name in seen:
            self.error(join_path(path, "name"),
                       f"{what} '{name}' is already declared at {seen[name]}")
        else:
            seen[name] = path
