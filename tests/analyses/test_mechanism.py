"""lagpair.analyses.mechanism: counter-rotation over all 16 states and the alignment of R with the compressing direction.

Hand-worked cases (a pure strain, a pure rotation cancelled by a counter-rotating swim, tables that
counter-rotate in known states), consistency with the evaluation engine, bounds, and bad input.
"""
from pathlib import Path
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from lagpair.analyses import mechanism as mech
from lagpair.model.actions import BOTH_TOWARD, PASSIVE
from lagpair.control.evaluation import evaluate
from lagpair.model.params import ControlParams
from lagpair.control.policies import naive, passive
from lagpair.control.stats import mean_stderr
from lagpair.study.result import Study

DATA = Path(__file__).resolve().parents[2] / "book" / "data" / "paper" / "morl_tau0.3.npz"
ACW2, CW2 = 12, 11  # both agents perpendicular: U_2 - U_1 = +-2 f dX n_perp


# ---------------------------------------------------------------------------
# the alignment formula
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("phi", [0.0, 0.3, np.pi / 4, 1.2, np.pi / 2, 2.5])
def test_alignment_of_a_pure_strain(phi):
    # G = diag(1, -1): compressing direction y, so a = sin^2 phi and sigma_par = cos 2 phi
    a, sp = mech.alignment(1.0, 0.0, 0.0, -1.0, np.cos(phi), np.sin(phi))
    assert a == pytest.approx(np.sin(phi) ** 2, abs=1e-14)
    assert sp == pytest.approx(np.cos(2 * phi), abs=1e-14)


def test_alignment_without_strain_is_one_half():
    # a pure rotation stretches nothing: every direction alike (a = 1/2), sigma_par = 0
    assert mech.alignment(0.0, -2.0, 2.0, 0.0, 0.6, 0.8) == (0.5, 0.0)


def test_alignment_matches_the_eigenvector_reference_and_the_identity():
    rng = np.random.default_rng(3)
    G = rng.normal(size=(200, 2, 2))
    R = rng.normal(size=(200, 2)) * 10.0 ** rng.uniform(-5, 5, size=(200, 1))  # any length
    ref_a, ref_sp = mech.alignment_reference(G, R)
    got = np.array([mech.alignment(*g.ravel(), *r) for g, r in zip(G, R)])
    np.testing.assert_allclose(got[:, 0], ref_a, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], ref_sp, rtol=1e-12, atol=1e-12)
    # bound and identity sigma_par = tr G / 2 + s (1 - 2 a)
    assert np.all((got[:, 0] >= 0) & (got[:, 0] <= 1))
    tr = G[:, 0, 0] + G[:, 1, 1]
    s = np.hypot((G[:, 0, 0] - G[:, 1, 1]) / 2, (G[:, 0, 1] + G[:, 1, 0]) / 2)
    np.testing.assert_allclose(got[:, 1], tr / 2 + s * (1 - 2 * got[:, 0]), atol=1e-12)


# ---------------------------------------------------------------------------
# the episode kernel on hand-made maps
# ---------------------------------------------------------------------------

def _constant_maps(params, G, phi, psi):
    """Maps of a flow with a constant gradient G, unit maps (phi(dt), psi(dt)), interval maps (phi(n dt), ...)."""
    m = params.model()
    dt = params.flow.dt
    U = m.steps.sum()
    Gu = np.tile(G.ravel(), (U + 1, 1))
    Phiu = np.tile(phi(dt).ravel(), (U, 1))
    Psiu = np.tile(psi(dt).ravel(), (U, 1))
    J = m.steps.size
    Gd = np.tile(G.ravel(), (J + 1, 1))
    Phi = np.array([phi(n * dt).ravel() for n in m.steps])
    Psi = np.array([psi(n * dt).ravel() for n in m.steps])
    return m, Gu, Phiu, Psiu, Gd, Phi, Psi


def _run_kernel(m, maps, theta, policies, reference=BOTH_TOWARD, unit=1):
    P = len(policies)
    out = (np.zeros((P, 1, 2)), np.zeros((P, 1, 16), dtype=np.int64), np.zeros((P, 1, 16, 2)),
           np.zeros((P, 1, 16, 3)), np.zeros((P, 1)))
    mech.alignment_episodes(m, unit, *maps, theta, np.array(policies, dtype=np.int64), reference, *out, 0)
    return out


