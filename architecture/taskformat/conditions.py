"""XML -> :class:`~architecture.interfaces.Condition`: the declarative success/failure tests.

Leaves (attributes, defaults):

* ``<holding object="cube" hand="primary"/>``: the hand holds the object;
  ``<holding object="box" hands="left right"/>``: every one of those hands
  holds it (an object carried by two hands; read as ``<all>`` of one
  ``holding`` per hand);
* ``<at object="cube" target="goal" tolerance="0.03"/>``: the object's
  position is within ``tolerance`` m of the target's (a marker or an object);
* ``<lifted object="cube" height="0.05"/>``: the object's bottom is at least
  ``height`` m above where it started;
* ``<contact object="cube" with="table"/>``: the object touches ``with``,
  which is another object, a hand role, or ``table``;
* ``<gripper_closed hand="primary"/>``.

``hand`` defaults to ``primary``, like the skills' hand parameter.
Combinators: ``<all>`` and ``<any>`` over one or more conditions, ``<not>``
over exactly one. No code and no expressions: a condition is data.
"""

from __future__ import annotations

from typing import Any

from forethought.architecture.interfaces import Condition
from forethought.architecture.interfaces.errors import did_you_mean
from forethought.architecture.taskformat.safe_xml import Reporter, SafeDocument
from forethought.architecture.taskformat.values import Names, parse_number, short

DEFAULT_HAND = "primary"
DEFAULT_TOLERANCE = 0.03  # m, for <at>
DEFAULT_LIFT_HEIGHT = 0.05  # m, for <lifted>
TABLE = "table"  # the name <contact with="..."/> uses for the table top

COMBINATORS = ("all", "any", "not")
LEAVES = ("holding", "at", "lifted", "contact", "gripper_closed")


def child_elements(element: Any) -> list[Any]:
    """The element children of ``element`` (no comments, no processing instructions)."""
    return [c for c in element if isinstance(c.tag, str)]


class ConditionParser:
    """Turns condition elements of one document into :class:`Condition` trees.

    Problems go to ``reporter``; those the XSD also catches are marked covered
    so that a file gets one message per mistake.
    """

    def __init__(self, doc: SafeDocument, names: Names, reporter: Reporter) -> None:
        self.doc = doc
        self.names = names
        self.reporter = reporter

    def holder(self, element: Any) -> Condition | None:
        """The single condition inside ``<success>``, ``<failure>`` or ``<not>``."""
        children = child_elements(element)  # a count other than one: see check_structure
        return self.parse(children[0]) if len(children) == 1 else None

    def parse(self, element: Any) -> Condition | None:
        tag = element.tag
        if tag in ("all", "any"):
            children = child_elements(element)
            if not children:
                return None  # reported by check_structure
            parsed = [self.parse(c) for c in children]
            if any(p is None for p in parsed):
                return None
            return Condition(tag, {}, tuple(p for p in parsed if p is not None))
        if tag == "not":
            inner = self.holder(element)
            return None if inner is None else Condition("not", {}, (inner,))
        if tag not in LEAVES:
            return None  # reported by schema.check_structure
        return self._leaf(element)

    # ------------------------------------------------------------------ leaves

    def _leaf(self, element: Any) -> Condition | None:
        tag = element.tag
        if tag == "holding" and element.get("hands") is not None:
            return self._held_by_all(element)
        args: dict[str, Any] = {}
        ok = True
        if tag != "gripper_closed":
            ok &= self._name(element, "object", args, self.names.object_error)
        if tag in ("holding", "gripper_closed"):
            args["hand"] = element.get("hand", DEFAULT_HAND)
            ok &= self._check(element, args["hand"], self.names.hand_error, "hand")
        if tag == "at":
            ok &= self._name(element, "target", args, self.names.target_error)
            ok &= self._number(element, "tolerance", DEFAULT_TOLERANCE, args)
        if tag == "lifted":
            ok &= self._number(element, "height", DEFAULT_LIFT_HEIGHT, args)
        if tag == "contact":
            ok &= self._name(element, "with", args, self._contact_error)
        return Condition(tag, args, where=str(self.doc.loc(element))) if ok else None

    def _held_by_all(self, element: Any) -> Condition | None:
        """``<holding hands="a b">``: all of one ``holding`` leaf per hand."""
        where = str(self.doc.loc(element))
        if element.get("hand") is not None:
            self.reporter.add(self.doc.loc(element), "<holding>: give either hand=\"...\" "
                              "or hands=\"... ...\", not both")
            return None
        args: dict[str, Any] = {}
        if not self._name(element, "object", args, self.names.object_error):
            return None
        roles = element.get("hands").split()
        if len(roles) < 2 or len(set(roles)) != len(roles):
            self.reporter.add(self.doc.loc(element), f"<holding> attribute 'hands': "
                              f"'{element.get('hands')}' must name two or more distinct hand "
                              "roles, e.g. hands=\"left right\"")
            return None
        ok = True
        for role in roles:
            ok &= self._check(element, role, self.names.hand_error, "hands")
        if not ok:
            return None
        return Condition("all", {}, tuple(
            Condition("holding", {**args, "hand": role}, where=where) for role in roles),
            where=where)

    def _contact_error(self, name: str) -> str | None:
        n = self.names
        if name == TABLE or name in n.objects or name in n.hands:
            return None
        known = (TABLE, *n.objects, *n.hands)
        return (f"<contact with='{short(name)}'>: not an object, hand role or 'table'"
                f"{did_you_mean(name, known)}; known: {', '.join(known)}")

    def _name(self, element: Any, attr: str, args: dict[str, Any], check: Any) -> bool:
        value = element.get(attr)
        if value is None:
            self._error(element, f"<{element.tag}> needs the attribute '{attr}'", covered=True)
            return False
        args[attr] = value
        return self._check(element, value, check, attr)

    def _check(self, element: Any, value: str, check: Any, attr: str) -> bool:
        message = check(value)
        if message is None:
            return True
        self._error(element, f"<{element.tag}>: {message}")
        return False

    def _number(self, element: Any, attr: str, default: float, args: dict[str, Any]) -> bool:
        text = element.get(attr)
        if text is None:
            args[attr] = default
            return True
        try:
            value = parse_number(text)
        except ValueError as e:
            self._error(element, f"<{element.tag} {attr}=...>: {e}", covered=True)
            return False
        if value <= 0.0:
            self._error(element, f"<{element.tag} {attr}=...> must be positive (m), got {value}",
                        covered=True)
            return False
        args[attr] = value
        return True

    def _error(self, element: Any, message: str, covered: bool = False) -> None:
        self.reporter.add(self.doc.loc(element), message, covered)
