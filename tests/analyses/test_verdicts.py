"""lagpair.analyses.verdicts: the one form of every verdict ("not resolved" below what the test can detect)."""
import math

import numpy as np
import pytest

from lagpair.analyses.verdicts import NOT_RESOLVED, POWER_Z, Z, verdict


def test_an_effect_below_the_detectable_size_is_not_resolved():
    v = verdict("gain", 0.002, 0.001)  # 2 stderr < 3
    assert v.detectable == pytest.approx(0.003)
    assert v.answer == NOT_RESOLVED and not v.resolved


@pytest.mark.parametrize("effect, answer", [(0.0031, "yes"), (-0.0031, "no")])
def test_an_effect_beyond_the_detectable_size_is_called(effect, answer):
    assert verdict("gain", effect, 0.001).answer == answer


def test_the_threshold_shifts_the_question():
    v = verdict("gain above the rule", 0.010, 0.001, threshold=0.008)  # 2 stderr above the threshold
    assert v.margin == pytest.approx(0.002) and v.answer == NOT_RESOLVED
    assert verdict("gain above the rule", 0.012, 0.001, threshold=0.008, labels=("pays", "does not pay")).answer == "pays"


def test_mde80_has_the_stated_power():
    """A true distance of mde80 from the threshold is called 80% of the time (normal estimates)."""
    rng = np.random.default_rng(1)
    se = 0.01
    v = verdict("x", 0.0, se)
    draws = v.mde80 + se * rng.standard_normal(40_000)
    share = np.mean([verdict("x", d, se).answer == "yes" for d in draws[:4000]])
    assert v.mde80 == pytest.approx((Z + POWER_Z) * se)
    assert abs(share - 0.8) < 4 * math.sqrt(0.8 * 0.2 / 4000)


def test_flows_to_detect_scales_as_one_over_stderr_squared():
    v = verdict("gain", 0.002, 0.002, n=2_000)
    need = v.flows_to_detect()
    assert verdict("gain", 0.002, 0.002 * math.sqrt(2_000 / need), n=need).mde80 <= 0.002 + 1e-12
    assert verdict("gain", 0.002, 0.002).flows_to_detect() is None


def test_zero_stderr_is_an_exact_comparison():
    assert verdict("same table", 0.0, 0.0).answer == NOT_RESOLVED
    assert verdict("other table", 1e-9, 0.0).answer == "yes"


@pytest.mark.parametrize("kwargs, name", [({"effect": float("nan")}, "effect"), ({"stderr": -1.0}, "stderr"),
                                          ({"z": -1.0}, "z"), ({"labels": ("a",)}, "labels")])
def test_bad_input_is_one_line_naming_the_parameter(kwargs, name):
    args = {"question": "q", "effect": 0.0, "stderr": 1.0, **kwargs}
    with pytest.raises(ValueError, match=name):
        verdict(**args)


def test_text_and_dict():
    v = verdict("gain over naive", 0.05, 0.01, scale="100,000 test flows")
    assert v.text().endswith(": yes") and "detectable 0.0300" in v.text()
    assert v.to_dict()["answer"] == "yes"
