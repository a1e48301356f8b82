"""Import layers: no package of ours imports a package of its own or a higher layer, and no packages import
each other in a cycle.

Every .py file of every package is parsed with `ast` (nothing is imported). Each `import x` and
`from x import ...` counts, function-local ones too, as do `importlib.import_module("x")` and
`__import__("x")` with a literal name and the module names of a package's lazy `_LAZY` table. Only
packages are layered; inside one package the modules may import each other, but not in a cycle: every
import counts there too (function-local ones, `import_module`, `_LAZY` tables), except those under
`if TYPE_CHECKING:`, which never run. A cycle hidden behind a function-local import is broken by moving
what both modules share to one they can both import. A package split into parts (`SUBLAYERS`: `stack`'s
sub-packages) is layered inside too: each of its modules is in one part, and imports modules of its own
part or of lower parts only (every import counts, `if TYPE_CHECKING:` ones too, as between packages).
The order, and what each package and part imports: docs/architecture.md, "Import direction".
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


def type_checking_only(tree: ast.AST) -> frozenset[int]:
    """The ids of the nodes under `if TYPE_CHECKING:` (or `typing.TYPE_CHECKING`) in `tree`."""
    out: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and (
                (isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING")
                or (isinstance(node.test, ast.Attribute) and node.test.attr == "TYPE_CHECKING")):
            out.update(id(inner) for stmt in node.body for inner in ast.walk(stmt))
    return frozenset(out)


def imported_names(tree: ast.AST, skip: frozenset[int] = frozenset()) -> Iterator[tuple[int, str]]:
    """(line, module name) of every absolute import in `tree`, at any depth (but the nodes in `skip`)."""
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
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


KNOWN_MODULE_CYCLES: frozenset[frozenset[str]] = frozenset()
"""Module cycles inside a package still to be broken (each as the set of its modules): none."""


def module_name(path: Path) -> str:
    """`stack/runtime/nodes/camera.py` -> `stack.runtime.nodes.camera`; a package's `__init__.py` -> the package."""
    parts = path.with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def our_modules() -> frozenset[str]:
    return frozenset(module_name(p.relative_to(ROOT)) for pkg in LAYER for p in (ROOT / pkg).rglob("*.py"))


def module_imports(path: Path, source: str, modules: frozenset[str], *, type_checking: bool = False) -> list[Import]:
    """The imports of modules of its own package by the module at `path` with text `source`, each named by
    the module it loads (`from pkg import mod` loads `pkg.mod`; `from pkg.mod import name` loads `pkg.mod`),
    those under `if TYPE_CHECKING:` left out (`type_checking=True`: counted too)."""
    tree = ast.parse(source, filename=str(path))
    skip = frozenset() if type_checking else type_checking_only(tree)
    froms = [node for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and id(node) not in skip
             and node.level == 0 and node.module]
    names = list(imported_names(tree, skip | {id(node) for node in froms}))
    names += [(node.lineno, f"{node.module}.{alias.name}" if f"{node.module}.{alias.name}" in modules else node.module)
              for node in froms for alias in node.names]
    me, out = module_name(path), []
    for line, name in names:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        if name and name != me and name.split(".")[0] == path.parts[0]:
            out.append(Import(path, line, name))
    return sorted(set(out), key=lambda i: (i.line, i.module))


@cache
def our_module_imports(type_checking: bool = False) -> tuple[Import, ...]:
    modules, out = our_modules(), []
    for pkg in LAYER:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            out += module_imports(path.relative_to(ROOT), path.read_text(encoding="utf-8"), modules,
                                  type_checking=type_checking)
    return tuple(out)


