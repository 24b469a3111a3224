"""Random numbers: one seeded generator per block of flow realizations.

A flow realization (one episode's flow, initial position and orientation) is
identified by (seed, stream, index).  Realizations are grouped in blocks of
``BLOCK`` consecutive indices; block b uses the generator
``PCG64(SeedSequence(seed, spawn_key=(stream, b)))``.  Results therefore do
not depend on how blocks are spread over processes or machines, and every
policy evaluated with the same (seed, stream) sees the same flows (common
random numbers).  Nothing here touches NumPy's global random state.

Within a realization the numbers are drawn in a fixed order (see
:func:`draw_realization`): x0, y0, theta, then the OU amplitudes A_0..A_n.
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.jit import jit, jit_inline
from lagpair.model.flow import ou_series_into
from lagpair._runtime.checks import check_choice, check_int, check_seed

BLOCK = 256

#: Named streams, so that learning, validation and diagnostics never share flows by accident.
#: "test": held-out flows for reporting a choice made on other flows (lagpair.analyses.search).
STREAMS = {"validation": 0, "learning": 1, "lyapunov": 2, "diagnostics": 3, "test": 4}

__all__ = ["BLOCK", "STREAMS", "block_generator", "blocks", "for_each_block", "draw_realization", "draw_start",
           "draw_normals"]


def block_generator(seed: int, stream: str | int, block: int) -> np.random.Generator:
    """The generator of block ``block`` of stream ``stream`` for ``seed``."""
    seed = check_seed("seed", seed)
    if isinstance(stream, str):
        check_choice("stream", stream, tuple(STREAMS))
    stream_id = STREAMS[stream] if isinstance(stream, str) else check_int("stream", stream, 0)
    block = check_int("block", block, 0)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(stream_id, block))))


def blocks(n: int, start: int = 0, block: int = BLOCK):
    """Yield (block_index, first, count) covering realizations start..start+n-1.

    ``start`` must be a multiple of ``block`` so that splits fall on block boundaries.
    """
    n = check_int("n", n, 1)
    if start % block:
        raise ValueError(f"start must be a multiple of the block size {block}, got {start}")
    first = start
    end = start + n
    while first < end:
        b = first // block
        count = min(block * (b + 1), end) - first
        yield b, first, count
        first += count


def for_each_block(n: int, seed: int, stream: str | int, start: int, run, progress: str | None = None) -> None:
    """The one loop over blocks: ``run(rng, offset, count)`` for each block of realizations start..start+n-1.

    ``rng`` is the block's generator (:func:`block_generator`), ``offset`` the
    index of the block's first realization counted from ``start``, ``count`` its
    number of realizations; ``start`` is a multiple of ``BLOCK`` (:func:`blocks`).
    With ``progress`` (a description), a tqdm progress bar counts the realizations.
    """
    chunks = list(blocks(n, start=start))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n, desc=progress, unit="flow", leave=False)
    for b, first, count in chunks:
        run(block_generator(seed, stream, b), first - start, count)
        if bar is not None:
            bar.update(count)
    if bar is not None:
        bar.close()


@jit
def draw_realization(rng, L, sigma, decay, noise, amps):
    """Draw one realization: returns (x0, y0, theta) and fills ``amps`` (n_steps+1, 4, 2).

    x0, y0 uniform on [0, L), theta uniform on [0, 2 pi), then a stationary OU series.
    """
    x0, y0, theta = draw_start(rng, L)
    ou_series_into(rng, sigma, decay, noise, amps)
    return x0, y0, theta


@jit_inline
def draw_start(rng, L):
    """The first three numbers of a realization: x0, y0 uniform on [0, L), theta uniform on [0, 2 pi)."""
    x0 = L * rng.random()
    y0 = L * rng.random()
    theta = 2.0 * np.pi * rng.random()
    return x0, y0, theta


@jit
def draw_normals(rng, L, out):
    """The random numbers of one realization in the order of :func:`draw_realization`, untransformed.

    Returns (x0, y0, theta) and fills ``out`` (n+1, 4, 2) with the standard normals
    that :func:`draw_realization` turns into the OU amplitudes
    (``flow.ou_from_normals`` does it, for several realizations at once).  The normals are those of
    ``rng.standard_normal()``: numba's port of NumPy's ziggurat, the same bits as
    ``Generator.standard_normal`` and the generator's state advanced as by it.
    """
    x0, y0, theta = draw_start(rng, L)
    flat = out.reshape(-1)
    for i in range(flat.size):
        flat[i] = rng.standard_normal()
    return x0, y0, theta
