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
    # PairEnv is a wrapper around MOPairEnv: check_env's one warning says so
    for env in (PairEnv(beta=0.3), PairEnv(beta=0.0, tau=0.5)):
        with pytest.warns(UserWarning) as record:
            check_env(env, skip_render_check=True)
        assert all("different from the unwrapped version" in str(w.message) for w in record)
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


# ---------------------------------------------------------------------------
# the multi-objective environment (issue 9, item 3)
# ---------------------------------------------------------------------------

from lagpair.evaluation import evaluate  # noqa: E402
from lagpair.gym_env import FLOW_LIMIT, MO_ENV_ID, MOPairEnv, linear_q_learning, scalarize  # noqa: E402
from lagpair.linear import flow_maps  # noqa: E402
from lagpair.policies import naive, passive  # noqa: E402
from lagpair.rewards import total_reward  # noqa: E402

# the one warning check_env gives a multi-objective environment: its reward is a vector, not a float
VECTOR_REWARD_WARNING = "The reward returned by `step()` must be a float"


def _tables():
    """Tables to play: naive, passive, four heuristics, three random tables."""
    heuristics = all_heuristics()
    random_tables = np.random.default_rng(9).integers(0, 15, (3, 16))
    return np.vstack([naive(), passive(), heuristics[[0, 26, 50, 77]], random_tables])


def _play_vector(env, policy, **reset):
    """(summed vector reward, per-step vector rewards, observations) of ``policy`` on one episode."""
    obs, info = env.reset(**reset)
    rewards, observations, done = [], [obs], False
    while not done:
        obs, r, done, truncated, info = env.step(int(policy[obs]))
        assert not truncated
        rewards.append(r)
        observations.append(obs)
    return np.sum(rewards, axis=0), np.array(rewards), observations


def test_mo_env_passes_check_env_with_only_the_vector_reward_warning():
    for env in (MOPairEnv(), MOPairEnv(tau=0.5, flow_seed=3)):
        with pytest.warns(UserWarning) as record:
            check_env(env, skip_render_check=True)
        assert all(VECTOR_REWARD_WARNING in str(w.message) for w in record), [str(w.message) for w in record]
    env = MOPairEnv()
    assert env.reward_dim == 2
    assert env.reward_space.shape == (2,) and env.reward_space.dtype == np.float64
    # r_E's bound is exact: both agents swimming through a whole interval of tau = 0.3
    p = ControlParams()
    assert env.reward_space.low[1] == -p.lam_norm * 2 * 0.3 / p.T_max == pytest.approx(env.reward_space.low[1])
    assert np.isneginf(env.reward_space.low[0]) and np.isposinf(env.reward_space.high[0])
    assert env.reward_space.high[1] == 0.0


def test_mo_env_rewards_are_float64_vectors_in_the_reward_space():
    env = MOPairEnv()
    for policy in _tables():
        _, rewards, observations = _play_vector(env, policy, seed=4)
        assert rewards.shape == (19, 2) and rewards.dtype == np.float64
        assert all(env.reward_space.contains(r) for r in rewards)
        assert all(env.observation_space.contains(s) for s in observations)


@pytest.mark.parametrize("flow", [0, 1, 257])
def test_replayed_flow_sums_equal_evaluate(flow):
    # Tolerance 1e-13 absolute on rewards of order 1: the episode sums 19 per-decision
    # logarithms (and 19 energy terms), evaluate takes the logarithm of the final length
    # (and one product of the total swimmer time), so the two differ by the rounding of
    # about 20 additions and logarithms, a few 1e-15 (measured max 8.9e-16 on flows 0..511 of the
    # validation stream, these nine tables): 1e-13 leaves a margin of 100.
    tables = _tables()
    env = MOPairEnv()
    start = flow - flow % 256
    ev = evaluate(tables, env.params, n_flows=flow - start + 1, seed=0, stream="validation", start=start)
    sums = np.array([_play_vector(env, t, options={"flow": flow})[0] for t in tables])
    want = np.stack([ev.R_lambda[:, -1], ev.R_E[:, -1]], axis=1)
    np.testing.assert_allclose(sums, want, rtol=0, atol=1e-13)
    # and the flow itself is the package's, bit for bit
    G, Phi, Psi, theta = flow_maps(env.params, flow - start + 1, 0, "validation", start)
    env.reset(options={"flow": flow})
    flow_buffers = env._flow
    assert flow_buffers.theta[0] == theta[-1]
    assert np.array_equal(flow_buffers.G[0], G[-1].reshape(-1, 4))
    assert np.array_equal(flow_buffers.Phi[0], Phi[-1].reshape(-1, 4))
    assert np.array_equal(flow_buffers.Psi[0], Psi[-1].reshape(-1, 4))


