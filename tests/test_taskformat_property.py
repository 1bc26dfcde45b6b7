"""Properties of the loader over generated input (hypothesis).

* Whatever the bytes, the loader returns a Task or raises TaskFormatError,
  nothing else, and every diagnostic is located inside the file.
* When it returns a Task, the Task is sound: every skill known, every
  parameter typed, every transition to a state of the same machine.
* rpy -> quaternion is the rotation Rz(yaw) Ry(pitch) Rx(roll).
* Scene values written in a file are the values loaded.
"""

from __future__ import annotations

import copy
import math

import numpy as np
from conftest_taskformat import skill_specs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lxml import etree

from forethought.architecture.interfaces.errors import TaskFormatError
from forethought.architecture.taskformat import Task, parse_task_bytes
from forethought.architecture.taskformat.checks import state_outcomes
from forethought.architecture.taskformat.model import State
from forethought.architecture.taskformat.safe_xml import make_parser
from forethought.architecture.taskformat.values import rpy_to_quaternion
from forethought.statemachines import shipped_tasks, task_path

SPECS = skill_specs()
PICK = task_path("pick_and_place").read_bytes()
PICK_ROOT = etree.fromstring(PICK, make_parser())
FAST = settings(max_examples=250, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])

TAGS = ["task", "description", "hands", "hand", "scene", "object", "marker", "states", "state",
        "composite", "final", "include", "param", "on", "success", "failure", "all", "any",
        "not", "holding", "at", "lifted", "contact", "gripper_closed", "bogus"]
ATTRS = ["format", "name", "role", "shape", "size", "mass", "friction", "position", "rpy",
         "color", "initial", "id", "skill", "hand", "value", "outcome", "goto", "href",
         "object", "target", "tolerance", "height", "with", "x"]
VALUES = ["", " ", "x", "-1", "0", "1", "2", "1e999", "nan", "inf", "0.5", "cube", "goal",
          "primary", "table", "success", "failure", "contact", "approach", "pick", "done",
          "failed", "lift", "reach", "box", "sphere", "0 0", "0 0 0", "0 0 0 0", "true",
          "maybe", "pick_and_place.xml", "../x.xml", "http://127.0.0.1/x", "a/b", "\u00e9"]


def check_outcome(data: bytes) -> Task | None:
    """Load ``data``; only TaskFormatError may escape, and its diagnostics are located."""
    try:
        return parse_task_bytes(data, "gen.xml", SPECS)
    except TaskFormatError as e:
        assert e.diagnostics, "a TaskFormatError must carry diagnostics"
        n_lines = data.count(b"\n") + 1
        for d in e.diagnostics:
            assert d.file == "gen.xml" and d.message
            assert 1 <= d.line <= n_lines and d.col >= 1, str(d)
        return None


def assert_sound(task: Task) -> None:
    """What a returned Task promises its users (the compiler)."""

    def machine(states: tuple[State, ...], initial: str | None) -> None:
        ids = [s.id for s in states]
        assert len(ids) == len(set(ids)) and initial in ids
        assert any(s.kind == "final" for s in states)
        for s in states:
            if s.kind == "final":
                assert s.outcome in ("success", "failure") and not s.transitions
                continue
            outcomes = state_outcomes(s, SPECS)
            assert outcomes is not None
            assert sorted(t.outcome for t in s.transitions) == sorted(outcomes)
            assert all(t.target in ids for t in s.transitions)
            if s.kind == "action":
                spec = SPECS[s.skill or ""]
                assert set(s.params) == {p.name for p in spec.params} | set(spec.hands)
                for p in spec.params:
                    v = s.params[p.name]
                    if p.type == "float":
                        assert isinstance(v, float) and math.isfinite(v)
                    elif p.type == "vec3":
                        assert len(v) == 3 and all(math.isfinite(x) for x in v)
                    elif p.type == "hand":
                        assert v in task.hands
                    elif p.type in ("object", "target"):
                        assert v in [o.name for o in task.scene.objects] + (
                            [m.name for m in task.scene.markers] if p.type == "target" else [])
            else:
                machine(s.children, s.initial)

    machine(task.states, task.initial)


# ----------------------------------------------------------------------------- arbitrary input


@FAST
@given(st.binary(max_size=3000))
def test_random_bytes_give_a_task_or_a_task_format_error(data: bytes):
    assert check_outcome(data) is None  # random bytes are never a valid task


TOKENS = ["<", ">", "</", "/>", "<!--", "-->", "<![CDATA[", "]]>", "<?xml version='1.0'?>",
          "<!DOCTYPE", "&amp;", "&x;", "&#0;", "&#65;", '"', "'", "=", " ", "\n", "\r", "\t",
          *TAGS, *ATTRS, *VALUES]


@FAST
@given(st.lists(st.sampled_from(TOKENS), max_size=80).map("".join))
def test_xml_like_text_gives_a_task_or_a_task_format_error(text: str):
    check_outcome(text.encode("utf-8"))


# ----------------------------------------------------------------------------- mutations


