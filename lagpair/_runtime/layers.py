"""The package's layers and its import graph, read from the source: which layer may import which.

:data:`LAYERS` is the one table of the layers, from the ground up; :func:`import_graph` parses every
module of the package (with :mod:`ast`, importing nothing) into the modules it imports, at any depth of
the file; :func:`layer_violations` and :func:`find_cycle` are what ``tests/package/test_imports.py``
asserts empty, and :func:`modules`, :func:`layer_imports` what the book's drawing of the layers
(:func:`lagpair.plots.architecture.layers_figure`) is computed from, so neither can go stale.
Pure standard library: nothing of the package is imported here.
"""
from __future__ import annotations

import ast
from pathlib import Path
from typing import NamedTuple

__all__ = ["PACKAGE", "LAYERS", "import_graph", "find_cycle", "layer_of", "layer_violations", "module_files",
           "Module", "modules", "layer_imports"]

#: The package's folder (``lagpair/``).
PACKAGE = Path(__file__).resolve().parents[1]

#: The layers, from the ground up.  A module may import modules of its own layer and of the layers listed for
#: it; so no layer imports one above it, and nothing below the presentation (plots, its widgets inside) imports
#: it.  The extensions (what the book adds to the paper's model) sit above the core (model, control, chaos),
#: which never sees them.
LAYERS = {
    "lagpair._runtime": set(),
    "lagpair.conventions": {"lagpair._runtime"},
    "lagpair.model": {"lagpair._runtime", "lagpair.conventions"},
    "lagpair.control": {"lagpair._runtime", "lagpair.conventions", "lagpair.model"},
    "lagpair.chaos": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control"},
    "lagpair.extensions": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                           "lagpair.chaos"},
    "lagpair.study": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control", "lagpair.chaos",
                      "lagpair.extensions"},
    "lagpair.analyses": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                         "lagpair.chaos", "lagpair.extensions", "lagpair.study"},
    "lagpair.envs": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                     "lagpair.extensions", "lagpair.study"},
    "lagpair.__main__": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                         "lagpair.chaos", "lagpair.extensions", "lagpair.study", "lagpair.analyses", "lagpair.envs"},
    "lagpair.plots": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                      "lagpair.chaos", "lagpair.extensions", "lagpair.study", "lagpair.analyses"},
}


def _module_name(path: Path, package: Path) -> str:
    parts = (package.name,) + path.relative_to(package).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def module_files(package: Path = PACKAGE) -> dict:
    """Module name (``lagpair.model.flow``; a package by its ``__init__.py``) -> its file, sorted by name."""
    return dict(sorted((_module_name(p, package), p) for p in Path(package).rglob("*.py")))


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute name of ``from <level dots><name> import ...`` written in ``module``."""
    if level == 0:
        return name or ""
    base = module.split(".")
    base = base if is_package else base[:-1]  # a package's own dot is the package; a module's is its parent
    if level > 1:
        base = base[:-(level - 1)]
    return ".".join(base + ([name] if name else []))


def import_graph(package: Path = PACKAGE) -> dict:
    """Module -> the package's modules it imports, at any depth of the file (function-level imports too).

    ``from . import x`` counts as an import of the submodule ``x`` where there is one, else of the package.
    Importing a submodule imports its parents too, but the parents' ``__init__`` is left out as a target:
    lagpair/__init__.py imports no module of the package but the numba-cache fallback (the test checks
    it), so it closes no circle.
    """
    package = Path(package)
    files = module_files(package)
    graph = {}
    for module, path in files.items():
        is_package = path.name == "__init__.py"
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(module, is_package, node.level, node.module)
                names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in files else base for alias in node.names]
            for name in names:
                while name and name not in files:  # `import lagpair.model.flow.x` -> lagpair.model.flow
                    name = name.rpartition(".")[0]
                if name and name != package.name and name != module:
                    targets.add(name)
        graph[module] = targets
    return graph


def find_cycle(graph: dict):
    """One circle of ``graph`` as a list of modules (first = last), or None."""
    state = {}  # module -> 1 on the current path, 2 done
    path = []

    def visit(module):
        state[module] = 1
        path.append(module)
        for target in sorted(graph.get(module, ())):
            if state.get(target) == 1:
                return path[path.index(target):] + [target]
            if target not in state:
                found = visit(target)
                if found:
                    return found
        path.pop()
        state[module] = 2
        return None

    for module in sorted(graph):
        if module not in state:
            found = visit(module)
            if found:
                return found
    return None


def layer_of(module: str) -> str | None:
    """The layer of ``module`` (a key of :data:`LAYERS`), or None for the facade ``lagpair`` itself."""
    for name in LAYERS:
        if module == name or module.startswith(name + "."):
            return name
    return None


def layer_violations(graph: dict) -> list:
    """Every import (module, target) of ``graph`` that :data:`LAYERS` does not allow, sorted."""
    bad = []
    for module, targets in graph.items():
        here = layer_of(module)
        for target in targets:
            there = layer_of(target)
            if here is not None and there is not None and there != here and there not in LAYERS[here]:
                bad.append((module, target))
    return sorted(bad)


def layer_imports(graph: dict, within: bool = False) -> dict:
    """(importing layer, imported layer) -> how many imports (module, target) of ``graph`` cross between them.

    Imports inside one layer are counted (as (layer, layer)) only with ``within=True``; those of the facade
    ``lagpair`` never.
    """
    counts = {}
    for module, targets in graph.items():
        here = layer_of(module)
        for target in targets:
            there = layer_of(target)
            if here is not None and there is not None and (there != here or within):
                counts[here, there] = counts.get((here, there), 0) + 1
    return dict(sorted(counts.items()))


class Module(NamedTuple):
    """One module of the package as the source shows it: its name, layer, file, length and summary."""

    name: str
    layer: str | None
    path: Path
    lines: int
    summary: str  # the first line of its docstring ("" without one)


def modules(package: Path = PACKAGE) -> list:
    """Every module of the package as a :class:`Module`, sorted by name (a package's ``__init__`` too)."""
    out = []
    for name, path in module_files(package).items():
        text = path.read_text()
        doc = ast.get_docstring(ast.parse(text, str(path))) or ""
        out.append(Module(name, layer_of(name), path, len(text.splitlines()), doc.strip().split("\n")[0].strip()))
    return out
