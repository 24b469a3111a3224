"""lagpair.control.stats: mean and stderr, paired differences, streaming co-moments, line fits (against numpy/scipy)."""
import numpy as np
import pytest

from lagpair.control.stats import (CoMoments, CrossMoments, LineFit, fit_line, fit_line_flows, jackknife_stderr,
                           mean_stderr, paired_difference)


def test_mean_stderr_is_std_ddof1_over_sqrt_n():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((3, 5, 400))
    for axis in (0, 1, -1):
        m, se = mean_stderr(x, axis=axis)
        n = x.shape[axis]
        # the same expression: bit for bit
        assert np.array_equal(m, x.mean(axis=axis))
        assert np.array_equal(se, x.std(axis=axis, ddof=1) / np.sqrt(n))
    from scipy import stats as sps

    np.testing.assert_allclose(mean_stderr(x)[1], sps.sem(x, axis=-1), rtol=1e-12)
    m, se = mean_stderr(x[0, 0])
    assert np.ndim(m) == 0 and np.ndim(se) == 0


def test_mean_stderr_of_one_draw_is_nan_and_bad_input_raises():
    m, se = mean_stderr(np.array([2.5]))
    assert m == 2.5 and np.isnan(se)
    _, se = mean_stderr(np.ones((4, 1)))
    assert se.shape == (4,) and np.all(np.isnan(se))
    with pytest.raises(ValueError, match="at least one"):
        mean_stderr(np.empty(0))
    with pytest.raises(ValueError, match="axis"):
        mean_stderr(np.ones(3), axis=2)
    with pytest.raises(ValueError, match="scalar"):
        mean_stderr(3.0)


def test_paired_difference():
    rng = np.random.default_rng(1)
    common = rng.standard_normal(1000)
    x = common + 0.1 * rng.standard_normal(1000)
    y = common + 0.05
    d, se = paired_difference(x, y)
    assert d == pytest.approx(np.mean(x - y), rel=1e-14)
    assert se == pytest.approx(np.std(x - y, ddof=1) / np.sqrt(1000), rel=1e-14)
    assert se < 0.2 * mean_stderr(x)[1]  # pairing removes the common part
    with pytest.raises(ValueError, match="same shape"):
        paired_difference(x, y[:-1])


def _random_draws(seed, shape, n):
    rng = np.random.default_rng(seed)
    # correlated components with a large offset: a naive sum-of-squares would lose digits
    z = rng.standard_normal(shape + (n,))
    z[..., 1, :] = 0.7 * z[..., 0, :] + 0.3 * z[..., 1, :]
    return 50.0 + z


def test_comoments_against_numpy_cov():
    x = _random_draws(2, (4, 2), 500)
    mom = CoMoments.from_data(x)
    assert mom.n == 500 and mom.mean.shape == (4, 2) and mom.M2.shape == (4, 2, 2)
    for p in range(4):
        np.testing.assert_allclose(mom.covariance()[p], np.cov(x[p]), rtol=1e-12)
    m, se = mom.mean_stderr()
    m_ref, se_ref = mean_stderr(x)
    np.testing.assert_allclose(m, m_ref, rtol=1e-14)
    np.testing.assert_allclose(se, se_ref, rtol=1e-10)
    w = np.array([1.0, 0.3])
    m, se = mom.weighted(w)
    m_ref, se_ref = mean_stderr(np.einsum("a,pav->pv", w, x))
    np.testing.assert_allclose(m, m_ref, rtol=1e-13)
    np.testing.assert_allclose(se, se_ref, rtol=1e-9)


@pytest.mark.parametrize("sizes", [(500,), (256, 256, 88), (1, 7, 300, 2), (3, 3)])
def test_comoments_exact_combine_equals_one_pass(sizes):
    x = _random_draws(3, (5, 2), sum(sizes))
    whole = CoMoments.from_data(x)
    edges = np.cumsum((0,) + sizes)
    parts = [CoMoments.from_data(x[..., a:b]) for a, b in zip(edges[:-1], edges[1:])]
    total = parts[0]
    for part in parts[1:]:
        total = total.combine(part)
    assert total.n == whole.n
    np.testing.assert_allclose(total.mean, whole.mean, rtol=1e-12)
    # round-off of the pairwise update is at the level of the co-moments themselves
    np.testing.assert_allclose(total.M2, whole.M2, rtol=1e-12, atol=1e-12 * np.abs(whole.M2).max())


def test_comoments_of_one_draw_have_no_stderr():
    mom = CoMoments.from_data(np.ones((2, 1)))
    assert np.all(np.isnan(mom.mean_stderr()[1])) and np.isnan(mom.weighted([1.0, 1.0])[1])
    with pytest.raises(ValueError, match="shape"):
        CoMoments.from_data(np.ones(3))


