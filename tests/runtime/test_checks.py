"""The validation layer: every checker names the parameter and the allowed range."""
import math

import numpy as np
import pytest

from lagpair._runtime import checks as v
from lagpair.conventions import decision_steps
from lagpair.model.flow import FlowParams
from lagpair.model.params import ControlParams


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "1", None, True])
def test_check_positive_rejects(bad):
    with pytest.raises(ValueError, match="tau_f"):
        v.check_positive("tau_f", bad)


def test_check_positive_accepts_numpy_scalars():
    assert v.check_positive("x", np.float32(2.5)) == 2.5
    assert v.check_positive("x", np.int64(3)) == 3.0


@pytest.mark.parametrize("bad", [0, -3, 1.5, math.nan, "2", True])
def test_check_int_rejects(bad):
    with pytest.raises(ValueError, match="samples"):
        v.check_int("samples", bad, 1)


def test_check_int_accepts_integral_float():
    assert v.check_int("n", 4.0) == 4


def test_check_multiple():
    assert v.check_multiple("tau", 0.3, 0.01) == 30
    with pytest.raises(ValueError, match="tau: must be a positive whole multiple of dt"):
        v.check_multiple("tau", 0.305, 0.01)


def test_check_in_range_and_choice():
    assert v.check_in_range("beta", 0.5, 0, 1) == 0.5
    with pytest.raises(ValueError, match=r"beta: must be in \[0, 1\)"):
        v.check_in_range("beta", 1.0, 0, 1, high_open=True)
    with pytest.raises(ValueError, match="method: must be one of tangent, pair"):
        v.check_choice("method", "x", ("tangent", "pair"))


@pytest.mark.parametrize("field,bad", [("tau_f", -1.0), ("u_rms", 0.0), ("L", math.inf), ("dt", math.nan)])
def test_flow_params_errors(field, bad):
    with pytest.raises(ValueError, match=field):
        FlowParams(**{field: bad})


@pytest.mark.parametrize("field,bad,name", [("tau", 0.0, "tau"), ("tau", 0.015, "tau"), ("c", 0.0, "c"),
                                            ("f", -0.1, "f"), ("T_max", 5.555, "T_max"), ("last", "x", "last")])
def test_control_params_errors(field, bad, name):
    with pytest.raises(ValueError, match=name):
        ControlParams(**{field: bad})


def test_decision_steps_paper_cases():
    assert decision_steps(0.3).tolist() == [30] * 18 + [10]
    assert decision_steps(0.3, last="drop").tolist() == [30] * 18
    assert decision_steps(1.0).tolist() == [100] * 5 + [50]
    assert decision_steps(0.01).sum() == 550
    assert decision_steps(0.5).tolist() == [50] * 11
