r"""One test per equation of the paper that the code implements: the kernel against its reference.

Each test is named after the equation's ``\label`` in the paper's LaTeX source (../shared/paper/*.tex) (eq:streamfunction ->
``test_eq_streamfunction``; the Appendix-A update has no label: ``test_appendixA_update``).  Where the
reference does the same arithmetic the comparison is bit for bit; otherwise the tolerance is stated with
its reason.  The kernels' own properties (incompressibility, OU statistics, learner details) are tested
in test_flow.py, test_models.py, test_learning.py and test_states.py.
"""
import numpy as np
import pytest

from lagpair.chaos import theory
from lagpair.model.actions import AGENT_DIRECTIONS, N_ACTIONS, RELATIVE, SWIMMERS
from lagpair.analyses.diagnostics import linear_trace
from lagpair.control.evaluation import evaluate
from lagpair.model.flow import (FlowParams, ou_advance, ou_series, ou_series_reference, ou_stationary, velocity,
                          velocity_gradient, velocity_gradient_reference)
from lagpair.control.learning import (exploration_rate, learn, learn_reference, learning_rate, schedule_table,
                              schedule_tables)
from lagpair.model.linear import (advance, allocate_realizations, decision, episode_reference, flow_maps,
                            interval_maps_reference, observe, realize)
from lagpair.chaos.lyapunov import _step_reference
from lagpair.model.pair import pair_episode, pair_episode_reference
from lagpair.model.params import ControlParams
from lagpair.control.policies import all_heuristics, naive, passive
from lagpair.model.rewards import energy_reward, separation_reward, swim_time, total_reward
from lagpair.model.sampling import block_generator, draw_realization
from lagpair.model.states import sigmas, state_of_sigmas

FLOWS = [FlowParams(), FlowParams(L=2.5, tau_f=0.5, u_rms=1.7, dt=0.02)]
SCHEMES = ["euler", "heun", "rk4"]


def _policies(seed=0):
    rng = np.random.default_rng(seed)
    tables = [naive(), passive(), *all_heuristics()[[13, 40, 67]]]
    tables += [rng.integers(0, N_ACTIONS, size=16) for _ in range(3)]  # random tables use every action
    return np.stack(tables).astype(np.int64)


def _realization(params, seed, block=0):
    """Realization 0 of (seed, "validation", block), reduced to its maps by the kernel (one lane)."""
    model = params.model()
    re = allocate_realizations(model, lanes=1)
    realize(block_generator(seed, "validation", block), model, re, 1)
    return model, re


# ---------------------------------------------------------------------------
# the flow: Eqs. (streamfunction), (Amplitudes)
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("fp", FLOWS)
def test_eq_streamfunction(fp):
    # u = (d_y psi, -d_x psi) and its gradient for psi = sum_k Re[A e^{i k.x}]: the kernel (two phases,
    # angle addition, polynomial sin/cos) against the reference (NumPy sin/cos of each k.x, general k).
    # Not the same arithmetic: within 1e-13 of the field's scale (a few ulp of each term).
    rng = np.random.default_rng(1)
    A = fp.sigma[None, :, None] * rng.standard_normal((400, 4, 2))
    X = rng.uniform(-3 * fp.L, 3 * fp.L, (400, 2))
    got = np.array([velocity_gradient(a, fp.kappa, x, y) for a, (x, y) in zip(A, X)])
    ref = [velocity_gradient_reference(a, x, fp.k) for a, x in zip(A, X)]
    u_ref = np.array([r[0] for r in ref])
    G_ref = np.array([r[1].ravel() for r in ref])
    np.testing.assert_allclose(got[:, :2], u_ref, rtol=0, atol=1e-13 * np.abs(u_ref).max())
    np.testing.assert_allclose(got[:, 2:], G_ref, rtol=0, atol=1e-13 * np.abs(G_ref).max())
    # the velocity kernel is the first half of the same evaluation, bit for bit
    vel = np.array([velocity(a, fp.kappa, x, y) for a, (x, y) in zip(A, X)])
    assert np.array_equal(vel, got[:, :2])