def test_cross_moments_paired_differences_and_combine():
    x = _random_draws(4, (3, 2), 600)
    y = x[[0, 2]] + 0.01 * _random_draws(5, (2, 2), 600)  # strongly correlated with x
    whole = CrossMoments.from_data(x, y)
    assert whole.C.shape == (3, 2, 2, 2)
    for p in range(3):
        for q in range(2):
            full = np.cov(np.vstack([x[p], y[q]]))
            np.testing.assert_allclose(whole.C[p, q] / 599, full[:2, 2:], rtol=1e-11, atol=1e-13)
    w = np.array([[1.0, 0.0], [1.0, 0.4], [1.0, 1.2]])
    d, se = whole.difference(w)
    for p in range(3):
        for q in range(2):
            ref = paired_difference(w[p] @ x[p], w[p] @ y[q])
            assert d[p, q] == pytest.approx(ref[0], rel=1e-12, abs=1e-12)
            assert se[p, q] == pytest.approx(ref[1], rel=1e-6)
    parts = [CrossMoments.from_data(x[..., a:b], y[..., a:b]) for a, b in ((0, 256), (256, 512), (512, 600))]
    total = parts[0].combine(parts[1]).combine(parts[2])
    for name in ("C",):
        np.testing.assert_allclose(getattr(total, name), getattr(whole, name), rtol=1e-12,
                                   atol=1e-12 * np.abs(whole.C).max())
    np.testing.assert_allclose(total.y.M2, whole.y.M2, rtol=1e-12, atol=1e-12 * np.abs(whole.y.M2).max())
    with pytest.raises(ValueError, match="shapes"):
        CrossMoments.from_data(x, y[..., :10])


def test_jackknife_of_the_mean_is_the_stderr():
    # the delete-one jackknife of a mean is exactly the usual stderr
    x = np.random.default_rng(6).standard_normal(50)
    loo = (x.sum() - x) / (x.size - 1)
    assert jackknife_stderr(loo) == pytest.approx(mean_stderr(x)[1], rel=1e-12)
    with pytest.raises(ValueError, match="at least 2"):
        jackknife_stderr([1.0])


def test_line_fit_is_callable():
    fit = LineFit(2.0, 1.0, 0.1, 0.1, 0.0, 1, "wls")
    assert fit(3.0) == 7.0


def test_fit_line_recovers_a_known_line():
    rng = np.random.default_rng(3)
    x = np.linspace(-3, 0, 81)
    sigma = np.full_like(x, 0.01)
    fits = [fit_line(x, -1.4 - 0.5 * x + sigma * rng.standard_normal(x.size), sigma) for _ in range(200)]
    slopes = np.array([fi.slope for fi in fits])
    # the WLS error is the spread of the estimate over repetitions (within 20 % for 200 repetitions)
    assert slopes.std() == pytest.approx(fits[0].slope_err, rel=0.2)
    assert abs(slopes.mean() + 0.5) < 4 * fits[0].slope_err / np.sqrt(len(fits))
    assert fits[0].dof == 79
    # the closed form agrees with scipy's weighted fit and its unscaled covariance
    from scipy.optimize import curve_fit

    y = -1.4 - 0.5 * x + sigma * rng.standard_normal(x.size)
    ours = fit_line(x, y, sigma)
    popt, pcov = curve_fit(lambda t, a, b: a * t + b, x, y, sigma=sigma, absolute_sigma=True)
    np.testing.assert_allclose([ours.slope, ours.intercept], popt, rtol=1e-6)
    np.testing.assert_allclose([ours.slope_err, ours.intercept_err], np.sqrt(np.diag(pcov)), rtol=1e-6)
    with pytest.raises(ValueError, match="sigma"):
        fit_line(x, x, 0.0)
    with pytest.raises(ValueError, match="same length"):
        fit_line(x, x[:-1], 1.0)


def test_jackknife_sees_a_common_offset_that_wls_misses():
    # P points on an exact line, plus a per-flow offset common to every point: the slope is exact,
    # the intercept carries the offset's stderr, which WLS (points taken independent) underestimates
    rng = np.random.default_rng(4)
    P, V = 80, 2000
    x_flows = -rng.random((P, 1)) * 3 + 0.1 * rng.standard_normal((P, V))
    offset = 0.5 * rng.standard_normal(V)
    y_flows = -1.4 - 0.5 * x_flows + offset[None, :]
    jk = fit_line_flows(x_flows, y_flows, n_groups=40)
    assert jk.slope == pytest.approx(-0.5, abs=1e-9)
    expected = offset.std(ddof=1) / np.sqrt(V)
    assert jk.intercept_err == pytest.approx(expected, rel=0.35)
    assert abs(jk.intercept - (-1.4 + offset.mean())) < 1e-9
    wls = fit_line(x_flows.mean(axis=1), y_flows.mean(axis=1), y_flows.std(axis=1, ddof=1) / np.sqrt(V))
    assert wls.intercept_err < 0.5 * jk.intercept_err
