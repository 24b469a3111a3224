"""lagpair.analyses.estimates: intervals that cover, the bootstrap over the learning runs, and the words."""
import math

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings, strategies as st

from lagpair.analyses import estimates as es


def test_the_resampled_runs_are_scipys_bootstrap():
    x = np.random.default_rng(1).normal(size=25)
    ref = scipy.stats.bootstrap((x,), np.mean, n_resamples=500, method="percentile",
                                rng=np.random.Generator(np.random.PCG64(7)))
    ours = x[es.bootstrap_indices(25, 500, 7)].mean(axis=1)
    assert np.array_equal(ours, ref.bootstrap_distribution)
    assert float(np.std(ours, ddof=1)) == pytest.approx(ref.standard_error)


def test_best_run_draws_reads_the_run_chosen_on_the_selection_flows():
    sel = np.array([0.0, 3.0, 1.0, 2.0])
    tst = np.array([10.0, 13.0, 11.0, 12.0])
    d = es.best_run_draws(sel, tst, draws=300, seed=3)
    idx = es.bootstrap_indices(4, 300, 3)
    assert np.array_equal(d, tst[idx[np.arange(300), np.argmax(sel[idx], axis=1)]])
    assert set(np.unique(d)) <= set(tst)
    with pytest.raises(ValueError, match="^test: must have the shape of selection"):
        es.best_run_draws(sel, tst[:3])


def _protocol(rng, K, effect, run_sd, sel_sd, test_sd):
    """One synthetic best-of-K protocol: runs of true gain effect + run noise, chosen on noisy selection
    figures, read on test flows shared by every run."""
    true = effect + run_sd * rng.standard_normal(K)
    sel = true + sel_sd * rng.standard_normal(K)
    tst = true + test_sd * rng.standard_normal()
    return true, sel, tst


def test_interval_covers_the_protocols_expected_answer():
    K, effect, run_sd, sel_sd, test_sd = 40, 0.1, 0.5, 1.0, 0.5
    rng = np.random.default_rng(11)
    # what the protocol estimates: the expected true gain of the run it chooses
    true = effect + run_sd * rng.standard_normal((100_000, K))
    chosen = np.argmax(true + sel_sd * rng.standard_normal(true.shape), axis=1)
    target = true[np.arange(true.shape[0]), chosen].mean()
    n, covered = 200, 0
    for i in range(n):
        _, sel, tst = _protocol(rng, K, effect, run_sd, sel_sd, test_sd)
        k = int(np.argmax(sel))
        e = es.estimate(tst[k], test_sd, float(es.best_run_draws(sel, tst, 400, i).std(ddof=1)))
        covered += e.low <= target <= e.high
    binomial = math.sqrt(es.LEVEL * (1 - es.LEVEL) / n)
    assert abs(covered / n - es.LEVEL) < 3 * binomial


def test_t_interval_of_replications_covers_their_mean():
    rng = np.random.default_rng(5)
    n, covered = 400, 0
    for _ in range(n):
        e = es.replication_estimate(0.3 + 0.01 * rng.standard_normal(4))
        covered += e.low <= 0.3 <= e.high
    assert abs(covered / n - es.LEVEL) < 3 * math.sqrt(es.LEVEL * (1 - es.LEVEL) / n)
    assert es.replication_estimate([1.0, 2.0, 3.0, 4.0]).critical == pytest.approx(scipy.stats.t.ppf(0.975, 3))


def test_a_family_is_simultaneous():
    rng = np.random.default_rng(2)
    n, m, covered = 400, 12, 0
    for _ in range(n):
        x = rng.standard_normal(m)
        covered += all(es.estimate(v, 1.0, family=m).low <= 0 <= es.estimate(v, 1.0, family=m).high for v in x)
    assert covered / n >= es.LEVEL - 3 * math.sqrt(es.LEVEL * (1 - es.LEVEL) / n)
    assert es.critical_value(0.95, 12) == pytest.approx(scipy.stats.norm.ppf(1 - 0.05 / 24))


def test_mde80_is_detected_four_times_in_five():
    e = es.estimate(0.0, 1.0)
    assert e.mde80 == pytest.approx(scipy.stats.norm.ppf(0.975) + scipy.stats.norm.ppf(0.8))
    rng = np.random.default_rng(4)
    n = 2000
    hits = sum(es.estimate(e.mde80 + rng.standard_normal(), 1.0).sign != 0 for _ in range(n))
    assert abs(hits / n - 0.8) < 3 * math.sqrt(0.8 * 0.2 / n)


def test_the_interval_and_its_parts():
    e = es.estimate(0.1, 0.003, 0.004)
    assert e.stderr == pytest.approx(0.005)
    assert (e.low, e.high) == pytest.approx((0.1 - 1.959964 * 0.005, 0.1 + 1.959964 * 0.005))
    with pytest.raises(ValueError, match="^flow_stderr"):
        es.estimate(0.1, -1.0)
    with pytest.raises(ValueError, match="^level"):
        es.estimate(0.1, 1.0, level=1.5)
    with pytest.raises(ValueError, match="^band"):
        es.Estimate(0.1, 0.01, 2.0, band=(0.1, -0.1))


BAD = ("none", "nan", "inf", "_", "  ", " ,", ",,", ": :")