def module_cycles(imports: Iterable[Import], known: frozenset[frozenset[str]] = frozenset()) -> list[str]:
    """One line for each group of modules that import each other in a cycle (a strongly connected
    component of the import graph), with the imports between them; groups in `known` left out."""
    graph = nx.DiGraph()
    lines: dict[tuple[str, str], list[Import]] = {}
    for imp in imports:
        src = module_name(imp.path)
        graph.add_edge(src, imp.module)
        lines.setdefault((src, imp.module), []).append(imp)
    out = []
    for group in nx.strongly_connected_components(graph):
        if len(group) > 1 and frozenset(group) not in known:
            steps = [str(i) for (a, b), imps in sorted(lines.items()) if a in group and b in group for i in imps]
            out.append(" <-> ".join(sorted(group)) + " (" + "; ".join(steps) + ")")
    return sorted(out)


SUBLAYERS: dict[str, tuple[tuple[str, ...], ...]] = {
    "stack": (
        ("stack.runtime",),  # the running stack: messages, keys, the bus and its security, nodes, launcher
        ("stack.experiments",),  # evaluation, reproduction, ladder, figures, benchmarks: they drive the runtime
        ("stack.apps",),  # what users start (run, goto, teleop, replay, demo, console); registers `bench`
        ("stack.cli", "stack"),  # `decision-nav`, which collects every subcommand; `stack`: the package itself
    ),
}
"""Inside a package split into parts, bottom to top: a module may import only modules of its own part or of
a lower layer of parts (peers in one layer: neither imports the other). A part is a sub-package (every
module under it) or one module (`stack.cli`; the package's own `__init__`, `stack`)."""


def part_of(module: str) -> str | None:
    """The part of its package's `SUBLAYERS` that `module` is in; None: in none (or its package has none)."""
    pkg = module.split(".")[0]
    for layer in SUBLAYERS.get(pkg, ()):
        for part in layer:
            if module == part or (part != pkg and module.startswith(part + ".")):
                return part
    return None


def sublayer(part: str) -> int:
    return next(i for i, layer in enumerate(SUBLAYERS[part.split(".")[0]]) if part in layer)


def sub_upward(imports: Iterable[Import]) -> list[str]:
    """One line for each import, inside a package with `SUBLAYERS`, of a module of another part of the
    importer's own or a higher layer of parts."""
    out = []
    for imp in imports:
        source, target = part_of(module_name(imp.path)), part_of(imp.module)
        if source is None or target is None or source == target or sublayer(target) < sublayer(source):
            continue
        layers = SUBLAYERS[imp.source]
        lower = ", ".join(p for layer in layers[:sublayer(source)] for p in layer) or f"no other part of {imp.source}"
        out.append(f"{imp}: {source} (layer {sublayer(source)} of {imp.source}) may import only {lower}; "
                   f"{target} is layer {sublayer(target)}")
    return out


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


def test_no_import_cycles_between_modules_of_a_package():
    cycles = module_cycles(our_module_imports(), KNOWN_MODULE_CYCLES)
    assert not cycles, "import cycles between modules (function-local imports count):\n" + "\n".join(cycles)


def test_the_known_module_cycles_are_still_there():
    """A known cycle that has been broken leaves the list."""
    found = {frozenset(c.split(" (")[0].split(" <-> ")) for c in module_cycles(our_module_imports())}
    assert not KNOWN_MODULE_CYCLES - found, f"broken, drop from KNOWN_MODULE_CYCLES: {KNOWN_MODULE_CYCLES - found}"


def test_every_module_of_a_split_package_is_in_one_of_its_parts():
    for pkg, layers in SUBLAYERS.items():
        modules = {m for m in our_modules() if m.split(".")[0] == pkg}
        outside = sorted(m for m in modules if part_of(m) is None)
        assert not outside, f"modules of {pkg} in none of its parts (SUBLAYERS): {outside}"
        parts = [p for layer in layers for p in layer]
        assert len(parts) == len(set(parts)), f"a part of {pkg} is in two layers: {parts}"
        missing = sorted(p for p in parts if p not in modules)
        assert not missing, f"parts of {pkg} in SUBLAYERS that are no module or package: {missing}"