def test_replay_other_stream_seed_and_tau():
    tables = _tables()[:3]
    env = MOPairEnv(tau=0.5, flow_seed=7)
    ev = evaluate(tables, env.params, n_flows=4, seed=7, stream="learning")
    sums = np.array([_play_vector(env, t, options={"flow": 3, "stream": "learning"})[0] for t in tables])
    np.testing.assert_allclose(sums, np.stack([ev.R_lambda[:, 3], ev.R_E[:, 3]], axis=1), rtol=0, atol=1e-13)
    # the "seed" option overrides flow_seed
    other = MOPairEnv(tau=0.5)
    again = np.array([_play_vector(other, t, options={"flow": 3, "stream": "learning", "seed": 7})[0]
                      for t in tables])
    assert np.array_equal(sums, again)


def test_replay_is_deterministic_and_independent_of_earlier_resets():
    policy = _tables()[5]
    env = MOPairEnv()
    first = _play_vector(env, policy, options={"flow": 257})
    _, info = env.reset(options={"flow": 257})
    assert info == {"t": 0.0, "decision": 0, "flow": 257, "stream": "validation", "seed": 0}
    # whatever came before: seeded draws, unseeded draws, other flows, other streams, half an episode
    env.reset(seed=11)
    env.step(3)
    env.reset()
    env.reset(options={"flow": 3, "stream": "diagnostics"})
    again = _play_vector(env, policy, options={"flow": 257})
    fresh = _play_vector(MOPairEnv(), policy, options={"flow": 257})
    for other in (again, fresh):
        assert np.array_equal(first[1], other[1]) and first[2] == other[2]
    # a replay does not touch np_random: the seeded draws continue as if it had not happened
    env.reset(seed=5)
    after_seed = _play_vector(env, policy)
    env.reset(seed=5)
    env.reset(options={"flow": 0})
    assert np.array_equal(_play_vector(env, policy)[1], after_seed[1])
    # other flows and other streams are other episodes
    assert not np.array_equal(_play_vector(env, policy, options={"flow": 256})[1], first[1])
    assert not np.array_equal(_play_vector(env, policy, options={"flow": 257, "stream": "learning"})[1], first[1])


def test_seeded_reset_unchanged_by_the_mo_rewrite():
    # the scalar env's vector rewards are the MO env's, episode by episode, for seeded draws too
    policy = _tables()[2]
    scalar, mo = PairEnv(beta=0.3), MOPairEnv()
    for seed in (0, 42):
        _, vector, _ = _play(scalar, policy, seed)
        assert np.array_equal(vector, _play_vector(mo, policy, seed=seed)[0])


@pytest.mark.parametrize("beta", [0.0, 0.3, 0.5, 1.7])
def test_linear_reward_reproduces_the_scalar_env_exactly(beta):
    mo_gym = pytest.importorskip("mo_gymnasium")
    weights = np.array([1.0, beta])
    linear = mo_gym.wrappers.LinearReward(MOPairEnv(), weight=weights)
    scalar = PairEnv(beta=beta)
    rng = np.random.default_rng(int(beta * 10))
    ulps = []
    for reset in ({"seed": 1}, {"options": {"flow": 0}}, {"options": {"flow": 257}}, {"seed": 2}):
        obs_l, _ = linear.reset(**reset)
        obs_s, _ = scalar.reset(**reset)
        done = False
        while not done:
            assert obs_l == obs_s
            a = int(rng.integers(15))
            obs_l, r_l, done, _, info_l = linear.step(a)
            obs_s, r_s, done_s, _, info_s = scalar.step(a)
            assert r_l == r_s and done == done_s
            assert np.array_equal(info_l["vector_reward"], info_s["vector_reward"])
            assert np.array_equal(info_l["reward_weights"], info_s["reward_weights"])
            # against the package's formula of Eq. (rtot): BLAS may fuse the multiply-add (one rounding
            # instead of two), so they agree within one unit in the last place of the terms' size
            r_lambda, r_E = info_s["vector_reward"]
            ulps.append(abs(r_s - total_reward(r_lambda, r_E, beta)) / np.spacing(abs(r_lambda) + abs(beta * r_E)))
    assert max(ulps) <= 1.0


