"""lagpair.analyses.tables: the book's results tables, Markdown for the page and aligned text for nbval."""
import pytest

from lagpair.analyses.tables import Table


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