def test_no_module_imports_a_part_of_its_own_or_a_higher_sublayer():
    bad = sub_upward(our_module_imports(type_checking=True))
    assert not bad, "imports against the order of the parts of a package (bottom to top: " + "; ".join(
        f"{pkg}: " + " < ".join("/".join(layer) for layer in layers) for pkg, layers in SUBLAYERS.items()
    ) + "):\n" + "\n".join(bad)


def test_the_sublayer_check_catches_a_local_or_type_checking_import_up_and_a_flat_module():
    modules = our_modules()
    local = module_imports(Path("stack/runtime/launch.py"),
                           "def f():\n    from stack.apps.console.server import launcher_console\n", modules)
    [line] = sub_upward(local)
    assert line == ("stack/runtime/launch.py:2 imports stack.apps.console.server: stack.runtime (layer 0 of stack) "
                    "may import only no other part of stack; stack.apps is layer 2")
    top = module_imports(Path("stack/runtime/split.py"), "from stack import cli\n", modules)
    assert [i.module for i in top] == ["stack.cli"] and len(sub_upward(top)) == 1
    typing_only = "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n    from stack.apps.demo import Trace\n"
    path = Path("stack/experiments/evaluate.py")
    assert module_imports(path, typing_only, modules) == []
    assert len(sub_upward(module_imports(path, typing_only, modules, type_checking=True))) == 1
    down = module_imports(Path("stack/apps/commands.py"), "from stack.experiments import bench\n"
                          "from stack.runtime.bus import Bus\n", modules)
    assert [i.module for i in down] == ["stack.experiments.bench", "stack.runtime.bus"] and sub_upward(down) == []
    assert part_of("stack.runtime.nodes.camera") == "stack.runtime" and part_of("stack") == "stack"
    assert part_of("stack.launch") is None  # a flat module again: in no part
    assert part_of("controller.policy") is None


def test_the_module_check_catches_a_hidden_cycle_and_skips_type_checking():
    modules = our_modules() | {"controller.planted"}
    hidden = module_imports(Path("controller/planted.py"),
                            "def f():\n    from controller import policy\n    return policy\n", modules)
    back = module_imports(Path("controller/policy.py"), "from controller.planted import f\n", modules)
    assert [str(i) for i in hidden] == ["controller/planted.py:2 imports controller.policy"]
    assert module_cycles([*our_module_imports(), *hidden, *back]) == [
        "controller.planted <-> controller.policy (controller/planted.py:2 imports controller.policy; "
        "controller/policy.py:1 imports controller.planted)"]
    typing_only = module_imports(Path("controller/policy.py"), "from typing import TYPE_CHECKING\n\n"
                                 "if TYPE_CHECKING:\n    from controller.planted import f\n", modules)
    assert typing_only == []
    lazy = module_imports(Path("maps/__init__.py"), "_LAZY = {'CampusMap': 'maps.model'}\n", our_modules())
    assert [i.module for i in lazy] == ["maps.model"]


def test_the_checks_catch_a_local_upward_import_and_a_cycle():
    source = "import math\n\n\ndef f():\n    from stack.runtime.bus import Bus\n    return Bus\n"
    planted = imports_in(Path("controller/policy.py"), source)
    assert [str(i) for i in planted] == ["controller/policy.py:5 imports stack.runtime.bus"]
    [line] = upward(planted)
    assert line.startswith("controller/policy.py:5 imports stack.runtime.bus: controller (layer 2) may import only core, maps")
    peer = imports_in(Path("sim/env.py"), "import importlib\nimportlib.import_module('controller.policy')\n")
    assert len(upward(peer)) == 1
    back = imports_in(Path("stack/runtime/launch.py"), "from controller import Policy\n")
    assert package_cycles([*planted, *back]) == [
        "controller -> stack -> controller (controller/policy.py:5 imports stack.runtime.bus; "
        "stack/runtime/launch.py:1 imports controller)"]
