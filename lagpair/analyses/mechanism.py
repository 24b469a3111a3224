r"""Why the learned policies counter-rotate: counter-rotation over all 16 states, and a measurement of the mechanism.

The paper (Sec. 4.1, Fig. 6) reports that at small beta the learned tables answer a flow that contracts
and rotates strongly with a swim *against* the rotation instead of toward each other, and explains it as
"a realignment along the contracting direction: due to the finite decision time, it is less effective to
swim towards each other in the direction identified at the decision time, which is quickly changed by the
flow".  This module measures both halves of that sentence.

**Where the tables counter-rotate** (:func:`counter_rotation_table`): every state, every run, not only the
four contracting-and-rotating states that the paper's text (and claim 4 of chapter 7,
``claims.CONTRACTING_ROTATING``) looks at.  The tables of ``book/data/paper/morl_tau0.3.npz`` also
counter-rotate in the expanding states 8 and 11 (weak expansion, strong rotation); the paper is silent on
the expanding states.

**The mechanism** (:func:`measure_alignment`).  In the tangent limit (Eq. dynamics linearized, as in
:mod:`lagpair.model.linear`) the length of the separation R obeys

.. math:: \frac{d\ln|\mathbf R|}{dt} = \sigma_\parallel(t) + \frac{\mathbf b\cdot\mathbf R}{|\mathbf R|^2},
          \qquad \sigma_\parallel = \hat{\mathbf R}\cdot G\,\hat{\mathbf R} = \hat{\mathbf R}\cdot S\,\hat{\mathbf R},

the flow's part and the swimming part (b of Eq. velocity).  Only the strain S = (G + G^T)/2 enters
sigma_par (Eq. long_vel): the rotation (vorticity) part of G turns R without stretching it.  With S's
eigenvalues tr G / 2 +- s (s >= 0; tr G = 0 for the incompressible flow of Eq. streamfunction) and
a = cos^2 of the angle between R-hat and S's compressing (most negative) eigenvector,

.. math:: \sigma_\parallel = \tfrac12 \mathrm{tr}\,G + s\,(1 - 2a), \qquad 0 \le a \le 1,

(:func:`alignment`): a = 1 when R lies along the compressing direction (sigma_par = -s, the fastest
contraction the flow can give), 1/2 for a direction at random, 0 along the stretching direction.  A passive
separation turns toward the stretching direction (that is Lagrangian chaos: the time average of sigma_par
is lambda > 0), so a < 1/2 on average.  The naive action b = -2 f R(t_j) is held over the interval along
the direction of the decision: to first order R(t_j + t) = R_j + t (G - 2 f) R_j, so it removes length
along R_j while the flow adds the part G R_j, whose component across R_j turns R toward the stretching
direction -- the shorter the R_j part, the larger the turn.  Swimming toward each other along a stale
direction therefore *speeds up* the turn toward stretching (measured: naive's time-average a is below
passive's); the paper's "the direction identified at the decision time ... is quickly changed by the flow".
An action with a perpendicular part (``actions.RELATIVE[:, 1]`` != 0) turns R itself; against the flow's
turn it slows the drift away from the compressing direction.  The paper's explanation, made quantitative: *in the states where the learned table
counter-rotates, its action holds R closer to the compressing direction (larger a, smaller sigma_par) over
the next decision interval than the naive action from the same R would*.  The paper states this only in
words and does not measure it; the measure a (and sigma_par as the same thing in the units of a rate) is
our choice.

:func:`measure_alignment` follows each policy's episode on the common flows of a stream exactly as
:func:`lagpair.control.evaluation.evaluate` does (same states, same R, bit for bit: its R_lambda is checked
against it) and samples a and sigma_par every ``sample_steps`` time steps inside each decision interval,
from the unit maps of the flow pass (:func:`lagpair.model.linear.pass_maps`: R(t + u) = Phi_u R(t) + Psi_u b, the
control b held from the decision).  It records

* per flow, the time averages of a and sigma_par over the episode (paired across policies on the same
  flows: :meth:`Alignment.time_difference`);
* per flow and state at the decision, the interval averages along each policy's own trajectory
  (:meth:`Alignment.conditional`, :meth:`Alignment.conditional_difference`);
* per flow and state, the *counterfactual* one-interval difference: from the same R(t_j) on the same flow,
  the policy's action minus the reference action (naive's, by default) -- interval averages of a and
  sigma_par, and the log growth of |R| over the interval (:meth:`Alignment.counterfactual`).  This is the
  cleanest paired test of the mechanism: same flow, same instant, same separation, only the action differs.

State-conditioned means are ratio estimates (sum over decisions / number of decisions) whose standard
errors are clustered by flow (the delta method over independent flows, :func:`_ratio`), since the
decisions of one episode are not independent.  :meth:`Alignment.verdict` turns the counterfactual gain in
the counter-rotating states into a :func:`lagpair.analyses.verdicts.verdict`; :func:`mechanism_summary` does it all
for the best learned policies of a study, with naive and passive beside them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lagpair._runtime.jit import jit, jit_inline
from lagpair.model.actions import BOTH_TOWARD, N_ACTIONS, PASSIVE
from lagpair.control.evaluation import Evaluation
from lagpair.control.learning import counter_rotation
from lagpair.model.linear import LANES, advance, allocate_maps, allocate_realizations, decision, log_length, observe, pass_maps, \
    rescale
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import check_policies, naive, passive
from lagpair.model.rewards import separation_reward
from lagpair.model.sampling import BLOCK, STREAMS, for_each_block
from lagpair.model.states import N_LEVELS, N_STATES, sigmas
from lagpair._runtime.checks import check_choice, check_count, check_int, check_memory, check_seed, fail
from lagpair.analyses.tables import wrap_lines
from lagpair.analyses.verdicts import Verdict, Z, verdict

__all__ = [
    "swimming_efficiency",
    "CONTRACTING",
    "EXPANDING",
    "STATE_GROUPS",
    "CounterRotationTable",
    "counter_rotation_line",
    "counter_rotation_table",
    "alignment",
    "alignment_reference",
    "alignment_episodes",
    "Alignment",
    "measure_alignment",
    "Mechanism",
    "mechanism_summary",
]

#: States where the flow contracts the separation (sigma_par < 0: level_par 0, 1), and where it expands it.
CONTRACTING = tuple(range(0, 2 * N_LEVELS))
EXPANDING = tuple(range(2 * N_LEVELS, N_STATES))
#: Named sets of states for the summaries: the two halves, and in each the strongly rotating states
#: (level_perp 0 or 3; "contracting, strongly rotating" is claim 4's ``claims.CONTRACTING_ROTATING``).
STATE_GROUPS = {
    "contracting": CONTRACTING,
    "expanding": EXPANDING,
    "contracting, strongly rotating": (0, 3, 4, 7),
    "expanding, strongly rotating": (8, 11, 12, 15),
}


# ---------------------------------------------------------------------------
# 1. where the tables counter-rotate
# ---------------------------------------------------------------------------

def _check_states(states, name="states") -> tuple:
    arr = np.asarray(states)
    if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer) or np.any((arr < 0) | (arr >= N_STATES)) \
            or np.unique(arr).size != arr.size:
        fail(name, f"must be distinct state indices in [0, {N_STATES - 1}]", states)
    return tuple(int(s) for s in arr)


@dataclass(frozen=True)
class CounterRotationTable:
    """Counter-rotation of a study's learned tables in all 16 states (:func:`counter_rotation_table`).

    betas (B,); best (B, 16): ``learning.counter_rotation`` of the best policy of each beta (+1 ACW against a
    CW flow, -1 CW against an ACW flow, 0 otherwise); runs (K, B, 16) the same for every run; share (B, 16):
    the fraction of the K runs that counter-rotate in each state, with its binomial stderr
    sqrt(share (1 - share) / K) (0 when all or none do: the K runs then say nothing finer than 1/K).
    """

    betas: np.ndarray
    best: np.ndarray
    runs: np.ndarray = field(repr=False)
    tau: float = float("nan")

    @property
    def K(self) -> int:
        return int(self.runs.shape[0])

    @property
    def share(self) -> np.ndarray:
        return np.mean(self.runs != 0, axis=0)

    @property
    def share_stderr(self) -> np.ndarray:
        p = self.share
        return np.sqrt(p * (1.0 - p) / self.K)

    def beta_index(self, beta: float) -> int:
        """The index of ``beta`` among :attr:`betas` (ValueError naming beta if it is not one of them)."""
        hit = np.flatnonzero(np.isclose(self.betas, float(beta), rtol=0.0, atol=1e-12))
        if not hit.size:
            fail("beta", f"must be one of the study's betas {', '.join(f'{b:g}' for b in self.betas)}", beta)
        return int(hit[0])

    def states(self, b: int) -> tuple:
        """The states where the best policy of beta index ``b`` counter-rotates."""
        return tuple(int(s) for s in np.flatnonzero(self.best[b]))

    def group_share(self, b: int, states) -> tuple:
        """(mean, stderr) over runs of the fraction of ``states`` in which a run of beta index ``b`` counter-rotates.

        The stderr is over the K runs (each run one draw of its fraction), so states of one run are not
        counted as independent."""
        states = _check_states(states)
        per_run = np.mean(self.runs[:, b, list(states)] != 0, axis=1)
        return float(per_run.mean()), float(per_run.std(ddof=1) / np.sqrt(self.K)) if self.K > 1 else float("nan")

    def summary(self) -> list:
        """One JSON-ready row per beta: the best policy's counter-rotating states in each of
        :data:`STATE_GROUPS`, and the runs' mean share in each group with its stderr over runs."""
        rows = []
        for b, beta in enumerate(self.betas):
            row = {"beta": float(beta), "best_states": list(self.states(b))}
            for name, states in STATE_GROUPS.items():
                m, se = self.group_share(b, states)
                row[name] = {"best_states": [s for s in self.states(b) if s in states], "share_runs": m,
                             "share_runs_stderr": se}
            rows.append(row)
        return rows

    def text(self) -> str:
        """:meth:`summary` as a short table (one line per beta), folded at the book's text column."""
        lines = [f"counter-rotation at tau = {self.tau:g} over {self.K} runs per beta: the best table's "
                 f"counter-rotating states [contracting | expanding]; share of runs counter-rotating (+- "
                 f"stderr over runs) in the contracting / expanding states"]
        lines += [counter_rotation_line(r) for r in self.summary()]
        return wrap_lines("\n".join(lines))


