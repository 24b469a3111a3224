r"""Chapter 8's policy search at the paper's scale, computed once and stored with the book.

The search of :mod:`lagpair.analyses.search` decides its moves on 97,952 validation flows and judges them on
100,000 test flows; reducing those 200,000 flows to their interval maps alone takes about a minute on two
cores, more than a chapter may spend.  :func:`compute` runs the whole paper-scale search once, from the
committed paper-scale study (``book/data/paper/morl_tau0.3.npz``):

- a two-stage local search (:func:`lagpair.analyses.search.local_search`) from the best learned table of
  every beta of the grid, at its own beta, screened on ``n_select`` validation flows and decided on
  ``n_confirm`` others (together the paper's 100,000 selection flows);
- at ``restart_betas``, restarts from the best of the 81 heuristics and from ``n_random`` random tables
  (first climbing on the screening flows alone, then in two stages);
- at ``pair_betas``, every two-state change in the four states whose single changes screened best
  (:func:`lagpair.analyses.search.pair_moves`), decided like single moves;
- every table the chapter compares held out once on ``n_held`` flows of the stream "test".

:func:`save` writes it, :func:`load` reads it back as a :class:`SearchRecord`.  The held-out flows are kept as
their moments (:class:`HeldOutMoments`: the mean and covariance over the flows of each table's R_lambda and
R_E), which is all a paired difference (Eq. totreward, ``stats.mean_stderr``) needs: every value, difference,
front point and verdict of :mod:`lagpair.analyses.search` comes out the same, to round-off, as from the
per-flow :class:`lagpair.analyses.search.HeldOut` (tests/analyses/test_search_record.py).

Command line: ``python -m lagpair.analyses.search_record OUT.npz [--study PATH]``.
"""
from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lagpair.analyses import search
from lagpair.control.policies import check_policies
from lagpair._runtime.checks import check_int, check_nonnegative, check_positive, check_text, fail
from lagpair.analyses.verdicts import NOT_RESOLVED, Verdict, check_z

__all__ = ["FORMAT", "HeldOutMoments", "SearchRecord", "compute", "save", "load", "main", "pair_verdicts",
           "finding", "verdicts_table", "verdict_glue", "config_glue"]

#: The format of a record file, raised when what it stores changes.
FORMAT = 1


@dataclass(frozen=True)
class HeldOutMoments:
    """Tables (U, 16) held out on ``n_flows`` flows, kept as moments: ``mean`` (2U,) and ``cov`` (2U, 2U, ddof 1)
    of the per-flow (R_lambda of each table, then R_E of each table).  The interface of
    :class:`lagpair.analyses.search.HeldOut` (value, difference, objectives, report) without the per-flow
    arrays: a linear combination c of the 2U per-flow values has mean c.mean and stderr sqrt(c.cov.c / n)."""

    tables: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    n_flows: int
    stream: str
    start: int
    seed: int

    @classmethod
    def from_held(cls, held: search.HeldOut) -> "HeldOutMoments":
        """The moments of a per-flow :class:`lagpair.analyses.search.HeldOut`."""
        ev = held.evaluation
        x = np.concatenate([ev.R_lambda, ev.R_E]).astype(np.float64)
        return cls(held.tables.copy(), x.mean(axis=1), np.cov(x), int(held.n_flows), held.stream, int(held.start),
                   int(ev.seed))

    def describe(self) -> str:
        return f"{self.n_flows:,} flows from {self.start} of stream {self.stream!r}, seed {self.seed}"

    def row(self, table) -> int:
        """Row of ``table`` in :attr:`tables` (ValueError if it was not evaluated)."""
        return search.table_row(self.tables, table)

    def _coef(self, table, beta: float) -> np.ndarray:
        """The coefficients of R_tot = R_lambda + beta R_E (Eq. totreward) of ``table``."""
        c = np.zeros(self.mean.size)
        u = self.tables.shape[0]
        k = self.row(table)
        c[k], c[u + k] = 1.0, check_nonnegative("beta", beta)
        return c

    def _combo(self, c: np.ndarray):
        var = max(float(c @ self.cov @ c), 0.0)
        return float(c @ self.mean), float(np.sqrt(var / self.n_flows))

    def value(self, table, beta: float):
        """(mean, stderr) of <R_tot> of ``table`` at ``beta``."""
        return self._combo(self._coef(table, beta))

    def difference(self, table, other, beta: float):
        """(mean, stderr) of the paired <R_tot> difference ``table`` - ``other`` at ``beta``."""
        return self._combo(self._coef(table, beta) - self._coef(other, beta))

    def objectives(self, tables) -> np.ndarray:
        """(<R_lambda>, <R_E>) of each of ``tables`` (P, 16), (P, 2)."""
        u = self.tables.shape[0]
        rows = [self.row(t) for t in check_policies(tables, "tables", n_states=self.tables.shape[1])]
        return np.stack([self.mean[rows], self.mean[[u + r for r in rows]]], axis=-1)

    def objectives_stderr(self, tables) -> np.ndarray:
        """The standard errors of :meth:`objectives`, (P, 2)."""
        u = self.tables.shape[0]
        rows = [self.row(t) for t in check_policies(tables, "tables", n_states=self.tables.shape[1])]
        var = np.diag(self.cov)
        return np.sqrt(np.stack([var[rows], var[[u + r for r in rows]]], axis=-1) / self.n_flows)

    def report(self, result: search.SearchResult) -> search.HeldOutReport:
        """The held-out verdict on one search, as :meth:`lagpair.analyses.search.HeldOut.report` gives it."""
        beta = result.beta
        coef = [self._coef(t, beta) for t in result.tables]
        values = [self._combo(c) for c in coef]
        g, gs = self._combo(coef[-1] - coef[0])
        steps = [self._combo(b - a) for a, b in zip(coef[:-1], coef[1:])]
        return search.HeldOutReport(
            label=result.label, beta=beta, n_moves=result.n_moves, value=np.array([v[0] for v in values]),
            value_stderr=np.array([v[1] for v in values]), gain=g, gain_stderr=gs,
            move_gain=np.array([s[0] for s in steps]), move_gain_stderr=np.array([s[1] for s in steps]),
            selection_gain=result.selection_gain(), selection_move_gain=np.array([mv.gain for mv in result.moves]))


