"""The rough flow: lagpair.extensions.rough (Eqs. rough-psi, rough-shells, rough-pair, fsle)."""
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lagpair import conventions as cv
from lagpair.extensions import rough as R
from lagpair.model.flow import FlowParams, velocity_gradient
from lagpair.model.integrators import HEUN, MAX_STAGES, mid_amplitudes, pair_step
from lagpair.model.sampling import BLOCK, draw_realization, draw_start


def _amplitudes(params, seed):
    rng = np.random.default_rng(seed)
    return params.sigma[..., None] * rng.standard_normal(params.sigma.shape + (2,))


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_shells=st.integers(1, 16),
       x=st.floats(-3.0, 3.0), y=st.floats(-3.0, 3.0))
def test_divergence_is_zero_and_kernel_equals_reference(seed, n_shells, x, y):
    """G_00 + G_11 = 0 to round-off, and the kernel equals the NumPy reference to round-off."""
    params = R.RoughParams(n_shells=n_shells)
    A, k = _amplitudes(params, seed), params.k
    out = np.array(R.rough_velocity_gradient(A, k, x, y))
    u, G = R.rough_velocity_gradient_reference(A, np.array([x, y]), k)
    kA = np.abs(A).sum(-1)
    k1 = np.sqrt((k**2).sum(-1))
    # bounds of |u| and |G| times (1 + |theta|): the rounding of the phase theta = k.x moves sin and cos by eps |theta|
    phase = 1.0 + k1 * math.hypot(x, y)
    u_scale, g_scale = (k1 * kA * phase).sum(), (k1**2 * kA * phase).sum()
    eps = 64 * np.finfo(float).eps
    assert abs(out[2] + out[5]) <= eps * g_scale
    assert abs(G[0, 0] + G[1, 1]) <= eps * g_scale
    np.testing.assert_allclose(out[:2], u, rtol=0, atol=eps * u_scale)
    np.testing.assert_allclose(out[2:], G.ravel(), rtol=0, atol=eps * g_scale)
    np.testing.assert_allclose(R.rough_velocity_reference(A, np.array([x, y]), k), u, rtol=0, atol=0)


def test_ou_kernel_equals_reference_bit_for_bit():
    params = R.RoughParams(n_shells=5)
    out = np.empty((31,) + params.sigma.shape + (2,))
    R.rough_ou_series(np.random.default_rng(4), params.sigma, params.decay, params.noise, out)
    ref = R.rough_ou_series_reference(np.random.default_rng(4), 30, params.sigma, params.decay, params.noise)
    assert np.array_equal(out, ref)


@pytest.mark.parametrize("frame", cv.ROUGH_FRAMES)
def test_pair_kernel_equals_reference(frame):
    """Same draws, same steps; the separations agree to round-off (the velocities are summed in another order)."""
    params = R.RoughParams(n_shells=3)
    kw = dict(frame=frame, delta0=0.01, n_steps=60, thresholds=np.array([0.0105, 0.011, 0.02, 0.5]),
              record_steps=np.array([0, 1, 7, 30, 60], dtype=np.int64))
    ref_exit, ref_r2, ref_steps = R.pair_kernel_reference(np.random.default_rng(9), params, **kw)
    L, k, sigma, decay, noise, dt = params.kernel_args()
    exits, r2 = np.empty(4, dtype=np.int64), np.empty(5)
    A0, A1 = np.empty(sigma.shape + (2,)), np.empty(sigma.shape + (2,))
    steps = R.pair_kernel(np.random.default_rng(9), L, k, sigma, decay, noise, dt, cv.ROUGH_FRAMES.index(frame),
                          kw["delta0"], kw["n_steps"], kw["thresholds"], kw["record_steps"], exits, r2, A0, A1)
    assert steps == ref_steps == 60
    assert np.array_equal(exits, ref_exit)
    assert exits[0] > 0 and exits[-1] == -1  # the test passes through thresholds and stops short of one
    np.testing.assert_allclose(r2, ref_r2, rtol=1e-9, atol=0)


