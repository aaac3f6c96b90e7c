"""The package's layers: no module imports a layer above its own, and the imports between modules form no cycle.

The expected layering is the table under "## Layers" of ``docs/architecture.md``, read here and nowhere else:
each row is a layer, in order from the bottom (foundation) to the top (CLI), and names its modules as backticked
paths, a file (``vdesign/actuator.py``) or a package folder (``vdesign/pumps/``, every module under it); a module
takes the layer of the most specific path that names it. A module no row names fails the test, so a new module
must be placed in the table.

The imports are read from the source with :mod:`ast`, not by importing it: every ``import`` and ``from ...
import`` statement anywhere in a module counts, at module level, inside a function or method, and inside an ``if
TYPE_CHECKING:`` block. A type-only import counts because the layering says which module may know which: an
annotation naming a higher layer's class couples the lower module to it as much as a call does (and with
``from __future__ import annotations`` it costs nothing at run time, which is why it is the easiest way to
break the order unseen). A module named in a string counts too (``importlib.import_module("vdesign.x")``,
however the function is named, a lazy-import table, ``sys.modules["vdesign.x"]``); a name computed at run time is
not seen. The package a
module lies in, which Python imports before the module, is no edge of its own: a package's ``__init__.py`` that
re-exports its modules would otherwise form a cycle with each of them.

The cycle check is Tarjan's strongly connected components (Tarjan, "Depth-first search and linear graph
algorithms", SIAM Journal on Computing 1(2), 146-160, 1972) on the graph of these imports: a component of more
than one module is a cycle, also inside one layer.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "vdesign"
ARCHITECTURE = ROOT / "docs" / "architecture.md"

# the order the architecture page gives (physics -> actuator model -> plants -> control -> simulation and energy
# -> design -> batch runs -> API -> CLI, on a foundation below physics); the modules of each come from the page
LAYER_NAMES = (
    "foundation",
    "physics",
    "actuator model",
    "plants",
    "control",
    "simulation and energy",
    "design",
    "batch runs",
    "API and reports",
    "CLI",
)


def module_name(path: Path) -> str:
    """``vdesign/sizing/solve.py`` -> ``vdesign.sizing.solve``; a package's ``__init__.py`` is the package."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES: dict[str, Path] = {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def layer_table() -> list[tuple[str, list[str]]]:
    """``[(layer, [path, ...]), ...]`` from the "## Layers" table of docs/architecture.md, bottom layer first."""
    text = ARCHITECTURE.read_text(encoding="utf-8")
    section = text.split("\n## Layers\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    table = []
    for line in rows[2:]:  # after the header and its |---| rule
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        table.append((cells[0], re.findall(r"`(vdesign/[\w/.]*)`", cells[-1])))
    return table


def layers() -> dict[str, tuple[int, str]]:
    """``module -> (rank, layer)``: the layer of the most specific path of the table that names the module."""
    found: dict[str, tuple[int, int, str]] = {}  # module -> (specificity, rank, layer)
    for rank, (layer, paths) in enumerate(layer_table()):
        for entry in paths:
            for module, path in MODULES.items():
                relative = path.relative_to(ROOT).as_posix()
                if entry.endswith("/"):
                    matches, specificity = relative.startswith(entry), len(entry)
                else:
                    matches, specificity = relative == entry, 10_000  # a file beats any folder
                if matches and specificity >= found.get(module, (-1, 0, ""))[0]:
                    found[module] = (specificity, rank, layer)
    return {module: (rank, layer) for module, (_, rank, layer) in found.items()}


def _target(name: str) -> str | None:
    """The vdesign module an imported dotted name is (or lies in), or None outside the package."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports(module: str) -> list[tuple[str, int]]:
    """``[(imported module, line), ...]``: every import of a vdesign module anywhere in ``module``'s source."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[tuple[str, int]] = []
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # from . import x, from ..pumps import vane
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module or ""
            # "from vdesign.sizing import solve" imports the module solve; "from vdesign.study import Study" the study
            names = [f"{origin}.{a.name}" if f"{origin}.{a.name}" in MODULES else origin for a in node.names]
        elif (
            isinstance(node, ast.Constant)
            and isinstance(node.value, str)
            and "." in node.value
            and node.value in MODULES
        ):
            # a module named in a string: importlib.import_module("vdesign.x"), __import__, a lazy-import table
            # ({"PID": "vdesign.control.pid"}), sys.modules["vdesign.x"]
            names = [node.value]
        for name in names:
            if name == "vdesign" or name.startswith("vdesign."):
                target = _target(name)
                if target is not None and target != module:
                    found.append((target, node.lineno))
    return found


GRAPH: dict[str, list[tuple[str, int]]] = {m: imports(m) for m in MODULES}


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components of ``graph`` (iterative, so a deep package cannot overflow)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                components.append(sorted(component))
    return components


def test_the_architecture_page_lists_the_layers_in_order() -> None:
    assert [layer for layer, _ in layer_table()] == list(LAYER_NAMES)


def test_every_module_has_a_layer() -> None:
    placed = layers()
    missing = [m for m in MODULES if m not in placed]
    assert not missing, "no row of the docs/architecture.md layer table names " + ", ".join(missing)


def test_every_path_of_the_layer_table_is_a_module_or_package() -> None:
    for layer, paths in layer_table():
        for entry in paths:
            target = ROOT / entry.rstrip("/")
            kind_ok = (target / "__init__.py").is_file() if entry.endswith("/") else target.is_file()
            assert kind_ok, f"the {layer} layer names {entry}, which is no module or package"


def test_no_module_imports_a_higher_layer() -> None:
    placed = layers()
    upward = []
    for module, targets in GRAPH.items():
        if module not in placed:
            continue  # reported by test_every_module_has_a_layer
        rank, layer = placed[module]
        for target, line in targets:
            if target in placed and placed[target][0] > rank:
                upward.append(f"{module} ({layer}) imports {target} ({placed[target][1]}) at line {line}")
    assert not upward, "imports against the layer order:\n" + "\n".join(upward)


def test_the_imports_between_modules_have_no_cycle() -> None:
    graph = {module: {target for target, _ in targets} for module, targets in GRAPH.items()}
    cycles = [c for c in strongly_connected(graph) if len(c) > 1]
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


# ------------------------------------------------------------------------------ the checks on known graphs
def test_tarjan_finds_the_cycles_of_a_small_graph() -> None:
    # a -> b -> c -> a is one cycle, d -> e -> d another, f alone (Tarjan 1972, the components by hand)
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": {"e"}, "e": {"d"}, "f": {"a"}}
    assert sorted(strongly_connected(graph)) == [["a", "b", "c"], ["d", "e"], ["f"]]


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("from vdesign.sizing import solve\n", "vdesign.sizing.solve"),  # a module of a package
        ("from vdesign.study import Study\n", "vdesign.study"),  # a name inside a module
        ("def f():\n    import vdesign.hydraulics.load as m\n", "vdesign.hydraulics.load"),  # inside a function
        ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from vdesign.api import design\n", "vdesign.api"),
        ("import importlib\nimportlib.import_module('vdesign.cli')\n", "vdesign.cli"),
        ("from importlib import import_module as load\nload('vdesign.cli')\n", "vdesign.cli"),  # aliased
        ("_LAZY = {'design': 'vdesign.api'}\n", "vdesign.api"),  # a lazy-import table
        ("import sys\nsys.modules['vdesign.cli']\n", "vdesign.cli"),
    ],
)
def test_an_import_is_found_wherever_it_is_written(source: str, expected: str, monkeypatch, tmp_path) -> None:
    # the scanner on a module written here: each form of import names the module it imports

    monkeypatch.setitem(MODULES, "vdesign.units", tmp_path / "units.py")
    (tmp_path / "units.py").write_text(source, encoding="utf-8")
    assert [t for t, _ in imports("vdesign.units")] == [expected]
