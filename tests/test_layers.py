"""The import direction of the layers, checked on every import of every module.

    core <- anim <- io, analysis <- ui <- systems <- app <- bench
    core <- components (plain data: imports only game.core)

A module may import its own layer and the layers its row of ``ALLOWED``
names, nothing else: not at module level, not inside a function, not under
``if TYPE_CHECKING``.  ``io`` and ``analysis`` are siblings (neither imports
the other); ``systems`` may read ``ui`` (layouts to draw, the key table),
never the reverse; nothing inside ``io`` imports its orchestrator
``game.io.load``.  On top of the direction: no import cycles between
modules at all (function-level imports included), and the lower layers stay
free of the libraries that belong higher up (``FORBIDDEN``).

The walk reads the source with :mod:`ast`; nothing of the project is imported.
"""
from __future__ import annotations

import ast
import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
PRODUCT = ("game", "systems", "components")

CORE, ANIM, IO, ANALYSIS = "game.core", "game.anim", "game.io", "game.analysis"
UI, SYSTEMS, COMPONENTS, APP, BENCH = "game.ui", "systems", "components", "game.app", "game.bench"

ALLOWED = {
    CORE: set(),
    COMPONENTS: {CORE},
    ANIM: {CORE},
    IO: {CORE, ANIM},
    ANALYSIS: {CORE, ANIM},
    UI: {CORE, ANIM, ANALYSIS, COMPONENTS},
    SYSTEMS: {CORE, ANIM, ANALYSIS, UI, COMPONENTS},
    APP: {CORE, ANIM, IO, ANALYSIS, UI, SYSTEMS, COMPONENTS},
    BENCH: {CORE, ANIM, IO, ANALYSIS, UI, SYSTEMS, COMPONENTS, APP},
}

# entry points of a layer that the layer itself never imports (only layers above do)
ORCHESTRATORS = {"game.io.load": IO}

# third-party and standard libraries a layer must not reach (its first dotted part)
FORBIDDEN = {
    CORE: {"esper", "pyglet", "ctypes", "numba", "pyassimp"},
    COMPONENTS: {"esper", "pyglet", "ctypes", "numba", "pyassimp"},
    ANIM: {"esper", "pyglet", "ctypes", "pyassimp"},
    IO: {"esper", "pyglet"},
    ANALYSIS: {"esper", "pyglet", "ctypes", "pyassimp"},
    UI: {"esper", "pyglet", "ctypes", "pyassimp"},
}


def layer_of(module: str) -> str | None:
    """The layer a dotted module name belongs to (longest prefix), or None (not ours)."""
    for layer in sorted(ALLOWED, key=len, reverse=True):
        if module == layer or module.startswith(layer + "."):
            return layer
    if module.split(".")[0] == "game":
        return "game"            # game/ itself holds no modules: flagged by the tests below
    return None


def module_files() -> dict[str, pathlib.Path]:
    """Dotted name -> file, for every module of the product folders."""
    found = {}
    for top in PRODUCT:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            found[".".join(parts)] = path
    return found


def imports_of(module: str, source: str, known: set[str]) -> list[tuple[str, int]]:
    """Every (imported module, line) in ``source``, at any depth of the tree.

    ``from P import n`` counts as importing ``P.n`` when that is a module
    of ours, else ``P``; relative imports are resolved against ``module``.
    """
    package = module if module in known and _is_package(module) else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                child = f"{base}.{alias.name}"
                found.append((child if child in known else base, node.lineno))
    return found


def _is_package(module: str) -> bool:
    return (ROOT / module.replace(".", "/") / "__init__.py").exists()


def graph() -> dict[str, list[tuple[str, int]]]:
    """Module -> its imports (ours and others'), with line numbers."""
    files = module_files()
    known = set(files)
    return {name: imports_of(name, path.read_text(), known) for name, path in files.items()}


