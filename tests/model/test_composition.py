"""One flow pass for every tau: the interval maps composed from units equal the step-by-step chain, and the
learners of several taus on one pass equal each tau learning alone, bit for bit."""
import numpy as np
import pytest

from lagpair.study.config import StudyConfig
from lagpair.control.learning import learn, learn_taus
from lagpair.model.linear import LANES, UNIT_STEPS, allocate_realizations, map_unit, pass_unit, realize
from lagpair.model.params import ControlParams
from lagpair.model.sampling import block_generator

GRID = (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 2.0)


@pytest.mark.parametrize("integrator", ["euler", "heun", "rk4"])
@pytest.mark.parametrize("tau", GRID + (0.01, 0.02, 0.03))
def test_composed_maps_equal_the_step_by_step_chain_to_round_off(integrator, tau):
    model = ControlParams(tau=tau, integrator=integrator).model()
    direct = model._replace(unit=1)  # the maps chained step by step from the identity
    composed, chained = allocate_realizations(model), allocate_realizations(direct, unit=1)
    realize(block_generator(7, "learning", 0), model, composed, LANES)
    realize(block_generator(7, "learning", 0), direct, chained, LANES)
    assert np.array_equal(composed.G, chained.G) and np.array_equal(composed.theta, chained.theta)
    eps = np.finfo(float).eps
    J = model.steps.size
    for name in ("Phi", "Psi"):
        a, b = getattr(composed, name), getattr(chained, name)
        # a product of n/unit unit maps against n step maps: round-off of a few eps per product, relative to
        # the size of the map (Phi grows like e^(lambda tau))
        scale = np.abs(b).max(axis=-1, keepdims=True)
        assert np.abs(a - b).max() <= 64 * eps * (model.steps.max() / model.unit) * scale.max()
        if model.unit == 1:
            assert np.array_equal(a, b)
    assert J == ControlParams(tau=tau).n_decisions


def test_the_unit_is_a_property_of_the_schedule():
    assert UNIT_STEPS == 5
    assert map_unit(ControlParams(tau=0.3).steps) == 5  # 18 x 30 steps and 10
    assert map_unit(ControlParams(tau=0.02).steps) == 1
    models = [ControlParams(tau=t).model() for t in (0.3, 0.02)]
    assert pass_unit(models) == 1 and pass_unit(models[:1]) == 5


@pytest.mark.slow
def test_learning_every_tau_on_one_pass_equals_each_tau_alone():
    params = [ControlParams(tau=t) for t in (0.05, 0.3, 2.0, 0.02)]
    together = learn_taus((0.0, 0.4), params, episodes=300, seed=5, run=3, checkpoints=(100,))
    for p, run in zip(params, together):
        alone = learn((0.0, 0.4), p, episodes=300, seed=5, run=3, checkpoints=(100,))
        for name in ("Q", "visits", "R_lambda", "R_E"):
            assert np.array_equal(getattr(run, name), getattr(alone, name)), (p.tau, name)
        assert np.array_equal(run.extra["checkpoint_policies"], alone.extra["checkpoint_policies"])


def test_taus_that_cannot_share_a_pass_are_refused():
    with pytest.raises(ValueError, match="^params: must share the flow, the integrator and the episode length"):
        learn_taus(0.0, [ControlParams(tau=0.3), ControlParams(tau=0.3, integrator="rk4")], episodes=2)


@pytest.mark.slow
def test_studies_of_several_taus_equal_each_study_alone():
    from lagpair.study.protocol import run_studies, run_study

    configs = [StudyConfig(tau=t, betas=(0.0, 0.5), episodes=60, seeds=2, validate=64, jobs=1) for t in (0.3, 1.0)]
    together = run_studies(configs, heuristic_taus=(0.02,))  # a pass at single steps: tau = 0.02 needs them
    for c in configs:
        alone = run_study(c)
        assert np.array_equal(together[c.tau].run_digest, alone.run_digest)
        for flows in ("selection", "test"):
            a, b = together[c.tau].flows(flows), alone.flows(flows)
            assert np.array_equal(a.mean, b.mean) and np.array_equal(a.heuristic_M2, b.heuristic_M2)
    heuristics = run_study(configs[0].replace(tau=0.02)).test
    assert np.array_equal(together["heuristics"][0.02]["test"].mean, heuristics.heuristic_mean)


def test_studies_must_differ_in_tau_alone():
    from lagpair.study.protocol import run_studies

    a = StudyConfig(tau=0.3, episodes=2, seeds=1)
    with pytest.raises(ValueError, match="^configs must differ in tau alone"):
        run_studies([a, a.replace(tau=1.0, seed=3)])
    with pytest.raises(ValueError, match="^configs must have distinct taus"):
        run_studies([a, a])


@pytest.mark.slow
def test_the_whole_reproduction_gives_the_same_arrays_serially_on_two_processes_and_on_dask(tmp_path):
    from distributed import LocalCluster

    from lagpair.study.reproduce import reproduce

    small = {"episodes": 40, "seeds": 2, "validate": 32, "betas": (0.0, 0.5)}
    outs = {}
    for name, kwargs in (("serial", {"jobs": 1}), ("procs", {"jobs": 2})):
        outs[name] = reproduce("book", out=tmp_path / name, cache=tmp_path / f"c-{name}", taus=(0.3, 1.0),
                               **kwargs, **small)["files"]
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        outs["dask"] = reproduce("book", out=tmp_path / "dask", cache=tmp_path / "c-dask", taus=(0.3, 1.0),
                                 scheduler=cluster.scheduler_address, **small)["files"]
    names = [p.rsplit("/", 1)[1] for p in outs["serial"]]
    assert names == ["morl_tau0.3.npz", "morl_tau1.npz", "heuristics.npz"]
    for i in range(len(names)):
        with np.load(outs["serial"][i]) as a:
            for other in ("procs", "dask"):
                with np.load(outs[other][i]) as b:
                    assert a.files == b.files
                    for k in a.files:
                        if k != "meta":
                            assert np.array_equal(a[k], b[k]), (names[i], other, k)


def test_the_study_holds_the_co_moments_the_claims_need(tiny_study):
    """Heights above the tau -> 0 line from the stored co-moments equal a new simulation of the same test flows."""
    from lagpair.analyses.claims import critical_beta, heights_above_tau0_line
    from lagpair.control.evaluation import evaluate
    from lagpair.control.policies import passive

    st = tiny_study(StudyConfig(betas=(0.0, 0.5), episodes=40, seeds=2, validate=300, jobs=1))
    heights = heights_above_tau0_line(st)
    ev = evaluate(np.vstack([st.best_policies, passive()]), st.params, n_flows=300, seed=st.seed, stream="test")
    bc = critical_beta(st.config.f, st.config.lam_norm)
    for b in range(2):
        mean, se = ev.paired_difference(b, 2, beta=bc)
        assert heights[b, 0] == pytest.approx(mean, abs=1e-12) and heights[b, 1] == pytest.approx(se, rel=1e-9)
        own, own_se = st.test.best_minus_heuristics(b, st.betas[b])
        assert np.allclose(own, st.test.minus_heuristics[b], rtol=0, atol=1e-12)
        assert np.allclose(own_se, st.test.minus_heuristics_stderr[b], rtol=1e-9)
