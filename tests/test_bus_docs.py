"""docs/bus.md tested against a robot node (issue 9, Deliver 7).

Every block of docs/bus.md whose first line reads
``// bus example: LEAF request|reply|error|sample [TAG]`` is one message.
Requests (with the replies or errors of the same LEAF and TAG) are sent, in
the order of the page, as the raw text of the block, to a robot node serving
the simulated panda (pick_and_place, nominal, seed 0) on loopback TCP, from a
second session; a reply must have the documented shape (same fields, nesting,
array lengths and JSON types; numbers may differ), an error must equal the
documented one. A ``sample`` is compared with what the node published on that
leaf. Data-driven: a message added to the page is tested without a change here,
and every query key in the page's key-expression table must have an example.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from bus_support import run_bounded

from forethought.architecture.bus import Bus, robot_keys

DOC = Path(__file__).resolve().parents[1] / "docs" / "bus.md"
BOUND = 5.0  # s
_BLOCK = re.compile(r"^```jsonc?\n(// bus example: .*?)^```", re.M | re.S)
_HEAD = re.compile(r"// bus example: (\S+) (request|reply|error|sample)(?: (\S+))?\s*$")
# strings (kept) or comments (dropped)
_COMMENT = re.compile(r'("(?:[^"\\]|\\.)*")|//[^\n]*|/\*.*?\*/', re.S)


@dataclass
class Example:
    leaf: str
    role: str
    tag: str
    text: str  # the JSON text, comments removed, exactly as it is sent
    line: int

    @property
    def value(self) -> Any:
        return json.loads(self.text)

    def where(self) -> str:
        what = " ".join(filter(None, (self.leaf, self.role, self.tag)))
        return f"docs/bus.md:{self.line} ({what})"


def examples(doc: str) -> list[Example]:
    out = []
    for m in _BLOCK.finditer(doc):
        head, _, body = m.group(1).partition("\n")
        line = doc.count("\n", 0, m.start()) + 1
        h = _HEAD.match(head)
        assert h, f"docs/bus.md:{line}: bad example header {head!r}"
        text = _COMMENT.sub(lambda c: c.group(1) or "", body).strip()
        out.append(Example(h.group(1), h.group(2), h.group(3) or "", text, line))
    return out


def documented_query_leaves(doc: str) -> set[str]:
    return set(re.findall(r"^\| `forethought/robot/\{robot\}/(\w+)` \| query \|", doc, re.M))


def shape_diff(actual: Any, documented: Any, path: str = "reply") -> str | None:
    """Where ``actual`` departs from the shape of ``documented``, or None."""
    def kind(v: Any) -> str:
        if isinstance(v, bool):
            return "bool"
        if isinstance(v, int | float) or v in ("NaN", "Infinity", "-Infinity"):
            return "number"
        return {str: "string", type(None): "null", list: "array", dict: "object"}[type(v)]

    if kind(actual) != kind(documented):
        return f"{path}: documented {kind(documented)}, got {kind(actual)} {actual!r:.60}"
    if isinstance(documented, dict):
        if set(actual) != set(documented):
            return (f"{path}: documented fields {sorted(documented)}, got {sorted(actual)}")
        for k in documented:
            if (d := shape_diff(actual[k], documented[k], f"{path}.{k}")) is not None:
                return d
    if isinstance(documented, list):
        if len(actual) != len(documented):
            return f"{path}: documented {len(documented)} items, got {len(actual)}"
        for i, (a, b) in enumerate(zip(actual, documented, strict=True)):
            if (d := shape_diff(a, b, f"{path}[{i}]")) is not None:
                return d
    return None


# --------------------------------------------------------------------------- the parser itself


def test_examples_are_read_with_comments_and_duplicates_kept() -> None:
    doc = ('text\n```jsonc\n// bus example: step request x\n{"a": "// not a comment",'
           ' /* gone */ "n": 1, "n": 2}  // gone\n```\n```json\n{"not": "an example"}\n```\n')
    (ex,) = examples(doc)
    assert (ex.leaf, ex.role, ex.tag, ex.line) == ("step", "request", "x", 2)
    assert ex.text == '{"a": "// not a comment",  "n": 1, "n": 2}'
    assert shape_diff({"a": [1, 2.5], "b": None}, {"a": [0, "NaN"], "b": None}) is None
    assert shape_diff({"a": [1]}, {"a": [1, 2]}) == "reply.a: documented 2 items, got 1"
    assert shape_diff({"a": 1, "c": 2}, {"a": 1}) == \
        "reply: documented fields ['a'], got ['a', 'c']"
    assert shape_diff({"a": "x"}, {"a": 1.0}) == "reply.a: documented number, got string 'x'"


# --------------------------------------------------------------------------- against a node


@pytest.fixture(scope="module")
def node_and_client() -> Iterator[tuple[Any, Bus]]:
    from forethought.architecture.bus.server import RobotNode
    from forethought.architecture.runner import ROBOT_NAME, load_all, reality_rng, robot_info
    from forethought.simulator.reality import build_reality

    loaded = load_all("pick_and_place", "panda", "nominal")
    world = build_reality(loaded.embodiment, loaded.task.scene, loaded.scenario, reality_rng(0))
    node_bus = Bus(listen=["tcp/127.0.0.1:0"])
    node = RobotNode(node_bus, world, name=ROBOT_NAME, info=robot_info(loaded, 0)).start()
    client = Bus(connect=node_bus.locators())
    try:
        watch = client.watch(node.keys.alive)
        assert watch.wait_present(BOUND), "the client never saw the node"
        yield node, client
    finally:
        node.stop()
        for b in (client, node_bus):
            assert run_bounded(b.close, BOUND)[0], "Bus.close hung"
        world.close()


def test_every_documented_message_round_trips_through_a_node(
        node_and_client: tuple[Any, Bus]) -> None:
    node, client = node_and_client
    doc = DOC.read_text()
    found = examples(doc)
    assert len(found) >= 10, "the page lost its examples"
    keys = robot_keys(node.name)
    prefix = keys.step.rsplit("/", 1)[0]  # forethought/robot/{robot}
    groups: dict[tuple[str, str], list[Example]] = {}
    for ex in found:
        if ex.role != "sample":
            groups.setdefault((ex.leaf, ex.tag), []).append(ex)
    missing = documented_query_leaves(doc) - {leaf for leaf, _ in groups}
    assert not missing, f"query keys documented without an example: {sorted(missing)}"
    samples = {ex.leaf: (ex, client.subscribe(f"{prefix}/{ex.leaf}"))
               for ex in found if ex.role == "sample"}
    # The page's driver claims the robot under the id of its claim example; its
    # liveliness token comes first (a claim the node cannot see alive is denied).
    claim = next(ex for ex in found if ex.leaf == "claim" and ex.role == "request")
    client.declare_token(f"{prefix}/driver/{claim.value['driver']}")
    documented_token = next(ex for ex in found if ex.leaf == "claim" and ex.role == "reply")
    token = {"documented": documented_token.value["token"], "actual": ""}
    # release hands the robot back and shutdown ends the node: they go last, and
    # shutdown after a fresh claim (its token is the documented one, replaced too)
    order = sorted(groups.items(), key=lambda item: {"release": 1, "shutdown": 2}.get(
        item[0][0], 0))
    for (leaf, tag), group in order:
        if leaf == "shutdown":
            ok, data = client.query_bytes(f"{prefix}/claim", claim.text.encode(), timeout=BOUND)
            assert ok, f"{claim.where()}: the re-claim after release failed: {data!r}"
            token["actual"] = json.loads(data)["token"]
        requests = [ex for ex in group if ex.role == "request"]
        answers = [ex for ex in group if ex.role in ("reply", "error")]
        assert len(requests) <= 1 and len(answers) == 1, (
            f"{group[0].where()}: expected at most one request and exactly one reply or "
            f"error for {leaf} {tag}, found {[ex.role for ex in group]}")
        (answer,) = answers
        text = requests[0].text if requests else None
        if text is not None and token["actual"]:  # each claim draws its own token
            text = text.replace(token["documented"], token["actual"])
        payload = text.encode() if text is not None else None
        ok, data = client.query_bytes(f"{prefix}/{leaf}", payload, timeout=BOUND)
        got = json.loads(data)
        if leaf == "claim" and ok:
            token["actual"] = got["token"]
        if answer.role == "reply":
            assert ok, f"{answer.where()}: the node answered with an error: {got}"
            diff = shape_diff(got, answer.value)
            assert diff is None, f"{answer.where()}: {diff}"
        else:
            assert not ok, f"{answer.where()}: the node accepted it: {got!s:.200}"
            assert got == answer.value, f"{answer.where()}: the node says {got}"
    for leaf, (ex, sub) in samples.items():
        sample = sub.get(timeout=BOUND)
        assert sample is not None, f"{ex.where()}: nothing was published on {leaf}"
        diff = shape_diff(sample[1], ex.value, "sample")
        assert diff is None, f"{ex.where()}: {diff}"


def test_the_driving_example_runs_against_a_node(tmp_path: Path) -> None:
    """The page's "Driving the robot with plain zenoh-python" script, run as written.

    Against a node around a toy robot (two 3-joint arms) that refuses
    non-finite targets as the arbitrator does; only ENDPOINT and the robot's
    name are changed. About 2 s (a subprocess importing zenoh).
    """
    import subprocess
    import sys

    from bus_support import RejectingRobot, make_mock

    from forethought.architecture.bus.server import RobotNode

    doc = DOC.read_text()
    section = doc[doc.index("## Driving the robot with plain zenoh-python"):]
    script = re.search(r"```python\n(.*?)```", section, re.S)
    assert script is not None, "docs/bus.md: the driving example is gone"
    with Bus(listen=["tcp/127.0.0.1:0"]) as node_bus, \
            RobotNode(node_bus, RejectingRobot(make_mock()), name="toy") as node:
        (endpoint,) = node_bus.locators()
        text = script.group(1)
        for old, new in (('ENDPOINT = "tcp/127.0.0.1:7447"', f"ENDPOINT = {endpoint!r}"),
                         ('ROBOT = "forethought/robot/robot"', 'ROBOT = "forethought/robot/toy"')):
            assert old in text, f"docs/bus.md: the driving example no longer has {old}"
            text = text.replace(old, new)
        path = tmp_path / "drive.py"
        path.write_text(text)
        run = subprocess.run([sys.executable, str(path)], capture_output=True, text=True,
                             timeout=60)
        steps = node.steps
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0].startswith("robot: toy2 control_dt 0.0166"), lines
    # 20 periods of 1/60 s; the first joint of arm 'left' from its home 0.1 rad by 0.05 rad
    assert re.match(r"t=0\.333 s  q0=0\.150 rad  width=0\.0\d+ m$", lines[1]), lines
    assert lines[2].startswith('refused as expected: step: {"kind":"rejected"'), lines
    assert steps == 20
