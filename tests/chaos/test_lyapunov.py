"""Lagrangian chaos: lagpair.chaos.lyapunov (tangent and pair methods, FTLE, linear regime)."""
import json

import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.chaos import lyapunov as ly
from lagpair.analyses import sensitivity as S
from lagpair.control.evaluation import evaluate
from lagpair.model.flow import FlowParams
from lagpair.control.policies import passive
from lagpair.model.sampling import BLOCK


@pytest.mark.parametrize("integrator", ly.INTEGRATORS)
@pytest.mark.parametrize("method", ly.METHODS)
def test_kernels_equal_numpy_reference(method, integrator):
    kw = dict(time=0.6, samples=2, seed=3, integrator=integrator, transient=0.15, renorm_time=0.2)
    fast = ly.lyapunov_samples(method, **kw)
    ref = ly.lyapunov_samples_reference(method, **kw)
    # at the pair method's default |R| ~ DEFAULT_PAIR_DELTA0 = 1e-6 the velocity differences
    # u(X + R) - u(X) lose ~10 digits to cancellation
    atol = 1e-12 if method == "tangent" else 1e-8
    np.testing.assert_allclose(fast, ref, rtol=0, atol=atol)


@pytest.mark.parametrize("integrator", ly.INTEGRATORS)
def test_tangent_series_history_and_reference(integrator):
    fp = FlowParams()
    from lagpair.model.flow import ou_series

    amps = ou_series(np.random.default_rng(1), 80, fp.sigma, fp.decay, fp.noise)
    hist = np.empty(80)
    state = np.array([0.2, 0.7, np.cos(1.0), np.sin(1.0)])
    total = ly.tangent_series(amps, ly.trajectory(fp, integrator, len(amps) - 1), state, 0, hist)
    ref_total, ref_X, ref_incr = ly.tangent_series_reference(amps, fp.k, fp.dt, integrator, 0.2, 0.7, 1.0)
    assert total == pytest.approx(ref_total, abs=1e-12)
    np.testing.assert_allclose(hist, ref_incr, atol=1e-12)
    np.testing.assert_allclose(state[:2], ref_X, atol=1e-12)
    assert np.cumsum(hist)[-1] == pytest.approx(total, abs=1e-12)


@pytest.mark.parametrize("integrator, order", [("euler", 1), ("heun", 2), ("rk4", 4)])
def test_integrator_order_in_a_frozen_flow(integrator, order):
    """With time-independent amplitudes the schemes show their classical orders (global error ~ dt^order)."""
    fp = FlowParams()
    A = fp.sigma[:, None] * np.random.default_rng(2).standard_normal((4, 2))
    scheme = ly.INTEGRATORS.index(integrator)

    def final(n):
        state = np.array([0.1, 0.4, 1.0, 0.0])
        amps = np.repeat(A[None], n + 1, axis=0)
        ly.tangent_series(amps, ly.trajectory(fp, ly.INTEGRATORS[scheme], n)._replace(dt=0.2 / n), state, 0, np.empty(0))
        return state

    state = np.array([0.1, 0.4, 1.0, 0.0])
    ly.tangent_series(np.repeat(A[None], 4097, axis=0), ly.trajectory(fp, "rk4", 4096)._replace(dt=0.2 / 4096), state, 0,
                      np.empty(0))
    e1 = np.abs(final(16)[:2] - state[:2]).max()
    e2 = np.abs(final(32)[:2] - state[:2]).max()
    assert np.log2(e1 / e2) == pytest.approx(order, abs=0.35)


def test_ftle_equals_passive_R_lambda_of_the_linear_model():
    """The FTLE over T_max is -R_lambda of the passive policy on the same flows (Eqs. Rtot, totalRlambda)."""
    n = 40
    gamma = ly.ftle_samples(n, seed=5)
    ev = evaluate(passive(), n_flows=n, seed=5, stream="lyapunov", model="linear")
    np.testing.assert_allclose(gamma, -ev.R_lambda[0], rtol=0, atol=1e-11)
    at = ly.ftle_samples(n, seed=5, horizons=[1.0, 2.75, cv.T_MAX])
    np.testing.assert_allclose(at[:, -1], gamma, rtol=0, atol=1e-12)