def counter_rotation_line(row: dict) -> str:
    """One beta of :meth:`CounterRotationTable.summary` as a line: the best table's counter-rotating states,
    contracting | expanding, and the share of the runs' states that counter-rotate in each group (+- stderr over
    runs), contracting / expanding; the headers of the reports name the columns."""
    c, e = row["contracting"], row["expanding"]
    return (f"beta = {row['beta']:<5g} {c['best_states']} | {e['best_states']}; "
            f"{c['share_runs']:.3f} +- {c['share_runs_stderr']:.3f} / "
            f"{e['share_runs']:.3f} +- {e['share_runs_stderr']:.3f}")


def counter_rotation_table(study) -> CounterRotationTable:
    """Counter-rotation over all 16 states of the best policy of each beta and of every run of ``study``.

    ``study``: a :class:`lagpair.study.result.Study` (its ``policies`` (K, B, 16), ``best_policies``, ``betas``).
    Counter-rotation is ``learning.counter_rotation`` (paper Sec. 4.1, Fig. 6's green and orange cells).
    """
    for name in ("policies", "best_policies", "betas"):
        if not hasattr(study, name):
            fail("study", "must be a Study (with policies, best_policies and betas)", type(study).__name__)
    pols = np.asarray(study.policies)
    if pols.ndim != 3 or pols.shape[2] != N_STATES or pols.shape[1] != np.asarray(study.betas).size:
        fail("study", "must hold policies of shape (K, B, 16) with B = len(betas)", f"shape {pols.shape}")
    K, B, _ = pols.shape
    runs = np.array([counter_rotation(p) for p in pols.reshape(K * B, N_STATES)]).reshape(K, B, N_STATES)
    best = np.array([counter_rotation(p) for p in study.best_policies])
    return CounterRotationTable(np.asarray(study.betas, dtype=float), best, runs, float(getattr(study, "tau", np.nan)))