def test_one_shell_is_the_smooth_flow():
    """One shell: the smooth flow's parameters, its random numbers bit for bit, its velocity to round-off."""
    params, flow = R.RoughParams(n_shells=1), FlowParams()
    assert params.dt == flow.dt and params.decay[0] == flow.decay and params.noise[0] == flow.noise
    assert np.array_equal(params.k[0], flow.k) and np.array_equal(params.sigma[0], flow.sigma)
    n = 40
    smooth = np.empty((n + 1, 4, 2))
    start = draw_realization(np.random.default_rng(3), flow.L, flow.sigma, flow.decay, flow.noise, smooth)
    rng = np.random.default_rng(3)
    rough = np.empty((n + 1, 1, 4, 2))
    assert draw_start(rng, flow.L) == start
    R.rough_ou_series(rng, params.sigma, params.decay, params.noise, rough)
    assert np.array_equal(rough[:, 0], smooth)
    for x, y in [(0.1, 0.2), (0.77, -0.4), (2.5, 1.3)]:
        np.testing.assert_allclose(R.rough_velocity_gradient(rough[5], params.k, x, y),
                                   velocity_gradient(smooth[5], flow.kappa, x, y), rtol=0, atol=1e-12)


def test_one_shell_pair_in_the_lab_frame_is_the_smooth_pair():
    """The one-shell pair in the lab frame is the smooth flow's Heun pair (model.integrators.pair_step), same flow."""
    params, flow = R.RoughParams(n_shells=1), FlowParams()
    n, delta0 = 200, 1e-3
    amps = np.empty((n + 1, 4, 2))
    x, y, theta = draw_realization(np.random.default_rng(11), flow.L, flow.sigma, flow.decay, flow.noise, amps)
    rx, ry = delta0 * np.cos(theta), delta0 * np.sin(theta)
    V, Am = np.empty((MAX_STAGES, 2, 2)), np.empty((4, 2))
    smooth_r2 = []
    for i in range(n):
        mid_amplitudes(amps[i], amps[i + 1], Am)
        x, y, rx, ry = pair_step(HEUN, amps[i], Am, amps[i + 1], flow.kappa, flow.dt, x, y, rx, ry, 0.0, 0.0,
                                 0.0, 0.0, V)
        smooth_r2.append(rx * rx + ry * ry)
    L, k, sigma, decay, noise, dt = params.kernel_args()
    record = np.arange(1, n + 1, dtype=np.int64)
    r2 = np.empty(n)
    A0, A1 = np.empty((1, 4, 2)), np.empty((1, 4, 2))
    R.pair_kernel(np.random.default_rng(11), L, k, sigma, decay, noise, dt, R.LAB_FRAME, delta0, n,
                  np.empty(0), record, np.empty(0, dtype=np.int64), r2, A0, A1)
    assert smooth_r2[-1] > 4 * delta0**2  # the pair has separated: the comparison sees the dynamics
    np.testing.assert_allclose(r2, smooth_r2, rtol=1e-9, atol=0)


@pytest.mark.parametrize("n_shells", [1, 4])
def test_each_shell_rms_and_correlation_time_within_3_stderr(n_shells):
    params = R.RoughParams(n_shells=n_shells)
    stats = R.shell_statistics(params, n_samples=1000, seed=1)
    assert np.all(np.abs(stats.rms - params.u_shell) < 3 * stats.rms_err)
    assert np.all(np.abs(stats.tau - params.tau_shell) < 3 * stats.tau_err)
    assert np.all(stats.rms_err < 0.05 * params.u_shell) and np.all(stats.tau_err < 0.1 * params.tau_shell)


def test_pairs_do_not_depend_on_the_split_into_blocks():
    params = R.RoughParams(n_shells=3)
    kw = dict(delta0=1e-3, t_max=40 * params.dt, thresholds=[2e-3, 4e-3], record_times=[params.dt, 20 * params.dt])
    whole = R.pair_samples(params, BLOCK + 7, 5, **kw)
    first = R.pair_samples(params, BLOCK, 5, **kw)
    rest = R.pair_samples(params, 7, 5, start=BLOCK, **kw)
    for name in ("exit_times", "r2", "steps"):
        assert np.array_equal(getattr(whole, name), np.concatenate([getattr(first, name), getattr(rest, name)]),
                              equal_nan=True)
    assert not np.array_equal(whole.r2[0], whole.r2[1])


