"""Write a compiled task's tree for other tools: Graphviz DOT and BehaviorTree.CPP v4 XML.

DOT (:func:`to_dot`) draws the behaviour tree as the executor ticks it: each
state machine, each state with its skill and arm, the Predict / Act / Perceive
leaves, and the state machine's transitions as dashed edges labelled with their
outcome. Every node id is the quoted tree path (unique by construction), every
label is the whole text, escaped; py_trees' own ``dot_tree`` uses the display
names as ids, so names holding ``:`` became ports and repeated leaf names got
``*`` suffixes.

BehaviorTree.CPP (:func:`to_btcpp`) writes a ``BTCPP_format="4"`` document
that Groot2 opens: one ``<BehaviorTree>`` whose nodes are

* ``StateMachine`` (a control node; port ``initial``): runs one child state at
  a time and follows transitions by outcome (:class:`compiler.StateMachine`);
* ``State`` (a decorator; ports ``state``, its id, and ``transitions``, e.g.
  ``"success->lift;failure->failed"``, a bounded one as
  ``"failure->retry(max=2,then=failed)"``): one state of its machine;
* an action state's ``Sequence`` of ``Predict`` (port ``skill``), the skill
  itself as an action whose ports are the skill's declared parameters (plus
  ``arm``, or ``arms`` for a multi-hand skill), and ``Perceive``;
* ``FinalState`` (port ``outcome``).

A ``<TreeNodesModel>`` declares each of them with its ports (type, default and
description from the skill's :class:`ParamSpec`), in the style of
BehaviorTree.CPP's statically declared ports. What does not carry over: BT.CPP
has no state machine, so Groot2 shows ``StateMachine`` and ``State`` as custom
nodes (it does not execute them); parameter types without a BT.CPP counterpart
(``vec3``, scene names) travel as strings; the skills' signals and outcomes are
not ports, so they are not in the model. :func:`read_back` rebuilds the tree's
structure with py_trees' own BehaviorTree XML parser
(:func:`py_trees.parsers.behaviour_tree_xml.parse_behaviour_tree_xml`) from
stand-in classes made from the document's model; the result has the same shape
and port values but its leaves do nothing.
"""

from __future__ import annotations

import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import py_trees
from lxml import etree

from forethought.architecture.compiler import CompiledTask, Final, StateMachine
from forethought.architecture.interfaces import REQUIRED, SkillSpec
from forethought.architecture.taskformat.model import Transition

#: BT.CPP port types for our parameter types (anything else is a string).
_BTCPP_TYPES = {"float": "double", "int": "int", "bool": "bool"}

#: Our node types in BT.CPP's model: ID -> (category, ports as (name, description)).
_STRUCTURE_NODES: dict[str, tuple[str, tuple[tuple[str, str], ...]]] = {
    "StateMachine": ("Control", (
        ("initial", "id of the state the machine starts in"),)),
    "State": ("Decorator", (
        ("state", "the state's id in its machine"),
        ("transitions", "outcome->target pairs separated by ';' (a bounded one: "
                        "outcome->target(max=N,then=other))"))),
    "Predict": ("Action", (
        ("skill", "the skill predicted in the belief world before it is acted"),)),
    "Perceive": ("Action", (
        ("skill", "the skill whose outcome is perceived and compared with its prediction"),)),
    "FinalState": ("Action", (
        ("outcome", "the outcome the machine ends with (success or failure)"),)),
}


#: What :func:`render` writes.
RENDER_FORMATS = ("ascii", "dot", "btcpp")


def render(compiled: CompiledTask, fmt: str = "ascii") -> str:
    """The tree as text: ``ascii`` (py_trees), ``dot`` (Graphviz) or ``btcpp`` (BT.CPP v4)."""
    if fmt == "ascii":
        return compiled.render("ascii")
    if fmt == "dot":
        return to_dot(compiled)
    if fmt == "btcpp":
        return to_btcpp(compiled)
    raise ValueError(f"format: expected one of {', '.join(RENDER_FORMATS)}, got {fmt!r}")