@pytest.mark.parametrize("fp", FLOWS)
def test_eq_Amplitudes(fp):
    # the exact OU update A_{n+1} = e^{-dt/tau_f} A_n + sigma sqrt(1 - e^{-2 dt/tau_f}) xi_n from the stationary
    # law: the same arithmetic on the same normals, so bit for bit
    kernel = ou_series(np.random.default_rng(8), 400, fp.sigma, fp.decay, fp.noise)
    ref = ou_series_reference(np.random.default_rng(8), 400, fp.sigma, fp.decay, fp.noise)
    assert np.array_equal(kernel, ref)
    # and in its two parts (the stationary draw, then the advance), as the realizations use them
    parts = np.empty_like(ref)
    rng = np.random.default_rng(8)
    ou_stationary(rng, fp.sigma, parts[0])
    ou_advance(rng, fp.sigma, fp.decay, fp.noise, parts)
    assert np.array_equal(parts, ref)


# ---------------------------------------------------------------------------
# Eq. (dynamics): the linearized pair (the maps) and the two particles
# ---------------------------------------------------------------------------

_CONTROL = np.hstack([np.zeros((2, 2)), np.eye(2)])


def _maps_reference(amps, k, dt, x0, y0, steps, integrator):
    """Plain-NumPy maps of Eq. (dynamics) linearized, for any scheme, from ``lyapunov._step_reference``.

    The tracer dX/dt = u and the tangent system dR/dt = G R + b are stepped together on the basis:
    Y = [P | Q] (2, 4) with dY/dt = G Y + [0 | I], so that R(t) = P R(t_j) + Q b, i.e. P = Phi_j, Q = Psi_j.
    """
    def field(A, X, Y):
        u, G = velocity_gradient_reference(A, X, k)
        return u, G @ Y + _CONTROL

    J = len(steps)
    G_dec, Phi, Psi = np.empty((J + 1, 2, 2)), np.empty((J, 2, 2)), np.empty((J, 2, 2))
    X = np.array([x0, y0], dtype=float)
    n = 0
    for j, m in enumerate(steps):
        G_dec[j] = velocity_gradient_reference(amps[n], X, k)[1]
        Y = np.hstack([np.eye(2), np.zeros((2, 2))])
        for _ in range(m):
            X, Y = _step_reference(field, amps[n], amps[n + 1], dt, integrator, X, Y)
            n += 1
        Phi[j], Psi[j] = Y[:, :2], Y[:, 2:]
    G_dec[J] = velocity_gradient_reference(amps[n], X, k)[1]
    return G_dec, Phi, Psi


def _assert_maps_close(re, ref, J, rtol):
    for got, want in zip((re.G[0].reshape(J + 1, 2, 2), re.Phi[0].reshape(J, 2, 2), re.Psi[0].reshape(J, 2, 2)),
                         ref):
        np.testing.assert_allclose(got, want, rtol=0, atol=rtol * np.abs(want).max())


@pytest.mark.parametrize("tau, seed", [(0.3, 1), (1.0, 2), (0.3, 3)])
def test_eq_dynamics_linearized_heun(tau, seed):
    # the kernel's maps against the package's reference (Heun, written from M and N): the kernel uses the
    # polynomial sin/cos and angle addition, so they differ at round-off, amplified by the chaos: the tracer's
    # position error grows like e^(lambda t), and G at T_max follows it.  Measured up to 3e-11 of each map's
    # scale (G, tau = 1, seed 2), ~1e-12 typically; tolerance 1e-10
    p = ControlParams(tau=tau)
    assert p.integrator == "heun"
    _, re = _realization(p, seed)
    ref = interval_maps_reference(re.amps[0], p.flow.k, p.flow.dt, re.x0[0], re.y0[0], p.steps)
    _assert_maps_close(re, ref, p.n_decisions, 1e-10)
    # and the generic reference of this file gives the same Heun maps (different formulas, same scheme)
    mine = _maps_reference(re.amps[0], p.flow.k, p.flow.dt, re.x0[0], re.y0[0], p.steps, "heun")
    for a, b in zip(mine, ref):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())


