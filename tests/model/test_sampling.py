"""Seeded blocks of flow realizations: the numbers of a realization are NumPy's, in the documented order."""
import numpy as np
import pytest

from lagpair.model.sampling import BLOCK, block_generator, blocks, draw_normals


@pytest.mark.parametrize("seed, n", [(0, 0), (1, 1), (7, 551 * 8), (123, 4408 * 3 + 5)])
def test_draw_normals_are_the_generators_own_numbers(seed, n):
    # x0, y0, theta, then standard normals: bit for bit Generator.random and Generator.standard_normal,
    # and the generator left in the same state, so later draws agree too
    L = 2.0 * np.pi
    kernel, numpy = np.random.default_rng(seed), np.random.default_rng(seed)
    out = np.empty((n, 1, 1))
    x0, y0, theta = draw_normals(kernel, L, out)
    u = numpy.random(3)
    assert (x0, y0, theta) == (L * u[0], L * u[1], 2.0 * np.pi * u[2])
    assert np.array_equal(out.reshape(-1), numpy.standard_normal(n))
    assert kernel.bit_generator.state == numpy.bit_generator.state


def test_blocks_cover_the_range_on_block_boundaries():
    assert list(blocks(2 * BLOCK + 3, start=BLOCK)) == [(1, BLOCK, BLOCK), (2, 2 * BLOCK, BLOCK),
                                                       (3, 3 * BLOCK, 3)]
    with pytest.raises(ValueError, match="multiple of the block size"):
        list(blocks(4, start=1))


def test_block_generators_are_independent_of_the_split():
    # block b of (seed, stream) is the same generator whoever asks for it
    a = block_generator(3, "learning", 5).random(4)
    b = block_generator(3, "learning", 5).random(4)
    c = block_generator(3, "validation", 5).random(4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