@dataclass(frozen=True)
class ShapeNode:
    """One node of a tree's shape: depth, kind and id (what :func:`tree_shape` lists)."""

    depth: int
    kind: str  # StateMachine, State, Sequence, Predict, Perceive, FinalState or a skill name
    id: str


# --------------------------------------------------------------------------- walking


@dataclass(frozen=True)
class _StateView:
    id: str
    path: str
    node: py_trees.behaviour.Behaviour
    transitions: tuple[Transition, ...]


def _states(machine: StateMachine) -> Iterator[_StateView]:
    for sid, (node, path, transitions) in machine.states.items():
        yield _StateView(sid, path, node, tuple(transitions.values()))


def _transitions_text(transitions: tuple[Transition, ...]) -> str:
    parts = []
    for t in transitions:
        bound = f"(max={t.max},then={t.exhausted})" if t.max is not None else ""
        parts.append(f"{t.outcome}->{t.target}{bound}")
    return ";".join(parts)


def _param_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list | tuple):
        return " ".join(_param_text(v) for v in value)
    if hasattr(value, "tolist"):
        return _param_text(value.tolist())
    return str(value)


def _skill_attrs(node: py_trees.behaviour.Behaviour) -> tuple[str, dict[str, str]]:
    """The skill name and port values of an action state's Sequence (from its Predict leaf)."""
    cs = node.children[0].cs  # type: ignore[attr-defined]
    attrs = {name: _param_text(v) for name, v in cs.state.params.items()}
    if cs.hand_arms:
        attrs["arms"] = " ".join(f"{port}={arm}" for port, arm in cs.hand_arms)
    elif cs.arm:
        attrs["arm"] = cs.arm
    return cs.implementation, attrs


# --------------------------------------------------------------------------- DOT


def _dot_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def to_dot(compiled: CompiledTask) -> str:
    """The tree as a Graphviz ``digraph``: tree edges solid, transitions dashed."""
    lines = [
        f"digraph {_dot_str(compiled.task.name)} {{",
        "  ordering=out;",
        '  node [fontname="Helvetica", fontsize=10];',
        '  edge [fontname="Helvetica", fontsize=9];',
    ]
    root_id = "/"
    lines.append(f"  {_dot_str(root_id)} [label={_dot_str(compiled.root.name)}, "
                 "shape=box, style=rounded];")
    transitions: list[str] = []

    def machine(m: StateMachine, mid: str) -> None:
        for st in _states(m):
            sid = st.path
            node = st.node
            if isinstance(node, Final):
                lines.append(f"  {_dot_str(sid)} [label={_dot_str(f'{st.id}: {node.outcome}')}, "
                             "shape=doublecircle];")
            elif isinstance(node, StateMachine):
                lines.append(f"  {_dot_str(sid)} [label={_dot_str(node.name)}, "
                             "shape=box, style=rounded];")
                machine(node, sid)
            else:
                lines.append(f"  {_dot_str(sid)} [label={_dot_str(node.name)}, shape=box, "
                             'style=filled, fillcolor="#ffe0a0"];')
                for leaf in node.children:
                    lid = f"{sid}#{leaf.name.lower()}"
                    lines.append(f"  {_dot_str(lid)} [label={_dot_str(leaf.name)}, shape=ellipse];")
                    lines.append(f"  {_dot_str(sid)} -> {_dot_str(lid)};")
            lines.append(f"  {_dot_str(mid)} -> {_dot_str(sid)};")
            parent = st.path.rpartition("/")[0]
            for t in st.transitions:
                target = f"{parent}/{t.target}" if parent else t.target
                label = t.outcome if t.max is None else f"{t.outcome} (max {t.max})"
                transitions.append(f"  {_dot_str(sid)} -> {_dot_str(target)} [label="
                                   f"{_dot_str(label)}, style=dashed, constraint=false];")
                if t.max is not None and t.exhausted is not None:
                    other = f"{parent}/{t.exhausted}" if parent else t.exhausted
                    transitions.append(
                        f"  {_dot_str(sid)} -> {_dot_str(other)} [label="
                        f"{_dot_str(f'{t.outcome} (after {t.max})')}, style=dotted, "
                        "constraint=false];")

    machine(compiled.root, root_id)
    lines.extend(transitions)
    lines.append("}")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- BT.CPP v4


