"""The import graph of ``forethought``: no circles, and a layering contract that stays complete.

The floors themselves are checked by ``lint-imports`` (the contracts in
``[tool.importlinter]`` of pyproject.toml, run by .ci/test). Two things it
does not check are checked here, on the graph grimp builds (the library
import-linter stands on):

* no import circle anywhere, module-level and ``if TYPE_CHECKING`` imports
  alike: a circle makes import order matter and hides which floor is which;
* every module of ``forethought.architecture`` is either a lower floor
  (``interfaces``, ``bus``) or listed as the upper floor the contracts forbid,
  so that a new module cannot slip past them unlisted.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The contracts that forbid the whole upper floor of architecture.
UPPER_FLOOR_CONTRACTS = (
    "skills, simulator and world_model do not import architecture's upper floor",
    "interfaces import nothing of ours outside interfaces, no PyBullet, no zenoh",
    "the bus knows robots only through the interfaces",
)
LOWER_ARCHITECTURE = {"forethought.architecture.interfaces", "forethought.architecture.bus"}


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    # No cache: a stale one would hide an import just added.
    return grimp.build_graph("forethought", cache_dir=None)


def import_cycles(
    imports: Mapping[str, Iterable[str]], exclude: tuple[str, ...] = ()
) -> list[list[str]]:
    """One circle per strongly connected component of an import graph, shortest first found.

    ``imports`` maps each module to the modules it imports directly. Modules
    whose name starts with one of ``exclude`` are left out of the graph.
    Returns each circle as the modules along it, the first repeated at the end.
    """

    def kept(m: str) -> bool:
        return not m.startswith(exclude) if exclude else True

    adj = {m: sorted(w for w in ws if kept(w)) for m, ws in imports.items() if kept(m)}
    # Tarjan's strongly connected components, iteratively (no recursion limit).
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []
    for root in sorted(adj):
        if root in index:
            continue
        work = [(root, iter(adj[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in adj:
                    continue
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(adj[w])))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == v:
                            break
                    if len(component) > 1 or v in adj[v]:
                        components.append(sorted(component))
    return [_circle_through(c, adj) for c in components]


def _circle_through(component: list[str], adj: Mapping[str, list[str]]) -> list[str]:
    """The shortest circle from the component's first module back to it (breadth first)."""
    start = component[0]
    inside = set(component)
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in adj[v]:
                if w == start:
                    path = [v]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return [start, *reversed(path[:-1]), start] if v != start else [start, start]
                if w in inside and w not in parent:
                    parent[w] = v
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no circle through {start} in {component}")  # Tarjan said there is one


def test_import_cycles_finds_a_circle_and_names_it() -> None:
    imports = {"a": ["b"], "b": ["c"], "c": ["a", "d"], "d": [], "e": ["e"]}
    assert import_cycles(imports) == [["a", "b", "c", "a"], ["e", "e"]]
    assert import_cycles(imports, exclude=("c",)) == [["e", "e"]]
    assert import_cycles({"x": ["y"], "y": []}) == []


def test_no_import_circles(graph: grimp.ImportGraph) -> None:
    imports = {m: graph.find_modules_directly_imported_by(m) for m in graph.modules}
    cycles = import_cycles(imports)
    assert not cycles, "import circles:\n" + "\n".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("name", UPPER_FLOOR_CONTRACTS)
def test_contract_forbids_every_upper_architecture_module(
    graph: grimp.ImportGraph, name: str
) -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (contract,) = (c for c in config["contracts"] if c["name"] == name)
    listed = set(contract["forbidden_modules"])
    upper = graph.find_children("forethought.architecture") - LOWER_ARCHITECTURE
    missing = sorted(upper - listed)
    assert not missing, (
        f"pyproject.toml [tool.importlinter] contract '{name}': add {', '.join(missing)} "
        "to its forbidden_modules, or make it part of interfaces or bus"
    )


def test_the_interfaces_and_their_mocks_load_without_pybullet_or_zenoh() -> None:
    # What the contract says statically, checked at run time in a fresh interpreter:
    # a test or a driver can use the interfaces and the mock robot without the engines.
    code = (
        "import sys\n"
        "import forethought.architecture.interfaces.mock_robot\n"
        "import forethought.architecture.interfaces.mock_world\n"
        "import forethought.architecture.interfaces.geometry\n"
        "import forethought.architecture.interfaces.json_floats\n"
        "loaded = sorted(m for m in ('pybullet', 'zenoh', 'pinocchio', 'casadi') "
        "if m in sys.modules)\n"
        "print(','.join(loaded))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout.strip() == "", f"the interfaces loaded {out.stdout.strip()}"
