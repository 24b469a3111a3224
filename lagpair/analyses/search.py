r"""Local search in the space of deterministic policy tables, on common random numbers.

The paper compares Q-learning's best policies with 81 heuristics; the space
holds 15^16 tables.  This module asks how far a given table is from the best
table *within single-state changes*: the neighbourhood of a table is the
16 x 14 = 224 tables that differ from it in the action of one state.

The search (:func:`local_search`) fixes a set of *selection* flows, reduces
each to its interval maps once (:class:`FlowSet`, the linear model of
:mod:`lagpair.model.linear`), and then repeats:

1. evaluate the current table and its 224 neighbours on the same selection flows
   (one batched pass, :func:`neighbourhood`);
2. for each neighbour k, the paired gain in <R_tot> = <R_lambda> + beta <R_E>
   (Eq. totreward), d_k = mean over flows of R_tot(k) - R_tot(current), with its
   paired standard error se_k (``stats.mean_stderr`` of the per-flow difference);
3. among the neighbours with d_k > z se_k, move to the one with the largest d_k
   (the first one in the order of :func:`neighbours` on a tie); if there is none, stop.

Every accepted move raises the mean <R_tot> on the selection flows, so no table
is visited twice and the search ends (``max_moves`` is only a guard).

z = 3 by default, the threshold that :mod:`lagpair.analyses.claims` uses for a
difference to count.  With 224 neighbours compared at each step, a table with no
truly better neighbour still has a chance of the order of 224 x 0.13% ~ 25% of a
noise move passing z = 3 (less, since the neighbours' gains are correlated);
that is why the result of a search is judged on *held-out* flows
(:func:`evaluate_held_out`: stream "test" of ``lagpair.model.sampling``, never used
for learning, validation or selection), paired with its starting table.

Power, and the two-stage (sequential) test.  On V selection flows a single-state move has a paired
stderr of about 0.07-0.16 / sqrt(V) at tau = 0.3 (0.0016-0.0036 on 2,000 flows), so a test at z = 3 on
2,000 flows cannot see a gain below about 0.005-0.01, while the paper's protocol picks its tables on
100,000 flows, where gains of 0.002 separate them.  Deciding every neighbour on 100,000 flows is
affordable but wasteful: from a good table almost every neighbour is far worse.  Given ``confirm`` flows,
:func:`two_stage` (and so :func:`local_search`, :func:`screen_neighbourhood`) therefore

a. *screens* the candidates on the selection flows and keeps the promising ones, d_k > screen_z se_k
   (``screen_z`` = -1 by default: a neighbour whose true gain is delta is lost at the screen with
   probability Phi(-(delta / se_k + 1)), 6% for delta = 0.002 and the largest screening stderr);
b. *decides* the at most ``max_confirm`` most promising of them on the separate confirmation flows: a move
   counts when its paired gain there exceeds z stderr, so the smallest gain the decision can detect is
   :attr:`Decision.detectable` = z x its stderr on the confirmation flows.

The verdicts (:func:`local_optimum_verdict`, :func:`better_table_verdict`) are then taken on held-out
flows, as :class:`lagpair.analyses.verdicts.Verdict` s.  Pair moves (:func:`pair_moves`) test "is there a better
table that no single change reaches?" among two-state changes in the most promising states.

Costs: the neighbourhood of a table on V flows is 225 policy episodes per flow
on stored maps (a fraction of a microsecond each, ``benchmarks/bench_search.py``),
the flows' maps being computed once per search, not once per step or per
neighbour.  A :class:`FlowSet` holds 12 numbers per decision and flow (about
2 kB per flow at tau = 0.3): 10,000 flows take 20 MB.

Plain reference: :func:`neighbourhood_reference` evaluates the 225 tables one by
one with :func:`lagpair.control.evaluation.evaluate` on the same flows; the batched
:func:`neighbourhood` equals it bit for bit (tests/test_search.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lagpair._runtime.jit import jit, jit_inline
from lagpair.model.actions import N_ACTIONS
from lagpair.control.evaluation import Evaluation, policy_episodes_with
from lagpair.extensions import evaluate
from lagpair.extensions import observations as obs
from lagpair.extensions.observations import counter_rotation
from lagpair.model.linear import flow_maps
from lagpair.model.params import ControlParams, check_params
from lagpair.control.policies import check_policies, check_policy
from lagpair.model.sampling import BLOCK, STREAMS
from lagpair.model.states import N_STATES
from lagpair.control.stats import mean_stderr
from lagpair._runtime.checks import (check_choice, check_finite, check_int, check_nonnegative, check_positive,
                                     check_seed, fail)
from lagpair.conventions import N_OBSERVATION_STATES
from lagpair.analyses.verdicts import Verdict, check_z, verdict

__all__ = [
    "Z_DEFAULT",
    "table_row",
    "N_NEIGHBOURS",
    "FlowSet",
    "flow_set",
    "evaluate_on",
    "neighbours",
    "neighbourhood",
    "neighbourhood_reference",
    "SCREEN_Z",
    "MAX_CONFIRM",
    "Decision",
    "two_stage",
    "screen_neighbourhood",
    "pair_moves",
    "Move",
    "SearchResult",
    "local_search",
    "random_tables",
    "best_table",
    "HeldOut",
    "HeldOutReport",
    "evaluate_held_out",
    "held_out_on",
    "local_optimum_verdict",
    "better_table_verdict",
    "verdicts_markdown",
    "chapter_verdicts",
    "noise_check",
    "noise_table",
    "noise_glue",
    "best_searched",
    "comparison_table",
    "moves_table",
]

#: Default significance threshold of a move, in paired standard errors (as in lagpair.analyses.claims).
Z_DEFAULT = 3.0
#: Single-state changes of a table: 16 states x 14 other actions.
N_NEIGHBOURS = N_STATES * (N_ACTIONS - 1)
#: Screening threshold of the two-stage test, in paired stderrs on the selection flows (module docstring).
SCREEN_Z = -1.0
#: At most this many screened candidates are decided on the confirmation flows, the best screened first.
MAX_CONFIRM = 8


# ---------------------------------------------------------------------------
# flows reduced once, policies evaluated on them
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class FlowSet:
    """Flows start .. start + n_flows - 1 of (seed, stream), reduced to their interval maps once.

    G (V, J+1, 4), Phi, Psi (V, J, 4), theta (V,): the maps of
    :func:`lagpair.model.linear.flow_maps` (the same realizations, bit for bit, as
    :func:`lagpair.control.evaluation.evaluate` with the same arguments sees).
    """

    params: ControlParams
    seed: int
    stream: str
    start: int
    G: np.ndarray
    Phi: np.ndarray
    Psi: np.ndarray
    theta: np.ndarray

    @property
    def n_flows(self) -> int:
        return int(self.theta.shape[0])

    def describe(self) -> str:
        return f"{self.n_flows:,} flows from {self.start} of stream {self.stream!r}, seed {self.seed}"


def table_row(tables, table) -> int:
    """The row of ``table`` in ``tables`` (P, S), the tables evaluated on a set of held-out flows (ValueError
    if it is not among them)."""
    t = check_policy(table, "table", n_states=tables.shape[1])
    hit = np.flatnonzero(np.all(tables == t, axis=1))
    if hit.size == 0:
        raise ValueError(f"table {t.tolist()} was not evaluated on these held-out flows")
    return int(hit[0])


def flow_set(params: ControlParams | None = None, n_flows: int = 5_000, seed: int = 0, stream: str = "validation",
             start: int = 0) -> FlowSet:
    """The maps of ``n_flows`` flows of (seed, stream) from ``start`` (a multiple of ``sampling.BLOCK``)."""
    params = check_params(params)
    n_flows = check_int("n_flows", n_flows, 2)
    seed = check_seed("seed", seed)
    check_choice("stream", stream, tuple(STREAMS))
    start = check_int("start", start, 0)
    if start % BLOCK:
        fail("start", f"must be a multiple of the block size {BLOCK}", start)
    G, Phi, Psi, theta = flow_maps(params, n_flows, seed, stream, start)
    as_rows = lambda a: np.ascontiguousarray(a.reshape(a.shape[0], a.shape[1], 4))  # noqa: E731 - (2, 2) -> 4
    return FlowSet(params, seed, stream, start, as_rows(G), as_rows(Phi), as_rows(Psi), np.ascontiguousarray(theta))


@jit_inline
def _episodes_on_maps_with(observe, model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    """Every policy through every stored flow: out_*[p, v] (:func:`lagpair.control.evaluation.policy_episodes_with`
    with the observation kernel ``observe``)."""
    no_counts = np.zeros((0, 0, 3), dtype=np.int64)
    for v in range(theta.shape[0]):
        policy_episodes_with(observe, model, G[v], Phi[v], Psi[v], theta[v], policies, out_lambda, out_E, no_counts, v)


# one wrapper of _episodes_on_maps_with per observation model, so that numba keeps each on disk
@jit
def _on_maps_paper(model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    _episodes_on_maps_with(obs.observe_paper, model, G, Phi, Psi, theta, policies, out_lambda, out_E)


@jit
def _on_maps_fine(model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    _episodes_on_maps_with(obs.observe_fine, model, G, Phi, Psi, theta, policies, out_lambda, out_E)


@jit
def _on_maps_vorticity(model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    _episodes_on_maps_with(obs.observe_vorticity, model, G, Phi, Psi, theta, policies, out_lambda, out_E)


@jit
def _on_maps_prev_action(model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    _episodes_on_maps_with(obs.observe_prev_action, model, G, Phi, Psi, theta, policies, out_lambda, out_E)


@jit
def _on_maps_change(model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    _episodes_on_maps_with(obs.observe_change, model, G, Phi, Psi, theta, policies, out_lambda, out_E)


@jit
def _on_maps_ahead(model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    _episodes_on_maps_with(obs.observe_ahead, model, G, Phi, Psi, theta, policies, out_lambda, out_E)


_ON_MAPS = {"paper": _on_maps_paper, "fine": _on_maps_fine, "vorticity": _on_maps_vorticity,
            "prev_action": _on_maps_prev_action, "change": _on_maps_change, "ahead": _on_maps_ahead}


def _check_flows(flows, name: str = "flows") -> FlowSet:
    """``flows`` a FlowSet whose maps have the shapes the kernel reads for its params: G (V, J+1, 4), Phi and
    Psi (V, J, 4), theta (V,), float64 and C-contiguous, V >= 1, J the params' decisions."""
    if not isinstance(flows, FlowSet):
        fail(name, "must be a FlowSet (lagpair.analyses.search.flow_set)", type(flows).__name__)
    if not isinstance(flows.params, ControlParams):
        fail(name, "must hold the ControlParams of its maps", type(flows.params).__name__)
    J = flows.params.n_decisions
    theta = flows.theta
    V = theta.shape[0] if isinstance(theta, np.ndarray) and theta.ndim == 1 else -1
    want = {"G": (V, J + 1, 4), "Phi": (V, J, 4), "Psi": (V, J, 4), "theta": (V,)}
    for field, shape in want.items():
        arr = getattr(flows, field)
        if not (isinstance(arr, np.ndarray) and V >= 1 and arr.shape == shape and arr.dtype == np.float64
                and arr.flags.c_contiguous):
            fail(name, f"must hold the maps of flow_set: {field} a C-contiguous float64 array of shape "
                       f"{shape if V >= 1 else '(V >= 1, ...)'}",
                 f"{type(arr).__name__} {getattr(arr, 'shape', '')} {getattr(arr, 'dtype', '')}".strip())
    return flows


