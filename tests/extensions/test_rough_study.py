"""The committed data of chapter 11 (book/data/rough/rough_pair.npz) and the functions that read it:
lagpair.extensions.rough_study, lagpair.plots.rough."""
import math
from pathlib import Path

import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.control.policies import NAIVE_ROW, PASSIVE_ROW, all_heuristics
from lagpair.control.pareto import nondominated
from lagpair.extensions import rough_pair as RP
from lagpair.extensions import rough_study as RS
from lagpair.plots import rough as plots

DATA = Path(__file__).resolve().parents[2] / "book" / "data" / "rough" / "rough_pair.npz"


@pytest.fixture(scope="module")
def data():
    return RS.load_rough_book_data(DATA)


def test_the_file_holds_what_the_chapter_reads(data):
    assert data["provenance"]["commit"] and data["provenance"]["wall_s"] > 0
    for name in RS.LAW_NAMES:
        assert math.isfinite(data[f"{name}_exponent"]) and data[f"{name}_exponent_err"] > 0
    for p in cv.ROUGH_PAIR_PROTOCOLS:
        ml, me = data[f"{p}_R_lambda"], data[f"{p}_R_E"]
        assert ml.shape == me.shape == (81,) and data[f"{p}_cut"] == 0
        assert np.array_equal(data[f"{p}_front"], nondominated(np.stack([ml, me], 1)))
        assert data[f"{p}_R_E"][PASSIVE_ROW] == 0.0 and PASSIVE_ROW in data[f"{p}_front"]
        if p == "proportional":  # R_lambda = -ln(r(T) / delta0) / T_max (Eq. rough-rlambda telescoped)
            np.testing.assert_allclose(-data[f"{p}_log_growth"][0].mean() / data[f"{p}_T_max"], ml[PASSIVE_ROW],
                                       rtol=1e-9)
    assert np.array_equal(data["codes"].shape, (81, 4))


@pytest.mark.parametrize("protocol", cv.ROUGH_PAIR_PROTOCOLS)
def test_the_files_episodes_are_recomputed_bit_for_bit(data, protocol):
    """The first 8 episodes of passive and naive: the same final separations as the file's (episodes do not
    depend on how many are run)."""
    control = RP.PairControl(protocol=protocol)
    ev = RP.evaluate(all_heuristics()[[PASSIVE_ROW, NAIVE_ROW]], control, 8, seed=data["constants"]["seed"])
    assert np.array_equal(np.log(ev.r_final / control.delta0), data[f"{protocol}_log_growth"][:2, :8])


def test_the_stated_numbers(data):
    for p in cv.ROUGH_PAIR_PROTOCOLS:
        n = plots.pipeline_numbers(data, p)
        ml, sl = data[f"{p}_R_lambda"], data[f"{p}_R_lambda_err"]
        assert n["naive_minus_passive"] == pytest.approx(ml[NAIVE_ROW] - ml[PASSIVE_ROW])
        assert n["naive_minus_passive_se"] == pytest.approx(math.hypot(sl[NAIVE_ROW], sl[PASSIVE_ROW]))
        assert 1 <= n["naive_rank"] <= 81 and 0 <= n["strong_share"] <= 1 and 0 <= n["above_range_share"] <= 1
        assert n["naive_on_front"] == (NAIVE_ROW in data[f"{p}_front"])
    assert plots.laws_table(data).count("\n") == 1 + len(RS.LAW_NAMES)


@pytest.mark.parametrize("kwargs, name", [(dict(n_episodes=4), "n_episodes"), (dict(n_pairs=10), "n_pairs"),
                                          (dict(n_samples=1), "n_samples"), (dict(seed=-1), "seed")])
def test_bad_budgets_are_refused_by_name(kwargs, name):
    with pytest.raises(ValueError, match=name):
        RS.rough_book_data(**kwargs)


def test_the_path_must_be_an_npz(tmp_path):
    with pytest.raises(ValueError, match="path"):
        RS.save_rough_book_data(tmp_path / "x.json")
