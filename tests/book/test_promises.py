"""Promises of the command line and the API: --no-timings gives the same bytes for the same command,
printed and written (``reproduce``'s files: tests/study/test_reproducible.py), and the Python API refuses
what the command line refuses (a standard error from one flow)."""
import json

import numpy as np
import pytest

from lagpair import __main__ as cli
from lagpair.control import policies
from lagpair.control.evaluation import evaluate


def _run(capsys, argv) -> str:
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    return out


@pytest.mark.parametrize("argv", [
    ["evaluate", "--episodes", "40", "--json", "--no-timings"],
    ["evaluate", "--episodes", "40", "--no-timings"],
    ["learn", "--episodes", "60", "--seeds", "2", "--validate", "40", "--jobs", "1", "--json", "--no-timings"],
])
def test_no_timings_same_bytes(capsys, argv):
    first, second = _run(capsys, argv), _run(capsys, argv)
    assert first == second
    assert "timings" not in first and "elapsed" not in first


def test_study_no_timings_same_bytes(capsys, tmp_path):
    argv = ["study", "--episodes", "40", "--seeds", "2", "--validate", "20", "--betas", "0", "--jobs", "1",
            "--out", str(tmp_path / "s.npz"), "--json", "--no-timings"]
    first = _run(capsys, argv)
    written = (tmp_path / "s.npz").read_bytes()
    (tmp_path / "s.npz").unlink()
    assert _run(capsys, argv) == first and json.loads(first) == {"out": str(tmp_path / "s.npz")}
    # the file too: the second run read its tasks from the first's cache, the bytes are the same
    assert (tmp_path / "s.npz").read_bytes() == written
    # and a fresh run elsewhere (another cache, another path) writes the same bytes
    other = [*argv[:argv.index("--out")], "--out", str(tmp_path / "t.npz"), *argv[argv.index("--out") + 2:]]
    _run(capsys, other)
    assert (tmp_path / "t.npz").read_bytes() == written


def test_timings_printed_without_the_flag(capsys):
    out = json.loads(_run(capsys, ["evaluate", "--episodes", "40", "--json"]))
    assert out["timings"]["elapsed_s"] >= 0


def test_api_refuses_a_standard_error_from_one_flow(capsys):
    # the command line: --episodes 1 refused in one line (status 2)
    assert cli.main(["evaluate", "--episodes", "1"]) == 2
    cli_message = capsys.readouterr().err.strip()
    assert cli_message == "lagpair: error: --episodes: must be an integer in [2, 1000000000], got 1"
    # the API: the per-flow rewards of one flow are there (a validation chunk may hold one flow), its statistics
    # are refused with the same message, naming n_flows, instead of NaN standard errors
    ev = evaluate(np.vstack([policies.naive(), policies.passive()]), n_flows=1)
    assert ev.R_lambda.shape == (2, 1) and np.isfinite(ev.R_lambda).all()
    want = cli_message.replace("lagpair: error: --episodes", "n_flows")
    for call in (lambda: ev.summary(0, beta=0.3), lambda: ev.mean("R_tot", beta=0.3),
                 lambda: ev.paired_difference(0, 1), lambda: ev.summary(1)):
        with pytest.raises(ValueError) as err:
            call()
        assert str(err.value) == want
    # two flows are enough, and give finite standard errors
    two = evaluate(policies.naive(), n_flows=2).summary(0, beta=0.3)
    assert all(np.isfinite(v) for v in two.values())