# ---------------------------------------------------------------------------
# 2. the alignment of R with the compressing direction
# ---------------------------------------------------------------------------

@jit_inline
def alignment(g00, g01, g10, g11, rx, ry):
    r"""(a, sigma_par) of R = (rx, ry) in the gradient G: a = cos^2 of the angle between R-hat and the strain's
    compressing eigenvector, sigma_par = R-hat . G R-hat (Eq. long_vel).

    From sigma_par = tr G / 2 + s (1 - 2 a) (module docstring), with s = sqrt(((g00 - g11)/2)^2 +
    ((g01 + g10)/2)^2) the strain's half eigenvalue gap; a = 1/2 when there is no strain (s = 0, every
    direction alike).  Clipped to [0, 1] against round-off.
    """
    d = 0.5 * (g00 - g11)
    e = 0.5 * (g01 + g10)
    s = np.sqrt(d * d + e * e)
    sp, _ = sigmas(g00, g01, g10, g11, rx, ry)
    if s == 0.0:
        return 0.5, sp
    a = 0.5 * (1.0 - (sp - 0.5 * (g00 + g11)) / s)
    return min(1.0, max(0.0, a)), sp


def alignment_reference(G, R):
    """Plain-NumPy reference of :func:`alignment` from the eigenvectors: G (..., 2, 2), R (..., 2) -> (a, sigma_par)."""
    G = np.asarray(G, dtype=float)
    R = np.asarray(R, dtype=float)
    S = 0.5 * (G + np.swapaxes(G, -1, -2))
    w, v = np.linalg.eigh(S)  # ascending: column 0 is the compressing (most negative) direction
    r_hat = R / np.linalg.norm(R, axis=-1, keepdims=True)
    a = np.einsum("...i,...i->...", r_hat, v[..., :, 0]) ** 2
    a = np.where(np.isclose(w[..., 0], w[..., 1], rtol=0.0, atol=1e-14), 0.5, a)
    sp = np.einsum("...i,...ij,...j->...", r_hat, G, r_hat)
    return a, sp


