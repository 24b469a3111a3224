"""The paper-scale files of the book (book/data/paper/, from `lagpair reproduce --scale paper`) came from this code.

A slice of the tau = 0.3 study is recomputed and compared: two learning runs (their full results, through the
SHA-256 digest stored per run, and their policies) and their policies at two betas on the flows of the first
selection task, bit for bit on the CPU model that made the files and to round-off on another (see
``_recomputes``); the heuristics file must hold the very moments the studies hold at the same tau.
"""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from lagpair.study.config import StudyConfig
from lagpair.study.result import Study
from lagpair.study.protocol import verify_slice
from lagpair.study.config import HEURISTIC_TAUS, TAU_GRID
from lagpair.study.reproduce import HeuristicMoments, study_path

DATA = Path(__file__).resolve().parents[2] / "book" / "data" / "paper"


def _recomputes(out):
    """The slice recomputed (protocol.verify_slice).  On the CPU model that made the file (the heuristics' means,
    fixed tables on the same flows, equal bit for bit) every bit must match: the runs' digests, their tables and
    the means.  On another CPU model the last bits of sin, cos and exp differ (2.5e-10 measured between two
    machines here) and a learning run, chaotic in its greedy choices, may end in another table: then the
    heuristics' means must agree to round-off (1e-8, 40 times the measured difference and 10^5 times below the
    smallest stderr printed), and the learning runs cannot be compared bit for bit on this machine."""
    if out["heuristics"]:
        assert all(out["runs"]) and all(out["policies"]) and all(out["first_task"]), out
    else:
        assert out["heuristics_diff"] < 1e-8, out
        pytest.skip(f"another CPU model than the file's (heuristics' means differ by {out['heuristics_diff']:.1e}):"
                    " the learning runs are compared bit for bit only on the machine kind that made them")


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


@pytest.mark.paper
def test_a_slice_of_the_paper_study_recomputes_bit_for_bit(grid):
    st = grid[0.3]
    b03 = int(np.flatnonzero(st.betas == 0.3)[0])
    out = verify_slice(st, runs=(0, 1), betas=(0, b03))
    _recomputes(out)


@pytest.mark.paper
@pytest.mark.parametrize("tau", [0.05, 2.0])
def test_every_tau_of_the_one_pass_recomputes_alone_bit_for_bit(grid, tau):
    # the files' runs learned every tau on one flow pass; tau alone gives the same bits
    _recomputes(verify_slice(grid[tau], runs=(7,), betas=(0,)))


def test_heuristics_file_saw_the_same_flows(grid):
    hm = HeuristicMoments.load(DATA / "heuristics.npz")
    assert hm.taus.tolist() == list(HEURISTIC_TAUS) and hm.n == 100_000
    for tau, st in grid.items():
        i = int(np.flatnonzero(np.isclose(hm.taus, tau))[0])
        for flows in ("selection", "test"):
            v = st.flows(flows)
            assert np.array_equal(hm.mean[flows][i], v.heuristic_mean), (tau, flows)
            assert np.array_equal(hm.M2[flows][i], v.heuristic_M2), (tau, flows)


# the extension sets (`reproduce --extension NAME`): chapters 7, 9, 10 and appendix A1 rest on them
EXTENSION_SLICES = [("replications", "seed1", 0.3), ("open_choices", "c2", 0.3), ("open_choices", "drop", 0.3),
                    ("lower_edge", "runs20", 0.05), ("observations", "fine", 1.0), ("coarse", "vorticity", 1.0),
                    ("ladder", "ahead", 2.0)]


@pytest.fixture(scope="module")
def extensions():
    from lagpair.study.reproduce import load_extension
    from lagpair.study.config import EXTENSIONS

    return {name: load_extension(DATA, name) for name in EXTENSIONS}


def test_every_extension_file_is_its_configuration_with_its_provenance(extensions):
    from lagpair.study.reproduce import extension_configs

    for name, sets in extensions.items():
        for variant, configs in extension_configs(name).items():
            for c in configs:
                st = sets[variant][c.tau]
                assert st.config == dataclasses.replace(c, jobs=st.config.jobs), (name, variant, c.tau)
                p = st.provenance
                assert p["command"].startswith(f"python -m lagpair reproduce --scale paper --extension {name}")
                assert p["commit"] and p["wall_s"] > 0 and p["date"]
    size = sum(f.stat().st_size for f in DATA.rglob("*.npz"))
    assert size < 20e6, size  # compact


@pytest.mark.paper
@pytest.mark.parametrize("name, variant, tau", EXTENSION_SLICES)
def test_a_slice_of_each_extension_recomputes_bit_for_bit(extensions, name, variant, tau):
    st = extensions[name][variant][tau]
    _recomputes(verify_slice(st, runs=(1,), betas=(0,)))


def test_chapter_10_learners_are_the_two_sets(extensions):
    from lagpair.analyses.knowledge import load_learners

    learners = load_learners(DATA)
    assert list(learners) == [*extensions["observations"], *(f"{o}, coarse" for o in extensions["coarse"])]
    assert all(st.config.coding == "coarse" for o, by_tau in learners.items() if o.endswith(", coarse")
               for st in by_tau.values())
