"""The polynomial sine, cosine and logarithm of lagpair._runtime.mathfn against NumPy and the C library.

``hypothesis`` is not installed in the project's environment, so the samples are seeded NumPy draws:
dense uniform phases, special points and bit-level neighbours of the places where the methods switch
branches (quadrant boundaries for sincos, the sqrt(2) mantissa split for log).
"""
import math

import numpy as np
import pytest

from lagpair._runtime.mathfn import ACCURATE_BELOW, log, log_array, sincos, sincos_array

TINY = np.finfo(float).tiny  # smallest positive normal
#: Absolute error of the two-part (Cody-Waite) reduction r = t - q pi/2 per unit of |t|: pi/2 is carried to
#: 33 + 53 bits, so r is off by about 1e-26 q, |q| ~ 0.64 |t| (below half an ulp of any result >= 1e-4).
REDUCTION = 2.0**-86


def _ulps(got, want):
    """|got - want| in units in the last place of ``want`` (the spacing at |want|; 0 where both are equal)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    diff = np.abs(got - want)
    return np.where(diff == 0, 0.0, diff / np.spacing(np.abs(want)))


def _sincos(t):
    s, c = np.empty_like(t), np.empty_like(t)
    sincos_array(t, s, c)
    return s, c


def _phases(seed=0):
    """Dense random phases over |t| < 1e5, concentrated also where the callers live (|t| < 50)."""
    rng = np.random.default_rng(seed)
    return np.concatenate([
        rng.uniform(-ACCURATE_BELOW, ACCURATE_BELOW, 400_000),
        rng.uniform(-50.0, 50.0, 200_000),
        rng.uniform(-np.pi / 4, np.pi / 4, 50_000),  # no reduction at all
        np.ldexp(rng.uniform(-1.0, 1.0, 20_000), rng.integers(-1060, 0, 20_000)),  # tiny and subnormal
    ])


def _special_points():
    k = np.arange(-400, 401)
    quarter = k * (np.pi / 4)  # multiples of pi/4 (the quadrant boundaries are the odd ones)
    near = np.concatenate([np.nextafter(quarter, np.inf), np.nextafter(quarter, -np.inf)])
    tiny = np.array([5e-324, -5e-324, TINY, 1e-300, 1e-200, 1e-20, -1e-20, 1e-9, 2.0**-27, -(2.0**-27)])
    big = np.array([ACCURATE_BELOW * 0.999, -ACCURATE_BELOW * 0.999, 1e4 * np.pi, 12345.678])
    return quarter, near, tiny, big


def test_sincos_within_2_ulp_of_numpy_away_from_the_zeros():
    t = np.concatenate([_phases(), *_special_points()])
    s, c = _sincos(t)
    for got, want in ((s, np.sin(t)), (c, np.cos(t))):
        u = _ulps(got, want)
        # the 2-ulp bound wherever the result is not tiny ...
        sizable = np.abs(want) >= 1e-4
        assert u[sizable].max() <= 2, (t[sizable][np.argmax(u[sizable])], u[sizable].max())
        # ... and everywhere the absolute error is the 2 ulp plus the reduction's ~1e-26 |t|
        bound = 2 * np.spacing(np.abs(want)) + REDUCTION * np.abs(t)
        assert np.all(np.abs(got - want) <= bound), t[np.argmax(np.abs(got - want) - bound)]
    # within |t| < 50 (the phases kappa x of the kernels), the 2-ulp bound holds except at the zeros
    # of sin and cos near the multiples of pi/2, where the results are O(1e-16 |t|)
    inner = (np.abs(t) < 50) & (np.abs(np.sin(t)) > 1e-10) & (np.abs(np.cos(t)) > 1e-10)
    assert max(_ulps(s, np.sin(t))[inner].max(), _ulps(c, np.cos(t))[inner].max()) <= 2


def test_sincos_special_points():
    assert sincos(0.0) == (0.0, 1.0)
    assert sincos(-0.0) == (0.0, 1.0)  # (as +0.0: NumPy keeps the sign of zero, the polynomial does not)
    quarter, near, tiny, big = _special_points()
    # tiny phases: sin t = t and cos t = 1 exactly, as NumPy has them
    s, c = _sincos(tiny[np.abs(tiny) < 2.0**-27])
    np.testing.assert_array_equal(s, tiny[np.abs(tiny) < 2.0**-27])
    np.testing.assert_array_equal(c, 1.0)
    # odd multiples of pi/4: both values are +-sqrt(2)/2, within 2 ulp of NumPy
    odd = quarter[1::2]
    s, c = _sincos(odd)
    assert _ulps(s, np.sin(odd)).max() <= 2 and _ulps(c, np.cos(odd)).max() <= 2
    # (the float k pi/4 is off the true one by up to half its spacing plus ~1e-16 k, so the values are
    # sqrt(1/2) to that much)
    off = np.spacing(np.abs(odd)) + 1e-16 * np.abs(odd)
    assert np.all(np.abs(np.abs(s) - np.sqrt(0.5)) <= off + 2.3e-16)
    # multiples of pi/2: the nonzero one is +-1 within 2 ulp, the other one is O(1e-16 k), near 0
    even = quarter[::2]
    s, c = _sincos(even)
    ones = np.where(np.arange(even.size) % 2 == 0, c, s)  # k = 0 mod 4 -> cos, 2 mod 4 -> sin, ...
    zeros = np.where(np.arange(even.size) % 2 == 0, s, c)
    np.testing.assert_allclose(np.abs(ones), 1.0, rtol=0, atol=4.5e-16)
    assert np.all(np.abs(zeros) <= np.spacing(np.abs(even)) + 1e-16 * np.abs(even))
    assert zeros[even == 0] == 0.0


@pytest.mark.parametrize("n", [1, 3, 4, 7, 16, 17, 1001])
def test_sincos_same_bits_in_the_vector_loop_and_one_at_a_time(n):
    # the vectorized loop (SIMD body, scalar remainder, any alignment) and the scalar function agree bit for bit
    t = _phases(seed=n)[np.random.default_rng(n).permutation(n * 37)[:n]]
    one = np.array([sincos(v) for v in t]).reshape(n, 2)
    for offset in (0, 1):  # an unaligned view as well
        buf = np.concatenate([[0.5], t])[1 - offset:]
        view = buf[offset:]
        s, c = _sincos(view)
        assert np.array_equal(s, one[:, 0]) and np.array_equal(c, one[:, 1])
    big = _phases(seed=99)
    s, c = _sincos(big)
    idx = np.random.default_rng(5).integers(0, big.size, 3000)
    pairs = np.array([sincos(v) for v in big[idx]])
    assert np.array_equal(pairs[:, 0], s[idx]) and np.array_equal(pairs[:, 1], c[idx])


def _log(x):
    out = np.empty_like(x)
    log_array(x, out, np.empty(x.size, dtype=np.int64))
    return out


def _math_log(x):
    return np.array([math.log(v) for v in x])


def _log_samples():
    rng = np.random.default_rng(1)
    sqrt2 = math.sqrt(2.0)
    neighbours = np.array([np.nextafter(sqrt2, 0.0), sqrt2, np.nextafter(sqrt2, 2.0),
                           np.nextafter(np.nextafter(sqrt2, 0.0), 0.0), np.nextafter(np.nextafter(sqrt2, 2.0), 2.0)])
    scales = np.ldexp(1.0, np.arange(-1021, 1023, 7))
    eps = np.finfo(float).eps
    return {
        "random exponents": np.ldexp(rng.uniform(1.0, 2.0, 200_000), rng.integers(-1000, 1001, 200_000)),
        "near 1": np.concatenate([1.0 + rng.uniform(-1e-3, 1e-3, 50_000), 1.0 + rng.uniform(-1e-10, 1e-10, 20_000),
                                  1.0 + eps * np.arange(-2000, 2001)]),
        "powers of two": np.ldexp(1.0, np.arange(-1022, 1024)),
        "sqrt(2) neighbours": np.concatenate([neighbours * s for s in scales]
                                             + [neighbours / 2 * s for s in scales]),
        "extremes": np.array([TINY, np.nextafter(TINY, 1.0), np.finfo(float).max, 1.0, 2.0, 0.5, math.e]),
    }


@pytest.mark.parametrize("kind", ["random exponents", "near 1", "powers of two", "sqrt(2) neighbours", "extremes"])
def test_log_within_1_ulp_of_math_log(kind):
    x = _log_samples()[kind]
    assert np.all(x >= TINY) and np.all(np.isfinite(x))
    got = _log(x)
    u = _ulps(got, _math_log(x))
    assert u.max() <= 1, (x[np.argmax(u)], u.max())
    if kind == "powers of two":
        assert got[x == 1.0][0] == 0.0  # ln 1 = 0 exactly


def test_log_scalar_equals_the_array_kernel_bit_for_bit():
    x = np.concatenate([v[:500] for v in _log_samples().values()])
    np.testing.assert_array_equal(np.array([log(v) for v in x]), _log(x))
    for n in (1, 2, 5, 13, 64):  # lengths that leave a remainder after the SIMD body
        np.testing.assert_array_equal(_log(x[:n].copy()), _log(x)[:n])
