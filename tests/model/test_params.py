"""ControlParams and its kernel bundle Model (lagpair.model.params): the domain of each parameter."""
import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.model.params import ControlParams, check_params


def test_defaults_are_the_papers():
    p = ControlParams()
    assert (p.tau, p.T_max, p.f, p.c, p.lam_norm) == (cv.TAU, cv.T_MAX, cv.F_SWIM, cv.C_STATE, cv.LAMBDA_NORM)
    assert p.n_states == 16 and p.observation == "paper"
    # T_max = 5.5 with tau = 0.3: 18 whole intervals and a truncated last one of 0.1 (conventions.LAST_INTERVAL)
    assert p.n_decisions == 19 and p.steps[-1] == 10 and p.n_steps == 550


@pytest.mark.parametrize("field, value", [("f", -0.1), ("f", 1e6), ("c", 0.0), ("lam_norm", -1.0),
                                          ("delta0", 0.0), ("delta0", 1.0), ("tau", 0.015), ("tau", 0.0),
                                          ("T_max", 5.555), ("integrator", "leapfrog"), ("observation", "eyes"),
                                          ("last", "round")])
def test_domain_errors_name_the_parameter(field, value):
    with pytest.raises(ValueError, match=field):
        ControlParams(**{field: value})


def test_model_is_read_only_and_built_once():
    p = ControlParams(tau=0.5, observation="fine")
    m = p.model()
    assert m is p.model()
    assert m.observation == cv.OBSERVATIONS.index("fine") and m.n_states == 64
    assert m.energy.shape == (p.n_decisions, 15)
    for arr in (m.steps, m.sigma, m.energy):
        with pytest.raises(ValueError):
            arr[0] = 0


def test_replace_validates_again():
    p = ControlParams()
    assert p.replace(tau=0.5).tau == 0.5
    with pytest.raises(ValueError, match="f"):
        p.replace(f=-1.0)


def test_check_params():
    assert check_params(None) == ControlParams()
    with pytest.raises(ValueError, match="params"):
        check_params({"tau": 0.3})
    assert np.array_equal(check_params(ControlParams(tau=0.1)).steps, np.full(55, 10))
