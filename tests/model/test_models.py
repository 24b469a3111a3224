"""The linear (tangent) and the two-particle models: kernels versus references, rewards, conventions, agreement."""
import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.analyses import diagnostics as D
from lagpair.analyses import sensitivity as S
from lagpair.control import policies as P
from lagpair.model.actions import AGENT_DIRECTIONS, RELATIVE, SWIMMERS
from lagpair.conventions import decision_steps
from lagpair.control.evaluation import evaluate
from lagpair.model.flow import FlowParams, ou_series_reference, velocity_gradient, velocity_gradient_reference
from lagpair.model.integrators import scheme_index, tangent_step
from lagpair.model.linear import LANES, allocate_realizations, episode_reference, interval_maps_reference, realize
from lagpair.model.pair import pair_episode, pair_episode_reference
from lagpair.model.params import ControlParams
from lagpair.model.sampling import BLOCK, block_generator, draw_realization
from lagpair.model.states import state_of_sigmas

FP = FlowParams()
HEURISTIC_CODES = [(2, 2, 0, 0), (0, 0, 2, 2), (2, 1, 1, 0), (1, 2, 2, 0)]


def _realization(seed=0, block=0, tau=0.3, last="truncate"):
    """One realization drawn the NumPy way (order of sampling.draw_realization), with its steps."""
    steps = decision_steps(tau, last=last)
    rng = block_generator(seed, "validation", block)
    x0, y0, theta = rng.random(), rng.random(), 2 * np.pi * rng.random()
    amps = ou_series_reference(rng, int(steps.sum()), FP.sigma, FP.decay, FP.noise)
    return amps, x0, y0, theta, steps


def _policies(seed=0):
    rng = np.random.default_rng(seed)
    tables = [P.naive(), P.passive()] + [P.heuristic(c) for c in HEURISTIC_CODES]
    tables += [rng.integers(0, 15, size=16) for _ in range(3)]  # random tables use every action
    return np.stack(tables).astype(np.int64)


# ---------------------------------------------------------------------------
# decision intervals (conventions.LAST_INTERVAL)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("tau,last,expected", [
    (0.3, "truncate", [30] * 18 + [10]),
    (0.3, "drop", [30] * 18),
    (1.0, "truncate", [100] * 5 + [50]),
    (1.0, "drop", [100] * 5),
    (0.01, "truncate", [1] * 550),
    (0.01, "drop", [1] * 550),
    (0.5, "truncate", [50] * 11),
    (0.5, "drop", [50] * 11),
    (5.5, "truncate", [550]),
])
def test_decision_steps(tau, last, expected):
    steps = decision_steps(tau, last=last)
    np.testing.assert_array_equal(steps, expected)
    if last == "truncate":
        assert steps.sum() == 550  # the intervals end exactly at T_max
    assert ControlParams(tau=tau, last=last).n_decisions == len(expected)


def test_decision_steps_errors():
    with pytest.raises(ValueError, match="tau: must be a positive whole multiple of dt"):
        decision_steps(0.015)
    with pytest.raises(ValueError, match="tau: must be > 0"):
        decision_steps(0.0)
    with pytest.raises(ValueError, match="last: must be one of"):
        decision_steps(0.3, last="round")
    for last in ("drop", "truncate"):  # tau > T_max is refused, not read as one interval of T_max
        with pytest.raises(ValueError, match="tau: must be <= T_max"):
            decision_steps(6.0, last=last)


# ---------------------------------------------------------------------------
# kernels versus NumPy references
# ---------------------------------------------------------------------------

def test_draw_realization_equals_numpy_order():
    amps_ref, x0, y0, theta, steps = _realization(seed=3, block=1)
    rng = block_generator(3, "validation", 1)
    amps = np.empty_like(amps_ref)
    out = draw_realization(rng, FP.L, FP.sigma, FP.decay, FP.noise, amps)
    np.testing.assert_array_equal(out, (x0, y0, theta))
    np.testing.assert_array_equal(amps, amps_ref)