def test_spectrum_slope_and_structure_function_on_a_short_range():
    """Six shells: the spectrum's slope is -5/3 within 3 stderr; S2 rises with r and flattens beyond 1/k_0."""
    params = R.RoughParams(n_shells=6)
    spectrum = R.energy_spectrum(params, n_samples=1000, seed=2)
    assert abs(spectrum.exponent + 5 / 3) < 3 * spectrum.exponent_err
    s2 = R.structure_function(params, r=[1e-3, 1e-2, 0.1, 1.0, 3.0], n_samples=2000, seed=2, fit_range=(1e-3, 0.1))
    assert np.all(np.diff(s2.y[:4]) > 0)
    # far beyond the largest scale the two points are independent: S2 -> 2 <|u|^2> = 4 sum u_n^2
    assert abs(s2.y[-1] - 4 * (params.u_shell**2).sum()) < 4 * s2.y_err[-1]


def test_episode_steps():
    params = R.RoughParams()
    assert R.episode_steps(R.RoughParams(n_shells=1), 0) == 550  # the smooth flow's episode
    assert R.episode_steps(params, 11) == 550
    assert R.episode_steps(params, 0) == round(550 * 2 ** (22 / 3))  # tau_0 / tau_11 = 2^(22/3)


@pytest.mark.parametrize("call, parameter, allowed", [
    (lambda: R.RoughParams(n_shells=0), "n_shells", r"\[1, 24\]"),
    (lambda: R.RoughParams(n_shells=25), "n_shells", r"\[1, 24\]"),
    (lambda: R.RoughParams(n_shells=2.5), "n_shells", "integer"),
    (lambda: R.RoughParams(u_rms=-1.0), "u_rms", "> 0"),
    (lambda: R.RoughParams(tau_f=math.nan), "tau_f", "finite"),
    (lambda: R.RoughParams(dt=0.0), "dt", "> 0"),
    (lambda: R.RoughParams(n_shells=3, dt=1.0), "dt", "correlation time"),
    (lambda: R.pair_samples(R.RoughParams(n_shells=2), 4, 0, delta0=0.0, t_max=1.0), "delta0", r"\(0"),
    (lambda: R.pair_samples(R.RoughParams(n_shells=2), 4, 0, delta0=0.1, t_max=1.0, frame="x"), "frame", "pair"),
    (lambda: R.pair_samples(R.RoughParams(n_shells=2), 4, 0, delta0=0.1, t_max=1.0, start=3), "start", "multiple"),
    (lambda: R.pair_samples(R.RoughParams(n_shells=2), 0, 0, delta0=0.1, t_max=1.0), "n_pairs", ">= 1"),
    (lambda: R.pair_samples(R.RoughParams(n_shells=2), 4, 0, delta0=0.1, t_max=1.0, thresholds=[0.3, 0.2]),
     "thresholds", "increasing"),
    (lambda: R.pair_samples(R.RoughParams(n_shells=2), 4, 0, delta0=0.1, t_max=0.1, record_times=[1e-5]),
     "record_times", "multiples of dt"),
    (lambda: R.fsle(R.RoughParams(n_shells=2), 8, 0, rho=1.0), "rho", r"\(1"),
    (lambda: R.pair_samples(R.RoughParams(n_shells=2), 4, 0, delta0=0.1, t_max=1.0, window=-1), "window",
     r"\[0, 24\]"),
    (lambda: R.shell_wave_vectors(-1), "n_shells", r"\[1, 24\]"),
    (lambda: R.episode_steps(R.RoughParams(n_shells=2), 2), "shell", r"\[0, 1\]"),
])
def test_bad_input_names_the_parameter_and_its_range(call, parameter, allowed):
    with pytest.raises(ValueError, match=parameter) as error:
        call()
    assert str(error.value).startswith(parameter)
    assert re.search(allowed, str(error.value))


