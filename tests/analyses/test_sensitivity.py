"""lagpair.analyses.sensitivity's summaries of chapter 2 and of the appendix on the open choices: the transient
of the finite-time exponent, the integrator table, the linear-regime table, the six policies of chapter 3 and
the open choices at the paper's scale, each against a computation written out here or the committed files."""
from pathlib import Path

import numpy as np
import pytest

from lagpair.analyses import sensitivity
from lagpair.control import policies
from lagpair.study.reproduce import load_extension
from lagpair.study.result import Study

DATA = Path(__file__).resolve().parents[2] / "book" / "data" / "paper"


def _gamma(n=20_000, lam=1.4, c=0.08, spread=0.6, seed=3):
    """Finite-time exponents with the law <gamma_T> = lam + c / T, Gaussian of sd spread / sqrt(T)."""
    horizons = np.round(np.arange(0.5, 5.5 + 1e-9, 0.5), 2)
    rng = np.random.default_rng(seed)
    g = lam + c / horizons + spread / np.sqrt(horizons) * rng.standard_normal((n, horizons.size))
    return g, horizons


def test_ftle_transient_recovers_the_offset_of_the_law():
    lam, c = 1.4, 0.08
    g, horizons = _gamma(lam=lam, c=c)
    lam_se = 1e-3
    out = sensitivity.ftle_transient(g, horizons, lam, lam_se, T_max=5.5, time=400.0, at=(1.0, 2.0))
    assert [r[0] for r in out["rows"]] == [1.0, 2.0, 5.5]
    for T, mean, c_T, c_se in out["rows"]:
        col = g[:, list(horizons).index(T)]
        assert mean == pytest.approx(col.mean(), rel=1e-14)
        se = T * np.sqrt(col.var(ddof=1) / col.size + lam_se**2)
        assert c_se == pytest.approx(se, rel=1e-12)
        assert abs(c_T - c) < 4 * c_se          # the law's offset, within 4 of its standard errors
    v = out["values"]
    last = g[:, -1]
    se_mean = last.std(ddof=1) / np.sqrt(last.size)
    assert v["ftle_mean"] == pytest.approx(last.mean()) and v["ftle_se"] == pytest.approx(se_mean)
    assert v["ftle_std"] == pytest.approx(last.std(ddof=1))
    assert v["c"] == pytest.approx(5.5 * (last.mean() - lam)) and v["bias"] == pytest.approx(v["c"] / 5.5)
    assert v["bias_z"] == pytest.approx(v["bias"] / np.hypot(se_mean, lam_se))
    assert v["c_long"] == pytest.approx(v["c"] / 400) and v["c_long_z"] == pytest.approx(v["c_long"] / lam_se)
    assert abs(v["bias"] - c / 5.5) < 4 * np.hypot(se_mean, lam_se)
    assert all(type(x) is float for x in v.values())
    assert len(out["lines"]) == 5 and out["lines"][-1].startswith("c / 400 = ")


def test_ftle_transient_refuses_bad_input():
    g, horizons = _gamma(n=10)
    with pytest.raises(ValueError, match="^at: "):
        sensitivity.ftle_transient(g, horizons, 1.4, 1e-3, at=(0.75,))
    with pytest.raises(ValueError, match="^horizons: "):
        sensitivity.ftle_transient(g[:, :-1], horizons[:-1], 1.4, 1e-3)
    with pytest.raises(ValueError, match="^gamma_T: "):
        sensitivity.ftle_transient(g[:, :3], horizons, 1.4, 1e-3)
    with pytest.raises(ValueError, match="^lam_stderr: "):
        sensitivity.ftle_transient(g, horizons, 1.4, 0.0)


def test_integrator_table_cells_and_differences():
    conv = {"dts": np.array([0.05, 0.01]), "integrators": ("euler", "heun", "rk4"),
            "lam": np.array([[1.5, 1.45, 1.40], [1.48, 1.395, 1.398]]),
            "stderr": np.array([[0.01, 0.02, 0.03], [0.012, 0.013, 0.014]]), "time": 150.0, "samples": 60,
            "seed": 7}
    t = sensitivity.integrator_table(conv)
    assert t.header == ["$dt$", "euler", "heun", "rk4"]
    assert t.rows[1] == ["0.01", "1.480 ± 0.012", "1.395 ± 0.013", "1.398 ± 0.014"]
    assert "60 trajectories x 150 time units per point, seed 7" in t.caption
    # at the smallest step: euler - rk4 = 0.082 +- hypot(0.012, 0.014) = 0.018
    assert t.caption.endswith("at $dt$ = 0.01: euler - rk4 = +0.082 ± 0.018; heun - rk4 = -0.003 ± 0.019")
    with pytest.raises(ValueError, match="^reference: "):
        sensitivity.integrator_table(conv, reference="midpoint")
    with pytest.raises(ValueError, match="^convergence: "):
        sensitivity.integrator_table({"lam": conv["lam"]})


