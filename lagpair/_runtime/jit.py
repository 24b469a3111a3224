"""The numba options of every kernel, set once: ``@jit`` for a kernel, ``@jit_inline`` for a helper.

Like numba-stats' ``_util._jit``: every kernel of the package is compiled with
``cache=True`` (the compiled code kept on disk, see :mod:`lagpair._runtime.numba_cache`
for where), and the small helpers that run inside the hot loops -- a formula
of a few flops, a tableau entry, an amplitude at a node -- are also inlined
into their callers at numba's level (``inline="always"``), so that LLVM sees
one loop body and can vectorize it.  No kernel uses fastmath: the kernels are
tested bit for bit against plain references and must give the same bits in
SIMD and scalar code.

``error_model="numpy"``: a floating-point division is IEEE's (x / 0 is inf or
nan), not Python's test of every divisor before dividing (the default
"python", which raises ZeroDivisionError).  The quotients are the same bits;
what goes is a compare and a branch per division, which kept LLVM from
vectorizing loops that divide (``mathfn.log_array``'s, for one) and cost a
learning task and a validation task 4 to 5% of their time
(``benchmarks/bench_error_model.py``).  No divisor of a kernel can be zero for
validated input: the parameters are checked, with a one-line error, before any
kernel runs.

Note that numba's cache does not notice the edit of an inlined helper in
another module: after such an edit remove the ``*.nbi``/``*.nbc`` files.
"""
from __future__ import annotations

import functools

import numba

__all__ = ["jit", "jit_inline"]

#: The decorator of a kernel: ``numba.njit`` with the package's options.
jit = functools.partial(numba.njit, cache=True, error_model="numpy")
#: The decorator of a helper inlined into every kernel that calls it.
jit_inline = functools.partial(numba.njit, cache=True, inline="always", error_model="numpy")
