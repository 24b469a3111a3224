"""The two-particle model of lagpair.model.pair: its step and its episodes against the tangent model of
lagpair.model.linear, which is its limit as the initial separation goes to zero."""
import numpy as np
import pytest

from lagpair.control.evaluation import evaluate
from lagpair.control.policies import naive, passive
from lagpair.model.flow import FlowParams, ou_series_reference
from lagpair.model.integrators import MAX_STAGES, SCHEMES, mid_amplitudes, pair_step, scheme_index, tangent_step
from lagpair.model.linear import allocate_realizations, realize
from lagpair.model.pair import pair_episode
from lagpair.model.params import ControlParams
from lagpair.model.sampling import block_generator


def _flow(p, seed=5):
    model = p.model()
    re = allocate_realizations(model, lanes=1)
    realize(block_generator(seed, "validation", 0), model, re, 1)
    return model, re.amps[0], re.x0[0], re.y0[0], re.theta[0]


@pytest.mark.parametrize("scheme", SCHEMES)
def test_small_pair_step_is_the_tangent_step(scheme):
    # R' = M R + N (c_2 - c_1) + O(|R|^2) when R and the control velocities are both O(|R|) (Eq. dynamics
    # linearized): relative error ~ |R| = 1e-7, plus the round-off eps |X| / |R| ~ 1e-9 of forming X_1 + R
    fp = FlowParams()
    amps = ou_series_reference(np.random.default_rng(8), 1, fp.sigma, fp.decay, fp.noise)
    Am = mid_amplitudes(amps[0], amps[1], np.empty((4, 2)))
    code, dt, size = scheme_index(scheme), 0.01, 1e-7
    U, G, V = np.empty((MAX_STAGES, 2, 1)), np.empty((MAX_STAGES, 4, 1)), np.empty((MAX_STAGES, 2, 2))
    R = size * np.array([0.6, -0.8])
    c1, c2 = size * np.array([0.3, 0.1]), size * np.array([-0.4, 0.5])
    x, y, M, N = tangent_step(code, amps[0], Am, amps[1], fp.kappa, dt, 0.4, 0.7, U, G)
    want = np.reshape(M, (2, 2)) @ R + np.reshape(N, (2, 2)) @ (c2 - c1)
    x1, y1, rx, ry = pair_step(code, amps[0], Am, amps[1], fp.kappa, dt, 0.4, 0.7, R[0], R[1], *c1, *c2, V)
    np.testing.assert_allclose((rx, ry), want, rtol=1e-5)
    # agent 1 is a tracer up to its own control velocity, dt c_1
    np.testing.assert_allclose((x1, y1), (x, y), atol=10 * dt * size)


def test_energy_reward_of_the_passive_and_naive_pairs():
    p = ControlParams()
    model, amps, x0, y0, theta = _flow(p)
    assert pair_episode(model, amps, x0, y0, theta, passive())[1] == 0.0
    # both agents swim for the whole episode: R_E = -2 lam_norm (Eq. rE summed over T_1 + 2 T_2 = 2 T_max)
    assert pair_episode(model, amps, x0, y0, theta, naive())[1] == pytest.approx(-2 * p.lam_norm, rel=1e-13)


def test_passive_pair_R_lambda_is_its_log_growth():
    # Eq. (totalRlambda): -ln(dX(T_max) / dX(0)) / T_max
    p = ControlParams(delta0=1e-6)
    model, amps, x0, y0, theta = _flow(p, seed=9)
    R_lambda, _, final = pair_episode(model, amps, x0, y0, theta, passive())
    assert R_lambda == pytest.approx(-np.log(final / p.delta0) / p.T_max, rel=1e-10)


def test_small_pair_follows_the_tangent_model():
    # at delta0 = conventions.DELTA0 the pair is linear: per flow R_lambda within 1% of the tangent model's
    # (the pair's round-off eps / delta0 ~ 1e-5 per step and the states it may flip at a threshold)
    p = ControlParams()
    pair = evaluate(np.stack([naive(), passive()]), p, n_flows=16, seed=3, model="pair")
    linear = evaluate(np.stack([naive(), passive()]), p, n_flows=16, seed=3)
    np.testing.assert_allclose(pair.R_lambda, linear.R_lambda, rtol=1e-2, atol=1e-3)
    np.testing.assert_allclose(pair.R_E, linear.R_E, rtol=1e-14)