@jit_inline
def _interval_samples(model, Gu, Phiu, Psiu, u0, n_units, rx, ry, action):
    """Sums of (a, sigma_par) at the ends of the ``n_units`` units u0 .. u0 + n_units - 1 of one decision
    interval, the pair taking ``action`` from R(t_j) = (rx, ry): R <- Phi_u R + Psi_u b, b held (Eq. velocity)."""
    alpha = model.relative[action, 0]
    gamma = model.relative[action, 1]
    f = model.f
    bx = f * (alpha * rx - gamma * ry)
    by = f * (alpha * ry + gamma * rx)
    x, y = rx, ry
    sum_a = 0.0
    sum_s = 0.0
    for u in range(u0, u0 + n_units):
        nx = Phiu[u, 0] * x + Phiu[u, 1] * y + Psiu[u, 0] * bx + Psiu[u, 1] * by
        ny = Phiu[u, 2] * x + Phiu[u, 3] * y + Psiu[u, 2] * bx + Psiu[u, 3] * by
        x, y = nx, ny
        a, sp = alignment(Gu[u + 1, 0], Gu[u + 1, 1], Gu[u + 1, 2], Gu[u + 1, 3], x, y)
        sum_a += a
        sum_s += sp
    return sum_a, sum_s


@jit
def alignment_episodes(model, unit, Gu, Phiu, Psiu, G, Phi, Psi, theta, policies, reference, out_time,
                       out_count, out_state, out_cf, out_lambda, v):
    """Every policy of ``policies`` (P, 16) through one realization, with the alignment diagnostics of flow ``v``.

    The episode is that of :func:`lagpair.control.evaluation.policy_episodes` (the same decisions on the interval
    maps G, Phi, Psi (J+1 / J, 4), the same R bit for bit); inside interval j, (a, sigma_par) are sampled at
    the ends of its units of ``unit`` steps from the unit maps Gu (U+1, 4), Phiu, Psiu (U, 4).  Writes
    out_time[p, v] = (time averages of a, sigma_par over the U samples), out_count[p, v, s] = decisions
    taken in state s, out_state[p, v, s] = sums over those decisions of the interval averages of
    (a, sigma_par), out_cf[p, v, s] = sums of (policy's action - ``reference`` action from the same R(t_j)) of
    (interval average of a, of sigma_par, log growth of |R| over the interval), out_lambda[p, v] = R_lambda.
    """
    P = policies.shape[0]
    J = model.steps.shape[0]
    U = Phiu.shape[0]
    c0 = np.cos(theta)
    s0 = np.sin(theta)
    first = observe(G, 0, c0, s0, model.c)
    start = 0.5 * np.log(c0 * c0 + s0 * s0)
    for p in range(P):
        rx, ry = c0, s0
        state = first
        scale = 0
        u = 0
        tot_a = 0.0
        tot_s = 0.0
        for j in range(J):
            a = policies[p, state]
            n_u = model.steps[j] // unit
            sa, ss = _interval_samples(model, Gu, Phiu, Psiu, u, n_u, rx, ry, a)
            tot_a += sa
            tot_s += ss
            out_count[p, v, state] += 1
            out_state[p, v, state, 0] += sa / n_u
            out_state[p, v, state, 1] += ss / n_u
            s_next, x, y, growth = decision(model, G, Phi, Psi, j, rx, ry, a)
            if a != reference:
                ra, rs = _interval_samples(model, Gu, Phiu, Psiu, u, n_u, rx, ry, reference)
                xr, yr = advance(model, Phi, Psi, j, rx, ry, reference)
                growth_ref = 0.5 * np.log((xr * xr + yr * yr) / (rx * rx + ry * ry))
                out_cf[p, v, state, 0] += (sa - ra) / n_u
                out_cf[p, v, state, 1] += (ss - rs) / n_u
                out_cf[p, v, state, 2] += growth - growth_ref
            x, y, k = rescale(x, y)
            rx, ry = x, y
            state = s_next
            scale += k
            u += n_u
        out_time[p, v, 0] = tot_a / U
        out_time[p, v, 1] = tot_s / U
        out_lambda[p, v] = separation_reward(log_length(rx, ry, scale) - start, model.T_max)


@jit
def _block_alignment(rng, models, unit, count, policies, reference, re, maps, out_time, out_count, out_state,
                     out_cf, out_lambda, offset):
    for g in range(0, count, LANES):
        lanes = min(LANES, count - g)
        pass_maps(rng, models, unit, re, maps, lanes)
        G, Phi, Psi = maps[0]
        for w in range(lanes):
            alignment_episodes(models[0], unit, re.Gu[w], re.Phiu[w], re.Psiu[w], G[w], Phi[w], Psi[w], re.theta[w],
                               policies, reference, out_time, out_count, out_state, out_cf, out_lambda, offset + g + w)


