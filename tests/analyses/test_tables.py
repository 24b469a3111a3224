"""lagpair.analyses.tables: the book's results tables, Markdown for the page and aligned text for nbval."""
import pytest

from lagpair.analyses.tables import Table, wrap_lines


def test_markdown_has_header_separator_and_rows():
    t = Table(["tau", "gain"], [[0.3, "0.12 +- 0.01"], ["1", "0.02 +- 0.01"]], caption="1000 flows")
    lines = t.markdown().split("\n")
    assert lines[0] == "| tau | gain |"
    assert lines[1] == "|---|---|"
    assert lines[2] == "| 0.3 | 0.12 +- 0.01 |"
    assert lines[-1] == "1000 flows" and lines[-2] == ""
    assert t._repr_markdown_() == t.markdown()


def test_pipes_in_cells_are_escaped():
    assert r"| a \| b |" in Table(["x"], [["a | b"]]).markdown()


def test_plain_text_is_aligned():
    text = repr(Table(["name", "value"], [["naive", "-0.581"], ["passive", "-1.422"]], caption="c"))
    lines = text.split("\n")
    assert lines[:3] == ["   name   value", "  naive  -0.581", "passive  -1.422"]
    assert lines[3] == "c"


def test_rows_must_match_the_header():
    with pytest.raises(ValueError, match="row 0 has 1 cells"):
        Table(["a", "b"], [["only one"]])


def test_a_long_caption_is_wrapped_in_plain_text_only():
    caption = "word " * 40
    t = Table(["a"], [["1"]], caption=caption.strip())
    assert max(len(line) for line in repr(t).split("\n")) <= 88
    assert t.markdown().endswith(caption.strip())


def test_wrap_lines_folds_only_long_lines_under_their_hanging_indent():
    short = "beta = 0.3   passive"
    long = "1. " + " ".join(f"word{k}" for k in range(40))
    named = "NAME     " + " ".join(f"w{k}" for k in range(40))
    text = wrap_lines("\n".join([short, long, named]), width=40)
    lines = text.split("\n")
    assert lines[0] == short
    assert max(len(line) for line in lines) <= 40
    assert lines[1].startswith("1. word0") and lines[2].startswith("   word")
    folded_named = [line for line in lines if line.startswith("NAME") or line.startswith("         w")]
    assert folded_named[0].startswith("NAME     w0") and len(folded_named) > 1
    # folding keeps every word, in order
    assert text.split() == "\n".join([short, long, named]).split()


def test_wrap_lines_reflow_joins_the_continuation_lines_of_an_entry():
    doc = "\n".join([
        "Title", "-----",
        "NAME     first line of the entry",
        "         continues here.",
        '         "item" (2) opens an item of its own',
        "OTHER    a second entry",
    ])
    lines = wrap_lines(doc, width=78, reflow=True).split("\n")
    assert lines == ["Title", "-----", "NAME     first line of the entry continues here.",
                     '         "item" (2) opens an item of its own', "OTHER    a second entry"]
    # without reflow the lines within the width are kept as they are
    assert wrap_lines(doc, width=78) == doc


@pytest.mark.parametrize("kwargs, name", [({"text": 3}, "text"), ({"text": "x", "width": 5}, "width"),
                                          ({"text": "x", "reflow": "yes"}, "reflow")])
def test_wrap_lines_refuses_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=f"^{name}:"):
        wrap_lines(**kwargs)


def test_a_wide_table_folds_its_widest_cells_in_plain_text():
    words = " ".join(f"word{k}" for k in range(30))
    t = Table(["module", "lines", "what it holds"], [["lagpair.analyses.knowledge", "989", words], ["x", "1", "y"]])
    lines = repr(t).split("\n")
    assert max(len(line) for line in lines) <= 88 and len(lines) > 3
    assert repr(t).split() == " ".join(["module lines what it holds", "lagpair.analyses.knowledge 989", words,
                                        "x 1 y"]).split()  # every word kept, in order
