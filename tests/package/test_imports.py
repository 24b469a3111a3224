"""The package's imports: the layers, no circle between modules, a light facade, --help without numba.

The table of the layers and the parser of the import graph live in :mod:`lagpair._runtime.layers`
(the book's drawing of the layers reads the same table); this file asserts what they must show.
"""
import subprocess
import sys

import pytest

from lagpair._runtime.layers import PACKAGE, find_cycle, import_graph, layer_of, layer_violations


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


@pytest.mark.subprocess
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
    # the parser: a function-level relative import is an edge, and a circle is found and printed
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


def test_the_layer_table_imports_nothing_of_the_package():
    # the table and the parser are read by the tests and by the book's figure alike: plain stdlib
    assert import_graph()["lagpair._runtime.layers"] == set()


def test_the_package_init_imports_only_the_numba_cache_fallback():
    assert import_graph()["lagpair"] <= {"lagpair._runtime.numba_cache"}


@pytest.mark.subprocess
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
