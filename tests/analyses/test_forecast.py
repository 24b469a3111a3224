"""The forecast reference (lagpair.analyses.forecast): kernel against its plain-NumPy oracle, and never below the heuristics."""
import numpy as np
import pytest

from lagpair.control import policies as P
from lagpair.model.actions import N_ACTIONS, RELATIVE, SWIMMERS
from lagpair.extensions import evaluate
from lagpair.analyses.forecast import forecast_episodes, forecast_gap, forecast_reference, forecast_taus, gains, gap_fraction
from lagpair.model.linear import flow_maps
from lagpair.model.params import ControlParams
from lagpair.extensions.observations import lift
from lagpair.conventions import COMING_OBSERVATIONS, N_OBSERVATION_STATES, OBSERVATIONS


@pytest.mark.parametrize("tau, beta", [(0.3, 0.0), (0.3, 0.4), (1.0, 0.2), (0.7, 0.0)])
def test_kernel_matches_plain_loop_over_the_actions(tau, beta):
    # 0.7 does not divide T_max = 5.5: the truncated last interval is priced by its own steps
    params = ControlParams(tau=tau)
    n = 12
    fc = forecast_taus([params], [beta], n_flows=n, seed=3, stream="test")[0]
    ev = fc.reference
    _, Phi, Psi, theta = flow_maps(params, n, 3, "test")
    for v in range(n):
        R_lambda, R_E, actions = forecast_reference(Phi[v], Psi[v], theta[v], beta, RELATIVE, SWIMMERS, params.steps,
                                                    params.flow.dt, params.f, params.lam_norm, params.T_max)
        assert abs(ev.R_lambda[0, v] - R_lambda) < 1e-12
        assert abs(ev.R_E[0, v] - R_E) < 1e-12
        steps = np.bincount(SWIMMERS[actions], weights=params.steps, minlength=3)
        np.testing.assert_array_equal(ev.counts[0, v], steps)
        np.testing.assert_array_equal(fc.actions[0, v], np.bincount(actions, minlength=N_ACTIONS))


def test_actions_and_ties():
    params = ControlParams(tau=0.3)
    fc = forecast_taus([params], [0.0, 0.3], n_flows=300, seed=1)[0]
    J = params.n_decisions
    assert (fc.actions.sum(axis=2) == J).all()
    # at beta = 0 actions 6 and 7 (both agents swim the same way: R unchanged) tie exactly with passive 0,
    # which the lowest-index rule takes; at beta > 0 they cost more for the same growth
    for beta in (0.0, 0.3):
        frac = fc.action_fractions(beta)
        assert frac.shape == (N_ACTIONS,) and frac[6] == frac[7] == 0.0
    # without swimming every action gives the same interval: the forecast is the passive policy, bit for bit
    still = params.replace(f=0.0)
    ref = forecast_episodes(still, 0.0, n_flows=300, seed=1)
    pas = evaluate(P.passive(), still, n_flows=300, seed=1, stream="test")
    np.testing.assert_array_equal(ref.R_lambda, pas.R_lambda)
    np.testing.assert_array_equal(ref.R_E, pas.R_E)


def test_same_flows_as_evaluate_and_one_pass_is_each_alone():
    taus = [ControlParams(tau=0.3), ControlParams(tau=1.0)]
    pols = P.all_heuristics()[[0, 40, 80]]
    both = forecast_taus(taus, [0.0, 0.5], n_flows=BLOCK_PLUS, seed=2, policies_list=[pols, pols[:1]])
    for t, params in enumerate(taus):
        ev = evaluate(pols if t == 0 else pols[:1], params, n_flows=BLOCK_PLUS, seed=2, stream="test")
        np.testing.assert_array_equal(both[t].policies.R_lambda, ev.R_lambda)
        np.testing.assert_array_equal(both[t].policies.R_E, ev.R_E)
        for b, beta in enumerate((0.0, 0.5)):
            alone = forecast_episodes(params, beta, n_flows=BLOCK_PLUS, seed=2)
            np.testing.assert_array_equal(alone.R_lambda[0], both[t].reference.R_lambda[b])
            np.testing.assert_array_equal(alone.R_E[0], both[t].reference.R_E[b])
    # block-aligned pieces give the same flows
    tail = forecast_episodes(taus[0], 0.0, n_flows=BLOCK_PLUS - 256, seed=2, start=256)
    np.testing.assert_array_equal(tail.R_lambda[0], both[0].reference.R_lambda[0, 256:])


