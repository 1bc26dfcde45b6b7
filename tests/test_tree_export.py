"""compile --format dot / btcpp: Graphviz that tools read as written, BT.CPP v4 that round-trips.

Checked on the shipped tasks on robots of one and two arms (a substituted
handover on panda, a composite-free bimanual carry, the bounded retries of
grasp_fallback), without BehaviorTree.CPP itself: the checks are the ones its
loader makes (every node ID either built in or declared in the TreeNodesModel,
every attribute a declared port) and a read-back through py_trees' own
BehaviorTree XML parser.
"""

from __future__ import annotations

import warnings

import pydot
import pytest
from lxml import etree

from forethought.architecture import tree_export
from forethought.architecture.cli import main
from forethought.architecture.runner import load_all

CASES = [
    ("pick_and_place", "panda"),
    ("handover", "dual_panda"),
    ("handover", "iiwa_wsg50"),  # the declared substitution: place, then re-pick
    ("bimanual_carry", "dual_panda"),
    ("grasp_fallback", "iiwa_wsg50"),  # bounded transitions
    ("pick_then_carry", "dual_panda"),
]
BUILTIN = {"Sequence"}


def _parse_dot(text: str) -> list[pydot.Dot]:
    # pydot's grammar still calls pyparsing's camelCase names, deprecated since pyparsing 3.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        graphs = pydot.graph_from_dot_data(text)
    assert graphs is not None
    return graphs


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def compiled(request: pytest.FixtureRequest):  # type: ignore[no-untyped-def]
    task, robot = request.param
    return load_all(task, robot).compiled


def _tree_paths(compiled) -> set[str]:  # type: ignore[no-untyped-def]
    paths = {"/"}
    for path in compiled.states:
        parts = path.split("/")
        paths.update("/".join(parts[:i]) for i in range(1, len(parts) + 1))

    def finals(m, prefix: str) -> None:  # type: ignore[no-untyped-def]
        for _sid, (node, spath, _t) in m.states.items():
            paths.add(spath)
            if hasattr(node, "states"):
                finals(node, spath)

    finals(compiled.root, "")
    return paths


def test_dot_is_read_back_by_graphviz_tools_as_written(compiled) -> None:  # type: ignore[no-untyped-def]
    text = tree_export.to_dot(compiled)
    graphs = _parse_dot(text)
    assert len(graphs) == 1
    g = graphs[0]
    ids = {n.get_name().strip('"') for n in g.get_nodes()} - {"node", "edge", "graph"}
    paths = _tree_paths(compiled)
    states = {i for i in ids if "#" not in i}
    assert states == paths  # every state, machine and final state once, by its tree path
    leaves = {i for i in ids if "#" in i}
    assert leaves == {f"{p}#{leaf}" for p in compiled.states
                      for leaf in ("predict", "act", "perceive")}
    for e in g.get_edges():
        for end in (e.get_source(), e.get_destination()):
            # No endpoint is read as node:port (py_trees' dot_tree made 36 of 74 such).
            assert end.strip('"') in ids, end
    labels = {n.get_name().strip('"'): (n.get("label") or "").strip('"') for n in g.get_nodes()}
    for path, cs in compiled.states.items():
        assert labels[path].startswith(f"{cs.state.id}") and cs.implementation in labels[path]
    final_labels = [v for v in labels.values() if v.endswith((": success", ": failure"))]
    assert final_labels, "final states keep their whole label"


def test_dot_draws_every_transition(compiled) -> None:  # type: ignore[no-untyped-def]
    g = _parse_dot(tree_export.to_dot(compiled))[0]
    dashed = [(e.get_source().strip('"'), e.get_destination().strip('"'),
               (e.get("label") or "").strip('"'))
              for e in g.get_edges() if e.get("style") == "dashed"]
    expected = []

    def walk(m) -> None:  # type: ignore[no-untyped-def]
        for _sid, (node, spath, transitions) in m.states.items():
            parent = spath.rpartition("/")[0]
            for t in transitions.values():
                expected.append((spath, f"{parent}/{t.target}" if parent else t.target, t.outcome))
            if hasattr(node, "states"):
                walk(node)

    walk(compiled.root)
    assert sorted((s, d, lab.split(" ")[0]) for s, d, lab in dashed) == sorted(expected)


def test_btcpp_document_passes_the_checks_btcpp_makes(compiled) -> None:  # type: ignore[no-untyped-def]
    doc = etree.fromstring(tree_export.to_btcpp(compiled).encode())
    assert doc.tag == "root" and doc.get("BTCPP_format") == "4"
    main_id = doc.get("main_tree_to_execute")
    trees = doc.findall("BehaviorTree")
    assert [t.get("ID") for t in trees] == [main_id]
    model = {el.get("ID"): el for el in doc.find("TreeNodesModel")}
    for el in trees[0].iter():
        if el is trees[0]:
            continue
        if el.tag in BUILTIN:
            assert set(el.attrib) <= {"name"}
            continue
        assert el.tag in model, f"node {el.tag} is not declared in the TreeNodesModel"
        ports = {p.get("name") for p in model[el.tag].iter("input_port")}
        extra = set(el.attrib) - {"name"} - ports
        assert not extra, f"{el.tag}: attributes {extra} are not declared ports"
    # Each skill's declared parameters are its ports, with their defaults.
    for cs in compiled.states.values():
        node = model[cs.implementation]
        declared = {p.get("name"): p for p in node.iter("input_port")}
        for p in cs.spec.params:
            assert p.name in declared
        assert ("arms" in declared) == bool(cs.spec.hands)


def test_btcpp_reads_back_through_py_trees_with_the_same_shape_and_values(compiled) -> None:  # type: ignore[no-untyped-def]
    xml = tree_export.to_btcpp(compiled)
    tree = tree_export.read_back(xml)
    assert tree_export.tree_shape(tree) == tree_export.tree_shape(compiled.root)
    acts = [n for n in tree.iterate() if n.name.endswith(".act")]
    assert len(acts) == len(compiled.states)
    by_state: dict[str, list] = {}  # type: ignore[type-arg]
    for cs in compiled.states.values():
        by_state.setdefault(cs.state.id, []).append(cs)
    for node in acts:
        values = tree_export.port_values(node)
        state_id = node.name.split(".")[-2]
        cs = next(c for c in by_state[state_id] if c.implementation == node._behaviour_class_name)
        for name, value in cs.state.params.items():
            assert values[name] == tree_export._param_text(value), (state_id, name)
        if cs.arm and not cs.hand_arms:
            assert values["arm"] == cs.arm


def test_compile_format_btcpp_and_dot_from_the_cli(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "handover", "--embodiment", "dual_panda", "--format", "btcpp"]) == 0
    out = capsys.readouterr().out
    assert etree.fromstring(out.encode()).get("BTCPP_format") == "4"
    assert main(["compile", "handover", "--embodiment", "dual_panda", "--format", "dot"]) == 0
    assert _parse_dot(capsys.readouterr().out)
