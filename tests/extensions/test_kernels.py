"""The extensions' kernels: each (observation model, coding) in the core's tables, chosen once per call, kept on
disk by numba (a fresh process finds them compiled), and multi-model calls split by observation bit for bit."""
import subprocess
import sys

import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.control import evaluation, learning
from lagpair.extensions import evaluate, evaluate_taus, learn, learn_taus
from lagpair.model.params import ControlParams

#: Every (observation, coding) the configuration accepts.
PAIRS = [(o, c) for o in cv.OBSERVATIONS for c in cv.CODINGS if not (c == "coarse" and cv.N_OBSERVATION_STATES[o] == 16)]


def test_every_observation_and_coding_has_its_kernels():
    assert sorted(learning.LEARNING_KERNELS) == sorted(PAIRS)
    assert sorted(evaluation.EVALUATION_KERNELS) == sorted(cv.OBSERVATIONS)
    kernels = list(learning.LEARNING_KERNELS.values()) + list(evaluation.EVALUATION_KERNELS.values())
    assert len({id(k) for k in kernels}) == len(kernels)  # one compiled wrapper each


@pytest.mark.subprocess  # two fresh interpreters, each loading every kernel of every model
def test_a_fresh_process_finds_every_kernel_compiled_on_disk():
    # run tiny learning and evaluation of every model twice, each time in a new interpreter: the second finds
    # every wrapper in numba's cache (hits, no misses), so no kernel is compiled again
    code = ("import numpy as np\n"
            "from lagpair import conventions as cv\n"
            "from lagpair.control import evaluation, learning\n"
            "from lagpair.extensions import evaluate, learn\n"
            "from lagpair.model.params import ControlParams\n"
            "for (o, c) in sorted(learning.LEARNING_KERNELS):\n"
            "    run = learn(0.0, ControlParams(tau=1.0, observation=o), episodes=3, coding=c)\n"
            "    evaluate(run.policies, ControlParams(tau=1.0, observation=o), n_flows=3)\n"
            "ks = list(learning.LEARNING_KERNELS.values()) + list(evaluation.EVALUATION_KERNELS.values())\n"
            "print(sum(sum(k.stats.cache_hits.values()) for k in ks), sum(sum(k.stats.cache_misses.values()) "
            "for k in ks), len(ks))\n")
    counts = []
    for _ in range(2):
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=1200)
        assert proc.returncode == 0, proc.stderr
        counts.append([int(x) for x in proc.stdout.split()])
    hits, misses, n = counts[1]
    assert (hits, misses) == (n, 0), counts


def test_taus_of_several_observation_models_learn_and_evaluate_as_alone():
    ps = [ControlParams(tau=0.5, observation="fine"), ControlParams(tau=0.5), ControlParams(tau=1.0, observation="fine")]
    runs = learn_taus([0.0, 0.4], ps, episodes=30, seed=2)
    for p, r in zip(ps, runs):
        alone = learn([0.0, 0.4], p, episodes=30, seed=2)
        assert np.array_equal(r.Q, alone.Q) and np.array_equal(r.R_lambda, alone.R_lambda)
    evs = evaluate_taus([r.policies for r in runs], ps, n_flows=40, seed=3)
    for p, r, ev in zip(ps, runs, evs):
        assert np.array_equal(ev.R_lambda, evaluate(r.policies, p, n_flows=40, seed=3).R_lambda)
