"""lagpair.plots.scaling.scaling_table: the table of appendix A2, cell by cell from the simulated schedule."""
import pytest

from lagpair.plots.scaling import scaling_table
from lagpair.study import cluster


def _schedule():
    by_workers = {str(W): s for W, s in cluster.project(10.0, 100, 80.0, 14, 0.0).items()}
    return {"chunk_flows": 16_384, "workers": by_workers,
            "chunk_for_0.8": {"chunk_flows": 16_384, "workers": by_workers}}


def test_scaling_table_cells():
    t = scaling_table(_schedule(), workers=(10, 100))
    assert [r[:2] for r in t.rows] == [["16,384", "10"], ["16,384", "100"]]
    # 100 learning tasks of 10 s then 14 validation tasks of 80 s on 100 workers: 10 + 80 s, ideal
    # (1000 + 14 * 80) / 100 = 21.2 s, efficiency 21.2 / 90
    assert t.rows[1][2:] == [f"{90 / 60:.2f}", f"{90 / 60:.2f}", f"{21.2 / 60:.2f}", f"{21.2 / 90:.2f}"]
    assert t.header[0] == "chunk (flows)" and len(t.header) == 6


def test_scaling_table_refuses_unsimulated_workers():
    with pytest.raises(ValueError, match="^workers: "):
        scaling_table(_schedule(), workers=(7,))
    with pytest.raises(ValueError, match="^workers: "):
        scaling_table(_schedule(), workers=(0,))
