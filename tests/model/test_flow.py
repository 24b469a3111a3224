"""The random flow of Eqs. (streamfunction) and (Amplitudes): lagpair.model.flow.

Statistical checks use tolerances of 4 standard errors of the estimate.
"""
import numpy as np
import pytest

from lagpair.model.flow import (
    FlowParams,
    amplitude_std,
    ou_series,
    ou_series_reference,
    streamfunction_grid,
    velocity,
    velocity_gradient,
    velocity_gradient_reference,
    velocity_grid,
    vorticity_grid,
    wave_vectors,
)


def _random_amplitudes(rng, params, n=None):
    shape = (4, 2) if n is None else (n, 4, 2)
    return params.sigma[:, None] * rng.standard_normal(shape)


def _psi(A, x, k):
    """psi = sum_k Re[A e^{i k.x}] (our reading of Eq. streamfunction), written independently of lagpair."""
    theta = np.asarray(x) @ k.T
    return (A[:, 0] * np.cos(theta) - A[:, 1] * np.sin(theta)).sum(-1)


PARAMS = [FlowParams(), FlowParams(L=2.5, tau_f=0.5, u_rms=1.7, dt=0.02)]


def test_wave_vectors_are_the_four_of_the_paper():
    k = wave_vectors(2.0)
    expected = np.array([[1, 0], [1, 1], [-1, 1], [0, 1]]) * np.pi
    np.testing.assert_allclose(k, expected)
    np.testing.assert_allclose(amplitude_std(2.0, 3.0), 3.0 / (np.sqrt(2) * np.linalg.norm(expected, axis=1)))


@pytest.mark.parametrize("params", PARAMS)
def test_incompressible_to_round_off(params):
    rng = np.random.default_rng(1)
    A = _random_amplitudes(rng, params)
    x = rng.uniform(-3 * params.L, 3 * params.L, (500, 2))
    u, G = velocity_gradient_reference(A, x, params.k)
    scale = np.abs(G).max()
    assert np.abs(G[:, 0, 0] + G[:, 1, 1]).max() < 1e-13 * scale
    for xy in x[:50]:
        _, _, g00, _, _, g11 = velocity_gradient(A, params.kappa, *xy)
        assert abs(g00 + g11) < 1e-13 * scale


@pytest.mark.parametrize("params", PARAMS)
def test_divergence_by_finite_differences_vanishes(params):
    rng = np.random.default_rng(2)
    A = _random_amplitudes(rng, params)
    h = 1e-5 * params.L
    for xy in rng.uniform(0, params.L, (20, 2)):
        dux = (np.array(velocity(A, params.kappa, xy[0] + h, xy[1])) - velocity(A, params.kappa, xy[0] - h, xy[1]))[0] / (2 * h)
        duy = (np.array(velocity(A, params.kappa, xy[0], xy[1] + h)) - velocity(A, params.kappa, xy[0], xy[1] - h))[1] / (2 * h)
        assert abs(dux + duy) < 1e-6 * np.abs(A).max() * np.abs(params.k).max() ** 2


@pytest.mark.parametrize("params", PARAMS)
def test_periodic_in_both_directions(params):
    rng = np.random.default_rng(3)
    A = _random_amplitudes(rng, params)
    x = rng.uniform(0, params.L, (200, 2))
    u0, G0 = velocity_gradient_reference(A, x, params.k)
    for shift in ([params.L, 0.0], [0.0, params.L], [-2 * params.L, 3 * params.L]):
        u1, G1 = velocity_gradient_reference(A, x + np.array(shift), params.k)
        np.testing.assert_allclose(u1, u0, atol=1e-12 * np.abs(u0).max())
        np.testing.assert_allclose(G1, G0, atol=1e-12 * np.abs(G0).max())


