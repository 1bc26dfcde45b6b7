"""XSD validation of task files, with located and readable messages.

libxml2 reports schema errors with a line (the *end* of the start tag) and no
column, so each error is mapped back through its element path to the start
tag's own line and column (:meth:`SafeDocument.loc`). Messages are rewritten
from libxml2's wording into the task format's (``<object> attribute 'size':
...``), with the regular expressions of the schema replaced by a description
of what is expected and a "did you mean" for misspelled names.

libxml2 also stops checking an element's content at its first unexpected
child; :func:`check_structure` does not, so every misplaced, repeated or
missing element is reported. Its rules (which children each element takes,
which at most once, which are required) are read from the XSD itself
(:class:`Structure`), so the schema stays their one source.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Iterator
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
    "PositiveInteger": "an integer of at least 1, such as 3",
    "HandArm": "any (the compiler picks the arm that reaches)",
}

_ELEMENT_ATTR_RE = re.compile(r"^Element '([^']*)', attribute '([^']*)': (.*)$", re.DOTALL)
_ELEMENT_RE = re.compile(r"^Element '([^']*)': (.*)$", re.DOTALL)
_VALUE_RE = re.compile(r"The value '(.*?)' |^'(.*?)' is not a valid value", re.DOTALL)
_NOT_ALLOWED_RE = re.compile(r"The attribute '([^']*)' is not allowed")
_VALUE_ERRORS = ("PATTERN", "DATATYPE", "ENUMERATION", "MINEXCLUSIVE", "MININCLUSIVE",
                 "MAXEXCLUSIVE", "MAXINCLUSIVE", "LENGTH")


@dataclass(frozen=True)
class Structure:
    """The content rules of the XSD, per element tag, as :func:`check_structure` applies them.

    A tag declared with several types (``<composite>`` inside ``<states>`` and
    as the root of an included file) takes the children of either, in the
    order the schema first lists them; a child is single or required only
    where every one of its types says so.
    """

    children: dict[str, tuple[str, ...]]  # tag -> the child tags it may hold
    single: dict[str, frozenset[str]]  # tag -> children allowed at most once
    required: dict[str, tuple[str, ...]]  # tag -> children it must have
    conditions: tuple[str, ...]  # the members of the schema's ``Condition`` group
    one_condition: frozenset[str]  # tags whose content is exactly one condition


@dataclass(frozen=True)
class Schema:
    """The compiled XSD and what the messages need to know of it."""

    xsd: Any  # lxml.etree.XMLSchema
    attributes: dict[str, dict[str, str]]  # element tag -> attribute -> simple type name
    elements: tuple[str, ...]  # every element name the schema declares
    structure: Structure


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
    return Schema(xsd, attributes, tuple(elements), derive_structure(tree.getroot()))


def allowed_children(tag: str) -> tuple[str, ...]:
    """The child tags the schema allows in ``<tag>`` (none for an unknown tag)."""
    return load_schema().structure.children.get(tag, ())


# --------------------------------------------------------------------------- content rules

@dataclass(frozen=True)
class _Particle:
    """One child element a complex type allows, with what its place in the model implies."""

    tag: str
    single: bool  # at most once: maxOccurs 1 and not inside a repeated or choice group
    required: bool  # minOccurs >= 1 and not inside an optional or choice group


def _occurs(node: Any) -> tuple[bool, bool]:
    """``(may repeat, may be absent)`` from a particle's ``maxOccurs``/``minOccurs``."""
    return node.get("maxOccurs", "1") != "1", node.get("minOccurs", "1") == "0"


def _particles(node: Any, groups: dict[str, Any], repeated: bool = False,
               optional: bool = False) -> Iterator[_Particle]:
    """The child elements of a content model (sequence, all, choice, group), in order."""
    for child in node:
        if child.tag == f"{XS}element":
            rep, opt = _occurs(child)
            yield _Particle(child.get("name") or child.get("ref", ""),
                            not (repeated or rep), not (optional or opt))
        elif child.tag in (f"{XS}sequence", f"{XS}all", f"{XS}choice", f"{XS}group"):
            rep, opt = _occurs(child)
            # A member of a choice is one alternative: never required, never "the one".
            choice = child.tag == f"{XS}choice"
            body = groups[child.get("ref")] if child.get("ref") else child
            yield from _particles(body, groups, repeated or rep or choice,
                                  optional or opt or choice)


def _merge(seen: list[list[_Particle]]) -> tuple[tuple[str, ...], frozenset[str], tuple[str, ...]]:
    """Children, single and required of one tag over every type it is declared with."""
    children = tuple(dict.fromkeys(p.tag for ps in seen for p in ps))

    def everywhere(flag: str) -> list[str]:
        return [t for t in children
                if all(any(p.tag == t and getattr(p, flag) for p in ps) for ps in seen)]

    return children, frozenset(everywhere("single")), tuple(everywhere("required"))


