r"""Local search in the space of deterministic policy tables, on common random numbers (issue 9).

The paper compares Q-learning's best policies with 81 heuristics; the space
holds 15^16 tables.  This module asks how far a given table is from the best
table *within single-state changes*: the neighbourhood of a table is the
16 x 14 = 224 tables that differ from it in the action of one state.

The search (:func:`local_search`) fixes a set of *selection* flows, reduces
each to its interval maps once (:class:`FlowSet`, the linear model of
:mod:`lagpair.linear`), and then repeats:

1. evaluate the current table and its 224 neighbours on the same selection flows
   (one batched pass, :func:`neighbourhood`);
2. for each neighbour k, the paired gain in <R_tot> = <R_lambda> + beta <R_E>
   (Eq. totreward), d_k = mean over flows of R_tot(k) - R_tot(current), with its
   paired standard error se_k (``stats.mean_stderr`` of the per-flow difference);
3. among the neighbours with d_k > z se_k, move to the one with the largest d_k
   (the first one in the order of :func:`neighbours` on a tie); if there is none, stop.

Every accepted move raises the mean <R_tot> on the selection flows, so no table
is visited twice and the search ends (``max_moves`` is only a guard).

z = 3 by default, the threshold that :mod:`lagpair.claims` uses for a
difference to count.  With 224 neighbours compared at each step, a table with no
truly better neighbour still has a chance of the order of 224 x 0.13% ~ 25% of a
noise move passing z = 3 (less, since the neighbours' gains are correlated);
that is why the result of a search is judged on *held-out* flows
(:func:`evaluate_held_out`: stream "test" of ``lagpair.sampling``, never used
for learning, validation or selection), paired with its starting table.

Costs: the neighbourhood of a table on V flows is 225 policy episodes per flow
on stored maps (a fraction of a microsecond each, ``benchmarks/bench_search.py``),
the flows' maps being computed once per search, not once per step or per
neighbour.  A :class:`FlowSet` holds 12 numbers per decision and flow (about
2 kB per flow at tau = 0.3): 10,000 flows take 20 MB.

Plain reference: :func:`neighbourhood_reference` evaluates the 225 tables one by
one with :func:`lagpair.evaluation.evaluate` on the same flows; the batched
:func:`neighbourhood` equals it bit for bit (tests/test_search.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._jit import jit
from .actions import N_ACTIONS
from .evaluation import Evaluation, evaluate, policy_episodes
from .learning import counter_rotation
from .linear import flow_maps
from .params import ControlParams, check_params
from .policies import check_policies, check_policy
from .sampling import BLOCK, STREAMS
from .states import N_STATES
from .stats import mean_stderr
from .validation import check_choice, check_int, check_nonnegative, check_positive, check_seed

__all__ = [
    "Z_DEFAULT",
    "N_NEIGHBOURS",
    "FlowSet",
    "flow_set",
    "evaluate_on",
    "neighbours",
    "neighbourhood",
    "neighbourhood_reference",
    "Move",
    "SearchResult",
    "local_search",
    "random_tables",
    "best_table",
    "HeldOut",
    "HeldOutReport",
    "evaluate_held_out",
    "best_searched",
    "comparison_table",
    "moves_table",
]

#: Default significance threshold of a move, in paired standard errors (as in lagpair.claims).
Z_DEFAULT = 3.0
#: Single-state changes of a table: 16 states x 14 other actions.
N_NEIGHBOURS = N_STATES * (N_ACTIONS - 1)


# ---------------------------------------------------------------------------
# flows reduced once, policies evaluated on them
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class FlowSet:
    """Flows start .. start + n_flows - 1 of (seed, stream), reduced to their interval maps once.

    G (V, J+1, 4), Phi, Psi (V, J, 4), theta (V,): the maps of
    :func:`lagpair.linear.flow_maps` (the same realizations, bit for bit, as
    :func:`lagpair.evaluation.evaluate` with the same arguments sees).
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


