"""The paper-scale files of the book (book/data/paper/, from `lagpair reproduce --scale paper`) came from this code.

A slice of the tau = 0.3 study is recomputed and compared bit for bit: two learning runs (their full results,
through the SHA-256 digest stored per run, and their policies) and their policies at two betas on the flows of
the first selection task; the heuristics file must hold the very moments the studies hold at the same tau.
"""
from pathlib import Path

import numpy as np
import pytest

from lagpair.config import StudyConfig
from lagpair.study import Study
from lagpair.protocol import verify_slice
from lagpair.config import HEURISTIC_TAUS, TAU_GRID
from lagpair.reproduce import HeuristicMoments, study_path

DATA = Path(__file__).resolve().parent.parent / "book" / "data" / "paper"


@pytest.fixture(scope="module")
def grid():
    return {tau: Study.load(study_path(DATA, tau)) for tau in TAU_GRID}


def test_every_file_is_a_paper_scale_study_with_its_provenance(grid):
    for tau, st in grid.items():
        assert st.config == StudyConfig.paper(tau=tau, jobs=st.config.jobs), tau
        assert st.scale == "paper" and st.test.n == st.validate == 100_000
        p = st.provenance
        assert p["command"].startswith("python -m lagpair reproduce --scale paper")
        assert p["commit"] and p["machine"]["cores"] >= 1 and p["wall_s"] > 0 and p["date"]
    size = sum(f.stat().st_size for f in DATA.glob("*.npz"))
    assert size < 5e6, size  # compact: megabytes at most


@pytest.mark.slow
def test_a_slice_of_the_paper_study_recomputes_bit_for_bit(grid):
    st = grid[0.3]
    b03 = int(np.flatnonzero(st.betas == 0.3)[0])
    out = verify_slice(st, runs=(0, 1), betas=(0, b03))
    assert out == {"runs": [True, True], "first_task": [True] * 4, "heuristics": True}


@pytest.mark.slow
@pytest.mark.parametrize("tau", [0.05, 2.0])
def test_every_tau_of_the_one_pass_recomputes_alone_bit_for_bit(grid, tau):
    # the files' runs learned every tau on one flow pass; tau alone gives the same bits
    out = verify_slice(grid[tau], runs=(7,), betas=(0,))
    assert out == {"runs": [True], "first_task": [True], "heuristics": True}


def test_heuristics_file_saw_the_same_flows(grid):
    hm = HeuristicMoments.load(DATA / "heuristics.npz")
    assert hm.taus.tolist() == list(HEURISTIC_TAUS) and hm.n == 100_000
    for tau, st in grid.items():
        i = int(np.flatnonzero(np.isclose(hm.taus, tau))[0])
        for flows in ("selection", "test"):
            v = st.flows(flows)
            assert np.array_equal(hm.mean[flows][i], v.heuristic_mean), (tau, flows)
            assert np.array_equal(hm.M2[flows][i], v.heuristic_M2), (tau, flows)