def _ratio(X, N):
    """Ratio estimate sum(X) / sum(N) over flows (last axis) and its per-flow influence values.

    Returns (r, z) with z_v = (X_v - r N_v) / mean(N): r's stderr is std(z) / sqrt(V) (the delta method over
    independent flows), and two ratios on the same flows have a paired stderr std(z1 - z2) / sqrt(V)."""
    X = np.asarray(X, dtype=float)
    N = np.asarray(N, dtype=float)
    total = N.sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = X.sum(axis=-1) / total
        z = (X - r[..., None] * N) / (total[..., None] / N.shape[-1])
    return r, z


def _se(z):
    V = z.shape[-1]
    return np.std(z, axis=-1, ddof=1) / np.sqrt(V)


_WHAT = ("alignment", "sigma_par", "growth")


@dataclass(frozen=True)
class Alignment:
    """Alignment diagnostics of P policies on the same V flows (:func:`measure_alignment`).

    policies (P, 16), labels (P,) names; time (P, V, 2) the per-flow time averages of (a, sigma_par);
    counts (P, V, 16) the decisions in each state; state_sums (P, V, 16, 2) their summed interval averages of
    (a, sigma_par); cf_sums (P, V, 16, 3) the summed counterfactual differences (policy's action - reference
    action from the same R) of (a, sigma_par, log growth); R_lambda (P, V) (checks against ``evaluate``).
    a is the cos^2 of the angle to the strain's compressing direction (1 = aligned), sigma_par the flow's
    stretching rate along R (Eq. long_vel).  Every estimate below is (mean, stderr) over flows.
    """

    policies: np.ndarray
    labels: tuple
    time: np.ndarray = field(repr=False)
    counts: np.ndarray = field(repr=False)
    state_sums: np.ndarray = field(repr=False)
    cf_sums: np.ndarray = field(repr=False)
    R_lambda: np.ndarray = field(repr=False)
    params: ControlParams = field(default_factory=ControlParams)
    seed: int = 0
    stream: str = "test"
    start: int = 0
    reference: int = BOTH_TOWARD
    sample_steps: int = 1
    seconds: float = float("nan")

    @property
    def n_flows(self) -> int:
        return int(self.time.shape[1])

    @property
    def scale(self) -> str:
        return (f"{self.n_flows:,} flows of stream {self.stream!r}, seed {self.seed}, sampled every "
                f"{self.sample_steps} dt")

    def index(self, policy) -> int:
        """Row of ``policy`` (an int row or one of :attr:`labels`)."""
        if isinstance(policy, str):
            if policy not in self.labels:
                fail("policy", f"must be a row 0..{len(self.labels) - 1} or one of {', '.join(self.labels)}", policy)
            return self.labels.index(policy)
        return check_int("policy", policy, 0, len(self.labels) - 1)

    def _col(self, what, allowed=_WHAT[:2]):
        check_choice("what", what, allowed)
        return _WHAT.index(what)

    def time_average(self, policy, what: str = "alignment"):
        """(mean, stderr) over flows of the episode's time average of ``what`` ("alignment" a or "sigma_par")."""
        x = self.time[self.index(policy), :, self._col(what)]
        return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))

    def time_difference(self, policy, other, what: str = "alignment"):
        """(mean, paired stderr) of the per-flow time-average difference ``policy`` - ``other``."""
        c = self._col(what)
        d = self.time[self.index(policy), :, c] - self.time[self.index(other), :, c]
        return float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size))

    def _states(self, policy, states):
        return tuple(range(N_STATES)) if states is None else _check_states(states)

    def decisions(self, policy, states=None) -> int:
        """The number of decisions ``policy`` took in ``states`` (default all) over all flows."""
        s = list(self._states(policy, states))
        return int(self.counts[self.index(policy)][:, s].sum())

    def conditional(self, policy, states=None, what: str = "alignment"):
        """(mean, stderr) of the interval average of ``what`` over the decisions ``policy`` takes in ``states``,
        along its own trajectory (ratio estimate, stderr clustered by flow; NaN if it never is in them)."""
        p, s = self.index(policy), list(self._states(policy, states))
        r, z = _ratio(self.state_sums[p][:, s, self._col(what)].sum(axis=1), self.counts[p][:, s].sum(axis=1))
        return float(r), float(_se(z))

    def conditional_difference(self, policy, other, states=None, what: str = "alignment"):
        """(mean, paired stderr) of :meth:`conditional` of ``policy`` minus that of ``other`` in the same states,
        each along its own trajectory on the same flows (the decisions differ: the states are visited by
        different separations; :meth:`counterfactual` compares the same ones)."""
        c, s = self._col(what), list(self._states(policy, states))
        p, q = self.index(policy), self.index(other)
        r1, z1 = _ratio(self.state_sums[p][:, s, c].sum(axis=1), self.counts[p][:, s].sum(axis=1))
        r2, z2 = _ratio(self.state_sums[q][:, s, c].sum(axis=1), self.counts[q][:, s].sum(axis=1))
        return float(r1 - r2), float(_se(z1 - z2))

    def counterfactual(self, policy, states=None, what: str = "alignment"):
        """(mean, stderr) over the decisions ``policy`` takes in ``states`` of its action's interval average of
        ``what`` minus the reference action's from the same R(t_j) on the same flow ("alignment", "sigma_par",
        or "growth", the log growth of |R| over the interval); exactly 0 where the actions agree."""
        p, s = self.index(policy), list(self._states(policy, states))
        r, z = _ratio(self.cf_sums[p][:, s, self._col(what, _WHAT)].sum(axis=1), self.counts[p][:, s].sum(axis=1))
        return float(r), float(_se(z))

    def per_state(self, policy, what: str = "alignment", kind: str = "counterfactual"):
        """(mean, stderr) arrays (16,) per state of :meth:`counterfactual` (``kind`` "counterfactual") or
        :meth:`conditional` ("conditional"); NaN in states never visited."""
        check_choice("kind", kind, ("counterfactual", "conditional"))
        fn = self.counterfactual if kind == "counterfactual" else self.conditional
        with np.errstate(invalid="ignore"):
            out = [fn(policy, (s,), what) for s in range(N_STATES)]
        return np.array([m for m, _ in out]), np.array([se for _, se in out])

    def counter_rotating_states(self, policy) -> tuple:
        """The states where ``policy``'s action counter-rotates (``learning.counter_rotation``)."""
        return tuple(int(s) for s in np.flatnonzero(counter_rotation(self.policies[self.index(policy)])))

    def verdict(self, policy, states=None, what: str = "alignment", z: float = Z) -> Verdict:
        """In ``states`` (default: where ``policy`` counter-rotates), does its action hold R closer to the
        compressing direction than the reference (naive) action from the same R?  The counterfactual gain of
        a (or, with ``what="sigma_par"``, minus that of sigma_par: a more negative stretching rate) against 0."""
        states = self.counter_rotating_states(policy) if states is None else _check_states(states)
        if not states:
            fail("states", f"must be non-empty (policy {self.labels[self.index(policy)]!r} counter-rotates in no "
                           f"state)", states)
        check_choice("what", what, _WHAT[:2])
        m, se = self.counterfactual(policy, states, what)
        sign = 1.0 if what == "alignment" else -1.0
        ref = "naive" if self.reference == BOTH_TOWARD else f"action {self.reference}"
        q = (f"in states {list(states)}, does {self.labels[self.index(policy)]} hold R closer to the compressing "
             f"direction than {ref} ({'a' if what == 'alignment' else '-sigma_par'}, same R, same flows)?")
        return verdict(q, sign * m, se, 0.0, z, scale=self.scale, n=self.n_flows)

    def check_evaluation(self, evaluation: Evaluation) -> float:
        """The largest |R_lambda| difference from ``evaluation`` (same policies, flows): 0 when the episodes agree."""
        return float(np.max(np.abs(evaluation.R_lambda - self.R_lambda)))


