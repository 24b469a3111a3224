"""The drawing and the tables of the package's layers follow the source (lagpair.plots.architecture)."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from lagpair._runtime import layers  # noqa: E402
from lagpair.plots import architecture  # noqa: E402


def _package(tmp_path):
    """A toy package of two layers: lagpair/_runtime/a.py and lagpair/model/b.py importing it."""
    root = tmp_path / "lagpair"
    for folder, name, text in [("_runtime", "a", '"""Ground."""\n'),
                               ("model", "b", '"""Above.\n\nMore."""\nfrom lagpair._runtime import a\n')]:
        (root / folder).mkdir(parents=True)
        (root / folder / "__init__.py").write_text(f'"""The {folder} layer."""\n')
        (root / folder / f"{name}.py").write_text(text)
    (root / "__init__.py").write_text('"""Facade."""\n')
    return root


def test_the_toy_package_is_read_as_written(tmp_path):
    root = _package(tmp_path)
    graph = layers.import_graph(root)
    assert graph["lagpair.model.b"] == {"lagpair._runtime.a"}
    assert layers.layer_imports(graph) == {("lagpair.model", "lagpair._runtime"): 1}
    summaries = {m.name: (m.layer, m.lines, m.summary) for m in layers.modules(root)}
    assert summaries["lagpair.model.b"] == ("lagpair.model", 4, "Above.")
    assert summaries["lagpair"] == (None, 1, "Facade.")


def test_the_figure_draws_every_module_and_every_import(tmp_path):
    root = _package(tmp_path)
    fig = architecture.layers_figure(root)
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert "a" in texts and "b" in texts and "__init__" in texts  # the modules, and the facade's file
    assert "1" in texts  # the one import from model into _runtime
    plt.close(fig)


def test_every_module_of_the_package_says_what_it_holds():
    # the tables of the book's appendix are the modules' first docstring lines: none may be empty
    assert [m.name for m in layers.modules() if not m.summary] == []
    tables = architecture.layer_tables()
    assert set(tables) == {architecture.short_name(name) for name in layers.LAYERS} | {"lagpair"}
    assert len(tables["model"].rows) == len([m for m in layers.modules() if m.layer == "lagpair.model"])


def test_a_table_of_an_unknown_layer_is_refused():
    with pytest.raises(ValueError, match="layer"):
        architecture.module_table("physics")
    with pytest.raises(ValueError, match="columns"):
        architecture.layers_figure(columns=0)
