"""Policies: tables from the 16 states to the 15 joint actions (paper Sec. 2.3).

A policy is an integer array of shape (16,) with entries in 0..14 (see
``lagpair.model.actions`` for the action order); under a richer observation model
(``conventions.OBSERVATIONS``) a table has one entry per state of that model
(``conventions.N_OBSERVATION_STATES``), and :func:`check_policies` checks it against it.  Baselines: the naive policy (both
agents always swim toward each other) and the passive one (never swim).  The
81 reduced heuristics look only at the longitudinal level of sigma_par (0..3)
and map each level to one of the three longitudinal actions 0 passive,
1 one toward, 2 both toward: 3^4 = 81 policies.

Routine listings
----------------
naive, passive
    The two baselines, arrays (16,).
heuristic(code)
    The heuristic of a code of four actions in 0..2, one per level of sigma_par.
heuristic_codes, all_heuristics
    The 81 codes (81, 4) and their tables (81, 16).
check_policy, check_policies
    A table (or a stack of them) as int64, else a ValueError naming the parameter.
load_policy, save_policy
    A table as a small JSON file.

Examples
--------
>>> from lagpair import policies
>>> policies.naive()
array([2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2, 2])
>>> policies.heuristic((2, 2, 0, 0))  # both swim toward while sigma_par < 0
array([2, 2, 2, 2, 2, 2, 2, 2, 0, 0, 0, 0, 0, 0, 0, 0])
>>> policies.all_heuristics().shape
(81, 16)
"""
from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np

from lagpair.conventions import N_OBSERVATION_STATES, OBSERVATIONS
from lagpair.model.actions import BOTH_TOWARD, N_ACTIONS, PASSIVE
from lagpair.model.states import N_LEVELS, N_STATES
from lagpair._runtime.checks import check_choice, check_int, fail

__all__ = [
    "naive",
    "passive",
    "heuristic",
    "heuristic_codes",
    "all_heuristics",
    "NAIVE_CODE",
    "PASSIVE_CODE",
    "NAIVE_ROW",
    "PASSIVE_ROW",
    "check_policy",
    "load_policy",
    "save_policy",
]


def _table_size(n_states, observation) -> tuple:
    """(S, what a table is for): the states of ``observation`` (``conventions.N_OBSERVATION_STATES``) if given,
    else ``n_states``."""
    if observation is not None:
        S = N_OBSERVATION_STATES[check_choice("observation", observation, OBSERVATIONS)]
        lift = "; lagpair.extensions.observations.lift makes one of a 16-state table" if S != N_STATES else ""
        return S, f"over the {S} states of observation {observation!r}{lift}"
    return check_int("n_states", n_states, 1), f"over {n_states} states"


def _as_array(policy, name: str) -> np.ndarray:
    try:
        return np.asarray(policy)
    except (ValueError, TypeError, OverflowError):  # ragged nesting, or objects numpy cannot hold
        fail(name, "must be an array of integer action indices", policy)


def check_policy(policy, name: str = "policy", n_states: int = N_STATES, observation: str | None = None) -> np.ndarray:
    """Return ``policy`` as an int64 array (S,) with entries in 0..14, else raise ValueError naming ``name``.

    S: the states of ``observation`` (one of ``conventions.OBSERVATIONS``) if given, else ``n_states`` (16, the
    paper's, by default).  What a kernel reads of a table is ``table[state]`` for the states of its model's
    observation and ``actions[table[state]]``: the shape and the range checked here keep both in bounds, and
    the cast to int64 gives the kernels one type.  Whole floats pass (1.0 from a JSON file); bools, complex
    numbers, strings, NaN and fractions do not.
    """
    S, over = _table_size(n_states, observation)
    arr = _as_array(policy, name)
    if arr.shape != (S,):
        fail(name, f"must be a table of {S} actions, one per state ({over})", f"shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        # whole floats pass (1.0 from a JSON file); they are cast only once in range (2**63 would not cast)
        if not (np.issubdtype(arr.dtype, np.floating) and np.all(np.isfinite(arr)) and np.all(arr == np.round(arr))):
            fail(name, f"must hold integer action indices in [0, {N_ACTIONS - 1}]", f"dtype {arr.dtype}")
    bad = (arr < 0) | (arr >= N_ACTIONS)
    if bad.any():
        state = int(np.flatnonzero(bad)[0])
        fail(name, f"must hold actions in [0, {N_ACTIONS - 1}] (unknown action {int(arr[state])} in state {state})",
             arr.tolist())
    return arr.astype(np.int64)


def check_policies(policies, name: str = "policies", n_states: int = N_STATES,
                   observation: str | None = None) -> np.ndarray:
    """Return a stack of policies as a C-contiguous int64 array (P, S), P >= 1, each row checked by
    :func:`check_policy` (S from ``observation`` if given, else ``n_states``); one table (S,) is a stack of one."""
    S, over = _table_size(n_states, observation)
    arr = _as_array(policies, name)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] != S:
        fail(name, f"must have shape (P, {S}) with P >= 1, each a table of {S} actions, one per state ({over})",
             f"shape {arr.shape}")
    if np.issubdtype(arr.dtype, np.integer) and arr.min() >= 0 and arr.max() < N_ACTIONS:
        # every row passes: what the loop below would return, without its P calls
        return np.array(arr, dtype=np.int64, order="C")
    return np.stack([check_policy(p, f"{name}[{i}]", S) for i, p in enumerate(arr)])