def _port(parent: etree._Element, name: str, type_: str, doc: str,
          default: str | None = None) -> None:
    el = etree.SubElement(parent, "input_port", name=name, type=type_)
    if default is not None:
        el.set("default", default)
    el.text = doc


def _skill_model(model: etree._Element, spec: SkillSpec) -> None:
    node = etree.SubElement(model, "Action", ID=spec.name)
    for p in spec.params:
        doc = p.doc + (f" [{p.unit}]" if p.unit else "")
        if p.choices:
            doc += " (one of " + ", ".join(p.choices) + ")"
        default = None if p.default is REQUIRED else _param_text(p.default)
        _port(node, p.name, _BTCPP_TYPES.get(p.type, "std::string"), doc.strip(), default)
    if spec.hands:
        for h in spec.hands:
            _port(node, h, "std::string", f"hand role of the {h} port")
        _port(node, "arms", "std::string", "port=arm pairs the compiler mapped the roles to")
    else:
        _port(node, "arm", "std::string", "the arm the state's hand role maps to")


def to_btcpp(compiled: CompiledTask) -> str:
    """The tree as a BehaviorTree.CPP v4 document with a ``TreeNodesModel``."""
    tree_id = compiled.task.name
    root = etree.Element("root", BTCPP_format="4", main_tree_to_execute=tree_id)
    bt = etree.SubElement(root, "BehaviorTree", ID=tree_id)
    specs: dict[str, SkillSpec] = {}

    def machine(parent: etree._Element, m: StateMachine, name: str) -> None:
        el = etree.SubElement(parent, "StateMachine", name=name, initial=m.initial)
        for st in _states(m):
            state = etree.SubElement(el, "State", name=st.id, state=st.id,
                                     transitions=_transitions_text(st.transitions))
            node = st.node
            if isinstance(node, Final):
                etree.SubElement(state, "FinalState", name="final", outcome=node.outcome)
            elif isinstance(node, StateMachine):
                machine(state, node, "machine")
            else:
                skill, attrs = _skill_attrs(node)
                cs = node.children[0].cs  # type: ignore[attr-defined]
                specs[skill] = cs.spec
                seq = etree.SubElement(state, "Sequence")
                etree.SubElement(seq, "Predict", name="predict", skill=skill)
                act = etree.SubElement(seq, skill, name="act")
                for k, v in attrs.items():
                    act.set(k, v)
                etree.SubElement(seq, "Perceive", name="perceive", skill=skill)

    machine(bt, compiled.root, compiled.root.name)
    model = etree.SubElement(root, "TreeNodesModel")
    for node_id, (category, ports) in _STRUCTURE_NODES.items():
        el = etree.SubElement(model, category, ID=node_id)
        for name, doc in ports:
            _port(el, name, "std::string", doc)
    for name in sorted(specs):
        _skill_model(model, specs[name])
    return str(etree.tostring(root, pretty_print=True, xml_declaration=True,
                              encoding="UTF-8").decode("utf-8"))


# --------------------------------------------------------------------------- reading back


def _stand_ins(model: etree._Element) -> dict[str, type]:
    """py_trees classes, one per node the model declares, that only hold their ports."""
    from py_trees.ports import PortInformation, PortsMixin

    registry: dict[str, type] = {}
    bases: Mapping[str, type] = {
        "Control": py_trees.composites.Sequence,
        "Decorator": py_trees.decorators.PassThrough,
        "Action": py_trees.behaviours.Success,
    }
    for el in model:
        ports = {p.get("name"): PortInformation(data_type=str, required=False)
                 for p in el.iter("input_port")}
        base = bases[el.tag]
        ns: dict[str, Any] = {"INPUT_PORTS": ports, "OUTPUT_PORTS": {}}
        if el.tag == "Control":
            def init(self: Any, name: str, children: list[Any], **kw: Any) -> None:
                kw.pop("behaviour_class_name", None)
                PortsMixin.__init__(self, name=name, children=children, memory=True)
            ns["__init__"] = init
        elif el.tag == "Decorator":
            def init_d(self: Any, name: str, child: Any, **kw: Any) -> None:
                kw.pop("behaviour_class_name", None)
                PortsMixin.__init__(self, name=name, child=child)
            ns["__init__"] = init_d
        else:
            def init_a(self: Any, name: str, **kw: Any) -> None:
                kw.pop("behaviour_class_name", None)
                PortsMixin.__init__(self, name=name)
            ns["__init__"] = init_a
        cls = type(str(el.get("ID")), (PortsMixin, base), ns, register=False)
        registry[str(el.get("ID"))] = cls
    return registry


