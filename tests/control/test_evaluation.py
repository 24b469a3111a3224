"""Evaluation of many policies on common random numbers (lagpair.control.evaluation)."""
import re

import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.control import policies as P
from lagpair.control.evaluation import evaluate
from lagpair.model.params import ControlParams
from lagpair.model.sampling import BLOCK, block_generator

POLICIES = np.stack([P.naive(), P.passive(), P.heuristic((2, 2, 0, 0)), P.heuristic((0, 1, 2, 2))])


@pytest.fixture(scope="module")
def ev():
    return evaluate(POLICIES, n_flows=2 * BLOCK + 40, seed=7)


def test_shapes_and_bookkeeping(ev):
    assert ev.R_lambda.shape == ev.R_E.shape == (4, 2 * BLOCK + 40)
    assert ev.n_policies == 4 and ev.n_flows == 2 * BLOCK + 40
    assert ev.seed == 7 and ev.model == "linear"
    assert np.isfinite(ev.R_lambda).all()


def test_same_flows_for_every_policy(ev):
    # evaluating a policy alone, or in another company, or in another order, gives the same per-flow numbers
    alone = evaluate(POLICIES[2], n_flows=ev.n_flows, seed=7)
    np.testing.assert_array_equal(alone.R_lambda[0], ev.R_lambda[2])
    rev = evaluate(POLICIES[::-1], n_flows=ev.n_flows, seed=7)
    np.testing.assert_array_equal(rev.R_lambda[::-1], ev.R_lambda)
    np.testing.assert_array_equal(rev.R_E[::-1], ev.R_E)


def test_same_flows_for_both_models():
    # The two models draw identical realizations: at the default delta0 (conventions.DELTA0 = 1e-11) the
    # pair model follows the linear one flow by flow (median per-flow gap ~1e-6, set by round-off in
    # u(X_2) - u(X_1) at this separation; the curvature term |k| dX(t) is smaller), while other flows
    # differ by O(0.3).
    lin = evaluate(POLICIES[:2], n_flows=200, seed=3)
    assert ControlParams().delta0 == cv.DELTA0
    pair = evaluate(POLICIES[:2], n_flows=200, seed=3, model="pair")
    other = evaluate(POLICIES[:2], n_flows=200, seed=4)
    assert np.median(np.abs(pair.R_lambda - lin.R_lambda)) < 1e-5
    assert np.median(np.abs(other.R_lambda - lin.R_lambda)) > 0.05


def test_split_at_block_boundaries_is_identical(ev):
    a = evaluate(POLICIES, n_flows=BLOCK, seed=7)
    b = evaluate(POLICIES, n_flows=BLOCK + 40, seed=7, start=BLOCK)
    np.testing.assert_array_equal(np.concatenate([a.R_lambda, b.R_lambda], axis=1), ev.R_lambda)
    np.testing.assert_array_equal(np.concatenate([a.R_E, b.R_E], axis=1), ev.R_E)
    # a shorter run is a prefix of a longer one
    c = evaluate(POLICIES, n_flows=100, seed=7)
    np.testing.assert_array_equal(c.R_lambda, ev.R_lambda[:, :100])


def test_seeds_and_streams_differ(ev):
    other = evaluate(POLICIES[1], n_flows=50, seed=8)
    assert not np.allclose(other.R_lambda[0], ev.R_lambda[1, :50])
    learning = evaluate(POLICIES[1], n_flows=50, seed=7, stream="learning")
    assert not np.allclose(learning.R_lambda[0], ev.R_lambda[1, :50])


def test_means_stderrs_and_paired_differences(ev):
    m, s = ev.mean("R_lambda")
    x = ev.R_lambda
    np.testing.assert_allclose(m, x.mean(axis=1))
    np.testing.assert_allclose(s, x.std(axis=1, ddof=1) / np.sqrt(x.shape[1]))
    d, sd = ev.paired_difference(0, 1, what="R_lambda")
    assert d == pytest.approx((x[0] - x[1]).mean())
    assert sd == pytest.approx((x[0] - x[1]).std(ddof=1) / np.sqrt(x.shape[1]))
    # common random numbers: the paired stderr is below the unpaired one (positive correlation between policies)
    assert sd < np.hypot(s[0], s[1])
    beta = 0.3
    mt, st = ev.mean("R_tot", beta)
    np.testing.assert_allclose(mt, m + beta * ev.mean("R_E")[0])
    dt_, _ = ev.paired_difference(2, 3, beta=beta)
    assert dt_ == pytest.approx((ev.R_tot(beta)[2] - ev.R_tot(beta)[3]).mean())
    summary = ev.summary(1, beta=beta)
    assert summary["R_E"] == 0.0 and summary["R_lambda"] == pytest.approx(m[1])
    assert set(summary) == {"R_lambda", "R_lambda_stderr", "R_E", "R_E_stderr", "beta", "R_tot", "R_tot_stderr"}


def test_naive_beats_passive_on_R_lambda(ev):
    d, sd = ev.paired_difference(0, 1, what="R_lambda")
    assert d > 5 * sd


@pytest.mark.parametrize("kwargs,name", [
    (dict(tau=0.0), "tau"), (dict(tau=-0.3), "tau"), (dict(tau=0.305), "tau"),
    (dict(c=0.0), "c"), (dict(c=-1.0), "c"), (dict(f=-0.7), "f"),
])
def test_parameter_errors(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name}: must"):
        evaluate(P.naive(), ControlParams(**kwargs), n_flows=10)


@pytest.mark.parametrize("policy,match", [
    (np.zeros(15, dtype=int), "table of 16 actions"),
    (np.zeros((2, 17), dtype=int), "table of 16 actions"),
    (np.full(16, 15), "unknown action 15"),
    (np.full(16, -1), "unknown action -1"),
    (np.full(16, 0.5), "integer action indices"),
    (np.zeros((2, 2, 16), dtype=int), "shape"),
])
def test_policy_errors(policy, match):
    with pytest.raises(ValueError, match=match):
        evaluate(policy, n_flows=10)


