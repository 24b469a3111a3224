"""The tangent model of lagpair.model.linear: its maps against the plain-NumPy references, the derivative of the
tracer flow, its decisions, its exact rescaling."""
import numpy as np
import pytest

from lagpair.conventions import FIRST_PREV_ACTION
from lagpair.control.policies import all_heuristics
from lagpair.model.actions import RELATIVE, SWIMMERS
from lagpair.model.integrators import MAX_STAGES, mid_amplitudes, scheme_index, tangent_step
from lagpair.model.linear import (advance, allocate_realizations, decision, episode_reference, flow_maps,
                                  interval_maps_reference, log_length, observe, observe_paper, realize,
                                  rescale)
from lagpair.model.params import ControlParams
from lagpair.model.rewards import separation_reward
from lagpair.model.sampling import block_generator


def _realized(p, seed):
    model = p.model()
    re = allocate_realizations(model, lanes=1)
    realize(block_generator(seed, "validation", 0), model, re, 1)
    return model, re


def _tracer(model, amps, x, y, n_steps):
    U, G, Am = np.empty((MAX_STAGES, 2, 1)), np.empty((MAX_STAGES, 4, 1)), np.empty((4, 2))
    for n in range(n_steps):
        mid_amplitudes(amps[n], amps[n + 1], Am)
        x, y, _, _ = tangent_step(model.scheme, amps[n], Am, amps[n + 1], model.kappa, model.dt, x, y, U, G)
    return np.array([x, y])


@pytest.mark.parametrize("tau", [0.3, 1.0])
def test_flow_maps_equal_the_numpy_reference(tau):
    # Heun's maps of flow_maps and of interval_maps_reference on the same realization: the kernel's sines are
    # its own (mathfn), the reference's NumPy's, so they agree to round-off growing with the maps' size
    p = ControlParams(tau=tau)
    model, re = _realized(p, seed=7)
    G, Phi, Psi, theta = flow_maps(p, 1, seed=7, stream="validation")
    G_ref, Phi_ref, Psi_ref = interval_maps_reference(re.amps[0], p.flow.k, p.flow.dt, re.x0[0], re.y0[0], p.steps)
    assert theta[0] == re.theta[0]
    np.testing.assert_allclose(G[0], G_ref, rtol=1e-9, atol=1e-9 * np.abs(G_ref).max())
    np.testing.assert_allclose(Phi[0], Phi_ref, rtol=1e-9, atol=1e-9 * np.abs(Phi_ref).max())
    np.testing.assert_allclose(Psi[0], Psi_ref, rtol=1e-9, atol=1e-9 * np.abs(Psi_ref).max())
    # flow_maps are realize's maps, bit for bit
    np.testing.assert_array_equal(Phi[0].reshape(-1, 4), re.Phi[0])


@pytest.mark.parametrize("integrator", ["heun", "rk4"])
def test_interval_map_is_the_derivative_of_the_tracer_flow(integrator):
    # Phi_0 R = d X(t_1) / d X(0) R: a central difference of two nearby tracers on the same flow
    p = ControlParams(integrator=integrator)
    model, re = _realized(p, seed=11)
    assert model.scheme == scheme_index(integrator)
    Phi = re.Phi[0, 0].reshape(2, 2)
    x0, y0, h = re.x0[0], re.y0[0], 1e-6
    for d in (np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.6, -0.8])):
        plus = _tracer(model, re.amps[0], x0 + h * d[0], y0 + h * d[1], int(p.steps[0]))
        minus = _tracer(model, re.amps[0], x0 - h * d[0], y0 - h * d[1], int(p.steps[0]))
        # central difference: error h^2 |X'''| ~ 1e-12 times the growth, round-off eps / h ~ 1e-10
        np.testing.assert_allclose((plus - minus) / (2 * h), Phi @ d, atol=1e-7 * np.abs(Phi).max())


def test_decision_is_advance_and_observe():
    p = ControlParams()
    model, re = _realized(p, seed=2)
    G, Phi, Psi = re.G[0], re.Phi[0], re.Psi[0]
    rx, ry = np.cos(re.theta[0]), np.sin(re.theta[0])
    # the paper's state in the observers' form reads neither the previous action nor the previous R
    assert observe_paper(model, G, 0, rx, ry, FIRST_PREV_ACTION, rx, ry) == observe(G, 0, rx, ry, p.c)
    assert observe_paper(model, G, 0, rx, ry, 7, -ry, rx) == observe(G, 0, rx, ry, p.c)
    for a in (0, 2, 7, 14):
        s, nx, ny, growth = decision(model, G, Phi, Psi, 0, rx, ry, a)
        assert (nx, ny) == advance(model, Phi, Psi, 0, rx, ry, a)
        assert growth == pytest.approx(np.log(np.hypot(nx, ny) / np.hypot(rx, ry)), rel=1e-13)
        assert s == observe_paper(model, G, 1, nx, ny, a, rx, ry) == observe(G, 1, nx, ny, p.c)
    # the passive action leaves R to the flow: R' = Phi R
    np.testing.assert_allclose(advance(model, Phi, Psi, 0, rx, ry, 0), Phi[0].reshape(2, 2) @ [rx, ry], rtol=1e-14)
    # advance is linear in R: twice R moves twice as far
    np.testing.assert_allclose(advance(model, Phi, Psi, 0, 2 * rx, 2 * ry, 7),
                               2 * np.array(advance(model, Phi, Psi, 0, rx, ry, 7)), rtol=1e-14)


def test_a_chain_of_decisions_is_the_reference_episode():
    # Eqs. (rlambda), (rE) summed decision by decision on the maps, for every tenth heuristic policy
    p = ControlParams()
    model, re = _realized(p, seed=4)
    G, Phi, Psi = re.G[0], re.Phi[0], re.Psi[0]
    for policy in all_heuristics()[::10]:
        rx, ry = np.cos(re.theta[0]), np.sin(re.theta[0])
        s = observe(G, 0, rx, ry, p.c)
        R_lambda = R_E = 0.0
        for j in range(p.n_decisions):
            a = policy[s]
            s, rx, ry, growth = decision(model, G, Phi, Psi, j, rx, ry, a)
            R_lambda += separation_reward(growth, p.T_max)
            R_E += model.energy[j, a]
        want = episode_reference(G.reshape(-1, 2, 2), Phi.reshape(-1, 2, 2), Psi.reshape(-1, 2, 2), re.theta[0],
                                 policy, RELATIVE, SWIMMERS, p.steps, p.flow.dt, p.f, p.c, p.lam_norm, p.T_max)
        assert R_lambda == pytest.approx(want[0], rel=1e-10, abs=1e-12)
        assert R_E == pytest.approx(want[1], rel=1e-12, abs=1e-14)


def test_rescale_is_exact_and_log_length_undoes_it():
    for r in (2.0**300, 2.0**-300, 3.0, 2.0**250 * 3.0):
        x, y, k = rescale(r, 0.5 * r)
        assert log_length(x, y, k) == pytest.approx(np.log(np.hypot(r, 0.5 * r)), rel=1e-15)
        assert k == (1 if r > 2.0**200 else -1 if r < 2.0**-200 else 0)
        assert x * 2.0 ** (200 * k) == r  # a power of two: no bit lost
