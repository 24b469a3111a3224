"""Local search over policy tables on common random numbers (lagpair.analyses.search)."""
import matplotlib.pyplot as plt
import numpy as np
import pytest

from lagpair.analyses import search as S
from lagpair.model.actions import N_ACTIONS
from lagpair.control.evaluation import evaluate
from lagpair.model.params import ControlParams
from lagpair.control.policies import all_heuristics, heuristic, naive, passive
from lagpair.plots import search as plots
from lagpair.model.sampling import BLOCK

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
    # 100 flows from the second block: a partial block and a partial group of lanes (100 = 6 x 16 + 4)
    pol = heuristic((2, 2, 1, 0))
    start = BLOCK
    fl = S.flow_set(PARAMS, n_flows=100, seed=5, start=start)
    batched = S.neighbourhood(pol, fl)
    ref = S.neighbourhood_reference(pol, PARAMS, n_flows=100, seed=5, start=start)
    assert batched.R_lambda.shape == (225, 100)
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
    lines = text.split("\n")
    assert len(lines) == 3 and lines[2].startswith("| 0 |")
    assert all(line.count("|") == lines[0].count("|") for line in lines)  # a well-formed Markdown table
    moves = S.moves_table(held, [bad_search, r]).split("\n")
    assert len(moves) == 2 + bad_search.n_moves + max(r.n_moves, 1)
    assert all(line.count("|") == moves[0].count("|") for line in moves)
    with pytest.raises(ValueError, match="beta"):
        S.best_searched([r], 0.5)


# ---------------------------------------------------------------------------
# the two-stage test, pair moves and the verdicts
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def confirm():
    # disjoint from the 600 selection flows (0..599 of seed 3): from the fourth block on
    return S.flow_set(PARAMS, n_flows=1500, seed=3, start=3 * BLOCK)


def test_one_stage_decision_is_the_plain_neighbourhood(flows, bad_table):
    dec = S.screen_neighbourhood(bad_table, 0.0, flows)
    R = S.neighbourhood(bad_table, flows).R_tot(0.0)
    d = R[1:] - R[0]
    np.testing.assert_array_equal(dec.confirmed, np.arange(S.N_NEIGHBOURS))
    np.testing.assert_allclose(dec.gain, d.mean(-1), rtol=0, atol=1e-14)
    assert not dec.two_stage and dec.n_decision_flows == 600
    assert np.all(dec.gain[dec.passing] > dec.z * dec.stderr[dec.passing])
    np.testing.assert_array_equal(dec.detectable, dec.z * dec.stderr)


def test_two_stage_decides_on_the_confirmation_flows(flows, confirm, bad_table):
    dec = S.screen_neighbourhood(bad_table, 0.0, flows, confirm, screen_z=0.0, max_confirm=5)
    assert dec.two_stage and dec.n_decision_flows == 1500
    # at most 5, all promising on the screen, and the 5 largest screened gains
    assert 1 <= dec.confirmed.size <= 5
    assert np.all(dec.screen_gain[dec.confirmed] > 0)
    assert dec.screen_gain[dec.confirmed].min() >= np.sort(dec.screen_gain)[-5]
    # the decided gains are the paired gains on the confirmation flows
    R = S.evaluate_on(confirm, np.vstack([bad_table[None], dec.candidates[dec.confirmed]])).R_tot(0.0)
    np.testing.assert_allclose(dec.gain, (R[1:] - R[0]).mean(-1), rtol=0, atol=1e-14)
    assert dec.base_value == pytest.approx(R[0].mean(), abs=1e-14)
    # a search that decides there repairs the wasteful action, each move passing on the confirmation flows
    r = S.local_search(bad_table, 0.0, flows, confirm=confirm, label="bad")
    assert r.moves and r.moves[0].state == BAD_STATE and r.confirmation == (3, "validation", 768, 1500)
    assert all(mv.gain > r.z * mv.stderr for mv in r.moves) and len(r.decisions) == r.n_moves + 1
    assert np.all(np.diff(r.value) > 0) and r.n_flows == 1500
    with pytest.raises(ValueError, match="confirm"):
        S.screen_neighbourhood(bad_table, 0.0, flows, flows)
    with pytest.raises(ValueError, match="max_confirm"):
        S.screen_neighbourhood(bad_table, 0.0, flows, confirm, max_confirm=0)


def test_screen_threshold_drops_the_hopeless(flows, confirm, bad_table):
    # from the repaired table almost nothing is promising at screen_z = 3: fewer candidates than at -1
    good = S.local_search(bad_table, 0.0, flows).final
    strict = S.screen_neighbourhood(good, 0.0, flows, confirm, screen_z=3.0, max_confirm=224)
    loose = S.screen_neighbourhood(good, 0.0, flows, confirm, screen_z=-1.0, max_confirm=224)
    assert strict.confirmed.size < loose.confirmed.size
    assert set(strict.confirmed) <= set(loose.confirmed)
    assert np.all(loose.screen_gain[loose.confirmed] > -loose.screen_stderr[loose.confirmed])


