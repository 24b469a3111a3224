"""The kernel-free explorers (lagpair.widgets.static): their data are the studies' numbers, their text is escaped,
their size stays within a chapter's budget, and bad input is one ValueError naming the parameter.

Measured sizes (HTML of one explorer, script included), asserted below:
chapter 4's grid, 8 taus x 151 betas of heuristics: 215 kB (bound 0.4 MB);
chapter 7 at the paper's shape, 6 taus x 12 betas, 100 runs: 547 kB (bound 1 MB).
"""
import dataclasses
import json
import re

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from lagpair.config import BETAS as STUDY_BETAS  # noqa: E402
from lagpair.config import StudyConfig  # noqa: E402
from lagpair.heuristics import study_taus  # noqa: E402
from lagpair.learning import counter_rotation  # noqa: E402
from lagpair.plots.learning import running_mean  # noqa: E402
from lagpair.plots.pareto import code_label  # noqa: E402
from lagpair.protocol import run_study  # noqa: E402
from lagpair.widgets import static  # noqa: E402
from lagpair.widgets.heuristics import HeuristicsExplorer  # noqa: E402

CHAPTER4_TAUS = (0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
TOL = 10.0 ** -static._DIGITS


@pytest.fixture(scope="module")
def heuristics():
    return study_taus((0.3, 1.0), 32, 0)


@pytest.fixture(scope="module")
def learned():
    return {tau: run_study(StudyConfig(tau=tau, betas=(0.0, 0.3, 0.6), episodes=600, seeds=2, validate=32, jobs=1))
            for tau in (0.3, 0.5)}


def _payload(explorer):
    """The JSON handed to the script in the HTML, parsed back."""
    text = re.search(r'mount\("lagpair-[0-9a-f]+", "\w+", (.*)\);</script>$', explorer._repr_html_()).group(1)
    return json.loads(text)


def test_heuristics_frames_are_the_studies_numbers(heuristics):
    ex = static.static_heuristics_explorer(heuristics)
    d = ex.data
    assert _payload(ex) == json.loads(json.dumps(d))  # what the page gets is what the tests read
    assert d["taus"] == [0.3, 1.0] and d["betas"] == list(static.BETAS) and len(d["betas"]) == 151
    live = HeuristicsExplorer(heuristics)
    for tau, f in zip(d["taus"], d["frames"]):
        st = heuristics[tau]
        np.testing.assert_allclose(f["R_E"], st.R_E, atol=TOL)
        np.testing.assert_allclose(f["R_lambda"], st.R_lambda, atol=TOL)
        assert sorted(f["front"]) == st.front.tolist() and f["supported"] == st.supported.tolist()
        for b, beta in enumerate(d["betas"]):
            mean, se = st.R_tot(beta)
            best = st.best(beta)
            assert f["best"][b] == best
            assert abs(f["mean"][b] - mean[best]) <= TOL and abs(f["stderr"][b] - se[best]) <= TOL
            assert f["text"][b] == live.describe(tau, beta)
            assert f["envelope"][b] == pytest.approx(mean[best], abs=TOL)
    assert d["codes"] == [code_label(c) for c in heuristics[0.3].codes]
    assert d["start"] == [0, 30]  # tau 0.3, beta 0.30


def test_the_text_is_escaped_in_the_html_and_in_the_json(heuristics):
    page = static.static_heuristics_explorer(heuristics)._repr_html_()
    markup, script, call = page.split("<script>")
    assert "<R_tot>" not in markup and "(&lt;R_tot&gt; = " in markup  # the first line, before the script runs
    payload = call.split(", ", 2)[2]
    assert "<" not in payload.removesuffix(");</script>") and "\\u003cR_tot\\u003e" in payload
    assert static._json({"s": "</script><b>"}) == '{"s":"\\u003c/script\\u003e\\u003cb\\u003e"}'
    assert "innerHTML" not in static._script()  # the script sets text only through textContent


def test_learning_frames_are_the_studies_numbers(learned):
    ex = static.static_learning_explorer(learned)
    d = ex.data
    assert _payload(ex) == json.loads(json.dumps(d))
    assert d["taus"] == [0.3, 0.5] and d["start"] == [0, 1]
    for tau, f in zip(d["taus"], d["frames"]):
        st = learned[tau]
        np.testing.assert_allclose(np.array(f["heuristics"])[:, ::-1], st.test.heuristic_mean, atol=TOL)
        np.testing.assert_allclose(np.array(f["learned"])[:, ::-1], st.test.mean.reshape(-1, 2), atol=TOL)
        for b, p in enumerate(f["betas"]):
            best = st.best(b)
            assert p["beta"] == st.betas[b] and p["run"] == best["run"] and p["policy"] == best["policy"]
            assert p["counter"] == counter_rotation(best["policy"]).tolist()
            np.testing.assert_allclose(p["point"], [best["R_E"], best["R_lambda"], best["R_E_stderr"],
                                                    best["R_lambda_stderr"]], atol=TOL)
            assert abs(p["R_tot"] - best["R_tot"]) <= TOL
            curve = st.curves[b].astype(float)
            w = max(1, round(1500 / st.curve_bin))
            full = running_mean(curve[:, 0], w)
            assert p["curve"]["mean"][0] == pytest.approx(full[0], abs=TOL)
            assert p["curve"]["mean"][-1] == pytest.approx(full[-1], abs=TOL)
            assert len(p["curve"]["x"]) == min(static.CURVE_POINTS, full.size)
            assert f"<R_tot> = {best['R_tot']:.4f} +- {best['R_tot_stderr']:.4f}" in p["text"]
    one = static.static_learning_explorer(learned[0.5])  # one Study: a grid of one tau
    assert one.data["taus"] == [0.5]


def test_sizes_within_a_chapter_budget(learned):
    """Chapter 4's grid (8 taus x 151 betas) and chapter 7's (6 taus x 12 betas at the paper's 100 runs)."""
    grid = study_taus(CHAPTER4_TAUS, 4, 0)  # the size does not depend on the number of flows
    h = static.static_heuristics_explorer(grid)
    assert len(h.data["frames"]) == 8 and 150_000 < h.nbytes < 400_000, h.nbytes
    small = run_study(StudyConfig(betas=STUDY_BETAS, episodes=200, seeds=2, validate=16, jobs=1))
    # the paper's shape: 100 runs of 50,000 episodes in 500 bins (values repeated: only the size is measured)
    paper = dataclasses.replace(small, config=small.config.replace(episodes=50_000, seeds=100), curve_bin=100,
                                test=dataclasses.replace(small.test, mean=np.tile(small.test.mean, (50, 1, 1))),
                                curves=np.tile(small.curves, (1, 500, 1)))
    six = {tau: dataclasses.replace(paper, config=paper.config.replace(tau=tau))
           for tau in (0.1, 0.2, 0.3, 0.5, 0.7, 1.0)}
    lx = static.static_learning_explorer(six)
    assert all(len(p["curve"]["x"]) == static.CURVE_POINTS for f in lx.data["frames"] for p in f["betas"])
    assert len(lx.data["frames"][0]["learned"]) == 1200 and 200_000 < lx.nbytes < 1_000_000, lx.nbytes
    print(f"heuristics 8 x 151: {h.nbytes:,} bytes; learning 6 x 12 x 100 runs: {lx.nbytes:,} bytes")


def test_bad_input_is_one_value_error_naming_the_parameter(heuristics, learned):
    for bad in ({}, [1, 2], {0.3: "x"}, None):
        with pytest.raises(ValueError, match="^studies: "):
            static.static_heuristics_explorer(bad)
        with pytest.raises(ValueError, match="^studies: "):
            static.static_learning_explorer(bad)
    with pytest.raises(ValueError, match="^studies: .*key 0.5 holds tau = 0.3"):
        static.static_heuristics_explorer({0.5: heuristics[0.3]})
    with pytest.raises(ValueError, match="^studies: "):
        static.static_learning_explorer({0.3: heuristics[0.3]})
    for betas in ([0.3], [0.5, 0.1], [0.0, 2.0], [0.0, float("nan")], "ab", [[0.0, 0.1]]):
        with pytest.raises(ValueError, match=r"^betas: must be at least 2 increasing numbers in \[0, 1.5\]"):
            static.static_heuristics_explorer(heuristics, betas=betas)
