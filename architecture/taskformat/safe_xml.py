"""Safe parsing of task files: no DTDs, no entities, no network, size and depth limits.

A task file is untrusted input. Before lxml sees a byte, :func:`parse_safe`

1. refuses files larger than :data:`MAX_BYTES`;
2. decodes them as strict UTF-8 (the only encoding task files may use) and
   refuses characters XML forbids (NUL among them, which also rules out
   UTF-16/UCS-4 auto-detection by the parser);
3. refuses any ``<!DOCTYPE`` or ``<!ENTITY`` anywhere in the text, so no
   entity can ever be declared, let alone expanded (billion laughs, external
   entities, parameter entities);
4. scans the tags to refuse nesting deeper than :data:`MAX_DEPTH`, and to
   record the line and column of every start tag (lxml only knows lines).

Only then is the text parsed, with an explicitly configured parser
(LIBRARY-NOTES, lxml): ``resolve_entities=False, no_network=True,
load_dtd=False, dtd_validation=False, huge_tree=False`` and the encoding forced
to UTF-8. XInclude is never processed (``<include>`` is the format's own
element, resolved by the loader).
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass, field
from typing import Any

from lxml import etree

from forethought.architecture.interfaces.errors import Diagnostic, TaskFormatError
from forethought.architecture.taskformat.model import Location

MAX_BYTES = 1 << 20  # 1 MiB: the shipped tasks are a few kB
MAX_DEPTH = 32  # element nesting; conditions and composites nest a few levels at most

_UTF8_BOM = b"\xef\xbb\xbf"
# Characters XML 1.0 forbids (section 2.2), NUL first among them.
_FORBIDDEN_CHAR_RE = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")
_DECLARED_ENCODING_RE = re.compile(r"""\A\s*<\?xml[^>]*?encoding\s*=\s*["']([^"']*)["']""")
_DTD_RE = re.compile(r"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)
# The rest of a start tag after '<': quoted values may contain '>'. Possessive, so linear.
_TAG_REST_RE = re.compile(r"""(?:[^>"']++|"[^"]*+"|'[^']*+')*+>""")


def make_parser() -> Any:
    """The one lxml parser configuration used for task files and the schema."""
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        encoding="utf-8",
        remove_comments=False,
        remove_pis=False,
    )


@dataclass(frozen=True)
class Report:
    """A diagnostic on its way out, and how it relates to the XSD's reports.

    * ``schema``: reported by the XSD.
    * ``covered``: a mistake the XSD catches too; dropped when the XSD reported
      at the same element, kept when it did not (libxml2 skips the rest of an
      element's content after an unexpected child), so no mistake goes unreported.
    * ``content``: about an element's children (misplaced, repeated, missing).
      The structure pass's content reports name the allowed children and
      replace the XSD's content reports at the same element.
    """

    loc: Location
    message: str
    covered: bool = False
    schema: bool = False
    content: bool = False

    def diagnostic(self) -> Diagnostic:
        return Diagnostic(self.loc.file, self.loc.line, self.loc.col, self.message)


@dataclass
class Reporter:
    """Collects every problem found in one load (all files of an include tree)."""

    reports: list[Report] = field(default_factory=list)

    def add(self, loc: Location, message: str, covered: bool = False, schema: bool = False,
            content: bool = False) -> None:
        self.reports.append(Report(loc, message, covered, schema, content))

    def diagnostics(self, main_file: str) -> list[Diagnostic]:
        """Every mistake once, in file order (the main file first)."""
        ours = {r.loc for r in self.reports if r.content and not r.schema}
        kept = [r for r in self.reports if not (r.schema and r.content and r.loc in ours)]
        at_schema = {r.loc for r in kept if r.schema}
        unique = {r.diagnostic() for r in kept if not (r.covered and r.loc in at_schema)}
        return sorted(unique, key=lambda d: (d.file != main_file, d.file, d.line, d.col,
                                             d.message))

    def __bool__(self) -> bool:
        return bool(self.reports)


@dataclass
class SafeDocument:
    """A parsed task file with the position of every element's start tag."""

    filename: str
    text: str
    root: Any  # lxml.etree._Element
    positions: dict[Any, tuple[int, int]]

    def loc(self, element: Any) -> Location:
        """``FILE:LINE:COL`` of ``element``'s start tag (1-based; column counts characters)."""
        pos = self.positions.get(element)
        if pos is None:  # not expected; fall back to lxml's line
            line = element.sourceline if isinstance(element.sourceline, int) else 1
            return Location(self.filename, line, 1)
        return Location(self.filename, pos[0], pos[1])


class _Lines:
    """Offset -> (line, column), both 1-based."""

    def __init__(self, text: str) -> None:
        self.starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def at(self, offset: int) -> tuple[int, int]:
        i = bisect.bisect_right(self.starts, offset) - 1
        return i + 1, offset - self.starts[i] + 1


def _fail(filename: str, line: int, col: int, message: str) -> TaskFormatError:
    return TaskFormatError("", [Diagnostic(filename, line, col, message)])


def decode(data: bytes, filename: str) -> str:
    """Strict UTF-8 text of a task file, or :class:`TaskFormatError` saying where it is not."""
    if len(data) > MAX_BYTES:
        raise _fail(
            filename, 1, 1,
            f"file is {len(data)} bytes; task files are limited to {MAX_BYTES} bytes (1 MiB)",
        )
    body = data[len(_UTF8_BOM):] if data.startswith(_UTF8_BOM) else data
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as e:
        prefix = body[: e.start].decode("utf-8", errors="replace")
        line, col = _Lines(prefix).at(len(prefix))
        message = f"byte 0x{body[e.start]:02x} is not valid UTF-8; save the file as UTF-8"
        raise _fail(filename, line, col, message) from None
    bad = _FORBIDDEN_CHAR_RE.search(text)
    if bad:
        line, col = _Lines(text).at(bad.start())
        raise _fail(filename, line, col,
                    f"character U+{ord(bad.group()):04X} is not allowed in XML; remove it")
    declared = _DECLARED_ENCODING_RE.match(text)
    if declared and declared.group(1).strip().lower() not in ("utf-8", "utf8"):
        line, col = _Lines(text).at(declared.start(1))
        raise _fail(filename, line, col,
                    f"encoding '{declared.group(1)[:20]}' is not supported; task files are "
                    "UTF-8 (write encoding=\"UTF-8\" or leave the declaration out)")
    return text


def _scan_start_tags(text: str, filename: str) -> list[int]:
    """Offsets of every start tag ('<' of an element) in document order.

    Refuses a DOCTYPE and nesting deeper than :data:`MAX_DEPTH`. On malformed
    text it stops early and leaves the diagnosis to the XML parser.
    """
    lines = _Lines(text)
    dtd = _DTD_RE.search(text)
    if dtd:
        line, col = lines.at(dtd.start())
        raise _fail(filename, line, col,
                    f"<!{dtd.group(1).upper()} is not allowed: task files may not declare a DTD "
                    "or entities (they are never expanded); remove the declaration")
    starts: list[int] = []
    depth = 0
    i = text.find("<")
    n = len(text)
    while 0 <= i < n:
        if text.startswith("<!--", i):
            j = text.find("-->", i + 4)
            i = -1 if j < 0 else j + 3
        elif text.startswith("<![CDATA[", i):
            j = text.find("]]>", i + 9)
            i = -1 if j < 0 else j + 3
        elif text.startswith("<?", i):
            j = text.find("?>", i + 2)
            i = -1 if j < 0 else j + 2
        elif text.startswith("</", i):
            depth -= 1
            j = text.find(">", i + 2)
            i = -1 if j < 0 else j + 1
        elif text.startswith("<!", i):
            j = text.find(">", i + 2)
            i = -1 if j < 0 else j + 1
        else:
            m = _TAG_REST_RE.match(text, i + 1)
            if m is None:
                break
            starts.append(i)
            if text[m.end() - 2] != "/":
                depth += 1
                if depth > MAX_DEPTH:
                    line, col = lines.at(i)
                    raise _fail(filename, line, col,
                                f"elements nest deeper than {MAX_DEPTH} levels; flatten the "
                                "task (split deep conditions or composites)")
            i = m.end()
        if i >= 0:
            i = text.find("<", i)
    return starts


def parse_safe(data: bytes, filename: str) -> SafeDocument:
    """Parse untrusted bytes into a :class:`SafeDocument` or raise :class:`TaskFormatError`."""
    text = decode(data, filename)
    starts = _scan_start_tags(text, filename)
    parser = make_parser()
    try:
        root = etree.fromstring(text.encode("utf-8"), parser)
    except (etree.LxmlError, ValueError) as e:
        diags = []
        for entry in getattr(parser, "error_log", ()):
            if entry.level >= etree.ErrorLevels.ERROR:
                diags.append(Diagnostic(filename, max(entry.line, 1), max(entry.column, 1),
                                        f"not well-formed XML: {entry.message}"))
        if not diags:
            diags.append(Diagnostic(filename, 1, 1, f"not well-formed XML: {e}"))
        raise TaskFormatError("", sorted(set(diags))) from None
    if root is None:
        raise _fail(filename, 1, 1, "the file contains no XML element")
    docinfo = root.getroottree().docinfo
    if docinfo.doctype or docinfo.internalDTD is not None or docinfo.externalDTD is not None:
        raise _fail(filename, 1, 1, "a DTD is not allowed in task files; remove the DOCTYPE")
    elements = [el for el in root.iter() if isinstance(el.tag, str)]
    positions: dict[Any, tuple[int, int]] = {}
    if len(elements) == len(starts):
        lines = _Lines(text)
        positions = {el: lines.at(off) for el, off in zip(elements, starts, strict=True)}
    return SafeDocument(filename, text, root, positions)