@dataclass(frozen=True)
class SearchRecord:
    """The paper-scale search of :func:`compute`.

    config: the run's settings (tau, seed, z, the flow counts, the betas) and the study it started from;
    provenance: ``lagpair.study.protocol.provenance`` with the wall time in seconds;
    betas (B,), learned (B, 16): the study's best learned table of each beta; held: :class:`HeldOutMoments`
    of every table below, the 81 heuristics, the learned ones and passive; from_learned: a search per beta;
    others: the restarts (labelled "heuristic, beta = ..." and "random i, beta = ..."); best_heuristic
    (len(restart_betas), 16): the best heuristic on the screening flows at each restart beta; pairs: the
    two-stage decision among two-state changes at each pair beta.
    """

    config: dict
    provenance: dict
    betas: np.ndarray
    learned: np.ndarray
    held: HeldOutMoments
    from_learned: tuple
    others: tuple
    best_heuristic: np.ndarray
    pairs: tuple

    def learned_at(self) -> dict:
        """beta -> best learned table."""
        return {float(b): t for b, t in zip(self.betas, self.learned)}

    def best_heuristic_at(self) -> dict:
        """restart beta -> best heuristic on the screening flows."""
        return {float(b): t for b, t in zip(self.config["restart_betas"], self.best_heuristic)}

    def pairs_at(self) -> dict:
        """pair beta -> two-stage decision among two-state changes."""
        return {float(d.beta): d for d in self.pairs}


