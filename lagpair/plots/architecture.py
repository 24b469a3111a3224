"""The package's layers drawn from its own source: modules by layer, their sizes and the imports between layers.

Everything is read from the files by :mod:`lagpair._runtime.layers` (the table of the layers that
``tests/package/test_imports.py`` enforces, and the import graph parsed with :mod:`ast`), so the
drawing and the tables of the book's appendix on the architecture follow the code as it changes.
"""
from __future__ import annotations

import re
from pathlib import Path

import matplotlib.pyplot as plt
from matplotlib.patches import FancyBboxPatch, Rectangle

from lagpair._runtime import layers  # the layer table and the import graph, also for the appendix
from lagpair._runtime.checks import check_in_range, check_int, fail
from lagpair.analyses.tables import Table

__all__ = ["short_name", "plain", "layer_modules", "module_table", "layer_tables", "layers_figure"]

FACADE = "lagpair"

# the pale colour of each band, by the part of the package it belongs to
_GROUND, _CORE, _PROTOCOL, _FRONT = "#e6e6e6", "#dbe8f6", "#dff0d8", "#fbe5cf"
_COLOURS = {
    "lagpair._runtime": _GROUND, "lagpair.conventions": _GROUND,
    "lagpair.model": _CORE, "lagpair.control": _CORE, "lagpair.chaos": _CORE, "lagpair.extensions": "#e8e0f4",
    "lagpair.study": _PROTOCOL, "lagpair.analyses": _PROTOCOL, "lagpair.envs": _PROTOCOL,
    "lagpair.__main__": _FRONT, "lagpair.plots": _FRONT, FACADE: "#f3e3f3",
}


def short_name(name: str) -> str:
    """``lagpair.model.flow`` -> ``model.flow``; a layer's own name without the package (``model``)."""
    return name.partition(".")[2] or name


def layer_modules(package=None) -> dict:
    """Layer (a key of :data:`lagpair._runtime.layers.LAYERS`, ground first, then the facade ``lagpair``) ->
    its modules (:class:`lagpair._runtime.layers.Module`), a subpackage's ``__init__`` first."""
    package = layers.PACKAGE if package is None else Path(package)
    by_layer = {name: [] for name in [*layers.LAYERS, FACADE]}
    for module in layers.modules(package):
        by_layer[module.layer or FACADE].append(module)
    return by_layer


def _box_name(module, layer: str) -> str:
    if module.name == layer:
        return "__init__" if module.path.name == "__init__.py" else short_name(layer)
    return module.name[len(layer) + 1:]


def plain(summary: str) -> str:
    """A docstring's line as Markdown: ``:class:`~a.b.C``` -> ```a.b.C```, double backquotes -> single ones."""
    return re.sub(r":\w+:`~?([^`]+)`", r"`\1`", summary).replace("``", "`")


def _table(mods) -> Table:
    rows = [[f"`{m.name}`", f"{m.lines:,}", plain(m.summary)] for m in mods]
    total = sum(m.lines for m in mods)
    files = f"{len(rows)} file{'s' * (len(rows) != 1)}"
    return Table(["module", "lines", "what it holds"], rows, caption=f"{files}, {total:,} lines, read from the source.")


def module_table(layer: str, package=None) -> Table:
    """The modules of ``layer`` (``"model"`` or ``"lagpair.model"``) as a :class:`Table`: name, lines and what
    each holds (the first line of its docstring), the subpackage's ``__init__`` first."""
    layer = layer if layer.startswith("lagpair") else f"lagpair.{layer}"
    by_layer = layer_modules(package)
    if layer not in by_layer:
        fail("layer", f"must be one of {[short_name(n) for n in by_layer]}", layer)
    return _table(by_layer[layer])


def layer_tables(package=None) -> dict:
    """:func:`module_table` of every layer, keyed by its short name (``"model"``; the facade is ``"lagpair"``),
    the source read once."""
    return {short_name(layer): _table(mods) for layer, mods in layer_modules(package).items()}


