"""The observation models beyond the paper's 16 states: what each shows the agents, as kernels and in NumPy.

``conventions.OBSERVATION`` lists them: "fine" (sigma_par, sigma_perp at 8 levels each, the cuts
``conventions.fine_cuts``), "vorticity" (the paper's state and omega = G_10 - G_01 at 4 levels,
``conventions.vorticity_cuts``), "prev_action" (the paper's state and the action taken at t_{j-1}) and
"change" (the paper's state and the signs of the change of sigma_par, sigma_perp since t_{j-1}), and
"ahead" (the paper's 16 states of the gradient at the end of the coming interval, G(t_{j+1}), seen along the
separation at the decision, R(t_j): knowledge of the coming flow).  Each is
written twice: once as a numba kernel with the signature of the paper's
:func:`lagpair.model.linear.observe_paper`, ``(model, G, j, rx, ry, prev_action, prx, pry) -> state``,
which the core's learner and evaluation take as an argument (:mod:`lagpair.extensions.kernels`), and once in
plain NumPy, :func:`observation_of_sigmas` / :func:`observation_of` (the tests' oracle).  Each richer state
of the present flow determines its paper state (:func:`paper_state`), so a 16-state table acts identically as
the richer table :func:`lift`; an "ahead" state does not (it partitions the coming gradient, not the present
one), so :func:`paper_state` refuses it and :func:`lift` lifts to it only the tables that do not depend on
the state.
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.jit import jit_inline
from lagpair.control.learning import counter_rotation as paper_counter_rotation
from lagpair.conventions import (C_STATE, COMING_OBSERVATIONS, FIRST_PREV_ACTION, OBSERVATIONS, fine_cuts,
                                 observation_code, vorticity_cuts)
from lagpair._runtime.checks import fail
from lagpair.model.actions import N_ACTIONS
from lagpair.model.linear import observe_paper
from lagpair.model.states import N_LEVELS, N_STATES, level, n_states, sigmas, state_index, state_label, \
    state_of_sigmas

__all__ = ["N_FINE_LEVELS", "OBS_PAPER", "OBS_FINE", "OBS_VORTICITY", "OBS_PREV_ACTION", "OBS_CHANGE", "OBS_AHEAD",
           "OBSERVERS", "fine_level", "observe_fine", "observe_vorticity", "observe_prev_action", "observe_change",
           "observe_ahead", "coming_index",
           "observation_of_sigmas", "observation_of", "paper_state", "lift", "counter_rotation", "table_cells",
           "observation_label"]

#: Levels of each projection in the "fine" observation (cuts ``conventions.fine_cuts``).
N_FINE_LEVELS = 8
#: The codes of the observation models (``Model.observation``): their order in ``conventions.OBSERVATIONS``.
OBS_PAPER, OBS_FINE, OBS_VORTICITY, OBS_PREV_ACTION, OBS_CHANGE, OBS_AHEAD = (OBSERVATIONS.index(name) for name in (
    "paper", "fine", "vorticity", "prev_action", "change", "ahead"))


@jit_inline
def fine_level(sigma, c):
    """Level 0..7 for the cuts (-2c, -c, -c/2, 0, c/2, c, 2c) of the "fine" observation (``conventions.fine_cuts``).

    7 minus the cuts that sigma lies below, as ``states.level``: sigma on a cut goes up; every cut of
    ``states.level`` is one of these, so ``fine_level(sigma, c) // 2 == level(sigma, c)``.
    """
    h = 0.5 * c
    d = 2.0 * c
    return (7 - (sigma < -d) - (sigma < -c) - (sigma < -h) - (sigma < 0.0) - (sigma < h) - (sigma < c)
            - (sigma < d))


@jit_inline
def observe_fine(model, G, j, rx, ry, prev_action, prx, pry):
    """"fine": 8 fine_level(sigma_par) + fine_level(sigma_perp), Eqs. (long_vel), (perp_vel) cut at ``conventions.fine_cuts``."""
    sp, sq = sigmas(G[j, 0], G[j, 1], G[j, 2], G[j, 3], rx, ry)
    return N_FINE_LEVELS * fine_level(sp, model.c) + fine_level(sq, model.c)


@jit_inline
def observe_vorticity(model, G, j, rx, ry, prev_action, prx, pry):
    """"vorticity": 4 (paper state) + level of omega = G_10 - G_01 at the cuts (-2c, 0, 2c)."""
    sp, sq = sigmas(G[j, 0], G[j, 1], G[j, 2], G[j, 3], rx, ry)
    return N_LEVELS * state_index(sp, sq, model.c) + level(G[j, 2] - G[j, 1], 2.0 * model.c)


@jit_inline
def observe_prev_action(model, G, j, rx, ry, prev_action, prx, pry):
    """"prev_action": 15 (paper state) + the action taken at t_{j-1} (``conventions.FIRST_PREV_ACTION`` at j = 0,
    passed by the caller)."""
    sp, sq = sigmas(G[j, 0], G[j, 1], G[j, 2], G[j, 3], rx, ry)
    return model.relative.shape[0] * state_index(sp, sq, model.c) + prev_action


@jit_inline
def observe_change(model, G, j, rx, ry, prev_action, prx, pry):
    """"change": 4 (paper state) + 2 [sigma_par rose] + [sigma_perp rose] since t_{j-1}, seen along (prx, pry)
    then; no change (both signs 0) at j = 0."""
    sp, sq = sigmas(G[j, 0], G[j, 1], G[j, 2], G[j, 3], rx, ry)
    if j == 0:
        return N_LEVELS * state_index(sp, sq, model.c)
    pp, pq = sigmas(G[j - 1, 0], G[j - 1, 1], G[j - 1, 2], G[j - 1, 3], prx, pry)
    return N_LEVELS * state_index(sp, sq, model.c) + 2 * (sp > pp) + (sq > pq)


@jit_inline
def coming_index(G, j):
    """The row of G that "ahead" reads at decision j: j + 1, the end of the coming interval, where it exists.

    G holds the gradient at t_0 .. t_J (J + 1 rows, ``model.linear.compose``): decision J - 1 reads G[J], the
    gradient at T_max; the state after the last decision (j = J, never acted on nor bootstrapped from) has
    no coming interval and reads G[J], so nothing reads past the end of G.
    """
    return j + 1 if j + 1 < G.shape[0] else G.shape[0] - 1


@jit_inline
def observe_ahead(model, G, j, rx, ry, prev_action, prx, pry):
    """"ahead": the paper's state index (Eqs. long_vel, perp_vel at the cuts -c, 0, c) of the gradient at the end
    of the coming interval, G(t_{j+1}) (:func:`coming_index`), projected on the separation R(t_j) = (rx, ry)."""
    k = coming_index(G, j)
    sp, sq = sigmas(G[k, 0], G[k, 1], G[k, 2], G[k, 3], rx, ry)
    return state_index(sp, sq, model.c)


#: The kernel of each observation model, by name (the paper's from the core).
OBSERVERS = {"paper": observe_paper, "fine": observe_fine, "vorticity": observe_vorticity,
             "prev_action": observe_prev_action, "change": observe_change, "ahead": observe_ahead}


# ---------------------------------------------------------------------------
# plain-NumPy references and the richer states' relation to the paper's
# ---------------------------------------------------------------------------

def observation_of_sigmas(observation, sigma_par, sigma_perp, omega=None, prev_action=None, prev_par=None,
                          prev_perp=None, c: float = C_STATE):
    """Plain-NumPy reference of the observation models (``conventions.OBSERVATION``), arrays of any shape.

    ``sigma_par``, ``sigma_perp``: the projections at the decision (for "ahead": those of the gradient at
    the end of the coming interval along the separation at the decision); ``omega`` = G_10 - G_01 the vorticity
    ("vorticity"); ``prev_action`` the action of the previous decision ("prev_action"; None: the first
    decision, ``conventions.FIRST_PREV_ACTION``); ``prev_par``, ``prev_perp`` the projections observed at
    the previous decision ("change"; None: the first decision, no change).  Written from the cuts of
    ``conventions`` with ``np.searchsorted`` (a value on a cut goes up), independently of the kernels.
    """
    code = observation_code(observation)
    paper = state_of_sigmas(sigma_par, sigma_perp, c)
    if code in (OBS_PAPER, OBS_AHEAD):  # "ahead": the paper's cuts on the coming gradient's projections
        return paper
    if code == OBS_FINE:
        cuts = fine_cuts(c)
        return (N_FINE_LEVELS * np.searchsorted(cuts, np.asarray(sigma_par), side="right")
                + np.searchsorted(cuts, np.asarray(sigma_perp), side="right"))
    if code == OBS_VORTICITY:
        return N_LEVELS * paper + np.searchsorted(vorticity_cuts(c), np.asarray(omega), side="right")
    if code == OBS_PREV_ACTION:
        a = FIRST_PREV_ACTION if prev_action is None else np.asarray(prev_action)
        return N_ACTIONS * paper + a
    if prev_par is None:
        return N_LEVELS * paper
    return (N_LEVELS * paper + 2 * (np.asarray(sigma_par) > np.asarray(prev_par))
            + (np.asarray(sigma_perp) > np.asarray(prev_perp)))


def _sigmas_reference(G, R):
    """(sigma_par, sigma_perp) of G (..., 2, 2) along R (..., 2), in the arithmetic of ``states.sigmas``."""
    G, R = np.asarray(G, dtype=float), np.asarray(R, dtype=float)
    rx, ry = R[..., 0], R[..., 1]
    gx = G[..., 0, 0] * rx + G[..., 0, 1] * ry
    gy = G[..., 1, 0] * rx + G[..., 1, 1] * ry
    inv = 1.0 / (rx * rx + ry * ry)
    return (rx * gx + ry * gy) * inv, (-ry * gx + rx * gy) * inv


def observation_of(observation, G, R, prev_action=None, prev_G=None, prev_R=None, c: float = C_STATE,
                   next_G=None):
    """The state of ``observation`` for the gradient G (..., 2, 2) seen along R (..., 2) (plain NumPy).

    ``prev_action``: the action of the previous decision; ``prev_G``, ``prev_R``: the gradient and R at the
    previous decision (None for the first decision); ``next_G`` (..., 2, 2): for "ahead" (and required by
    it), the gradient at the end of the coming interval, which "ahead" projects on R instead of G.
    :func:`observation_of_sigmas` of the projections.
    """
    if observation_code(observation) == OBS_AHEAD:
        if next_G is None:
            fail("next_G", "must be the gradient at the end of the coming interval (..., 2, 2) for 'ahead'", None)
        sp, sq = _sigmas_reference(next_G, R)
        return observation_of_sigmas(observation, sp, sq, c=c)
    sp, sq = _sigmas_reference(G, R)
    G = np.asarray(G, dtype=float)
    omega = G[..., 1, 0] - G[..., 0, 1]
    pp = pq = None
    if prev_G is not None:
        pp, pq = _sigmas_reference(prev_G, prev_R)
    return observation_of_sigmas(observation, sp, sq, omega, prev_action, pp, pq, c)


def _refuse_coming(observation, what: str) -> None:
    """ValueError naming ``observation`` when it reads the coming flow (``conventions.COMING_OBSERVATIONS``)."""
    if observation in COMING_OBSERVATIONS:
        present = ", ".join(o for o in OBSERVATIONS if o not in COMING_OBSERVATIONS)
        fail("observation", f"must be a model of the present flow ({present}) {what}: {observation!r} sees the "
                            "gradient at the end of the coming interval, a different partition of the flows "
                            "whose state does not determine the present paper state", observation)


def paper_state(observation: str = "paper") -> np.ndarray:
    """(S,) the paper state (0..15) of each state of ``observation``: what the richer state says of sigma_par
    and sigma_perp at the paper's cuts (every model of the present flow in ``conventions.OBSERVATION``
    determines it; "ahead", which sees the coming gradient, does not: ValueError naming ``observation``)."""
    code = observation_code(observation)
    _refuse_coming(observation, "to have a paper state")
    s = np.arange(n_states(observation))
    if code == OBS_PAPER:
        return s
    if code == OBS_FINE:  # fine level // 2 is the paper level (the fine cuts contain the paper's)
        return N_LEVELS * ((s // N_FINE_LEVELS) // 2) + (s % N_FINE_LEVELS) // 2
    if code == OBS_PREV_ACTION:
        return s // N_ACTIONS
    return s // N_LEVELS  # vorticity, change: 4 paper + the extra level


def lift(policies, observation: str = "paper") -> np.ndarray:
    """16-state tables (..., 16) as tables of ``observation``'s states (..., S): the action of each richer state
    is the table's at its paper state (:func:`paper_state`), so the lifted table acts as the 16-state one
    on every flow, bit for bit.  To "ahead" (no paper state) only tables that take one action in every state
    (naive, passive) lift, as the same constant table; any other raises a ValueError naming ``observation``."""
    policies = np.asarray(policies)
    if policies.shape[-1] != N_STATES:
        raise ValueError(f"policies must be 16-state tables (..., 16) to lift, got shape {policies.shape}")
    if observation in COMING_OBSERVATIONS:
        observation_code(observation)
        if policies.size and not (policies == policies[..., :1]).all():
            _refuse_coming(observation, "to lift a table that depends on the state")
        return policies.copy()
    return policies[..., paper_state(observation)]


def counter_rotation(policy, observation: str = "paper") -> np.ndarray:
    """Where a policy over the states of ``observation`` swims against the flow's rotation: (S,) +1, -1 or 0
    (``control.learning.counter_rotation``, paper Sec. 4.1, Fig. 6), a richer state's rotation that of its
    paper state (:func:`paper_state`); for "ahead", against the rotation it sees, that of the gradient at the
    end of the coming interval (its own sigma_perp level)."""
    if observation in COMING_OBSERVATIONS:
        return paper_counter_rotation(policy, np.arange(n_states(observation)))
    return paper_counter_rotation(policy, paper_state(observation))


#: Names of the cuts of the richer observations, in units of c (conventions.fine_cuts, vorticity_cuts).
_FINE_CUTS = ("-2c", "-c", "-c/2", "0", "c/2", "c", "2c")
_VORTICITY_CUTS = ("-2c", "0", "2c")


def _interval(cuts, k: int) -> str:
    """The k-th interval of the named cuts: "< -2c", "[-2c, -c)", ..., ">= 2c" (a value on a cut goes up)."""
    if k == 0:
        return f"< {cuts[0]}"
    if k == len(cuts):
        return f">= {cuts[-1]}"
    return f"in [{cuts[k - 1]}, {cuts[k]})"


def table_cells(observation: str = "paper") -> np.ndarray:
    """(S, 3) where each state of ``observation`` is drawn in a policy table: column, row, size.

    In units of the paper's 4 x 4 table (rows: the level of sigma_par, strong contraction in row 0 on top;
    columns: the level of sigma_perp), every richer state inside the cell of its paper state
    (:func:`paper_state`): "fine" as the 8 x 8 table of its levels (each paper cell holds its 2 x 2 fine
    levels); "vorticity" the 4 levels of omega and "change" the 4 signs of the change (rows: sigma_par
    rose; columns: sigma_perp rose) as 2 x 2 sub-cells; "prev_action" the 15 previous actions as a 4 x 4
    grid of sub-cells (reading order; the 16th place is empty).  Used by the matplotlib table
    (:func:`lagpair.plots.learning.policy_table`) and the static explorer's script alike.
    """
    code = observation_code(observation)
    s = np.arange(n_states(observation))
    if code in (OBS_PAPER, OBS_AHEAD):  # "ahead": the 4 x 4 table of its levels, those of the coming gradient
        row, col, size = s // N_LEVELS, s % N_LEVELS, 1.0
    elif code == OBS_FINE:
        row, col, size = 0.5 * (s // N_FINE_LEVELS), 0.5 * (s % N_FINE_LEVELS), 0.5
    else:
        paper = paper_state(observation)
        sub, per_side = (s % N_ACTIONS, 4) if code == OBS_PREV_ACTION else (s % N_LEVELS, 2)
        size = 1.0 / per_side
        row = paper // N_LEVELS + size * (sub // per_side)
        col = paper % N_LEVELS + size * (sub % per_side)
    return np.column_stack([col, row, np.broadcast_to(size, s.shape)]).astype(float)


def observation_label(observation: str, state: int) -> str:
    """Human label of a state of ``observation``: what the agents see there, e.g. for "vorticity"
    'strong contraction, weak ACW, omega in [0, 2c)'; for "fine" the intervals of sigma_par and sigma_perp."""
    code = observation_code(observation)
    S = n_states(observation)
    if isinstance(state, bool) or not isinstance(state, (int, np.integer)) or not 0 <= state < S:
        raise ValueError(f"state must be an integer in [0, {S - 1}] (the states of {observation!r}), "
                         f"got {state!r}")
    state = int(state)
    if code == OBS_FINE:
        fp, fq = divmod(state, N_FINE_LEVELS)
        return f"sigma_par {_interval(_FINE_CUTS, fp)}, sigma_perp {_interval(_FINE_CUTS, fq)}"
    if code == OBS_AHEAD:
        return f"{state_label(state)} at the end of the coming interval"
    paper = state_label(int(paper_state(observation)[state]))
    if code == OBS_PAPER:
        return paper
    if code == OBS_VORTICITY:
        return f"{paper}, omega {_interval(_VORTICITY_CUTS, state % N_LEVELS)}"
    if code == OBS_PREV_ACTION:
        return f"{paper}, previous action {state % N_ACTIONS}"
    rose = ("did not rise", "rose")
    return f"{paper}, sigma_par {rose[(state % N_LEVELS) // 2]}, sigma_perp {rose[state % 2]}"