def alignment_bytes(n_policies: int) -> int:
    """Bytes per flow held by :func:`measure_alignment`: 2 + 16 (1 + 2 + 3) + 1 doubles per policy."""
    return 8 * n_policies * (2 + N_STATES * 6 + 1)


def measure_alignment(policies, params: ControlParams | None = None, n_flows: int = 4096, seed: int = 0,
                      stream: str = "test", start: int = 0, reference: int = BOTH_TOWARD, sample_steps: int = 1,
                      labels=None, progress: bool = False) -> Alignment:
    """Alignment diagnostics (module docstring) of each policy of ``policies`` (P, 16) on the same flows.

    Flows ``start .. start + n_flows - 1`` of ``(seed, stream)`` (the realizations every kernel of the package
    sees for them); (a, sigma_par) sampled every ``sample_steps`` dt (a divisor of every decision interval:
    1 always is); counterfactuals against the joint action ``reference`` (default naive's, both toward).
    Linear (tangent) model only.
    """
    import time

    params = check_params(params)
    if params.observation != "paper":  # the kernel's per-state sums and its first state are the 16 paper states
        fail("observation", "must be 'paper' (the alignment is measured over the paper's 16 states)",
             params.observation)
    pols = check_policies(policies, observation=params.observation)
    P = pols.shape[0]
    n_flows = check_count("n_flows", n_flows, 2)
    seed = check_seed("seed", seed)
    if isinstance(stream, str):
        check_choice("stream", stream, tuple(STREAMS))
    else:
        stream = check_int("stream", stream, 0)
    start = check_int("start", start, 0)
    if start % BLOCK:
        fail("start", f"must be a multiple of the block size {BLOCK}", start)
    reference = check_int("reference", reference, 0, N_ACTIONS - 1)
    model = params.model()
    sample_steps = check_int("sample_steps", sample_steps, 1)
    if np.any(model.steps % sample_steps):
        fail("sample_steps", f"must divide every decision interval (steps {sorted(set(model.steps.tolist()))})",
             sample_steps)
    if labels is None:
        labels = tuple(f"policy {p}" for p in range(P))
    labels = tuple(str(x) for x in labels)
    if len(labels) != P:
        fail("labels", f"must name each of the {P} policies", labels)
    check_memory("n_flows", n_flows, alignment_bytes(P),
                 split=f"split the flows into calls with start = multiples of {BLOCK}")
    out_time = np.zeros((P, n_flows, 2))
    out_count = np.zeros((P, n_flows, N_STATES), dtype=np.int64)
    out_state = np.zeros((P, n_flows, N_STATES, 2))
    out_cf = np.zeros((P, n_flows, N_STATES, 3))
    out_lambda = np.zeros((P, n_flows))
    models = (model,)
    re = allocate_realizations(model, unit=sample_steps)
    maps = (allocate_maps(model),)
    t0 = time.perf_counter()

    def run(rng, offset, count):
        _block_alignment(rng, models, sample_steps, count, pols, reference, re, maps, out_time, out_count,
                         out_state, out_cf, out_lambda, offset)

    for_each_block(n_flows, seed, stream, start, run, progress="alignment" if progress else None)
    return Alignment(pols, labels, out_time, out_count, out_state, out_cf, out_lambda, params, seed, stream, start,
                     reference, sample_steps, time.perf_counter() - t0)


