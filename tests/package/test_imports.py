"""The package's imports: the layers, no circle between modules, a light facade, --help without numba."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "lagpair"


def _module_name(path: Path) -> str:
    parts = ("lagpair",) + path.relative_to(PACKAGE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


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
    lagpair/__init__.py imports no module of the package (checked below), so it closes no circle.
    """
    files = {_module_name(p): p for p in package.rglob("*.py")}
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
                if name and name != "lagpair" and name != module:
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


#: The layers, from the ground up.  A module may import modules of its own layer and of the layers listed for
#: it; so no layer imports one above it, and nothing below the presentation (plots, widgets) imports it.
LAYERS = {
    "lagpair._runtime": set(),
    "lagpair.conventions": {"lagpair._runtime"},
    "lagpair.model": {"lagpair._runtime", "lagpair.conventions"},
    "lagpair.control": {"lagpair._runtime", "lagpair.conventions", "lagpair.model"},
    "lagpair.chaos": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control"},
    "lagpair.study": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control", "lagpair.chaos"},
    "lagpair.analyses": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                         "lagpair.chaos", "lagpair.study"},
    "lagpair.envs": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control", "lagpair.study"},
    "lagpair.__main__": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                         "lagpair.chaos", "lagpair.study", "lagpair.analyses", "lagpair.envs"},
    "lagpair.plots": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                      "lagpair.chaos", "lagpair.study", "lagpair.analyses"},
    "lagpair.widgets": {"lagpair._runtime", "lagpair.conventions", "lagpair.model", "lagpair.control",
                        "lagpair.chaos", "lagpair.study", "lagpair.analyses", "lagpair.plots"},
}


def layer_of(module: str) -> str | None:
    """The layer of ``module`` (a key of :data:`LAYERS`), or None for the facade ``lagpair`` itself."""
    for name in LAYERS:
        if module == name or module.startswith(name + "."):
            return name
    return None


def layer_violations(graph: dict) -> list:
    """Every import (module, target) of ``graph`` that :data:`LAYERS` does not allow."""
    bad = []
    for module, targets in graph.items():
        here = layer_of(module)
        for target in targets:
            there = layer_of(target)
            if here is not None and there is not None and there != here and there not in LAYERS[here]:
                bad.append((module, target))
    return sorted(bad)


def test_every_module_is_in_a_layer():
    assert [m for m in import_graph() if m != "lagpair" and layer_of(m) is None] == []


def test_no_layer_imports_one_it_may_not():
    assert layer_violations(import_graph()) == []
    # the rule itself: an analysis importing a figure module is caught
    assert layer_violations({"lagpair.analyses.claims": {"lagpair.plots.pareto"}}) == [
        ("lagpair.analyses.claims", "lagpair.plots.pareto")]


def test_the_package_has_at_most_twelve_entries_and_five_layers():
    entries = [p for p in PACKAGE.iterdir() if p.name != "__pycache__" and (p.suffix == ".py" or p.is_dir())]
    assert len(entries) <= 12, sorted(p.name for p in entries)
    assert sum(p.is_dir() for p in entries) >= 5


def test_the_facade_loads_no_heavy_dependency_and_little_code():
    # import lagpair and the core layers (model, control, chaos) without dask, Gymnasium, matplotlib or
    # ipywidgets; the facade itself loads almost nothing until a name is used
    code = ("import sys, lagpair\n"
            "light = sum(len(open(m.__file__).read().splitlines()) for n, m in list(sys.modules.items())\n"
            "            if n.startswith('lagpair') and getattr(m, '__file__', None))\n"
            "import lagpair.model.pair, lagpair.control.learning, lagpair.control.heuristics, lagpair.chaos.theory\n"
            "import lagpair.chaos.lyapunov\n"
            "heavy = [m for m in ('dask', 'distributed', 'gymnasium', 'matplotlib', 'ipywidgets') if m in sys.modules]\n"
            "print(light, heavy, lagpair.ControlParams.__name__, lagpair.policies.naive().shape)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    light, rest = proc.stdout.split(" ", 1)
    assert int(light) <= 5000
    assert rest.strip() == "[] ControlParams (16,)"


def test_the_graph_sees_imports_at_every_depth():
    # the test's own parser: a function-level relative import is an edge, and a circle is found and printed
    graph = import_graph()
    assert "lagpair.model.flow" in graph["lagpair.model.linear"]
    assert "lagpair.chaos.lyapunov" in graph["lagpair.__main__"]  # imported inside the subcommand's function
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_circle_in_the_package():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_validation_is_at_the_ground():
    # the validation layer takes plain values and imports no module of the package but the machine's resources
    # (its memory guard), which import none either
    graph = import_graph()
    assert graph["lagpair._runtime.checks"] <= {"lagpair._runtime.resources"}
    assert graph["lagpair._runtime.resources"] == set()


def test_the_package_init_imports_only_the_numba_cache_fallback():
    assert import_graph()["lagpair"] <= {"lagpair._runtime.numba_cache"}


@pytest.mark.parametrize("argv", [["--help"], ["study", "--help"], ["learn", "--help"], ["evaluate", "--help"],
                                  ["heuristics", "--help"], ["lyapunov", "--help"], ["reproduce", "--help"]])
def test_help_does_not_import_numba(argv):
    # what cli.py promises: --help answers without loading numba (nor the kernels)
    code = ("import runpy, sys\n"
            f"sys.argv = ['lagpair', *{argv!r}]\n"
            "try:\n"
            "    runpy.run_module('lagpair', run_name='__main__')\n"
            "except SystemExit as e:\n"
            "    assert e.code in (0, None), e.code\n"
            "print('numba' in sys.modules, 'lagpair.model.flow' in sys.modules)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "usage:" in proc.stdout
    assert proc.stdout.strip().splitlines()[-1] == "False False"
