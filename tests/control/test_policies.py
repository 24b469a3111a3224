"""Policies: tables from the 16 states to the 15 actions; naive, passive, the 81 heuristics, JSON files."""
import json

import numpy as np
import pytest

from lagpair.control import policies as P
from lagpair.model.actions import BOTH_TOWARD, PASSIVE


def test_baselines():
    np.testing.assert_array_equal(P.naive(), np.full(16, BOTH_TOWARD))
    np.testing.assert_array_equal(P.passive(), np.full(16, PASSIVE))
    np.testing.assert_array_equal(P.heuristic((2, 2, 2, 2)), P.naive())
    np.testing.assert_array_equal(P.heuristic((0, 0, 0, 0)), P.passive())
    assert P.naive().dtype == P.passive().dtype == np.int64


def test_81_distinct_heuristics():
    codes = P.heuristic_codes()
    tables = P.all_heuristics()
    assert codes.shape == (81, 4) and tables.shape == (81, 16)
    assert len({tuple(t) for t in tables}) == 81
    assert len({tuple(c) for c in codes}) == 81
    np.testing.assert_array_equal(codes[0], [0, 0, 0, 0])
    np.testing.assert_array_equal(codes[-1], [2, 2, 2, 2])
    # only the first three (longitudinal) actions are used
    assert set(np.unique(tables)) == {0, 1, 2}


def test_heuristic_depends_on_sigma_par_level_only():
    code = (0, 1, 2, 1)
    table = P.heuristic(code)
    for s in range(16):
        assert table[s] == code[s // 4]  # state = 4 * level_par + level_perp


@pytest.mark.parametrize("bad", [(0, 1, 2), (0, 1, 2, 3), (0, 1, 2, -1), (0, 1, 2, 1, 0), ("a", 0, 0, 0)])
def test_heuristic_errors(bad):
    with pytest.raises(ValueError, match="heuristic code: must be 4 integers"):
        P.heuristic(bad)


def test_check_policy_accepts_lists_and_integral_floats():
    np.testing.assert_array_equal(P.check_policy([1] * 16), np.ones(16, dtype=np.int64))
    np.testing.assert_array_equal(P.check_policy(np.full(16, 14.0)), np.full(16, 14))
    stack = P.check_policies([P.naive(), P.passive()])
    assert stack.shape == (2, 16)
    assert P.check_policies(P.naive()).shape == (1, 16)


@pytest.mark.parametrize("bad,match", [
    (np.zeros(15, dtype=int), "table of 16 actions"),
    (np.zeros((4, 4), dtype=int), "table of 16 actions"),
    (np.full(16, 15), "unknown action 15 in state 0"),
    (np.r_[np.zeros(7, int), -2, np.zeros(8, int)], "unknown action -2 in state 7"),
    (np.full(16, 1.5), "integer action indices"),
    (np.full(16, np.nan), "integer action indices"),
    (np.array(["a"] * 16), "integer action indices"),
    (np.ones(16, dtype=bool), "integer action indices"),
])
def test_check_policy_errors(bad, match):
    with pytest.raises(ValueError, match=match):
        P.check_policy(bad)


def test_check_policies_errors():
    with pytest.raises(ValueError, match=r"policies\[1\]: .*unknown action 20"):
        P.check_policies([P.naive(), np.full(16, 20)])
    with pytest.raises(ValueError, match="policies: must have shape"):
        P.check_policies(np.zeros((2, 2, 16), dtype=int))


def test_save_and_load_roundtrip(tmp_path):
    rng = np.random.default_rng(0)
    table = rng.integers(0, 15, size=16)
    path = tmp_path / "policy.json"
    P.save_policy(table, path)
    assert json.loads(path.read_text()) == {"policy": table.tolist()}
    np.testing.assert_array_equal(P.load_policy(path), table)
    # a bare list is accepted too
    path.write_text(json.dumps(P.naive().tolist()))
    np.testing.assert_array_equal(P.load_policy(path), P.naive())


@pytest.mark.parametrize("content,match", [
    ("{not json", "not valid JSON"),
    (json.dumps({"table": [0] * 16}), "key 'policy'"),
    (json.dumps({"policy": [0] * 15}), "table of 16 actions"),
    (json.dumps([16] * 16), "unknown action 16"),
    (json.dumps([0.5] * 16), "integer action indices"),
])
def test_load_errors(tmp_path, content, match):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(ValueError, match=match):
        P.load_policy(path)


def test_load_missing_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        P.load_policy(tmp_path / "nope.json")


def test_save_rejects_bad_policy(tmp_path):
    with pytest.raises(ValueError, match="unknown action"):
        P.save_policy(np.full(16, 99), tmp_path / "x.json")
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("observation", ["paper", "fine", "vorticity", "prev_action", "change"])
def test_check_policies_for_every_observation_model(observation):
    from lagpair.conventions import N_OBSERVATION_STATES

    S = N_OBSERVATION_STATES[observation]
    table = np.arange(S) % 15
    out = P.check_policies(np.asfortranarray(np.stack([table, table[::-1]]).astype(np.int32)),
                           observation=observation)
    assert out.dtype == np.int64 and out.flags.c_contiguous and out.shape == (2, S)
    np.testing.assert_array_equal(P.check_policy(table.astype(float), observation=observation), table)
    for other in set(N_OBSERVATION_STATES.values()) - {S}:
        with pytest.raises(ValueError, match=rf"^policies: must have shape \(P, {S}\)"):
            P.check_policies(np.zeros((1, other), dtype=int), observation=observation)
        with pytest.raises(ValueError, match=rf"^policy: must be a table of {S} actions"):
            P.check_policy(np.zeros(other, dtype=int), observation=observation)
    for bad, match in ((np.ones(S, dtype=bool), "integer action indices"), (np.full(S, 0.5), "integer action"),
                       (np.full(S, np.nan), "integer action"), (np.full(S, 15), "unknown action 15"),
                       (np.full(S, 2**62), "unknown action"), ([[0] * S, [0]], "must be an array"),
                       (np.full(S, "1"), "integer action"), (np.full(S, 1 + 0j), "integer action")):
        with pytest.raises(ValueError, match=f"^policies(\\[0\\])?: (must )?.*{match}"):
            P.check_policies(bad, observation=observation)


def test_check_policies_copies():
    table = P.naive()[None]
    out = P.check_policies(table)
    out[0, 0] = 0
    assert table[0, 0] == P.naive()[0]  # the caller's table is never the kernel's buffer


def test_check_policy_observation_and_size_arguments():
    with pytest.raises(ValueError, match="^observation: must be one of"):
        P.check_policies(P.naive(), observation="nonsense")
    with pytest.raises(ValueError, match="^n_states: must be an integer"):
        P.check_policies(P.naive(), n_states=0)
