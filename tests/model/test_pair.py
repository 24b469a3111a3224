"""The two-particle model of lagpair.model.pair at finite initial separation."""
import numpy as np
import pytest

from lagpair.model.linear import allocate_realizations, realize
from lagpair.model.pair import pair_episode, pair_episode_reference
from lagpair.model.params import ControlParams
from lagpair.model.sampling import block_generator
from lagpair.control.evaluation import evaluate
from lagpair.control.policies import naive, passive


def _flow(p, seed=5):
    model = p.model()
    re = allocate_realizations(model, lanes=1)
    realize(block_generator(seed, "validation", 0), model, re, 1)
    return model, re.amps[0], re.x0[0], re.y0[0], re.theta[0]


def test_energy_reward_of_the_passive_and_naive_pairs():
    p = ControlParams()
    model, amps, x0, y0, theta = _flow(p)
    assert pair_episode(model, amps, x0, y0, theta, np.atleast_2d(passive())[0])[1] == 0.0
    # both agents swim for the whole episode: R_E = -2 lam_norm (Eq. rE summed)
    assert pair_episode(model, amps, x0, y0, theta, np.atleast_2d(naive())[0])[1] == pytest.approx(-2 * p.lam_norm, rel=1e-13)


def test_kernel_equals_numpy_reference():
    p = ControlParams()
    model, amps, x0, y0, theta = _flow(p)
    fp = p.flow
    for pol in (np.atleast_2d(passive())[0], np.atleast_2d(naive())[0]):
        got = pair_episode(model, amps, x0, y0, theta, pol)
        want = pair_episode_reference(amps, fp.k, fp.dt, x0, y0, theta, p.delta0, pol, model.directions,
                                      model.swimmers, p.steps, p.f, p.c, p.lam_norm, p.T_max)[:3]
        # the reference re-subtracts (X_1 + R) - X_1 and loses eps / delta0 per step (conventions.PAIR_DELTA0)
        np.testing.assert_allclose(got, want, rtol=1e-5)


def test_small_pair_follows_the_tangent_model():
    # at delta0 = conventions.DELTA0 the pair is linear: per flow R_lambda within 1% of the tangent model's
    p = ControlParams()
    pair = evaluate(naive(), p, n_flows=16, seed=3, model="pair")
    linear = evaluate(naive(), p, n_flows=16, seed=3)
    np.testing.assert_allclose(pair.R_lambda, linear.R_lambda, rtol=1e-2, atol=1e-3)
    np.testing.assert_allclose(pair.R_E, linear.R_E, rtol=1e-14)