def _observation(flows: FlowSet) -> str:
    return flows.params.observation


def evaluate_on(flows: FlowSet, policies) -> Evaluation:
    """R_lambda (Eq. totalRlambda) and R_E (Eq. rE summed) of each of ``policies`` (P, S) on the stored ``flows``
    (S the states of ``flows.params.observation``).

    The same numbers, bit for bit, as ``evaluation.evaluate(policies, flows.params,
    flows.n_flows, flows.seed, stream=flows.stream, start=flows.start)``, without
    computing the flows again.
    """
    flows = _check_flows(flows)
    pol = check_policies(policies, observation=_observation(flows))
    P, V = pol.shape[0], flows.n_flows
    out_lambda = np.empty((P, V))
    out_E = np.empty((P, V))
    _ON_MAPS[flows.params.observation](flows.params.model(), flows.G, flows.Phi, flows.Psi, flows.theta, pol, out_lambda, out_E)
    return Evaluation(out_lambda, out_E, flows.params, flows.seed, "linear")


# ---------------------------------------------------------------------------
# the neighbourhood of a table
# ---------------------------------------------------------------------------

def neighbours(policy, observation: str = "paper"):
    """The 224 single-state changes of ``policy``: (tables (224, 16), states (224,), actions (224,)).

    Row k sets state ``states[k]`` to action ``actions[k]``; rows run over the
    states in order and, within a state, over the other 14 actions in order.  Under a richer
    ``observation`` (``conventions.OBSERVATIONS``) the table has S states and S x 14 neighbours.
    """
    pol = check_policy(policy, observation=observation)
    S = pol.size
    states = np.repeat(np.arange(S), N_ACTIONS - 1)
    actions = np.array([a for s in range(S) for a in range(N_ACTIONS) if a != pol[s]], dtype=np.int64)
    tables = np.tile(pol, (states.size, 1))
    tables[np.arange(states.size), states] = actions
    return tables, states, actions


