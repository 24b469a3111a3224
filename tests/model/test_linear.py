"""The tangent model of lagpair.model.linear: its maps, its observation models, its exact rescaling."""
import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.model.integrators import MAX_STAGES, mid_amplitudes, scheme_index, tangent_step
from lagpair.model.linear import (OBSERVERS, advance, allocate_realizations, decision, log_length, observe_as,
                                  observe_model, realize, rescale)
from lagpair.model.params import ControlParams
from lagpair.model.sampling import block_generator


def _tracer(model, amps, x, y, n_steps):
    U, G, Am = np.empty((MAX_STAGES, 2, 1)), np.empty((MAX_STAGES, 4, 1)), np.empty((4, 2))
    for n in range(n_steps):
        mid_amplitudes(amps[n], amps[n + 1], Am)
        x, y, _, _ = tangent_step(model.scheme, amps[n], Am, amps[n + 1], model.kappa, model.dt, x, y, U, G)
    return np.array([x, y])


@pytest.mark.parametrize("integrator", ["heun", "rk4"])
def test_interval_map_is_the_derivative_of_the_tracer_flow(integrator):
    # Phi_0 R = d X(t_1) / d X(0) R: a central difference of two nearby tracers on the same flow
    p = ControlParams(integrator=integrator)
    model = p.model()
    assert model.scheme == scheme_index(integrator)
    re = allocate_realizations(model, lanes=1)
    realize(block_generator(11, "validation", 0), model, re, 1)
    Phi = re.Phi[0, 0].reshape(2, 2)
    x0, y0, h = re.x0[0], re.y0[0], 1e-6
    for d in (np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.6, -0.8])):
        plus = _tracer(model, re.amps[0], x0 + h * d[0], y0 + h * d[1], int(p.steps[0]))
        minus = _tracer(model, re.amps[0], x0 - h * d[0], y0 - h * d[1], int(p.steps[0]))
        # central difference: error h^2 |X'''| ~ 1e-12 times the growth, round-off eps / h ~ 1e-10
        np.testing.assert_allclose((plus - minus) / (2 * h), Phi @ d, atol=1e-7 * np.abs(Phi).max())


def test_decision_is_advance_and_observe():
    p = ControlParams()
    model = p.model()
    re = allocate_realizations(model, lanes=1)
    realize(block_generator(2, "validation", 0), model, re, 1)
    G, Phi, Psi = re.G[0], re.Phi[0], re.Psi[0]
    rx, ry = np.cos(re.theta[0]), np.sin(re.theta[0])
    for a in (0, 2, 7, 14):
        s, nx, ny, growth = decision(model, G, Phi, Psi, 0, rx, ry, a)
        assert (nx, ny) == advance(model, Phi, Psi, 0, rx, ry, a)
        assert growth == pytest.approx(np.log(np.hypot(nx, ny) / np.hypot(rx, ry)), rel=1e-13)
        assert s == observe_model(model, G, 1, nx, ny, a, rx, ry)
    # the passive action leaves R to the flow: R' = Phi R
    np.testing.assert_allclose(advance(model, Phi, Psi, 0, rx, ry, 0), Phi[0].reshape(2, 2) @ [rx, ry], rtol=1e-14)


@pytest.mark.parametrize("observation", cv.OBSERVATIONS)
def test_observation_chosen_at_compile_time_is_the_run_time_one(observation):
    model = ControlParams(observation=observation).model()
    rng = np.random.default_rng(4)
    G = rng.normal(0, 5, (3, 4))
    for _ in range(20):
        rx, ry, prx, pry = rng.normal(size=4)
        a = int(rng.integers(15))
        s = observe_model(model, G, 1, rx, ry, a, prx, pry)
        assert s == OBSERVERS[model.observation](model, G, 1, rx, ry, a, prx, pry)
        assert s == observe_as(model.observation, model, G, 1, rx, ry, a, prx, pry)
        assert 0 <= s < model.n_states


def test_rescale_is_exact_and_log_length_undoes_it():
    for r in (2.0**300, 2.0**-300, 3.0):
        x, y, k = rescale(r, 0.5 * r)
        assert log_length(x, y, k) == pytest.approx(np.log(np.hypot(r, 0.5 * r)), rel=1e-15)
        if k:
            assert x * 2.0 ** (200 * k) == r  # a power of two: no bit lost