def _kernel_maps(seed=0, block=0, tau=0.3, last="truncate", integrator="heun"):
    """Realization 0 of (seed, "validation", block) reduced by the kernel (lagpair.model.linear.realize, one lane).

    Returns (amps, x0, y0, theta, steps, G (J+1, 2, 2), Phi, Psi (J, 2, 2)); the realization is checked
    to be the NumPy-drawn one of :func:`_realization` (same generator, same order).
    """
    amps, x0, y0, theta, steps = _realization(seed, block, tau, last)
    model = ControlParams(tau=tau, last=last, integrator=integrator).model()
    re = allocate_realizations(model, lanes=1)
    realize(block_generator(seed, "validation", block), model, re, 1)
    np.testing.assert_array_equal(re.amps[0], amps)
    assert (re.x0[0], re.y0[0], re.theta[0]) == (x0, y0, theta)
    J = steps.size
    return (amps, x0, y0, theta, steps, re.G[0].reshape(J + 1, 2, 2), re.Phi[0].reshape(J, 2, 2),
            re.Psi[0].reshape(J, 2, 2))


@pytest.mark.parametrize("tau", [0.3, 1.0])
def test_interval_maps_equal_reference(tau):
    amps, x0, y0, theta, steps, G, Phi, Psi = _kernel_maps(seed=1, tau=tau)
    G_r, Phi_r, Psi_r = interval_maps_reference(amps, FP.k, FP.dt, x0, y0, steps)
    # G has J + 1 rows: the gradient at each decision time and at T_max
    assert G.shape == G_r.shape == (steps.size + 1, 2, 2)
    for a, b in ((G, G_r), (Phi, Phi_r), (Psi, Psi_r)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())
    assert np.isfinite(G).all() and np.isfinite(Phi).all() and np.isfinite(Psi).all()


@pytest.mark.parametrize("integrator", ["euler", "heun", "rk4"])
def test_realization_maps_do_not_depend_on_lane_or_companions(integrator):
    # the maps of a realization are the same bits with 15 companions, alone (one-lane buffers) or in a
    # partial group (the SIMD loop over lanes must not change the arithmetic of any lane)
    model = ControlParams(tau=0.5, integrator=integrator).model()
    full = allocate_realizations(model)
    assert full.x0.shape == (LANES,) == (16,)
    realize(block_generator(9, "validation", 2), model, full, LANES)
    alone = allocate_realizations(model, lanes=1)
    rng = block_generator(9, "validation", 2)
    for w in range(LANES):
        realize(rng, model, alone, 1)
        for name in ("amps", "x0", "y0", "theta", "G", "Phi", "Psi"):
            assert np.array_equal(getattr(alone, name)[0], getattr(full, name)[w]), (w, name)
    part = allocate_realizations(model)
    rng = block_generator(9, "validation", 2)
    for first, count in ((0, 5), (5, 11)):
        realize(rng, model, part, count)
        for name in ("G", "Phi", "Psi", "theta"):
            assert np.array_equal(getattr(part, name)[:count], getattr(full, name)[first:first + count]), name
    # buffers of another width (7 lanes: no multiple of the SIMD width) give the same bits as well
    seven = allocate_realizations(model, lanes=7)
    rng = block_generator(9, "validation", 2)
    for first in range(0, LANES, 7):
        count = min(7, LANES - first)
        realize(rng, model, seven, count)
        assert np.array_equal(seven.Phi[:count], full.Phi[first:first + count])
        assert np.array_equal(seven.G[:count], full.G[first:first + count])