@pytest.mark.parametrize("integrator", SCHEMES)
def test_eq_dynamics_linearized(integrator):
    # every scheme of lagpair.model.integrators (tangent_combine's M, N) against the scheme stepped directly on the
    # basis vectors in NumPy (lyapunov._step_reference): round-off apart, as in the Heun test
    p = ControlParams(tau=0.5, integrator=integrator, flow=FlowParams(dt=0.02))
    _, re = _realization(p, seed=4)
    ref = _maps_reference(re.amps[0], p.flow.k, p.flow.dt, re.x0[0], re.y0[0], p.steps, integrator)
    _assert_maps_close(re, ref, p.n_decisions, 1e-10)


def _pair_reference(amps, k, dt, x0, y0, theta, delta0, policy, steps, f, c, lam_norm, T_max, integrator):
    """Two particles of Eq. (dynamics) with frozen control velocities (Eq. velocity), any scheme, in NumPy.

    X_1 and R = X_2 - X_1 stepped by ``lyapunov._step_reference`` (R kept apart, as the kernel does);
    the state from the measured velocity difference, Eqs. (long_vel), (perp_vel).
    """
    def vel(A, X):
        return velocity_gradient_reference(A, X, k)[0]

    X1 = np.array([x0, y0], dtype=float)
    R = delta0 * np.array([np.cos(theta), np.sin(theta)])
    R_lambda = R_E = 0.0
    n = 0
    for m in steps:
        d = np.linalg.norm(R)
        e, perp = R / d, np.array([-R[1], R[0]]) / d
        du = (vel(amps[n], X1 + R) - vel(amps[n], X1)) / d
        a = int(policy[int(state_of_sigmas(du @ e, du @ perp, c))])
        U1 = f * d * (AGENT_DIRECTIONS[a, 0, 0] * e + AGENT_DIRECTIONS[a, 0, 1] * perp)
        U2 = f * d * (AGENT_DIRECTIONS[a, 1, 0] * e + AGENT_DIRECTIONS[a, 1, 1] * perp)

        def field(A, X, Q, U1=U1, U2=U2):  # this interval's frozen controls
            v1 = vel(A, X) + U1
            return v1, (vel(A, X + Q) + U2) - v1

        for _ in range(m):
            X1, R = _step_reference(field, amps[n], amps[n + 1], dt, integrator, X1, R)
            n += 1
        R_lambda += -np.log(np.linalg.norm(R) / d) / T_max
        R_E += -lam_norm * m * dt * SWIMMERS[a] / T_max
    return R_lambda, R_E, np.linalg.norm(R)


@pytest.mark.parametrize("integrator", SCHEMES)
def test_eq_dynamics_two_particles(integrator):
    # pair_episode (lagpair.model.integrators.pair_step) against NumPy.  At delta0 = 1e-6 the velocity difference
    # u(X_2) - u(X_1) loses ~6 of 16 digits to cancellation in both, so R_lambda agrees to ~1e-9 (tolerance
    # 1e-7, as test_models.py's comparison with pair_episode_reference); R_E is a count, exact to round-off.
    p = ControlParams(integrator=integrator)
    fp = p.flow
    amps = np.empty((p.n_steps + 1, 4, 2))
    x0, y0, theta = draw_realization(block_generator(4, "validation", 0), fp.L, fp.sigma, fp.decay, fp.noise, amps)
    for delta0 in (1e-6, 1e-3):
        model = p.replace(delta0=delta0).model()
        for policy in _policies()[[0, 1, 2, 5, 6]]:
            rl, re, d = pair_episode(model, amps, x0, y0, theta, policy)
            args = (amps, fp.k, fp.dt, x0, y0, theta, delta0, policy)
            rl_r, re_r, d_r = _pair_reference(*args, p.steps, p.f, p.c, p.lam_norm, p.T_max, integrator)
            assert rl == pytest.approx(rl_r, rel=1e-7, abs=1e-9)
            assert re == pytest.approx(re_r, rel=1e-12, abs=1e-14)
            assert d == pytest.approx(d_r, rel=1e-6)
            if integrator == "heun":  # the package's own reference (X_2 formed at each stage)
                ref = pair_episode_reference(*args, AGENT_DIRECTIONS, SWIMMERS, p.steps, p.f, p.c, p.lam_norm,
                                             p.T_max)
                assert rl == pytest.approx(ref[0], rel=1e-7, abs=1e-9) and re == pytest.approx(ref[1], rel=1e-12)


