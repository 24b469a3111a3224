"""Tables of results for the book: a Markdown table in the HTML page, aligned plain text everywhere else.

A chapter that prints a table line by line overflows the page as soon as a row holds a few numbers with
their errors.  :class:`Table` holds the already formatted cells; Jupyter shows it as a Markdown table
(``_repr_markdown_``, rendered by the book, math included), while its ``repr`` is the same table as
aligned plain text (the caption wrapped at 88 characters), the output a terminal or nbval compares.
"""
from __future__ import annotations

import textwrap

__all__ = ["Table"]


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
        widths = [max(len(c) for c in column) for column in zip(self.header, *self.rows)]
        lines = ["  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in [self.header, *self.rows]]
        caption = [textwrap.fill(self.caption, width=88)] if self.caption else []
        return "\n".join(lines + caption)
