"""Import layers: no package of ours imports a package of its own or a higher layer, and no packages import
each other in a cycle.

Every .py file of every package is parsed with `ast` (nothing is imported). Each `import x` and
`from x import ...` counts, function-local ones too, as do `importlib.import_module("x")` and
`__import__("x")` with a literal name and the module names of a package's lazy `_LAZY` table. Only
packages are layered: modules inside one package may import each other, in cycles too (for example
`controller/export.py` and `controller/policy.py`, through function-local imports). The order, and
what each package imports: docs/architecture.md, "Import direction".
"""

from __future__ import annotations

import ast
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parent.parent

LAYERS: tuple[tuple[str, ...], ...] = (
    ("core",),  # modes, UserError, CLI number types and output paths: imports nothing of ours
    ("maps",),
    ("planner", "localization", "controller", "sim"),  # peers: none imports another
    ("supervisor",),  # its CLI and benchmark run the simulator in a map's world
    ("stack",),  # assembles every layer
)
"""Bottom to top: a package may import only packages of lower layers."""

LAYER = {pkg: i for i, layer in enumerate(LAYERS) for pkg in layer}


@dataclass(frozen=True)
class Import:
    """One import of a module of ours, at `path` (relative to the repository) line `line`."""

    path: Path
    line: int
    module: str

    @property
    def source(self) -> str:
        return self.path.parts[0]

    @property
    def target(self) -> str:
        return self.module.split(".")[0]

    def __str__(self) -> str:
        return f"{self.path}:{self.line} imports {self.module}"


def _literal(node: ast.AST) -> str | None:
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def imported_names(tree: ast.AST) -> Iterator[tuple[int, str]]:
    """(line, module name) of every absolute import in `tree`, at any depth."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module
        elif isinstance(node, ast.Call) and node.args and (name := _literal(node.args[0])):
            func = node.func
            if (isinstance(func, ast.Name) and func.id in ("__import__", "import_module")) or (
                    isinstance(func, ast.Attribute) and func.attr == "import_module"):
                yield node.lineno, name
        elif (isinstance(node, ast.Assign) and isinstance(node.value, ast.Dict)
              and any(isinstance(t, ast.Name) and t.id == "_LAZY" for t in node.targets)):
            for value in node.value.values:
                if name := _literal(value):
                    yield value.lineno, name


def imports_in(path: Path, source: str) -> list[Import]:
    """The imports of packages of ours in the module at `path` (relative to the repository) with text `source`."""
    return [Import(path, line, name) for line, name in imported_names(ast.parse(source, filename=str(path)))
            if name.split(".")[0] in LAYER]


@cache
def our_imports() -> tuple[Import, ...]:
    """Every import of a package of ours by a module of ours."""
    out: list[Import] = []
    for pkg in LAYER:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            out += imports_in(path.relative_to(ROOT), path.read_text(encoding="utf-8"))
    return tuple(out)


def upward(imports: Iterable[Import]) -> list[str]:
    """One line for each import of a package of the importer's own or a higher layer."""
    out = []
    for imp in imports:
        if imp.target != imp.source and LAYER[imp.target] >= LAYER[imp.source]:
            lower = ", ".join(p for layer in LAYERS[:LAYER[imp.source]] for p in layer) or "nothing of ours"
            out.append(f"{imp}: {imp.source} (layer {LAYER[imp.source]}) may import only {lower}; "
                       f"{imp.target} is layer {LAYER[imp.target]}")
    return out


def package_cycles(imports: Iterable[Import]) -> list[str]:
    """One line for each cycle of imports between packages, with one import that makes each step."""
    first: dict[tuple[str, str], Import] = {}
    for imp in imports:
        if imp.target != imp.source:
            first.setdefault((imp.source, imp.target), imp)
    out = []
    for found in nx.simple_cycles(nx.DiGraph(list(first))):
        i = found.index(min(found, key=lambda p: (LAYER[p], p)))
        cycle = found[i:] + found[:i]  # from its lowest package, the same on every run
        steps = [first[a, b] for a, b in zip(cycle, [*cycle[1:], cycle[0]])]
        out.append(" -> ".join([*cycle, cycle[0]]) + " (" + "; ".join(map(str, steps)) + ")")
    return sorted(out)


def test_every_package_has_a_layer():
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")}
    assert packages == set(LAYER), f"packages without a layer: {sorted(packages - set(LAYER))}; " \
                                   f"layers naming no package: {sorted(set(LAYER) - packages)}"


def test_no_package_imports_its_own_or_a_higher_layer():
    bad = upward(our_imports())
    assert not bad, "imports against the layer order (bottom to top: " + \
        " < ".join("/".join(layer) for layer in LAYERS) + "):\n" + "\n".join(bad)


def test_no_import_cycles_between_packages():
    cycles = package_cycles(our_imports())
    assert not cycles, "import cycles between packages:\n" + "\n".join(cycles)


def test_the_checks_catch_a_local_upward_import_and_a_cycle():
    source = "import math\n\n\ndef f():\n    from stack.bus import Bus\n    return Bus\n"
    planted = imports_in(Path("controller/policy.py"), source)
    assert [str(i) for i in planted] == ["controller/policy.py:5 imports stack.bus"]
    [line] = upward(planted)
    assert line.startswith("controller/policy.py:5 imports stack.bus: controller (layer 2) may import only core, maps")
    peer = imports_in(Path("sim/env.py"), "import importlib\nimportlib.import_module('controller.policy')\n")
    assert len(upward(peer)) == 1
    back = imports_in(Path("stack/launch.py"), "from controller import Policy\n")
    assert package_cycles([*planted, *back]) == [
        "controller -> stack -> controller (controller/policy.py:5 imports stack.bus; "
        "stack/launch.py:1 imports controller)"]