BLOCK_PLUS = 256 + 40


@pytest.mark.parametrize("tau", [0.3, 1.0])
def test_never_below_the_best_heuristic(tau):
    fc = forecast_taus([ControlParams(tau=tau)], [0.0, 0.3], n_flows=2000, seed=0,
                       policies_list=[P.all_heuristics()])[0]
    for beta in (0.0, 0.3):
        diff, se = fc.difference(beta)  # against the best of the 81 on the same flows
        assert diff > -3 * se
        # and by far: it is above by many paired stderrs (about +0.8 at tau = 0.3, +0.2 at tau = 1)
        assert diff > 10 * se


def test_gap_fraction_delta_method():
    rng = np.random.default_rng(0)
    H = rng.normal(size=4000)
    F = H + 1.0 + 0.3 * rng.normal(size=4000)
    assert gap_fraction(H, H, F).fraction[0] == 0.0
    half = gap_fraction(H + 0.5 * (F - H), H, F)
    assert abs(half.fraction[0] - 0.5) < 1e-12 and half.stderr[0] < 1e-12
    L = H + 0.4 + 0.5 * rng.normal(size=4000)
    gap = gap_fraction(L, H, F)
    boot = []
    for _ in range(300):
        i = rng.integers(0, 4000, 4000)
        boot.append((L[i] - H[i]).mean() / (F[i] - H[i]).mean())
    assert abs(gap.stderr[0] / np.std(boot) - 1) < 0.2


def test_forecast_gap_places_heuristics_at_zero_and_naive_below():
    params = ControlParams(tau=0.3)
    H = P.all_heuristics()
    gap = forecast_gap(np.stack([P.naive(), P.passive()]), params, 0.0, n_flows=512, seed=0)
    assert gap.reach > 10 * gap.reach_stderr
    # naive is the best heuristic at beta = 0, tau = 0.3 on these flows, so its fraction is 0 exactly
    assert np.array_equal(H[gap.heuristic], P.naive()) and gap.fraction[0] == 0.0 and gap.stderr[0] == 0.0
    assert gap.fraction[1] < 0


@pytest.mark.parametrize("call, name", [
    (lambda: forecast_episodes(None, -0.1, n_flows=10), "beta"),
    (lambda: forecast_episodes(None, 0.0, n_flows=1), "n_flows"),
    (lambda: forecast_episodes(None, 0.0, n_flows=10, stream="training"), "stream"),
    (lambda: forecast_episodes(None, 0.0, n_flows=10, start=5), "start"),
    (lambda: forecast_taus([ControlParams()], [0.0, -1.0], n_flows=10), "beta"),
    (lambda: forecast_gap(P.naive(), None, 0.0, n_flows=10, heuristic=81), "heuristic"),
])
def test_bad_input_names_the_parameter(call, name):
    with pytest.raises(ValueError) as err:
        call()
    msg = str(err.value)
    assert msg.startswith(f"{name}:") and "\n" not in msg


