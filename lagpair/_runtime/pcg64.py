r"""NumPy's PCG64 generator and its standard normals inside the kernels: the same bits, without a call per draw.

A flow realization takes 4,408 standard normals (the OU amplitudes of 551 steps, Eq. Amplitudes), drawn from
the block's ``numpy.random.Generator`` (:mod:`lagpair.model.sampling`).  numba's ``rng.standard_normal()`` is
NumPy's ziggurat written in numba, but it reaches the 64-bit generator through a function pointer, one
opaque call per draw: a fifth of a learning episode of the whole tau grid went there, and more than half of one
at a single tau (``benchmarks/bench_normals.py``).  :func:`fill_normals` runs the same algorithm with the
generator's step inlined:

- PCG64 (O'Neill 2014, NumPy's ``PCG64``, the XSL-RR output of a 128-bit LCG): the state s and increment
  c are read from the Generator's own memory, s <- s M + c (mod 2^128) with
  M = 2549297995355413924 * 2^64 + 4865540595714422341, the output rotr64(s_hi ^ s_lo, s_hi >> 58); the
  advanced state is written back, so the Generator goes on exactly as if NumPy had drawn the numbers;
- the ziggurat (Marsaglia and Tsang 2000, as NumPy's ``random_standard_normal`` and numba's port of it,
  whose tables ``numba.np.random._constants`` holds): 8 bits pick the layer, 1 the sign, 52 the abscissa;
  the wedge and the tail draw further uniforms (next_double: the top 53 bits times 2^-53).

The sign is applied as a product with +-1.0 (exact, -0.0 included) rather than a branch, which the
data would mispredict half of the time.  A Generator over another bit generator takes numba's own path,
with the same bits; so does every Generator where NumPy lays PCG64's state out otherwise (checked once at
import: :data:`INLINE`) or where the environment variable ``LAGPAIR_PCG64_INLINE`` is 0.
``tests/test_pcg64.py`` checks the bits against ``Generator.standard_normal`` on millions of draws (the
wedge and the tail included), the generator's state after a fill, and both fallbacks.
"""
from __future__ import annotations

import ctypes
import os

import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.random._constants import fi_double, ki_double, wi_double, ziggurat_nor_inv_r, ziggurat_nor_r

from lagpair._runtime.jit import jit, jit_inline

__all__ = ["ENV", "INLINE", "MULTIPLIER", "fill_normals", "state_words"]

#: The multiplier M of PCG64's 128-bit LCG (NumPy's ``PCG64_DEFAULT_MULTIPLIER``).
MULTIPLIER = (2549297995355413924 << 64) + 4865540595714422341
_TO_UNIT = 1.0 / 9007199254740992.0  # 2^-53
_SYMBOL = "lagpair_pcg64_next_uint64"


def state_words(bit_generator) -> tuple:
    """(s_lo, s_hi, c_lo, c_hi): the state and increment of a ``numpy.random.PCG64`` as 64-bit words."""
    st = bit_generator.state["state"]
    mask = (1 << 64) - 1
    return st["state"] & mask, st["state"] >> 64, st["inc"] & mask, st["inc"] >> 64


def _memory_words(bit_generator) -> tuple:
    """The first four 64-bit words of the PCG64 state as they lie in memory (``pcg64_state.pcg_state``)."""
    holder = ctypes.cast(bit_generator.ctypes.state, ctypes.POINTER(ctypes.c_void_p))
    return tuple(ctypes.cast(holder[0], ctypes.POINTER(ctypes.c_uint64))[:4])


def _layout_is_known(bit_generator) -> bool:
    """Whether this NumPy keeps a PCG64 state as (s_lo, s_hi, c_lo, c_hi) in memory (128-bit integers)."""
    return _memory_words(bit_generator) == state_words(bit_generator)


#: Environment variable that, set to 0, sends every Generator through numba's own path (the same bits).
ENV = "LAGPAIR_PCG64_INLINE"
#: Whether the kernels draw PCG64 numbers inline (else through numba's generic path; the same bits).
_PROBE = np.random.PCG64(12345)
INLINE = _layout_is_known(_PROBE) and os.environ.get(ENV, "1") != "0"
#: A byte whose address no bit generator's next_uint64 has.
_NO_FUNCTION = ctypes.c_char()
# The kernels tell a PCG64 Generator by its next_uint64 function, a symbol that compiled code (cached
# code included) resolves in the running process; without INLINE the symbol is a byte that is no function.
llvm.add_symbol(_SYMBOL, ctypes.cast(_PROBE.ctypes.next_uint64, ctypes.c_void_p).value if INLINE
                else ctypes.addressof(_NO_FUNCTION))


