"""The stored paper-scale search: its moments reproduce the per-flow held-out numbers, and it survives a file."""
from pathlib import Path

import numpy as np
import pytest

from lagpair.analyses import search, search_record as sr
from lagpair.control import policies
from lagpair.study.result import Study

pytestmark = pytest.mark.paper

ROOT = Path(__file__).resolve().parents[2]
STUDY = ROOT / "book" / "data" / "paper" / "morl_tau0.3.npz"
RECORD = ROOT / "book" / "data" / "paper" / "search" / "search_tau0.3.npz"


@pytest.fixture(scope="module")
def small():
    """A small search from the paper-scale tables: 2,048 flows each to screen, decide and hold out."""
    study = Study.load(STUDY)
    record = sr.compute(study, n_select=2_048, confirm_start=2_048, n_confirm=2_048, n_held=2_048,
                        restart_betas=(0.3,), pair_betas=(0.3,), study_name=STUDY.name)
    test = search.flow_set(study.params, n_flows=2_048, seed=0, stream="test")
    items = list(record.from_learned) + list(record.others) + list(record.pairs)
    held = search.held_out_on(items + [policies.all_heuristics(), record.learned, policies.passive()], test)
    return record, held


def test_moments_give_the_per_flow_values_differences_and_reports(small):
    record, held = small
    m = record.held
    assert np.array_equal(m.tables, held.tables) and m.describe() == held.describe()
    a, b = record.learned[3], record.learned[6]
    for beta in (0.0, 0.3, 1.0):
        # sums of 2,048 numbers in another order: equal to round-off, far below a standard error
        np.testing.assert_allclose(m.value(a, beta), held.value(a, beta), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(m.difference(a, b, beta), held.difference(a, b, beta), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(m.objectives(record.learned), held.objectives(record.learned), rtol=1e-9)
    np.testing.assert_allclose(m.objectives_stderr(record.learned), held.objectives_stderr(record.learned),
                               rtol=1e-9)
    for r in record.from_learned + record.others:
        got, want = m.report(r), held.report(r)
        for f in ("value", "value_stderr", "gain", "gain_stderr", "move_gain", "move_gain_stderr"):
            np.testing.assert_allclose(getattr(got, f), getattr(want, f), rtol=1e-9, atol=1e-12, err_msg=f)
    got = search.chapter_verdicts(m, record.from_learned + record.others, record.learned_at())
    want = search.chapter_verdicts(held, record.from_learned + record.others, record.learned_at())
    for beta in want:
        assert got[beta]["local"].answer == want[beta]["local"].answer
        assert got[beta]["local"].effect == pytest.approx(want[beta]["local"].effect, abs=1e-12)
    with pytest.raises(ValueError, match="was not evaluated"):
        m.value(np.full(16, 7), 0.0)


def test_a_record_survives_its_file(small, tmp_path):
    record, _ = small
    back = sr.load(sr.save(record, tmp_path / "r.npz"))
    assert back.config == record.config and back.provenance == record.provenance
    assert np.array_equal(back.held.cov, record.held.cov) and np.array_equal(back.learned, record.learned)
    for a, b in zip(back.from_learned + back.others, record.from_learned + record.others):
        assert a.label == b.label and a.moves == b.moves and a.selection == b.selection
        assert np.array_equal(a.tables, b.tables) and len(a.decisions) == len(b.decisions)
        assert np.array_equal(a.decisions[0].gain, b.decisions[0].gain)
    assert back.pairs_at()[0.3].confirmation == record.pairs[0].confirmation
    with pytest.raises(ValueError, match="record must be a SearchRecord"):
        sr.save({"not": "a record"}, tmp_path / "x.npz")


def test_the_committed_record_is_the_search_of_the_committed_study():
    record = sr.load(RECORD)
    study = Study.load(STUDY)
    assert record.config["study"] == STUDY.name and record.config["n_held"] == 100_000
    assert np.array_equal(record.learned, study.best_policies)
    assert np.array_equal(record.betas, np.asarray(study.betas, dtype=float))
    for r in record.from_learned:
        # every search starts at the learned table of its beta and every move raises the decided mean
        assert np.array_equal(r.start, record.learned_at()[r.beta])
        assert np.all(np.diff(r.value) > 0) and r.converged
