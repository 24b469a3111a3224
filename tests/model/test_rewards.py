r"""The rewards of lagpair.model.rewards against the paper's equations, on hand-computed cases.

Eq. (rlambda): r_lambda = -ln[dX(t_{j+1}) / dX(t_j)] / T_max; Eq. (rE): r_E = -lambda tau_j N_a / T_max;
Eqs. (rtot), (totreward): r_tot = r_lambda + beta r_E.
"""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lagpair.model.rewards import energy_reward, interval_energy, separation_reward, swim_time, total_reward

finite = st.floats(-50.0, 50.0, allow_nan=False)


def test_separation_reward_is_eq_rlambda():
    # the separation doubles over the interval: r_lambda = -ln 2 / T_max
    assert separation_reward(np.log(2.0), 5.5) == pytest.approx(-np.log(2.0) / 5.5, rel=1e-15)
    # a pair that shrinks by e^1.1 is rewarded by 1.1 / T_max
    assert separation_reward(-1.1, 5.5) == pytest.approx(0.2, rel=1e-15)
    assert separation_reward(0.0, 5.5) == 0.0


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(1e-3, 1e3), min_size=2, max_size=12))
def test_summed_rlambda_telescopes_to_eq_totalRlambda(lengths):
    # sum_j -ln(l_{j+1} / l_j) / T_max = -ln(l_J / l_0) / T_max
    per_interval = [separation_reward(np.log(b / a), 5.5) for a, b in zip(lengths[:-1], lengths[1:])]
    whole = separation_reward(np.log(lengths[-1] / lengths[0]), 5.5)
    assert sum(per_interval) == pytest.approx(whole, abs=1e-12 * len(lengths))


def test_swim_time_and_energy_reward_are_eq_rE():
    # 30 steps of dt = 0.01 with both agents swimming: tau_j N_a = 0.6
    assert swim_time(30, 2, 0.01) == pytest.approx(0.6, rel=1e-15)
    assert energy_reward(0.6, 1.4, 5.5) == pytest.approx(-1.4 * 0.6 / 5.5, rel=1e-15)
    # nobody swims: no cost
    assert energy_reward(swim_time(30, 0, 0.01), 1.4, 5.5) == 0.0


def test_interval_energy_tabulates_eq_rE():
    steps = np.array([30, 30, 10])
    swimmers = np.array([0, 1, 2])
    table = interval_energy(steps, swimmers, 0.01, 1.4, 5.5)
    assert table.shape == (3, 3)
    want = -1.4 * (steps[:, None] * swimmers[None, :]) * 0.01 / 5.5
    np.testing.assert_allclose(table, want, rtol=1e-15, atol=0)
    # the table is the scalar formula, bit for bit
    for j in range(3):
        for a in range(3):
            assert table[j, a] == energy_reward(swim_time(steps[j], swimmers[a], 0.01), 1.4, 5.5)
    # a whole episode of both agents swimming costs 2 lambda (Sec. 4.2: T_1 + 2 T_2 = 2 T_max)
    assert interval_energy(np.full(55, 10), np.array([2]), 0.01, 1.4, 5.5).sum() == pytest.approx(-2.8, rel=1e-13)


@given(finite, finite, st.floats(0.0, 10.0))
def test_total_reward_is_eq_rtot(r_lambda, r_E, beta):
    assert total_reward(r_lambda, r_E, beta) == r_lambda + beta * r_E
    # beta = 0: the separation alone
    assert total_reward(r_lambda, r_E, 0.0) == r_lambda


def test_total_reward_of_arrays_is_eq_totreward():
    assert total_reward(-0.5, -0.2, 2.0) == pytest.approx(-0.9, rel=1e-15)
    np.testing.assert_array_equal(total_reward(np.array([1.0, 2.0]), np.array([-1.0, -1.0]), 0.5), [0.5, 1.5])