def test_passive_pair_in_a_pure_strain_turns_to_the_stretching_direction():
    lam = 1.0
    params = ControlParams(tau=0.3, T_max=0.9)
    G = np.diag([lam, -lam])
    phi = lambda t: np.diag([np.exp(lam * t), np.exp(-lam * t)])  # noqa: E731
    psi = lambda t: np.diag([np.expm1(lam * t) / lam, -np.expm1(-lam * t) / lam])  # noqa: E731
    m, *maps = _constant_maps(params, G, phi, psi)
    theta = 1.0
    time_avg, counts, state_sums, cf, R_lambda = _run_kernel(m, maps, theta, [passive()])
    # R(t) = (e^{lam t} cos theta, e^{-lam t} sin theta): a(t) = sin^2 of its angle, sigma_par = lam cos 2 angle
    t = params.flow.dt * np.arange(1, m.steps.sum() + 1)
    ang = np.arctan2(np.exp(-lam * t) * np.sin(theta), np.exp(lam * t) * np.cos(theta))
    assert time_avg[0, 0, 0] == pytest.approx(np.mean(np.sin(ang) ** 2), rel=1e-12)
    assert time_avg[0, 0, 1] == pytest.approx(np.mean(lam * np.cos(2 * ang)), rel=1e-12)
    # R_lambda = -ln(|R(T)| / |R(0)|) / T
    R_T = np.hypot(np.exp(lam * 0.9) * np.cos(theta), np.exp(-lam * 0.9) * np.sin(theta))
    assert R_lambda[0, 0] == pytest.approx(-np.log(R_T) / 0.9, rel=1e-12)
    assert counts.sum() == m.steps.size
    # the counterfactual against naive, decision by decision from the passive R(t_j): ln|Phi R| - ln|Phi R + Psi b|
    f, P3, S3 = params.f, phi(0.3), psi(0.3)
    R, want = np.array([np.cos(theta), np.sin(theta)]), 0.0
    for _ in range(3):
        want += np.log(np.linalg.norm(P3 @ R)) - np.log(np.linalg.norm(P3 @ R - 2 * f * S3 @ R))
        R = P3 @ R
    assert cf[..., 2].sum() == pytest.approx(want, rel=1e-10)
    # against the passive action itself: nothing to compare, every counterfactual exactly 0, the rest unchanged
    time_avg2, _, _, cf2, _ = _run_kernel(m, maps, theta, [passive()], reference=PASSIVE)
    np.testing.assert_array_equal(time_avg2, time_avg)
    assert np.all(cf2 == 0.0)


def test_counter_rotation_cancels_a_pure_rotation():
    # G = omega J with omega = -1.4 (a clockwise turn, sigma_perp = omega, weak CW: state 9 at c = 2.8);
    # action 12 gives b = 2 f R(t_j)_perp = -omega J R(t_j): R(t_j) is a fixed point, R stays put
    omega = -1.4
    params = ControlParams(tau=0.3, T_max=0.9, f=0.7)
    Jm = np.array([[0.0, -1.0], [1.0, 0.0]])
    rot = lambda t: np.array([[np.cos(omega * t), -np.sin(omega * t)], [np.sin(omega * t), np.cos(omega * t)]])  # noqa: E731
    psi = lambda t: np.linalg.solve(omega * Jm, rot(t) - np.eye(2))  # noqa: E731
    m, *maps = _constant_maps(params, omega * Jm, rot, psi)
    table = naive()
    table[9] = ACW2
    assert mech.counter_rotation(table)[9] == 1
    time_avg, counts, state_sums, cf, R_lambda = _run_kernel(m, maps, 0.4, [table, naive()])
    assert counts[0, 0, 9] == m.steps.size  # it stays in state 9
    # no strain: sigma_par = 0 (to round-off), a = 1/2; the pair does not grow
    assert abs(R_lambda[0, 0]) < 1e-13 and np.all(np.abs(time_avg[:, 0, 1]) < 1e-14)
    np.testing.assert_array_equal(time_avg[:, 0, 0], 0.5)
    # the counterfactual: naive from the same R shrinks it, ln|R_naive(tau)| < 0 = the counter-rotation's
    R0 = np.array([np.cos(0.4), np.sin(0.4)])
    R_naive = rot(0.3) @ R0 + psi(0.3) @ (-2 * 0.7 * R0)
    assert cf[0, 0, 9, 2] == pytest.approx(-m.steps.size * np.log(np.linalg.norm(R_naive)), rel=1e-10)
    assert np.all(cf[1] == 0.0)  # naive against naive


# ---------------------------------------------------------------------------
# the estimators
# ---------------------------------------------------------------------------

def _alignment(time=None, counts=None, state_sums=None, cf=None, policies=None, labels=("policy 0",)):
    P = len(labels)
    V = counts.shape[1]
    pol = np.zeros((P, 16), dtype=np.int64) if policies is None else policies
    return mech.Alignment(pol, tuple(labels), np.zeros((P, V, 2)) if time is None else time, counts,
                          np.zeros((P, V, 16, 2)) if state_sums is None else state_sums,
                          np.zeros((P, V, 16, 3)) if cf is None else cf, np.zeros((P, V)))