def layers_figure(package=None, columns: int = 4, width: float = 7.0):
    """The layers as horizontal bands from the ground up, each module a box with its line count; on the
    right, how many imports go from the band's layer into each layer below it.

    The import grid has one row per layer and one column per layer that may be imported: a blue cell is
    a number of imports (module, target) the table :data:`~lagpair._runtime.layers.LAYERS` allows, the
    darker the more; a grey cell is an import the table forbids (a number in red would be a breach); the
    framed cell on the band's own layer counts the imports inside the layer.  The top band is the facade
    ``lagpair/__init__.py``, outside the layers.  ``package``: the package's folder (default: this one);
    ``columns``: boxes per row of a band; ``width``: the figure's width in inches (its height follows).
    """
    columns = check_int("columns", columns, 1, 12)
    width = check_in_range("width", width, 4.0, 20.0)
    package = layers.PACKAGE if package is None else Path(package)
    by_layer = layer_modules(package)
    graph = layers.import_graph(package)
    counts = layers.layer_imports(graph, within=True)
    targets = [name for name in layers.LAYERS if any(name in allowed for allowed in layers.LAYERS.values())]

    label_w, cell_w, row_h, pad, gap = 1.05, 0.2, 0.37, 0.1, 0.05
    grid_x = width - cell_w * len(targets) - 0.02
    box_x0, box_x1 = label_w, grid_x - 0.12
    box_w = (box_x1 - box_x0) / columns
    bands = []  # (layer, modules drawn, rows)
    for layer, mods in by_layer.items():
        drawn = [m for m in mods if m.path.name != "__init__.py"] or mods
        bands.append((layer, drawn, -(-len(drawn) // columns)))
    header = 0.85
    height = sum(rows * row_h + 2 * pad for _, _, rows in bands) + gap * (len(bands) - 1) + header

    fig = plt.figure(figsize=(width, height))
    ax = fig.add_axes([0, 0, 1, 1])
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_axis_off()
    top = max((n for n in counts.values()), default=1)
    y = 0.0
    for layer, drawn, rows in bands:
        band_h = rows * row_h + 2 * pad
        ax.add_patch(Rectangle((0.02, y), grid_x - 0.06, band_h, fc=_COLOURS.get(layer, "0.95"), ec="none"))
        name = "facade" if layer == FACADE else short_name(layer)
        lines = sum(m.lines for m in by_layer[layer])
        ax.text(0.1, y + band_h - 0.08, name, ha="left", va="top", fontsize=9.5, fontweight="bold")
        ax.text(0.1, y + band_h - 0.27, f"{len(drawn)} module{'s' * (len(drawn) > 1)}\n{lines:,} lines",
                ha="left", va="top", fontsize=7.5, color="0.3", linespacing=1.1)
        for k, module in enumerate(drawn):
            row, col = divmod(k, columns)
            bx = box_x0 + col * box_w
            by = y + band_h - pad - (row + 1) * row_h
            ax.add_patch(FancyBboxPatch((bx + 0.02, by + 0.025), box_w - 0.04, row_h - 0.05,
                                        boxstyle="round,pad=0,rounding_size=0.04", fc="white", ec="0.45", lw=0.6))
            ax.text(bx + box_w / 2, by + row_h * 0.64, _box_name(module, layer), ha="center", va="center",
                    fontsize=8)
            ax.text(bx + box_w / 2, by + row_h * 0.3, f"{module.lines:,}", ha="center", va="center",
                    fontsize=7.5, color="0.35")
        if layer != FACADE:
            for j, there in enumerate(targets):
                n = counts.get((layer, there), 0)
                cx, cy = grid_x + j * cell_w, y + band_h / 2 - cell_w / 2
                allowed = there in layers.LAYERS[layer]
                if there == layer:
                    fc, ec, colour = "white", "0.2", "0.2"
                elif allowed:
                    fc = plt.cm.Blues(0.12 + 0.6 * (n / top) ** 0.5) if n else "white"
                    ec, colour = "0.75", "white" if n / top > 0.45 else "black"
                else:
                    fc, ec, colour = "0.86", "0.86", "red"
                ax.add_patch(Rectangle((cx + 0.01, cy), cell_w - 0.02, cell_w, fc=fc, ec=ec, lw=0.6))
                if n:
                    ax.text(cx + cell_w / 2, cy + cell_w / 2, str(n), ha="center", va="center", fontsize=7,
                            color=colour)
        y += band_h + gap
    for j, there in enumerate(targets):
        ax.text(grid_x + (j + 0.5) * cell_w, height - header + 0.05, short_name(there), rotation=90,
                ha="center", va="bottom", fontsize=7.5)
    ax.text(grid_x - 0.08, height - header + 0.05, "imports\ninto", ha="right", va="bottom", fontsize=7.5,
            color="0.3", linespacing=1.0)
    ax.text(box_x0, height - 0.12, "each box: a module and its lines of code", ha="left", va="top",
            fontsize=9)
    return fig