def flow_set(params: ControlParams | None = None, n_flows: int = 5_000, seed: int = 0, stream: str = "validation",
             start: int = 0) -> FlowSet:
    """The maps of ``n_flows`` flows of (seed, stream) from ``start`` (a multiple of ``sampling.BLOCK``)."""
    params = check_params(params)
    n_flows = check_int("n_flows", n_flows, 2)
    seed = check_seed("seed", seed)
    check_choice("stream", stream, tuple(STREAMS))
    start = check_int("start", start, 0)
    if start % BLOCK:
        raise ValueError(f"start must be a multiple of the block size {BLOCK}, got {start}")
    G, Phi, Psi, theta = flow_maps(params, n_flows, seed, stream, start)
    as_rows = lambda a: np.ascontiguousarray(a.reshape(a.shape[0], a.shape[1], 4))  # noqa: E731 - (2, 2) -> 4
    return FlowSet(params, seed, stream, start, as_rows(G), as_rows(Phi), as_rows(Psi), np.ascontiguousarray(theta))


@jit
def _episodes_on_maps(model, G, Phi, Psi, theta, policies, out_lambda, out_E):
    """Every policy through every stored flow: out_*[p, v] (:func:`lagpair.evaluation.policy_episodes`)."""
    no_counts = np.zeros((0, 0, 3), dtype=np.int64)
    for v in range(theta.shape[0]):
        policy_episodes(model, G[v], Phi[v], Psi[v], theta[v], policies, out_lambda, out_E, no_counts, v)


def _check_flows(flows) -> FlowSet:
    if not isinstance(flows, FlowSet):
        raise ValueError(f"flows must be a FlowSet (lagpair.search.flow_set), got {type(flows).__name__}")
    return flows


def evaluate_on(flows: FlowSet, policies) -> Evaluation:
    """R_lambda (Eq. totalRlambda) and R_E (Eq. rE summed) of each of ``policies`` (P, 16) on the stored ``flows``.

    The same numbers, bit for bit, as ``evaluation.evaluate(policies, flows.params,
    flows.n_flows, flows.seed, stream=flows.stream, start=flows.start)``, without
    computing the flows again.
    """
    flows = _check_flows(flows)
    pol = check_policies(policies)
    P, V = pol.shape[0], flows.n_flows
    out_lambda = np.empty((P, V))
    out_E = np.empty((P, V))
    _episodes_on_maps(flows.params.model(), flows.G, flows.Phi, flows.Psi, flows.theta, pol, out_lambda, out_E)
    return Evaluation(out_lambda, out_E, flows.params, flows.seed, "linear")


# ---------------------------------------------------------------------------
# the neighbourhood of a table
# ---------------------------------------------------------------------------

def neighbours(policy):
    """The 224 single-state changes of ``policy``: (tables (224, 16), states (224,), actions (224,)).

    Row k sets state ``states[k]`` to action ``actions[k]``; rows run over the
    states in order and, within a state, over the other 14 actions in order.
    """
    pol = check_policy(policy)
    states = np.repeat(np.arange(N_STATES), N_ACTIONS - 1)
    actions = np.array([a for s in range(N_STATES) for a in range(N_ACTIONS) if a != pol[s]], dtype=np.int64)
    tables = np.tile(pol, (N_NEIGHBOURS, 1))
    tables[np.arange(N_NEIGHBOURS), states] = actions
    return tables, states, actions


def neighbourhood(policy, flows: FlowSet) -> Evaluation:
    """``policy`` (row 0) and its 224 neighbours (rows 1.., order of :func:`neighbours`) on ``flows``, batched."""
    tables, _, _ = neighbours(policy)
    return evaluate_on(flows, np.vstack([check_policy(policy)[None], tables]))


def neighbourhood_reference(policy, params: ControlParams | None = None, n_flows: int = 5_000, seed: int = 0,
                            stream: str = "validation", start: int = 0) -> Evaluation:
    """Plain reference of :func:`neighbourhood`: the 225 tables evaluated one by one by ``evaluation.evaluate``.

    Each call recomputes the flows (225 flow passes instead of one); the numbers
    are the batched ones, bit for bit.
    """
    tables, _, _ = neighbours(policy)
    tables = np.vstack([check_policy(policy)[None], tables])
    evs = [evaluate(t, params, n_flows=n_flows, seed=seed, stream=stream, start=start) for t in tables]
    return Evaluation(np.vstack([e.R_lambda for e in evs]), np.vstack([e.R_E for e in evs]), evs[0].params,
                      evs[0].seed, "linear")