def test_pair_moves_are_two_state_changes_in_the_promising_states(flows, bad_table):
    dec = S.screen_neighbourhood(bad_table, 0.0, flows)
    tables, states = S.pair_moves(dec, n_states=4)
    assert tables.shape == (6 * 14 * 14, 16) and states.shape == (6 * 196, 2)
    assert np.all((tables != bad_table).sum(axis=1) == 2)
    assert len(np.unique(tables, axis=0)) == len(tables)
    # the wasteful state is among the most promising ones
    assert BAD_STATE in set(states.ravel())
    pair = S.two_stage(bad_table, tables, 0.0, flows)
    assert pair.candidates.shape[0] == len(tables)
    with pytest.raises(ValueError, match="decision"):
        S.pair_moves(pair)


def _synthetic_held(effect, sd=1.0, n=400):
    """Two tables on synthetic held-out flows: the candidate gains ``effect`` over the base, paired noise sd."""
    rng = np.random.default_rng(0)
    base_r = rng.normal(-1.0, 1.0, n)
    cand_r = base_r + effect + rng.normal(0.0, sd, n)
    base, cand = naive(), naive()
    cand[0] = 0
    tables = np.stack([base, cand])
    ev = S.Evaluation(np.stack([base_r, cand_r]), np.zeros((2, n)), PARAMS, 0, "linear")
    held = S.HeldOut(tables, ev, "test", 0)
    dec = S.Decision(0.0, 3.0, None, base, cand[None], np.array([effect]), np.array([0.1]), np.array([0]),
                     np.array([effect]), np.array([0.1]), -1.0, 0.05, (0, "validation", 0, n))
    return held, dec, base, cand


@pytest.mark.parametrize("effect, answer", [(0.02, "not resolved at this scale"), (0.5, "no"), (-0.5, "yes")])
def test_local_optimum_verdict_below_and_above_the_detectable_size(effect, answer):
    held, dec, base, cand = _synthetic_held(effect)
    v = S.local_optimum_verdict(held, dec, name="the base")
    # stderr of the paired difference ~ 1 / sqrt(400) = 0.05: detectable ~ 0.15
    assert 0.04 < v.stderr < 0.06 and v.detectable == pytest.approx(3 * v.stderr)
    assert v.answer == answer
    assert v.n == 400 and "single change" in v.question and "local optimum" in v.question
    if answer.startswith("not"):
        assert abs(v.effect) < v.detectable and v.flows_to_detect(0.3) < 400


@pytest.mark.parametrize("effect, answer", [(0.02, "not resolved at this scale"), (0.5, "yes"), (-0.5, "no")])
def test_better_table_verdict_below_and_above_the_detectable_size(effect, answer):
    held, _, base, cand = _synthetic_held(effect)
    v = S.better_table_verdict(held, cand, base, 0.0, "does the candidate beat the base")
    assert v.answer == answer and v.effect == pytest.approx(held.difference(cand, base, 0.0)[0])


def test_held_out_on_stored_flows_equals_evaluate_held_out(bad_search, flows, confirm):
    test_flows = S.flow_set(PARAMS, n_flows=300, seed=3, stream="test")
    a = S.held_out_on([bad_search, passive()], test_flows)
    b = S.evaluate_held_out([bad_search, passive()], PARAMS, n_flows=300, seed=3)
    np.testing.assert_array_equal(a.tables, b.tables)
    np.testing.assert_array_equal(a.evaluation.R_lambda, b.evaluation.R_lambda)
    # the best candidate of each decision is among the tables judged
    for d in bad_search.decisions:
        a.row(d.best_table)
    assert a.objectives_stderr(passive()[None]).shape == (1, 2)
    with pytest.raises(ValueError, match="overlap"):
        S.held_out_on([bad_search], flows)
    r = S.local_search(bad_search.final, 0.0, flows, confirm=confirm)
    with pytest.raises(ValueError, match="overlap"):
        S.held_out_on([r], confirm)


def test_verdicts_markdown():
    held, dec, base, cand = _synthetic_held(0.5)
    v = S.local_optimum_verdict(held, dec)
    text = S.verdicts_markdown([v, v], names=["a", "b"])
    lines = text.split("\n")
    assert len(lines) == 4 and lines[2].startswith("| a |") and "no" in lines[2]
    assert all(line.count("|") == 5 for line in lines)


def test_chapter_verdicts_and_noise_check(flows, confirm, bad_table):
    learned = S.local_search(bad_table, 0.0, flows, confirm=confirm, label="learned, beta = 0")
    other = S.local_search(naive(), 0.0, flows, confirm=confirm, label="heuristic, beta = 0")
    held = S.held_out_on([learned, other], S.flow_set(PARAMS, n_flows=1000, seed=3, stream="test"))
    v = S.chapter_verdicts(held, [learned, other], {0.0: bad_table}, name="the bad table")
    assert set(v) == {0.0} and v[0.0]["restart_label"] == "heuristic"
    # the wasteful table is not a local optimum: its best single change gains many stderr on held-out flows
    assert v[0.0]["local"].answer == "no" and v[0.0]["local"].effect > 0
    d, s = held.difference(other.final, bad_table, 0.0)
    assert v[0.0]["restart"].effect == pytest.approx(d) and v[0.0]["restart"].stderr == pytest.approx(s)
    nc = S.noise_check([held.report(learned), held.report(other)])
    assert nc["n"] == learned.n_moves + other.n_moves and 0 <= nc["negative"] <= nc["weak"] <= nc["n"]
    assert S.noise_check([])["n"] == 0