@pytest.mark.parametrize("params", PARAMS)
def test_kernel_equals_reference(params):
    rng = np.random.default_rng(4)
    for _ in range(20):
        A = _random_amplitudes(rng, params)
        xy = rng.uniform(-2 * params.L, 2 * params.L, 2)
        u, G = velocity_gradient_reference(A, xy, params.k)
        got = velocity_gradient(A, params.kappa, xy[0], xy[1])
        np.testing.assert_allclose(got[:2], u, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(np.array(got[2:]).reshape(2, 2), G, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(velocity(A, params.kappa, xy[0], xy[1]), u, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("params", PARAMS)
def test_velocity_is_the_rotated_gradient_of_psi(params):
    """u = (d_y psi, -d_x psi) (Sec. 2.4), by central differences of an independent psi."""
    rng = np.random.default_rng(5)
    A = _random_amplitudes(rng, params)
    h = 1e-5 * params.L
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    for xy in rng.uniform(0, params.L, (20, 2)):
        u, _ = velocity_gradient_reference(A, xy, params.k)
        dpsi_dx = (_psi(A, xy + ex, params.k) - _psi(A, xy - ex, params.k)) / (2 * h)
        dpsi_dy = (_psi(A, xy + ey, params.k) - _psi(A, xy - ey, params.k)) / (2 * h)
        np.testing.assert_allclose(u, [dpsi_dy, -dpsi_dx], rtol=1e-6, atol=1e-8 * np.abs(u).max())


@pytest.mark.parametrize("params", PARAMS)
def test_gradient_equals_finite_differences_of_velocity(params):
    rng = np.random.default_rng(6)
    A = _random_amplitudes(rng, params)
    h = 1e-6 * params.L
    for xy in rng.uniform(0, params.L, (20, 2)):
        _, G = velocity_gradient_reference(A, xy, params.k)
        fd = np.empty((2, 2))
        for j, e in enumerate(np.eye(2) * h):
            fd[:, j] = (velocity_gradient_reference(A, xy + e, params.k)[0]
                        - velocity_gradient_reference(A, xy - e, params.k)[0]) / (2 * h)
        np.testing.assert_allclose(G, fd, atol=1e-6 * np.abs(G).max())


def test_grid_fields_agree_with_point_formulas():
    params = PARAMS[1]
    A = _random_amplitudes(np.random.default_rng(7), params)
    X, Y, psi = streamfunction_grid(A, params, n=16)
    pts = np.stack([X, Y], -1)
    np.testing.assert_allclose(psi, _psi(A, pts, params.k), atol=1e-13)
    _, _, omega = vorticity_grid(A, params, n=16)
    # omega = -laplacian psi = sum |k|^2 psi_k
    theta = pts @ params.k.T
    k2 = (params.k**2).sum(1)
    np.testing.assert_allclose(omega, (k2 * (A[:, 0] * np.cos(theta) - A[:, 1] * np.sin(theta))).sum(-1), atol=1e-11)
    _, _, ux, uy = velocity_grid(A, params, n=16)
    u, _ = velocity_gradient_reference(A, pts, params.k)
    np.testing.assert_allclose(np.stack([ux, uy], -1), u)


@pytest.mark.parametrize("params", PARAMS)
def test_ou_kernel_equals_reference(params):
    a = ou_series(np.random.default_rng(8), 300, params.sigma, params.decay, params.noise)
    b = ou_series_reference(np.random.default_rng(8), 300, params.sigma, params.decay, params.noise)
    np.testing.assert_allclose(a, b, rtol=1e-15, atol=0)


def _ou_ensemble(params, n_real, n_steps, seed):
    rng = np.random.default_rng(seed)
    out = np.empty((n_real, n_steps + 1, 4, 2))
    for i in range(n_real):
        out[i] = ou_series(rng, n_steps, params.sigma, params.decay, params.noise)
    return out


@pytest.mark.parametrize("params", PARAMS)
def test_ou_stationary_variance_and_autocorrelation(params):
    """Var A_beta = sigma^2(k) at every step and <A(0) A(t)> = sigma^2 exp(-t / tau_f) (Eq. Amplitudes)."""
    n_steps = int(round(2.0 * params.tau_f / params.dt))
    ens = _ou_ensemble(params, 4000, n_steps, seed=9)
    z = ens / params.sigma[None, None, :, None]  # unit-variance amplitudes
    n = z.shape[0]
    for step in (0, n_steps // 2, n_steps):
        var = (z[:, step] ** 2).mean(0)
        se = (z[:, step] ** 2).std(0, ddof=1) / np.sqrt(n)
        assert np.all(np.abs(var - 1.0) < 4 * se), (step, var)
    for step in (n_steps // 4, n_steps // 2, n_steps):
        prod = z[:, 0] * z[:, step]
        corr, se = prod.mean(0), prod.std(0, ddof=1) / np.sqrt(n)
        expected = np.exp(-step * params.dt / params.tau_f)
        assert np.all(np.abs(corr - expected) < 4 * se), (step, corr, expected)


@pytest.mark.parametrize("params", PARAMS)
def test_velocity_rms_is_u_rms_per_component(params):
    """Our normalization: each velocity component has variance u_rms^2 at every point; <u_x u_y> = 0;
    the vorticity has variance 3 (2 pi / L)^2 u_rms^2."""
    rng = np.random.default_rng(10)
    A = _random_amplitudes(rng, params, n=20000)
    for xy in rng.uniform(0, params.L, (3, 2)):
        u = np.array([velocity(a, params.kappa, xy[0], xy[1]) for a in A])
        n = len(u)
        for comp in (0, 1):
            sq = u[:, comp] ** 2
            assert abs(sq.mean() - params.u_rms**2) < 4 * sq.std(ddof=1) / np.sqrt(n)
        cross = u[:, 0] * u[:, 1]
        assert abs(cross.mean()) < 4 * cross.std(ddof=1) / np.sqrt(n)
        G = np.array([velocity_gradient(a, params.kappa, xy[0], xy[1])[2:] for a in A])
        om2 = (G[:, 2] - G[:, 1]) ** 2
        expected = 3 * (2 * np.pi / params.L) ** 2 * params.u_rms**2
        assert abs(om2.mean() - expected) < 4 * om2.std(ddof=1) / np.sqrt(n)


def test_eulerian_time_correlation_of_velocity():
    """u at a fixed point is linear in A, so its time correlation is exp(-t / tau_f) too."""
    params = FlowParams(tau_f=0.7, dt=0.05)
    ens = _ou_ensemble(params, 3000, 14, seed=11)
    ux0 = np.array([velocity(a, params.kappa, 0.3, 0.1)[0] for a in ens[:, 0]])
    ux1 = np.array([velocity(a, params.kappa, 0.3, 0.1)[0] for a in ens[:, 14]])
    prod = ux0 * ux1 / params.u_rms**2
    assert abs(prod.mean() - np.exp(-0.7 / 0.7)) < 4 * prod.std(ddof=1) / np.sqrt(len(prod))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"tau_f": -1.0}, "tau_f"),
        ({"tau_f": 0.0}, "tau_f"),
        ({"u_rms": 0.0}, "u_rms"),
        ({"u_rms": -2.0}, "u_rms"),
        ({"L": float("nan")}, "L"),
        ({"L": float("inf")}, "L"),
        ({"u_rms": float("-inf")}, "u_rms"),
        ({"dt": 0.0}, "dt"),
        ({"tau_f": "1"}, "tau_f"),
    ],
)
def test_flow_params_validation(kwargs, name):
    with pytest.raises(ValueError, match=name):
        FlowParams(**kwargs)


def test_flow_params_ou_factors():
    p = FlowParams(tau_f=0.5, dt=0.02)
    assert p.decay == pytest.approx(np.exp(-0.04))
    assert p.noise == pytest.approx(np.sqrt(1 - np.exp(-0.08)))


def test_animation_player_needs_no_network():
    """The animation of chapter 1 plays in the static HTML page offline: no CDN stylesheet, no icon font."""
    import numpy as np

    from lagpair.model.flow import FlowParams, ou_series
    from lagpair.plots import flow as pf

    params = FlowParams()
    amps = ou_series(np.random.default_rng(0), 40, params.sigma, params.decay, params.noise)
    anim = pf.flow_animation(amps, params, frames=3, time=0.3, n=8)
    html = pf.animation_html(anim)
    assert "font-awesome" not in html and "https://" not in html and 'class="fa ' not in html
    assert html.count("<button") >= 9 and "data:image/jpeg;base64" in html