def neighbourhood(policy, flows: FlowSet) -> Evaluation:
    """``policy`` (row 0) and its 224 neighbours (rows 1.., order of :func:`neighbours`) on ``flows``, batched."""
    flows = _check_flows(flows)
    tables, _, _ = neighbours(policy, _observation(flows))
    return evaluate_on(flows, np.vstack([check_policy(policy, observation=_observation(flows))[None], tables]))


def neighbourhood_reference(policy, params: ControlParams | None = None, n_flows: int = 5_000, seed: int = 0,
                            stream: str = "validation", start: int = 0) -> Evaluation:
    """Plain reference of :func:`neighbourhood`: the 225 tables evaluated one by one by ``evaluation.evaluate``.

    Each call recomputes the flows (225 flow passes instead of one); the numbers
    are the batched ones, bit for bit.
    """
    observation = check_params(params).observation
    tables, _, _ = neighbours(policy, observation)
    tables = np.vstack([check_policy(policy, observation=observation)[None], tables])
    evs = [evaluate(t, params, n_flows=n_flows, seed=seed, stream=stream, start=start) for t in tables]
    return Evaluation(np.vstack([e.R_lambda for e in evs]), np.vstack([e.R_E for e in evs]), evs[0].params,
                      evs[0].seed, "linear")


# ---------------------------------------------------------------------------
# one decision: screen on the selection flows, decide on the confirmation flows
# ---------------------------------------------------------------------------

def _describe(flows) -> tuple:
    return (flows.seed, flows.stream, flows.start, flows.n_flows)


@dataclass(frozen=True)
class Decision:
    """Candidates (M, 16) against a ``base`` table at weight ``beta``, decided in one or two stages.

    screen_gain, screen_stderr (M,): the paired <R_tot> gain candidate - base (Eq. totreward) on the
    selection flows; ``confirmed`` (K,): the indices of the candidates decided on the decision flows, with
    their paired ``gain``, ``stderr`` (K,) there.  The decision flows are the confirmation flows
    (``confirmation`` = (seed, stream, start, n_flows)) in a two-stage test and the selection flows
    themselves otherwise (then every candidate is decided: ``confirmed`` = all).  base_value, base_stderr:
    <R_tot> of the base table on the decision flows.
    """

    beta: float
    z: float
    screen_z: float | None
    base: np.ndarray
    candidates: np.ndarray
    screen_gain: np.ndarray
    screen_stderr: np.ndarray
    confirmed: np.ndarray
    gain: np.ndarray
    stderr: np.ndarray
    base_value: float
    base_stderr: float
    selection: tuple
    confirmation: tuple | None = None

    @property
    def two_stage(self) -> bool:
        return self.confirmation is not None

    @property
    def n_decision_flows(self) -> int:
        return (self.confirmation or self.selection)[3]

    @property
    def passing(self) -> np.ndarray:
        """Indices (into the candidates) whose decided gain exceeds z stderr, largest gain first."""
        ok = self.gain > self.z * self.stderr
        order = np.argsort(-self.gain[ok], kind="stable")
        return self.confirmed[ok][order]

    @property
    def best(self) -> int:
        """Index of the candidate with the largest decided gain (the largest screened one if none was decided;
        the first on a tie)."""
        if self.confirmed.size:
            return int(self.confirmed[int(np.argmax(self.gain))])
        return int(np.argmax(self.screen_gain))

    @property
    def best_table(self) -> np.ndarray:
        return self.candidates[self.best]

    @property
    def detectable(self) -> np.ndarray:
        """z stderr of each decided candidate: the smallest gain the decision can tell from none."""
        return self.z * self.stderr