@pytest.mark.parametrize("integrator", ["euler", "heun", "rk4"])
def test_realization_maps_chain_the_scalar_tangent_step(integrator):
    # the batched maps are the scalar stepper of lagpair.model.integrators chained, bit for bit: over each unit of
    # model.unit steps Phi_u <- M Phi_u, Psi_u <- M Psi_u + N from the identity, then over each interval
    # Phi <- Phi_u Phi, Psi <- Phi_u Psi + Psi_u (linear.compose); G the gradient at the start of the interval
    p = ControlParams(tau=1.0, integrator=integrator)
    model = p.model()
    assert model.unit == 5
    re = allocate_realizations(model, lanes=1)
    realize(block_generator(4, "validation", 0), model, re, 1)
    amps, scheme = re.amps[0], scheme_index(integrator)
    U, GS = np.empty((4, 2, 1)), np.empty((4, 4, 1))
    x, y, n = re.x0[0], re.y0[0], 0

    def then(A, P, Q, B):
        return ((A[0] * P[0] + A[1] * P[2], A[0] * P[1] + A[1] * P[3], A[2] * P[0] + A[3] * P[2],
                 A[2] * P[1] + A[3] * P[3]),
                (A[0] * Q[0] + A[1] * Q[2] + B[0], A[0] * Q[1] + A[1] * Q[3] + B[1],
                 A[2] * Q[0] + A[3] * Q[2] + B[2], A[2] * Q[1] + A[3] * Q[3] + B[3]))

    eye, zero = (1.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 0.0)
    for j, m in enumerate(p.steps):
        P, Q = eye, zero
        for u in range(m // model.unit):
            Pu, Qu = eye, zero
            for i in range(model.unit):
                x, y, M, N = tangent_step(scheme, amps[n], 0.5 * (amps[n] + amps[n + 1]), amps[n + 1], model.kappa,
                                          model.dt, x, y, U, GS)
                if u == 0 and i == 0:
                    assert np.array_equal(GS[0, :, 0], re.G[0, j])
                Pu, Qu = then(M, Pu, Qu, N)
                n += 1
            P, Q = then(Pu, P, Q, Qu)
        assert np.array_equal(re.Phi[0, j], P) and np.array_equal(re.Psi[0, j], Q), j
    assert np.array_equal(re.G[0, -1], velocity_gradient(amps[n], model.kappa, x, y)[2:])


def _episode_kernel(policies, params, seed):
    """(R_lambda, R_E) per policy of the evaluation kernel on realization 0 of (seed, "validation")."""
    ev = evaluate(policies, params, n_flows=1, seed=seed)
    return ev.R_lambda[:, 0], ev.R_E[:, 0]


@pytest.mark.parametrize("tau", [0.3, 1.0])
def test_linear_episode_and_trace_equal_references(tau):
    amps, x0, y0, theta, steps, G, Phi, Psi = _kernel_maps(seed=2, tau=tau)
    p = ControlParams(tau=tau)
    model = p.model()
    pols = _policies()
    rl_all, re_all = _episode_kernel(pols, p, seed=2)
    for policy, rl, re in zip(pols, rl_all, re_all):
        args = (G, Phi, Psi, theta, policy, RELATIVE, SWIMMERS, steps, FP.dt, p.f, p.c, p.lam_norm, p.T_max)
        rl_r, re_r, states, actions, growth, sp_r, sq_r = episode_reference(*args)
        assert rl == pytest.approx(rl_r, rel=1e-10, abs=1e-12)
        assert re == pytest.approx(re_r, rel=1e-12, abs=1e-14)
        J = steps.size
        rec = [np.empty(J), np.empty(J), np.empty(J, np.int64), np.empty(J, np.int64), np.empty(J)]
        D.linear_trace(model, G.reshape(J + 1, 4), Phi.reshape(J, 4), Psi.reshape(J, 4), theta, policy, *rec)
        for a, b in zip(rec, (sp_r, sq_r, states, actions, growth)):
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10)
        np.testing.assert_array_equal(rec[2], states)
        np.testing.assert_array_equal(rec[3], actions)
        assert -rec[4].sum() / p.T_max == pytest.approx(rl, rel=1e-12, abs=1e-14)


def test_pair_episode_equals_reference():
    amps, x0, y0, theta, steps = _realization(seed=4)
    p = ControlParams()
    for delta0 in (1e-6, 1e-3):
        for policy in _policies()[[0, 1, 2, 6, 7]]:
            rl, re, d = pair_episode(p.replace(delta0=delta0).model(), amps, x0, y0, theta, policy)
            rl_r, re_r, d_r, path1, path2 = pair_episode_reference(amps, FP.k, FP.dt, x0, y0, theta, delta0, policy,
                                                                   AGENT_DIRECTIONS, SWIMMERS, steps, p.f, p.c,
                                                                   p.lam_norm, p.T_max)
            # the reference forms X_2 = X_1 + R and subtracts again: round-off eps |X| / delta0 per step.
            # Not at conventions.DELTA0 = 1e-11: there that round-off of the reference alone reaches
            # ~1e-4 in R_lambda; the kernel at the default separation is checked against the linear
            # model instead (test_two_models_agree_within_three_paired_stderr, test_evaluation.py).
            assert rl == pytest.approx(rl_r, rel=1e-7, abs=1e-9)
            assert re == pytest.approx(re_r, rel=1e-12, abs=1e-14)
            assert d == pytest.approx(d_r, rel=1e-6)
            assert np.linalg.norm(path2[-1] - path1[-1]) == pytest.approx(d_r, rel=1e-12)
            # Eq. (Rtot): the sum of r_lambda telescopes to -ln(dX(T_max)/dX(0)) / T_max
            assert rl == pytest.approx(-np.log(d / delta0) / p.T_max, rel=1e-10, abs=1e-12)


