"""The Gymnasium adapter: check_env, vector reward, seeding, agreement with the package's linear model."""
import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from lagpair.model.actions import SWIMMERS  # noqa: E402
from lagpair.analyses.diagnostics import linear_trace  # noqa: E402
from lagpair.envs.pair import ENV_ID, PairEnv  # noqa: E402
from lagpair.model.linear import allocate_realizations, realize  # noqa: E402
from lagpair.model.params import ControlParams  # noqa: E402
from lagpair.control.policies import all_heuristics  # noqa: E402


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
# the multi-objective environment
# ---------------------------------------------------------------------------

from lagpair.control.evaluation import evaluate  # noqa: E402
from lagpair.envs.pair import FLOW_LIMIT, MO_ENV_ID, MOPairEnv, linear_q_learning, scalarize  # noqa: E402
from lagpair.model.linear import flow_maps  # noqa: E402
from lagpair.control.policies import naive, passive  # noqa: E402
from lagpair.model.rewards import total_reward  # noqa: E402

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


def test_gymnasium_make_of_the_mo_id_does_not_apply_single_objective_checks():
    # registered with disable_env_checker=True, as mo_gymnasium.make makes it: a vector reward is not a
    # float, and Gymnasium's passive checker would say so at every step
    assert gym.spec(MO_ENV_ID).disable_env_checker and not gym.spec(ENV_ID).disable_env_checker
    env = gym.make(MO_ENV_ID, tau=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(options={"flow": 0})
        _, r, _, _, _ = env.step(1)
    assert r.shape == (2,)


@pytest.mark.subprocess
def test_the_environments_work_without_mo_gymnasium():
    import subprocess
    import sys

    # a None entry in sys.modules makes `import mo_gymnasium` fail, as if it were not installed
    code = ("import sys; sys.modules['mo_gymnasium'] = None\n"
            "import gymnasium, lagpair.envs.pair\n"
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


# ---------------------------------------------------------------------------
# the ecosystem's conventions: render_mode, vectorized environments, pareto_front
# ---------------------------------------------------------------------------

import re  # noqa: E402
import shutil  # noqa: E402
import warnings  # noqa: E402

from lagpair.model.actions import action_label  # noqa: E402
from lagpair.envs.pair import RENDER_MODES, approximate_front  # noqa: E402
from lagpair.study.reproduce import PAPER_DATA  # noqa: E402
from lagpair.control.policies import PASSIVE_ROW  # noqa: E402
from lagpair.study.result import Study  # noqa: E402
from lagpair.study.reproduce import HeuristicMoments, study_path  # noqa: E402
from lagpair.model.states import state_label  # noqa: E402

RENDER_LINE = re.compile(
    r"^tau = (?P<tau>[\d.]+), t = (?P<t>[\d.]+) of 5\.5 \(decision (?P<j>\d+) of (?P<n>\d+)\): "
    r"state (?P<s>\d+) \(sigma_par level (?P<par>\d), sigma_perp level (?P<perp>\d): (?P<label>[^)]*)\)"
    r"(?:; no action yet|; last action (?P<a>\d+) \((?P<name>.*)\): r_lambda = (?P<rl>\S+), r_E = (?P<rE>[^,]+))"
    r"(?:, r_tot = (?P<rt>\S+) \(beta = (?P<beta>[\d.]+)\))?$")


def _parse_render(text):
    assert isinstance(text, str) and "\n" not in text
    match = RENDER_LINE.match(text)
    assert match, text
    return match.groupdict()


def test_render_modes_declared_and_accepted_by_make():
    assert RENDER_MODES == ("ansi",)
    for env_id, kwargs in ((MO_ENV_ID, {}), (ENV_ID, {"beta": 0.3})):
        for mode in ("ansi", None):
            env = gym.make(env_id, render_mode=mode, **kwargs)
            assert env.render_mode == mode and env.unwrapped.render_mode == mode
            assert env.metadata["render_modes"] == ["ansi"]
            env.reset(options={"flow": 0})
            env.step(1)
            if mode is None:
                with pytest.warns(UserWarning, match="render mode"):
                    assert env.render() is None
            else:
                assert _parse_render(env.render())["a"] == "1"
            env.close()
    # Gymnasium's render checks pass (check_env makes the environment again for each declared mode)
    with pytest.warns(UserWarning) as record:
        check_env(gym.make(MO_ENV_ID, render_mode="ansi").unwrapped)
    assert all(VECTOR_REWARD_WARNING in str(w.message) for w in record), [str(w.message) for w in record]


def test_ansi_render_states_the_state_action_rewards_and_time():
    env = MOPairEnv(render_mode="ansi")
    assert env.render() == "tau = 0.3: no episode yet (call reset)"
    obs, _ = env.reset(options={"flow": 257})
    first = _parse_render(env.render())
    assert int(first["s"]) == obs and first["a"] is None and first["t"] == "0.00" and first["j"] == "0"
    assert (int(first["par"]), int(first["perp"])) == divmod(obs, 4) and first["label"] == state_label(obs)
    policy = _tables()[6]
    done, j = False, 0
    while not done:
        a = int(policy[obs])
        obs, reward, done, _, info = env.step(a)
        j += 1
        line = _parse_render(env.render())
        assert int(line["s"]) == obs and (int(line["par"]), int(line["perp"])) == divmod(obs, 4)
        assert line["label"] == state_label(obs)
        assert int(line["a"]) == a and line["name"] == action_label(a)
        assert float(line["rl"]) == pytest.approx(reward[0], rel=1e-5, abs=1e-12)
        assert float(line["rE"]) == pytest.approx(reward[1], rel=1e-5, abs=1e-12)
        assert float(line["t"]) == pytest.approx(info["t"], abs=0.005) and int(line["j"]) == j == info["decision"]
        assert line["n"] == "19" and line["rt"] is None
    assert line["t"] == "5.50"
    # a new episode forgets the last action
    env.reset(seed=0)
    assert env.render().endswith("; no action yet")


def test_ansi_render_of_the_scalar_env_adds_r_tot():
    env = PairEnv(beta=0.4, render_mode="ansi")
    obs, _ = env.reset(options={"flow": 3})
    assert _parse_render(env.render())["rt"] is None
    _, r, _, _, info = env.step(2)
    line = _parse_render(env.render())
    assert float(line["rt"]) == pytest.approx(r, rel=1e-5) and line["beta"] == "0.4"
    assert float(line["rl"]) == pytest.approx(info["vector_reward"][0], rel=1e-5)
    env.reset(options={"flow": 3})
    assert _parse_render(env.render())["rt"] is None
    # the passive pair spends nothing: r_E printed as +0, not -0
    env.step(0)
    assert "r_E = +0," in env.render()


@pytest.mark.parametrize("mode", ["human", "rgb_array", "ANSI", "", 3, ["ansi"]])
def test_unknown_render_mode_refused_in_one_line(mode):
    want = "render_mode: must be None or 'ansi' (a text line of the state, the last action and rewards), got "
    for make in (lambda: MOPairEnv(render_mode=mode), lambda: PairEnv(beta=0.1, render_mode=mode)):
        with pytest.raises(ValueError) as err:
            make()
        assert str(err.value).startswith(want) and "\n" not in str(err.value)
    if not isinstance(mode, str):
        return  # gymnasium.make itself fails on a mode that is not a string, before making the environment
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium.make's own warning of a mode not declared
        for env_id in (MO_ENV_ID, ENV_ID):
            with pytest.raises(ValueError, match="^render_mode: must be None or 'ansi'"):
                gym.make(env_id, render_mode=mode)


def _single_rewards(env, policy, **reset):
    """Per-step rewards and observations of one episode of ``env``."""
    obs, _ = env.reset(**reset)
    rewards, observations, done = [], [obs], False
    while not done:
        obs, r, done, _, _ = env.step(int(policy[obs]))
        rewards.append(r)
        observations.append(obs)
    return np.array(rewards), observations


def _vector_episode(envs, policies, **reset):
    """Per-step rewards (steps, num_envs, ...) of one episode of every sub-environment, played in lock step."""
    obs, infos = envs.reset(**reset)
    assert obs.shape == (envs.num_envs,)
    rewards, observations = [], [obs]
    for _ in range(envs.envs[0].unwrapped.n_decisions):
        obs, r, terminated, truncated, infos = envs.step(np.array([p[o] for p, o in zip(policies, obs)]))
        rewards.append(r)
        observations.append(obs)
        assert not truncated.any()
    assert terminated.all()
    return np.array(rewards), np.array(observations), infos


def test_make_vec_sync_reproduces_the_single_env():
    beta = 0.3
    tables = _tables()[[2, 6]]
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", beta=beta)
    assert envs.single_observation_space == gym.spaces.Discrete(16)
    assert envs.action_space.shape == (2,)
    # seeded: sub-env i is reset with seed 5 + i (Gymnasium's convention), the single env's episode exactly
    rewards, observations, _ = _vector_episode(envs, tables, seed=5)
    assert rewards.shape == (19, 2) and rewards.dtype == np.float64
    for i in range(2):
        single, single_obs = _single_rewards(PairEnv(beta=beta), tables[i], seed=5 + i)
        assert np.array_equal(rewards[:, i], single) and list(observations[:, i]) == single_obs
    # the flow option goes to every sub-env: both replay flow 3, each with its own table
    rewards, _, infos = _vector_episode(envs, tables, options={"flow": 3})
    for i in range(2):
        assert np.array_equal(rewards[:, i], _single_rewards(PairEnv(beta=beta), tables[i], options={"flow": 3})[0])
    assert infos["flow"].tolist() == [3, 3] and np.array_equal(infos["vector_reward"].shape, (2, 2))
    # autoreset (Gymnasium's next-step mode): the step after the end starts a new episode, reward 0
    obs, r, terminated, _, _ = envs.step(np.zeros(2, dtype=np.int64))
    assert np.array_equal(r, [0.0, 0.0]) and not terminated.any() and obs.shape == (2,)
    envs.close()


def test_mo_sync_vector_env_reproduces_the_single_env():
    mo_gym = pytest.importorskip("mo_gymnasium")
    from mo_gymnasium.wrappers.vector import MOSyncVectorEnv

    tables = _tables()[[0, 7]]
    # two sub-environments on the flows of two seeds; the same flow option replays flow 5 of each
    envs = MOSyncVectorEnv([lambda: MOPairEnv(flow_seed=0), lambda: MOPairEnv(flow_seed=1)])
    assert envs.reward_space.shape == (2,)
    rewards, observations, infos = _vector_episode(envs, tables, options={"flow": 5})
    assert rewards.shape == (19, 2, 2)
    assert infos["seed"].tolist() == [0, 1] and infos["flow"].tolist() == [5, 5]
    singles = [_single_rewards(MOPairEnv(flow_seed=i), tables[i], options={"flow": 5}) for i in range(2)]
    for i, (single, single_obs) in enumerate(singles):
        # MOSyncVectorEnv keeps the rewards in a float32 buffer (MO-Gymnasium's choice): the single env's
        # float64 rewards exactly, rounded to float32
        assert rewards.dtype == np.float32
        assert np.array_equal(rewards[:, i], single.astype(np.float32))
        assert list(observations[:, i]) == single_obs
    assert not np.array_equal(singles[0][0], singles[1][0])  # two seeds, two flows
    envs.close()
    # seeded resets (sub-env i: seed 11 + i), with mo_gymnasium.make inside the vector env, at another tau
    envs = MOSyncVectorEnv([lambda: mo_gym.make(MO_ENV_ID, tau=0.5) for _ in range(2)])
    rewards, observations, _ = _vector_episode(envs, tables, seed=11)
    assert rewards.shape == (11, 2, 2)
    for i in range(2):
        single, single_obs = _single_rewards(MOPairEnv(tau=0.5), tables[i], seed=11 + i)
        assert np.array_equal(rewards[:, i], single.astype(np.float32)) and list(observations[:, i]) == single_obs
    envs.close()


def _paper_points(tau, flows="test"):
    """Every candidate point at ``tau``: the 81 heuristics and, where a study exists, every learned policy."""
    points = [HeuristicMoments.load(PAPER_DATA / "heuristics.npz").moments(tau, flows).mean]
    path = study_path(PAPER_DATA, tau)
    if path.is_file():
        points.append(Study.load(path).test.mean.reshape(-1, 2))
    return np.vstack(points)


@pytest.mark.parametrize("tau", [0.3, 0.01, 2.0])
def test_pareto_front_is_the_nondominated_set_of_the_committed_results(tau):
    moocore = pytest.importorskip("moocore")
    front = MOPairEnv(tau=tau).pareto_front(gamma=1.0)
    assert isinstance(front, list) and all(p.shape == (2,) and p.dtype == np.float64 for p in front)
    front = np.array(front)
    # the independent oracle: moocore (which minimizes) on every candidate, copies counted once
    points = _paper_points(tau)
    want = np.unique(points[moocore.is_nondominated(-points, keep_weakly=True)], axis=0)
    assert np.array_equal(np.unique(front, axis=0), want)
    # ordered from the least swimming to the most; along a front, more swimming buys a larger R_lambda
    assert (np.diff(front[:, 1]) < 0).all() and (np.diff(front[:, 0]) > 0).all()
    # the least swimming point is the passive pair's (R_E = 0), the heuristics' own number
    heuristics = HeuristicMoments.load(PAPER_DATA / "heuristics.npz").moments(tau, "test").mean
    assert np.array_equal(front[0], heuristics[PASSIVE_ROW]) and front[0][1] == 0.0
    learned = ~(front[:, None, :] == heuristics[None]).all(axis=2).any(axis=1)
    if tau == 0.3:
        # the learned policies of the study reach beyond the heuristics (the paper's claim, chapter 7)
        assert learned.sum() > len(front) // 2
    if tau == 0.01:
        assert not learned.any()  # no MORL study at this tau: the heuristics alone


def test_pareto_front_through_mo_gymnasium_and_from_a_copied_folder(tmp_path):
    mo_gym = pytest.importorskip("mo_gymnasium")
    env = mo_gym.make(MO_ENV_ID, tau=0.3)
    front = env.unwrapped.pareto_front(gamma=1.0)
    assert np.array_equal(np.array(front), np.array(MOPairEnv().pareto_front()))
    # an installed package has no book/data/paper: a copy of the folder, passed in, gives the same front
    copy = tmp_path / "paper"
    copy.mkdir()
    for name in ("heuristics.npz", "morl_tau0.3.npz"):
        shutil.copy(PAPER_DATA / name, copy / name)
    assert np.array_equal(np.array(approximate_front(ControlParams(tau=0.3), copy)), np.array(front))
    # without the study only the heuristics compete
    (copy / "morl_tau0.3.npz").unlink()
    assert len(approximate_front(ControlParams(tau=0.3), copy)) < len(front)


def test_pareto_front_refusals_are_one_line(tmp_path, monkeypatch):
    env = MOPairEnv()

    def message(call):
        with pytest.raises(ValueError) as err:
            call()
        assert "\n" not in str(err.value)
        return str(err.value)

    for gamma in (0.99, 0.0, True, "1", None, np.nan):
        assert message(lambda g=gamma: env.pareto_front(gamma=g)).startswith("gamma: must be 1 (the paper's returns")
    assert np.array_equal(np.array(env.pareto_front(gamma=1)), np.array(env.pareto_front(gamma=np.float64(1.0))))
    assert message(lambda: MOPairEnv(tau=0.4).pareto_front()).startswith(
        "tau: must be one of 0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1, 2 (the taus of the paper-scale results")
    assert "differing: c)" in message(lambda: MOPairEnv(params=ControlParams(c=2.0)).pareto_front())
    assert "differing: f)" in message(lambda: MOPairEnv(params=ControlParams(f=0.5)).pareto_front())
    # the files absent, as in an installed package: the one line says where they are
    monkeypatch.setattr("lagpair.study.reproduce.PAPER_DATA", tmp_path / "absent")
    text = message(lambda: env.pareto_front())
    assert text.startswith("folder: must hold the paper-scale results") and "installed" in text
    # a file of other content: the package's loader names it
    (tmp_path / "other").mkdir()
    shutil.copy(study_path(PAPER_DATA, 0.3), tmp_path / "other" / "heuristics.npz")
    assert message(lambda: env.pareto_front(folder=tmp_path / "other")).startswith("heuristics file ")


def test_pareto_front_of_a_truncated_file_is_one_line(tmp_path):
    (tmp_path / "heuristics.npz").write_bytes((PAPER_DATA / "heuristics.npz").read_bytes()[:1000])
    with pytest.raises(ValueError, match="^heuristics file "):
        MOPairEnv().pareto_front(folder=tmp_path)


# ---------------------------------------------------------------------------
# specs that remake the environment, every observation model, MO-Gymnasium's checks, the "box" observation form
# ---------------------------------------------------------------------------

import pickle  # noqa: E402

from gymnasium.envs.registration import EnvSpec  # noqa: E402
from gymnasium.utils.env_checker import data_equivalence  # noqa: E402

from lagpair.conventions import COMING_OBSERVATIONS, N_OBSERVATION_STATES, OBSERVATIONS  # noqa: E402
from lagpair.envs.pair import BOX_SHAPES, OBSERVATION_FORMS  # noqa: E402
from lagpair.extensions.observations import paper_state  # noqa: E402

# check_env's warning when it is given a wrapped environment (gymnasium.make always wraps)
WRAPPER_WARNING = "is different from the unwrapped version"
EVERY_MODEL = pytest.mark.parametrize("observation", OBSERVATIONS)
EVERY_FORM = pytest.mark.parametrize("form", OBSERVATION_FORMS)


def _check_env_warnings(env, **kwargs):
    """The messages of the warnings that check_env gives ``env`` (it must not raise)."""
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        check_env(env, **kwargs)
    return [str(w.message) for w in record]


def _only(messages, *allowed):
    return all(any(a in m for a in allowed) for m in messages)


def _replay(env, actions_of, flow):
    """(observations, rewards) of replayed ``flow``, the action of each step ``actions_of(observation)``."""
    obs, _ = env.reset(options={"flow": flow})
    observations, rewards, done = [obs], [], False
    while not done:
        obs, r, done, truncated, _ = env.step(actions_of(obs))
        assert not truncated
        observations.append(obs)
        rewards.append(r)
    return observations, np.array(rewards)


def _in_turn(actions):
    """The actions one after the other, whatever is observed."""
    actions = iter(actions)
    return lambda obs: int(next(actions))


@EVERY_MODEL
@EVERY_FORM
def test_made_scalar_env_passes_check_env_with_its_render_checks(observation, form):
    # the render checks remake the environment with env.spec.make(render_mode="ansi"): this raised a ValueError
    # (the recorded PairEnv wrapper had render_mode None, the remade one "ansi") before PairEnv.spec was its own
    env = gym.make(ENV_ID, beta=0.3, observation=observation, observation_form=form)
    assert _only(_check_env_warnings(env), WRAPPER_WARNING)
    assert _only(_check_env_warnings(env.unwrapped), VECTOR_REWARD_WARNING)
    env.close()


@EVERY_MODEL
@EVERY_FORM
def test_spec_make_remakes_either_environment(observation, form):
    kwargs = {"observation": observation, "observation_form": form, "flow_seed": 2}
    for env_id, more in ((ENV_ID, {"beta": 0.3}), (MO_ENV_ID, {})):
        env = gym.make(env_id, **more, **kwargs)
        spec = env.spec
        # the entry point and its arguments, and no additional wrapper to re-apply
        assert spec.id == env_id and spec.kwargs == {**more, **kwargs} and spec.additional_wrappers == ()
        for remade in (spec.make(render_mode="ansi"), gym.make(EnvSpec.from_json(spec.to_json()), render_mode="ansi")):
            assert remade.render_mode == "ansi" and remade.spec.kwargs == {**more, **kwargs, "render_mode": "ansi"}
            assert remade.unwrapped.params == env.unwrapped.params
            assert remade.observation_space == env.observation_space and remade.action_space == env.action_space
            play = np.random.default_rng(0).integers(0, 15, 64)
            first = _replay(env, _in_turn(play), flow=3)[1]
            again = _replay(remade, _in_turn(play), flow=3)[1]
            assert np.array_equal(first, again)
            assert isinstance(remade.render(), str)
            remade.close()
        env.close()


def test_pair_spec_is_the_entry_point_not_a_wrapper():
    assert PairEnv(beta=0.3).spec is None  # not made by gymnasium.make: no spec, as for any environment
    env = gym.make(ENV_ID, beta=0.3)
    assert env.spec.entry_point == "lagpair.envs.pair:PairEnv" and env.spec.additional_wrappers == ()
    # a wrapper the user adds is the spec's one additional wrapper, and spec.make re-applies it
    stats = gym.wrappers.RecordEpisodeStatistics(env)
    assert [w.name for w in stats.spec.additional_wrappers] == ["RecordEpisodeStatistics"]
    remade = stats.spec.make()
    # the same stack of wrappers (make's own, PairEnv once), e.g. RecordEpisodeStatistics<OrderEnforcing<...<PairEnv<
    assert str(remade) == str(stats) and str(remade).startswith("<RecordEpisodeStatistics<")
    assert str(remade).count("<PairEnv<") == 1 and remade.spec == stats.spec
    remade.close()


class _FreshWeights(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """LinearReward with its weights copied into each step's info.

    MO-Gymnasium 1.3.2's LinearReward puts its one weights array into every
    step's info, which Gymnasium 1.4's check_env refuses (infos must not share
    objects) for every environment, deep-sea-treasure included
    (``test_linear_reward_fails_check_env_alike_on_deep_sea_treasure``).
    Records its (no) arguments, so that check_env's ``env.spec.make()`` re-applies it.
    """

    def __init__(self, env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        info["reward_weights"] = info["reward_weights"].copy()
        return observation, reward, terminated, truncated, info


@EVERY_MODEL
@EVERY_FORM
def test_mo_env_passes_mo_gymnasiums_checks(observation, form):
    # the checks MO-Gymnasium's test suite applies to each of its environments (tests/test_envs.py: check_env of
    # the LinearReward-scalarized env, rewards in reward_space, pickling, seeded rollouts of two copies alike),
    # written here: the installed package ships no checker (mo_gymnasium.make only turns Gymnasium's off)
    mo_gym = pytest.importorskip("mo_gymnasium")
    kwargs = {"observation": observation, "observation_form": form}
    env = mo_gym.make(MO_ENV_ID, **kwargs)
    assert _only(_check_env_warnings(env), VECTOR_REWARD_WARNING, WRAPPER_WARNING)
    assert _only(_check_env_warnings(env.unwrapped), VECTOR_REWARD_WARNING)
    scalar = mo_gym.wrappers.LinearReward(mo_gym.make(MO_ENV_ID, **kwargs))
    assert _only(_check_env_warnings(_FreshWeights(scalar), skip_render_check=True), WRAPPER_WARNING)
    # rewards within reward_space, over 50 random steps across episodes
    unwrapped = scalar.unwrapped
    assert unwrapped.reward_dim == 2 and unwrapped.reward_space.shape == (2,)
    scalar.reset(seed=0)
    scalar.action_space.seed(0)
    for _ in range(50):
        obs, _, terminated, truncated, info = scalar.step(scalar.action_space.sample())
        assert unwrapped.reward_space.contains(info["vector_reward"]) and scalar.observation_space.contains(obs)
        if terminated or truncated:
            scalar.reset()
    # a pickled copy continues exactly as the original
    copy = pickle.loads(pickle.dumps(scalar))
    assert data_equivalence(scalar.reset(), copy.reset(), exact=True)
    action = scalar.action_space.sample()
    assert data_equivalence(scalar.step(action), copy.step(action), exact=True)
    # two environments made alike, reset with one seed and stepped with the same actions, agree exactly
    one, two = (mo_gym.wrappers.LinearReward(mo_gym.make(MO_ENV_ID, **kwargs)) for _ in range(2))
    assert data_equivalence(one.reset(seed=0), two.reset(seed=0), exact=True)
    one.action_space.seed(0)
    for _ in range(50):
        action = one.action_space.sample()
        step = one.step(action)
        assert data_equivalence(step, two.step(action), exact=True)
        if step[2] or step[3]:
            assert data_equivalence(one.reset(seed=0), two.reset(seed=0), exact=True)
    for e in (env, scalar, copy, one, two):
        e.close()


@pytest.mark.filterwarnings("ignore:.*precision lowered by casting:UserWarning")  # deep-sea-treasure's own Box
def test_linear_reward_fails_check_env_alike_on_deep_sea_treasure():
    # whatever check_env says of LinearReward around MO-Gymnasium's own tabular environment it says of ours:
    # with MO-Gymnasium 1.3.2 and Gymnasium 1.4.0, that the infos share an object (the weights array)
    mo_gym = pytest.importorskip("mo_gymnasium")

    def verdict(env_id):
        try:
            _check_env_warnings(mo_gym.wrappers.LinearReward(mo_gym.make(env_id)), skip_render_check=True)
        except AssertionError as err:
            return str(err)
        return "passes"

    assert verdict("deep-sea-treasure-v0") == verdict(MO_ENV_ID)


def test_box_shapes_factor_every_observation_model():
    assert set(BOX_SHAPES) == set(OBSERVATIONS) and OBSERVATION_FORMS == ("discrete", "box")
    for observation, shape in BOX_SHAPES.items():
        assert len(shape) == 2 and shape[0] * shape[1] == N_OBSERVATION_STATES[observation]


@EVERY_MODEL
def test_box_form_is_the_discrete_state_in_two_coordinates(observation):
    discrete = MOPairEnv(observation=observation)
    box = MOPairEnv(observation=observation, observation_form="box")
    n = discrete.observation_space.n
    space = box.observation_space
    # MO-Gymnasium's tabular form (deep-sea-treasure: Box(0, 11, (2,), int32))
    assert isinstance(space, gym.spaces.Box) and space.shape == (2,) and space.dtype == np.int32
    assert np.array_equal(space.low, [0, 0]) and np.array_equal(space.high, np.array(BOX_SHAPES[observation]) - 1)
    # the shape Pareto Q-learning of morl-baselines reads from the bounds
    shape = (space.high[0] - space.low[0] + 1, space.high[1] - space.low[1] + 1)
    assert shape == BOX_SHAPES[observation] and int(np.prod(shape)) == n
    # "ahead" has no paper state: its two coordinates are the levels of the coming gradient
    to_paper = None if observation in COMING_OBSERVATIONS else paper_state(observation)
    keys = set()
    for table in np.random.default_rng(3).integers(0, 15, (3, n)):
        for flow in (0, 257):
            seen, rewards = _replay(discrete, lambda s, t=table: int(t[s]), flow)
            boxes, box_rewards = _replay(box, lambda obs, t=table: int(t[int(np.ravel_multi_index(obs, shape))]), flow)
            assert np.array_equal(box_rewards, rewards)  # the same episode, bit for bit
            for s, obs in zip(seen, boxes):
                assert space.contains(obs) and obs.dtype == np.int32
                key = tuple(obs)  # morl-baselines' MOQLearning keys its table so
                assert len(key) == 2 and int(np.ravel_multi_index(obs, shape)) == s
                keys.add(key)
                # the coordinates are what BOX_SHAPES says: the paper's levels, or the paper state first
                if observation in ("paper", "ahead"):
                    assert key == divmod(s, 4)
                elif observation == "fine":
                    assert (key[0] // 2, key[1] // 2) == divmod(int(to_paper[s]), 4)
                else:
                    assert key[0] == to_paper[s]
    assert 1 < len(keys) <= n


@pytest.mark.parametrize("observation", ["paper", "prev_action"])
def test_box_form_of_the_scalar_env_and_vector_envs(observation):
    kwargs = {"beta": 0.3, "observation": observation}
    n = N_OBSERVATION_STATES[observation]
    table = np.random.default_rng(4).integers(0, 15, n)
    shape = BOX_SHAPES[observation]
    discrete = gym.make(ENV_ID, **kwargs)
    box = gym.make(ENV_ID, observation_form="box", **kwargs)
    seen, rewards = _replay(discrete, lambda s: int(table[s]), flow=5)
    boxes, box_rewards = _replay(box, lambda obs: int(table[np.ravel_multi_index(obs, shape)]), flow=5)
    assert np.array_equal(box_rewards, rewards) and [int(np.ravel_multi_index(b, shape)) for b in boxes] == seen
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", observation_form="box", **kwargs)
    obs, _ = envs.reset(options={"flow": 5})
    assert obs.shape == (2, 2) and obs.dtype == np.int32 and (obs == boxes[0]).all()
    envs.close()


def _tuple_keyed_learning(env, episodes, seed):
    """The interface a tabular learner of morl-baselines uses: Q keyed by tuple(obs), action_space.sample().

    Not a faithful learner (one vector update per step, no scalarization), only
    what it calls: one seeded reset before it starts (then unseeded resets, as
    those learners make), a seeded action space, and the table it builds
    depends on these two seeds alone.
    """
    env.reset(seed=seed)
    env.action_space.seed(seed)
    q, episode_returns = {}, []
    for _ in range(episodes):
        obs, _ = env.reset()
        done, total = False, np.zeros(2)
        while not done:
            action = int(env.action_space.sample())
            next_obs, reward, terminated, truncated, _ = env.step(action)
            row = q.setdefault(tuple(obs), np.zeros((env.action_space.n, 2)))
            later = 0.0 if terminated else q.get(tuple(next_obs), np.zeros((1, 2))).max(axis=0)
            row[action] += 0.1 * (reward + 1.0 * later - row[action])  # gamma = 1: the paper's undiscounted returns
            obs, done, total = next_obs, terminated or truncated, total + reward
        episode_returns.append(total)
    return q, np.array(episode_returns)


def test_a_tuple_keyed_learner_is_reproducible_when_env_and_action_space_are_seeded():
    mo_gym = pytest.importorskip("mo_gymnasium")
    runs = [_tuple_keyed_learning(mo_gym.make(MO_ENV_ID, observation_form="box"), episodes=5, seed=7)
            for _ in range(2)]
    (q1, r1), (q2, r2) = runs
    assert q1.keys() == q2.keys() and all(np.array_equal(q1[k], q2[k]) for k in q1)
    assert np.array_equal(r1, r2) and r1.shape == (5, 2)
    assert all(isinstance(k, tuple) and len(k) == 2 for k in q1)
    # the episodes differ (the unseeded resets continue the seeded generator), and another seed learns otherwise
    assert len({tuple(r) for r in r1}) == 5
    q3, r3 = _tuple_keyed_learning(mo_gym.make(MO_ENV_ID, observation_form="box"), episodes=5, seed=8)
    assert not np.array_equal(r3, r1)


@pytest.mark.parametrize("form", ["Box", "", "discrete ", "multi_discrete", None, 2, ["box"]])
def test_unknown_observation_form_refused_in_one_line(form):
    want = "observation_form: must be 'discrete' (the state index, Discrete(S)) or 'box' (the state as two integers"
    makers = [lambda: MOPairEnv(observation_form=form), lambda: PairEnv(beta=0.1, observation_form=form),
              lambda: gym.make(ENV_ID, observation_form=form), lambda: gym.make(MO_ENV_ID, observation_form=form)]
    for make in makers:
        with pytest.raises(ValueError) as err:
            make()
        assert str(err.value).startswith(want) and "\n" not in str(err.value)


def test_linear_q_learning_refuses_the_box_form_naming_env():
    with pytest.raises(ValueError, match=r"^env: must have Discrete observation and action spaces") as err:
        linear_q_learning(MOPairEnv(observation_form="box"), [1.0, 0.0], episodes=1)
    assert "\n" not in str(err.value)
