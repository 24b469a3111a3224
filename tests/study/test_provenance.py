"""lagpair.study.reproduce.files_provenance: the provenance table of appendix A2, read against the committed
files' own records and the sizes the file system reports."""
import os
from pathlib import Path

import pytest

from lagpair.study.config import TAU_GRID
from lagpair.study.reproduce import files_provenance, portable_command, study_path
from lagpair.study.result import Study

DATA = Path(__file__).resolve().parents[2] / "book" / "data" / "paper"


def test_provenance_of_the_committed_files():
    out = files_provenance(DATA)
    st = Study.load(study_path(DATA, 0.3))
    p, t = st.provenance, st.timings
    v = out["values"]
    assert v["total_min"] == p["wall_s"] / 60 and v["runs"] == p["runs"] and v["cores"] == p["machine"]["cores"]
    assert v["learning_min"] == t["learning_s"] / 60 and v["validation_min"] == t["validation_s"] / 60
    assert v["speed_us"] == p["learning_episode_us"]
    size = sum(os.path.getsize(DATA / name) for name in os.listdir(DATA) if name.endswith(".npz"))
    assert v["size_mb"] == size / 1e6
    assert all(type(x) in (int, float) for x in v.values())
    rows = dict(out["rows"])
    assert len(out["rows"]) == 7 and rows["command"] == f"`{portable_command(p['command'])}` ({p['runs']} run(s))"
    distinct = [Study.load(study_path(DATA, tau)).timings["distinct_policies"] for tau in TAU_GRID]
    assert rows["distinct learned policies (tau)"] == ", ".join(
        f"{n} ({tau:g})" for n, tau in zip(distinct, TAU_GRID))


def test_provenance_refuses_a_tau_off_the_grid():
    with pytest.raises(ValueError, match=r"^tau: must be one of the grid"):
        files_provenance(DATA, tau=0.31)


def test_portable_command_names_the_folders_not_the_machines():
    from lagpair.study.reproduce import portable_command
    cmd = "python -m lagpair reproduce --scale paper --out /x/p3 --cache /x/p3c --json"
    assert portable_command(cmd) == "python -m lagpair reproduce --scale paper --out OUT --cache CACHE --json"
    assert portable_command("python -m lagpair reproduce --scale paper") == "python -m lagpair reproduce --scale paper"
    with pytest.raises(ValueError, match="command"):
        portable_command(None)
