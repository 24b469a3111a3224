"""lagpair.study.config.StudyConfig: defaults from one place, validation naming the field, a JSON-safe record."""
import dataclasses
import json
import math

import pytest

from lagpair.control import learning
from lagpair.study.config import BETAS, CONFIG_VERSION, SCALES, StudyConfig
from lagpair.model.params import ControlParams


def test_defaults_are_the_book_scale_and_the_paper_values():
    cfg = StudyConfig()
    assert cfg == StudyConfig.book()
    assert cfg.betas == BETAS and cfg.episodes == 50_000 and cfg.seeds == 2 and cfg.validate == 10_000
    assert cfg.q0 == learning.Q0
    assert cfg.schedule_exponent == pytest.approx(4 / 5)
    assert cfg.params() == ControlParams()  # the physical defaults are those of ControlParams
    paper = StudyConfig.paper()
    assert (paper.episodes, paper.seeds, paper.validate) == (50_000, 100, 100_000)
    assert StudyConfig.paper(seeds=3).seeds == 3 and set(SCALES) == {"book", "paper"}


def test_every_field_has_help():
    for f in dataclasses.fields(StudyConfig):
        assert f.metadata.get("help"), f.name


def test_params_carry_every_physical_field():
    cfg = StudyConfig(tau=0.5, f=0.35, c=2.0, T_max=5.0, lam_norm=0.7, last="drop", delta0=1e-9,
                      L=2.0, tau_f=0.5, u_rms=1.5, dt=0.005)
    p = cfg.params()
    assert (p.tau, p.f, p.c, p.T_max, p.lam_norm, p.last, p.delta0) == (0.5, 0.35, 2.0, 5.0, 0.7, "drop", 1e-9)
    assert (p.flow.L, p.flow.tau_f, p.flow.u_rms, p.flow.dt) == (2.0, 0.5, 1.5, 0.005)


def test_to_dict_is_json_safe_versioned_and_round_trips():
    cfg = StudyConfig(betas=[0.0, 0.5], seeds=3, tau=0.1, curve_bin=10, jobs=1)
    d = json.loads(json.dumps(cfg.to_dict(), allow_nan=False))
    assert d["version"] == CONFIG_VERSION and d["betas"] == [0.0, 0.5]
    assert StudyConfig.from_dict(d) == cfg
    assert json.loads(cfg.to_json()) == d
    with pytest.raises(ValueError, match="version"):
        StudyConfig.from_dict({**d, "version": 99})
    with pytest.raises(ValueError, match="unknown config fields"):
        StudyConfig.from_dict({**d, "gamma": 0.8})


def test_normalized_types():
    cfg = StudyConfig(betas=0.3, episodes=10.0, tau=1)
    assert cfg.betas == (0.3,) and cfg.episodes == 10 and isinstance(cfg.episodes, int) and cfg.tau == 1.0
    assert cfg.bin_width == 1 and StudyConfig(episodes=5000).bin_width == 10
    assert hash(cfg) == hash(StudyConfig(betas=(0.3,), episodes=10, tau=1.0))


@pytest.mark.parametrize("changes, name", [
    ({"betas": (0.0, -0.5)}, "beta"), ({"betas": ()}, "betas"), ({"betas": "0.3"}, "betas"),
    ({"episodes": 0}, "episodes"), ({"seeds": 0}, "seeds"), ({"validate": 1}, "validate"),
    ({"seed": -2}, "seed"), ({"q0": math.nan}, "q0"), ({"schedule_exponent": 0.0}, "schedule_exponent"),
    ({"curve_bin": 0}, "curve_bin"), ({"curve_bin": 20, "episodes": 10}, "curve_bin"),
    ({"jobs": 0}, "jobs"), ({"jobs": -2}, "jobs"),
    ({"tau": 0.305}, "tau"), ({"tau": 0.0}, "tau"), ({"f": -0.1}, "f"), ({"c": 0.0}, "c"),
    ({"T_max": 5.555}, "T_max"), ({"lam_norm": 0.0}, "lam_norm"), ({"last": "x"}, "last"),
    ({"delta0": -1.0}, "delta0"), ({"L": math.inf}, "L"), ({"tau_f": -1.0}, "tau_f"),
    ({"u_rms": 0.0}, "u_rms"), ({"dt": math.nan}, "dt"),
])
def test_bad_fields_raise_naming_the_field(changes, name):
    with pytest.raises(ValueError, match=name):
        StudyConfig(**changes)
    with pytest.raises(ValueError, match=name):
        StudyConfig().replace(**changes)


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        StudyConfig().tau = 0.1