def test_gains_and_figure():
    import matplotlib.pyplot as plt

    from lagpair.plots.forecast import forecast_gains_figure

    taus = [ControlParams(tau=0.3), ControlParams(tau=1.0)]
    pols = np.vstack([P.all_heuristics(), P.naive()[None], P.passive()[None]])
    fcs = forecast_taus(taus, [0.0, 0.3], n_flows=300, seed=0, policies_list=[pols, pols])
    g = gains(fcs, 0.0)
    assert g["policies"].shape == (2, 2) and (g["forecast"] > 0).all()
    # each extra row is the same as forecast_gap's on the same flows
    gap = forecast_gap(pols[81:], taus[1], 0.0, n_flows=300, seed=0)
    np.testing.assert_allclose(g["fraction"][1], gap.fraction, rtol=0, atol=1e-14)
    fig = forecast_gains_figure(fcs, betas=(0.0, 0.3), labels=("naive", "passive"))
    assert len(fig.axes) == 2
    plt.close(fig)
    fig = forecast_gains_figure(fcs, betas=(0.0, 0.3), labels=("learned",), matched=True)
    assert len(fig.axes[0].containers) == 2  # the forecast and one policy per panel
    plt.close(fig)


# ---------------------------------------------------------------------------
# every observation model
# ---------------------------------------------------------------------------

#: The paper model's forecast_gap(all_heuristics()[[3, 50]], ControlParams(), 0.2, n_flows=256) as computed before
#: the tables were checked against the observation model (fraction, its stderr, the reach, the best heuristic's row).
PAPER_GAP = ([-0.3069940290985573, -0.10707573822164854], [0.0467235879445009, 0.02537776089147179],
             0.8086266786614755, 80)


@pytest.fixture(scope="module")
def paper_gap():
    gap = forecast_gap(P.all_heuristics()[[3, 50]], ControlParams(), 0.2, n_flows=256)
    np.testing.assert_array_equal(gap.fraction, PAPER_GAP[0])  # bit for bit (the shortest repr of a float64)
    np.testing.assert_array_equal(gap.stderr, PAPER_GAP[1])
    assert gap.reach == PAPER_GAP[2] and gap.heuristic == PAPER_GAP[3]
    return gap


def paper_gap_forecast(beta):
    """The paper model's forecast R_tot per flow on the flows of :data:`PAPER_GAP`."""
    return forecast_episodes(ControlParams(), beta, n_flows=256).R_tot(beta)[0]


@pytest.mark.parametrize("observation", [o for o in OBSERVATIONS if o not in COMING_OBSERVATIONS])
def test_forecast_gap_for_every_observation_model(observation, paper_gap):
    """A 16-state table lifted to a richer model acts as it does on every flow, and the forecast sees no
    observation: the gap of lifted tables is the paper's, bit for bit; a table that uses the richer states is
    placed on the same flows as evaluate sees them."""
    params = ControlParams(observation=observation)
    S = N_OBSERVATION_STATES[observation]
    gap = forecast_gap(lift(P.all_heuristics()[[3, 50]], observation), params, 0.2, n_flows=256)
    for field in ("fraction", "stderr", "gain", "gain_stderr"):
        np.testing.assert_array_equal(getattr(gap, field), getattr(paper_gap, field))
    assert (gap.reach, gap.reach_stderr, gap.heuristic) == (paper_gap.reach, paper_gap.reach_stderr,
                                                             paper_gap.heuristic)
    rich = np.random.default_rng(S).integers(0, N_ACTIONS, size=(2, S))
    fc = forecast_taus([params], [0.2], n_flows=256, policies_list=[rich])[0]
    ev = evaluate(rich, params, n_flows=256, stream="test")
    np.testing.assert_array_equal(fc.policies.R_lambda, ev.R_lambda)
    np.testing.assert_array_equal(fc.policies.R_E, ev.R_E)
    np.testing.assert_array_equal(fc.R_tot(0.2), paper_gap_forecast(0.2))


