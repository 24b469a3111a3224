"""Tables of results for the book: a Markdown table in the HTML page, aligned plain text everywhere else.

A chapter that prints a table line by line overflows the page as soon as a row holds a few numbers with
their errors.  :class:`Table` holds the already formatted cells; Jupyter shows it as a Markdown table
(``_repr_markdown_``, rendered by the book, math included), while its ``repr`` is the same table as
aligned plain text (the caption wrapped at 88 characters), the output a terminal or nbval compares.

:func:`wrap_lines` is the same care for printed reports: it folds every line longer than the page's text
column (78 characters) under its own hanging indent, so that no printed line scrolls sideways.

:class:`Prose` is a generated phrase or list (a clause of a sentence, "0.3, 0.5"): a ``str`` that Jupyter
shows, and a chapter glues, as Markdown.
"""
from __future__ import annotations

import re
import textwrap

from lagpair._runtime.checks import check_int, check_text, fail

__all__ = ["Prose", "Table", "listed", "wrap_lines", "WIDTH"]

#: the characters of a printed line that the book's HTML column shows without scrolling
WIDTH = 78
#: The widest line of a table's plain text (what a terminal and nbval show; the page renders the Markdown).
PLAIN_WIDTH = 88
#: The narrowest a column of a table's plain text is folded to.
MIN_COLUMN = 8

# a line's hanging indent: its leading blanks, then a list mark ("1. ", "- ") or a name column ("NAME   ")
_HANG = re.compile(r"^( *)(\d+\. |- |\S+ {2,})?")
# an item named by a quoted word, as a docstring lists the values of a choice: '"fine" (64) ...'
_ITEM = re.compile(r'"[^"]+" \(')
# an underline of a section title
_RULE = re.compile(r"^ *([-=~])\1{2,} *$")


class Prose(str):
    """Generated text for a page: a ``str`` whose Markdown form is itself, so that a chapter glues it as Markdown
    (``{glue:md}``) and prints it as text."""

    def _repr_markdown_(self) -> str:
        return str(self)


def listed(values, none: str = "none") -> Prose:
    """``values`` (numbers: betas, decision times, states) as one phrase, "0.3, 0.45, 0.5" (each in the shortest
    form, ``:g``), or ``none`` when there are none."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        fail("values", "must be a list of numbers", values)
    none = check_text("none", none)
    return Prose(", ".join(f"{v:g}" for v in values) or none)


class Table:
    """A table of formatted cells: ``Table(["tau", "gain"], [["0.3", "0.12 +- 0.01"]], caption="...")``.

    header : the column titles; rows : one sequence of cells per row, each as long as the header (cells
    are turned into strings with ``str``); caption : an optional line shown under the table (the budget,
    seed and error convention of its numbers).
    """

    def __init__(self, header, rows, caption: str | None = None):
        self.header = [str(h) for h in header]
        self.rows = [[str(cell) for cell in row] for row in rows]
        for k, row in enumerate(self.rows):
            if len(row) != len(self.header):
                raise ValueError(f"row {k} has {len(row)} cells, the header {len(self.header)}")
        self.caption = caption

    def markdown(self) -> str:
        """The table in Markdown (pipe table), with ``|`` inside cells escaped, and the caption below it."""
        def line(cells):
            return "| " + " | ".join(c.replace("|", r"\|") for c in cells) + " |"

        lines = [line(self.header), "|" + "|".join("---" for _ in self.header) + "|"]
        lines += [line(row) for row in self.rows]
        text = "\n".join(lines)
        return text + (f"\n\n{self.caption}" if self.caption else "")

    def _repr_markdown_(self) -> str:
        return self.markdown()

    def __repr__(self) -> str:
        """Aligned plain text at most ``PLAIN_WIDTH`` characters wide: where the columns do not fit, the widest
        is narrowed (down to ``MIN_COLUMN``) and its cells folded at blanks onto more lines of the row."""
        rows = [self.header, *self.rows]
        widths = [max(len(c) for c in column) for column in zip(*rows)]
        while sum(widths) + 2 * (len(widths) - 1) > PLAIN_WIDTH and max(widths) > MIN_COLUMN:
            widths[widths.index(max(widths))] -= 1
        lines = []
        for row in rows:
            parts = [textwrap.wrap(c, w) or [""] if len(c) > w else [c] for c, w in zip(row, widths)]
            for k in range(max(len(p) for p in parts)):
                lines.append("  ".join((p[k] if k < len(p) else "").rjust(w) for p, w in zip(parts, widths)))
        caption = [textwrap.fill(self.caption, width=PLAIN_WIDTH)] if self.caption else []
        return "\n".join(lines + caption)


def _hang(line: str, deeper: int) -> tuple[int, bool]:
    """The column a line's continuation starts at, and whether the line opens a list item or a name entry."""
    lead, mark = _HANG.match(line).groups()
    if mark:
        return len(lead) + len(mark), True
    return len(lead) + deeper, bool(_ITEM.match(line[len(lead):]))


def wrap_lines(text: str, width: int = WIDTH, reflow: bool = False) -> str:
    """``text`` with every line longer than ``width`` folded at blanks (``textwrap.fill``), the continuation
    lines indented under the line's hanging indent: its leading blanks, then, after a list mark ("1. ",
    "- ") or a name column (a word and two or more blanks), the column where its text starts; a line
    without either is continued three blanks deeper.  Lines within ``width`` are kept as they are.

    reflow : also join each line with the lines after it that continue it (indented to its hanging
    column, not blank, not an underline, not opening an item of their own: a list mark, a name column
    or a quoted name such as ``"fine" (64)``) and fill the paragraph again, continuation lines at the
    column of the source's; for a document laid out as a list of names and descriptions (a docstring).
    width : an integer of at least 20.
    """
    text = check_text("text", text)
    width = check_int("width", width, minimum=20)
    if not isinstance(reflow, bool):
        fail("reflow", "must be True or False", reflow)
    paragraphs = []          # [first line, continuation column, [text of the joined lines]]
    for line in text.split("\n"):
        blank = not line.strip() or _RULE.match(line)
        if reflow and paragraphs and not blank and paragraphs[-1] is not None:
            column, opens = _hang(line, 0)
            lead = len(line) - len(line.lstrip(" "))
            if lead == paragraphs[-1][1] and not opens:
                paragraphs[-1][2].append(line.strip())
                continue
        if blank:
            paragraphs += [line, None]
            continue
        column = _hang(line, 0 if reflow else 3)[0]
        paragraphs.append([line, column, []])
    out = []
    for par in paragraphs:
        if par is None:
            continue
        if isinstance(par, str):
            out.append(par)
            continue
        first, column, rest = par
        line = " ".join([first.rstrip(), *rest])
        if len(line) <= width:
            out.append(line)
            continue
        if column > width // 2:
            column = 3
        out.append(textwrap.fill(line, width=width, subsequent_indent=" " * column,
                                 break_long_words=False, break_on_hyphens=False))
    return "\n".join(out)