def two_stage(base, candidates, beta: float, flows: FlowSet, confirm: FlowSet | None = None, z: float = Z_DEFAULT,
              screen_z: float = SCREEN_Z, max_confirm: int = MAX_CONFIRM) -> Decision:
    """Decide which of ``candidates`` (M, 16) beat the table ``base`` in <R_tot> at ``beta`` (Eq. totreward).

    All candidates and the base are evaluated once on the selection ``flows`` (paired gains d_k, se_k).
    Without ``confirm`` that is the decision (one stage, as the original :func:`local_search`).  With
    ``confirm`` (flows disjoint from ``flows``), the candidates with d_k > ``screen_z`` se_k, at most
    ``max_confirm`` of them with the largest d_k, are evaluated again with the base on ``confirm``, and the
    decision uses only those flows: a candidate passes when its paired gain there exceeds ``z`` stderr.
    """
    flows = _check_flows(flows)
    base = check_policy(base, "base", observation=_observation(flows))
    cand = check_policies(candidates, "candidates", observation=_observation(flows))
    beta = check_nonnegative("beta", beta)
    z = check_positive("z", z)
    R = evaluate_on(flows, np.vstack([base[None], cand])).R_tot(beta)
    d, se = mean_stderr(R[1:] - R[0], axis=-1)
    d, se = np.atleast_1d(d), np.atleast_1d(se)
    if confirm is None:
        m0, s0 = mean_stderr(R[0])
        return Decision(beta, z, None, base, cand, d, se, np.arange(len(cand)), d, se, float(m0), float(s0),
                        _describe(flows))
    confirm = _check_flows(confirm, "confirm")
    if _observation(confirm) != _observation(flows):
        fail("confirm", f"must be flows of the selection flows' observation model {_observation(flows)!r}",
             _observation(confirm))
    if (confirm.seed, confirm.stream) == (flows.seed, flows.stream) and (
            confirm.start < flows.start + flows.n_flows and flows.start < confirm.start + confirm.n_flows):
        raise ValueError("confirm: the confirmation flows overlap the selection flows; take another range")
    screen_z = check_finite("screen_z", screen_z)
    max_confirm = check_int("max_confirm", max_confirm, 1)
    promising = np.flatnonzero(d > screen_z * se)
    keep = promising[np.argsort(-d[promising], kind="stable")[:max_confirm]]
    keep = np.sort(keep)
    Rc = evaluate_on(confirm, np.vstack([base[None], cand[keep]])).R_tot(beta)
    m0, s0 = mean_stderr(Rc[0])
    if keep.size:
        g, gs = mean_stderr(Rc[1:] - Rc[0], axis=-1)
    else:
        g, gs = np.empty(0), np.empty(0)
    return Decision(beta, z, float(screen_z), base, cand, d, se, keep, np.atleast_1d(g), np.atleast_1d(gs),
                    float(m0), float(s0), _describe(flows), _describe(confirm))


def screen_neighbourhood(table, beta: float, flows: FlowSet, confirm: FlowSet | None = None, z: float = Z_DEFAULT,
                         screen_z: float = SCREEN_Z, max_confirm: int = MAX_CONFIRM) -> Decision:
    """:func:`two_stage` on the 224 neighbours of ``table`` (order of :func:`neighbours`)."""
    cand, _, _ = neighbours(table, _observation(_check_flows(flows)))
    return two_stage(table, cand, beta, flows, confirm, z, screen_z, max_confirm)


def pair_moves(decision: Decision, n_states: int = 4):
    """Two-state changes of ``decision.base`` in its most promising states: (tables (P, 16), states (P, 2)).

    ``decision`` is a :func:`screen_neighbourhood` of the base; its states are ranked by the largest screened
    gain of their single changes, and every pair of the ``n_states`` best, with every pair of other actions
    (14 x 14 per pair of states), is returned: C(n_states, 2) x 196 tables.
    """
    if not isinstance(decision, Decision):
        fail("decision", "must be a Decision (screen_neighbourhood)", type(decision).__name__)
    S = np.shape(decision.base)[0] if np.ndim(decision.base) == 1 else 0
    if S not in N_OBSERVATION_STATES.values():
        fail("decision", "must be a screen_neighbourhood of a table", f"base of shape {np.shape(decision.base)}")
    base = check_policy(decision.base, "base", n_states=S)
    n_states = check_int("n_states", n_states, 2)
    if decision.candidates.shape[0] != S * (N_ACTIONS - 1) or decision.screen_gain.shape != (S * (N_ACTIONS - 1),):
        fail("decision", f"must be a screen_neighbourhood ({S * (N_ACTIONS - 1)} single changes)",
             decision.candidates.shape[0])
    best_per_state = decision.screen_gain.reshape(S, N_ACTIONS - 1).max(axis=1)
    top = np.sort(np.argsort(-best_per_state, kind="stable")[:min(n_states, S)])
    tables, states = [], []
    for i, s in enumerate(top):
        for t in top[i + 1:]:
            for a in range(N_ACTIONS):
                for b in range(N_ACTIONS):
                    if a != base[s] and b != base[t]:
                        new = base.copy()
                        new[s], new[t] = a, b
                        tables.append(new)
                        states.append((s, t))
    return np.array(tables, dtype=np.int64), np.array(states, dtype=np.int64)


