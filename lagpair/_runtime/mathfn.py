r"""Sine, cosine and logarithm as short polynomials, so that numba can vectorize the kernels.

Every flow evaluation needs :math:`\sin` and :math:`\cos` of two phases
(:mod:`lagpair.model.flow`), about 2,200 of each per episode.  The C library's
``sin``/``cos`` are opaque calls that keep a loop scalar.  :func:`sincos`
is written with additions, multiplications and one rounding only, so LLVM turns
a loop over independent realizations into SIMD instructions (four or eight at
a time), with exactly the same bits as the scalar code: no fused multiply-add
is formed without fastmath, and no operation depends on the lane.

Method (the classical one of fdlibm, Sun Microsystems 1993, whose minimax
coefficients are used): reduce t to r = t - q pi/2 with q = round(2t/pi),
pi/2 split in two parts (Cody-Waite) so that r is exact to ~1e-20 for
|t| < 1e5; evaluate the degree-13 odd polynomial for sin r and the degree-12
even one for cos r on [-pi/4, pi/4]; rotate by the quadrant q mod 4.  For
|t| < 1e5 (``tests/test_mathfn.py`` checks both): within 2 units in the last
place of NumPy's ``sin``/``cos`` wherever the result exceeds 1e-4 in size, and an
absolute error below 2 ulp + 2^-86 |t| everywhere.  The second bound is what
remains near the zeros t = k pi/2, where the two-part pi/2 leaves ~1e-26 |t|: far
below any physical effect, but many ulp of a result of size 1e-16 k (NumPy is
exact there; one more part of pi/2 would close the gap at two more operations).
Beyond 1e5 the reduction loses accuracy, so the callers keep their phases small
(positions enter as k.x with |x| of a few L).

:func:`log_array` does the same for the natural logarithm of positive normal
numbers (fdlibm's e_log.c: x = 2^k (1 + f) read off the bits, log(1 + f) by its
minimax polynomial in s = f / (2 + f)); the learners take the logarithms of
their separation growths for all betas at once with it (:mod:`lagpair.control.learning`).
Within 1 unit in the last place of ``math.log`` (tested).
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.jit import jit, jit_inline

__all__ = ["sincos", "sincos_array", "log_array", "log", "ACCURATE_BELOW"]

#: |t| below which :func:`sincos` has the accuracy stated in the module docstring (tested).
ACCURATE_BELOW = 1e5

_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_HI = 1.57079632673412561417e00  # first 33 bits of pi/2
_PIO2_LO = 6.07710050650619224932e-11  # pi/2 - _PIO2_HI
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@jit_inline
def sincos(t):
    """(sin t, cos t) by quadrant reduction and the fdlibm polynomials (see the module docstring)."""
    q = np.floor(t * _TWO_OVER_PI + 0.5)
    r = (t - q * _PIO2_HI) - q * _PIO2_LO
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    c = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    n = np.int64(q) & 3
    # quadrant n: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s)
    sin_t = c if n & 1 else s
    cos_t = s if n & 1 else c
    if n >= 2:
        sin_t = -sin_t
    if n == 1 or n == 2:
        cos_t = -cos_t
    return sin_t, cos_t


@jit
def sincos_array(t, sin_out, cos_out):
    """Fill ``sin_out``, ``cos_out`` with sin and cos of the 1-d array ``t`` (a loop that LLVM vectorizes)."""
    for i in range(t.shape[0]):
        sin_out[i], cos_out[i] = sincos(t[i])


_LG1, _LG2, _LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
_LG4, _LG5, _LG6 = 2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_MANTISSA = 0x000FFFFFFFFFFFFF
_ONE_BITS = 0x3FF0000000000000
_SQRT2_MANTISSA = 0x6A09E667F3BCD  # mantissa bits of sqrt(2)


@jit_inline
def log_array(x, out, scratch):
    """out[i] = ln x[i] for positive normal floats x (1-d); ``scratch`` is an int64 array of x's size.

    Bits as integers (``x.view(np.int64)``): exponent k and mantissa m in [1, 2); when
    m > sqrt(2) the mantissa is halved (k + 1) so that f = m - 1 lies in
    [sqrt(2)/2 - 1, sqrt(2) - 1]; then ln x = k ln 2 + ln(1 + f) with fdlibm's
    polynomial, ln 2 split in two parts.  No branch depends on the data.
    """
    bits = x.view(np.int64)
    for i in range(x.shape[0]):
        b = bits[i]
        mant = b & _MANTISSA
        big = mant > _SQRT2_MANTISSA
        # m in [1, 2), or m / 2 in [sqrt(2)/2, 1) when m > sqrt(2)
        scratch[i] = mant | (_ONE_BITS - (0x0010000000000000 if big else 0))
        out[i] = ((b >> 52) - 1023 + (1 if big else 0)) * 1.0
    m = scratch.view(np.float64)
    for i in range(x.shape[0]):
        k = out[i]
        f = m[i] - 1.0
        s = f / (2.0 + f)
        z = s * s
        w = z * z
        t1 = w * (_LG2 + w * (_LG4 + w * _LG6))
        t2 = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7)))
        R = t2 + t1
        hfsq = 0.5 * f * f
        out[i] = k * _LN2_HI - ((hfsq - (s * (hfsq + R) + k * _LN2_LO)) - f)


@jit
def log(x):
    """ln x of one positive normal float, by :func:`log_array` (the same bits; for references and tests)."""
    out = np.empty(1)
    log_array(np.array([x]), out, np.empty(1, dtype=np.int64))
    return out[0]
