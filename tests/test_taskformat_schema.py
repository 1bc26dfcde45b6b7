"""The task checker's structure rules are read from task.xsd, the one place that states them."""

from __future__ import annotations

from lxml import etree

from forethought.architecture.taskformat import schema
from forethought.architecture.taskformat.safe_xml import make_parser
from forethought.statemachines import schema_path

CONDITIONS = ("all", "any", "not", "holding", "at", "lifted", "contact", "gripper_closed")
STATE_KINDS = ("state", "composite", "final", "include")


def shipped_root() -> etree._Element:
    return etree.parse(str(schema_path()), make_parser()).getroot()


def test_children_come_from_the_schema_in_its_order():
    rules = schema.load_schema().structure
    assert rules.children == {
        "task": ("description", "hands", "scene", "states", "success", "failure"),
        "hands": ("hand",),
        "scene": ("object", "marker"),
        "states": STATE_KINDS,
        "state": ("description", "param", "on"),
        # <composite> in <states> takes <on>; as the root of an included file it does not,
        # but it declares its arguments (<arg name=...>).
        "composite": ("description", *STATE_KINDS, "on", "arg"),
        "include": ("arg", "on"),
        **{tag: CONDITIONS for tag in ("success", "failure", "not", "all", "any")},
    }
    assert schema.allowed_children("composite") == rules.children["composite"]
    assert schema.allowed_children("hand") == () and schema.allowed_children("nope") == ()


def test_single_required_and_condition_rules_come_from_the_schema():
    rules = schema.load_schema().structure
    # xs:all: each child at most once; a description at most once; members of a choice
    # (conditions, params, transitions) are not "single", however the choice repeats.
    assert rules.single == {
        "task": frozenset({"description", "hands", "scene", "states", "success", "failure"}),
        "state": frozenset({"description"}), "composite": frozenset({"description"})}
    assert rules.required == {"task": ("hands", "states"), "hands": ("hand",)}
    assert rules.conditions == CONDITIONS
    assert rules.one_condition == frozenset({"success", "failure", "not"})


def test_the_wording_left_in_code_covers_what_the_schema_requires():
    rules = schema.load_schema().structure
    needed = {need for needs in rules.required.values() for need in needs}
    assert needed <= set(schema._HOW)  # every "needs a <x>" message says how to add it
    # "needs at least one condition" is said of <all> and <any>: lists of conditions.
    assert {t for t, kids in rules.children.items() if kids == CONDITIONS} - rules.one_condition \
        == {"all", "any"}


def test_a_change_of_the_schema_changes_the_rules():
    root = shipped_root()
    xs = schema.XS
    task_type = next(ct for ct in root.iter(f"{xs}complexType") if ct.get("name") == "TaskType")
    group = task_type.find(f"{xs}all")
    scene = next(el for el in group if el.get("name") == "scene")
    del scene.attrib["minOccurs"]  # the scene becomes required
    etree.SubElement(group, f"{xs}element", name="notes", type="xs:string", minOccurs="0")
    hands_type = next(ct for ct in root.iter(f"{xs}complexType") if ct.get("name") == "HandsType")
    hands_type.find(f"{xs}sequence").find(f"{xs}element").set("maxOccurs", "1")

    rules = schema.derive_structure(root)
    assert rules.children["task"][-1] == "notes"
    assert rules.required["task"] == ("hands", "scene", "states")
    assert "notes" in rules.single["task"]
    assert rules.single["hands"] == frozenset({"hand"})


def test_an_anonymous_type_and_a_choice_are_read_too():
    root = etree.fromstring(
        f'<xs:schema xmlns:xs="{schema.XS[1:-1]}">'
        '<xs:element name="box"><xs:complexType><xs:sequence>'
        '<xs:element name="lid" type="xs:string"/>'
        '<xs:choice maxOccurs="unbounded"><xs:element name="a"/><xs:element name="b"/></xs:choice>'
        '</xs:sequence></xs:complexType></xs:element></xs:schema>')
    rules = schema.derive_structure(root)
    assert rules.children == {"box": ("lid", "a", "b")}
    assert rules.single == {"box": frozenset({"lid"})}
    assert rules.required == {"box": ("lid",)}
    assert rules.conditions == () and rules.one_condition == frozenset()


def test_the_condition_parser_knows_exactly_the_schema_s_conditions():
    # Each kind needs its own parsing code, so the parser lists them; the schema decides.
    from forethought.architecture.taskformat.conditions import COMBINATORS, LEAVES

    assert (*COMBINATORS, *LEAVES) == schema.load_schema().structure.conditions
