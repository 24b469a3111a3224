"""Local search over policy tables on common random numbers (lagpair.search)."""
import matplotlib.pyplot as plt
import numpy as np
import pytest

from lagpair import search as S
from lagpair.actions import N_ACTIONS
from lagpair.evaluation import evaluate
from lagpair.params import ControlParams
from lagpair.policies import all_heuristics, heuristic, naive, passive
from lagpair.plots import search as plots
from lagpair.sampling import BLOCK

PARAMS = ControlParams(tau=0.3)
#: both agents swim apart (action 8) where the flow expands strongly: a waste of a frequent state at beta = 0
BAD_STATE, BAD_ACTION = 14, 8


@pytest.fixture(scope="module")
def flows():
    return S.flow_set(PARAMS, n_flows=600, seed=3)


@pytest.fixture(scope="module")
def bad_table():
    t = naive()
    t[BAD_STATE] = BAD_ACTION
    return t


@pytest.fixture(scope="module")
def bad_search(bad_table, flows):
    return S.local_search(bad_table, 0.0, flows, label="bad")


def test_neighbours_are_the_224_single_state_changes():
    pol = heuristic((2, 1, 0, 0))
    tables, states, actions = S.neighbours(pol)
    assert tables.shape == (S.N_NEIGHBOURS, 16) == (224, 16)
    diff = tables != pol
    assert np.all(diff.sum(axis=1) == 1)
    np.testing.assert_array_equal(np.argmax(diff, axis=1), states)
    np.testing.assert_array_equal(tables[np.arange(224), states], actions)
    assert len(np.unique(tables, axis=0)) == 224
    assert np.all(np.bincount(states, minlength=16) == N_ACTIONS - 1)


def test_batched_neighbourhood_equals_one_by_one_reference_bit_for_bit():
    # 300 flows from the second block: a partial block and a partial group of lanes
    pol = heuristic((2, 2, 1, 0))
    fl = S.flow_set(PARAMS, n_flows=300, seed=5, start=BLOCK)
    batched = S.neighbourhood(pol, fl)
    ref = S.neighbourhood_reference(pol, PARAMS, n_flows=300, seed=5, start=BLOCK)
    assert batched.R_lambda.shape == (225, 300)
    np.testing.assert_array_equal(batched.R_lambda, ref.R_lambda)
    np.testing.assert_array_equal(batched.R_E, ref.R_E)


def test_evaluate_on_stored_flows_equals_evaluate(flows):
    pols = np.vstack([all_heuristics()[::10], passive()])
    a = S.evaluate_on(flows, pols)
    b = evaluate(pols, PARAMS, n_flows=flows.n_flows, seed=3)
    np.testing.assert_array_equal(a.R_lambda, b.R_lambda)
    np.testing.assert_array_equal(a.R_E, b.R_E)


def test_search_repairs_a_wasteful_action(bad_search, bad_table, flows):
    r = bad_search
    assert r.n_moves >= 1 and r.converged
    first = r.moves[0]
    assert (first.state, first.old) == (BAD_STATE, BAD_ACTION)
    assert first.gain > 10 * first.stderr
    assert r.final[BAD_STATE] != BAD_ACTION
    # the gain holds on held-out flows
    held = S.evaluate_held_out([r], PARAMS, n_flows=2000, seed=3)
    rep = held.report(r)
    assert rep.gain > 5 * rep.gain_stderr
    assert rep.move_gain[0] > 5 * rep.move_gain_stderr[0]


def test_path_bookkeeping(bad_search):
    r = bad_search
    assert r.tables.shape == (r.n_moves + 1, 16)
    assert np.all(np.diff(r.value) > 0)  # every move raises the selection mean
    for k, mv in enumerate(r.moves):
        assert r.tables[k, mv.state] == mv.old and r.tables[k + 1, mv.state] == mv.new
        assert np.sum(r.tables[k] != r.tables[k + 1]) == 1
        assert mv.gain == pytest.approx(r.value[k + 1] - r.value[k], abs=1e-12)
        assert mv.gain > r.z * mv.stderr
    assert r.selection_gain() == pytest.approx(sum(mv.gain for mv in r.moves), abs=1e-12)


def test_search_stops_where_no_neighbour_passes(bad_search, flows):
    # the final table: no single-state change gains more than z paired stderrs on the selection flows
    ev = S.neighbourhood(bad_search.final, flows)
    R = ev.R_tot(0.0)
    d = R[1:] - R[0]
    gain, se = d.mean(-1), d.std(-1, ddof=1) / np.sqrt(d.shape[1])
    assert not np.any(gain > bad_search.z * se)
    # and starting there again, it does not move
    again = S.local_search(bad_search.final, 0.0, flows)
    assert again.n_moves == 0 and again.converged


def test_max_moves_is_a_guard(bad_table, flows):
    r0 = S.local_search(bad_table, 0.0, flows, max_moves=0)
    assert r0.n_moves == 0 and not r0.converged
    r1 = S.local_search(bad_table, 0.0, flows, max_moves=1)
    assert r1.n_moves == 1
    assert r1.moves[0] == S.local_search(bad_table, 0.0, flows).moves[0]