# ---------------------------------------------------------------------------
# the search
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Move:
    """One accepted move: ``state`` changed from action ``old`` to ``new``.

    gain, stderr: the paired <R_tot> difference new table - old table at the
    search's beta (Eq. totreward) on the selection flows, and its standard error;
    counter: ``learning.counter_rotation`` of the new action in that state (+1 an
    anticlockwise turn against a clockwise flow, -1 the opposite, 0 neither).
    """

    state: int
    old: int
    new: int
    gain: float
    stderr: float
    counter: int

    @property
    def z(self) -> float:
        return self.gain / self.stderr if self.stderr > 0 else np.inf


@dataclass(frozen=True)
class SearchResult:
    """The path of one local search at one beta.

    tables (n_moves + 1, 16): the start, then the table after each move;
    moves: the accepted :class:`Move` s; value, value_stderr (n_moves + 1,): <R_tot>
    of each table on the selection flows; converged: True if the search stopped
    because no neighbour passed the threshold (False: it hit ``max_moves``);
    label: a name for the start (e.g. "learned"); selection: (seed, stream, start, n_flows)
    of the selection flows.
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

    @property
    def n_flows(self) -> int:
        return self.selection[3]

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
        """<R_tot> final - start on the selection flows (the sum of the accepted gains, up to round-off)."""
        return float(self.value[-1] - self.value[0])


def local_search(start, beta: float, flows: FlowSet, z: float = Z_DEFAULT, max_moves: int = 100,
                 label: str = "") -> SearchResult:
    """Best-improvement local search over single-state changes from the table ``start``, at weight ``beta``.

    See the module docstring for the rule: at each step every one of the 224
    neighbours is evaluated on the same selection ``flows``; the search moves to
    the neighbour with the largest paired gain in <R_tot> = <R_lambda> + beta <R_E>
    (Eq. totreward) among those whose gain exceeds ``z`` paired standard errors,
    and stops when none does (or after ``max_moves`` moves).
    """
    table = check_policy(start, "start").copy()
    beta = check_nonnegative("beta", beta)
    flows = _check_flows(flows)
    z = check_positive("z", z)
    max_moves = check_int("max_moves", max_moves, 0)
    tables, moves, value, value_se = [table.copy()], [], [], []
    converged = False
    while True:
        cand, states, actions = neighbours(table)
        ev = evaluate_on(flows, np.vstack([table[None], cand]))
        R = ev.R_tot(beta)
        m0, s0 = mean_stderr(R[0])
        value.append(float(m0))
        value_se.append(float(s0))
        gain, se = mean_stderr(R[1:] - R[0], axis=-1)
        passing = gain > z * se
        if not passing.any():
            converged = True
            break
        if len(moves) == max_moves:
            break
        k = int(np.argmax(np.where(passing, gain, -np.inf)))
        s, a = int(states[k]), int(actions[k])
        new = table.copy()
        new[s] = a
        moves.append(Move(s, int(table[s]), a, float(gain[k]), float(se[k]), int(counter_rotation(new)[s])))
        table = new
        tables.append(table.copy())
    return SearchResult(beta=beta, z=z, tables=np.stack(tables), moves=tuple(moves), value=np.array(value),
                        value_stderr=np.array(value_se), converged=converged, label=str(label),
                        selection=(flows.seed, flows.stream, flows.start, flows.n_flows))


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
        t = check_policy(table, "table")
        hit = np.flatnonzero(np.all(self.tables == t, axis=1))
        if hit.size == 0:
            raise ValueError(f"table {t.tolist()} was not evaluated on these held-out flows")
        return int(hit[0])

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
        rows = [self.row(t) for t in check_policies(tables, "tables")]
        return np.stack([self.evaluation.R_lambda[rows].mean(-1), self.evaluation.R_E[rows].mean(-1)], axis=-1)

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


def evaluate_held_out(items, params: ControlParams | None = None, n_flows: int = 20_000, seed: int = 0,
                      stream: str = "test", start: int = 0) -> HeldOut:
    """Evaluate, once, every distinct table among ``items`` on held-out flows (default: stream "test").

    ``items``: a list mixing :class:`SearchResult` s (their whole path is
    evaluated) and tables or stacks of tables (e.g. the learned policies, the 81
    heuristics), so that every comparison the chapter makes is paired on the same flows.
    """
    params = check_params(params)
    check_choice("stream", stream, tuple(STREAMS))
    if isinstance(items, (SearchResult, np.ndarray)):
        items = [items]
    n_flows = check_int("n_flows", n_flows, 2)
    seed = check_seed("seed", seed)
    start = check_int("start", start, 0)
    stacks = []
    for i, item in enumerate(items):
        if isinstance(item, SearchResult):
            s_seed, s_stream, s_start, s_n = item.selection
            if (s_seed, s_stream) == (seed, stream) and s_start < start + n_flows and start < s_start + s_n:
                raise ValueError(f"stream: the held-out flows {start}..{start + n_flows - 1} of ({seed}, {stream!r}) "
                                 f"overlap the selection flows of items[{i}]; take another stream or range")
            stacks.append(item.tables)
        else:
            stacks.append(check_policies(item, f"items[{i}]"))
    if not stacks:
        raise ValueError("items must hold at least one table or SearchResult")
    tables = np.unique(np.vstack(stacks), axis=0)
    ev = evaluate(tables, params, n_flows=n_flows, seed=seed, stream=stream, start=start)
    return HeldOut(tables, ev, stream, start)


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
    """Text table, per beta: held-out <R_tot> of the learned table, of the best heuristic, of each search's final
    table (with its number of moves), and the paired difference best searched - learned.

    ``learned``, ``heuristic``: beta -> table; ``results``: the searches, labelled by their start.
    """
    lines = [f"held-out <R_tot> ({held.describe()}), +- stderr; (moves) of each search",
             f"{'beta':>5}  {'learned':>16}  {'best heuristic':>16}  searched from: learned, heuristic, random ...  "
             f"{'best searched - learned (paired)':>33}"]
    for beta in betas:
        lv, ls = held.value(learned[beta], beta)
        hv, hs = held.value(heuristic[beta], beta)
        at = [r for r in results if r.beta == beta]
        cells = "  ".join(f"{held.value(r.final, beta)[0]:+.4f} ({r.n_moves})" for r in at)
        best = best_searched(results, beta)
        d, ds = held.difference(best.final, learned[beta], beta)
        lines.append(f"{beta:5.2f}  {lv:+.4f} +- {ls:.4f}  {hv:+.4f} +- {hs:.4f}  {cells}  "
                     f"{d:+.4f} +- {ds:.4f} ({best.label.split(',')[0]})")
    return "\n".join(lines)


def moves_table(held: HeldOut, results) -> str:
    """Text table of every accepted move of ``results``: the state, old -> new action, the counter-rotation of the
    new action (``learning.counter_rotation``: +1 ACW against a CW flow, -1 the opposite), the gain on the
    selection flows and on the held-out flows (paired, +- stderr)."""
    from .actions import action_label
    from .states import state_label

    lines = [f"{'search':24s} {'state':34s} {'old -> new action':46s} ctr  {'gain: selection':>22s}  {'held-out':>17s}"]
    for r in results:
        if not r.moves:
            lines.append(f"{r.label:24s} (no move)")
            continue
        rep = held.report(r)
        for k, mv in enumerate(r.moves):
            change = f"{action_label(mv.old)} -> {action_label(mv.new)}"
            lines.append(f"{r.label:24s} {mv.state:2d} {state_label(mv.state):31s} {change:46s} {mv.counter:+d}  "
                         f"{mv.gain:+.4f} +- {mv.stderr:.4f} ({mv.z:4.1f})  "
                         f"{rep.move_gain[k]:+.4f} +- {rep.move_gain_stderr[k]:.4f}")
    return "\n".join(lines)