# ---------------------------------------------------------------------------
# Eq. (velocity): the control, and the move of the linear model
# ---------------------------------------------------------------------------

def test_eq_velocity():
    # U_alpha = F_alpha dX p_alpha with F in {0, f}: the linear model's control b = f (alpha R + gamma R_perp)
    # (actions.RELATIVE) is U_2 - U_1 of the two agents' directions (actions.AGENT_DIRECTIONS), in the lab
    # frame, for any R; and advance() is R' = Phi R + Psi b.  Different arithmetic: within 1e-15 relative.
    model = ControlParams().model()
    rng = np.random.default_rng(2)
    f = model.f
    np.testing.assert_array_equal(RELATIVE, AGENT_DIRECTIONS[:, 1] - AGENT_DIRECTIONS[:, 0])
    np.testing.assert_array_equal(SWIMMERS, np.abs(AGENT_DIRECTIONS).sum(axis=2).astype(bool).sum(axis=1))
    eye, zero = np.array([[1.0, 0.0, 0.0, 1.0]]), np.zeros((1, 4))
    for _ in range(20):
        R = rng.standard_normal(2) * 10.0 ** rng.uniform(-8, 3)
        d = np.linalg.norm(R)
        e, perp = R / d, np.array([-R[1], R[0]]) / d
        for a in range(N_ACTIONS):
            U = [f * d * (AGENT_DIRECTIONS[a, i, 0] * e + AGENT_DIRECTIONS[a, i, 1] * perp) for i in (0, 1)]
            b = advance(model, zero, eye, 0, R[0], R[1], a)  # Phi = 0, Psi = I: R' = b
            np.testing.assert_allclose(b, U[1] - U[0], rtol=0, atol=1e-15 * f * d * 2)
            Phi, Psi = rng.standard_normal((1, 4)), rng.standard_normal((1, 4))
            moved = advance(model, Phi, Psi, 0, R[0], R[1], a)
            want = Phi[0].reshape(2, 2) @ R + Psi[0].reshape(2, 2) @ (U[1] - U[0])
            np.testing.assert_allclose(moved, want, rtol=0, atol=1e-14 * (np.abs(want).max() + d))


# ---------------------------------------------------------------------------
# Eqs. (long_vel), (perp_vel): the state
# ---------------------------------------------------------------------------

def test_eq_long_vel_perp_vel():
    # linear limit u(X_2) - u(X_1) = G R: sigma_par = n.G n, sigma_perp = n_perp.G n with n = R/|R|.
    # states.sigmas takes R of any length (one division by |R|^2): within 1e-14 of |G| of the formulas.
    rng = np.random.default_rng(3)
    c = ControlParams().c
    for _ in range(300):
        G = rng.standard_normal((2, 2)) * 5.0
        R = rng.standard_normal(2) * 10.0 ** rng.uniform(-6, 6)
        n = R / np.linalg.norm(R)
        perp = np.array([-n[1], n[0]])
        want = np.array([n @ G @ n, perp @ G @ n])
        got = np.array(sigmas(*G.ravel(), *R))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-14 * np.abs(G).max())
        s = int(state_of_sigmas(*want, c))
        assert observe(G.reshape(1, 4), 0, R[0], R[1], c) == s
        # R and its multiples give the same state: exact powers of two give the same bits ...
        for k in (-300, -37, 1, 200, 300):
            assert sigmas(*G.ravel(), *np.ldexp(R, k)) == tuple(got)
        # ... and any other positive multiple the same sigmas to round-off, hence the same state
        for scale in (1e-9, 3.7, 2.5e7):
            np.testing.assert_allclose(sigmas(*G.ravel(), *(scale * R)), got, rtol=0, atol=1e-14 * np.abs(G).max())
            assert observe(G.reshape(1, 4), 0, scale * R[0], scale * R[1], c) == s


