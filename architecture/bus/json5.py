"""A small, strict reader of JSON5 documents (https://spec.json5.org), for config files.

zenoh's own config files are JSON5 (comments, unquoted keys, trailing commas,
single-quoted strings, hex numbers): ``--bus-config FILE`` reads the same
language, so a fragment copied from zenoh's DEFAULT_CONFIG.json5 works. The
reader is ours rather than zenoh's because Forethought must know which keys the
file sets (the file is merged over safe defaults, see
:mod:`architecture.bus.config`) and where each one is, to locate every error as
``FILE:LINE:COL``. Plain JSON is JSON5, so ``.json`` files read the same way.

Stricter than the spec where a config file gains from it: a key given twice in
one object is an error (JSON5 would keep the last silently), and nesting depth
and number length are bounded.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any

from forethought.architecture.interfaces.errors import Diagnostic, InputError

MAX_DEPTH = 64  # nested objects/arrays; a config needs a handful
MAX_NUMBER_CHARS = 64  # characters of one number literal (no 5,000-digit integers)

_ESCAPES = {"b": "\b", "f": "\f", "n": "\n", "r": "\r", "t": "\t", "v": "\v", "0": "\0"}
_LINE_ENDS = "\n\r\u2028\u2029"
_LITERALS: dict[str, Any] = {"true": True, "false": False, "null": None,
                             "Infinity": math.inf, "NaN": math.nan}

Path = tuple[str | int, ...]


@dataclass
class Document:
    """A parsed document: its ``value`` and where each key path starts.

    ``where[("transport", "auth")]`` is the 1-based ``(line, col)`` of the key
    ``auth`` inside ``transport``; list items are indexed by position.
    """

    value: Any
    source: str
    where: dict[Path, tuple[int, int]] = field(default_factory=dict)

    def locate(self, path: Path, message: str) -> Diagnostic:
        """A Diagnostic for ``message`` at ``path`` (or its nearest located ancestor)."""
        for n in range(len(path), -1, -1):
            if path[:n] in self.where:
                line, col = self.where[path[:n]]
                return Diagnostic(self.source, line, col, message)
        return Diagnostic(self.source, 0, 0, message)


def loads(text: str, source: str = "<string>") -> Document:
    """Parse one JSON5 document.

    Parameters
    ----------
    text : str
        The document.
    source : str
        Name used in error locations (the file path).

    Returns
    -------
    Document
        The value (dicts, lists, str, int, float, bool, None) and key positions.

    Raises
    ------
    InputError
        One Diagnostic ``source:LINE:COL: message`` at the first syntax error
        or duplicate key.
    """
    return _Reader(text, source).document()


class _Reader:
    def __init__(self, text: str, source: str) -> None:
        self.text = text
        self.source = source
        self.pos = 0
        self.doc = Document(None, source)
        # Offsets where lines start; \r\n, \r, \u2028 and \u2029 end lines too.
        self._starts = [0]
        i = 0
        while i < len(text):
            c = text[i]
            if c in _LINE_ENDS:
                if c == "\r" and text[i + 1:i + 2] == "\n":
                    i += 1
                self._starts.append(i + 1)
            i += 1

    # ----------------------------------------------------------------- errors

    def where(self, pos: int) -> tuple[int, int]:
        line = bisect.bisect_right(self._starts, pos)
        return line, pos - self._starts[line - 1] + 1

    def fail(self, message: str, pos: int | None = None) -> InputError:
        line, col = self.where(self.pos if pos is None else pos)
        return InputError("", [Diagnostic(self.source, line, col, message)])

    def found(self) -> str:
        if self.pos >= len(self.text):
            return "the end of the file"
        return repr(self.text[self.pos])

    # ----------------------------------------------------------------- lexing

    def skip(self) -> None:
        """Skip whitespace and comments."""
        text = self.text
        while self.pos < len(text):
            c = text[self.pos]
            if c.isspace() or c == "\ufeff":
                self.pos += 1
            elif text.startswith("//", self.pos):
                while self.pos < len(text) and text[self.pos] not in _LINE_ENDS:
                    self.pos += 1
            elif text.startswith("/*", self.pos):
                end = text.find("*/", self.pos + 2)
                if end < 0:
                    raise self.fail("comment '/*' is never closed with '*/'")
                self.pos = end + 2
            else:
                return

    def document(self) -> Document:
        self.skip()
        self.doc.value = self.value((), 0)
        self.skip()
        if self.pos < len(self.text):
            raise self.fail(f"expected the end of the document, found {self.found()}")
        return self.doc

    def value(self, path: Path, depth: int) -> Any:
        if depth > MAX_DEPTH:
            raise self.fail(f"nested deeper than {MAX_DEPTH} levels")
        if self.pos >= len(self.text):
            raise self.fail("expected a value, found the end of the file")
        c = self.text[self.pos]
        if c == "{":
            return self.object(path, depth)
        if c == "[":
            return self.array(path, depth)
        if c in "\"'":
            return self.string()
        if c in "+-.0123456789" or self.text.startswith(("Infinity", "NaN"), self.pos):
            return self.number()
        word = self.identifier()
        if word in ("true", "false", "null"):
            return _LITERALS[word]
        self.pos -= len(word)
        raise self.fail(f"expected a value (object, array, string, number, true, false or "
                        f"null), found {repr(word) if word else self.found()}")

    def identifier(self) -> str:
        start = self.pos
        text = self.text
        if self.pos < len(text) and (text[self.pos].isalpha() or text[self.pos] in "_$"):
            self.pos += 1
            while self.pos < len(text) and (text[self.pos].isalnum() or text[self.pos] in "_$"):
                self.pos += 1
        return text[start:self.pos]

    def object(self, path: Path, depth: int) -> dict[str, Any]:
        self.pos += 1  # '{'
        out: dict[str, Any] = {}
        while True:
            self.skip()
            if self.text.startswith("}", self.pos):
                self.pos += 1
                return out
            key_pos = self.pos
            if self.text.startswith(("'", '"'), self.pos):
                key = self.string()
            else:
                key = self.identifier()
                if not key:
                    raise self.fail(f"expected a key (a name or a quoted string) or '}}', "
                                    f"found {self.found()}")
            if key in out:
                line, col = self.doc.where[(*path, key)]
                raise self.fail(f"key {key!r} given twice (first at line {line}, column "
                                f"{col})", key_pos)
            self.doc.where[(*path, key)] = self.where(key_pos)
            self.skip()
            if not self.text.startswith(":", self.pos):
                raise self.fail(f"expected ':' after the key {key!r}, found {self.found()}")
            self.pos += 1
            self.skip()
            out[key] = self.value((*path, key), depth + 1)
            self.skip()
            if self.text.startswith(",", self.pos):
                self.pos += 1
            elif not self.text.startswith("}", self.pos):
                raise self.fail(f"expected ',' or '}}' after the value of {key!r}, "
                                f"found {self.found()}")

    def array(self, path: Path, depth: int) -> list[Any]:
        self.pos += 1  # '['
        out: list[Any] = []
        while True:
            self.skip()
            if self.text.startswith("]", self.pos):
                self.pos += 1
                return out
            self.doc.where[(*path, len(out))] = self.where(self.pos)
            out.append(self.value((*path, len(out)), depth + 1))
            self.skip()
            if self.text.startswith(",", self.pos):
                self.pos += 1
            elif not self.text.startswith("]", self.pos):
                raise self.fail(f"expected ',' or ']' after an array item, found {self.found()}")

    def string(self) -> str:
        quote = self.text[self.pos]
        start = self.pos
        self.pos += 1
        parts: list[str] = []
        text = self.text
        while True:
            if self.pos >= len(text):
                raise self.fail("string is never closed", start)
            c = text[self.pos]
            if c == quote:
                self.pos += 1
                return "".join(parts)
            if c in "\n\r":  # \u2028 and \u2029 are allowed inside JSON5 strings
                raise self.fail("line break inside a string (end the line with '\\' to "
                                "continue it)", self.pos)
            if c != "\\":
                parts.append(c)
                self.pos += 1
                continue
            self.pos += 1
            if self.pos >= len(text):
                raise self.fail("string is never closed", start)
            e = text[self.pos]
            self.pos += 1
            if e in _LINE_ENDS:  # line continuation: the escaped line end is dropped
                if e == "\r" and text.startswith("\n", self.pos):
                    self.pos += 1
            elif e == "0" and self.pos < len(text) and text[self.pos].isdigit():
                raise self.fail("octal escapes are not allowed in JSON5", self.pos - 2)
            elif e in _ESCAPES:
                parts.append(_ESCAPES[e])
            elif e in "xu":
                n = 2 if e == "x" else 4
                digits = text[self.pos:self.pos + n]
                if len(digits) < n or any(d not in "0123456789abcdefABCDEF" for d in digits):
                    raise self.fail(f"'\\{e}' must be followed by {n} hex digits", self.pos - 2)
                parts.append(chr(int(digits, 16)))
                self.pos += n
            elif e in "123456789":
                raise self.fail(f"'\\{e}' is not a valid escape", self.pos - 2)
            else:
                parts.append(e)  # \' \" \\ \/ and any other character stand for themselves

    def number(self) -> int | float:
        start = self.pos
        text = self.text
        sign = 1
        if text[self.pos] in "+-":
            sign = -1 if text[self.pos] == "-" else 1
            self.pos += 1
        for word in ("Infinity", "NaN"):
            if text.startswith(word, self.pos):
                self.pos += len(word)
                return sign * float(_LITERALS[word])
        end = self.pos
        while end < len(text) and (text[end].isalnum() or text[end] in ".+-"):
            # Exponent signs only right after e/E; elsewhere a sign ends the literal.
            if text[end] in "+-" and text[end - 1] not in "eE":
                break
            end += 1
        literal = text[self.pos:end]
        if end - start > MAX_NUMBER_CHARS:
            raise self.fail(f"number literal longer than {MAX_NUMBER_CHARS} characters", start)
        self.pos = end
        bad = self.fail(f"{text[start:end]!r} is not a number", start)
        if literal[:2] in ("0x", "0X"):
            try:
                return sign * int(literal[2:], 16)
            except ValueError:
                raise bad from None
        digits = literal.split("e")[0].split("E")[0].split(".")[0]
        if (len(digits) > 1 and digits[0] == "0") or literal in ("", "."):
            raise bad  # leading zeros are not JSON5 (they would read as octal in JS)
        try:
            if any(c in literal for c in ".eE"):
                return sign * float(literal)
            return sign * int(literal)
        except ValueError:
            raise bad from None
