"""Counter-based random numbers for the compiled kernels: Philox4x64-10 keyed by (seed, stream, index).

A counter-based generator has no state to carry: the draw is a pure function of its coordinates, so
a single run, a batched run and the analytic backend that ask for draw ``index`` of ``stream`` under
``sim.seed`` get the same bits, in any order and from any thread, without a per-run
``numpy.random.Generator``.

Algorithm
---------
Philox4x64 with 10 rounds (Salmon, Moraes, Dror and Shaw, "Parallel random numbers: as easy as 1, 2,
3", SC 2011; the Random123 reference), the bijection that ``numpy.random.Philox`` uses. One call maps
a 256-bit counter ``(c0, c1, c2, c3)`` and a 128-bit key ``(k0, k1)`` to four 64-bit words. Each
round multiplies ``c0`` and ``c2`` by the constants M0 = 0xD2E7470EE14C6C93, M1 = 0xCA5A826395121157
into 128-bit products (hi, lo) and sets::

    (c0, c1, c2, c3) <- (hi(M1 c2) ^ c1 ^ k0,  lo(M1 c2),  hi(M0 c0) ^ c3 ^ k1,  lo(M0 c0))

and between rounds the key is bumped by the Weyl constants (0x9E3779B97F4A7C15, 0xBB67AE8584CAA73B),
mod 2^64. numba has no 128-bit integer type: the compiled path forms the 64 x 64 -> 128-bit product
with an LLVM ``i128`` multiply (an intrinsic, one ``mul`` instruction on x86-64), the pure-Python
path with Python ints; :func:`mulhilo_halves_s` is the portable 32-bit-halves form, kept as a
cross-check. :func:`block_pair_s` gives the blocks of two streams at one counter with their rounds
interleaved (the same words as two :func:`block_s` calls; the disturbance's force and torque, 2.5 % of
the analytic backend's step).

Key layout (ours)
-----------------
``key = (seed, stream)``, ``counter = (block, 0, 0, 0)``, all unsigned 64-bit. ``seed`` is
``sim.seed`` (0 .. 2^63 - 1), ``stream`` names what the numbers are for (:data:`STREAM_FORCE`,
:data:`STREAM_TORQUE`, :data:`STREAM_GUST`, ...), ``block`` counts blocks of four words. The scalar
draw ``index`` is word ``index % 4`` of block ``index // 4``, so the scalar sequence
``uniform01_s(seed, stream, 0), uniform01_s(seed, stream, 1), ...`` is exactly the sequence that
``numpy.random.Generator(numpy.random.Philox(key=[seed, stream], counter=[2^64 - 1] * 4)).random()``
gives (numpy increments the counter *before* each block, so its counter is set one below ours).

Conversions
-----------
uniform: ``(x >> 11) * 2^-53``, a multiple of 2^-53 in [0, 1) -- numpy's ``random()`` conversion.
normal: Box-Muller on a pair of uniforms (u1, u2) of one block: ``r = sqrt(-2 log(1 - u1))``,
``z1 = r cos(2 pi u2)``, ``z2 = r sin(2 pi u2)``; ``1 - u1`` lies in (0, 1] so the log is finite, and
the largest normal that can come out is sqrt(2 * 53 log 2) = 8.57. Words (0, 1) give normals 0 and 1,
words (2, 3) give normals 2 and 3 of a block. The transform is exact in law (not an approximation
like a sum of uniforms); it costs one log, one sqrt and one sin/cos pair per two normals.

The module is written once for both the compiled and the pure-Python path: under
``NUMBA_DISABLE_JIT=1`` the integers are Python ints and every wrap-around is an explicit mask, so the
two paths give the same words (tests/test_rng.py runs the pure-Python path in a subprocess).
"""

from __future__ import annotations

import math

import numpy as np
from llvmlite import ir
from numba import config, njit, types
from numba.extending import intrinsic

# Streams in use (a stream is the second key word: changing it gives an unrelated sequence).
STREAM_FORCE = 0  # disturbance force, world x, y, z: uniform4_s(seed, STREAM_FORCE, sample)[0:3]
STREAM_TORQUE = 1  # disturbance torque, body x, y, z: uniform4_s(seed, STREAM_TORQUE, sample)[0:3]
STREAM_GUST = 2  # Dryden gust driving noise of step k: normal4_s(seed, 2, 2 k) and normal2_s(seed, 2, 2 k + 1)
STREAM_GUST_INIT = 3  # Dryden filter states at t = 0 (stationary): normal4_s(seed, 3, 0), normal2_s(seed, 3, 1)

if config.DISABLE_JIT:  # pure Python: exact Python ints, wrap-around by explicit masks
    _U = int
else:  # compiled: uint64 arithmetic wraps by itself, so the masks below compile to nothing
    _U = np.uint64