def naive() -> np.ndarray:
    """Both agents always swim toward each other (p_1 = n_par, p_2 = -n_par)."""
    return np.full(N_STATES, BOTH_TOWARD, dtype=np.int64)


def passive() -> np.ndarray:
    """Both agents never swim (F_1 = F_2 = 0)."""
    return np.full(N_STATES, PASSIVE, dtype=np.int64)


def heuristic(code) -> np.ndarray:
    """The reduced policy for ``code`` = 4 ints in {0, 1, 2}, one per level of sigma_par.

    Level l of sigma_par (0 strong contraction ... 3 strong expansion) gets action
    code[l] whatever sigma_perp is.  (2, 2, 2, 2) is naive, (0, 0, 0, 0) passive.
    """
    code = np.asarray(code)
    if code.shape != (N_LEVELS,) or not np.all(np.isin(code, (0, 1, 2))):
        fail("heuristic code", "must be 4 integers in {0, 1, 2}", code.tolist())
    return np.repeat(code.astype(np.int64), N_LEVELS)


def heuristic_codes() -> np.ndarray:
    """All 81 codes, shape (81, 4), in lexicographic order ((0,0,0,0) first, (2,2,2,2) last)."""
    return np.array(list(itertools.product((0, 1, 2), repeat=N_LEVELS)), dtype=np.int64)


def all_heuristics() -> np.ndarray:
    """The 81 reduced heuristic policies, shape (81, 16), in the order of :func:`heuristic_codes`."""
    return np.stack([heuristic(c) for c in heuristic_codes()])


#: The heuristic codes of the two baselines (Sec. 2.3).
NAIVE_CODE = (2, 2, 2, 2)
PASSIVE_CODE = (0, 0, 0, 0)
#: Their rows among the 81 heuristics (order of :func:`heuristic_codes`): naive and passive ARE two of the 81.
NAIVE_ROW = int(np.flatnonzero(np.all(heuristic_codes() == np.asarray(NAIVE_CODE), axis=1))[0])
PASSIVE_ROW = int(np.flatnonzero(np.all(heuristic_codes() == np.asarray(PASSIVE_CODE), axis=1))[0])


def load_policy(path, n_states: int = N_STATES) -> np.ndarray:
    """Read a policy from a JSON file: a list of ``n_states`` ints (16, the paper's states, by default), or an
    object with a "policy" list."""
    from lagpair._runtime.fileio import read_json

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"policy file {str(path)!r} does not exist")
    data = read_json(path, "policy file")  # bounded: size, nesting, finite numbers
    if isinstance(data, dict):
        if "policy" not in data:
            raise ValueError(f"policy file {str(path)!r} must hold a list of {n_states} ints or an object with key "
                             "'policy'")
        data = data["policy"]
    return check_policy(data, n_states=n_states)


def save_policy(policy, path) -> None:
    """Write a policy as a JSON object {"policy": [16 ints]} (atomically: a failed write leaves an old file)."""
    from lagpair._runtime.fileio import atomic_write, check_output_path

    text = (json.dumps({"policy": check_policy(policy).tolist()}) + "\n").encode()
    atomic_write(check_output_path("path", path, ".json"), lambda f: f.write(text))
