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


def test_realizations_have_the_documented_distribution():
    # x0, y0 ~ U[0, L), theta ~ U[0, 2 pi), A_0 ~ N(0, sigma^2) and A_1 = decay A_0 + noise sigma xi (Eq. Amplitudes):
    # each sample moment within 5 of its standard errors (n = 4,000 independent realizations)
    from lagpair.model.flow import FlowParams
    from lagpair.model.sampling import draw_realization

    fp, n = FlowParams(), 4000
    rng = block_generator(1, "test", 0)
    starts, first, second = np.empty((n, 3)), np.empty((n, 4, 2)), np.empty((n, 4, 2))
    amps = np.empty((2, 4, 2))
    for i in range(n):
        starts[i] = draw_realization(rng, fp.L, fp.sigma, fp.decay, fp.noise, amps)
        first[i], second[i] = amps
    for column, width in ((0, fp.L), (1, fp.L), (2, 2 * np.pi)):
        u = starts[:, column]
        assert 0.0 <= u.min() and u.max() < width
        # uniform: mean width / 2 with std width / sqrt(12); variance width^2 / 12 with std width^2 / sqrt(180)
        assert abs(u.mean() - width / 2) < 5 * width / np.sqrt(12 * n)
        assert abs(u.var() - width**2 / 12) < 5 * width**2 / np.sqrt(180 * n)
    z = first / fp.sigma[None, :, None]  # standard normals if A_0 is stationary
    assert np.all(np.abs(z.mean(axis=0)) < 5 / np.sqrt(n))
    # the variance of a standard normal's sample variance is 2 / n
    assert np.all(np.abs(z.var(axis=0) - 1.0) < 5 * np.sqrt(2 / n))
    # one OU step: the lag-1 correlation is decay; corr of n pairs has std (1 - decay^2) / sqrt(n)
    z1 = second / fp.sigma[None, :, None]
    corr = (z * z1).mean(axis=0) / np.sqrt((z**2).mean(axis=0) * (z1**2).mean(axis=0))
    assert np.all(np.abs(corr - fp.decay) < 5 * (1 - fp.decay**2) / np.sqrt(n))
    # the increment A_1 - decay A_0 is the noise alone: variance noise^2 sigma^2
    increment = z1 - fp.decay * z
    assert np.all(np.abs(increment.var(axis=0) / fp.noise**2 - 1.0) < 5 * np.sqrt(2 / n))