@pytest.mark.parametrize("kwargs,name", [
    (dict(n_flows=0), "n_flows"), (dict(seed=-1), "seed"), (dict(model="exact"), "model"),
    (dict(start=10), "start"), (dict(stream="nonsense"), "stream"), (dict(params="tau=0.3"), "params"),
])
def test_other_errors(kwargs, name):
    with pytest.raises(ValueError, match=name):
        evaluate(P.naive(), **{"n_flows": 10, **kwargs})


def test_unknown_stream_is_a_value_error():
    # regression: an unknown stream name used to raise KeyError from the STREAMS lookup
    with pytest.raises(ValueError, match="stream: must be one of"):
        block_generator(0, "nonsense", 0)
    with pytest.raises(ValueError, match="stream"):
        block_generator(0, -1, 0)


def test_f_zero_is_passive_motion():
    ev0 = evaluate(np.stack([P.naive(), P.passive()]), ControlParams(f=0.0), n_flows=30, seed=1)
    np.testing.assert_allclose(ev0.R_lambda[0], ev0.R_lambda[1], rtol=1e-12)
    np.testing.assert_allclose(ev0.R_E[0], -2 * 1.4, rtol=1e-13)  # swimming at f = 0 still counts N_a


def test_beta_must_be_finite(ev):
    with pytest.raises(ValueError, match="beta"):
        ev.R_tot(np.nan)
    with pytest.raises(ValueError, match="what"):
        ev.mean("R_x")


# ---------------------------------------------------------------------------
# tables checked against the observation model the kernel reads
# ---------------------------------------------------------------------------

#: Every bad table of every observation model through evaluate and evaluate_taus (the extensions layer's, which
#: take the richer models); one JSON line per case.
BAD_TABLES = r'''
import json
import numpy as np
from lagpair.conventions import N_OBSERVATION_STATES, OBSERVATIONS
from lagpair.extensions import evaluate, evaluate_taus  # the core's drivers with every observation model's kernels
from lagpair.model.params import ControlParams

for o in OBSERVATIONS:
    params = ControlParams(tau=1.0, observation=o)
    S = params.n_states
    cases = {f"size {n}": np.zeros((1, n), dtype=np.int64) for n in set(N_OBSERVATION_STATES.values()) if n != S}
    cases.update({"action 15": np.full((2, S), 15), "action -1": np.full((1, S), -1), "fraction": np.full(S, 0.5),
                  "nan": np.full(S, np.nan), "bool": np.ones(S, dtype=bool), "3-d": np.zeros((1, 1, S), int),
                  "ragged": [[0] * S, [0] * (S + 1)], "strings": ["0"] * S})
    calls = {"evaluate": lambda t: evaluate(t, params, n_flows=8),
             "evaluate_taus": lambda t: evaluate_taus([t, np.zeros((1, 16), int)], [params, params.replace(
                 observation="paper")], n_flows=8)}
    for name, call in calls.items():
        for case, table in cases.items():
            try:
                call(table)
                got = None
            except Exception as err:  # noqa: BLE001 - the type is what is reported
                got = ["ValueError" if isinstance(err, ValueError) else type(err).__name__, str(err)]
            print(json.dumps([o, name, case, got]), flush=True)
'''


@pytest.mark.subprocess
def test_tables_that_do_not_fit_the_observation_model_are_refused():
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", BAD_TABLES], capture_output=True, text=True, env=env, cwd=root)
    assert proc.returncode == 0, f"status {proc.returncode}: {proc.stderr[-2000:]}"  # a segfault is -11
    rows = [json.loads(line) for line in proc.stdout.splitlines()]
    assert {r[0] for r in rows} == set(cv.OBSERVATIONS) and len(rows) >= 5 * 2 * 10
    for observation, call, case, got in rows:
        assert got is not None and got[0] == "ValueError", (observation, call, case, got)
        # the stack of tables, or the row of it at fault (evaluate_taus: of the first stack)
        prefix = r"^policies\[0\](\[\d+\])?: " if call == "evaluate_taus" else r"^policies(\[\d+\])?: "
        assert re.match(prefix, got[1]), got
        assert "\n" not in got[1]


@pytest.mark.parametrize("observation", [o for o in cv.OBSERVATIONS if o not in cv.COMING_OBSERVATIONS])
def test_lifted_tables_and_whole_floats_for_every_observation_model(observation):
    from lagpair.extensions import evaluate  # the richer observation models' kernels are the extensions'
    from lagpair.extensions.observations import lift

    params = ControlParams(tau=1.0, observation=observation)
    paper = evaluate(POLICIES, params.replace(observation="paper"), n_flows=64, seed=3)
    lifted = lift(POLICIES, observation)
    for tables in (lifted, lifted.astype(float), np.asfortranarray(lifted), lifted.astype(np.uint8)):
        ev = evaluate(tables, params, n_flows=64, seed=3)
        np.testing.assert_array_equal(ev.R_lambda, paper.R_lambda)
        np.testing.assert_array_equal(ev.R_E, paper.R_E)


def test_policies_list_must_be_one_stack_per_params():
    from lagpair.control.evaluation import evaluate_taus

    for bad in (3, "naive", None):
        with pytest.raises(ValueError, match="^policies: must be a list"):
            evaluate_taus(bad, [ControlParams()], n_flows=8)
    with pytest.raises(ValueError, match="^policies: must hold one array of policies per ControlParams"):
        evaluate_taus([P.naive(), P.naive()], [ControlParams()], n_flows=8)
