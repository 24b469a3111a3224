"""The Gymnasium adapter: check_env, vector reward, seeding, agreement with the package's linear model."""
import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from lagpair.actions import SWIMMERS  # noqa: E402
from lagpair.diagnostics import linear_trace  # noqa: E402
from lagpair.gym_env import ENV_ID, PairEnv  # noqa: E402
from lagpair.linear import allocate_realizations, realize  # noqa: E402
from lagpair.params import ControlParams  # noqa: E402
from lagpair.policies import all_heuristics  # noqa: E402


def test_check_env_passes():
    check_env(PairEnv(beta=0.3), skip_render_check=True)
    env = PairEnv(beta=0.0, tau=0.5)
    check_env(env, skip_render_check=True)
    assert env.observation_space == gym.spaces.Discrete(16) and env.action_space == gym.spaces.Discrete(15)


def _play(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    total, vector, n, done = 0.0, np.zeros(2), 0, False
    while not done:
        obs, r, done, truncated, info = env.step(int(policy[obs]))
        assert not truncated
        total += r
        vector += info["vector_reward"]
        n += 1
    return total, vector, n


def test_vector_reward_and_scalar_reward():
    beta = 0.4
    env = PairEnv(beta=beta)
    policy = all_heuristics()[50]
    total, vector, n = _play(env, policy, seed=1)
    assert n == ControlParams().n_decisions == 19
    assert total == pytest.approx(vector[0] + beta * vector[1], rel=1e-12)


def test_episode_equals_the_linear_model_on_the_same_realization():
    # Gymnasium's np_random for seed s is Generator(PCG64(SeedSequence(s))): rebuild the flow from it
    p = ControlParams()
    model, steps = p.model(), p.steps
    J = steps.size
    policy = all_heuristics()[77]
    env = PairEnv(beta=0.0)
    re = allocate_realizations(model, lanes=1)
    for seed in (0, 5):
        _, vector, _ = _play(env, policy, seed)
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed)))
        realize(rng, model, re, 1)
        rec = [np.empty(J), np.empty(J), np.empty(J, np.int64), np.empty(J, np.int64), np.empty(J)]
        linear_trace(model, re.G[0], re.Phi[0], re.Psi[0], re.theta[0], policy, *rec)
        actions, growth = rec[3], rec[4]
        want = (-growth.sum() / p.T_max, -p.lam_norm * (steps * SWIMMERS[actions]).sum() * p.flow.dt / p.T_max)
        np.testing.assert_allclose(vector, want, rtol=1e-12, atol=1e-14)


def test_seeding_reproducible():
    env = PairEnv(beta=0.3)
    rng = np.random.default_rng(0)
    policy = rng.integers(0, 15, 16)
    a = _play(env, policy, seed=42)
    b = _play(env, policy, seed=42)
    c = _play(env, policy, seed=43)
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    assert a[0] != c[0]


def test_step_after_end_and_bad_input():
    env = PairEnv(beta=0.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(15)
    with pytest.raises(ValueError, match="beta"):
        PairEnv(beta=-1.0)


def test_registered_with_gymnasium():
    env = gym.make(ENV_ID, beta=0.2)
    obs, _ = env.reset(seed=3)
    assert 0 <= obs < 16
    env.close()