def test_tangent_lambda_in_the_papers_range():
    """Sec. 2.4: lambda ~ 1.4 for tau_f = L = u_rms = 1; small budget, tolerance 4 stderr."""
    est = ly.lyapunov_estimate("tangent", time=100.0, samples=24, seed=11)
    assert est["stderr"] < 0.05
    assert 1.35 - 4 * est["stderr"] < est["lambda"] < 1.45 + 4 * est["stderr"]


def test_pair_agrees_with_tangent():
    kw = dict(time=60.0, samples=16, seed=12)
    tan = ly.lyapunov_estimate("tangent", **kw)
    pair = ly.lyapunov_estimate("pair", **kw)
    se = np.hypot(tan["stderr"], pair["stderr"])
    assert abs(tan["lambda"] - pair["lambda"]) < 4 * se
    # the method's own default separation, not conventions.DELTA0 (see DEFAULT_PAIR_DELTA0)
    assert pair["delta0"] == ly.DEFAULT_PAIR_DELTA0 == cv.PAIR_DELTA0
    # at conventions.DELTA0 the renormalized pair agrees as well, on the same flows (round-off
    # eps / delta0 per step is still far below the statistical error)
    tiny = ly.lyapunov_estimate("pair", delta0=cv.DELTA0, **kw)
    assert abs(tan["lambda"] - tiny["lambda"]) < 4 * np.hypot(tan["stderr"], tiny["stderr"])
    # with a larger separation (renormalized, so still nearly linear) on other flows, too
    wide = ly.lyapunov_estimate("pair", delta0=1e-4, renorm_time=0.5, **{**kw, "seed": 13})
    assert abs(tan["lambda"] - wide["lambda"]) < 4 * np.hypot(tan["stderr"], wide["stderr"])


def test_literal_normalization_gives_a_larger_exponent():
    """The literal reading of Eq. (streamfunction) is our flow with u_rms doubled: lambda far above 1.4."""
    ours = ly.lyapunov_estimate(time=40.0, samples=12, seed=14)
    literal = ly.lyapunov_estimate(time=40.0, samples=12, seed=14, flow=FlowParams(u_rms=2.0))
    assert literal["lambda"] - ours["lambda"] > 4 * np.hypot(ours["stderr"], literal["stderr"])


def test_reproducible_and_invariant_under_splitting():
    kw = dict(time=0.3, transient=0.1, seed=7)
    whole = ly.lyapunov_samples("tangent", samples=BLOCK + 20, **kw)
    again = ly.lyapunov_samples("tangent", samples=BLOCK + 20, **kw)
    np.testing.assert_array_equal(whole, again)
    head = ly.lyapunov_samples("tangent", samples=BLOCK, **kw)
    tail = ly.lyapunov_samples("tangent", samples=20, start=BLOCK, **kw)
    np.testing.assert_array_equal(np.concatenate([head, tail]), whole)
    other = ly.lyapunov_samples("tangent", samples=20, **{**kw, "seed": 8})
    assert not np.allclose(other, whole[:20])
    f_whole = ly.ftle_samples(BLOCK + 10, seed=7, T_max=0.5)
    f_tail = ly.ftle_samples(10, seed=7, T_max=0.5, start=BLOCK)
    np.testing.assert_array_equal(f_tail, f_whole[BLOCK:])


def test_estimate_is_json_ready():
    est = ly.lyapunov_estimate("pair", time=2.0, samples=3, seed=1)
    for key in ("lambda", "stderr", "method", "time", "samples", "seed", "dt"):
        assert key in est
    assert json.loads(json.dumps(est)) == est
    assert est["method"] == "pair" and est["samples"] == 3 and est["time"] == 2.0
    default = ly.lyapunov_samples("tangent", time=1.0, samples=2)
    assert default.shape == (2,)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"samples": 0}, "samples"),
        ({"samples": -3}, "samples"),
        ({"samples": 2.5}, "samples"),
        ({"time": 0.0}, "time"),
        ({"time": -1.0}, "time"),
        ({"time": float("nan")}, "time"),
        ({"time": 1.005}, "time"),
        ({"method": "lyap"}, "method"),
        ({"integrator": "leapfrog"}, "integrator"),
        ({"seed": -1}, "seed"),
        ({"dt": 0.0}, "dt"),
        ({"transient": -1.0}, "transient"),
        ({"delta0": 0.0}, "delta0"),
        ({"flow": "flow"}, "flow"),
    ],
)
def test_validation_errors(kwargs, name):
    base = dict(method="tangent", time=1.0, samples=2)
    with pytest.raises(ValueError, match=name):
        ly.lyapunov_estimate(**{**base, **kwargs})