@st.composite
def mutated_pick(draw: st.DrawFn) -> bytes:
    root = copy.deepcopy(PICK_ROOT)
    for _ in range(draw(st.integers(1, 4))):
        elements = [e for e in root.iter() if isinstance(e.tag, str)]
        el = elements[draw(st.integers(0, len(elements) - 1))]
        op = draw(st.sampled_from(["delete", "duplicate", "drop_attr", "set_attr", "rename",
                                   "move", "text"]))
        parent = el.getparent()
        if op == "delete" and parent is not None:
            parent.remove(el)
        elif op == "duplicate" and parent is not None:
            parent.insert(parent.index(el) + 1, copy.deepcopy(el))
        elif op == "drop_attr" and el.attrib:
            del el.attrib[draw(st.sampled_from(sorted(el.attrib)))]
        elif op == "set_attr":
            name = draw(st.sampled_from(sorted(el.attrib) or ATTRS) | st.sampled_from(ATTRS))
            el.set(name, draw(st.sampled_from(VALUES) | st.text(max_size=12).filter(
                lambda s: all(c == "\t" or c == "\n" or ord(c) >= 0x20 for c in s)
                and not any(0xD800 <= ord(c) <= 0xDFFF or ord(c) in (0xFFFE, 0xFFFF)
                            for c in s))))
        elif op == "rename":
            el.tag = draw(st.sampled_from(TAGS))
        elif op == "move" and parent is not None:
            target = elements[draw(st.integers(0, len(elements) - 1))]
            if el not in target.iterancestors() and target is not el:
                target.append(el)
        elif op == "text":
            el.text = draw(st.sampled_from(["", "x", "  ", "\n"]))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8")


@FAST
@given(mutated_pick())
def test_mutations_of_pick_and_place_give_a_sound_task_or_located_errors(data: bytes):
    task = check_outcome(data)
    if task is not None:
        assert_sound(task)


def test_the_shipped_tasks_are_sound():
    from forethought.architecture.taskformat import load_task

    for path in shipped_tasks().values():
        assert_sound(load_task(path, SPECS))


def test_unmutated_serialisation_loads():
    # The mutation test's baseline: lxml's serialisation of the file is itself valid.
    data = etree.tostring(PICK_ROOT, xml_declaration=True, encoding="UTF-8")
    loaded = check_outcome(data)
    assert loaded is not None

    def summary(task: Task) -> list[object]:
        return [task.scene, task.success, task.hands] + [
            (p, s.kind, s.skill, dict(s.params), [(t.outcome, t.target) for t in s.transitions])
            for p, s in task.walk()]

    assert summary(loaded) == summary(parse_task_bytes(PICK, "gen.xml", SPECS))


# ----------------------------------------------------------------------------- rpy


def _matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


angle = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)


@FAST
@given(angle, angle, angle)
def test_rpy_quaternion_is_rz_ry_rx(roll: float, pitch: float, yaw: float):
    q = rpy_to_quaternion(roll, pitch, yaw)
    assert math.isclose(float(np.linalg.norm(q)), 1.0, abs_tol=1e-12) and q[3] >= 0.0
    expected = _rz(yaw) @ _ry(pitch) @ _rx(roll)
    np.testing.assert_allclose(_matrix(q), expected, atol=1e-9)


def test_rpy_known_values():
    h = math.sqrt(0.5)
    np.testing.assert_allclose(rpy_to_quaternion(math.pi / 2, 0, 0), (h, 0, 0, h), atol=1e-12)
    np.testing.assert_allclose(rpy_to_quaternion(0, math.pi / 2, 0), (0, h, 0, h), atol=1e-12)
    np.testing.assert_allclose(rpy_to_quaternion(0, 0, math.pi / 2), (0, 0, h, h), atol=1e-12)
    np.testing.assert_allclose(rpy_to_quaternion(0, 0, math.pi), (0, 0, 1, 0), atol=1e-12)


# ----------------------------------------------------------------------------- round trip

coord = st.floats(-1.0, 1.0, allow_nan=False)
positive = st.floats(1e-4, 10.0, allow_nan=False)


@FAST
@given(st.tuples(coord, coord, coord), positive, st.floats(0.0, 2.0), st.tuples(
    positive, positive, positive), st.tuples(coord, coord))
def test_scene_values_round_trip(position, mass, friction, size, marker_xy):
    text = PICK.decode()
    text = text.replace('position="0.1 0.0 0.025"', 'position="{} {} {}"'.format(*position))
    text = text.replace('mass="0.1"', f'mass="{mass!r}"').replace(
        'friction="1.0"', f'friction="{friction!r}"')
    text = text.replace('size="0.05 0.05 0.05"', 'size="{!r} {!r} {!r}"'.format(*size))
    text = text.replace('position="0.1 0.25 0"', 'position="{!r} {!r} 0"'.format(*marker_xy))
    task = parse_task_bytes(text.encode(), "gen.xml", SPECS)
    cube = task.scene.object("cube")
    assert cube.pose.position == position and cube.size == size
    assert (cube.mass, cube.friction) == (mass, friction)
    assert task.scene.marker("goal").pose.position == (*marker_xy, 0.0)
