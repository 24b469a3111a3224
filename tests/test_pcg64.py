"""The inlined PCG64 normals against their oracle, ``Generator.standard_normal``: the same bits, the same state.

:func:`lagpair._runtime.pcg64.fill_normals` reads and advances the Generator's own PCG64 state; NumPy's
ziggurat has three paths (the rectangle, 99.3% of draws; the wedge, one more uniform; the tail beyond
r = 3.654, two or more), and a draw that lands on the wedge or tail consumes more than one 64-bit
number, so millions of draws are compared and the tail is checked to have been taken.
"""
from __future__ import annotations

import hashlib
import os
import platform
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba.np.random._constants import ziggurat_nor_r

from lagpair._runtime import pcg64
from lagpair.control.learning import learn
from lagpair.model.params import ControlParams
from lagpair._runtime.pcg64 import fill_normals, state_words
from lagpair.model.sampling import block_generator, draw_normals, draw_start


def _pair(seed, bit_generator=np.random.PCG64):
    return np.random.Generator(bit_generator(seed)), np.random.Generator(bit_generator(seed))


def test_the_inline_path_is_taken_on_this_platform():
    # x86-64 and aarch64 NumPy builds hold PCG64's state as 128-bit integers, which the kernels read directly
    if platform.machine() in ("x86_64", "AMD64", "aarch64", "arm64"):
        assert pcg64.INLINE


@pytest.mark.parametrize("n", [0, 1, 2, 3, 255, 256, 4408])
@pytest.mark.parametrize("seed", [0, 1, 12345])
def test_normals_and_the_state_after_them_are_numpys(seed, n):
    ours, numpys = _pair(seed)
    got = np.empty(n)
    fill_normals(ours, got)
    assert got.tobytes() == numpys.standard_normal(n).tobytes()
    assert ours.bit_generator.state == numpys.bit_generator.state
    assert ours.random() == numpys.random()


def test_millions_of_normals_take_the_wedge_and_the_tail_with_numpys_bits():
    ours, numpys = _pair(2023)
    got = np.empty(3_000_001)
    fill_normals(ours, got)
    want = numpys.standard_normal(got.size)
    assert got.tobytes() == want.tobytes()
    # 2 P(|x| > r) = 2.6e-4: about 780 tail draws; each took the tail's own loop
    assert np.count_nonzero(np.abs(got) > ziggurat_nor_r) > 500
    assert ours.bit_generator.state == numpys.bit_generator.state


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**63), chunks=st.lists(st.integers(0, 700), min_size=1, max_size=6))
def test_fills_interleaved_with_numbas_own_draws_follow_numpy(seed, chunks):
    """A kernel's draws mix fill_normals with numba's rng.random() (draw_start): one stream, in order."""
    ours, numpys = _pair(seed)
    for n in chunks:
        got = np.empty((n, 1))
        x0, y0, theta = draw_normals(ours, 2.0, got)
        want = (2.0 * numpys.random(), 2.0 * numpys.random(), 2.0 * np.pi * numpys.random())
        assert (x0, y0, theta) == want
        assert got.tobytes() == numpys.standard_normal((n, 1)).tobytes()
    assert ours.bit_generator.state == numpys.bit_generator.state


def test_a_strided_output_is_filled_in_order():
    ours, numpys = _pair(7)
    out = np.zeros(40)
    fill_normals(ours, out[::2])
    assert out[::2].tobytes() == numpys.standard_normal(20).tobytes()
    assert not out[1::2].any()


@pytest.mark.parametrize("bit_generator", [np.random.MT19937, np.random.Philox, np.random.PCG64DXSM, np.random.SFC64])
def test_other_bit_generators_take_numbas_path_with_the_same_bits(bit_generator):
    ours, numpys = _pair(11, bit_generator)
    got = np.empty(5000)
    fill_normals(ours, got)
    assert got.tobytes() == numpys.standard_normal(5000).tobytes()
    assert ours.random() == numpys.random()


def test_the_package_generators_are_pcg64_and_draw_start_still_reads_them():
    rng = block_generator(3, "learning", 5)
    assert isinstance(rng.bit_generator, np.random.PCG64)
    copy = np.random.Generator(np.random.PCG64())
    copy.bit_generator.state = rng.bit_generator.state
    assert draw_start(rng, 1.0) == (copy.random(), copy.random(), 2.0 * np.pi * copy.random())


def test_state_words_split_the_128_bit_state():
    bg = np.random.PCG64(99)
    lo, hi, c_lo, c_hi = state_words(bg)
    st_ = bg.state["state"]
    assert (hi << 64) | lo == st_["state"] and (c_hi << 64) | c_lo == st_["inc"]
    assert c_lo & 1  # an LCG increment is odd


_WITHOUT_INLINE = """
import hashlib, sys
import numpy as np
from lagpair._runtime import pcg64
from lagpair.control.learning import learn
from lagpair.model.params import ControlParams
assert not pcg64.INLINE
out = np.empty(100_000)
pcg64.fill_normals(np.random.default_rng(8), out)
assert out.tobytes() == np.random.default_rng(8).standard_normal(out.size).tobytes()
run = learn([0.0, 0.5], ControlParams(tau=0.3), episodes=40, seed=2)
print(hashlib.sha256(run.Q.tobytes() + run.R_lambda.tobytes()).hexdigest())
"""


def test_without_the_inline_path_every_kernel_gives_the_same_bits():
    """LAGPAIR_PCG64_INLINE=0 (as where NumPy lays PCG64 out otherwise): numba's path, the same learning run."""
    env = dict(os.environ, **{pcg64.ENV: "0"})
    done = subprocess.run([sys.executable, "-c", _WITHOUT_INLINE], env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    run = learn([0.0, 0.5], ControlParams(tau=0.3), episodes=40, seed=2)
    assert done.stdout.split()[-1] == hashlib.sha256(run.Q.tobytes() + run.R_lambda.tobytes()).hexdigest()
