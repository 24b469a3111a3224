"""The memory of the separation direction (lagpair.analyses.direction_memory)."""
import numpy as np
import pytest

from lagpair.analyses.direction_memory import direction_memory


def test_direction_memory():
    mem = direction_memory(n_flows=32, s_max=0.5, seed=0)
    assert mem.lags.shape == mem.alignment.shape == mem.push.shape == (51,)
    assert mem.alignment[0] == pytest.approx(1.0) and mem.push[0] == pytest.approx(1.0)
    assert np.all(np.abs(mem.alignment) <= 1 + 1e-12)
    # the separation turns away: the memory at s = 0.5 is well below 1 (many stderrs)
    assert mem.push[-1] + 4 * mem.push_err[-1] < 0.9
    assert mem.predicted_efficiency(0.01) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="tau"):
        mem.predicted_efficiency(0.6)
    with pytest.raises(ValueError, match="s_max"):
        direction_memory(n_flows=4, s_max=6.0)
