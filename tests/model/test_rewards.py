"""The rewards of lagpair.model.rewards, each equation on hand-computed cases."""
import numpy as np
import pytest

from lagpair.model.rewards import energy_reward, interval_energy, separation_reward, swim_time, total_reward


def test_separation_reward_is_eq_rlambda():
    # the separation doubles over the interval: r_lambda = -ln 2 / T_max
    assert separation_reward(np.log(2.0), 5.5) == pytest.approx(-np.log(2.0) / 5.5, rel=1e-15)
    # a shrinking pair is rewarded
    assert separation_reward(-1.1, 5.5) == pytest.approx(0.2, rel=1e-15)


def test_summed_rlambda_telescopes_to_eq_totalRlambda():
    lengths = np.array([1.0, 3.0, 0.5, 7.0])
    per_interval = [separation_reward(np.log(b / a), 5.5) for a, b in zip(lengths[:-1], lengths[1:])]
    assert sum(per_interval) == pytest.approx(separation_reward(np.log(7.0), 5.5), rel=1e-14)


def test_swim_time_and_energy_reward_are_eq_rE():
    # 30 steps of dt = 0.01 with both agents swimming: tau_j N_a = 0.6
    assert swim_time(30, 2, 0.01) == pytest.approx(0.6, rel=1e-15)
    assert energy_reward(0.6, 1.4, 5.5) == pytest.approx(-1.4 * 0.6 / 5.5, rel=1e-15)
    assert energy_reward(swim_time(30, 0, 0.01), 1.4, 5.5) == 0.0


def test_interval_energy_tabulates_eq_rE():
    steps = np.array([30, 30, 10])
    swimmers = np.array([0, 1, 2])
    table = interval_energy(steps, swimmers, 0.01, 1.4, 5.5)
    want = -1.4 * (steps[:, None] * swimmers[None, :]) * 0.01 / 5.5
    np.testing.assert_allclose(table, want, rtol=1e-15, atol=0)
    # a whole episode of both agents swimming costs 2 lam_norm
    assert interval_energy(np.full(55, 10), np.array([2]), 0.01, 1.4, 5.5).sum() == pytest.approx(-2.8, rel=1e-13)


def test_total_reward_is_eq_rtot():
    assert total_reward(-0.5, -0.2, 0.0) == -0.5
    assert total_reward(-0.5, -0.2, 2.0) == pytest.approx(-0.9, rel=1e-15)
    np.testing.assert_array_equal(total_reward(np.array([1.0, 2.0]), np.array([-1.0, -1.0]), 0.5), [0.5, 1.5])
