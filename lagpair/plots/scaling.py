"""The reproduction on a cluster: simulated makespan and efficiency against the number of workers (appendix A2),
as a figure and as a table."""
from __future__ import annotations

import matplotlib.pyplot as plt

from lagpair.analyses.tables import Table
from lagpair._runtime.checks import check_count, fail

__all__ = ["scaling_rows", "scaling_table", "scaling_figure"]

#: The parallel efficiency asked of 100 workers: the target the simulated schedule is held to.
TARGET = 0.8


def scaling_rows(schedule: dict) -> list[tuple[int, int, float, float, float, float]]:
    """(chunk flows, workers, makespan s, critical path s, ideal s, efficiency), one row per simulation.

    ``schedule``: the ``"cluster_schedule"`` of ``lagpair bench --json``
    (:func:`lagpair.study.bench.cluster_schedule`): the package's validation chunk
    and the chunk that reaches 0.8 on 100 workers (once if they are the same).
    """
    if not isinstance(schedule, dict) or "workers" not in schedule or "chunk_for_0.8" not in schedule:
        fail("schedule", "must be the 'cluster_schedule' dict of lagpair.study.bench.cluster_schedule", schedule)
    rows = []
    runs = [(schedule["chunk_flows"], schedule["workers"])]
    if schedule["chunk_for_0.8"]["chunk_flows"] != schedule["chunk_flows"]:
        runs.append((schedule["chunk_for_0.8"]["chunk_flows"], schedule["chunk_for_0.8"]["workers"]))
    for chunk, by_workers in runs:
        for s in sorted(by_workers.values(), key=lambda s: s["workers"]):
            rows.append((int(chunk), int(s["workers"]), s["makespan_s"], s["critical_path_s"], s["ideal_s"],
                         s["efficiency"]))
    return rows


def scaling_table(schedule: dict, workers=(10, 100, 1000)) -> Table:
    """:func:`scaling_rows` at the worker counts ``workers`` as a :class:`~lagpair.analyses.tables.Table`:
    chunk, workers, simulated makespan, critical path and ideal time in minutes, and the efficiency."""
    workers = {check_count("workers", w) for w in workers}
    rows = [[f"{chunk:,}", f"{W:,}", f"{makespan / 60:.2f}", f"{critical / 60:.2f}", f"{ideal / 60:.2f}",
             f"{eff:.2f}"] for chunk, W, makespan, critical, ideal, eff in scaling_rows(schedule) if W in workers]
    if not rows:
        fail("workers", f"must hold simulated worker counts ({sorted({r[1] for r in scaling_rows(schedule)})})",
             sorted(workers))
    return Table(["chunk (flows)", "workers $W$", "makespan (min)", "critical path (min)", "ideal (min)",
                  "efficiency"], rows)


def scaling_figure(schedule: dict, figsize=(10, 3.8)):
    """Makespan (min, log-log, with the ideal work/W and the critical path) and efficiency against workers.

    One curve per validation chunk of :func:`scaling_rows`; the dotted line on
    the right is the target efficiency 0.8 at 100 workers.
    """
    rows = scaling_rows(schedule)
    fig, (ax_t, ax_e) = plt.subplots(1, 2, figsize=figsize, constrained_layout=True)
    for n, chunk in enumerate(dict.fromkeys(r[0] for r in rows)):
        mine = [r for r in rows if r[0] == chunk]
        W = [r[1] for r in mine]
        color = f"C{n}"
        ax_t.plot(W, [r[2] / 60 for r in mine], "o-", color=color, label=f"chunks of {chunk:,} flows")
        ax_t.plot(W, [r[3] / 60 for r in mine], ":", color=color, label="critical path")
        ax_e.plot(W, [r[5] for r in mine], "o-", color=color, label=f"chunks of {chunk:,} flows")
    first = [r for r in rows if r[0] == rows[0][0]]
    ax_t.plot([r[1] for r in first], [r[4] / 60 for r in first], "--", color="0.5", label="ideal: work / W")
    ax_t.set(xscale="log", yscale="log", xlabel="workers W", ylabel="simulated makespan (min)",
             title="reproduce --scale paper, one task graph")
    ax_e.axhline(TARGET, color="0.5", ls=":", label=f"target {TARGET:g} at W = 100")
    ax_e.set(xscale="log", ylim=(0, 1.05), xlabel="workers W", ylabel="efficiency = ideal / makespan",
             title="efficiency")
    ax_t.legend(fontsize=7)
    ax_e.legend(fontsize=7)
    return fig