def test_ftle_validation():
    with pytest.raises(ValueError, match="samples"):
        ly.ftle_samples(0)
    with pytest.raises(ValueError, match="horizons"):
        ly.ftle_samples(2, horizons=[6.0])
    with pytest.raises(ValueError, match="start"):
        ly.ftle_samples(2, start=5)


def test_linear_regime_small_separations_follow_the_tangent():
    # the default conventions.DELTA0 passes the criterion; the first default 1e-6 and 1e-3 do not
    res = S.linear_regime(delta0s=(cv.DELTA0, 1e-6, 1e-3), samples=60, seed=2)
    small = S.linear_regime_verdict(res)
    assert small["delta0"] == cv.DELTA0
    old = S.linear_regime_verdict(res, 1e-6)
    large = S.linear_regime_verdict(res, 1e-3)
    assert small["holds"] and small["rms_dev"] < 1e-3
    assert not old["holds"] and old["dev_quantile"] > 10 * small["dev_quantile"]
    assert not large["holds"] and large["rms_dev"] > 0.1
    assert large["max_sep"] > 1e4 * small["max_sep"]
    np.testing.assert_array_equal(S.linear_window(res), [cv.DELTA0])
    with pytest.raises(ValueError, match="delta0"):
        S.linear_regime_verdict(res, 1e-8)


def test_separation_histories_start_at_delta0_and_match_tangent_when_small():
    h = ly.separation_histories([cv.DELTA0, 1e-2], samples=5, time=2.0, seed=3)
    np.testing.assert_allclose(h["log_sep"][:, :, 0], np.log([[cv.DELTA0] * 5, [1e-2] * 5]))
    np.testing.assert_allclose(h["log_sep"][0] - np.log(cv.DELTA0), h["log_tangent"], atol=1e-3)
    assert np.abs(h["log_sep"][1, :, -1] - np.log(1e-2) - h["log_tangent"][:, -1]).max() > 1e-2
    assert h["t"][-1] == pytest.approx(2.0)


def test_tracer_paths_follow_the_kernel_tracer():
    from lagpair.model.flow import ou_series

    fp = FlowParams()
    amps = ou_series(np.random.default_rng(4), 120, fp.sigma, fp.decay, fp.noise)
    starts = np.array([[0.2, 0.7], [0.9, 0.1]])
    paths = ly.tracer_paths(amps, starts, fp)
    assert paths.shape == (121, 2, 2)
    np.testing.assert_array_equal(paths[0], starts)
    for j, (x0, y0) in enumerate(starts):
        state = np.array([x0, y0, 1.0, 0.0])
        ly.tangent_series(amps, ly.trajectory(fp, "heun", len(amps) - 1), state, 0, np.empty(0))
        np.testing.assert_allclose(paths[-1, j], state[:2], atol=1e-11)


def test_linear_regime_figure_marks_the_default_the_rejected_separation_and_the_window():
    import matplotlib.pyplot as plt

    from lagpair.plots import flow as pf

    res = S.linear_regime(delta0s=(cv.DELTA0, 1e-6), samples=20, seed=2)
    window = S.linear_window(res)
    fig = pf.linear_regime_figure(res, rejected=1e-6, window=window)
    for ax in fig.axes:
        vertical = {float(line.get_xdata()[0]) for line in ax.lines
                    if len(line.get_xdata()) == 2 and line.get_xdata()[0] == line.get_xdata()[1]}
        assert {cv.DELTA0, 1e-6} <= vertical
        assert len(ax.patches) == 1  # the shaded window
    plt.close(fig)