def test_scalarize_is_the_dot_product():
    assert scalarize(np.array([-0.25, -0.5]), np.array([1.0, 0.5])) == -0.5


def test_registered_for_mo_gymnasium_and_gymnasium():
    mo_gym = pytest.importorskip("mo_gymnasium")
    env = mo_gym.make(MO_ENV_ID, tau=0.5)
    assert env.unwrapped.reward_dim == 2 and env.unwrapped.params.tau == 0.5
    obs, _ = env.reset(options={"flow": 1})
    _, r, _, _, _ = env.step(0)
    assert r.shape == (2,)
    env.close()
    scalar = gym.make(ENV_ID, beta=0.3, flow_seed=2)
    _, info = scalar.reset(options={"flow": 1})
    assert info["seed"] == 2 and info["flow"] == 1
    _, r, _, _, info = scalar.step(1)
    assert isinstance(r, float) and info["vector_reward"].shape == (2,)
    scalar.close()


def test_the_environments_work_without_mo_gymnasium():
    import subprocess
    import sys

    # a None entry in sys.modules makes `import mo_gymnasium` fail, as if it were not installed
    code = ("import sys; sys.modules['mo_gymnasium'] = None\n"
            "import gymnasium, lagpair.gym_env\n"
            "env = gymnasium.make('lagpair/Pair-v0', beta=0.3)\n"
            "env.reset(options={'flow': 0})\n"
            "_, r, _, _, info = env.step(1)\n"
            "assert isinstance(r, float) and info['vector_reward'].shape == (2,)\n"
            "env = gymnasium.make('lagpair/MOPair-v0')\n"
            "env.reset(seed=0)\n"
            "assert env.step(1)[1].shape == (2,)\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_mo_env_bad_input_names_the_parameter():
    env = MOPairEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    bad_options = [
        ({"flow": -1}, r'options\["flow"\]'),
        ({"flow": 2.5}, r'options\["flow"\]'),
        ({"flow": "3"}, r'options\["flow"\]'),
        ({"flow": FLOW_LIMIT}, r'options\["flow"\]'),
        ({"flow": 0, "stream": "nonsense"}, r'options\["stream"\]'),
        ({"flow": 0, "seed": -1}, r'options\["seed"\]'),
        ({"flow": 0, "flows": 3}, "unknown key 'flows'"),
        ({"stream": "validation"}, '"flow"'),
        ([("flow", 1)], "options must be a dict"),
    ]
    for options, message in bad_options:
        with pytest.raises(ValueError, match=message):
            env.reset(options=options)
    env.reset(options={"flow": FLOW_LIMIT - 1})  # the last flow of the stated range is valid
    env.reset(options={"flow": np.int64(2), "seed": np.uint8(1)})
    for action in (15, -1, 1.5, "0"):
        with pytest.raises(ValueError, match="action"):
            env.step(action)
    with pytest.raises(ValueError, match="flow_seed"):
        MOPairEnv(flow_seed=-1)
    with pytest.raises(ValueError, match="params"):
        MOPairEnv(params="paper")
    for weights in ([1.0], [1.0, 0.5, 0.0], [[1.0, 0.5]], ["one", "half"]):
        with pytest.raises(ValueError, match="weights"):
            linear_q_learning(env, weights, episodes=1)
    with pytest.raises(ValueError, match="weights"):
        linear_q_learning(env, [1.0, np.nan], episodes=1)
    with pytest.raises(ValueError, match="episodes"):
        linear_q_learning(env, [1.0, 0.0], episodes=0)
    with pytest.raises(ValueError, match="beta"):
        PairEnv(beta=-0.1)


def test_linear_q_learning_through_the_mo_interface_validated_by_the_package():
    beta = 0.0
    env = MOPairEnv()
    table = linear_q_learning(env, weights=[1.0, beta], episodes=400, seed=1)
    assert table.shape == (16,) and table.dtype == np.int64 and ((0 <= table) & (table < 15)).all()
    assert np.array_equal(table, linear_q_learning(MOPairEnv(), [1.0, beta], episodes=400, seed=1))
    ev = evaluate(np.vstack([table, passive()]), env.params, n_flows=2_000, seed=0)
    mean, stderr = ev.paired_difference(0, 1, beta=beta)
    # even 400 episodes learn to stay closer than the passive pair, by many paired standard errors
    assert mean > 10 * stderr