# ---------------------------------------------------------------------------
# the rewards: Eqs. (rlambda), (rE), (rtot), (totreward), (Rtot), (totalRlambda)
# ---------------------------------------------------------------------------

def test_eq_rlambda():
    # r_lambda = -ln(dX(t_j) / dX(t_j - tau)) / T_max: rewards.separation_reward of the log growth, bit for bit
    rng = np.random.default_rng(4)
    d0, d1 = 10.0 ** rng.uniform(-12, 0, 100), 10.0 ** rng.uniform(-12, 0, 100)
    for T_max in (5.5, 1.0):
        want = -np.log(d1 / d0) / T_max
        assert np.array_equal([separation_reward(g, T_max) for g in np.log(d1 / d0)], want)
    # the decision step of the linear model returns that log growth of |R| (as half the log of |R|^2 ratios:
    # within 1e-15) and the moved R
    model = ControlParams().model()
    G = rng.standard_normal((2, 4))
    for _ in range(50):
        Phi, Psi = rng.standard_normal((1, 4)) * 3, rng.standard_normal((1, 4))
        R = rng.standard_normal(2)
        a = int(rng.integers(N_ACTIONS))
        s, nx, ny, growth = decision(model, G, Phi, Psi, 0, R[0], R[1], a)
        assert (nx, ny) == advance(model, Phi, Psi, 0, R[0], R[1], a)
        assert growth == pytest.approx(np.log(np.hypot(nx, ny) / np.linalg.norm(R)), rel=0, abs=2e-15)
        assert s == observe(G, 1, nx, ny, model.c)


def test_eq_rE():
    # r_E = -lambda tau N_a / T_max with tau N_a = rewards.swim_time (a count of swimmer steps times dt) and
    # rewards.energy_reward; the paper's order of operations differs, so within 2 ulp
    for steps, dt, lam, T_max in ((30, 0.01, 1.4, 5.5), (10, 0.01, 1.4, 5.5), (1, 0.02, 0.7, 3.0)):
        for a in range(N_ACTIONS):
            N_a = SWIMMERS[a]
            want = -(1.0 / T_max) * lam * (steps * dt) * N_a
            assert energy_reward(swim_time(steps, N_a, dt), lam, T_max) == pytest.approx(want, rel=4.5e-16, abs=0)
            assert swim_time(steps, N_a, dt) == (steps * N_a) * dt  # the integer count first, in every kernel
    # on arrays (the per-decision traces) it is the same numbers as on scalars
    steps, actions = np.array([30] * 18 + [10]), np.random.default_rng(7).integers(0, N_ACTIONS, (3, 19))
    scalar = [[swim_time(int(s), int(SWIMMERS[a]), 0.01) for s, a in zip(steps, row)] for row in actions]
    assert np.array_equal(swim_time(steps, SWIMMERS[actions], 0.01), scalar)
    assert sorted(set(SWIMMERS.tolist())) == [0, 1, 2] and SWIMMERS[0] == 0 and SWIMMERS[2] == 2


@pytest.mark.parametrize("tau, last, lengths", [(0.3, "truncate", 2), (0.05, "truncate", 1), (0.7, "truncate", 2),
                                                (0.7, "drop", 1), (2.0, "truncate", 2)])
def test_eq_rE_table(tau, last, lengths):
    # the model's table of r_E (interval j, action a), which the kernels read, is the decision's own r_E bit for
    # bit, a truncated last interval included
    p = ControlParams(tau=tau, last=last, lam_norm=1.3)
    m = p.model()
    assert m.energy.shape == (p.n_decisions, N_ACTIONS) and not m.energy.flags.writeable
    want = [[energy_reward(swim_time(int(n), int(SWIMMERS[a]), m.dt), m.lam_norm, m.T_max) for a in range(N_ACTIONS)]
            for n in p.steps]
    assert m.energy.tobytes() == np.array(want).tobytes()
    assert len(set(p.steps.tolist())) == lengths  # the truncated last interval is in the table where there is one


