"""The 16 states: sigma_par, sigma_perp (Eqs. long_vel, perp_vel) cut at (-c, 0, c)."""
import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.model import states as S
from lagpair.model.flow import FlowParams, velocity_gradient, velocity_gradient_reference


def _random_flow(seed):
    rng = np.random.default_rng(seed)
    fp = FlowParams()
    A = fp.sigma[:, None] * rng.standard_normal((4, 2))
    return fp, A, rng


def test_thresholds_and_levels_at_boundaries():
    c = 2.8
    np.testing.assert_array_equal(cv.state_thresholds(c), [-c, 0.0, c])
    # each cut belongs to the level above it, in the kernel and in the NumPy reference
    for sigma, lev in [(-c - 1e-12, 0), (-c, 1), (-1e-300, 1), (0.0, 2), (c - 1e-12, 2), (c, 3), (np.inf, 3),
                       (-np.inf, 0)]:
        assert S.level(sigma, c) == lev, sigma
        assert S.state_of_sigmas(sigma, 0.5, c) == 4 * lev + 2


def test_state_index_equals_numpy_reference():
    rng = np.random.default_rng(0)
    for c in (0.5, 2.8, 4.0):
        sp = rng.normal(scale=4.0, size=5000)
        sq = rng.normal(scale=4.0, size=5000)
        # put some values exactly on the cuts
        sp[:30] = np.repeat([-c, 0.0, c], 10)
        sq[30:60] = np.repeat([-c, 0.0, c], 10)
        ref = S.state_of_sigmas(sp, sq, c)
        ker = np.array([S.state_index(a, b, c) for a, b in zip(sp, sq)])
        np.testing.assert_array_equal(ker, ref)
        assert set(ref) == set(range(16))


def test_state_index_layout_and_labels():
    # state = 4 * level_par + level_perp
    c = 1.0
    for lp, x in enumerate((-2.0, -0.5, 0.5, 2.0)):
        for lq, y in enumerate((-2.0, -0.5, 0.5, 2.0)):
            assert S.state_index(x, y, c) == 4 * lp + lq
            assert S.state_label(4 * lp + lq, short=True) == f"({lp},{lq})"
    assert S.state_label(0) == "strong contraction, strong CW"
    assert S.state_label(15) == "strong expansion, strong ACW"
    for bad in (-1, 16):
        with pytest.raises(ValueError, match="state"):
            S.state_label(bad)


@pytest.mark.parametrize("bad", [0.0, -2.8, np.nan])
def test_bad_c(bad):
    with pytest.raises(ValueError, match="c: must"):
        cv.state_thresholds(bad)
    with pytest.raises(ValueError, match="c: must"):
        S.check_c(bad)


@pytest.mark.parametrize("seed", range(5))
def test_sigmas_equal_numpy_formula(seed):
    fp, A, rng = _random_flow(seed)
    x = rng.uniform(0, 1, size=2)
    phi = rng.uniform(0, 2 * np.pi)
    n = np.array([np.cos(phi), np.sin(phi)])
    perp = np.array([-n[1], n[0]])
    _, G = velocity_gradient_reference(A, x, fp.k)
    ux, uy, g00, g01, g10, g11 = velocity_gradient(A, fp.kappa, x[0], x[1])
    np.testing.assert_allclose([g00, g01, g10, g11], G.ravel(), rtol=1e-12, atol=1e-12)
    sp, sq = S.sigmas(g00, g01, g10, g11, n[0], n[1])
    np.testing.assert_allclose([sp, sq], [n @ G @ n, perp @ G @ n], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_sigmas_are_the_small_separation_limit_of_the_velocity_difference(seed):
    # Eqs. (long_vel), (perp_vel) with u(X_2) - u(X_1) measured at separation eps: error O(eps)
    fp, A, rng = _random_flow(seed)
    x1 = rng.uniform(0, 1, size=2)
    phi = rng.uniform(0, 2 * np.pi)
    n = np.array([np.cos(phi), np.sin(phi)])
    perp = np.array([-n[1], n[0]])
    _, G = velocity_gradient_reference(A, x1, fp.k)
    lin = np.array(S.sigmas(*G.ravel(), *n))
    errors = []
    for eps in (1e-3, 1e-4, 1e-5):
        u1, _ = velocity_gradient_reference(A, x1, fp.k)
        u2, _ = velocity_gradient_reference(A, x1 + eps * n, fp.k)
        du = (u2 - u1) / eps
        errors.append(np.abs(np.array([du @ n, du @ perp]) - lin).max())
    # the error is first order in eps (the second derivative of u is O(|k|^3 |A|) ~ 10^2)
    assert errors[-1] < 1e-2
    assert errors[0] / max(errors[2], 1e-14) > 30


def test_sigma_perp_sign_is_the_rotation_of_the_separation():
    # solid-body anticlockwise rotation u = omega (-y, x): sigma_perp = omega > 0 (ACW), sigma_par = 0
    omega = 1.7
    G = np.array([[0.0, -omega], [omega, 0.0]])
    for phi in np.linspace(0, 2 * np.pi, 7):
        sp, sq = S.sigmas(*G.ravel(), np.cos(phi), np.sin(phi))
        assert abs(sp) < 1e-12 and abs(sq - omega) < 1e-12
    # pure strain along x: expansion along x, contraction along y
    G = np.diag([2.0, -2.0])
    assert S.sigmas(*G.ravel(), 1.0, 0.0) == (2.0, 0.0)
    assert S.sigmas(*G.ravel(), 0.0, 1.0)[0] == -2.0