def test_trace_episodes_equal_reference_and_evaluate():
    pols = _policies()[[0, 1, 2, 3, 7]]
    tr = D.trace_episodes(pols, n_flows=BLOCK + 3, seed=5, stream="validation")
    ref = D.trace_episodes_reference(pols, n_flows=2, seed=5, stream="validation")
    for name in ("sig_par", "sig_perp", "log_growth"):
        np.testing.assert_allclose(getattr(tr, name)[:, :2], getattr(ref, name), rtol=1e-8, atol=1e-8)
    for name in ("states", "actions"):
        np.testing.assert_array_equal(getattr(tr, name)[:, :2], getattr(ref, name))
    ev = evaluate(pols, n_flows=BLOCK + 3, seed=5)
    np.testing.assert_allclose(tr.R_lambda(), ev.R_lambda, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(tr.R_E(), ev.R_E, rtol=1e-12, atol=1e-13)


# ---------------------------------------------------------------------------
# the linear model is Heun's method on the tangent dynamics, stepped directly
# ---------------------------------------------------------------------------

def _direct_heun(amps, x0, y0, theta, policy, steps, f, c, T_max):
    """Heun steps of (X, R): dX/dt = u(X), dR/dt = G(X) R + b_j, b_j frozen (Eq. velocity), no renormalization."""
    X = np.array([x0, y0])
    R = np.array([np.cos(theta), np.sin(theta)])
    n = 0
    for m in steps:
        d = np.linalg.norm(R)
        e, perp = R / d, np.array([-R[1], R[0]]) / d
        _, G = velocity_gradient_reference(amps[n], X, FP.k)
        a = policy[int(state_of_sigmas(e @ G @ e, perp @ G @ e, c))]
        b = f * d * (RELATIVE[a, 0] * e + RELATIVE[a, 1] * perp)
        for _ in range(m):
            u1, G1 = velocity_gradient_reference(amps[n], X, FP.k)
            u2, G2 = velocity_gradient_reference(amps[n + 1], X + FP.dt * u1, FP.k)
            R_pred = R + FP.dt * (G1 @ R + b)
            R = R + 0.5 * FP.dt * ((G1 @ R + b) + (G2 @ R_pred + b))
            X = X + 0.5 * FP.dt * (u1 + u2)
            n += 1
    return -np.log(np.linalg.norm(R)) / T_max


@pytest.mark.parametrize("tau", [0.3, 1.0])
def test_linear_model_equals_direct_heun_stepping(tau):
    amps, x0, y0, theta, steps = _realization(seed=6, tau=tau)
    p = ControlParams(tau=tau)
    pols = _policies()[[0, 1, 2, 4, 6, 8]]
    for policy, rl in zip(pols, _episode_kernel(pols, p, seed=6)[0]):
        assert rl == pytest.approx(_direct_heun(amps, x0, y0, theta, policy, steps, p.f, p.c, p.T_max),
                                   rel=1e-9, abs=1e-11)


# ---------------------------------------------------------------------------
# rewards (Eqs. rlambda, rE, Rtot)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("model", ["linear", "pair"])
@pytest.mark.parametrize("tau", [0.3, 1.0])
def test_baseline_energy_rewards(model, tau):
    p = ControlParams(tau=tau)
    ev = evaluate(np.stack([P.naive(), P.passive()]), p, n_flows=20, seed=1, model=model)
    # truncate: sum_j tau_j = T_max, so naive R_E = -2 lambda exactly, passive 0
    np.testing.assert_allclose(ev.R_E[0], -2 * p.lam_norm, rtol=1e-13)
    np.testing.assert_array_equal(ev.R_E[1], 0.0)
    drop = p.replace(last="drop")
    ev = evaluate(P.naive(), drop, n_flows=5, seed=1, model=model)
    np.testing.assert_allclose(ev.R_E[0], -2 * p.lam_norm * drop.n_decisions * tau / p.T_max, rtol=1e-13)


def test_R_lambda_is_the_log_growth_of_the_separation():
    # linear model: -T_max R_lambda = ln(|R(T_max)| / |R(0)|) from an unrenormalized direct integration
    amps, x0, y0, theta, steps = _realization(seed=0, block=0)
    ev = evaluate(_policies()[:3], n_flows=1, seed=0)
    for i, policy in enumerate(_policies()[:3]):
        p = ControlParams()
        assert ev.R_lambda[i, 0] == pytest.approx(_direct_heun(amps, x0, y0, theta, policy, steps, p.f, p.c,
                                                               p.T_max), rel=1e-9)


def test_passive_R_lambda_does_not_depend_on_tau():
    # with last="truncate" every tau uses the same flows and passive R_lambda telescopes to ln dX(T_max)
    ev = [evaluate(P.passive(), ControlParams(tau=tau), n_flows=50, seed=2).R_lambda[0] for tau in (0.01, 0.3, 1.0)]
    np.testing.assert_allclose(ev[0], ev[1], rtol=1e-9)
    np.testing.assert_allclose(ev[0], ev[2], rtol=1e-9)


def test_drop_episode_is_the_prefix_of_the_truncate_episode():
    # Realization 0 of each block is the same under both conventions (the stream starts alike),
    # so evaluate(last="drop") must equal the first floor(T_max/tau) intervals of the truncate episode.
    pols = _policies()[:6]
    for tau in (0.3, 1.0):
        sens = S.sensitivity_last(pols, tau=tau, n_flows=BLOCK + 1, seed=3)
        ev = evaluate(pols, ControlParams(tau=tau, last="drop"), n_flows=BLOCK + 1, seed=3)
        for v in (0, BLOCK):
            np.testing.assert_allclose(sens.R_lambda[1, :, v], ev.R_lambda[:, v], rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(sens.R_E[1, :, v], ev.R_E[:, v], rtol=1e-12, atol=1e-13)
        ev_t = evaluate(pols, ControlParams(tau=tau), n_flows=BLOCK + 1, seed=3)
        np.testing.assert_allclose(sens.R_lambda[0], ev_t.R_lambda, rtol=1e-12, atol=1e-13)


def test_sensitivity_c_leaves_state_blind_policies_unchanged():
    pols = np.stack([P.naive(), P.passive(), P.heuristic((1, 2, 2, 0))])
    sens = S.sensitivity_c(pols, cs=(2.0, 2.8), n_flows=300, seed=4)
    d, se = sens.difference("R_lambda")
    np.testing.assert_array_equal(d[:, :2], 0.0)
    # the heuristic does depend on c: with c = 2.0 fewer states are "strong expansion" (passive there)
    assert abs(d[0, 2]) > 4 * se[0, 2]
    t = sens.table()
    assert len(t.rows) == 2 * 3 and t.rows[0][:2] == ["2.0", "policy 0"]
    assert t.rows[5][4] == f"{d[1, 2]:.3f} ± {se[1, 2]:.3f}"  # the reference's own difference: 0
    assert "variant - 2.8" in t.caption and "300 flows" in t.caption
    with pytest.raises(ValueError, match="^digits:"):
        sens.table(digits=0)


# ---------------------------------------------------------------------------
# the two models agree within statistical error (tau = 0.3)
# ---------------------------------------------------------------------------

N_COMPARE = 2000  # budget of the model comparison: 2000 flows, seed 11, stream "validation"


def test_two_models_agree_within_three_paired_stderr():
    # At the default delta0 (conventions.DELTA0 = 1e-11, inside the linear-regime window of chapter 2)
    # the pair model stays linear on practically every flow; see the next test for larger delta0.
    pols = _policies()[:6]
    params = ControlParams()
    assert params.delta0 == cv.DELTA0
    sens = S.compare_models(pols, params, n_flows=N_COMPARE, seed=11)
    d, se = sens.difference("R_lambda")
    assert np.all(se[1] > 0)
    assert np.all(np.abs(d[1]) < 3 * se[1]), (d[1], se[1])
    dE, seE = sens.difference("R_E")
    assert np.all(np.abs(dE[1]) <= 3 * seE[1] + 1e-12)
    # and both agree with the unpaired means within 3 combined stderr
    m, s = sens.mean("R_lambda")
    assert np.all(np.abs(m[1] - m[0]) < 3 * np.hypot(s[0], s[1]))


def test_finite_separation_bias_grows_with_delta0():
    # The comparison can fail: at delta0 = 1e-4 the pairs leave the linear regime and grow more slowly,
    # while at the default delta0 the same flows show no bias.
    sens = S.sensitivity_delta0(P.passive(), delta0s=(cv.DELTA0, 1e-6, 1e-4), n_flows=1000, seed=12)
    d, se = sens.difference("R_lambda")
    assert abs(d[1, 0]) < 3 * se[1, 0]
    assert d[3, 0] > 5 * se[3, 0]
    assert d[3, 0] - d[1, 0] > 3 * np.hypot(se[1, 0], se[3, 0])
    # the paired bias grows with delta0: much larger at 1e-4 than at 1e-6
    assert d[3, 0] - d[2, 0] > 3 * np.hypot(se[2, 0], se[3, 0])
    # final separations follow from R_lambda; from the default delta0 every passive pair stays below L/2pi
    dx = S.final_separation(sens.R_lambda[2, 0], 1e-6, 5.5)
    assert np.all(dx > 0) and np.median(dx) > 1e-6
    dx_default = S.final_separation(sens.R_lambda[1, 0], cv.DELTA0, 5.5)
    assert dx_default.max() < 1 / (2 * np.pi) < dx.max()


def test_visitation_frequencies_and_rebinning():
    pols = np.stack([P.naive(), P.passive(), P.heuristic((1, 2, 2, 0))])
    tr = D.trace_episodes(pols, n_flows=300, seed=8)
    freqs, se = D.visitation(tr.states, stderr=True)
    for p in range(3):
        np.testing.assert_allclose(freqs[p], np.bincount(tr.states[p].ravel(), minlength=16) / tr.states[p].size)
    np.testing.assert_allclose(freqs.sum(axis=-1), 1.0)
    assert np.all(se > 0) and np.all(se < 0.02)
    # the traced states are the NumPy states of the traced sigmas
    np.testing.assert_array_equal(state_of_sigmas(tr.sig_par, tr.sig_perp, 2.8), tr.states)
    # visitation_vs_c: re-binning (state-blind policies) and re-tracing (others) agree with direct traces
    vc = D.visitation_vs_c(pols, (2.0, 2.8), n_flows=300, seed=8)
    np.testing.assert_allclose(vc[1], freqs)
    direct = D.visitation(D.trace_episodes(pols, ControlParams(c=2.0), n_flows=300, seed=8).states)
    np.testing.assert_allclose(vc[0], direct)
    with pytest.raises(ValueError, match="c: must be > 0"):
        D.visitation_vs_c(pols, (0.0,), n_flows=10)
    with pytest.raises(ValueError, match="states must have shape"):
        D.visitation(np.zeros(5, dtype=int))


def test_diagnostics_input_errors():
    with pytest.raises(ValueError, match="stream: must be one of"):
        D.trace_episodes(P.naive(), n_flows=5, stream="other")
    with pytest.raises(ValueError, match="n_flows"):
        D.trace_episodes(P.naive(), n_flows=0)
    with pytest.raises(ValueError, match="cs must contain the reference c"):
        S.sensitivity_c(P.naive(), cs=(2.0, 3.0), n_flows=5)
    with pytest.raises(ValueError, match="labels must have one entry per policy"):
        S.compare_models(P.naive(), n_flows=5, labels=["a", "b"])
    with pytest.raises(ValueError, match="delta0: must be > 0"):
        S.sensitivity_delta0(P.naive(), delta0s=(0.0,), n_flows=5)
    tr = D.trace_episodes(P.naive(), n_flows=5)
    with pytest.raises(ValueError, match="n_intervals"):
        tr.R_lambda(tr.steps.size + 1)


def test_the_arrays_a_kernel_reads_cannot_be_changed_through_a_model():
    from lagpair.model.actions import AGENT_DIRECTIONS, RELATIVE, SWIMMERS
    from lagpair.study.validation import HEURISTICS

    model = ControlParams(tau=0.5).model()
    for name in ("sigma", "steps", "relative", "directions", "swimmers"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(model, name)[:] = 0
    for table in (RELATIVE, SWIMMERS, AGENT_DIRECTIONS, HEURISTICS):
        with pytest.raises(ValueError, match="read-only"):
            table[0] = 0
    # a later evaluation is unaffected (it would have R_E = 0 had the swimmers been zeroed)
    from lagpair.control import policies

    assert evaluate(policies.naive()[None], ControlParams(tau=0.5), n_flows=2).R_E[0, 0] < 0