def _reads_as_prose(text):
    assert text and text == text.strip() and not text.endswith((":", ",", ";"))
    assert not any(b in text.lower() for b in BAD), text
    for clause in text.replace(";", ":").split(":"):
        assert clause.strip(), text


magnitudes = st.floats(-1e9, 1e9, allow_nan=False, allow_infinity=False) | st.floats(-1e-6, 1e-6)


@settings(max_examples=300, deadline=None)
@given(value=magnitudes, flow=st.floats(0, 1e8), spread=st.floats(0, 1e8), family=st.integers(1, 20))
def test_words_read_as_prose_for_every_value(value, flow, spread, family):
    e = es.estimate(value, flow, spread, family=family)
    words = e.words()
    _reads_as_prose(words)
    assert words.startswith("learning ")
    if e.sign > 0:
        assert "over the best heuristic" in words and "resolve" not in words
    elif e.sign < 0:
        assert words.startswith("learning loses") and "to the best heuristic" in words
    else:
        assert "between" in words or "neither" in words
    _reads_as_prose(e.cell())


@given(low=magnitudes, width=st.floats(1e-9, 1e6))
def test_the_two_ends_differ_when_they_do(low, width):
    high = low + width * max(1.0, abs(low))
    if high > low:
        a, b = es.number_pair(low, high)
        assert a != b and "e" not in a.replace("e-", "").replace("e+", "")


def test_the_words_of_the_examples():
    assert es.estimate(0.095, 0.005 / 1.959964).words() == "learning gains 0.0900 to 0.1000 over the best heuristic"
    e = es.estimate(0.0025, 0.0018)
    assert e.words() == ("learning gains between -0.0010 and 0.0060 over the best heuristic: no gain this "
                         "protocol can resolve")
    assert es.estimate(-0.02, 0.001).words().startswith("learning loses 0.0180 to 0.0220 to the best")


def test_lyapunov_range_follows_the_intervals():
    ests = [es.estimate(0.0, 0.001, family=4), es.estimate(0.05, 0.001, family=4),
            es.estimate(0.1, 0.001, family=4), es.estimate(-0.01, 0.001, family=4)]
    r = es.lyapunov_range({"taus": [0.05, 0.3, 1.0, 2.0], "tau_lambda": [0.07, 0.43, 1.42, 2.85],
                           "estimates": ests})
    assert r["inside"] == [0.43] and r["beyond"] == [1.42] and r["losses"] == [2.85] and r["holds"]
    _reads_as_prose(r["words"])
    with pytest.raises(ValueError, match="^gains"):
        es.lyapunov_range({"taus": []})


@pytest.fixture(scope="module")
def paper():
    from lagpair.study.reproduce import PAPER_DATA, load_extension
    from lagpair.study.result import Study

    base = Study.load(PAPER_DATA / "morl_tau0.3.npz")
    reps = [v[0.3] for v in load_extension(PAPER_DATA, "replications", missing="skip").values()]
    choices = {k: v[0.3] for k, v in load_extension(PAPER_DATA, "open_choices").items()}
    return base, reps, choices


def test_estimates_of_a_committed_study(paper):
    base, reps, choices = paper
    b = int(np.flatnonzero(base.betas == 0.3)[0])
    d = base.best_minus(b, base.best_heuristic(b))
    e = es.gain_estimate(base, 0.3, draws=400)
    assert e.value == d["R_tot"] and e.flow_stderr == d["R_tot_stderr"] and e.protocol_sd > 0
    assert e.stderr == pytest.approx(math.hypot(e.flow_stderr, e.protocol_sd))
    # the committed protocol's choice is one of the bootstrap's draws' possible values
    draws = es.gain_draws(base, draws=400)[:, b]
    assert draws.min() <= d["R_tot"] + 1e-12
    fam = es.gain_family(base, draws=400)
    assert len(fam) == base.betas.size and all(f.family == base.betas.size for f in fam)
    spread = es.bootstrap_spread(base, 0.3, draws=200, groups=4)
    assert spread["predicted"] >= spread["flow_stderr"] and spread["stderr"] > 0
    band = es.choice_band(base, choices, 0.3)
    assert set(band["shifts"]) == set(choices) and band["band"][0] <= 0.0 <= band["band"][1]
    r = es.replications([base] + reps, 0.3)
    assert r["n"] == 1 + len(reps) and r["gain"]["estimate"].dof == len(reps)
    lo, hi = r["gain"]["sd_interval"]
    assert lo < r["gain"]["sd"] < hi
    _reads_as_prose(r["dominated"]["estimate"].words())
    with pytest.raises(ValueError, match="^studies: must have distinct seeds"):
        es.replications([base, base], 0.3)


def test_load_extension_skips_what_the_folder_lacks(tmp_path, paper):
    import shutil

    from lagpair.study.reproduce import PAPER_DATA, extension_path, load_extension

    path = extension_path(PAPER_DATA, "replications", "seed1", 0.3)
    target = extension_path(tmp_path, "replications", "seed1", 0.3)
    target.parent.mkdir(parents=True)
    shutil.copy(path, target)
    got = load_extension(tmp_path, "replications", missing="skip")
    assert list(got) == ["seed1"] and list(got["seed1"]) == [0.3]
    with pytest.raises(ValueError, match="^folder: must hold replications/"):
        load_extension(tmp_path, "replications")
    with pytest.raises(ValueError, match="^missing"):
        load_extension(tmp_path, "replications", missing="ignore")
