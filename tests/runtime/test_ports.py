"""The book and the tests do not depend on the machine's free ports.

``LocalCluster(dashboard_address=None)`` disables the dashboard but the scheduler still starts its HTTP server
on its default port 8787: with another cluster there, it warns on stderr, and the strict book build fails on
the warning.  ``dashboard_address=":0"`` asks for any free port.
"""
import re
import socket
import warnings
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[2]
CALL = re.compile(r"LocalCluster\(([^)]*)\)")


def _sources():
    """(name, text) of every notebook code cell and every Python file of the package and the tests."""
    for path in sorted((ROOT / "book").glob("*.ipynb")):
        for i, cell in enumerate(nbformat.read(path, as_version=4).cells):
            if cell.cell_type == "code":
                yield f"{path.name} cell {i}", cell.source
    for folder in ("lagpair", "tests", "benchmarks", "tools"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path.name != Path(__file__).name:
                yield str(path.relative_to(ROOT)), path.read_text()


def test_every_local_cluster_asks_for_a_free_dashboard_port():
    calls = [(name, args) for name, text in _sources() for args in CALL.findall(text)]
    # the demonstration A2 runs (lagpair.study.cluster.dask_matches_serial) is found
    assert any(name == str(Path("lagpair", "study", "cluster.py")) for name, _ in calls)
    for name, args in calls:
        assert 'dashboard_address=":0"' in args, f"{name}: LocalCluster({args}) may bind port 8787"


@pytest.mark.cluster
def test_local_cluster_with_port_8787_taken_warns_nothing():
    distributed = pytest.importorskip("distributed")
    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))
        holder.listen()
    except OSError:  # another process holds it already: the case itself
        pass
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cluster:
                assert cluster.scheduler_address
        messages = [str(w.message) for w in caught if not issubclass(w.category, ResourceWarning)]
        assert not any("already in use" in m for m in messages), messages
    finally:
        holder.close()
