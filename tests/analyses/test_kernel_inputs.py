"""Every entry point of the analyses that hands policy tables to a numba kernel (forecast, search, mechanism)
checks them against what the kernel reads: one table entry per state of the observation model
(``conventions.N_OBSERVATION_STATES``), actions in 0..14, integers.  A table that does not fit is refused with
a ValueError naming the parameter, for every observation model, before any kernel runs.

The bad cases run in a subprocess: a kernel reading out of bounds would end it with a signal (a segfault), which
fails the test here instead of ending pytest."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lagpair.conventions import OBSERVATIONS

#: each case runs in a fresh interpreter, so that a read out of bounds fails the test, not pytest
pytestmark = pytest.mark.subprocess

ROOT = Path(__file__).resolve().parents[2]

#: Runs the cases of one entry point for every observation model; prints one JSON line per case.
CASES = r'''
import json, sys, dataclasses
import numpy as np
from lagpair.conventions import N_OBSERVATION_STATES, OBSERVATIONS
from lagpair.model.params import ControlParams
from lagpair.extensions.observations import lift
from lagpair.control import policies as P


entry = sys.argv[1]


def bad_tables(S):
    """Tables that no kernel of an S-state model may read: other sizes, bad actions, non-integers."""
    out = {f"size {n}": np.zeros((1, n), dtype=np.int64) for n in sorted(set(N_OBSERVATION_STATES.values()))
           if n != S}
    out.update({"size S+1": np.zeros((1, S + 1), dtype=np.int64), "3-d": np.zeros((1, 1, S), dtype=np.int64),
                "action 15": np.full((1, S), 15), "action -1": np.full((1, S), -1),
                "action 2**40": np.full((1, S), 2**40), "fraction": np.full((1, S), 0.5),
                "nan": np.full((1, S), np.nan), "bool": np.ones((1, S), dtype=bool),
                "strings": np.full((1, S), "1"), "empty stack": np.zeros((0, S), dtype=np.int64),
                "ragged": [[0] * S, [0] * (S - 1)]})
    return out


def first(t):
    """The one table of a stack of one (the entry points that take a single table)."""
    return t[0] if isinstance(t, np.ndarray) and t.ndim == 2 and len(t) else t


def report(case, call):
    try:
        value = call()
    except Exception as err:  # noqa: BLE001 - the type is what is reported
        kind = "ValueError" if isinstance(err, ValueError) else type(err).__name__
        print(json.dumps({"case": case, "error": kind, "message": str(err)}), flush=True)
    else:
        print(json.dumps({"case": case, "error": None, "message": repr(type(value))}), flush=True)


for o in OBSERVATIONS:
    params = ControlParams(tau=1.0, observation=o)
    S = params.n_states
    good = lift(P.all_heuristics()[[0, 40, 80]], o)
    if entry == "forecast_taus":
        from lagpair.analyses.forecast import forecast_taus
        run = lambda t: forecast_taus([params], [0.0], n_flows=8, policies_list=[t])  # noqa: E731
    elif entry == "forecast_gap":
        from lagpair.analyses.forecast import forecast_gap
        run = lambda t: forecast_gap(t, params, 0.0, n_flows=8)  # noqa: E731
    elif entry.startswith("search"):
        from lagpair.analyses import search as S_
        flows = S_.flow_set(params, n_flows=8, seed=1)
        run = {"search.evaluate_on": lambda t: S_.evaluate_on(flows, t),
               "search.two_stage.base": lambda t: S_.two_stage(first(t), good, 0.0, flows),
               "search.two_stage.candidates": lambda t: S_.two_stage(good[0], t, 0.0, flows),
               "search.local_search": lambda t: S_.local_search(first(t), 0.0, flows, max_moves=0),
               "search.neighbourhood": lambda t: S_.neighbourhood(first(t), flows),
               "search.held_out_on": lambda t: S_.held_out_on([t], flows)}[entry]
        if entry == "search.evaluate_on":  # a FlowSet whose maps do not fit its params
            for field in ("G", "Phi", "Psi", "theta"):
                arr = getattr(flows, field)
                for name, broken in (("short", arr[..., :-1] if arr.ndim == 3 else arr[:-1]),
                                     ("float32", arr.astype(np.float32)), ("list", arr.tolist())):
                    report(f"{o}: flows {field} {name}",
                           lambda b=broken, f=field: S_.evaluate_on(dataclasses.replace(flows, **{f: b}), good))
    elif entry == "mechanism":
        from lagpair.analyses.mechanism import measure_alignment
        run = lambda t: measure_alignment(t, params, n_flows=8)  # noqa: E731
    for case, table in bad_tables(S).items():
        report(f"{o}: {case}", lambda t=table: run(t))
    good_one = good[:1] if entry.endswith(("base", "local_search", "neighbourhood")) else good
    report(f"{o}: good", lambda: run(good_one))
'''

#: entry point -> the parameter its refusals name.
ENTRIES = {"forecast_taus": "policies_list", "forecast_gap": "policies", "search.evaluate_on": "policies",
           "search.two_stage.base": "base", "search.two_stage.candidates": "candidates",
           "search.local_search": "start", "search.neighbourhood": "policy", "search.held_out_on": "items[0]",
           "mechanism": "policies"}


def _run(entry: str) -> list:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-c", CASES, entry], capture_output=True, text=True, env=env, cwd=ROOT)
    assert proc.returncode == 0, f"{entry} ended with status {proc.returncode}: {proc.stderr[-2000:]}"
    return [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]


@pytest.mark.parametrize("entry", list(ENTRIES))
def test_tables_that_do_not_fit_the_kernel_are_refused(entry):
    rows = _run(entry)
    name = ENTRIES[entry]
    seen = set()
    for row in rows:
        observation, case = row["case"].split(": ", 1)
        seen.add(observation)
        if case == "good":
            # mechanism measures the paper's 16 states only: a richer model is refused by name
            if entry == "mechanism" and observation != "paper":
                assert row["error"] == "ValueError" and row["message"].startswith("observation:"), row
            else:
                assert row["error"] is None, row
            continue
        assert row["error"] == "ValueError", row
        assert "\n" not in row["message"], row
        if case.startswith("flows "):
            assert row["message"].startswith("flows:"), row
        elif entry == "mechanism" and observation != "paper":
            assert row["message"].startswith("observation:"), row
        else:
            assert row["message"].startswith(name), row
    assert seen == set(OBSERVATIONS)