# ---------------------------------------------------------------------------
# 3. both for a study: the best learned policies, naive and passive
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Mechanism:
    """The counter-rotation table of a study and the alignment of its best policies at some betas
    (:func:`mechanism_summary`).  rows: beta -> the row of its best policy in ``alignment`` (counterfactuals
    against the naive action) and in ``versus_passive`` (the same flows, counterfactuals against passive)."""

    table: CounterRotationTable
    alignment: Alignment
    rows: dict
    versus_passive: Alignment | None = None

    def row(self, beta: float) -> int:
        b = self.table.beta_index(beta)
        key = float(self.table.betas[b])
        if key not in self.rows:
            fail("beta", f"must be one of the measured betas {', '.join(f'{x:g}' for x in self.rows)}", beta)
        return self.rows[key]

    def summary(self) -> list:
        """One JSON-ready row per measured beta: the counter-rotating states of its best policy; the time
        averages of a and sigma_par minus naive's and passive's (paired); in the counter-rotating states the
        counterfactual gains over the naive action (a, sigma_par, log growth) and the own-trajectory
        difference from naive; the verdict (None where the policy counter-rotates nowhere)."""
        al = self.alignment
        out = []
        for beta, p in self.rows.items():
            states = al.counter_rotating_states(p)
            row = {"beta": beta, "policy": al.policies[p].tolist(), "counter_rotating_states": list(states),
                   "time_alignment": al.time_average(p), "time_sigma_par": al.time_average(p, "sigma_par")}
            for base in ("naive", "passive"):
                row[f"time_alignment_minus_{base}"] = al.time_difference(p, base)
                row[f"time_sigma_par_minus_{base}"] = al.time_difference(p, base, "sigma_par")
            if states:
                row["decisions_in_states"] = al.decisions(p, states)
                row["share_of_decisions"] = al.decisions(p, states) / al.decisions(p)
                for what in _WHAT:
                    row[f"counterfactual_{what}"] = al.counterfactual(p, states, what)
                row["own_alignment_minus_naive"] = al.conditional_difference(p, "naive", states)
                for name, group in (("contracting", CONTRACTING), ("expanding", EXPANDING)):
                    part = [s for s in states if s in group]
                    row[f"counterfactual_alignment_{name}"] = al.counterfactual(p, part) if part else None
                    row[f"verdict_{name}"] = al.verdict(p, part).to_dict() if part else None
                if self.versus_passive is not None:
                    row["counterfactual_alignment_vs_passive"] = self.versus_passive.counterfactual(p, states)
                    row["counterfactual_growth_vs_passive"] = self.versus_passive.counterfactual(p, states, "growth")
                row["verdict"] = al.verdict(p).to_dict()
            else:
                row["verdict"] = None
            out.append(row)
        return out

    def text(self) -> str:
        """:meth:`summary` as lines of text (what chapter 7 prints), folded at the book's text column."""
        al = self.alignment
        na_a, na_s = al.time_average("naive"), al.time_average("naive", "sigma_par")
        pa_a = al.time_average("passive")
        lines = [f"alignment a = cos^2(R, compressing direction of the strain) on {al.scale}; "
                 f"time averages: naive a = {na_a[0]:.4f} +- {na_a[1]:.4f} (sigma_par {na_s[0]:+.4f}), "
                 f"passive a = {pa_a[0]:.4f} +- {pa_a[1]:.4f}; random direction 0.5"]
        for r in self.summary():
            d, ds = r["time_alignment_minus_naive"], r["time_sigma_par_minus_naive"]
            lines.append(f"beta = {r['beta']:g}: counter-rotates in {r['counter_rotating_states'] or 'no state'}; "
                         f"time-average a - naive {d[0]:+.4f} +- {d[1]:.4f}, sigma_par - naive "
                         f"{ds[0]:+.4f} +- {ds[1]:.4f}")
            if r["verdict"] is not None:
                ca, cs, cg = r["counterfactual_alignment"], r["counterfactual_sigma_par"], r["counterfactual_growth"]
                lines.append(f"   in those states ({r['decisions_in_states']:,} decisions, "
                             f"{100 * r['share_of_decisions']:.1f}% of all), its action - naive's from the same R: "
                             f"a {ca[0]:+.4f} +- {ca[1]:.4f}, sigma_par {cs[0]:+.4f} +- {cs[1]:.4f}, "
                             f"ln growth {cg[0]:+.4f} +- {cg[1]:.4f}")
                split = []
                for name in ("contracting", "expanding"):
                    part = r[f"counterfactual_alignment_{name}"]
                    if part is not None:
                        split.append(f"{name} states a {part[0]:+.4f} +- {part[1]:.4f}")
                lines.append(f"   split: {'; '.join(split)}")
                if "counterfactual_alignment_vs_passive" in r:
                    cp, gp = r["counterfactual_alignment_vs_passive"], r["counterfactual_growth_vs_passive"]
                    lines.append(f"   against the passive action instead: a {cp[0]:+.4f} +- {cp[1]:.4f}, "
                                 f"ln growth {gp[0]:+.4f} +- {gp[1]:.4f}")
                lines.append(f"   verdict: {r['verdict']['answer']} (effect {r['verdict']['effect']:+.4f}, "
                             f"detectable {r['verdict']['detectable']:.4f})")
        return wrap_lines("\n".join(lines))


