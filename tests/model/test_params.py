"""ControlParams and its kernel bundle Model (lagpair.model.params): defaults, the domain of each parameter."""
import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.model.actions import SWIMMERS
from lagpair.model.flow import FlowParams
from lagpair.model.params import ControlParams, check_params
from lagpair.model.rewards import interval_energy


def test_defaults_are_the_papers():
    p = ControlParams()
    assert (p.tau, p.T_max, p.f, p.c, p.lam_norm) == (cv.TAU, cv.T_MAX, cv.F_SWIM, cv.C_STATE, cv.LAMBDA_NORM)
    assert (p.tau, p.T_max, p.f, p.c, p.lam_norm) == (0.3, 5.5, 0.7, 2.8, 1.4)
    assert p.n_states == 16 and p.observation == "paper" and p.integrator == "heun"
    # T_max = 5.5 with tau = 0.3: 18 whole intervals of 30 steps and a truncated last one of 10
    # (conventions.LAST_INTERVAL)
    assert p.n_decisions == 19 and p.n_steps == 550
    assert list(p.steps) == [30] * 18 + [10]
    # "drop" leaves the truncated interval out
    assert p.replace(last="drop").n_steps == 540


@pytest.mark.parametrize("field, value", [("f", -0.1), ("f", 1e6), ("c", 0.0), ("c", -1.0), ("lam_norm", -1.0),
                                          ("delta0", 0.0), ("delta0", 1.0), ("tau", 0.015), ("tau", 0.0),
                                          ("tau", -0.3), ("T_max", 5.555), ("T_max", 0.0),
                                          ("integrator", "leapfrog"), ("observation", "eyes"), ("last", "round"),
                                          ("f", float("nan")), ("tau", float("inf"))])
def test_domain_errors_name_the_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        ControlParams(**{field: value})


def test_the_bound_on_f_follows_dt():
    # f dt <= 1: f = 100 is allowed at dt = 0.01, not at dt = 0.02
    assert ControlParams(f=100.0).f == 100.0
    with pytest.raises(ValueError, match="f"):
        ControlParams(f=100.0, flow=FlowParams(dt=0.02))


def test_a_flow_that_is_not_flow_params_is_refused():
    with pytest.raises(ValueError, match="flow"):
        ControlParams(flow={"dt": 0.01})


def test_model_is_read_only_and_built_once():
    p = ControlParams(tau=0.5, observation="fine")
    m = p.model()
    assert m is p.model()
    assert m.observation == cv.observation_code("fine") and m.n_states == 64
    assert m.energy.shape == (p.n_decisions, 15)
    np.testing.assert_array_equal(m.energy, interval_energy(p.steps, SWIMMERS, p.flow.dt, p.lam_norm, p.T_max))
    assert m.kappa == pytest.approx(2 * np.pi / p.flow.L, rel=1e-15)
    for arr in (m.steps, m.sigma, m.energy, m.relative, m.directions, m.swimmers):
        with pytest.raises(ValueError):
            arr[0] = 0


def test_replace_validates_again():
    p = ControlParams()
    assert p.replace(tau=0.5).tau == 0.5
    assert p.replace(tau=0.5) == ControlParams(tau=0.5)
    with pytest.raises(ValueError, match="f"):
        p.replace(f=-1.0)


def test_check_params():
    assert check_params(None) == ControlParams()
    p = ControlParams(tau=0.1)
    assert check_params(p) is p
    with pytest.raises(ValueError, match="params"):
        check_params({"tau": 0.3})
    assert np.array_equal(check_params(p).steps, np.full(55, 10))