def test_ratio_estimate_is_the_plain_mean_with_one_decision_per_flow():
    rng = np.random.default_rng(0)
    V = 50
    counts = np.zeros((1, V, 16), dtype=np.int64)
    counts[0, :, 5] = 1
    cf = np.zeros((1, V, 16, 3))
    cf[0, :, 5, 0] = rng.normal(size=V)
    al = _alignment(counts=counts, cf=cf)
    m, se = al.counterfactual(0, (5,))
    ref = mean_stderr(cf[0, :, 5, 0])
    assert m == pytest.approx(ref[0]) and se == pytest.approx(ref[1])
    # pooled with a state never visited: the same; a state alone never visited: NaN
    assert al.counterfactual(0, (5, 6))[0] == pytest.approx(m)
    with np.errstate(invalid="ignore"):
        assert np.isnan(al.counterfactual(0, (6,))[0])


def test_ratio_estimate_weights_decisions_not_flows():
    counts = np.zeros((1, 2, 16), dtype=np.int64)
    counts[0, :, 0] = (3, 1)
    sums = np.zeros((1, 2, 16, 2))
    sums[0, :, 0, 0] = (3 * 0.6, 0.2)  # three decisions at 0.6, one at 0.2
    al = _alignment(counts=counts, state_sums=sums)
    assert al.conditional(0, (0,))[0] == pytest.approx(0.5)
    assert al.decisions(0, (0,)) == 4


# ---------------------------------------------------------------------------
# on real flows: the engine's episodes, bit for bit
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def measured():
    table = naive()
    table[[0, 4]] = ACW2  # counter-rotates in states 0 and 4 (strong CW)
    table[[3, 7]] = CW2  # and 3 and 7 (strong ACW)
    pols = np.array([table, naive(), passive()])
    return mech.measure_alignment(pols, n_flows=256, stream="test", labels=("table", "naive", "passive"))


def test_episodes_are_the_evaluation_engines(measured):
    ev = evaluate(measured.policies, n_flows=256, stream="test")
    assert measured.check_evaluation(ev) == 0.0
    # the counterfactual is exactly 0 wherever the table's action is naive's
    assert np.all(measured.cf_sums[0][:, [s for s in range(16) if s not in (0, 3, 4, 7)]] == 0.0)
    assert np.all(measured.cf_sums[1] == 0.0)
    assert measured.counter_rotating_states("table") == (0, 3, 4, 7)


def test_bounds_and_the_passive_growth_rate(measured):
    a = measured.time[..., 0]
    assert np.all((a >= 0) & (a <= 1))
    assert measured.counts.sum(axis=2).min() == measured.params.n_decisions
    # passive: the time average of sigma_par is the growth rate ln(|R(T)|/|R(0)|) / T = -R_lambda (to O(dt))
    p = measured.index("passive")
    d = measured.time[p, :, 1] + measured.R_lambda[p]
    assert abs(d.mean()) < 0.02 and np.abs(d).max() < 0.2
    # a separation aligned more often with stretching than compressing: a < 1/2 on average
    assert measured.time_average("passive")[0] < 0.45
    # every estimate is finite and its stderr positive where there are decisions
    for what in ("alignment", "sigma_par", "growth"):
        m, se = measured.counterfactual("table", (0, 3, 4, 7), what)
        assert np.isfinite(m) and se > 0


def test_coarser_sampling_agrees(measured):
    coarse = mech.measure_alignment(measured.policies, n_flows=256, stream="test", sample_steps=5)
    np.testing.assert_array_equal(coarse.counts, measured.counts)
    np.testing.assert_array_equal(coarse.R_lambda, measured.R_lambda)
    # the same episodes sampled 5 times less often: per flow within a few %, over flows within a few 0.001
    d = coarse.time[..., 0] - measured.time[..., 0]
    assert np.abs(d).max() < 0.05 and np.abs(d.mean(axis=1)).max() < 0.003


def test_verdict_form(measured):
    v = measured.verdict("table")
    # counter-rotating in the four strong-rotation states keeps the pair closer than naive, beyond 3 stderr at 256 flows
    assert v.n == 256 and v.margin > 3 * v.stderr and v.answer == v.labels[0] == "yes"
    assert v.effect == pytest.approx(measured.counterfactual("table", (0, 3, 4, 7))[0])
    assert "256 flows" in v.scale and v.detectable == pytest.approx(3 * v.stderr)
    assert measured.verdict("table", what="sigma_par").effect == pytest.approx(
        -measured.counterfactual("table", (0, 3, 4, 7), "sigma_par")[0])


# ---------------------------------------------------------------------------
# counter-rotation tables
# ---------------------------------------------------------------------------