def derive_structure(root: Any) -> Structure:
    """Read :class:`Structure` from the XSD document ``root`` (an ``xs:schema`` element)."""
    types = {ct.get("name"): ct for ct in root.iter(f"{XS}complexType") if ct.get("name")}
    groups = {g.get("name"): g for g in root.iter(f"{XS}group") if g.get("name")}
    per_tag: dict[str, list[list[_Particle]]] = {}
    for el in root.iter(f"{XS}element"):
        tag = el.get("name")
        if not tag:
            continue
        ct = types.get(el.get("type", ""))
        if ct is None:  # an anonymous type, declared inside the element
            ct = el.find(f"{XS}complexType")
        per_tag.setdefault(tag, []).append(list(_particles(ct, groups)) if ct is not None else [])
    children: dict[str, tuple[str, ...]] = {}
    single: dict[str, frozenset[str]] = {}
    required: dict[str, tuple[str, ...]] = {}
    for tag, seen in per_tag.items():
        kids, once, needed = _merge(seen)
        if kids:
            children[tag] = kids
        if once:
            single[tag] = once
        if needed:
            required[tag] = needed
    condition_group = groups.get("Condition")
    conditions = tuple(p.tag for p in _particles(condition_group, groups)) \
        if condition_group is not None else ()
    # Exactly one condition: a content model that is one reference to the group, once.
    one = frozenset(
        el.get("name") for el in root.iter(f"{XS}element")
        if el.get("name") and _is_one_condition(types.get(el.get("type", ""))))
    return Structure(children, single, required, conditions, one)


def _is_one_condition(ct: Any) -> bool:
    if ct is None:
        return False
    model = [c for c in ct if c.tag != f"{XS}attribute" and c.tag != f"{XS}annotation"]
    return (len(model) == 1 and model[0].tag == f"{XS}group"
            and model[0].get("ref") == "Condition" and _occurs(model[0]) == (False, False))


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
            where = " (or put it in <description>)" if _takes_description(tag, schema) else ""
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

# How to add what is missing, by the tag of a required child (wording, not structure).
_HOW = {"hands": 'add <hands><hand role="primary"/></hands>',
        "states": 'add <states initial="..."> holding the states and final states',
        "hand": 'add <hand role="primary"/>'}


def _takes_description(tag: str, schema: Schema) -> bool:
    return "description" in schema.structure.children.get(tag, ())


def check_structure(doc: SafeDocument, reporter: Reporter) -> None:
    """Report misplaced, repeated or missing elements, unknown attributes and stray text."""
    schema = load_schema()
    attributes = schema.attributes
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
            where = " (or put it in <description>)" if _takes_description(tag, schema) else ""
            reporter.add(loc, f"text is not allowed inside <{tag}>; remove it{where}",
                         covered=True)
        children = [c for c in el if isinstance(c.tag, str)]
        misplaced.update(_check_children(doc, el, children, reporter, schema))


def _check_children(doc: SafeDocument, el: Any, children: list[Any], reporter: Reporter,
                    schema: Schema) -> list[Any]:
    """Report problems with ``el``'s children; return the misplaced ones."""
    tag = el.tag
    rules = schema.structure
    allowed = rules.children.get(tag, ())
    if not allowed and tag in schema.attributes and children:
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
        elif ctag in rules.single.get(tag, ()) and ctag in seen:
            reporter.add(doc.loc(c), f"<{ctag}> appears twice in <{tag}> (first at line "
                         f"{doc.loc(seen[ctag]).line}); keep one", content=True)
        seen.setdefault(ctag, c)
    for need in rules.required.get(tag, ()):
        if need not in seen:
            reporter.add(doc.loc(el), f"<{tag}> needs a <{need}> element; {_HOW[need]}",
                         content=True)
    conditions = [c for c in children if c.tag in rules.conditions]
    # "Needs" only when nothing is there: misplaced children are reported already.
    if tag in rules.one_condition:
        if not children:
            reporter.add(doc.loc(el), f"<{tag}> needs one condition", content=True)
        for extra in conditions[1:]:
            reporter.add(doc.loc(extra), f"<{tag}> takes exactly one condition; combine "
                         "several with <all> or <any>", content=True)
    if tag in ("all", "any") and not children:
        reporter.add(doc.loc(el), f"<{tag}> needs at least one condition", content=True)
    # The kinds of state are what <states> holds; an <on> alone is no state.
    kinds = rules.children.get("states", ())
    if tag in ("composite", "states") and not any(c.tag in kinds or c.tag not in allowed
                                                  for c in children):
        reporter.add(doc.loc(el), f"<{tag}> needs at least one state", content=True)
    return misplaced