# ---------------------------------------------------------------------------
# the search
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Move:
    """One accepted move: ``state`` changed from action ``old`` to ``new``.

    gain, stderr: the paired <R_tot> difference new table - old table at the
    search's beta (Eq. totreward) on the decision flows (the confirmation flows of a two-stage search, the
    selection flows otherwise), and its standard error; screen_gain, screen_stderr: the same on the
    selection flows; counter: ``extensions.observations.counter_rotation`` of the new action in that state (+1 an
    anticlockwise turn against a clockwise flow, -1 the opposite, 0 neither).
    """

    state: int
    old: int
    new: int
    gain: float
    stderr: float
    counter: int
    screen_gain: float = float("nan")
    screen_stderr: float = float("nan")

    @property
    def z(self) -> float:
        return self.gain / self.stderr if self.stderr > 0 else np.inf


@dataclass(frozen=True)
class SearchResult:
    """The path of one local search at one beta.

    tables (n_moves + 1, 16): the start, then the table after each move;
    moves: the accepted :class:`Move` s; value, value_stderr (n_moves + 1,): <R_tot>
    of each table on the decision flows; converged: True if the search stopped
    because no neighbour passed the threshold (False: it hit ``max_moves``);
    label: a name for the start (e.g. "learned"); selection: (seed, stream, start, n_flows)
    of the selection flows; confirmation: the same for the confirmation flows (None: one stage);
    decisions: the :class:`Decision` on the neighbourhood of each table of the path.
    """

    beta: float
    z: float
    tables: np.ndarray
    moves: tuple
    value: np.ndarray
    value_stderr: np.ndarray
    converged: bool
    label: str
    selection: tuple
    confirmation: tuple | None = None
    decisions: tuple = ()

    @property
    def n_flows(self) -> int:
        """The number of flows the moves were decided on."""
        return (self.confirmation or self.selection)[3]

    @property
    def start(self) -> np.ndarray:
        return self.tables[0]

    @property
    def final(self) -> np.ndarray:
        return self.tables[-1]

    @property
    def n_moves(self) -> int:
        return len(self.moves)

    @property
    def changed_states(self) -> np.ndarray:
        """The states whose action differs between the start and the final table."""
        return np.flatnonzero(self.start != self.final)

    def selection_gain(self) -> float:
        """<R_tot> final - start on the decision flows (the sum of the accepted gains, up to round-off)."""
        return float(self.value[-1] - self.value[0])


def local_search(start, beta: float, flows: FlowSet, z: float = Z_DEFAULT, max_moves: int = 100,
                 label: str = "", confirm: FlowSet | None = None, screen_z: float = SCREEN_Z,
                 max_confirm: int = MAX_CONFIRM) -> SearchResult:
    """Best-improvement local search over single-state changes from the table ``start``, at weight ``beta``.

    See the module docstring for the rule: at each step the 224 neighbours are decided by
    :func:`screen_neighbourhood` (on the selection ``flows`` alone, or screened there and decided on the
    ``confirm`` flows); the search moves to the neighbour with the largest paired gain in
    <R_tot> = <R_lambda> + beta <R_E> (Eq. totreward) among those whose gain exceeds ``z`` paired standard
    errors, and stops when none does (or after ``max_moves`` moves).
    """
    flows = _check_flows(flows)
    observation = _observation(flows)
    table = check_policy(start, "start", observation=observation).copy()
    beta = check_nonnegative("beta", beta)
    z = check_positive("z", z)
    max_moves = check_int("max_moves", max_moves, 0)
    tables, moves, value, value_se, decisions = [table.copy()], [], [], [], []
    converged = False
    while True:
        dec = screen_neighbourhood(table, beta, flows, confirm, z, screen_z, max_confirm)
        decisions.append(dec)
        value.append(dec.base_value)
        value_se.append(dec.base_stderr)
        passing = dec.passing
        if passing.size == 0:
            converged = True
            break
        if len(moves) == max_moves:
            break
        k = int(passing[0])
        j = int(np.flatnonzero(dec.confirmed == k)[0])
        s = int(np.flatnonzero(dec.candidates[k] != table)[0])
        a = int(dec.candidates[k, s])
        new = table.copy()
        new[s] = a
        moves.append(Move(s, int(table[s]), a, float(dec.gain[j]), float(dec.stderr[j]),
                          int(counter_rotation(new, observation)[s]), float(dec.screen_gain[k]), float(dec.screen_stderr[k])))
        table = new
        tables.append(table.copy())
    return SearchResult(beta=beta, z=z, tables=np.stack(tables), moves=tuple(moves), value=np.array(value),
                        value_stderr=np.array(value_se), converged=converged, label=str(label),
                        selection=_describe(flows), confirmation=None if confirm is None else _describe(confirm),
                        decisions=tuple(decisions))