def test_forecast_gap_of_the_coming_observation(paper_gap):
    """"ahead" has no paper state: the 81 heuristics are placed under the paper's observation on the same flows,
    so a table that does not read the state (naive, passive) has the paper's gap bit for bit, and a table
    that does is placed on the flows evaluate sees."""
    params = ControlParams(observation="ahead")
    H = P.all_heuristics()
    constant = H[[P.NAIVE_ROW, P.PASSIVE_ROW]]
    gap = forecast_gap(constant, params, 0.2, n_flows=256)
    want = forecast_gap(constant, ControlParams(), 0.2, n_flows=256)
    for field in ("fraction", "stderr", "gain", "gain_stderr"):
        np.testing.assert_array_equal(getattr(gap, field), getattr(want, field))
    assert (gap.reach, gap.heuristic) == (paper_gap.reach, paper_gap.heuristic)
    table = np.random.default_rng(8).integers(0, N_ACTIONS, size=(1, 16))
    gap = forecast_gap(table, params, 0.2, n_flows=256)
    R = evaluate(table, params, n_flows=256, stream="test").R_tot(0.2)[0]
    best = evaluate(H[[paper_gap.heuristic]], ControlParams(), n_flows=256, stream="test").R_tot(0.2)[0]
    np.testing.assert_allclose(gap.gain, np.mean(R - best), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("observation", OBSERVATIONS)
def test_tables_of_another_model_are_refused(observation):
    params = ControlParams(observation=observation)
    S = N_OBSERVATION_STATES[observation]
    for other in sorted(set(N_OBSERVATION_STATES.values()) - {S}):
        table = np.zeros((1, other), dtype=np.int64)
        with pytest.raises(ValueError, match=rf"^policies: must have shape \(P, {S}\)"):
            forecast_gap(table, params, 0.0, n_flows=8)
        with pytest.raises(ValueError, match=rf"^policies_list: must have shape \(P, {S}\)"):
            forecast_taus([params], [0.0], n_flows=8, policies_list=[table])


# ---------------------------------------------------------------------------
# the two-interval forecast
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("tau", [0.5, 0.4, 2.0])
def test_two_interval_kernel_equals_numpy_reference(tau):
    # tau = 0.4: a shortened last interval; tau = 2: three decisions, the last with one interval left
    from lagpair.analyses.forecast import two_interval_reference, two_interval_taus

    params = ControlParams(tau=tau)
    betas = [0.0, 0.3, 1.0]
    ev = two_interval_taus([params], betas, n_flows=24, seed=3, stream="test")[0]
    _, Phi, Psi, theta = flow_maps(params, 24, 3, "test")
    for b, beta in enumerate(betas):
        for v in range(24):
            rl, re, _ = two_interval_reference(Phi[v], Psi[v], theta[v], beta, RELATIVE, SWIMMERS, params.steps,
                                               params.flow.dt, params.f, params.lam_norm, params.T_max)
            assert ev.R_lambda[b, v] == pytest.approx(rl, rel=1e-9, abs=1e-12)
            assert ev.R_E[b, v] == pytest.approx(re, rel=1e-12, abs=1e-15)


def test_two_interval_worked_case_and_flows():
    # one decision left (tau = T_max): the two-interval forecast is the one-interval one, bit for bit
    from lagpair.analyses.forecast import two_interval_taus

    params = ControlParams(tau=5.5)
    two = two_interval_taus([params], [0.0, 0.5], n_flows=64, seed=1)[0]
    one = forecast_taus([params], [0.0, 0.5], n_flows=64, seed=1)[0].reference
    np.testing.assert_array_equal(two.R_lambda, one.R_lambda)
    np.testing.assert_array_equal(two.R_E, one.R_E)
    # several taus on one pass: each the same as alone
    both = two_interval_taus([ControlParams(tau=1.0), ControlParams(tau=2.0)], [0.3], n_flows=64, seed=1)
    alone = two_interval_taus([ControlParams(tau=2.0)], [0.3], n_flows=64, seed=1)[0]
    np.testing.assert_array_equal(both[1].R_lambda, alone.R_lambda)
    with pytest.raises(ValueError, match="^beta"):
        two_interval_taus([params], [-1.0], n_flows=8)
    with pytest.raises(ValueError, match="^start"):
        two_interval_taus([params], [0.0], n_flows=8, start=3)