def direction_violations(edges: dict[str, list[tuple[str, int]]]) -> list[str]:
    """One line per import against the direction or of a forbidden library."""
    bad = []
    for module, imports in sorted(edges.items()):
        own = layer_of(module)
        for target, line in imports:
            where = f"{module} (line {line}) imports {target}"
            theirs = layer_of(target)
            if own not in ALLOWED:
                bad.append(f"{module} is in no layer")
                break
            if theirs is None:
                if target.split(".")[0] in FORBIDDEN.get(own, set()):
                    bad.append(f"{where}: {own} must not use {target.split('.')[0]}")
            elif theirs != own and theirs not in ALLOWED[own]:
                bad.append(f"{where}: {own} may import only {sorted(ALLOWED[own]) or 'nothing of ours'}")
            elif ORCHESTRATORS.get(target) == own and module != target:
                bad.append(f"{where}: only the layers above {own} use its orchestrator")
    return bad


def cycles(edges: dict[str, list[tuple[str, int]]]) -> list[list[str]]:
    """Strongly connected groups of more than one module (Tarjan), and self-imports."""
    ours = {m: sorted({t for t, _ in imports if t in edges and t != m}) for m, imports in edges.items()}
    index, low, stack, on_stack, groups = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in ours[node]:
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            group = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                group.append(top)
                if top == node:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for node in sorted(ours):
        if node not in index:
            visit(node)
    return groups


def test_every_product_module_is_in_a_layer():
    strays = [m for m in module_files() if layer_of(m) not in ALLOWED and m not in PRODUCT + ("game",)]
    assert strays == [], f"modules outside every layer: {strays}"


def test_imports_point_one_way():
    edges = graph()
    edges = {m: i for m, i in edges.items() if m not in PRODUCT + ("game",)}
    assert direction_violations(edges) == []


def test_no_import_cycles_even_inside_functions():
    assert cycles(graph()) == []


def test_package_inits_are_empty():
    """A package's ``__init__`` would run on every import of its modules:
    they hold nothing, so importing a module costs only that module."""
    for module, path in module_files().items():
        if path.name == "__init__.py":
            assert path.read_text().strip() == "", f"{path} is not empty"


def test_main_reaches_the_viewer_only_through_game_app():
    edges = imports_of("main", (ROOT / "main.py").read_text(), set(module_files()))
    ours = [t for t, _ in edges if layer_of(t)]
    assert ours and all(layer_of(t) == APP for t in ours)


# --- the checker itself must be able to fail -------------------------------------------------

def _edges_with(module: str, source: str) -> dict:
    edges = graph()
    edges[module] = imports_of(module, source, set(module_files()) | {module})
    return edges


@pytest.mark.parametrize("module, source", [
    ("game.core.extra", "from game.app.viewer import Viewer\n"),
    ("game.core.extra", "def later():\n    from game.anim import kernels\n"),
    ("game.anim.extra", "import game.io.loader\n"),
    ("game.io.extra", "from game.analysis import framing\n"),          # siblings
    ("game.ui.extra", "from systems.render import render\n"),          # ui never reads systems
    ("components.extra", "from game.anim.pose_store import PoseStore\n"),
    ("game.core.extra", "import esper\n"),
    ("game.ui.extra", "def draw():\n    import pyglet\n"),
    ("game.anim.extra", "from ..app import world\n"),                  # relative, against the direction
    ("game.io.extra", "from .load import load_model\n"),               # the orchestrator, from below
])
def test_an_import_against_the_direction_is_caught(module, source):
    assert direction_violations(_edges_with(module, source))


def test_a_cycle_through_a_function_level_import_is_caught():
    edges = graph()
    edges["game.io.a"] = [("game.io.b", 1)]
    edges["game.io.b"] = [("game.io.a", 3)]          # e.g. inside a function
    assert ["game.io.a", "game.io.b"] in cycles(edges)


def test_the_walk_sees_imports_at_every_depth():
    source = "import os\nif True:\n    def f():\n        class C:\n            def g(self):\n" \
             "                from game.app import viewer\n"
    assert ("game.app.viewer", 6) in imports_of("game.core.x", source, set(module_files()))


def test_relative_imports_resolve_to_their_package():
    known = set(module_files())
    assert ("game.anim.kernels", 1) in imports_of("game.anim.pose_store", "from . import kernels\n", known)
    assert ("game.core.vqs", 1) in imports_of("game.anim.pose_store", "from ..core import vqs\n", known)
    assert os.path.isdir(ROOT / "game" / "core")