def random_tables(count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` tables with every action uniform over the 15 joint actions, drawn from ``rng``, (count, 16)."""
    count = check_int("count", count, 1)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng.integers(0, N_ACTIONS, size=(count, N_STATES)).astype(np.int64)


def best_table(tables, beta: float, flows: FlowSet) -> int:
    """Row of ``tables`` (P, 16) with the highest <R_tot> at ``beta`` (Eq. totreward) on ``flows`` (first on a tie)."""
    beta = check_nonnegative("beta", beta)
    return int(np.argmax(evaluate_on(flows, tables).R_tot(beta).mean(axis=-1)))


# ---------------------------------------------------------------------------
# the verdict on held-out flows
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class HeldOutReport:
    """A search judged on held-out flows (paired on them).

    value, value_stderr (n_moves + 1,): <R_tot> of each table of the path;
    gain, gain_stderr: final - start, paired; move_gain, move_gain_stderr (n_moves,):
    each move's paired gain; selection_gain, selection_move_gain: the same
    differences on the selection flows (where the moves were chosen).
    """

    label: str
    beta: float
    n_moves: int
    value: np.ndarray
    value_stderr: np.ndarray
    gain: float
    gain_stderr: float
    move_gain: np.ndarray
    move_gain_stderr: np.ndarray
    selection_gain: float
    selection_move_gain: np.ndarray


@dataclass(frozen=True)
class HeldOut:
    """Distinct tables (U, 16) evaluated once on held-out flows; look-ups by table."""

    tables: np.ndarray
    evaluation: Evaluation
    stream: str
    start: int

    @property
    def n_flows(self) -> int:
        return self.evaluation.n_flows

    def describe(self) -> str:
        return f"{self.n_flows:,} flows from {self.start} of stream {self.stream!r}, seed {self.evaluation.seed}"

    def row(self, table) -> int:
        """Row of ``table`` in :attr:`tables` (ValueError if it was not evaluated)."""
        return table_row(self.tables, table)

    def R_tot(self, table, beta: float) -> np.ndarray:
        """Per-flow R_tot = R_lambda + beta R_E (Eq. totreward) of ``table``."""
        return self.evaluation.R_tot(check_nonnegative("beta", beta))[self.row(table)]

    def value(self, table, beta: float):
        """(mean, stderr) of <R_tot> of ``table`` at ``beta``."""
        m, s = mean_stderr(self.R_tot(table, beta))
        return float(m), float(s)

    def difference(self, table, other, beta: float):
        """(mean, stderr) of the paired <R_tot> difference ``table`` - ``other`` at ``beta``."""
        m, s = mean_stderr(self.R_tot(table, beta) - self.R_tot(other, beta))
        return float(m), float(s)

    def objectives(self, tables) -> np.ndarray:
        """(<R_lambda>, <R_E>) of each of ``tables`` (P, 16), (P, 2): the points of the front."""
        rows = [self.row(t) for t in check_policies(tables, "tables", n_states=self.tables.shape[1])]
        return np.stack([self.evaluation.R_lambda[rows].mean(-1), self.evaluation.R_E[rows].mean(-1)], axis=-1)

    def objectives_stderr(self, tables) -> np.ndarray:
        """The standard errors of :meth:`objectives`, (P, 2)."""
        rows = [self.row(t) for t in check_policies(tables, "tables", n_states=self.tables.shape[1])]
        return np.stack([mean_stderr(self.evaluation.R_lambda[rows], axis=-1)[1],
                         mean_stderr(self.evaluation.R_E[rows], axis=-1)[1]], axis=-1)

    def report(self, result: SearchResult) -> HeldOutReport:
        """The held-out verdict on one search: its path's values, its total and per-move gains."""
        beta = result.beta
        R = np.stack([self.R_tot(t, beta) for t in result.tables])
        m, s = mean_stderr(R, axis=-1)
        g, gs = mean_stderr(R[-1] - R[0])
        mg, mgs = mean_stderr(np.diff(R, axis=0), axis=-1) if result.n_moves else (np.empty(0), np.empty(0))
        return HeldOutReport(label=result.label, beta=beta, n_moves=result.n_moves, value=m, value_stderr=s,
                             gain=float(g), gain_stderr=float(gs), move_gain=np.atleast_1d(mg),
                             move_gain_stderr=np.atleast_1d(mgs), selection_gain=result.selection_gain(),
                             selection_move_gain=np.array([mv.gain for mv in result.moves]))


def _overlaps(a: tuple, b: tuple) -> bool:
    """Whether two (seed, stream, start, n_flows) ranges share a flow."""
    return (a[0], a[1]) == (b[0], b[1]) and a[2] < b[2] + b[3] and b[2] < a[2] + a[3]


def _held_out_tables(items, held: tuple, observation: str = "paper") -> np.ndarray:
    """The distinct tables of ``items`` (SearchResults: their path and the best candidate of each of their
    decisions; Decisions: their base and best candidate; tables or stacks), refusing any search or decision
    whose selection or confirmation flows overlap the ``held`` range."""
    if isinstance(items, (SearchResult, Decision, np.ndarray)):
        items = [items]
    stacks = []
    for i, item in enumerate(items):
        if isinstance(item, (SearchResult, Decision)):
            for used in (item.selection, item.confirmation):
                if used is not None and _overlaps(used, held):
                    raise ValueError(f"stream: the held-out flows {held[2]}..{held[2] + held[3] - 1} of "
                                     f"({held[0]}, {held[1]!r}) overlap the selection or confirmation flows of "
                                     f"items[{i}]; take another stream or range")
            if isinstance(item, SearchResult):
                stacks.append(item.tables)
                stacks += [d.best_table[None] for d in item.decisions]
            else:
                stacks += [item.base[None], item.best_table[None]]
        else:
            stacks.append(check_policies(item, f"items[{i}]", observation=observation))
    if not stacks:
        raise ValueError("items must hold at least one table or SearchResult")
    return np.unique(np.vstack(stacks), axis=0)


def evaluate_held_out(items, params: ControlParams | None = None, n_flows: int = 20_000, seed: int = 0,
                      stream: str = "test", start: int = 0) -> HeldOut:
    """Evaluate, once, every distinct table among ``items`` on held-out flows (default: stream "test").

    ``items``: a list mixing :class:`SearchResult` s (their whole path, and the best candidate of each of
    their decisions, is evaluated), :class:`Decision` s (base and best candidate) and tables or stacks of
    tables (e.g. the learned policies, the 81 heuristics), so that every comparison the chapter makes is
    paired on the same flows.
    """
    params = check_params(params)
    check_choice("stream", stream, tuple(STREAMS))
    n_flows = check_int("n_flows", n_flows, 2)
    seed = check_seed("seed", seed)
    start = check_int("start", start, 0)
    tables = _held_out_tables(items, (seed, stream, start, n_flows), params.observation)
    ev = evaluate(tables, params, n_flows=n_flows, seed=seed, stream=stream, start=start)
    return HeldOut(tables, ev, stream, start)


def held_out_on(items, flows: FlowSet) -> HeldOut:
    """:func:`evaluate_held_out` on flows already reduced to maps (:func:`flow_set`), the same numbers bit for
    bit (:func:`evaluate_on`): cheaper when many tables are judged on many held-out flows."""
    flows = _check_flows(flows)
    tables = _held_out_tables(items, _describe(flows), _observation(flows))
    return HeldOut(tables, evaluate_on(flows, tables), flows.stream, flows.start)


# ---------------------------------------------------------------------------
# verdicts on held-out flows (lagpair.analyses.verdicts)
# ---------------------------------------------------------------------------

def local_optimum_verdict(held: HeldOut, decision: Decision, name: str = "the table", z: float = Z_DEFAULT,
                          ) -> Verdict:
    """Is ``decision.base`` a local optimum at ``decision.beta``?  Judged on the held-out flows ``held``: the
    paired <R_tot> gain of the best decided candidate (:attr:`Decision.best`) over the base, against 0.

    "no" (not a local optimum) when the gain exceeds z paired stderr, "yes" when it is below -z stderr (the
    best single change the decision found is worse), "not resolved at this scale" otherwise.  For pair moves
    pass their :func:`two_stage` decision: the same question among two-state changes.
    """
    d, s = held.difference(decision.best_table, decision.base, decision.beta)
    kind = "single" if np.sum(decision.best_table != decision.base) == 1 else "two-state"
    return verdict(f"is {name} a local optimum at beta = {decision.beta:g} (best {kind} change - it)", d, s,
                   0.0, z, labels=("no", "yes"), scale=held.describe(), n=held.n_flows)


def better_table_verdict(held: HeldOut, table, other, beta: float, question: str, z: float = Z_DEFAULT) -> Verdict:
    """Does ``table`` beat ``other`` at ``beta``?  The paired held-out <R_tot> difference table - other
    against 0 ("yes", "no" or "not resolved at this scale")."""
    d, s = held.difference(table, other, beta)
    return verdict(question, d, s, 0.0, z, scale=held.describe(), n=held.n_flows)


def chapter_verdicts(held: HeldOut, results, learned: dict, name: str = "the learned table",
                     z: float = Z_DEFAULT) -> dict:
    """Per beta of ``learned`` (beta -> table) with a search from it among ``results`` (labelled "learned ..."):
    {"local": :func:`local_optimum_verdict` on the first decision of that search (the neighbourhood of the
    learned table), "restart": :func:`better_table_verdict` best searched from another start - learned (None
    when no other search ran at that beta), "restart_label": the start of that best other search}."""
    out = {}
    for beta, table in learned.items():
        mine = [r for r in results if r.beta == beta and r.label.startswith("learned")]
        if not mine:
            continue
        others = [r for r in results if r.beta == beta and not r.label.startswith("learned")]
        row = {"local": local_optimum_verdict(held, mine[0].decisions[0], name, z), "restart": None,
               "restart_label": None}
        if others:
            best = best_searched(others, beta)
            row["restart"] = better_table_verdict(held, best.final, table, beta,
                                                  f"does a search from another start beat {name} at beta = "
                                                  f"{beta:g}", z)
            row["restart_label"] = best.label.split(",")[0]
        out[float(beta)] = row
    return out


def noise_check(reports, z: float = Z_DEFAULT) -> dict:
    """The moves of ``reports`` (:class:`HeldOutReport` s) against selection noise: their number, how many
    have a held-out gain <= z paired stderr ("weak") and <= 0 ("negative"), and the sum of the held-out gains
    over the sum of the gains on the decision flows ("ratio": below 1 where the choice overstated them)."""
    moved = [r for r in reports if r.n_moves]
    if not moved:
        return {"n": 0, "weak": 0, "negative": 0, "ratio": float("nan")}
    sel = np.concatenate([r.selection_move_gain for r in moved])
    out = np.concatenate([r.move_gain for r in moved])
    se = np.concatenate([r.move_gain_stderr for r in moved])
    return {"n": int(sel.size), "weak": int(np.sum(out <= z * se)), "negative": int(np.sum(out <= 0)),
            "ratio": float(out.sum() / sel.sum())}


def _noise_groups(reports, z: float) -> dict:
    """:func:`noise_check` of the moves from the learned tables and of those from the other starts."""
    reports = list(reports)
    for i, r in enumerate(reports):
        if not isinstance(r, HeldOutReport):
            fail(f"reports[{i}]", "must be a HeldOutReport (HeldOut.report of a search)", type(r).__name__)
    z = check_z(z)
    return {name: noise_check([r for r in reports if r.label.startswith("learned") == pick], z)
            for name, pick in (("learned", True), ("heuristic and random", False))}


def noise_table(reports, z: float = Z_DEFAULT):
    """Chapter 8's check of the moves against selection noise as a :class:`~lagpair.analyses.tables.Table`: for
    the moves from the learned tables and for those from the heuristic and random starts, :func:`noise_check`
    (the number of moves, those whose held-out gain is at most ``z`` paired stderr and at most 0, and the
    held-out over the decided gain)."""
    from lagpair.analyses.tables import Table

    groups = _noise_groups(reports, z)
    rows = [(name, nc["n"], nc["weak"], nc["negative"], f"{nc['ratio']:.2f}") for name, nc in groups.items()]
    return Table(["moves from", "moves", f"held-out gain ≤ {z:g} stderr", "held-out gain ≤ 0",
                  "held-out / decided gain"], rows)


def noise_glue(reports, z: float = Z_DEFAULT) -> dict:
    """The held-out over the decided gain of the moves from the learned tables ("learned_ratio") and from
    the other starts ("others_ratio"), :func:`noise_check` (chapter 8)."""
    groups = _noise_groups(reports, z)
    return {"learned_ratio": groups["learned"]["ratio"], "others_ratio": groups["heuristic and random"]["ratio"]}


def verdicts_markdown(verdicts, names=None, digits: int = 4) -> str:
    """A Markdown table of :class:`~lagpair.analyses.verdicts.Verdict` s: effect +- stderr, detectable (z stderr),
    the answer; ``names`` (one per verdict) for the first column, else the questions."""
    names = [v.question for v in verdicts] if names is None else list(names)
    f = f"{{:+.{digits}f}}"
    rows = ["| | effect $\\pm$ stderr | detectable | answer |", "|:--|--:|--:|:--|"]
    for name, v in zip(names, verdicts):
        rows.append(f"| {name} | {f.format(v.effect)} $\\pm$ {v.stderr:.{digits}f} | {v.detectable:.{digits}f} "
                    f"| {v.answer} |")
    return "\n".join(rows)


# ---------------------------------------------------------------------------
# the chapter's tables
# ---------------------------------------------------------------------------

def best_searched(results, beta: float):
    """Among ``results`` at ``beta``, the one whose final table has the highest <R_tot> on the selection flows.

    The choice uses the selection flows only, so that its held-out value stays an unbiased estimate.
    """
    beta = check_nonnegative("beta", beta)
    at = [r for r in results if r.beta == beta]
    if not at:
        raise ValueError(f"beta: no search at beta = {beta}")
    return max(at, key=lambda r: r.value[-1])


def comparison_table(held: HeldOut, results, betas, learned: dict, heuristic: dict) -> str:
    """Markdown table, per beta: held-out <R_tot> of the learned table, of the best heuristic, of each search's
    final table (with its number of moves), and the paired difference best searched - learned.

    ``learned``, ``heuristic``: beta -> table; ``results``: the searches, labelled by their start.
    """
    pm = "$\\pm$"
    starts = [r.label.split(",")[0] for r in results if r.beta == betas[0]]
    head = ", ".join(starts)
    rows = [f"| $\\beta$ | learned | best heuristic | searched from {head} (moves) | best searched - learned |",
            "|--:|--:|--:|:--|--:|"]
    for beta in betas:
        lv, ls = held.value(learned[beta], beta)
        hv, hs = held.value(heuristic[beta], beta)
        at = [r for r in results if r.beta == beta]
        cells = ", ".join(f"{held.value(r.final, beta)[0]:+.4f} ({r.n_moves})" for r in at)
        best = best_searched(results, beta)
        d, ds = held.difference(best.final, learned[beta], beta)
        rows.append(f"| {beta:g} | {lv:+.4f} {pm} {ls:.4f} | {hv:+.4f} {pm} {hs:.4f} | {cells} | "
                    f"{d:+.4f} {pm} {ds:.4f} ({best.label.split(',')[0]}) |")
    return "\n".join(rows)


def moves_table(held: HeldOut, results) -> str:
    """Markdown table of every accepted move of ``results``: the state, old -> new action, the counter-rotation
    of the new action (``learning.counter_rotation``: +1 ACW against a CW flow, -1 the opposite), the gain on
    the decision flows (+- stderr, and in stderrs) and on the held-out flows (paired, +- stderr)."""
    from lagpair.model.actions import action_label
    from lagpair.model.states import state_label

    pm = "$\\pm$"
    rows = ["| search | state | old $\\to$ new action | ctr | gain: decided on | held-out |",
            "|:--|:--|:--|--:|--:|--:|"]
    for r in results:
        if not r.moves:
            rows.append(f"| {r.label} | (no move) | | | | |")
            continue
        rep = held.report(r)
        for k, mv in enumerate(r.moves):
            rows.append(f"| {r.label} | {mv.state} {state_label(mv.state)} | {action_label(mv.old)} $\\to$ "
                        f"{action_label(mv.new)} | {mv.counter:+d} | {mv.gain:+.4f} {pm} {mv.stderr:.4f} "
                        f"({mv.z:.1f}) | {rep.move_gain[k]:+.4f} {pm} {rep.move_gain_stderr[k]:.4f} |")
    return "\n".join(rows)