def test_reproducible_bit_for_bit(bad_table, bad_search):
    fl = S.flow_set(PARAMS, n_flows=600, seed=3)
    again = S.local_search(bad_table, 0.0, fl, label="bad")
    np.testing.assert_array_equal(again.tables, bad_search.tables)
    np.testing.assert_array_equal(again.value, bad_search.value)
    assert again.moves == bad_search.moves
    t1 = S.random_tables(3, np.random.default_rng(11))
    t2 = S.random_tables(3, np.random.default_rng(11))
    np.testing.assert_array_equal(t1, t2)
    assert t1.shape == (3, 16) and t1.min() >= 0 and t1.max() < N_ACTIONS


def test_higher_threshold_makes_fewer_moves(bad_table, flows, bad_search):
    strict = S.local_search(bad_table, 0.0, flows, z=8.0)
    assert 1 <= strict.n_moves <= bad_search.n_moves


def test_best_table_and_held_out_lookups(flows, bad_search):
    h = all_heuristics()
    row = S.best_table(h, 0.0, flows)
    ev = S.evaluate_on(flows, h)
    assert row == int(np.argmax(ev.R_tot(0.0).mean(-1)))
    held = S.evaluate_held_out([bad_search, h, passive()], PARAMS, n_flows=500, seed=3)
    m, s = held.value(naive(), 0.0)
    assert np.isfinite(m) and s > 0
    d, sd = held.difference(naive(), passive(), 0.0)
    assert d > 0 and sd > 0
    assert held.objectives(h[:3]).shape == (3, 2)
    # a table evaluated twice in the items is stored once
    assert len(held.tables) == len(np.unique(held.tables, axis=0))


def test_bad_inputs(flows, bad_search):
    bad = naive()
    bad[3] = 15
    with pytest.raises(ValueError, match="start"):
        S.local_search(bad, 0.0, flows)
    with pytest.raises(ValueError, match="beta"):
        S.local_search(naive(), -0.1, flows)
    with pytest.raises(ValueError, match="z"):
        S.local_search(naive(), 0.0, flows, z=0.0)
    with pytest.raises(ValueError, match="max_moves"):
        S.local_search(naive(), 0.0, flows, max_moves=-1)
    with pytest.raises(ValueError, match="flows"):
        S.local_search(naive(), 0.0, "validation")
    with pytest.raises(ValueError, match="policy"):
        S.neighbours(np.arange(15))
    with pytest.raises(ValueError, match="n_flows"):
        S.flow_set(PARAMS, n_flows=1)
    with pytest.raises(ValueError, match="start"):
        S.flow_set(PARAMS, n_flows=10, start=7)
    with pytest.raises(ValueError, match="stream"):
        S.flow_set(PARAMS, n_flows=10, stream="nope")
    with pytest.raises(ValueError, match="rng"):
        S.random_tables(2, 0)
    with pytest.raises(ValueError, match="count"):
        S.random_tables(0, np.random.default_rng(0))
    # held-out flows that are the selection flows are refused
    with pytest.raises(ValueError, match="stream"):
        S.evaluate_held_out([bad_search], PARAMS, n_flows=100, seed=3, stream="validation")
    with pytest.raises(ValueError, match="items"):
        S.evaluate_held_out([], PARAMS, n_flows=100)
    held = S.evaluate_held_out([naive()], PARAMS, n_flows=50)
    with pytest.raises(ValueError, match="not evaluated"):
        held.row(passive())


def test_figures(bad_search, flows):
    h = all_heuristics()
    learned = np.vstack([naive(), heuristic((2, 2, 0, 0))])
    r = S.local_search(learned[1], 0.3, flows, label="learned, beta = 0.3")
    held = S.evaluate_held_out([bad_search, r, h, learned, passive()], PARAMS, n_flows=300, seed=3)
    reports = [held.report(bad_search), held.report(r)]
    for fig in (plots.search_front_figure(held, learned, [bad_search, r], h, PARAMS, scale="test"),
                plots.gain_check_figure(reports, scale="test"),
                plots.moves_figure([bad_search, r], scale="test")):
        assert fig.axes
        plt.close(fig)


def test_chapter_tables(flows, bad_search):
    r = S.local_search(heuristic((2, 2, 0, 0)), 0.0, flows, label="heuristic, beta = 0")
    held = S.evaluate_held_out([bad_search, r], PARAMS, n_flows=300, seed=3)
    assert S.best_searched([bad_search, r], 0.0) is max((bad_search, r), key=lambda x: x.value[-1])
    text = S.comparison_table(held, [bad_search, r], [0.0], {0.0: bad_search.start}, {0.0: r.start})
    assert text.count("\n") == 2 and "0.00" in text
    moves = S.moves_table(held, [bad_search, r])
    assert moves.count("\n") == bad_search.n_moves + max(r.n_moves, 1)
    with pytest.raises(ValueError, match="beta"):
        S.best_searched([r], 0.5)