def test_eq_rtot_totreward():
    # R_tot = R_lambda + beta R_E (Eq. totreward) on evaluated policies, where the paper fixes R_E: passive
    # never swims (R_E = 0: R_tot is R_lambda at every beta, bit for bit), naive swims with both agents all the
    # time (R_E = -lambda 2 T_max / T_max = -2 lambda: R_tot falls by 2 lambda per unit of beta)
    ev = evaluate(_policies(), n_flows=40, seed=6)
    naive_row, passive_row, lam = 0, 1, ev.params.lam_norm
    assert np.all(ev.R_E[passive_row] == 0.0)
    np.testing.assert_allclose(ev.R_E[naive_row], -2 * lam, rtol=1e-14)
    for beta in (0.0, 0.3, 2.0):
        assert np.array_equal(ev.R_tot(beta)[passive_row], ev.R_lambda[passive_row])
        np.testing.assert_allclose(ev.R_tot(beta)[naive_row], ev.R_lambda[naive_row] - 2 * lam * beta, rtol=1e-14,
                                   atol=1e-14)
    assert np.all(np.diff([ev.R_tot(beta) for beta in (0.0, 0.3, 2.0)], axis=0) <= 0)  # r_E <= 0: falls with beta
    # Eq. (totreward) as a sum over decisions of Eq. (rtot), per episode: the per-decision rewards of the
    # kernel's trace (linear_trace) summed, against the episode totals of evaluate (R_lambda telescoped,
    # R_E from the counts): round-off of 19 additions
    p = ControlParams()
    model, J = p.model(), p.n_decisions
    G, Phi, Psi, theta = flow_maps(p, 5, seed=6, stream="validation")
    for v in range(5):
        for i, policy in enumerate(_policies()):
            rec = [np.empty(J), np.empty(J), np.empty(J, np.int64), np.empty(J, np.int64), np.empty(J)]
            linear_trace(model, G[v].reshape(J + 1, 4), Phi[v].reshape(J, 4), Psi[v].reshape(J, 4), theta[v],
                         policy, *rec)
            r_lambda = separation_reward(rec[4], p.T_max)
            r_E = energy_reward(swim_time(p.steps, SWIMMERS[rec[3]], p.flow.dt), p.lam_norm, p.T_max)
            for beta in (0.0, 0.7):
                assert total_reward(r_lambda, r_E, beta).sum() == pytest.approx(ev.R_tot(beta)[i, v], rel=1e-12,
                                                                                abs=1e-14)


def test_eq_Rtot_totalRlambda():
    # R_lambda = sum_j r_lambda(t_j) (Eq. Rtot) telescopes to -ln(dX(T_max)/dX(0)) / T_max (Eq. totalRlambda):
    # evaluate() reads it off the final length of the unnormalized R; episode_reference sums the per-decision
    # r_lambda of a renormalized unit separation, on the same maps (flow_maps).  Same decisions (the
    # states and actions agree), different arithmetic: within 1e-10 (the per-decision rewards to ~1e-15,
    # the states on the same side of every cut)
    for tau in (0.3, 1.0):
        p = ControlParams(tau=tau)
        pols = _policies()
        ev = evaluate(pols, p, n_flows=24, seed=7)
        G, Phi, Psi, theta = flow_maps(p, 24, seed=7, stream="validation")
        for v in range(24):
            for i, policy in enumerate(pols):
                rl, re, states, actions, growth, _, _ = episode_reference(
                    G[v], Phi[v], Psi[v], theta[v], policy, RELATIVE, SWIMMERS, p.steps, p.flow.dt, p.f, p.c,
                    p.lam_norm, p.T_max)
                assert rl == pytest.approx(-growth.sum() / p.T_max, rel=1e-14, abs=1e-15)  # Eq. (Rtot)
                assert ev.R_lambda[i, v] == pytest.approx(rl, rel=1e-10, abs=1e-12)
                assert ev.R_E[i, v] == pytest.approx(re, rel=1e-12, abs=1e-14)