def compute(study, z: float = search.Z_DEFAULT, n_select: int = 2_000, confirm_start: int = 2_048,
            n_confirm: int = 100_000 - 2_048, n_held: int = 100_000, restart_betas=(0.0, 0.3, 0.5),
            pair_betas=(0.3, 0.5), n_random: int = 1, seed: int = 0, study_name: str = "") -> SearchRecord:
    """Run the paper-scale search (module docstring) from ``study`` (a :class:`lagpair.study.result.Study`)."""
    from lagpair.control import policies
    from lagpair.study.protocol import provenance

    for name, value, low in (("n_select", n_select, 2), ("n_confirm", n_confirm, 2), ("n_held", n_held, 2),
                             ("confirm_start", confirm_start, n_select), ("n_random", n_random, 1)):
        check_int(name, value, low)
    z = check_positive("z", z)
    prov = provenance("lagpair.analyses.search_record.compute")
    t0 = time.perf_counter()
    params = study.params
    flows = search.flow_set(params, n_flows=n_select, seed=seed, stream="validation")
    confirm = search.flow_set(params, n_confirm, seed, "validation", start=confirm_start)
    test = search.flow_set(params, n_flows=n_held, seed=seed, stream="test")
    betas = np.asarray(study.betas, dtype=np.float64)
    learned = np.asarray(study.best_policies, dtype=np.int64)
    opts = dict(z=z, confirm=confirm)
    from_learned = tuple(search.local_search(t, float(b), flows, label=f"learned, beta = {b:g}", **opts)
                         for b, t in zip(betas, learned))
    heuristics = policies.all_heuristics()
    randoms = search.random_tables(n_random, np.random.default_rng(seed))
    best_h, others = [], []
    for b in restart_betas:
        h = heuristics[search.best_table(heuristics, b, flows)]
        best_h.append(h)
        for name, t in [("heuristic", h)] + [(f"random {i}", r) for i, r in enumerate(randoms)]:
            climbed = search.local_search(t, b, flows, z=z).final
            others.append(search.local_search(climbed, b, flows, label=f"{name}, beta = {b:g}", **opts))
    pairs = []
    for b in pair_betas:
        first = next(r for r in from_learned if r.beta == b).decisions[0]
        tables, _ = search.pair_moves(first, n_states=4)
        base = learned[int(np.flatnonzero(betas == b)[0])]
        pairs.append(search.two_stage(base, tables, b, flows, confirm, z=z, max_confirm=16))
    held = search.held_out_on(list(from_learned) + others + pairs + [heuristics, learned, policies.passive()],
                              test)
    prov["wall_s"] = round(time.perf_counter() - t0, 1)
    config = {"tau": float(params.tau), "seed": int(seed), "z": float(z), "n_select": int(n_select),
              "confirm_start": int(confirm_start), "n_confirm": int(n_confirm), "n_held": int(n_held),
              "restart_betas": tuple(float(b) for b in restart_betas),
              "pair_betas": tuple(float(b) for b in pair_betas),
              "n_random": int(n_random), "study": str(study_name), "study_scale": study.scale,
              "study_seeds": int(study.seeds), "study_episodes": int(study.episodes)}
    return SearchRecord(config, prov, betas, learned, HeldOutMoments.from_held(held), from_learned, tuple(others),
                        np.stack(best_h), tuple(pairs))


# ---------------------------------------------------------------------------
# the file: one .npz, the arrays by path, everything else as JSON
# ---------------------------------------------------------------------------

# ---------------------------------------------------------------------------
# what chapter 8 says of the record
# ---------------------------------------------------------------------------

def _check_record(record) -> SearchRecord:
    if not isinstance(record, SearchRecord):
        fail("record", "must be a SearchRecord (compute or load)", type(record).__name__)
    return record


def _check_chapter_verdicts(verdicts) -> dict:
    """``verdicts`` a result of :func:`lagpair.analyses.search.chapter_verdicts`: {beta: {"local", "restart"}}."""
    if (not isinstance(verdicts, dict) or not verdicts
            or any(not isinstance(v, dict) or not isinstance(v.get("local"), Verdict) or "restart" not in v
                   for v in verdicts.values())):
        fail("verdicts", "must be a result of search.chapter_verdicts", type(verdicts).__name__)
    return verdicts


def _check_verdict_dict(pairs, name: str = "pairs") -> dict:
    if not isinstance(pairs, dict) or any(not isinstance(v, Verdict) for v in pairs.values()):
        fail(name, "must be a dict {beta: Verdict} (pair_verdicts)", type(pairs).__name__)
    return pairs


def _betas(values) -> str:
    return ", ".join(f"{b:g}" for b in values)


def pair_verdicts(record, name: str = "the table", z: float = search.Z_DEFAULT) -> dict:
    """{pair beta: is the learned table a local optimum among the two-state changes?}: the
    :func:`lagpair.analyses.search.local_optimum_verdict` of the record's two-stage decision among two-state
    changes at each pair beta, on its held-out flows (the paired <R_tot> difference of Eq. totreward)."""
    record, z, name = _check_record(record), check_z(z), check_text("name", name)
    return {b: search.local_optimum_verdict(record.held, d, name, z) for b, d in record.pairs_at().items()}