def mechanism_summary(study, betas=(0.0, 0.3, 0.5), n_flows: int = 20_000, seed: int = 0, stream: str = "test",
                      sample_steps: int = 1, versus_passive: bool = True, progress: bool = False) -> Mechanism:
    """:func:`counter_rotation_table` of ``study`` and :func:`measure_alignment` of its best policies at
    ``betas`` with naive and passive, on the same ``n_flows`` flows of ``(seed, stream)`` at the study's
    parameters.  (Stream "test" by default: flows the study's choice of best runs did not see.)  With
    ``versus_passive``, the same flows again with the passive action as the counterfactual's reference: it
    tells "counter-rotating aligns" from "swimming toward each other along a stale direction de-aligns"."""
    table = counter_rotation_table(study)
    idx = [table.beta_index(b) for b in np.atleast_1d(betas)]
    if len(set(idx)) != len(idx):
        fail("betas", "must be distinct betas of the study", betas)
    pols = [study.best_policies[b] for b in idx] + [naive(), passive()]
    labels = [f"learned beta={table.betas[b]:g}" for b in idx] + ["naive", "passive"]
    al = measure_alignment(np.array(pols), study.params, n_flows, seed, stream, sample_steps=sample_steps,
                           labels=labels, progress=progress)
    vp = None
    if versus_passive:
        vp = measure_alignment(np.array(pols), study.params, n_flows, seed, stream, reference=PASSIVE,
                               sample_steps=sample_steps, labels=labels, progress=progress)
    return Mechanism(table, al, {float(table.betas[b]): i for i, b in enumerate(idx)}, vp)


def swimming_efficiency(params: ControlParams | None = None, n_flows: int = 4096, seed: int = 0,
                        stream: str = "test") -> np.ndarray:
    """Per state, how much swimming toward each other (the naive action) reduces ln|R| over one decision
    interval, against passive from the same R(t_j) on the same flow, in units of the tau -> 0 line's rate
    2 f tau: (16, 2) rows (efficiency, stderr).

    The tau -> 0 line of Eq. (linearity_Rlambda_Re) (chapter 5) takes every unit of swimming time to reduce
    ln|R| by f per swimmer, whatever the state: the line's slope f / lambda_norm.  At a finite tau the speed
    is f dX(t_j), set at the decision (Eq. velocity), and the direction is held: where the flow rotates R
    strongly the held direction goes stale (efficiency < 1), while where it contracts R without turning it,
    the held speed grows against the shrinking separation (efficiency > 1).  A policy that swims only where
    the efficiency exceeds 1 lies above the line.  Measured on whole intervals (``last="drop"``, so that every
    interval lasts tau), from the counterfactual of :func:`measure_alignment` (passive's interval log growth
    minus naive's from the same R).
    """
    params = check_params(params).replace(last="drop")
    al = measure_alignment(passive()[None], params, n_flows=n_flows, seed=seed, stream=stream, reference=BOTH_TOWARD)
    rate = 2 * params.f * params.tau
    out = np.empty((N_STATES, 2))
    for s in range(N_STATES):
        m, se = al.counterfactual(0, (s,), "growth")
        out[s] = m / rate, se / rate
    return out