def test_eq_linearity_Rlambda_Re():
    # <R_lambda> ~ -lambda - (f / lambda_norm) <R_E> (Sec. 4.2): theory.linear_law, bit for bit
    R_E = -np.linspace(0, 2.8, 15)
    for lam, f, lam_norm in ((1.42, 0.7, 1.4), (1.0, 0.3, 2.0)):
        assert np.array_equal(theory.linear_law(R_E, lam, f, lam_norm), -lam - (f / lam_norm) * R_E)
        assert theory.beta_c(f, lam_norm) == f / lam_norm


# ---------------------------------------------------------------------------
# Appendix A: the schedules, Eqs. (alpha), (eps), and the update
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("tau", [0.01, 0.3, 1.0])
@pytest.mark.parametrize("exponent", [0.8, 0.5])
def test_eq_alpha(tau, exponent):
    # alpha = 5 / [200^(1/gamma) + tau n(s, a)]^gamma tabulated by the kernel (schedule_table) equals
    # learning_rate of each count bit for bit (the same expression, C pow in both)
    n_max = 1500
    table = schedule_table(n_max, tau, exponent, False)
    assert np.array_equal(table, [learning_rate(n, tau, exponent) for n in range(n_max + 1)])
    assert table[0] == pytest.approx(0.025, rel=1e-15)  # 5 / 200 at n = 0
    # learning_rate of a whole array goes through NumPy's vectorized power, which may differ from the
    # C library's pow by up to 2 ulp (seen with NumPy 2.4 on this machine)
    np.testing.assert_allclose(learning_rate(np.arange(n_max + 1), tau, exponent), table, rtol=5e-16, atol=0)
    assert np.array_equal(schedule_tables(n_max, tau, exponent)[0][: n_max + 1], table)


@pytest.mark.parametrize("tau", [0.01, 0.3, 1.0])
@pytest.mark.parametrize("exponent", [0.8, 0.5])
def test_eq_eps(tau, exponent):
    # epsilon = 5 / [200^(1/gamma) + tau n(s)]^gamma with n(s) = sum_a n(s, a) / |A|, tabulated at the
    # count m = sum_a n(s, a): equals exploration_rate(m / 15) bit for bit
    n_max = 1500
    table = schedule_table(n_max, tau, exponent, True)
    assert np.array_equal(table, [exploration_rate(m / N_ACTIONS, tau, exponent) for m in range(n_max + 1)])
    np.testing.assert_allclose(exploration_rate(np.arange(n_max + 1) / N_ACTIONS, tau, exponent), table,
                               rtol=5e-16, atol=0)
    assert np.array_equal(schedule_tables(n_max, tau, exponent)[1][: n_max + 1], table)


@pytest.mark.parametrize("integrator", ["euler", "heun"])
def test_appendixA_update(integrator):
    # the epsilon-greedy choice, the undiscounted update with no bootstrap at T_max, and the rewards of
    # Eqs. (rlambda), (rE), (rtot): learn (the kernel, learners side by side) == learn_reference (plain
    # Python, statement by statement) bit for bit, with another tau, betas, per-learner Q0 and scheme than
    # test_learning.py's comparison, and a first block that ends mid-run
    p = ControlParams(tau=0.1, integrator=integrator)
    kw = dict(episodes=40, seed=3, run=1, q0=[1.0, 0.0, -0.5])
    kernel = learn([0.0, 0.25, 1.5], p, **kw)
    ref = learn_reference([0.0, 0.25, 1.5], p, **kw)
    for name in ("Q", "visits", "R_lambda", "R_E"):
        assert np.array_equal(getattr(kernel, name), getattr(ref, name)), name
    assert (kernel.Q != kernel.q0[:, None, None]).sum() > 30  # the learners did move
