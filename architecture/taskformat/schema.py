"""XSD validation of task files, with located and readable messages.

libxml2 reports schema errors with a line (the *end* of the start tag) and no
column, so each error is mapped back through its element path to the start
tag's own line and column (:meth:`SafeDocument.loc`). Messages are rewritten
from libxml2's wording into the task format's (``<object> attribute 'size':
...``), with the regular expressions of the schema replaced by a description
of what is expected and a "did you mean" for misspelled names.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from typing import Any

from lxml import etree

from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.taskformat.model import Location
from forethought.architecture.taskformat.safe_xml import Reporter, SafeDocument, make_parser
from forethought.architecture.taskformat.values import short

XS = "{http://www.w3.org/2001/XMLSchema}"

# What each simple type of task.xsd accepts, in words.
TYPE_WORDS = {
    "Name": "a name: a letter or '_' followed by letters, digits, '_' or '-'",
    "Number": "a finite decimal number such as 0.05",
    "PositiveNumber": "a number greater than 0, such as 0.05",
    "NonNegativeNumber": "a number of at least 0, such as 0.8",
    "Vec3": "three numbers separated by spaces, such as \"0.1 0 0.025\"",
    "Vec2": "two numbers separated by spaces, such as \"0.08 0.08\"",
    "Rgba": "four numbers \"r g b a\" in [0, 1], such as \"0.8 0.2 0.2 1\"",
    "Size": "1 to 3 numbers in m: box \"x y z\", cylinder \"radius height\", sphere \"radius\"",
    "Shape": "box, cylinder or sphere",
    "FinalOutcome": "success or failure",
}

_ELEMENT_ATTR_RE = re.compile(r"^Element '([^']*)', attribute '([^']*)': (.*)$", re.DOTALL)
_ELEMENT_RE = re.compile(r"^Element '([^']*)': (.*)$", re.DOTALL)
_VALUE_RE = re.compile(r"The value '(.*?)' |^'(.*?)' is not a valid value", re.DOTALL)
_NOT_ALLOWED_RE = re.compile(r"The attribute '([^']*)' is not allowed")
_VALUE_ERRORS = ("PATTERN", "DATATYPE", "ENUMERATION", "MINEXCLUSIVE", "MININCLUSIVE",
                 "MAXEXCLUSIVE", "MAXINCLUSIVE", "LENGTH")


@dataclass(frozen=True)
class Schema:
    """The compiled XSD and what the messages need to know of it."""

    xsd: Any  # lxml.etree.XMLSchema
    attributes: dict[str, dict[str, str]]  # element tag -> attribute -> simple type name
    elements: tuple[str, ...]  # every element name the schema declares


@functools.lru_cache(maxsize=1)
def load_schema() -> Schema:
    """The shipped ``statemachines/task.xsd``, parsed with the safe parser, compiled once."""
    from forethought.statemachines import schema_path

    tree = etree.parse(str(schema_path()), make_parser())
    xsd = etree.XMLSchema(tree)
    types: dict[str, dict[str, str]] = {}
    for ct in tree.iter(f"{XS}complexType"):
        if ct.get("name"):
            types[ct.get("name")] = {
                a.get("name"): a.get("type", "xs:string") for a in ct.iter(f"{XS}attribute")
            }
    attributes: dict[str, dict[str, str]] = {}
    elements: list[str] = []
    for el in tree.iter(f"{XS}element"):
        tag = el.get("name")
        if not tag:
            continue
        if tag not in elements:
            elements.append(tag)
        attributes.setdefault(tag, {}).update(types.get(el.get("type", ""), {}))
    return Schema(xsd, attributes, tuple(elements))


def validate(doc: SafeDocument, reporter: Reporter) -> int:
    """Validate ``doc`` against the schema; report every error; return how many."""
    schema = load_schema()
    tree = doc.root.getroottree()
    if schema.xsd.validate(tree):
        return 0
    by_path = {tree.getpath(el): el for el in doc.positions} if doc.positions else {}
    count = 0
    for entry in schema.xsd.error_log:
        element = by_path.get(entry.path)
        if element is not None:
            loc = doc.loc(element)
        else:
            loc = Location(doc.filename, max(entry.line, 1), max(entry.column, 1))
        content = ("ELEMENT_CONTENT" in entry.type_name
                   or "Element content is not allowed" in entry.message)
        reporter.add(loc, rewrite(entry.message, entry.type_name, schema), schema=True,
                     content=content)
        count += 1
    return count


def rewrite(message: str, type_name: str, schema: Schema) -> str:
    """libxml2's schema message in the task format's words, with a hint where one helps."""
    message = message.strip()
    m = _ELEMENT_ATTR_RE.match(message)
    if m:
        tag, attr, rest = m.groups()
        head = f"<{tag}> attribute '{attr}'"
        allowed = schema.attributes.get(tag, {})
        if any(k in type_name for k in _VALUE_ERRORS):
            v = _VALUE_RE.search(rest)
            value = next((g for g in v.groups() if g is not None), "") if v else ""
            words = TYPE_WORDS.get(allowed.get(attr, ""), "")
            if words:
                return f"{head}: '{short(value)}' is not valid; expected {words}"
            return f"{head}: {rest}"
        if _NOT_ALLOWED_RE.search(rest):
            known = sorted(allowed)
            return (f"<{tag}> has no attribute '{attr}'{did_you_mean(attr, known)}; its "
                    f"attributes are: {', '.join(known) or 'none'}")
        return f"{head}: {rest}"
    m = _ELEMENT_RE.match(message)
    if m:
        tag, rest = m.groups()
        if "Character content" in rest:
            where = " (or put it in <description>)" if tag in _SINGLE else ""
            return f"text is not allowed inside <{tag}>; remove it{where}"
        if "is required but missing" in rest:
            hint = ' (write format="1")' if "'format'" in rest else ""
            return f"<{tag}>: {rest}{hint}"
        if "This element is not expected" in rest:
            expected = re.search(r"Expected is (?:one of )?\( ([^)]*) \)", rest)
            names = [n.strip() for n in expected.group(1).split(",")] if expected else []
            where = f"; expected here: {', '.join(names)}" if names else ""
            if tag in schema.elements:
                return (f"<{tag}> is not allowed at this place (misplaced, or more often than "
                        f"allowed){where}")
            return (f"<{short(tag)}> is not an element of the task format"
                    f"{did_you_mean(tag, names or schema.elements)}{where}")
        return f"<{tag}>: {rest}"
    return message


# --------------------------------------------------------------------------- structure

_CONDITIONS = ("all", "any", "not", "holding", "at", "lifted", "contact", "gripper_closed")
_MACHINE = ("state", "composite", "final", "include")
# Allowed children per element, mirroring task.xsd. libxml2 stops checking an
# element's content at its first unexpected child; this pass does not, so every
# misplaced element is reported, with the children allowed there (its reports
# replace the XSD's content reports at the same element).
CHILDREN: dict[str, tuple[str, ...]] = {
    "task": ("description", "hands", "scene", "states", "success", "failure"),
    "hands": ("hand",),
    "scene": ("object", "marker"),
    "states": _MACHINE,
    "state": ("description", "param", "on"),
    "composite": ("description", *_MACHINE, "on"),
    "include": ("on",),
    "success": _CONDITIONS,
    "failure": _CONDITIONS,
    "not": _CONDITIONS,
    "all": _CONDITIONS,
    "any": _CONDITIONS,
}
_SINGLE = {"task": ("description", "hands", "scene", "states", "success", "failure"),
           "state": ("description",), "composite": ("description",)}
_REQUIRED = {"task": ("hands", "states"), "hands": ("hand",)}
_HOW = {"hands": 'add <hands><hand role="primary"/></hands>',
        "states": 'add <states initial="..."> holding the states and final states',
        "hand": 'add <hand role="primary"/>'}
_ONE_CONDITION = ("success", "failure", "not")


def check_structure(doc: SafeDocument, reporter: Reporter) -> None:
    """Report misplaced, repeated or missing elements, unknown attributes and stray text."""
    attributes = load_schema().attributes
    misplaced: set[Any] = set()  # reported once; their attributes and content are not checked
    for el in doc.positions or ():
        parent = el.getparent()
        if parent is not None and parent in misplaced:
            misplaced.add(el)
            continue
        if el in misplaced:
            continue
        tag = el.tag
        loc = doc.loc(el)
        known = attributes.get(tag)
        if known is not None:
            for attr in el.attrib:
                if attr not in known:
                    reporter.add(loc, f"<{tag}> has no attribute '{short(str(attr))}'"
                                 f"{did_you_mean(str(attr), known)}; its attributes are: "
                                 f"{', '.join(sorted(known)) or 'none'}", covered=True)
        if tag != "description" and ((el.text or "").strip()
                                     or any((c.tail or "").strip() for c in el)):
            where = " (or put it in <description>)" if tag in _SINGLE else ""
            reporter.add(loc, f"text is not allowed inside <{tag}>; remove it{where}",
                         covered=True)
        children = [c for c in el if isinstance(c.tag, str)]
        misplaced.update(_check_children(doc, el, children, reporter, attributes))


def _check_children(doc: SafeDocument, el: Any, children: list[Any], reporter: Reporter,
                    attributes: dict[str, dict[str, str]]) -> list[Any]:
    """Report problems with ``el``'s children; return the misplaced ones."""
    tag = el.tag
    allowed = CHILDREN.get(tag, ())
    if not allowed and tag in attributes and children:
        names = ", ".join(dict.fromkeys(f"<{short(str(c.tag))}>" for c in children))
        reporter.add(doc.loc(el), f"<{tag}> takes no child elements; remove {names}",
                     content=True)
        return children
    seen: dict[str, Any] = {}
    misplaced = []
    for c in children:
        ctag = c.tag
        if ctag not in allowed:
            misplaced.append(c)
            expected = f"; allowed in <{tag}>: {', '.join(allowed)}" if allowed else ""
            reporter.add(doc.loc(c), f"<{short(str(ctag))}> is not allowed here"
                         f"{did_you_mean(str(ctag), allowed)}{expected}", content=True)
        elif ctag in _SINGLE.get(tag, ()) and ctag in seen:
            reporter.add(doc.loc(c), f"<{ctag}> appears twice in <{tag}> (first at line "
                         f"{doc.loc(seen[ctag]).line}); keep one", content=True)
        seen.setdefault(ctag, c)
    for need in _REQUIRED.get(tag, ()):
        if need not in seen:
            reporter.add(doc.loc(el), f"<{tag}> needs a <{need}> element; {_HOW[need]}",
                         content=True)
    conditions = [c for c in children if c.tag in _CONDITIONS]
    # "Needs" only when nothing is there: misplaced children are reported already.
    if tag in _ONE_CONDITION:
        if not children:
            reporter.add(doc.loc(el), f"<{tag}> needs one condition", content=True)
        for extra in conditions[1:]:
            reporter.add(doc.loc(extra), f"<{tag}> takes exactly one condition; combine "
                         "several with <all> or <any>", content=True)
    if tag in ("all", "any") and not children:
        reporter.add(doc.loc(el), f"<{tag}> needs at least one condition", content=True)
    if tag in ("composite", "states") and not any(c.tag in _MACHINE or c.tag not in allowed
                                                  for c in children):
        reporter.add(doc.loc(el), f"<{tag}> needs at least one state", content=True)
    return misplaced