def read_back(xml_text: str) -> py_trees.behaviour.Behaviour:
    """Parse a :func:`to_btcpp` document with py_trees' BehaviorTree XML parser.

    The node classes are stand-ins built from the document's ``TreeNodesModel``
    (they keep their ports and do nothing), so this reads the structure and
    the port values, not the behaviour.
    """
    from py_trees.parsers.behaviour_tree_xml import parse_behaviour_tree_xml

    doc = etree.fromstring(xml_text.encode("utf-8"),
                           parser=etree.XMLParser(resolve_entities=False, no_network=True))
    model = doc.find("TreeNodesModel")
    if model is None:
        raise ValueError("the document has no TreeNodesModel")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "tree.xml"
        path.write_text(xml_text, encoding="utf-8")
        return parse_behaviour_tree_xml(str(path), node_registry=_stand_ins(model))


def tree_shape(node: py_trees.behaviour.Behaviour) -> list[ShapeNode]:
    """The shape of a compiled tree or of a :func:`read_back` tree, comparable between them.

    Lists, depth first, every state machine, state (by id), action-state
    sequence, Predict / skill / Perceive leaf and final state (by outcome).
    """
    out: list[ShapeNode] = []
    if isinstance(node, StateMachine):  # a compiled tree
        def machine(m: StateMachine, depth: int) -> None:
            out.append(ShapeNode(depth, "StateMachine", m.initial))
            for st in _states(m):
                out.append(ShapeNode(depth + 1, "State", st.id))
                n = st.node
                if isinstance(n, Final):
                    out.append(ShapeNode(depth + 2, "FinalState", n.outcome))
                elif isinstance(n, StateMachine):
                    machine(n, depth + 2)
                else:
                    skill, _ = _skill_attrs(n)
                    out.append(ShapeNode(depth + 2, "Sequence", st.id))
                    out.extend([ShapeNode(depth + 3, "Predict", skill),
                                ShapeNode(depth + 3, skill, skill),
                                ShapeNode(depth + 3, "Perceive", skill)])
        machine(node, 0)
        return out

    def walk(n: py_trees.behaviour.Behaviour, depth: int, state: str) -> None:
        kind = getattr(n, "_behaviour_class_name", type(n).__name__)
        bb = port_values(n)
        if kind == "StateMachine":
            out.append(ShapeNode(depth, kind, bb.get("initial", "")))
        elif kind == "State":
            state = bb.get("state", "")
            out.append(ShapeNode(depth, kind, state))
        elif kind == "FinalState":
            out.append(ShapeNode(depth, kind, bb.get("outcome", "")))
        elif isinstance(n, py_trees.composites.Sequence) and kind in ("Sequence", "Behaviour"):
            out.append(ShapeNode(depth, "Sequence", state))
        elif kind in ("Predict", "Perceive"):
            out.append(ShapeNode(depth, kind, bb.get("skill", "")))
        else:
            out.append(ShapeNode(depth, kind, kind))
        for c in n.children:
            walk(c, depth + 1, state)

    walk(node, 0, "")
    return out


def port_values(node: Any) -> dict[str, str]:
    """A stand-in node's constant port values (read from its blackboard client)."""
    from py_trees.ports import PortsMixin

    if not isinstance(node, PortsMixin):
        return {}
    values: dict[str, str] = {}
    for name in node.input_ports():
        try:
            values[name] = str(node.get_input(name))
        except Exception:  # a port without a value in the document
            continue
    return values
