"""The facade's names: each resolves, is documented in numpydoc form, and its examples run as written.

Every name that ``lagpair/__init__.py`` exports is what a first script meets; its docstring has a one-line
summary, a Parameters section (where it takes any), a Returns section and an Examples section whose
doctest runs here with the small budgets it states.  Examples that call the numba kernels (compiled on
first use) are marked slow.
"""
import doctest
import inspect
import re

import pytest

import lagpair
from lagpair.study.reproduce import PAPER_DATA

#: the examples that read the committed paper-scale studies (in the source tree, not in an installed package)
COMMITTED = {"Study", "Study.load", "load_study"}
FAST = ["FlowParams", "ControlParams", "policies", "StudyConfig", "Study", "Study.load", "load_study",
        "register_envs"]
KERNELS = ["evaluate", "heuristic_study", "learn", "lyapunov_estimate", "run_study"]
NAMES = FAST + KERNELS


def _resolve(name: str):
    obj = lagpair
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


def _sections(doc: str) -> set:
    """The numpydoc section titles of ``doc``: a line followed by a line of dashes as long as it."""
    lines = inspect.cleandoc(doc).splitlines()
    return {a.strip() for a, b in zip(lines, lines[1:]) if b.strip() and set(b.strip()) == {"-"}
            and len(b.strip()) == len(a.strip())}


def _takes_parameters(obj) -> bool:
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return False
    return any(p.name not in ("self", "cls") for p in signature.parameters.values())


def test_the_facade_exports_exactly_these_names():
    # every name of the facade but the layers themselves and the version is checked below
    layers = {"model", "control", "chaos", "study", "analyses", "envs", "plots", "extensions", "conventions"}
    assert set(lagpair.__all__) - layers - {"__version__"} == {n.split(".")[0] for n in NAMES}


@pytest.mark.parametrize("name", NAMES)
def test_every_name_resolves_and_is_documented(name):
    obj = _resolve(name)
    doc = inspect.getdoc(obj)
    assert doc, f"{name} has no docstring"
    summary = doc.splitlines()[0]
    assert summary.strip() and len(summary) <= 120, f"{name}: the first line is not a one-line summary"
    sections = _sections(doc)
    assert "Examples" in sections, f"{name}: no Examples section"
    if inspect.ismodule(obj):
        assert "Routine listings" in sections, f"{name}: a module lists its routines"
        return
    assert "Returns" in sections, f"{name}: no Returns section"
    if _takes_parameters(obj):
        assert "Parameters" in sections, f"{name}: no Parameters section"


@pytest.mark.parametrize("name", NAMES)
def test_every_parameter_is_documented(name):
    obj = _resolve(name)
    if inspect.ismodule(obj) or not _takes_parameters(obj):
        return
    doc = inspect.getdoc(obj)
    block = doc.split("Parameters\n----------\n", 1)[1]
    block = re.split(r"\n\S[^\n]*\n-{3,}\n", block, maxsplit=1)[0]  # up to the next section
    documented = set()
    for line in block.splitlines():
        if line and not line[0].isspace():  # "name : type" or "a, b, c"
            documented.update(n.strip() for n in line.split(" : ")[0].split(","))
    wanted = {p.name for p in inspect.signature(obj).parameters.values()
              if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}
    assert wanted <= documented, f"{name}: parameters without an entry: {sorted(wanted - documented)}"


def _run_examples(name):
    obj = _resolve(name)
    finder = doctest.DocTestFinder(recurse=False)
    tests = [t for t in finder.find(obj, name, globs={}) if t.examples]
    assert tests, f"{name}: no doctest examples found"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in tests:
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed (output above)"


@pytest.mark.parametrize("name", FAST)
def test_the_examples_run(name):
    if name == "register_envs":
        pytest.importorskip("gymnasium")
    if name in COMMITTED and not (PAPER_DATA / "morl_tau0.3.npz").is_file():
        pytest.skip("the committed studies are not here (an installed package holds lagpair/ only)")
    _run_examples(name)


@pytest.mark.budget
@pytest.mark.parametrize("name", KERNELS)
def test_the_examples_that_run_the_kernels_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # anything an example writes stays in the test's folder
    _run_examples(name)