def test_linear_regime_table_rows_are_the_verdicts():
    res = sensitivity.linear_regime(delta0s=(1e-11, 1e-6), samples=8, seed=2)
    verdicts = {name: sensitivity.linear_regime_verdict(res, d) for name, d in (("small", 1e-11), ("big", 1e-6))}
    t = sensitivity.linear_regime_table(verdicts, samples=8, seed=2)
    assert t.header[2] == "99 % quantile of the deviation"
    for row, (name, v) in zip(t.rows, verdicts.items()):
        dev = res["dev"][list(res["delta0s"]).index(v["delta0"])]
        assert row[0] == name and row[1] == f"{v['delta0']:g}"
        assert row[2] == f"{np.quantile(np.abs(dev), 0.99):.1e}"
        assert row[3] == f"{np.sqrt(np.mean(dev**2)):.1e}"
        assert row[5] == f"{dev.mean():+.1e} ± {dev.std(ddof=1) / np.sqrt(dev.size):.1e}"
    assert t.caption.endswith("(tolerance 0.01), over 8 flows, seed 2")
    with pytest.raises(ValueError, match="^verdicts: "):
        sensitivity.linear_regime_table({}, samples=8, seed=2)
    with pytest.raises(ValueError, match="^samples: "):
        sensitivity.linear_regime_table(verdicts, samples=0, seed=2)


def test_chapter3_policies():
    labels, tables = sensitivity.chapter3_policies()
    assert labels == ["naive", "passive", "(2, 2, 0, 0)", "(0, 0, 2, 2)", "(2, 1, 1, 0)", "(1, 2, 2, 0)"]
    assert np.array_equal(tables[0], policies.naive()) and np.array_equal(tables[1], policies.passive())
    assert np.array_equal(tables[4], policies.heuristic((2, 1, 1, 0))) and tables.shape[0] == 6
    for bad in ([], [(0, 1, 3, 0)], [(0, 1)], [None]):
        with pytest.raises(ValueError, match="^codes: "):
            sensitivity.chapter3_policies(bad)


@pytest.fixture(scope="module")
def open_choices():
    baseline = Study.load(DATA / "morl_tau0.3.npz")
    variants = {k: v[0.3] for k, v in load_extension(DATA, "open_choices").items()}
    reps = [v[0.3] for v in load_extension(DATA, "replications", missing="skip").values()]
    return baseline, variants, reps


def _gain(st, beta):
    """Best learned minus best heuristic <R_tot> at beta, both chosen on the selection flows, on the test flows."""
    b = int(np.flatnonzero(np.isclose(st.betas, beta))[0])
    return st.best_minus(b, st.best_heuristic(b))["R_tot"]


def test_open_choice_summary_against_the_committed_studies(open_choices):
    baseline, variants, reps = open_choices
    out = sensitivity.open_choice_summary(baseline, variants, reps)
    gains = [_gain(s, 0.3) for s in [baseline, *reps]]
    assert out["rep_n"] == len(reps) + 1 and out["rep_sd"] == pytest.approx(np.std(gains, ddof=1), rel=1e-12)
    assert out["gain"] == pytest.approx(gains[0], rel=1e-12) and out["gain_lo"] < out["gain"] < out["gain_hi"]
    for beta in (0.0, 0.3, 0.6):
        shifts = {k: _gain(v, beta) - _gain(baseline, beta) for k, v in variants.items()}
        for name, shift in shifts.items():
            assert out[f"{name.replace('.', '')}_{beta:g}"] == pytest.approx(shift, rel=1e-12, abs=1e-15)
        assert out[f"band_lo_{beta:g}"] == pytest.approx(min(0.0, *shifts.values()))
        assert out[f"band_hi_{beta:g}"] == pytest.approx(max(0.0, *shifts.values()))
    big = max(variants, key=lambda k: abs(_gain(variants[k], 0.3) - gains[0]))
    assert out["big_shift"] == pytest.approx(_gain(variants[big], 0.3) - gains[0], rel=1e-12)
    assert out[f"{big.replace('.', '')}_gain_shift"] == out["big_shift"]
    assert isinstance(out["big"], str) and isinstance(out["reversed"], str) and out["reversed"].endswith(".")
    with pytest.raises(ValueError, match="^variants: "):
        sensitivity.open_choice_summary(baseline, {}, reps)