def finding(record, verdicts: dict, pairs: dict) -> str:
    """Chapter 8's finding as one paragraph (Markdown, its first sentence bold): at how many betas no single
    change of the learned table beats it on the held-out flows (``verdicts`` of
    :func:`lagpair.analyses.search.chapter_verdicts`), at which a single change does and by how much, and
    whether the restarts (from the best heuristic and from a random table) or the two-state changes
    (``pairs`` of :func:`pair_verdicts`) find a better table that no single change reaches: a two-state
    change that beats the table, or a restart that beats it and ends elsewhere than the best single change."""
    from lagpair.analyses.tables import Prose

    record = _check_record(record)
    verdicts, pairs = _check_chapter_verdicts(verdicts), _check_verdict_dict(pairs)
    local = {b: v["local"] for b, v in verdicts.items()}
    no = [b for b, v in local.items() if v.answer == "no"]
    better = [b for b, v in pairs.items() if v.answer == "no"]
    for b, v in verdicts.items():
        if v["restart"] and v["restart"].answer == "yes":
            end = search.best_searched([r for r in record.others if r.beta == b], b).final
            first = next(r for r in record.from_learned if r.beta == b)
            if not np.array_equal(end, first.decisions[0].best_table):
                better.append(b)
    n_opt = sum(v.answer != "no" for v in local.values())
    text = (f"**Q-learning at the paper's scale finds, at {n_opt} of the {len(local)} weights, a table that no "
            f"change of a single state's action beats by more than {record.held.n_flows:,} held-out flows can "
            f"detect; ")
    if no:
        text += (f"at β = {_betas(no)} a single change does, by at most "
                 f"{max(local[b].effect for b in no):.4f} in ⟨R_tot⟩.** ")
    else:
        text += "at none does a single change do better.** "
    text += ("Searching on from the best heuristic and from a random table, and trying every change of two "
             "states, " + ("finds no better table that a single change does not reach." if not better
                           else f"finds a better table at β = {_betas(sorted(set(better)))}."))
    return Prose(text)


def verdicts_table(verdicts: dict, pairs: dict) -> str:
    """Chapter 8's verdict table (Markdown, :func:`lagpair.analyses.search.verdicts_markdown`): per beta of
    ``verdicts`` (:func:`lagpair.analyses.search.chapter_verdicts`) the best single change minus the table,
    the best restart minus the table where restarts ran, and the best two-state change minus the table where
    ``pairs`` (:func:`pair_verdicts`) holds the beta."""
    verdicts, pairs = _check_chapter_verdicts(verdicts), _check_verdict_dict(pairs)
    ask = {"local": "best single change", "restart": "best restart", "pair": "best two-state change"}
    rows, names = [], []
    for b, v in verdicts.items():
        asked = [("local", v["local"])] + ([("restart", v["restart"])] if v["restart"] else [])
        asked += [("pair", pairs[b])] if b in pairs else []
        for key, row in asked:
            rows.append(row)
            names.append(rf"$\beta$ = {b:g}: {ask[key]} $-$ table")
    return search.verdicts_markdown(rows, names)


def verdict_glue(record, verdicts: dict, pairs: dict) -> dict:
    """What chapter 8 says of its verdicts, as the values it glues: "verdict_sentence" (how many learned tables
    the search moved away from and by how many moves, the betas answered "yes" and "not resolved", the best
    two-state change at each pair beta), and the range of the single changes' paired stderrs and detectable
    sizes on the held-out flows ("se_min", "se_max", "det_min", "det_max")."""
    from lagpair.analyses.tables import Prose

    record = _check_record(record)
    verdicts, pairs = _check_chapter_verdicts(verdicts), _check_verdict_dict(pairs)
    local = {b: v["local"] for b, v in verdicts.items()}
    moved = [r for r in record.from_learned if r.n_moves > 0]
    moves = sum(r.n_moves for r in moved)
    nr = [b for b, v in local.items() if v.answer == NOT_RESOLVED]
    yes = [b for b, v in local.items() if v.answer == "yes"]
    text = (f"The search moved away from {len(moved)} of the {len(local)} learned tables ({moves} "
            f"{'move' if moves == 1 else 'moves'} in all). It answers \"yes\" at β = {_betas(yes) or 'none'}: "
            f"there every single change is detectably worse. ")
    if nr:
        text += (f"At β = {_betas(nr)} the best single change is within the detectable size of the table: it "
                 f"may be a local optimum or tie with a neighbour, and the held-out flows cannot say which. ")
    text += "Among the two-state changes the best gains " + "; ".join(
        f"{v.effect:+.4f} ± {v.stderr:.4f} ({v.answer}) at β = {b:g}" for b, v in pairs.items()) + "."
    return {"verdict_sentence": Prose(text), "se_min": min(v.stderr for v in local.values()),
            "det_min": min(v.detectable for v in local.values()),
            "det_max": max(v.detectable for v in local.values()), "se_max": max(v.stderr for v in local.values())}