@intrinsic
def _pcg_state_address(typingctx, rng):
    """The address of a Generator's PCG64 state (s, c), or 0 if its bit generator is not NumPy's PCG64
    (always 0 without :data:`INLINE`)."""
    sig = types.uintp(rng)

    def codegen(context, builder, signature, args):
        gen = cgutils.create_struct_proxy(signature.args[0])(context, builder, value=args[0])
        bitgen = cgutils.create_struct_proxy(types.NumPyRandomBitGeneratorType("bit_generator"))(
            context, builder, value=gen.bit_generator)
        word = context.get_value_type(types.uintp)
        next_uint64 = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), (word,)),
                                                     _SYMBOL)
        is_pcg64 = builder.icmp_unsigned("==", builder.ptrtoint(next_uint64, word), bitgen.fnptr_next_uint64)
        address = builder.load(builder.inttoptr(bitgen.state, word.as_pointer()))  # pcg64_state.pcg_state
        return builder.select(is_pcg64, address, ir.Constant(word, 0))

    return sig, codegen


@intrinsic
def _load_word(typingctx, address, k):
    """The 64-bit word k at ``address``."""
    sig = types.uint64(types.uintp, types.intp)

    def codegen(context, builder, signature, args):
        words = builder.inttoptr(args[0], ir.IntType(64).as_pointer())
        return builder.load(builder.gep(words, [args[1]]))

    return sig, codegen


@intrinsic
def _store_word(typingctx, address, k, value):
    """Write ``value`` to the 64-bit word k at ``address``."""
    sig = types.void(types.uintp, types.intp, types.uint64)

    def codegen(context, builder, signature, args):
        words = builder.inttoptr(args[0], ir.IntType(64).as_pointer())
        builder.store(args[2], builder.gep(words, [args[1]]))
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _lcg_step(typingctx, hi, lo, c_hi, c_lo):
    """(hi, lo) of s M + c mod 2^128 for s = (hi, lo), c = (c_hi, c_lo): one step of PCG64's LCG."""
    word = types.uint64
    sig = types.UniTuple(word, 2)(word, word, word, word)

    def codegen(context, builder, signature, args):
        wide = ir.IntType(128)

        def join(high, low):
            return builder.or_(builder.shl(builder.zext(high, wide), ir.Constant(wide, 64)), builder.zext(low, wide))

        s = builder.add(builder.mul(join(args[0], args[1]), ir.Constant(wide, MULTIPLIER)), join(args[2], args[3]))
        high = builder.trunc(builder.lshr(s, ir.Constant(wide, 64)), ir.IntType(64))
        return context.make_tuple(builder, signature.return_type, (high, builder.trunc(s, ir.IntType(64))))

    return sig, codegen


@jit_inline
def _output(hi, lo):
    """PCG64's XSL-RR output of the state (hi, lo): rotr64(hi ^ lo, hi >> 58)."""
    x = hi ^ lo
    r = hi >> np.uint64(58)
    return (x >> r) | (x << ((np.uint64(64) - r) & np.uint64(63)))


@jit_inline
def _next_double(hi, lo, c_hi, c_lo):
    """(uniform on [0, 1), hi, lo): NumPy's next_double, the top 53 bits of the next output times 2^-53."""
    hi, lo = _lcg_step(hi, lo, c_hi, c_lo)
    return (_output(hi, lo) >> np.uint64(11)) * _TO_UNIT, hi, lo


@jit
def fill_normals(rng, out):
    """Fill the 1-d float array ``out`` with the next standard normals of ``rng``: ``rng.standard_normal(out=out)``
    bit for bit, and ``rng`` advanced as by it (see the module docstring)."""
    address = _pcg_state_address(rng)
    if address == 0:
        for i in range(out.shape[0]):
            out[i] = rng.standard_normal()
        return
    lo, hi = _load_word(address, 0), _load_word(address, 1)
    c_lo, c_hi = _load_word(address, 2), _load_word(address, 3)
    for i in range(out.shape[0]):
        while True:
            hi, lo = _lcg_step(hi, lo, c_hi, c_lo)
            r = _output(hi, lo)
            idx = np.int64(r & np.uint64(0xFF))
            r >>= np.uint64(8)
            sign = np.int64(r & np.uint64(1))
            rabs = (r >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF)
            # rabs < 2^52 converts exactly through int64
            x = (np.int64(rabs) * wi_double[idx]) * (1.0 - 2.0 * sign)
            if rabs < ki_double[idx]:
                break
            if idx == 0:
                # the tail beyond r, by exponentials (1 - U avoids log 0, as NumPy)
                while True:
                    u, hi, lo = _next_double(hi, lo, c_hi, c_lo)
                    xx = -ziggurat_nor_inv_r * np.log1p(-u)
                    u, hi, lo = _next_double(hi, lo, c_hi, c_lo)
                    yy = -np.log1p(-u)
                    if yy + yy > xx * xx:
                        break
                x = -(ziggurat_nor_r + xx) if (rabs >> np.uint64(8)) & np.uint64(1) else ziggurat_nor_r + xx
                break
            u, hi, lo = _next_double(hi, lo, c_hi, c_lo)
            if (fi_double[idx - 1] - fi_double[idx]) * u + fi_double[idx] < np.exp(-0.5 * x * x):
                break
        out[i] = x
    _store_word(address, 0, lo)
    _store_word(address, 1, hi)
