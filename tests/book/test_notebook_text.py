"""Cheap textual checks on every notebook of the book, on its sources and its stored outputs.

* no C0 control character (nor DEL) anywhere except the newline, and the tab
  only in code: a LaTeX command typed in a Python string without escaping
  (``"\\tau"`` written as ``"\tau"``) turns into a TAB, ``"\beta"`` into a
  backspace, and the page silently shows nonsense;
* code lines no longer than 88 characters, so that no code cell scrolls
  sideways in the HTML book;
* every ``{glue:text}`` (and ``{glue}``) key used in prose is glued (in the source or the stored outputs) by a code
  cell of the same notebook, or, written ``other.ipynb::key``, of that
  notebook (the introduction's too), so that each number in prose comes from
  the computation;
* a cell whose output is only pass/fail checks (every line ends in True or
  False) is a test for nbval, not reading matter: it is tagged ``remove-cell``
  (executed, and compared by nbval, but not shown);
* the introduction's chapter table lists every chapter of ``_toc.yml``.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = sorted((ROOT / "book").glob("*.ipynb"))
MAX_CODE_LINE = 88
# the chapters that are the book's model of a lesson hold their code lines to 80 characters
LESSON_PAGES = {"01_flow.ipynb", "02_lagrangian_chaos.ipynb", "03_control_problem.ipynb",
                "04_heuristics_pareto.ipynb", "05_tau_to_zero.ipynb", "06_q_learning.ipynb",
                "A2_paper_scale.ipynb", "A3_architecture.ipynb"}
MAX_LESSON_LINE = 80
# chapters whose code cells still have longer lines (edited on another branch); remove once they comply
LONG_LINES_PENDING = set()

CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")   # C0 controls and DEL, except \t (0x09) and \n (0x0a)
GLUE_ROLE = re.compile(r"\{glue(?::text|:any|:md)?\}`(?:([A-Za-z0-9_.-]+\.ipynb)::)?([A-Za-z0-9_]+)")
GLUE_CALL = re.compile(r"""glue\(\s*(?:f?["']([^"']+)["']|(\w+))""")
CHECK_LINE = re.compile(r"\b(True|False)\s*$")


def _cells(path):
    return json.loads(path.read_text(encoding="utf-8"))["cells"]


def _text(value) -> str:
    return "".join(value) if isinstance(value, list) else str(value)


def _outputs(cell):
    """The text of each output of a code cell (stream text, text/* and application/json-free data)."""
    for out in cell.get("outputs", []):
        if "text" in out:
            yield _text(out["text"])
        for mime, data in out.get("data", {}).items():
            if mime.startswith("text/"):
                yield _text(data)
        if out.get("output_type") == "error":
            yield "\n".join(out.get("traceback", []))


def _ids(paths):
    return [p.name for p in paths]


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 6


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_no_control_characters(path):
    bad = []
    for k, cell in enumerate(_cells(path)):
        source = _text(cell["source"])
        pattern = CONTROL if cell["cell_type"] == "code" else re.compile(CONTROL.pattern[:-1] + r"\t]")
        for m in pattern.finditer(source):
            bad.append(f"cell {k} ({cell['cell_type']}) source: {source[max(0, m.start() - 20):m.end() + 20]!r}")
        for text in _outputs(cell):
            for m in re.finditer(r"[\x00-\x08\x0b-\x1f\x7f]", text):
                bad.append(f"cell {k} output: {text[max(0, m.start() - 20):m.end() + 20]!r}")
    assert not bad, "\n".join(bad)


def test_no_control_characters_in_markdown_pages():
    for page in sorted((ROOT / "book").glob("*.md")):
        text = page.read_text(encoding="utf-8")
        assert not re.search(r"[\x00-\x09\x0b-\x1f\x7f]", text), page.name


CHECKED = [p for p in NOTEBOOKS if p.name not in LONG_LINES_PENDING]


@pytest.mark.parametrize("path", CHECKED, ids=_ids(CHECKED))
def test_code_lines_fit_the_page(path):
    long = [(k, len(line), line[:40]) for k, cell in enumerate(_cells(path)) if cell["cell_type"] == "code"
            for line in _text(cell["source"]).split("\n") if len(line) > MAX_CODE_LINE]
    assert not long, f"code lines longer than {MAX_CODE_LINE} characters (cell, length, start): {long}"


#: The most lines a code cell of a chapter may hold: a reader reads a cell at a glance, the orchestration
#: lives in the package.
MAX_CELL_LINES = 30


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_code_cells_are_read_at_a_glance(path):
    long = [(k, n) for k, cell in enumerate(c for c in _cells(path) if c["cell_type"] == "code")
            if (n := len(_text(cell["source"]).rstrip("\n").split("\n"))) > MAX_CELL_LINES]
    assert not long, f"code cells longer than {MAX_CELL_LINES} lines (code cell, lines): {long}"


LESSONS = [p for p in NOTEBOOKS if p.name in LESSON_PAGES]


@pytest.mark.parametrize("path", LESSONS, ids=_ids(LESSONS))
def test_lesson_code_lines_are_at_most_80_characters(path):
    long = [(k, len(line)) for k, cell in enumerate(_cells(path)) if cell["cell_type"] == "code"
            for line in _text(cell["source"]).split("\n") if len(line) > MAX_LESSON_LINE]
    assert not long, f"code lines longer than {MAX_LESSON_LINE} characters (cell, length): {long}"


def _glued(cells):
    """The keys glued by the code cells, and the patterns of the keys glued from f-strings; with the keys
    the stored outputs hold (a chapter is stored executed), so that a cell gluing a package function's dict
    of values under a prefix counts too."""
    glued, patterns = set(), []
    for c in cells:
        if c["cell_type"] != "code":
            continue
        glued.update(out["metadata"]["scrapbook"]["name"] for out in c.get("outputs", [])
                     if "scrapbook" in out.get("metadata", {}))
        for literal, _name in GLUE_CALL.findall(_text(c["source"])):
            if literal and "{" in literal:         # an f-string key: glue(f"ch_{x}", ...)
                pieces = re.split(r"\{[^}]*\}?", literal)   # the literal text between placeholders
                patterns.append(re.compile("[A-Za-z0-9_.]+".join(map(re.escape, pieces)) + "$"))
            elif literal:
                glued.add(literal)
            else:                                  # glue(key, ...) with a variable: the cell's string literals
                glued.update(re.findall(r"""["']([A-Za-z0-9_]+)["']""", _text(c["source"])))
    return glued, patterns


def _missing_glue(texts, cells):
    """The keys of glue roles in ``texts`` glued neither by ``cells`` nor by the notebook they name."""
    missing = []
    for doc, key in (m for text in texts for m in GLUE_ROLE.findall(text)):
        other = ROOT / "book" / doc if doc else None
        if other is not None and not other.exists():
            missing.append(f"{doc}::{key} (no such notebook)")
            continue
        glued, patterns = _glued(_cells(other) if other is not None else cells)
        if key not in glued and not any(p.match(key) for p in patterns):
            missing.append(f"{doc}::{key}" if doc else key)
    return sorted(missing)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_every_glued_key_in_prose_is_glued(path):
    cells = _cells(path)
    texts = [_text(c["source"]) for c in cells if c["cell_type"] == "markdown"]
    texts += [str(c.get("metadata", {}).get("mystnb", {}).get("figure", {}).get("caption", "")) for c in cells]
    missing = _missing_glue(texts, cells)
    assert not missing, f"keys used in prose but never glued: {missing}"


def test_every_glued_key_of_the_markdown_pages_is_glued():
    for page in sorted((ROOT / "book").glob("*.md")):
        missing = _missing_glue([page.read_text(encoding="utf-8")], [])
        assert not missing, f"{page.name}: keys used but never glued: {missing}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_pure_check_cells_are_hidden(path):
    shown = []
    for k, cell in enumerate(_cells(path)):
        if cell["cell_type"] != "code":
            continue
        lines = [line for text in _outputs(cell) for line in text.splitlines() if line.strip()]
        tags = set(cell.get("metadata", {}).get("tags", []))
        hidden = "remove-cell" in tags or {"remove-input", "remove-output"} <= tags
        if lines and all(CHECK_LINE.search(line) for line in lines) and not hidden:
            shown.append(k)
    assert not shown, f"cells that only print True/False checks but are shown in the HTML: {shown}"


def test_the_introduction_lists_every_chapter():
    toc = (ROOT / "_toc.yml").read_text(encoding="utf-8")
    files = re.findall(r"file:\s*book/(\S+)", toc)
    intro = (ROOT / "book" / "intro.md").read_text(encoding="utf-8")
    # a link is {doc}`file` or, with explicit link text, {doc}`text <file>`
    missing = [f for f in files if not re.search(r"\{doc\}`(?:[^`<]*<)?" + re.escape(f) + r">?`", intro)]
    assert files and not missing, f"chapters of _toc.yml missing from the introduction's table: {missing}"



def _code_cells(path):
    return [c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "code" and "".join(c["source"]).strip()]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_every_chapter_is_stored_executed(path):
    """The book renders the stored outputs (make test executes each chapter once, under nbval): every code cell
    must have been executed in order, and every cell that is not a pure definition or glue must show output."""
    cells = _code_cells(path)
    counts = [c.get("execution_count") for c in cells]
    assert all(isinstance(n, int) for n in counts), f"{path.name}: code cells without an execution count"
    assert counts == sorted(counts) and len(set(counts)) == len(counts), f"{path.name}: not executed top to bottom"
    with_output = sum(1 for c in cells if c.get("outputs"))
    assert with_output >= len(cells) // 3, f"{path.name}: only {with_output} of {len(cells)} code cells show output"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_nbval_markers_are_tags_not_visible_comments(path):
    for cell in _code_cells(path):
        assert "NBVAL_" not in "".join(cell["source"]), f"{path.name}: an nbval marker in a cell's code (use a tag)"


#: What a chapter may import of the package: the facade and the presentation layer (its widgets inside).
CHAPTER_IMPORTS = re.compile(r"^\s*(from|import)\s+lagpair(\.plots(\.\w+)*)?(\s|$|,)")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_chapters_import_only_the_facade_and_plots(path):
    # the chapters read the package through `lagpair` (its facade and layers as attributes) and lagpair.plots
    # (lagpair.plots.widgets too); a direct import of an inner module would tie a chapter to the layout
    bad = [(k, line.strip()) for k, cell in enumerate(_cells(path)) if cell["cell_type"] == "code"
           for line in _text(cell["source"]).split("\n")
           if re.match(r"^\s*(from|import)\s+lagpair\b", line) and not CHAPTER_IMPORTS.match(line)]
    assert not bad, f"imports of inner modules (cell, line): {bad}"
    assert CHAPTER_IMPORTS.match("from lagpair.plots import learning as plots")
    assert CHAPTER_IMPORTS.match("from lagpair.plots.widgets.static import static_learning_explorer")
    assert not CHAPTER_IMPORTS.match("from lagpair.control.learning import learn")