_MASK64 = _U(0xFFFFFFFFFFFFFFFF)
_MASK32 = _U(0xFFFFFFFF)
_S32 = _U(32)
_S11 = _U(11)
_ONE = _U(1)
_THREE = _U(3)
_TWO = _U(2)
_ZERO = _U(0)
_M0 = _U(0xD2E7470EE14C6C93)
_M1 = _U(0xCA5A826395121157)
_W0 = _U(0x9E3779B97F4A7C15)
_W1 = _U(0xBB67AE8584CAA73B)
_TWO_M53 = 1.0 / 9007199254740992.0  # 2^-53
_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def mulhilo_halves_s(a, b):
    """(hi, lo) 64-bit words of the 128-bit product a * b, from 32-bit halves (no overflow in hi).

    The portable form (Random123's fallback, also numpy's on compilers without a 128-bit type); the
    compiled kernels use :func:`_mulhilo_s` (one 128-bit multiply, 3-4x faster), the tests check
    that both give the exact product.
    """
    a_lo = a & _MASK32
    a_hi = a >> _S32
    b_lo = b & _MASK32
    b_hi = b >> _S32
    hh = a_hi * b_hi  # each partial product < 2^64
    hl = a_hi * b_lo
    lh = a_lo * b_hi
    ll = a_lo * b_lo
    carry = ((hl & _MASK32) + (lh & _MASK32) + (ll >> _S32)) >> _S32  # < 3 * 2^32: no overflow
    hi = hh + (hl >> _S32) + (lh >> _S32) + carry  # = floor(a b / 2^64) < 2^64
    lo = (ll + (((hl + lh) & _MASK64) << _S32)) & _MASK64
    return hi, lo


if config.DISABLE_JIT:
    def _mulhilo_s(a, b):
        """(hi, lo) of the exact 128-bit product (Python ints)."""
        p = a * b
        return p >> 64, p & 0xFFFFFFFFFFFFFFFF
else:
    @intrinsic
    def _mulhilo_s(typingctx, a, b):  # noqa: ARG001 - numba's intrinsic signature
        """(hi, lo) of the 128-bit product of two uint64: zext to i128, one multiply, split."""
        sig = types.UniTuple(types.uint64, 2)(types.uint64, types.uint64)

        def codegen(context, builder, signature, args):
            i128 = ir.IntType(128)
            prod = builder.mul(builder.zext(args[0], i128), builder.zext(args[1], i128))
            hi = builder.trunc(builder.lshr(prod, ir.Constant(i128, 64)), ir.IntType(64))
            lo = builder.trunc(prod, ir.IntType(64))
            return context.make_tuple(builder, signature.return_type, (hi, lo))

        return sig, codegen


@njit(cache=True, inline="always")
def philox4x64_s(c0, c1, c2, c3, k0, k1):
    """Philox4x64-10 of counter (c0..c3) under key (k0, k1): four 64-bit words (Random123's bijection).

    All arguments and results are unsigned 64-bit (``numpy.uint64`` compiled, ``int`` under
    NUMBA_DISABLE_JIT).
    """
    for r in range(10):
        if r > 0:
            k0 = (k0 + _W0) & _MASK64
            k1 = (k1 + _W1) & _MASK64
        hi0, lo0 = _mulhilo_s(_M0, c0)
        hi1, lo1 = _mulhilo_s(_M1, c2)
        c0, c1, c2, c3 = hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0
    return c0, c1, c2, c3


@njit(cache=True, inline="always")
def philox4x64_pair_s(c0, k0, k1a, k1b):
    """:func:`philox4x64_s` of counter (c0, 0, 0, 0) under the keys (k0, k1a) and (k0, k1b): the same eight
    words, the two blocks' rounds interleaved so that their chains of multiplies overlap."""
    a0, a1, a2, a3 = c0, _ZERO, _ZERO, _ZERO
    b0, b1, b2, b3 = c0, _ZERO, _ZERO, _ZERO
    for r in range(10):
        if r > 0:
            k0 = (k0 + _W0) & _MASK64
            k1a = (k1a + _W1) & _MASK64
            k1b = (k1b + _W1) & _MASK64
        hi0, lo0 = _mulhilo_s(_M0, a0)
        hi1, lo1 = _mulhilo_s(_M1, a2)
        gi0, go0 = _mulhilo_s(_M0, b0)
        gi1, go1 = _mulhilo_s(_M1, b2)
        a0, a1, a2, a3 = hi1 ^ a1 ^ k0, lo1, hi0 ^ a3 ^ k1a, lo0
        b0, b1, b2, b3 = gi1 ^ b1 ^ k0, go1, gi0 ^ b3 ^ k1b, go0
    return a0, a1, a2, a3, b0, b1, b2, b3


@njit(cache=True, inline="always")
def block_pair_s(seed, stream_a, stream_b, block):
    """Block ``block`` of two streams under ``seed``: :func:`block_s` (seed, stream_a, block) and
    (seed, stream_b, block), eight words, computed together."""
    return philox4x64_pair_s(_U(block), _U(seed), _U(stream_a), _U(stream_b))