@pytest.mark.slow
def test_twelve_shell_laws():
    """12 shells, the frame of the pair: S2's exponent and the FSLE's slope within 0.1 of Kolmogorov's
    (over the central 1.5 decades), and the window's FSLE within the errors of the full flow's."""
    params = R.RoughParams()
    s2 = R.structure_function(params, n_samples=4000, seed=0)
    assert abs(s2.exponent - 2 / 3) < 0.1 and np.log10(s2.x_max / s2.x_min) >= 1.5 - 1e-9
    fs = R.fsle(params, n_pairs=200, seed=0)
    assert abs(fs.inertial.exponent + 2 / 3) < 0.1 + 2 * fs.inertial.exponent_err
    assert fs.unreached == 0 and fs.lyapunov > 10 * fs.lam[-1]  # the exponential regime is far faster
    # the window of shells around the separation keeps both laws within their errors
    window = R.fsle(params, n_pairs=200, seed=0, window=cv.ROUGH_WINDOW)
    assert abs(window.inertial.exponent - fs.inertial.exponent) < 3 * math.hypot(window.inertial.exponent_err,
                                                                                 fs.inertial.exponent_err)
    assert abs(window.lyapunov - fs.lyapunov) < 3 * math.hypot(window.lyapunov_err, fs.lyapunov_err)


@pytest.mark.parametrize("frame", cv.ROUGH_FRAMES)
@pytest.mark.parametrize("below", [0, 2])
def test_window_kernel_equals_reference(frame, below):
    params = R.RoughParams(n_shells=5)
    kw = dict(delta0=0.002, t_end=150 * params.dt, thresholds=np.array([0.003, 0.01, 0.5]),
              record_times=np.array([0.0, 3 * params.dt, 0.37 * 150 * params.dt, 150 * params.dt]))
    ref_exit, ref_r2, ref_steps = R.window_pair_kernel_reference(np.random.default_rng(3), params, below, frame, **kw)
    L, k, sigma, _, _, dt = params.kernel_args()
    tau = params.tau_shell
    exits, r2 = np.empty(3), np.empty(4)
    A0, A1, last = np.empty(sigma.shape + (2,)), np.empty(sigma.shape + (2,)), np.empty(5)
    steps = R.window_pair_kernel(np.random.default_rng(3), L, params.k0, k, sigma, tau, dt * tau / tau[-1], below,
                                 cv.ROUGH_FRAMES.index(frame), kw["delta0"], kw["t_end"], kw["thresholds"],
                                 kw["record_times"], exits, r2, A0, A1, last)
    assert steps == ref_steps
    np.testing.assert_array_equal(exits, ref_exit)  # the same steps: the same first-passage times
    assert np.isfinite(exits[0]) and np.isnan(exits[-1])
    np.testing.assert_allclose(r2, ref_r2, rtol=1e-9, atol=0)


def test_a_window_of_every_shell_is_the_full_flow():
    """Every shell in the window: the full kernel's pairs (same draws, same steps) to round-off."""
    params = R.RoughParams(n_shells=5)
    kw = dict(delta0=1e-3, t_max=300 * params.dt, thresholds=[2e-3, 4e-3, 1e-2],
              record_times=params.dt * np.array([1, 10, 100, 300]))
    full = R.pair_samples(params, 12, 1, **kw)
    window = R.pair_samples(params, 12, 1, window=params.n_shells, **kw)
    assert np.array_equal(full.steps, window.steps)
    np.testing.assert_allclose(window.exit_times, full.exit_times, rtol=0, atol=1e-12)
    np.testing.assert_allclose(window.r2, full.r2, rtol=1e-9, atol=0)
    narrow = R.pair_samples(params, 12, 1, window=0, **kw)
    # coarser steps once a pair outgrows the finest shells, never finer ones
    assert np.all(narrow.steps <= full.steps) and np.any(narrow.steps < full.steps)


def test_pair_shell():
    k0 = cv.rough_k0()
    assert [R.pair_shell(k0, 12, r / k0) for r in (10.0, 1.0, 0.5, 0.3, 2.0**-11, 1e-9)] == [0, 0, 1, 2, 11, 11]
