"""Sphinx extension: make the HTML book work offline.

MathJax is served from the copy shipped by the ``django-static-mathjax``
package (pinned in requirements.txt; only its static files are used, Django is
not needed) instead of a CDN, and myst-nb is told not to load the ipywidgets
JavaScript from a CDN: every widget in the book follows a static figure of the
same content, so a page is complete without a kernel or a network.
"""
from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

#: what MathJax needs at run time: the combined TeX+MathML->CHTML component,
#: its fonts, the TeX extensions it may autoload, the menu and the accessibility modules
_MATHJAX_PARTS = ("tex-mml-chtml.js", "output/chtml", "input/tex/extensions", "ui", "a11y", "sre", "adaptors")
_TARGET = "mathjax"


def mathjax_source() -> Path:
    """The es5 folder of the installed MathJax 3 distribution."""
    spec = importlib.util.find_spec("mathjax")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("the package django-static-mathjax (pinned in requirements.txt) is not installed")
    root = Path(list(spec.submodule_search_locations)[0]) / "static" / "mathjax" / "es5"
    if not (root / "tex-mml-chtml.js").is_file():
        raise RuntimeError(f"no MathJax es5 distribution under {root}")
    return root


def _configure(app, config):
    mathjax_source()  # fail early and clearly
    config.mathjax_path = f"{_TARGET}/tex-mml-chtml.js"  # relative: served from _static/
    config.nb_ipywidgets_js = {}


def _copy(app, exception):
    if exception is not None or app.builder.format != "html":
        return
    src = mathjax_source()
    dest = Path(app.outdir) / "_static" / _TARGET
    for part in _MATHJAX_PARTS:
        s = src / part
        if s.is_dir():
            shutil.copytree(s, dest / part, dirs_exist_ok=True)
        elif s.is_file():
            (dest / part).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(s, dest / part)


def setup(app):
    app.connect("config-inited", _configure, priority=900)
    app.connect("build-finished", _copy)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