def config_glue(record) -> dict:
    """The search's budget as chapter 8 states it: the screening, deciding and held-out flows ("n_select",
    "n_confirm", "n_held"), the most candidates decided at a step ("max_confirm") and the neighbours of a
    table ("n_neighbours", 16 states x 14 other actions)."""
    cfg = _check_record(record).config
    return {"n_select": cfg["n_select"], "n_confirm": cfg["n_confirm"], "n_held": cfg["n_held"],
            "max_confirm": search.MAX_CONFIRM, "n_neighbours": search.N_NEIGHBOURS}


_TYPES = {c.__name__: c for c in (SearchRecord, HeldOutMoments, search.SearchResult, search.Decision, search.Move)}


def _pack(obj, key: str, arrays: dict):
    if dataclasses.is_dataclass(obj):
        return {"__type__": type(obj).__name__,
                **{f.name: _pack(getattr(obj, f.name), f"{key}/{f.name}", arrays) for f in dataclasses.fields(obj)}}
    if isinstance(obj, np.ndarray):
        arrays[key] = obj
        return {"__array__": key}
    if isinstance(obj, (tuple, list)):
        return {"__tuple__": [_pack(x, f"{key}/{i}", arrays) for i, x in enumerate(obj)]}
    if isinstance(obj, dict):
        return {"__dict__": {str(k): _pack(v, f"{key}/{k}", arrays) for k, v in obj.items()}}
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _unpack(obj, arrays):
    if isinstance(obj, dict):
        if "__array__" in obj:
            return arrays[obj["__array__"]]
        if "__tuple__" in obj:
            return tuple(_unpack(x, arrays) for x in obj["__tuple__"])
        if "__dict__" in obj:
            return {k: _unpack(v, arrays) for k, v in obj["__dict__"].items()}
        kind = _TYPES[obj["__type__"]]
        return kind(**{k: _unpack(v, arrays) for k, v in obj.items() if k != "__type__"})
    return obj


def save(record: SearchRecord, path) -> Path:
    """Write ``record`` to ``path`` (.npz), creating its folder."""
    if not isinstance(record, SearchRecord):
        raise ValueError(f"record: must be a SearchRecord, got {type(record).__name__}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict = {}
    meta = _pack(record, "r", arrays)
    np.savez_compressed(path, __meta__=np.array(json.dumps({"format": FORMAT, "record": meta})), **arrays)
    return path


def load(path) -> SearchRecord:
    """The :class:`SearchRecord` stored at ``path`` by :func:`save`."""
    with np.load(Path(path), allow_pickle=False) as f:
        meta = json.loads(str(f["__meta__"]))
        if meta.get("format") != FORMAT:
            raise ValueError(f"path: {path} holds a search record of format {meta.get('format')}, this package "
                             f"reads format {FORMAT}")
        arrays = {k: f[k] for k in f.files if k != "__meta__"}
    return _unpack(meta["record"], arrays)


def main(argv=None) -> int:
    import argparse

    from lagpair.study.result import Study

    ap = argparse.ArgumentParser(prog="python -m lagpair.analyses.search_record",
                                 description="chapter 8's paper-scale policy search, computed once")
    ap.add_argument("out", type=Path, help="the record file to write (.npz)")
    ap.add_argument("--study", type=Path, default=Path("book/data/paper/morl_tau0.3.npz"),
                    help="the paper-scale study to search from (default: book/data/paper/morl_tau0.3.npz)")
    args = ap.parse_args(argv)
    record = compute(Study.load(args.study), study_name=args.study.name)
    save(record, args.out)
    print(json.dumps({"out": str(args.out), "wall_s": record.provenance["wall_s"],
                      "searches": len(record.from_learned) + len(record.others)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