def test_counter_rotation_table_of_known_tables():
    cr = naive()
    cr[[0, 1, 8]] = ACW2  # ACW where the flow turns CW (level_perp 0, 1): +1
    cr[[3, 14]] = CW2  # CW where it turns ACW: -1
    cr[2] = ACW2  # ACW where the flow turns ACW: not a counter-move
    K = 4
    pols = np.stack([naive()] * K)[:, None, :].repeat(2, axis=1)  # (K, B = 2, 16)
    pols[0, 0] = cr
    pols[1, 0] = cr
    pols[:, 1] = cr
    study = SimpleNamespace(policies=pols, best_policies=pols[0], betas=np.array([0.0, 0.3]), tau=0.3)
    t = mech.counter_rotation_table(study)
    expected = np.zeros(16, dtype=int)
    expected[[0, 1, 8]] = 1
    expected[[3, 14]] = -1
    np.testing.assert_array_equal(t.best[0], expected)
    assert t.states(0) == (0, 1, 3, 8, 14)
    share = np.where(expected != 0, 0.5, 0.0)
    np.testing.assert_array_equal(t.share[0], share)
    np.testing.assert_allclose(t.share_stderr[0], np.sqrt(share * (1 - share) / K))
    np.testing.assert_array_equal(t.share[1], expected != 0)
    assert np.all(t.share_stderr[1] == 0.0)
    row = t.summary()[0]
    assert row["contracting"]["best_states"] == [0, 1, 3] and row["expanding"]["best_states"] == [8, 14]
    assert row["contracting"]["share_runs"] == pytest.approx(0.5 * 3 / 8)
    assert "beta = 0.3" in t.text()
    assert max(len(line) for line in t.text().split("\n")) <= 78  # the book's text column


@pytest.fixture(scope="module")
def paper_study():
    return Study.load(DATA)


def test_paper_tables_counter_rotate_in_expanding_states_too(paper_study):
    t = mech.counter_rotation_table(paper_study)
    assert t.K == paper_study.policies.shape[0]
    assert np.all((t.share >= 0) & (t.share <= 1))
    assert t.states(t.beta_index(0.0)) == (0, 3, 4, 7, 8, 11)
    assert t.states(t.beta_index(0.5)) == ()
    # the best run is one of the runs: where it counter-rotates the share is at least 1/K
    assert np.all(t.share[t.best != 0] >= 1 / t.K)


def test_mechanism_summary_and_figures(paper_study):
    from lagpair.plots import mechanism as pm

    m = mech.mechanism_summary(paper_study, betas=(0.0, 0.5), n_flows=512)
    rows = {r["beta"]: r for r in m.summary()}
    assert rows[0.0]["counter_rotating_states"] == [0, 3, 4, 7, 8, 11]
    assert rows[0.0]["verdict"]["answer"] == "yes"  # the mechanism, at 512 test flows already beyond 3 stderr
    assert rows[0.5]["verdict"] is None and "no state" in m.text()
    assert max(len(line) for line in m.text().split("\n")) <= 78
    figs = [pm.mechanism_figure(m, 0.0), pm.mechanism_figure(m, 0.5, what="growth"),
            pm.counter_rotation_figure(m.table, 0.3)]
    assert len(figs[0].axes) == 2
    for fig in figs:
        plt.close(fig)
    with pytest.raises(ValueError, match=r"^beta: "):
        m.row(0.3)  # a beta of the study that was not measured


# ---------------------------------------------------------------------------
# bad input: a ValueError whose one line names the parameter
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, name", [
    ({"n_flows": 1}, "n_flows"), ({"sample_steps": 7}, "sample_steps"), ({"reference": 15}, "reference"),
    ({"stream": "nope"}, "stream"), ({"start": 3}, "start"), ({"labels": ("a",)}, "labels"),
    ({"policies": np.zeros(15, dtype=int)}, "policies"), ({"seed": -1}, "seed"),
])
def test_measure_alignment_bad_input(kwargs, name):
    args = {"policies": np.array([naive(), passive()]), "n_flows": 16, **kwargs}
    with pytest.raises(ValueError, match=rf"^{name}\W") as info:
        mech.measure_alignment(**args)
    assert "\n" not in str(info.value)


def test_other_bad_input(measured):
    with pytest.raises(ValueError, match=r"^states: "):
        measured.verdict("naive")  # naive counter-rotates nowhere
    with pytest.raises(ValueError, match=r"^states: "):
        measured.counterfactual("table", (0, 16))
    with pytest.raises(ValueError, match=r"^policy: "):
        measured.time_average("nobody")
    with pytest.raises(ValueError, match=r"^what: "):
        measured.time_average("table", "growth")
    with pytest.raises(ValueError, match=r"^study: "):
        mech.counter_rotation_table(object())
    from lagpair.plots import mechanism as pm

    with pytest.raises(ValueError, match=r"^mechanism: "):
        pm.mechanism_figure(measured, 0.0)
    with pytest.raises(ValueError, match=r"^table: "):
        pm.counter_rotation_figure(measured, 0.0)