@njit(cache=True, inline="always")
def block_s(seed, stream, block):
    """The four 64-bit words of block ``block`` of ``stream`` under ``seed`` (key and counter layout above).

    seed: int in [0, 2^63 - 1]; stream, block: ints >= 0.
    """
    return philox4x64_s(_U(block), _ZERO, _ZERO, _ZERO, _U(seed), _U(stream))


@njit(cache=True, inline="always")
def _to_unit_s(x) -> float:
    """A 64-bit word to a double in [0, 1): its top 53 bits times 2^-53 (numpy's random())."""
    return float(x >> _S11) * _TWO_M53


@njit(cache=True, inline="always")
def uniform4_s(seed, stream, block) -> tuple[float, float, float, float]:
    """Four uniforms in [0, 1) (multiples of 2^-53): scalar draws 4 block .. 4 block + 3 of the stream."""
    x0, x1, x2, x3 = block_s(seed, stream, block)
    return _to_unit_s(x0), _to_unit_s(x1), _to_unit_s(x2), _to_unit_s(x3)


@njit(cache=True, inline="always")
def uniform01_s(seed, stream, index) -> float:
    """Scalar uniform draw ``index`` of ``stream`` under ``seed``, in [0, 1): word index % 4 of block index // 4.

    Costs one Philox block per call; a kernel that needs several numbers should take a block at a
    time with :func:`uniform4_s`.
    """
    x = block_s(seed, stream, index >> 2)
    return _to_unit_s(x[index & 3])


@njit(cache=True, inline="always")
def _box_muller_s(u1: float, u2: float) -> tuple[float, float]:
    r = math.sqrt(-2.0 * math.log(1.0 - u1))
    a = _TWO_PI * u2
    return r * math.cos(a), r * math.sin(a)


@njit(cache=True, inline="always")
def normal4_s(seed, stream, block) -> tuple[float, float, float, float]:
    """Four standard normals from block ``block``: Box-Muller on words (0, 1) and (2, 3)."""
    x0, x1, x2, x3 = block_s(seed, stream, block)
    return normal4_words_s(x0, x1, x2, x3)


@njit(cache=True, inline="always")
def uniform4_words_s(x0, x1, x2, x3) -> tuple[float, float, float, float]:
    """The four uniforms of :func:`uniform4_s` from a block's words."""
    return _to_unit_s(x0), _to_unit_s(x1), _to_unit_s(x2), _to_unit_s(x3)


@njit(cache=True, inline="always")
def normal4_words_s(x0, x1, x2, x3) -> tuple[float, float, float, float]:
    """The four normals of :func:`normal4_s` from a block's words."""
    z0, z1 = _box_muller_s(_to_unit_s(x0), _to_unit_s(x1))
    z2, z3 = _box_muller_s(_to_unit_s(x2), _to_unit_s(x3))
    return z0, z1, z2, z3


@njit(cache=True, inline="always")
def normal2_s(seed, stream, block) -> tuple[float, float]:
    """The first two normals of :func:`normal4_s` (seed, stream, block), for half the transcendental cost."""
    x0, x1, _, _ = block_s(seed, stream, block)
    return _box_muller_s(_to_unit_s(x0), _to_unit_s(x1))


@njit(cache=True, inline="always")
def normal_s(seed, stream, index) -> float:
    """Scalar standard normal draw ``index`` of ``stream``: normal index % 4 of :func:`normal4_s` (index // 4)."""
    z = normal4_s(seed, stream, index >> 2)
    return z[index & 3]


# ---- NumPy-side helpers (tests, documentation, host code) -----------------------------------------

def check_seed(seed: int, name: str = "sim.seed") -> int:
    """The seed as an int, or ValueError naming it unless it is an integer in [0, 2^63 - 1]."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= int(seed) < 2**63:
        raise ValueError(f"{name} = {seed!r}: must be an integer in [0, 2^63 - 1]")
    return int(seed)


@njit(cache=True)
def _fill_uniform(seed, stream, first, out):
    for i in range(out.shape[0]):
        out[i] = uniform01_s(seed, stream, first + i)


@njit(cache=True)
def _fill_normal(seed, stream, first, out):
    for i in range(out.shape[0]):
        out[i] = normal_s(seed, stream, first + i)


def uniforms(seed: int, stream: int, n: int, first: int = 0) -> np.ndarray:
    """Scalar uniform draws first .. first + n - 1 of a stream, (n,) float64 (:func:`uniform01_s`)."""
    out = np.empty(n)
    _fill_uniform(check_seed(seed), int(stream), int(first), out)
    return out


def normals(seed: int, stream: int, n: int, first: int = 0) -> np.ndarray:
    """Scalar normal draws first .. first + n - 1 of a stream, (n,) float64 (:func:`normal_s`)."""
    out = np.empty(n)
    _fill_normal(check_seed(seed), int(stream), int(first), out)
    return out
