"""Step 2 of the RRM: the numba kernels (private; MODEL.md, "Step 2: rolling").

Section 1 is a small explicit-SIMD layer: a numba type for one LLVM vector of doubles and
the few operations the kernels need, each emitted as one IEEE instruction without
fast-math flags. Section 2 holds the compiled pieces, each testable alone: the Eq. 2
factor table, the exact load-balance solve of one step (Eq. 3), the one-cell time loop
(``_roll``: the window's slots in the vector lanes) and the batched time loop
(``_roll_batch``: B cells of one profile in the lanes, their K, C, speed and load free).
Both loops reduce as they step, into the averaging sums of MODEL.md "Averaging", and
write per-step outputs only when asked. Section 3 is the thin Python drivers that
allocate the output arrays. Inputs are
validated by :mod:`rrm_fast.model` before anything here runs; the kernels trust them.

Kinematics, geometry and grooves are run-time arguments of one compiled time loop:
- ``rolling`` keeps the state w per road sample (an array indexed by j), ``patch`` per
  window slot (indexed by i = k + k_a);
- the tire shape enters only through the arrays h_k and h'(xi_k);
- a void road sample has an infinite offset a_k (it never carries load) and resets w.

Summation order. Both time loops evaluate every sum over the window in one fixed order,
so that a cell gives the same bits alone and in a batch: the window is padded with slots
never in contact (h = +inf) to a multiple of ``CLASSES`` = 8; slot i adds into partial
sum p_(i mod 8), each partial sums its slots in increasing i starting from +0.0, and the
partials combine as ((p0 + p4) + (p1 + p5)) + ((p2 + p6) + (p3 + p7)). The one-cell loop
gets this from two 4-lane accumulators and a fixed horizontal tree, the batched loop by
summing each cell (lane) class by class. The element arithmetic is shared (the same
helper functions, explicit fused multiply-adds), and so is Newton's path (the same warm
start and iterates per cell), so every output agrees bit for bit.
"""

from __future__ import annotations

import math
import operator

import numpy as np
from llvmlite import binding as llvm
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic, models, overload, register_model

# ---------------------------------------------------------------------------------------
# Section 1: explicit SIMD
# ---------------------------------------------------------------------------------------
# LLVM vectorises a sum over slots only if it may reassociate it, and then picks the
# order itself (vector width, interleave count and the horizontal tree), differently
# per loop and per CPU. Writing the vectors out fixes the order on every machine: each
# operation below is one IEEE operation per lane, with no fast-math flags.


class _F64Vector(types.Type):
    """numba type of an LLVM ``<width x double>`` value."""

    def __init__(self, width):
        self.width = width
        super().__init__(name=f"f64x{width}")


@register_model(_F64Vector)
class _F64VectorModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, ir.VectorType(ir.DoubleType(), fe_type.width))


_I32 = ir.IntType(32)


def _vectors(*tys):
    """True if every type is the same vector type."""
    return isinstance(tys[0], _F64Vector) and all(t == tys[0] for t in tys)


def _contiguous(arr):
    return (isinstance(arr, types.Array) and arr.dtype == types.float64 and arr.ndim == 1
            and arr.layout == "C")


def _vector_io(width):
    """load(arr, i) -> arr[i:i + width] and splat(x) -> (x, ..., x) for one width."""
    vt = _F64Vector(width)

    @intrinsic
    def load(typingctx, arr, i):
        if not (_contiguous(arr) and isinstance(i, types.Integer)):
            return None

        def codegen(context, builder, sig, args):
            data = context.make_array(sig.args[0])(context, builder, args[0]).data
            index = context.cast(builder, args[1], sig.args[1], types.intp)
            ptr = builder.bitcast(builder.gep(data, [index]),
                                  context.get_value_type(vt).as_pointer())
            return builder.load(ptr, align=8)

        return vt(arr, i), codegen

    @intrinsic
    def splat(typingctx, x):
        if not isinstance(x, (types.Float, types.Integer)):
            return None

        def codegen(context, builder, sig, args):
            value = context.cast(builder, args[0], sig.args[0], types.float64)
            undef = ir.Constant(context.get_value_type(vt), ir.Undefined)
            one = builder.insert_element(undef, value, ir.Constant(_I32, 0))
            return builder.shuffle_vector(one, undef,
                                          ir.Constant(ir.VectorType(_I32, width), [0] * width))

        return vt(x), codegen

    return load, splat


_load4, _splat4 = _vector_io(4)  # the one-cell loop: 4 slots per vector (256 bits)
# Cells per batch: the lanes of one vector in the batched loop. 8 (512 bits) ran 1.35x as
# fast as 4 (256 bits) and as 16 (two 512-bit halves; the arrays of one step no longer
# fit the L1 cache): NOTES.md, "Batched kernel".
BATCH = 8
_loadb, _splatb = _vector_io(BATCH)
# Whether the host's vector registers hold BATCH doubles (AVX-512: 32 of them); where they
# do not (AVX2: 16 of 256 bits) loops keep fewer accumulators (_batch_update). Compiled
# in: numba's cache is kept per CPU.
WIDE_VECTORS = bool(llvm.get_host_cpu_features().get("avx512f", False))


@intrinsic
def _at(typingctx, arr, i):
    """arr[i] without numba's negative-index wraparound (i >= 0 by construction)."""
    if not (_contiguous(arr) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        index = context.cast(builder, args[1], sig.args[1], types.intp)
        return builder.load(builder.gep(data, [index]))

    return types.float64(arr, i), codegen


@intrinsic
def _store(typingctx, arr, i, v):
    """arr[i:i + width] = v."""
    if not (_contiguous(arr) and isinstance(i, types.Integer) and _vectors(v)):
        return None

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        index = context.cast(builder, args[1], sig.args[1], types.intp)
        ptr = builder.bitcast(builder.gep(data, [index]), args[2].type.as_pointer())
        builder.store(args[2], ptr, align=8)
        return context.get_dummy_value()

    return types.none(arr, i, v), codegen


def _binary(name):
    @intrinsic
    def op(typingctx, a, b):
        if not _vectors(a, b):
            return None

        def codegen(context, builder, sig, args):
            return getattr(builder, name)(args[0], args[1])

        return a(a, b), codegen

    return op


def _register_operator(py_op, vector_op):
    @overload(py_op)
    def _impl(a, b):
        if _vectors(a, b):
            return lambda a, b: vector_op(a, b)


for _py_op, _name in ((operator.add, "fadd"), (operator.sub, "fsub"),
                      (operator.mul, "fmul"), (operator.truediv, "fdiv")):
    _register_operator(_py_op, _binary(_name))


@intrinsic
def _fma(typingctx, a, b, c):
    """a * b + c, rounded once (llvm.fma: exact on every CPU, one instruction with FMA)."""
    if not _vectors(a, b, c):
        return None

    def codegen(context, builder, sig, args):
        vt = args[0].type
        name = f"llvm.fma.v{vt.count}f64"
        fnty = ir.FunctionType(vt, [vt, vt, vt])
        fma = cgutils.get_or_insert_function(builder.module, fnty, name)
        return builder.call(fma, list(args))

    return a(a, b, c), codegen


def _select(predicate):
    @intrinsic
    def where(typingctx, a, b, x, y):
        if not _vectors(a, b, x, y):
            return None

        def codegen(context, builder, sig, args):
            if predicate == "!=":  # unordered: NaN counts as different
                mask = builder.fcmp_unordered(predicate, args[0], args[1])
            else:
                mask = builder.fcmp_ordered(predicate, args[0], args[1])
            return builder.select(mask, args[2], args[3])

        return x(a, b, x, y), codegen

    return where


_where_lt = _select("<")  # x where a < b, else y (per lane)
_where_gt = _select(">")
_where_ne = _select("!=")
_where_eq = _select("==")


def _any(predicate):
    @intrinsic
    def any_(typingctx, a, b):
        if not _vectors(a, b):
            return None

        def codegen(context, builder, sig, args):
            if predicate == "!=":
                mask = builder.fcmp_unordered(predicate, args[0], args[1])
            else:
                mask = builder.fcmp_ordered(predicate, args[0], args[1])
            bits = ir.IntType(sig.args[0].width)
            return builder.icmp_unsigned("!=", builder.bitcast(mask, bits), ir.Constant(bits, 0))

        return types.boolean(a, b), codegen

    return any_


_any_ne = _any("!=")  # True if a != b in some lane
_any_eq = _any("==")


@intrinsic
def _fill(typingctx, like, x):
    """A vector of ``like``'s width with every lane x."""
    if not (_vectors(like) and isinstance(x, (types.Float, types.Integer))):
        return None

    def codegen(context, builder, sig, args):
        width = sig.args[0].width
        value = context.cast(builder, args[1], sig.args[1], types.float64)
        undef = ir.Constant(args[0].type, ir.Undefined)
        one = builder.insert_element(undef, value, ir.Constant(_I32, 0))
        return builder.shuffle_vector(one, undef,
                                      ir.Constant(ir.VectorType(_I32, width), [0] * width))

    return like(like, x), codegen


@intrinsic
def _lane(typingctx, v, i):
    """Lane i of v."""
    if not (_vectors(v) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        index = context.cast(builder, args[1], sig.args[1], types.int32)
        return builder.extract_element(args[0], index)

    return types.float64(v, i), codegen


@intrinsic
def _hsum(typingctx, v):
    """Sum of the lanes in a fixed tree: (l0 + l1) + (l2 + l3) for four lanes."""
    if not _vectors(v):
        return None

    def codegen(context, builder, sig, args):
        terms = [builder.extract_element(args[0], ir.Constant(_I32, k))
                 for k in range(sig.args[0].width)]
        while len(terms) > 1:
            terms = [builder.fadd(terms[k], terms[k + 1]) for k in range(0, len(terms), 2)]
        return terms[0]

    return types.float64(v), codegen


# ---------------------------------------------------------------------------------------
# Section 2: numba kernels
# ---------------------------------------------------------------------------------------

CLASSES = 8  # partial sums per window sum (slot i adds into partial i mod 8)


@njit(nogil=True, cache=True)
def _friction_factors(z, dx, mu, start, phi, locked):
    """Eq. 2 factor per road sample and mu: phi = (s + mu) / (1 - mu s).

    Fills ``phi[q, i]`` for the road samples j = start + i, i < phi.shape[1] (clipped to
    the samples that have two neighbours). s_j = (z_{j+1} - z_{j-1}) / (2 dx) is the slope
    of the pseudo smooth inclined plane. Where 1 - mu s <= 0 the element would be
    wedge-locked: phi is set to 0 and counted in the running sum ``locked[q, i + 1]``
    (``locked[q, i]`` is the number of locking samples before i), so that a window's
    lock count costs two reads.
    """
    m = z.shape[0]
    slope = np.zeros(phi.shape[1])  # once per sample, not per mu (a division each)
    for i in range(phi.shape[1]):
        j = start + i
        if 0 < j < m - 1:
            slope[i] = (z[j + 1] - z[j - 1]) / (2.0 * dx)
    for q in range(mu.shape[0]):
        locked[q, 0] = 0
        count = 0
        for i in range(phi.shape[1]):
            j = start + i
            if 0 < j < m - 1:
                s = slope[i]
                den = 1.0 - mu[q] * s
                if den > 0.0:
                    phi[q, i] = (s + mu[q]) / den
                else:
                    phi[q, i] = 0.0
                    count += 1
            else:
                phi[q, i] = 0.0
            locked[q, i + 1] = count


@njit(nogil=True)
def _aligned_zeros(n):
    """float64[n] of zeros starting on a 64-byte boundary (one cache line, one zmm row).

    numba's allocator aligns to 32 bytes; a 64-byte row at a 32-byte offset spans two
    cache lines, and every load and store of it costs two (the batched loop ran 1.6x
    slower).
    """
    buf = np.zeros(n + 8)
    k = (-(buf.ctypes.data >> 3)) & 7
    return buf[k:k + n]


@njit(nogil=True, cache=True)
def _road_arrays(z, void, dx, pad):
    """The road as the rubber meets it, padded by ``pad`` samples past the profile's end.

    Returns ``road`` (z, -inf on void samples, so that a_k = +inf there), ``rubber_below``
    (number of rubber samples before j) and ``slope`` (s_j of Eq. 2, for the
    friction-free part of Eq. 4).
    """
    m = z.shape[0]
    road = np.zeros(m + pad)
    rubber_below = np.zeros(m + 1, dtype=np.int64)
    slope = np.zeros(m + pad)
    for j in range(m):
        road[j] = z[j] - void[j]
        rubber_below[j + 1] = rubber_below[j] + (1 if void[j] == 0.0 else 0)
        if 0 < j < m - 1:
            slope[j] = (z[j + 1] - z[j - 1]) / (2.0 * dx)
    return road, rubber_below, slope


# --- element arithmetic, shared by both time loops (any vector width) -------------------

@njit(nogil=True)
def _offset(h, z, w_prev, beta):
    """a_k = h_k - z_j + beta w_prev: Eq. 3's offset (w_free = beta w_prev)."""
    return _fma(beta, w_prev, h - z)


@njit(nogil=True)
def _active_sums(a, d, count, total):
    """Add the elements with a < d to the active set's count and sum."""
    return (_where_lt(a, d, count + _fill(a, 1.0), count),
            _where_lt(a, d, total + a, total))


@njit(nogil=True)
def _finite_sums(a, count, total):
    """Add the elements with a < inf (rubber) to a count and sum."""
    return _active_sums(a, _fill(a, math.inf), count, total)


@njit(nogil=True)
def _element_force(a, w_prev, phi0, d, area, beta, total, crr0):
    """Eq. 3's outcome for a vector of elements: F_k, w_new, sum F and sum F phi(mu_0).

    F_k = A max(0, g_k - w_free), w = max(g_k, w_free) = w_free + F_k / A, and 0 on a
    void (a = +inf).
    """
    zero = _fill(a, 0.0)
    g = d - a
    u = _where_gt(g, zero, g, zero)
    f = area * u
    w_new = _where_lt(a, _fill(a, math.inf), _fma(beta, w_prev, u), zero)
    return f, w_new, total + f, _fma(f, phi0, crr0)


@njit(nogil=True)
def _rubber_force(a, w_prev, phi0, d, area, beta, total, crr0):
    """:func:`_element_force` on a road without voids: the same bits, fewer operations.

    Only the padding slots have a = +inf there, and their state stays 0, so the void
    select returns what it would select anyway.
    """
    zero = _fill(a, 0.0)
    g = d - a
    u = _where_gt(g, zero, g, zero)
    f = area * u
    return f, _fma(beta, w_prev, u), total + f, _fma(f, phi0, crr0)


@njit(nogil=True)
def _element_update(a, w_prev, phi0, s, d, area, beta, sums):
    """:func:`_element_force` and the energy audit's sums (MODEL.md "Energy audit").

    ``sums`` = (sum F, sum F phi(mu_0), sum F s, damper sum (w - w_prev)^2 over rubber,
    released w_prev^2 over voids, stored w^2).
    """
    inf = _fill(a, math.inf)
    total, crr0, slope, damped, released, stored = sums
    f, w_new, total, crr0 = _element_force(a, w_prev, phi0, d, area, beta, total, crr0)
    dw = w_new - w_prev
    return f, w_new, (
        total,
        crr0,
        _fma(f, s, slope),
        _where_lt(a, inf, _fma(dw, dw, damped), damped),
        _where_lt(a, inf, released, _fma(w_prev, w_prev, released)),
        _fma(w_new, w_new, stored),
    )


@njit(nogil=True)
def _rubber_update(a, w_prev, phi0, s, d, area, beta, sums):
    """:func:`_element_update` on a road without voids (``released`` stays +0.0)."""
    total, crr0, slope, damped, released, stored = sums
    f, w_new, total, crr0 = _rubber_force(a, w_prev, phi0, d, area, beta, total, crr0)
    dw = w_new - w_prev
    return f, w_new, (
        total,
        crr0,
        _fma(f, s, slope),
        _fma(dw, dw, damped),
        released,
        _fma(w_new, w_new, stored),
    )


# --- the one-cell loop: the window's slots in the lanes ----------------------------------
# Two 4-lane accumulators per sum: lanes of the first take the slots i = 0..3 (mod 8),
# of the second 4..7; _hsum(first + second) is the documented tree.

@njit(nogil=True)
def _window_offsets(h, zn, wn, beta, d, a):
    """a_k for the window into ``a``, and the count and sum of a_k < d (the warm start)."""
    dv = _splat4(d)
    zero = _splat4(0.0)
    c0, t0, c1, t1 = zero, zero, zero, zero
    for i in range(0, a.shape[0], CLASSES):
        a0 = _offset(_load4(h, i), _load4(zn, i), _load4(wn, i), beta)
        a1 = _offset(_load4(h, i + 4), _load4(zn, i + 4), _load4(wn, i + 4), beta)
        _store(a, i, a0)
        _store(a, i + 4, a1)
        c0, t0 = _active_sums(a0, dv, c0, t0)
        c1, t1 = _active_sums(a1, dv, c1, t1)
    return _hsum(c0 + c1), _hsum(t0 + t1)


@njit(nogil=True)
def _window_active(a, d):
    """Count and sum of the offsets a_i < d: the active set of the load function at d."""
    dv = _splat4(d)
    zero = _splat4(0.0)
    c0, t0, c1, t1 = zero, zero, zero, zero
    for i in range(0, a.shape[0], CLASSES):
        c0, t0 = _active_sums(_load4(a, i), dv, c0, t0)
        c1, t1 = _active_sums(_load4(a, i + 4), dv, c1, t1)
    return _hsum(c0 + c1), _hsum(t0 + t1)


@njit(nogil=True)
def _window_finite(a):
    """Count and sum of the finite offsets (every rubber element)."""
    zero = _splat4(0.0)
    c0, t0, c1, t1 = zero, zero, zero, zero
    for i in range(0, a.shape[0], CLASSES):
        c0, t0 = _finite_sums(_load4(a, i), c0, t0)
        c1, t1 = _finite_sums(_load4(a, i + 4), c1, t1)
    return _hsum(c0 + c1), _hsum(t0 + t1)


@njit(nogil=True)
def _window_newton(a, target, d, count, total):
    """Newton on f(d) = sum_i max(0, d - a_i) = target, given f's active set at d.

    f is convex, piecewise linear and increasing. One Newton step from any d with at least
    one active element lands at or right of the root; from there Newton decreases
    monotonically and stops when the active set {a_i < d} no longer changes, at which
    point d = (target + sum of active a_i) / (their count) exactly. ``a`` has a multiple
    of 8 elements (padding +inf); ``count`` is a float.

    Returns the root and the number of elements with a_i < d there: those in contact
    (d - a_i > 0 exactly when a_i < d, IEEE subtraction being monotone and exact at 0).
    """
    if count == 0.0:
        # Every finite element active: that line lies below f, so its root is right of f's.
        count, total = _window_finite(a)
    for _ in range(a.shape[0] + 2):
        d = (target + total) / count
        new_count, new_total = _window_active(a, d)
        if new_count == count:
            break
        count = new_count
        total = new_total
    return d, count


@njit(nogil=True, cache=True)
def _solve_load(a, target, d):
    """Exact root of  sum_i max(0, d - a_i) = target  (Eq. 3 divided by A), from d.

    Void slots carry a_i = +inf. ``d`` is the warm start (the previous step's delta).
    """
    padded = np.full(-(-a.shape[0] // CLASSES) * CLASSES, math.inf)
    padded[:a.shape[0]] = a
    count, total = _window_active(padded, d)
    return _window_newton(padded, target, d, count, total)[0]


@njit(nogil=True)
def _window_update(a, wn, phi0, sn, d, area, beta, force):
    """Forces and new states of the window (in place), and the sums of one step.

    (_rubber_update would give the same bits on a road without voids, but this loop
    measured 20 % slower with it: the one-cell loop takes the general form always.)
    """
    dv = _splat4(d)
    zero = _splat4(0.0)
    s0 = (zero, zero, zero, zero, zero, zero)
    s1 = s0
    for i in range(0, a.shape[0], CLASSES):
        f, w_new, s0 = _element_update(_load4(a, i), _load4(wn, i), _load4(phi0, i),
                                       _load4(sn, i), dv, area, beta, s0)
        _store(force, i, f)
        _store(wn, i, w_new)
        j = i + 4
        f, w_new, s1 = _element_update(_load4(a, j), _load4(wn, j), _load4(phi0, j),
                                       _load4(sn, j), dv, area, beta, s1)
        _store(force, j, f)
        _store(wn, j, w_new)
    return (_hsum(s0[0] + s1[0]), _hsum(s0[1] + s1[1]), _hsum(s0[2] + s1[2]),
            _hsum(s0[3] + s1[3]), _hsum(s0[4] + s1[4]), _hsum(s0[5] + s1[5]))


@njit(nogil=True)
def _window_force(a, wn, phi0, d, area, beta, force):
    """:func:`_window_update` without the energy audit: sum F and sum F phi(mu_0) only."""
    dv = _splat4(d)
    zero = _splat4(0.0)
    t0, c0, t1, c1 = zero, zero, zero, zero
    for i in range(0, a.shape[0], CLASSES):
        f, w_new, t0, c0 = _element_force(_load4(a, i), _load4(wn, i), _load4(phi0, i), dv,
                                          area, beta, t0, c0)
        _store(force, i, f)
        _store(wn, i, w_new)
        j = i + 4
        f, w_new, t1, c1 = _element_force(_load4(a, j), _load4(wn, j), _load4(phi0, j), dv,
                                          area, beta, t1, c1)
        _store(force, j, f)
        _store(wn, j, w_new)
    return _hsum(t0 + t1), _hsum(c0 + c1)


@njit(nogil=True)
def _window_dot(x, y):
    """sum_i x_i y_i in the documented order."""
    zero = _splat4(0.0)
    s0, s1 = zero, zero
    for i in range(0, x.shape[0], CLASSES):
        s0 = _fma(_load4(x, i), _load4(y, i), s0)
        s1 = _fma(_load4(x, i + 4), _load4(y, i + 4), s1)
    return _hsum(s0 + s1)


def _mu_pass_of(k):
    """The pass over the window for mu q..q+k-1 (2 <= k <= 6), ``k`` a constant of the
    compiled function: 2 k accumulator chains, the forces read once for all k.

    ``phif`` is the factor table flat (row q from q * ``stride``): a slice of the 2-D
    table per mu and step cost more than a short pass's FMAs.
    """

    @njit(nogil=True, inline="always")
    def mu_pass(force, phif, stride, first, q, sums):
        n = force.shape[0]
        zero = _splat4(0.0)
        o0 = q * stride + first
        o1, o2, o3, o4, o5 = o0 + stride, o0 + 2 * stride, o0 + 3 * stride, \
            o0 + 4 * stride, o0 + 5 * stride  # (those past k not read)
        a0, b0, a1, b1, a2, b2 = zero, zero, zero, zero, zero, zero
        a3, b3, a4, b4, a5, b5 = zero, zero, zero, zero, zero, zero
        for i in range(0, n, CLASSES):
            f = _load4(force, i)
            g = _load4(force, i + 4)
            a0 = _fma(f, _load4(phif, o0 + i), a0)
            b0 = _fma(g, _load4(phif, o0 + i + 4), b0)
            a1 = _fma(f, _load4(phif, o1 + i), a1)
            b1 = _fma(g, _load4(phif, o1 + i + 4), b1)
            if k > 2:
                a2 = _fma(f, _load4(phif, o2 + i), a2)
                b2 = _fma(g, _load4(phif, o2 + i + 4), b2)
            if k > 3:
                a3 = _fma(f, _load4(phif, o3 + i), a3)
                b3 = _fma(g, _load4(phif, o3 + i + 4), b3)
            if k > 4:
                a4 = _fma(f, _load4(phif, o4 + i), a4)
                b4 = _fma(g, _load4(phif, o4 + i + 4), b4)
            if k > 5:
                a5 = _fma(f, _load4(phif, o5 + i), a5)
                b5 = _fma(g, _load4(phif, o5 + i + 4), b5)
        sums[q] = _hsum(a0 + b0)
        sums[q + 1] = _hsum(a1 + b1)
        if k > 2:
            sums[q + 2] = _hsum(a2 + b2)
        if k > 3:
            sums[q + 3] = _hsum(a3 + b3)
        if k > 4:
            sums[q + 4] = _hsum(a4 + b4)
        if k > 5:
            sums[q + 5] = _hsum(a5 + b5)

    return mu_pass


_mu_pass2, _mu_pass3, _mu_pass4, _mu_pass5, _mu_pass6 = (_mu_pass_of(k) for k in range(2, 7))
MAX_PASS = 6  # mu per pass: 12 accumulators, the two force vectors, 16 AVX2 registers


@njit(nogil=True)
def _mu_passes(n_mu):
    """(passes, size, longer) for mu 1..n_mu-1: as few passes of at most MAX_PASS mu as
    can hold them, of ``size`` mu, the first ``longer`` of them one more.

    Two FMA pipes of latency 4 need eight chains in flight, so a pass of k < 4 mu costs
    about as much as one of four: the old split into passes of four and single dots
    (ten mu: 4 + 4 + 1) took the sums 1.14-1.16x as long as 5 + 4. Formed once per
    kernel call: per step, the integer divisions cost about as much as a short pass.
    """
    rest = n_mu - 1
    if rest <= 0:
        return 0, 0, 0
    passes = -(-rest // MAX_PASS)
    return passes, rest // passes, rest % passes


@njit(nogil=True)
def _window_tangential(force, phif, stride, passes, first, sums):
    """sums[q] = sum_i F_i phi[q, first + i] for q >= 1 (Eq. 2 summed as in Eq. 4).

    ``first`` is the column of the window's first road sample in the factor table phi,
    here flat (``phif``, rows ``stride`` apart); ``passes`` is
    :func:`_mu_passes`. Each pass reads the forces once for its mu values. sums[0] is
    left to the caller, which fuses it with the update.
    """
    n_pass, size, longer = passes
    q = 1
    for j in range(n_pass):
        k = size + 1 if j < longer else size
        if k == 6:
            _mu_pass6(force, phif, stride, first, q, sums)
        elif k == 5:
            _mu_pass5(force, phif, stride, first, q, sums)
        elif k == 4:
            _mu_pass4(force, phif, stride, first, q, sums)
        elif k == 3:
            _mu_pass3(force, phif, stride, first, q, sums)
        elif k == 2:
            _mu_pass2(force, phif, stride, first, q, sums)
        else:
            o = q * stride + first
            sums[q] = _window_dot(force, phif[o:o + force.shape[0]])
        q += k


# --- the averaging sums (MODEL.md "Averaging", "Energy audit") --------------------------
# Each time loop reduces its per-step values as it goes, into one float64 row per cell:
# per mu value (MU_STRIDE entries from q * MU_STRIDE) the batch-means block sums of
# Crr_n, the running block (the tail once the loop ends), sum (Crr_n - c) and
# sum (Crr_n - c)^2 with c = Crr_{n_warm}, and the locked element-steps; the same for
# S_n / W (the audit's friction-free Crr_n, as row q = n_mu: summed exactly as Crr_n, so
# that at mu = 0, where the two series are the same numbers, their means are too); then
# the CELL_SUMS; then delta at the step before averaging begins and at the last step of
# each closed block (for crr_sem, MODEL.md). Every sum runs over n = n_warm..N_s-1 in step
# order from +0.0, in the same
# operations in every loop (and in _series_averages, for the loops that store per-step
# values only), so a cell's sums have the same bits alone, in a batch and from its
# stored series. The per-step outputs are written only when asked for.

MAX_BLOCKS = 31  # blocks of >= (N_s - n_warm) // 16 steps: at most 31 complete ones
MU_STRIDE = MAX_BLOCKS + 4
CELL_SUMS = ("delta", "load", "moment", "contact", "damped", "released")
N_CELL_SUMS = len(CELL_SUMS)


def averages_size(n_mu):
    """Length of one cell's row of averaging sums."""
    return delta_ends_at(n_mu) + MAX_BLOCKS + 1


@njit(nogil=True, inline="always")
def _delta_ends_at(n_mu):
    """Where a row's delta at the block ends begin: delta_(n_warm - 1), then block k's."""
    return (n_mu + 1) * MU_STRIDE + N_CELL_SUMS


delta_ends_at = _delta_ends_at.py_func  # the same offset for Python callers


@njit(nogil=True, inline="always")
def _average_mu(acc, shift, q, x, n_locked, n, n_warm):
    """Add Crr_n(mu_q) = x of an averaging step n (and its locked count) to the sums."""
    o = q * MU_STRIDE + MAX_BLOCKS
    if n == n_warm:
        shift[q] = x
    dev = x - shift[q]
    acc[o] += x
    acc[o + 1] += dev
    acc[o + 2] += dev * dev
    acc[o + 3] += n_locked


@njit(nogil=True, inline="always")
def _average_cell(acc, shift, n_mu, delta, total, moment, contact, damped, released, slope,
                  n, n_warm):
    """Add an averaging step's per-cell values (S_n / W, then CELL_SUMS) to the sums."""
    _average_mu(acc, shift, n_mu, slope, 0, n, n_warm)
    o = (n_mu + 1) * MU_STRIDE
    acc[o] += delta
    acc[o + 1] += total
    acc[o + 2] += moment
    acc[o + 3] += contact
    acc[o + 4] += damped
    acc[o + 5] += released


@njit(nogil=True, inline="always")
def _end_block(acc, n_mu, n, n_warm, block, n_blocks, delta):
    """After step n >= n_warm - 1 (its delta given): note delta_(n_warm - 1), or close
    block k if n is its last step (k < n_blocks) and note delta there."""
    done = n - n_warm + 1
    if done == 0:
        acc[_delta_ends_at(n_mu)] = delta
    elif done % block == 0 and done // block <= n_blocks:
        k = done // block - 1
        for q in range(n_mu + 1):
            o = q * MU_STRIDE
            acc[o + k] = acc[o + MAX_BLOCKS]
            acc[o + MAX_BLOCKS] = 0.0
        acc[_delta_ends_at(n_mu) + k + 1] = delta


@njit(nogil=True, cache=True)
def _series_averages(crr, locked, cell, n_warm, block, n_blocks, acc):
    """The averaging sums of stored per-step values, as the time loops form them.

    ``crr``, ``locked``: [mu, n]; ``cell``: [1 + len(CELL_SUMS), n], S_n / W first (zeros
    for sums not computed). For the loops that keep per-step values only (Maxwell arms,
    areal, the numpy reference).
    """
    n_mu = crr.shape[0]
    shift = np.zeros(n_mu + 1)
    acc[:] = 0.0
    _end_block(acc, n_mu, n_warm - 1, n_warm, block, n_blocks, cell[1, n_warm - 1])
    for n in range(n_warm, crr.shape[1]):
        for q in range(n_mu):
            _average_mu(acc, shift, q, crr[q, n], locked[q, n], n, n_warm)
        _average_cell(acc, shift, n_mu, cell[1, n], cell[2, n], cell[3, n], cell[4, n],
                      cell[5, n], cell[6, n], cell[0, n], n, n_warm)
        _end_block(acc, n_mu, n, n_warm, block, n_blocks, cell[1, n])


@njit(nogil=True, cache=True)
def _roll(z, h, h_slope, void, mu, dx, rolling, beta, area, load, half_slots, delta_start,
          n_steps, chunk, audit, n_warm, block, n_blocks, series, acc, crr_t, delta_t, load_t,
          moment_t, contact_t, locked_t, damped_t, released_t, stored_t, slope_t):
    """Step all tread elements over the profile (MODEL.md "Step 2"), one row per step.

    Parameters
    ----------
    z : float64[M]  road heights [m]
    h, h_slope : float64[N_p]  tire height h_k [m] and h'(xi_k) [1] per slot, the window
        padded to N_p, a multiple of 8 slots, with h = +inf (never in contact) and h' = 0
    void : float64[M]  0 on rubber road samples, +inf on groove (void) samples
    mu : float64[n_mu]  local friction coefficients
    dx : float  profile spacing [m]
    rolling : bool  True: state per road sample; False (``patch``): state per slot
    beta : float  C / (C + K dt) [1]
    area : float  A = l dx (K + C / dt) [N m-1]
    load : float  W [N]
    half_slots : int  k_a
    delta_start : float  warm start of the first load-balance solve [m]
    chunk : int  steps per block of the Eq. 2 factor table (kept small enough to stay in
        cache: a table over a whole long profile made ten mu values cost 2.6x one)
    n_steps : int  N_s
    audit : bool  compute the energy audit's sums (False leaves them 0 and unwritten)
    n_warm, block, n_blocks : int  the averaging range and its batch-means blocks
    series : bool  write the per-step outputs (else they are not touched: may be empty)
    acc : float64[averages_size(n_mu)]  out: the averaging sums (see _average_mu)
    crr_t, delta_t, load_t, moment_t, contact_t, locked_t : outputs per step n
        Crr_n(mu) (NaN where locked; [mu, n]), delta_n [m], sum F_k [N], crr_moment_n,
        in-contact / rubber slots, locked element count ([mu, n]).
    damped_t, released_t, stored_t, slope_t : energy audit per step n (MODEL.md "Energy
        audit"), each a sum over the window: sum (w - w_prev)^2 over rubber elements
        [m2]; sum w^2 of the states that leave the rubber (the element leaving the
        window in ``rolling``, states reset over a void) [m2]; sum w^2 after the step
        [m2]; sum F_k s_k / W, Crr_n without friction [1].
    """
    n_slots = 2 * half_slots + 1
    n_pad = h.shape[0]
    n_mu = mu.shape[0]
    target = load / area
    road, rubber_below, slope = _road_arrays(z, void, dx, n_pad)
    w = np.zeros(z.shape[0] + n_pad if rolling else n_pad)
    with_moment = False
    for i in range(n_slots):
        with_moment |= h_slope[i] != 0.0
    a = np.empty(n_pad)
    force = np.empty(n_pad)
    sums = np.empty(n_mu)
    # Eq. 2 factors of the road samples the next `chunk` steps meet, from sample `start`
    phi = np.empty((n_mu, chunk + n_pad - 1))
    phif, phi_stride = phi.reshape(-1), phi.shape[1]  # (a view: filled with phi)
    mu_passes = _mu_passes(n_mu)
    locked = np.empty((n_mu, chunk + n_pad), dtype=np.int64)
    # Crr_n and lock counts of the block, step-major, copied to the (mu, step) outputs
    # when the block ends: one write stream instead of two per mu value
    crr_block = np.empty((chunk, n_mu))
    locked_block = np.empty((chunk, n_mu), dtype=np.int64)
    acc[:] = 0.0
    shift = np.zeros(n_mu + 1)
    beta_v = _splat4(beta)
    area_v = _splat4(area)
    d = delta_start
    d_prev = d
    for n in range(n_steps):
        first = n + 1  # road sample under slot k = -k_a: c_n - k_a, with c_n = k_a + 1 + n
        last = first + n_slots
        o = n % chunk  # the window's first sample in the factor table
        if o == 0:
            _friction_factors(z, dx, mu, first, phi, locked)
        w_off = first if rolling else 0
        wn = w[w_off:w_off + n_pad]
        # Relaxation and offsets a_k = h_k - z_j + beta w_prev (+inf when void), and the
        # active set of the load function at the warm start, in one pass. The warm start
        # extrapolates the last two deltas: fewer Newton passes than the last delta alone.
        guess = d + (d - d_prev) if n > 1 else d
        d_prev = d
        count, total = _window_offsets(h, road[first:first + n_pad], wn, beta_v, guess, a)
        d, in_contact = _window_newton(a, target, guess, count, total)  # Eq. 3
        # Forces, states and Eq. 4 for the first mu in one pass (and the audit's sums).
        if audit:
            total, acc0, acc_s, damped, released, stored = _window_update(
                a, wn, phi[0, o:o + n_pad], slope[first:first + n_pad], d, area_v, beta_v,
                force)
            if rolling:  # the element on sample `first` leaves the window with its state
                released += wn[0] * wn[0]
            if series:
                damped_t[n] = damped
                released_t[n] = released
                stored_t[n] = stored
                slope_t[n] = acc_s / load
        else:
            total, acc0 = _window_force(a, wn, phi[0, o:o + n_pad], d, area_v, beta_v, force)
            acc_s, damped, released = 0.0, 0.0, 0.0
        moment = _window_dot(force, h_slope) if with_moment else 0.0
        contact = in_contact / (rubber_below[last] - rubber_below[first])
        if series:
            delta_t[n] = d
            load_t[n] = total
            moment_t[n] = moment / load
            contact_t[n] = contact
        # Eq. 2 and 4 for the other mu values: the forces do not depend on mu.
        sums[0] = acc0
        _window_tangential(force, phif, phi_stride, mu_passes, o, sums)
        for q in range(n_mu):
            n_locked = 0
            if locked[q, o + n_slots] != locked[q, o]:
                for i in range(n_slots):
                    if force[i] > 0.0 and locked[q, o + i + 1] != locked[q, o + i]:
                        n_locked += 1
            locked_block[o, q] = n_locked
            crr_block[o, q] = sums[q] / load if n_locked == 0 else math.nan
            if n >= n_warm:
                _average_mu(acc, shift, q, crr_block[o, q], n_locked, n, n_warm)
        if n >= n_warm:
            _average_cell(acc, shift, n_mu, d, total, moment / load, contact, damped,
                          released, acc_s / load, n, n_warm)
        if n >= n_warm - 1:
            _end_block(acc, n_mu, n, n_warm, block, n_blocks, d)
        if series and (o == chunk - 1 or n == n_steps - 1):
            start = n - o
            for q in range(n_mu):
                for i in range(o + 1):
                    crr_t[q, start + i] = crr_block[i, q]
                    locked_t[q, start + i] = locked_block[i, q]


# --- the generalised element: Maxwell arms (MODEL.md "Generalised tread rubber") ---------
# A separate time loop, so that the Kelvin-Voigt loop above keeps its code (and speed)
# exactly. The arms' stresses sigma_q are state like w: a flat array, arm q's row at
# q * stride, indexed by slot (``patch``) or by road sample (``rolling``) as w is. The
# window sums keep the documented order; the arm terms of an element add into its lane's
# accumulator in arm order.

@njit(nogil=True)
def _arm_free(wn, sig, at, stride, n_arms, c_w, neg_alpha, i):
    """w_free = ((C/dt + sum gamma) w_prev - sum alpha sigma_prev) / k_eff at slots i..i+3.

    ``c_w`` = (C/dt + sum gamma) / k_eff (a vector), ``neg_alpha[q]`` = -alpha_q / k_eff.
    """
    wf = c_w * _load4(wn, i)
    for q in range(n_arms):
        wf = _fma(_splat4(neg_alpha[q]), _load4(sig, at + q * stride + i), wf)
    return wf


@njit(nogil=True)
def _arms_offsets(h, zn, wn, sig, at, stride, n_arms, c_w, neg_alpha, d, a, wf):
    """a_k = h_k - z_j + w_free into ``a`` (w_free into ``wf``), and the warm start's sums."""
    dv = _splat4(d)
    zero = _splat4(0.0)
    c0, t0, c1, t1 = zero, zero, zero, zero
    for i in range(0, a.shape[0], CLASSES):
        f0 = _arm_free(wn, sig, at, stride, n_arms, c_w, neg_alpha, i)
        f1 = _arm_free(wn, sig, at, stride, n_arms, c_w, neg_alpha, i + 4)
        a0 = (_load4(h, i) - _load4(zn, i)) + f0
        a1 = (_load4(h, i + 4) - _load4(zn, i + 4)) + f1
        _store(wf, i, f0)
        _store(wf, i + 4, f1)
        _store(a, i, a0)
        _store(a, i + 4, a1)
        c0, t0 = _active_sums(a0, dv, c0, t0)
        c1, t1 = _active_sums(a1, dv, c1, t1)
    return _hsum(c0 + c1), _hsum(t0 + t1)


@njit(nogil=True)
def _arms_element(a, w_prev, wf, phi0, s, d, area, sig, at, stride, arm, sums):
    """:func:`_element_update` of the generalised element at slots i..i+3 (``at`` = row of i).

    w = w_free + max(0, g - w_free) on rubber (0 on a void); every arm's stress
    sigma = alpha sigma_prev + gamma (w - w_prev) stored in place (0 on a void). ``arm``
    = (n_arms, alpha, gamma, phi1, k phi2, 1 / (2 K_i)); ``sums`` are those of
    :func:`_element_update` plus the arms' dissipation and stored energy per unit area:
    on rubber dw (phi1 sigma_prev + K_i phi2 dw) (the arm's work over the step, w linear
    in time) minus the change of its spring's energy; over a void the released spring
    energy sigma_prev^2 / (2 K_i).
    """
    n_arms, alpha, gamma, phi1, kphi2, half_inv_k = arm
    zero = _fill(a, 0.0)
    inf = _fill(a, math.inf)
    g = d - a
    u = _where_gt(g, zero, g, zero)
    f = area * u
    w_new = _where_lt(a, inf, wf + u, zero)
    dw = w_new - w_prev
    total, crr0, slope, damped, released, stored, arms, arms_stored = sums
    for q in range(n_arms):
        o = at + q * stride
        sp = _load4(sig, o)
        sn = _where_lt(a, inf, _fma(_splat4(alpha[q]), sp, _splat4(gamma[q]) * dw), zero)
        _store(sig, o, sn)
        hk = _splat4(half_inv_k[q])
        work = dw * _fma(_splat4(phi1[q]), sp, _splat4(kphi2[q]) * dw)
        spring = (sn * sn - sp * sp) * hk
        arms = _where_lt(a, inf, arms + (work - spring), _fma(sp * sp, hk, arms))
        arms_stored = _fma(sn * sn, hk, arms_stored)
    return f, w_new, (
        total + f,
        _fma(f, phi0, crr0),
        _fma(f, s, slope),
        _where_lt(a, inf, _fma(dw, dw, damped), damped),
        _where_lt(a, inf, released, _fma(w_prev, w_prev, released)),
        _fma(w_new, w_new, stored),
        arms,
        arms_stored,
    )


@njit(nogil=True)
def _arms_update(a, wn, wf, phi0, sn, d, area, sig, at, stride, arm, force):
    """:func:`_window_update` of the generalised element; eight sums."""
    dv = _splat4(d)
    zero = _splat4(0.0)
    s0 = (zero, zero, zero, zero, zero, zero, zero, zero)
    s1 = s0
    for i in range(0, a.shape[0], CLASSES):
        f, w_new, s0 = _arms_element(_load4(a, i), _load4(wn, i), _load4(wf, i),
                                     _load4(phi0, i), _load4(sn, i), dv, area, sig, at + i,
                                     stride, arm, s0)
        _store(force, i, f)
        _store(wn, i, w_new)
        j = i + 4
        f, w_new, s1 = _arms_element(_load4(a, j), _load4(wn, j), _load4(wf, j),
                                     _load4(phi0, j), _load4(sn, j), dv, area, sig, at + j,
                                     stride, arm, s1)
        _store(force, j, f)
        _store(wn, j, w_new)
    return (_hsum(s0[0] + s1[0]), _hsum(s0[1] + s1[1]), _hsum(s0[2] + s1[2]),
            _hsum(s0[3] + s1[3]), _hsum(s0[4] + s1[4]), _hsum(s0[5] + s1[5]),
            _hsum(s0[6] + s1[6]), _hsum(s0[7] + s1[7]))


@njit(nogil=True, cache=True)
def _roll_arms(z, h, h_slope, void, mu, dx, rolling, c_w, area, load, half_slots,
               delta_start, chunk, alpha, gamma, k_eff, phi1, kphi2, half_inv_k, crr_t,
               delta_t, load_t, moment_t, contact_t, locked_t, damped_t, released_t,
               stored_t, slope_t, arms_t, arms_stored_t):
    """:func:`_roll` for the generalised element: Kelvin-Voigt pair plus Maxwell arms.

    Differs from :func:`_roll` in the element only (MODEL.md "Generalised tread rubber"):
    ``c_w`` = (C/dt + sum gamma) / k_eff replaces beta, ``area`` = l dx k_eff, and per arm
    ``alpha``, ``gamma`` [N m-3] (float64[m], from ``reference.prony_step``), with
    ``phi1``, ``kphi2`` = K_i phi2, ``half_inv_k`` = 1 / (2 K_i) for the energy audit.
    Extra outputs per step: ``arms_t``, the arms' dissipation (dashpot work, and spring
    energy released by voids and by the element leaving the window in ``rolling``)
    [J m-2], and ``arms_stored_t``, their spring energy after the step [J m-2].
    """
    n_slots = 2 * half_slots + 1
    n_pad = h.shape[0]
    n_mu = crr_t.shape[0]
    n_steps = crr_t.shape[1]
    n_arms = alpha.shape[0]
    target = load / area
    road, rubber_below, slope = _road_arrays(z, void, dx, n_pad)
    stride = z.shape[0] + n_pad if rolling else n_pad
    w = np.zeros(stride)
    sig = np.zeros(n_arms * stride)
    neg_alpha = np.empty(n_arms)
    for q in range(n_arms):
        neg_alpha[q] = -alpha[q] / k_eff
    arm = (n_arms, alpha, gamma, phi1, kphi2, half_inv_k)
    with_moment = False
    for i in range(n_slots):
        with_moment |= h_slope[i] != 0.0
    a = np.empty(n_pad)
    wf = np.empty(n_pad)
    force = np.empty(n_pad)
    sums = np.empty(n_mu)
    phi = np.empty((n_mu, chunk + n_pad - 1))
    phif, phi_stride = phi.reshape(-1), phi.shape[1]  # (a view: filled with phi)
    mu_passes = _mu_passes(n_mu)
    locked = np.empty((n_mu, chunk + n_pad), dtype=np.int64)
    c_w_v = _splat4(c_w)
    area_v = _splat4(area)
    d = delta_start
    d_prev = d
    for n in range(n_steps):
        first = n + 1
        last = first + n_slots
        o = n % chunk
        if o == 0:
            _friction_factors(z, dx, mu, first, phi, locked)
        w_off = first if rolling else 0
        wn = w[w_off:w_off + n_pad]
        guess = d + (d - d_prev) if n > 1 else d
        d_prev = d
        count, total = _arms_offsets(h, road[first:first + n_pad], wn, sig, w_off, stride,
                                     n_arms, c_w_v, neg_alpha, guess, a, wf)
        d, in_contact = _window_newton(a, target, guess, count, total)  # Eq. 3
        total, acc, acc_s, damped, released, stored, arm_loss, arm_stored = _arms_update(
            a, wn, wf, phi[0, o:o + n_pad], slope[first:first + n_pad], d, area_v, sig,
            w_off, stride, arm, force)
        if rolling:  # the element on sample `first` leaves the window with its states
            released += wn[0] * wn[0]
            for q in range(n_arms):
                s_out = sig[q * stride + first]
                arm_loss += s_out * s_out * half_inv_k[q]
        moment = _window_dot(force, h_slope) if with_moment else 0.0
        delta_t[n] = d
        load_t[n] = total
        damped_t[n] = damped
        released_t[n] = released
        stored_t[n] = stored
        slope_t[n] = acc_s / load
        moment_t[n] = moment / load
        contact_t[n] = in_contact / (rubber_below[last] - rubber_below[first])
        arms_t[n] = arm_loss
        arms_stored_t[n] = arm_stored
        sums[0] = acc
        _window_tangential(force, phif, phi_stride, mu_passes, o, sums)
        for q in range(n_mu):
            n_locked = 0
            if locked[q, o + n_slots] != locked[q, o]:
                for i in range(n_slots):
                    if force[i] > 0.0 and locked[q, o + i + 1] != locked[q, o + i]:
                        n_locked += 1
            locked_t[q, n] = n_locked
            crr_t[q, n] = sums[q] / load if n_locked == 0 else math.nan


# --- generic versions for windows of any length (rrm_fast.areal uses them) ---------------
# These let LLVM reassociate their sums (FAST): fast, but the summation order is the
# compiler's, so they are not used by _roll / _roll_batch, whose bits must agree.

FAST = {"reassoc", "contract", "nsz"}


@njit(nogil=True, cache=True, fastmath=FAST)
def _active(a, d):
    """Count and sum of the offsets a_i < d: the active set of the load function at d."""
    count = 0
    total = 0.0
    for i in range(a.shape[0]):
        # written as a bool count and a select so that LLVM vectorises it (an `if`
        # around both updates stays scalar: 1.0 against 0.12 ns per slot here)
        active = a[i] < d
        count += active
        total += a[i] if active else 0.0
    return count, total


@njit(nogil=True, cache=True, fastmath=FAST)
def _newton(a, target, d, count, total):
    """:func:`_window_newton` for any length of ``a`` (integer count); returns the root."""
    if count == 0:
        # Every finite element active: that line lies below f, so its root is right of f's.
        for i in range(a.shape[0]):
            if a[i] < math.inf:
                count += 1
                total += a[i]
    for _ in range(a.shape[0] + 2):
        d = (target + total) / count
        new_count, new_total = _active(a, d)
        if new_count == count:
            break
        count = new_count
        total = new_total
    return d


@njit(nogil=True, cache=True, fastmath=FAST)
def _tangential_sums(force, phi, first, sums):
    """sums[q] = sum_i F_i phi[q, first + i] for q >= 1, for any length of ``force``."""
    n = force.shape[0]
    n_mu = phi.shape[0]
    q = 1
    while q + 4 <= n_mu:
        p0 = phi[q, first:first + n]
        p1 = phi[q + 1, first:first + n]
        p2 = phi[q + 2, first:first + n]
        p3 = phi[q + 3, first:first + n]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for i in range(n):
            f = force[i]
            s0 += f * p0[i]
            s1 += f * p1[i]
            s2 += f * p2[i]
            s3 += f * p3[i]
        sums[q] = s0
        sums[q + 1] = s1
        sums[q + 2] = s2
        sums[q + 3] = s3
        q += 4
    while q < n_mu:
        p0 = phi[q, first:first + n]
        s0 = 0.0
        for i in range(n):
            s0 += force[i] * p0[i]
        sums[q] = s0
        q += 1


# --- the batched loop: B cells of one profile in the lanes -------------------------------
# Each sum runs class by class (slots i = r, r + 8, ...) with one accumulator per cell,
# and the eight partials meet in the tree of the one-cell loop. The per-cell arrays are
# stored class-major so that a class is one contiguous run of rows of B lanes: slot i
# (a_k, F_k, and w in `patch`) at row (i mod 8) * N_c + i // 8, with N_c = N_p / 8; road
# sample j (w in `rolling`) at row (j mod 8) * M_c + j // 8. The window's class r then
# starts at sample j = first + r, and its rows are consecutive in either layout.

@njit(nogil=True, inline="always")
def _put(out, at, stride, v):
    """out[at + c * stride] = lane c of v: per-cell rows of the outputs."""
    for c in range(BATCH):
        out[at + c * stride] = _lane(v, c)


@njit(nogil=True, inline="always")
def _tree(part, k):
    """((p0 + p4) + (p1 + p5)) + ((p2 + p6) + (p3 + p7)) of the partials of sum k."""
    b = BATCH
    o = k * CLASSES * b
    p0 = _loadb(part, o)
    p1 = _loadb(part, o + b)
    p2 = _loadb(part, o + 2 * b)
    p3 = _loadb(part, o + 3 * b)
    p4 = _loadb(part, o + 4 * b)
    p5 = _loadb(part, o + 5 * b)
    p6 = _loadb(part, o + 6 * b)
    p7 = _loadb(part, o + 7 * b)
    return ((p0 + p4) + (p1 + p5)) + ((p2 + p6) + (p3 + p7))


@njit(nogil=True, inline="always")
def _state_row(rolling, first, r, n_rows, sample_rows):
    """Row of the state of class r's first slot: per slot (``patch``) or per sample."""
    if rolling:
        j = first + r
        return (j % CLASSES) * sample_rows + j // CLASSES
    return r * n_rows


@njit(nogil=True, inline="always")
def _offsets_row(h, road, first, w, w_at, beta, d, a, a_at, i, count, total):
    """One row of the offsets pass (slot i, every cell): a_k stored, active sums updated."""
    ai = _offset(_splatb(_at(h, i)), _splatb(_at(road, first + i)), _loadb(w, w_at), beta)
    _store(a, a_at, ai)
    return _active_sums(ai, d, count, total)


@njit(nogil=True, inline="always")
def _store_counts(part, r, c0, c1, c2, c3, t0, t1, t2, t3):
    """Partials of classes r..r+3: counts as sum 0 of ``part``, totals as sum 1."""
    b = BATCH
    _store(part, r * b, c0)
    _store(part, (r + 1) * b, c1)
    _store(part, (r + 2) * b, c2)
    _store(part, (r + 3) * b, c3)
    _store(part, (CLASSES + r) * b, t0)
    _store(part, (CLASSES + r + 1) * b, t1)
    _store(part, (CLASSES + r + 2) * b, t2)
    _store(part, (CLASSES + r + 3) * b, t3)


@njit(nogil=True, inline="always")
def _batch_offsets(h, road, first, w, rolling, sample_rows, beta, d, a, part):
    """a_k per cell into ``a``, and per cell the count and sum of a_k < d.

    Four classes per loop: with one accumulator chain per class, every row would wait
    on the adder's latency (4 cycles).
    """
    b = BATCH
    n_rows = h.shape[0] // CLASSES
    step = n_rows * b
    zero = _splatb(0.0)
    for r in range(0, CLASSES, 4):
        c0, t0, c1, t1, c2, t2, c3, t3 = zero, zero, zero, zero, zero, zero, zero, zero
        w0 = _state_row(rolling, first, r, n_rows, sample_rows) * b
        w1 = _state_row(rolling, first, r + 1, n_rows, sample_rows) * b
        w2 = _state_row(rolling, first, r + 2, n_rows, sample_rows) * b
        w3 = _state_row(rolling, first, r + 3, n_rows, sample_rows) * b
        at = r * step
        for m in range(n_rows):
            i = r + CLASSES * m
            o = m * b
            c0, t0 = _offsets_row(h, road, first, w, w0 + o, beta, d, a, at + o, i, c0, t0)
            c1, t1 = _offsets_row(h, road, first, w, w1 + o, beta, d, a, at + step + o,
                                  i + 1, c1, t1)
            c2, t2 = _offsets_row(h, road, first, w, w2 + o, beta, d, a, at + 2 * step + o,
                                  i + 2, c2, t2)
            c3, t3 = _offsets_row(h, road, first, w, w3 + o, beta, d, a, at + 3 * step + o,
                                  i + 3, c3, t3)
        _store_counts(part, r, c0, c1, c2, c3, t0, t1, t2, t3)
    return _tree(part, 0), _tree(part, 1)


@njit(nogil=True, inline="always")
def _batch_active(a, d, part, finite):
    """Per cell the count and sum of a_k < d (a_k < inf if ``finite``); four classes a loop."""
    b = BATCH
    n_rows = a.shape[0] // (b * CLASSES)
    zero = _splatb(0.0)
    if finite:
        d = _splatb(math.inf)
    for r in range(0, CLASSES, 4):
        c0, t0, c1, t1, c2, t2, c3, t3 = zero, zero, zero, zero, zero, zero, zero, zero
        at = r * n_rows * b
        step = n_rows * b
        for m in range(n_rows):
            o = at + m * b
            c0, t0 = _active_sums(_loadb(a, o), d, c0, t0)
            c1, t1 = _active_sums(_loadb(a, o + step), d, c1, t1)
            c2, t2 = _active_sums(_loadb(a, o + 2 * step), d, c2, t2)
            c3, t3 = _active_sums(_loadb(a, o + 3 * step), d, c3, t3)
        _store_counts(part, r, c0, c1, c2, c3, t0, t1, t2, t3)
    return _tree(part, 0), _tree(part, 1)


@njit(nogil=True, inline="always")
def _batch_newton(a, target, d, count, total, part):
    """:func:`_window_newton` in every lane, iterated until every lane's active set is stable.

    A lane whose active set did not change keeps its delta; the others take the next
    Newton step, so each lane goes through exactly the iterates of the one-cell solve.
    Returns delta and the in-contact count per lane.
    """
    zero = _splatb(0.0)
    if _any_eq(count, zero):
        finite_count, finite_total = _batch_active(a, d, part, True)
        total = _where_eq(count, zero, finite_total, total)
        count = _where_eq(count, zero, finite_count, count)
    moving = _splatb(1.0)
    for _ in range(a.shape[0] // BATCH + 2):
        d = _where_ne(moving, zero, (target + total) / count, d)
        new_count, new_total = _batch_active(a, d, part, False)
        moving = _where_ne(new_count, count, moving, zero)
        if not _any_ne(moving, zero):
            break
        total = _where_ne(moving, zero, new_total, total)
        count = _where_ne(moving, zero, new_count, count)
    return d, count


@njit(nogil=True, inline="always")
def _update_row(a, w, phi0, slope, first, d, area, beta, a_at, w_at, i, sums, voids, audit):
    """One row of the update pass (slot i, every cell): w stored, F over a, sums updated.

    Without ``audit`` only sums 0 and 1 (sum F, sum F phi(mu_0)) change. The forces
    overwrite the offsets (no longer needed this step) rather than filling a third array:
    with a third 17 kB array the pass no longer ran from the L1 cache and took 1.6x as long.
    """
    ai = _loadb(a, a_at)
    wi = _loadb(w, w_at)
    p0 = _splatb(_at(phi0, i))
    if audit:
        si = _splatb(_at(slope, first + i))
        if voids:
            f, w_new, sums = _element_update(ai, wi, p0, si, d, area, beta, sums)
        else:
            f, w_new, sums = _rubber_update(ai, wi, p0, si, d, area, beta, sums)
    else:
        if voids:
            f, w_new, t, c = _element_force(ai, wi, p0, d, area, beta, sums[0], sums[1])
        else:
            f, w_new, t, c = _rubber_force(ai, wi, p0, d, area, beta, sums[0], sums[1])
        sums = (t, c, sums[2], sums[3], sums[4], sums[5])
    _store(a, a_at, f)
    _store(w, w_at, w_new)
    return sums


@njit(nogil=True, inline="always")
def _update_rows(a, w, phi0, slope, first, d, area, beta, r, n_rows, w0, w1, voids, audit):
    """Classes r and r + 1 of the update pass: their two sets of six accumulators."""
    b = BATCH
    zero = _splatb(0.0)
    s0 = (zero, zero, zero, zero, zero, zero)
    s1 = s0
    a0 = r * n_rows * b
    a1 = a0 + n_rows * b
    for m in range(n_rows):
        i = r + CLASSES * m
        s0 = _update_row(a, w, phi0, slope, first, d, area, beta, a0 + m * b, w0 + m * b, i,
                         s0, voids, audit)
        s1 = _update_row(a, w, phi0, slope, first, d, area, beta, a1 + m * b, w1 + m * b,
                         i + 1, s1, voids, audit)
    return s0, s1


@njit(nogil=True, inline="always")
def _update_class(a, w, phi0, slope, first, d, area, beta, r, n_rows, w0, voids, audit):
    """Class r of the update pass alone: its six accumulators."""
    b = BATCH
    zero = _splatb(0.0)
    s0 = (zero, zero, zero, zero, zero, zero)
    a0 = r * n_rows * b
    for m in range(n_rows):
        s0 = _update_row(a, w, phi0, slope, first, d, area, beta, a0 + m * b, w0 + m * b,
                         r + CLASSES * m, s0, voids, audit)
    return s0


@njit(nogil=True, inline="always")
def _batch_update(a, w, rolling, sample_rows, phi0, slope, first, d, area, beta, part, voids,
                  audit):
    """New states of every cell (in place), the forces over ``a``, and the step's sums.

    Two classes per loop (12 accumulators: as many as 32 vector registers hold; 4 without
    the audit), or with the audit one class per loop where a vector of BATCH lanes takes
    two registers of 16 (``WIDE_VECTORS`` False: AVX2; twelve accumulators there spilled
    and made the audit cost 1.6x). A class's sum runs over its slots in the same order
    either way. Each combination of ``voids`` and ``audit`` is its own loop, so that
    neither is tested per element.
    """
    b = BATCH
    n_rows = a.shape[0] // (b * CLASSES)
    if audit and not WIDE_VECTORS:
        for r in range(CLASSES):
            w0 = _state_row(rolling, first, r, n_rows, sample_rows) * b
            if voids:
                s0 = _update_class(a, w, phi0, slope, first, d, area, beta, r, n_rows, w0,
                                   True, True)
            else:
                s0 = _update_class(a, w, phi0, slope, first, d, area, beta, r, n_rows, w0,
                                   False, True)
            for k in range(6):
                _store(part, (k * CLASSES + r) * b, s0[k])
        return (_tree(part, 0), _tree(part, 1), _tree(part, 2), _tree(part, 3),
                _tree(part, 4), _tree(part, 5))
    for r in range(0, CLASSES, 2):
        w0 = _state_row(rolling, first, r, n_rows, sample_rows) * b
        w1 = _state_row(rolling, first, r + 1, n_rows, sample_rows) * b
        if audit:
            if voids:
                s0, s1 = _update_rows(a, w, phi0, slope, first, d, area, beta, r, n_rows,
                                      w0, w1, True, True)
            else:
                s0, s1 = _update_rows(a, w, phi0, slope, first, d, area, beta, r, n_rows,
                                      w0, w1, False, True)
        elif voids:
            s0, s1 = _update_rows(a, w, phi0, slope, first, d, area, beta, r, n_rows,
                                  w0, w1, True, False)
        else:
            s0, s1 = _update_rows(a, w, phi0, slope, first, d, area, beta, r, n_rows,
                                  w0, w1, False, False)
        for k in range(6):
            _store(part, (k * CLASSES + r) * b, s0[k])
            _store(part, (k * CLASSES + r + 1) * b, s1[k])
    return (_tree(part, 0), _tree(part, 1), _tree(part, 2), _tree(part, 3), _tree(part, 4),
            _tree(part, 5))


@njit(nogil=True, inline="always")
def _batch_dot(force, y, part):
    """Per cell sum_i F_i y[i] in the documented order, all eight classes in one loop."""
    b = BATCH
    n_rows = force.shape[0] // (b * CLASSES)
    step = n_rows * b
    zero = _splatb(0.0)
    s0, s1, s2, s3, s4, s5, s6, s7 = zero, zero, zero, zero, zero, zero, zero, zero
    for m in range(n_rows):
        i = CLASSES * m
        o = m * b
        s0 = _fma(_loadb(force, o), _splatb(_at(y, i)), s0)
        s1 = _fma(_loadb(force, o + step), _splatb(_at(y, i + 1)), s1)
        s2 = _fma(_loadb(force, o + 2 * step), _splatb(_at(y, i + 2)), s2)
        s3 = _fma(_loadb(force, o + 3 * step), _splatb(_at(y, i + 3)), s3)
        s4 = _fma(_loadb(force, o + 4 * step), _splatb(_at(y, i + 4)), s4)
        s5 = _fma(_loadb(force, o + 5 * step), _splatb(_at(y, i + 5)), s5)
        s6 = _fma(_loadb(force, o + 6 * step), _splatb(_at(y, i + 6)), s6)
        s7 = _fma(_loadb(force, o + 7 * step), _splatb(_at(y, i + 7)), s7)
    return ((s0 + s4) + (s1 + s5)) + ((s2 + s6) + (s3 + s7))


def _class_pass_of(five):
    """The pass over class r for mu q..q+3, and q+4 if ``five``: ten accumulator chains
    fill the 16 AVX2 registers. Row m's factors are the n_mu - 1 consecutive values at
    ``at_phi`` + m (n_mu - 1) of ``phid`` (:func:`_deinterleave`): one stream per class that
    both of its passes read, the second from L1. ``five`` is a constant of the compiled
    function."""

    @njit(nogil=True, inline="always")
    def class_pass(force, phid, n_q, q, at_phi, at, n_rows, r, part):
        b = BATCH
        zero = _splatb(0.0)
        s0, s1, s2, s3, s4 = zero, zero, zero, zero, zero
        o = at_phi + q - 1
        for m in range(n_rows):
            f = _loadb(force, at + m * b)
            p = o + m * n_q
            s0 = _fma(f, _splatb(_at(phid, p)), s0)
            s1 = _fma(f, _splatb(_at(phid, p + 1)), s1)
            s2 = _fma(f, _splatb(_at(phid, p + 2)), s2)
            s3 = _fma(f, _splatb(_at(phid, p + 3)), s3)
            if five:
                s4 = _fma(f, _splatb(_at(phid, p + 4)), s4)
        _store(part, (q * CLASSES + r) * b, s0)
        _store(part, ((q + 1) * CLASSES + r) * b, s1)
        _store(part, ((q + 2) * CLASSES + r) * b, s2)
        _store(part, ((q + 3) * CLASSES + r) * b, s3)
        if five:
            _store(part, ((q + 4) * CLASSES + r) * b, s4)

    return class_pass


_class_pass4, _class_pass5 = _class_pass_of(False), _class_pass_of(True)


@njit(nogil=True)
def _deinterleave(phi, phid):
    """phid[(k cols + j) (n_mu - 1) + q - 1] = phi[q, 8 j + k] for q >= 1 (cols =
    ``phid.size`` // (8 (n_mu - 1))): per class, the factors of a road sample side by side.

    At step offset o, class r's slots i = r + 8 m sit on table columns o + r + 8 m, that
    is on class k = (o + r) % 8, sample j = (o + r) // 8 + m: one contiguous run of
    n_rows (n_mu - 1) values per class. With each mu's factors in a run of their own
    (phid[q, k, j]) the passes read five or four streams per class, and a ten-mu batch on
    the WS cone took 1.5-3 % longer.
    """
    n_q = phi.shape[0] - 1
    if n_q == 0 or phid.shape[0] == 0:
        return
    cols = phid.shape[0] // (CLASSES * n_q)
    for i in range(phi.shape[1]):
        at = ((i % CLASSES) * cols + i // CLASSES) * n_q - 1
        for q in range(1, n_q + 1):
            phid[at + q] = phi[q, i]


@njit(nogil=True)
def _batch_tangential(force, phi, phid, cols, o, part, out):
    """out[q * B:(q + 1) * B] = per cell sum_i F_i phi[q, o + i] for q >= 1.

    The forces [slots x cells] against the factors [slots x mu]. With 32 vector registers
    (``WIDE_VECTORS``): four mu values and two classes a pass (eight accumulator chains).
    On AVX2, where eight lanes take two registers: class by class, its forces read once
    from L1 for all mu, in passes of five and four mu (``phid``, :func:`_deinterleave`),
    the one to three mu left over as whole-window dots.
    ``part`` holds max(6, n_mu) x 8 partial sums.
    """
    b = BATCH
    n_pad = force.shape[0] // b
    n_rows = n_pad // CLASSES
    step = n_rows * b
    n_mu = phi.shape[0]
    zero = _splatb(0.0)
    if not WIDE_VECTORS:
        rem = n_mu - 1
        n5, tail = rem // 5, rem % 5
        n4 = 1 if tail == 4 else 0
        tail -= 4 * n4
        n_q = n_mu - 1
        for r in range(CLASSES):
            at_phi = ((o + r) % CLASSES * cols + (o + r) // CLASSES) * n_q
            q = 1
            for _ in range(n5):
                _class_pass5(force, phid, n_q, q, at_phi, r * step, n_rows, r, part)
                q += 5
            if n4:
                _class_pass4(force, phid, n_q, q, at_phi, r * step, n_rows, r, part)
        for q in range(1, n_mu - tail):
            _store(out, q * b, _tree(part, q))
        for q in range(n_mu - tail, n_mu):
            _store(out, q * b, _batch_dot(force, phi[q, o:o + n_pad], part))
        return
    q = 1
    while q + 4 <= n_mu:
        p0 = phi[q, o:o + n_pad]
        p1 = phi[q + 1, o:o + n_pad]
        p2 = phi[q + 2, o:o + n_pad]
        p3 = phi[q + 3, o:o + n_pad]
        for r in range(0, CLASSES, 2):
            s0, s1, s2, s3 = zero, zero, zero, zero
            t0, t1, t2, t3 = zero, zero, zero, zero
            at = r * step
            for m in range(n_rows):
                i = r + CLASSES * m
                f = _loadb(force, at + m * b)
                g = _loadb(force, at + step + m * b)
                s0 = _fma(f, _splatb(_at(p0, i)), s0)
                t0 = _fma(g, _splatb(_at(p0, i + 1)), t0)
                s1 = _fma(f, _splatb(_at(p1, i)), s1)
                t1 = _fma(g, _splatb(_at(p1, i + 1)), t1)
                s2 = _fma(f, _splatb(_at(p2, i)), s2)
                t2 = _fma(g, _splatb(_at(p2, i + 1)), t2)
                s3 = _fma(f, _splatb(_at(p3, i)), s3)
                t3 = _fma(g, _splatb(_at(p3, i + 1)), t3)
            _store(part, r * b, s0)
            _store(part, (r + 1) * b, t0)
            _store(part, (CLASSES + r) * b, s1)
            _store(part, (CLASSES + r + 1) * b, t1)
            _store(part, (2 * CLASSES + r) * b, s2)
            _store(part, (2 * CLASSES + r + 1) * b, t2)
            _store(part, (3 * CLASSES + r) * b, s3)
            _store(part, (3 * CLASSES + r + 1) * b, t3)
        for k in range(4):
            _store(out, (q + k) * b, _tree(part, k))
        q += 4
    while q < n_mu:
        _store(out, q * b, _batch_dot(force, phi[q, o:o + n_pad], part))
        q += 1


@njit(nogil=True, inline="always")
def _add_lanes(red, k, n_v, n0_v, x, all_on):
    """Vector k of ``red`` plus x in the lanes whose averaging has begun (n >= n_warm);
    ``all_on``: in every lane (n > every lane's n_warm), without the lane mask."""
    o = k * BATCH
    if all_on:
        _store(red, o, _loadb(red, o) + x)
    else:
        _store(red, o, _where_lt(n_v, n0_v, _loadb(red, o), _loadb(red, o) + x))


@njit(nogil=True, inline="always")
def _average_lanes(red, q, x, n_locked, n_v, n0_v, all_on, locked_here=True):
    """:func:`_average_mu` in every lane: lanes with n < n_warm keep their sums.

    Vectors 5 q .. 5 q + 4 of ``red``: the row's four sums of mu q in its order (running
    block, sum of Crr_n - c, of its square, locked), then the shift c. With ``all_on``
    (n > every lane's n_warm) the shift is set and every lane adds: the same values
    without the masks; ``locked_here`` False: no lane has a locked element, and the
    locked sum (a count, never -0) stays what adding zero would leave.
    """
    b = BATCH
    o = 5 * q * b
    if all_on:
        dev = x - _loadb(red, o + 4 * b)
    else:
        shift = _where_eq(n_v, n0_v, x, _loadb(red, o + 4 * b))
        _store(red, o + 4 * b, shift)
        dev = x - shift
    _add_lanes(red, 5 * q, n_v, n0_v, x, all_on)
    _add_lanes(red, 5 * q + 1, n_v, n0_v, dev, all_on)
    _add_lanes(red, 5 * q + 2, n_v, n0_v, dev * dev, all_on)
    if locked_here or not all_on:
        _add_lanes(red, 5 * q + 3, n_v, n0_v, n_locked, all_on)


@njit(nogil=True, inline="always")
def _average_lanes_cell(red, k, n_v, n0_v, all_on, delta, total, moment, contact, damped,
                        released):
    """The CELL_SUMS of :func:`_average_cell` in every lane (from vector ``k`` of ``red``)."""
    _add_lanes(red, k, n_v, n0_v, delta, all_on)
    _add_lanes(red, k + 1, n_v, n0_v, total, all_on)
    _add_lanes(red, k + 2, n_v, n0_v, moment, all_on)
    _add_lanes(red, k + 3, n_v, n0_v, contact, all_on)
    _add_lanes(red, k + 4, n_v, n0_v, damped, all_on)
    _add_lanes(red, k + 5, n_v, n0_v, released, all_on)


@njit(nogil=True, cache=True)
def _roll_batch(z, h, h_slope, void, mu, dx, rolling, beta, area, load, half_slots,
                delta_start, n_steps, chunk, audit, n_warm, block, n_blocks, series, acc_out,
                crr_t, delta_t, load_t, moment_t, contact_t, locked_t, damped_t, released_t,
                stored_t, slope_t):
    """:func:`_roll` for B = ``BATCH`` cells of one profile, window, tread and mu list.

    ``beta``, ``area``, ``load``, ``delta_start`` are float64[B], one value per cell (their
    speeds, K, C, loads may differ), and so are ``n_warm``, ``block``, ``n_blocks`` (whole
    numbers). ``acc_out`` is [cell, averages_size(n_mu)]. The per-step outputs (only with
    ``series``) are flat, one contiguous block per cell: ``crr_t`` and ``locked_t`` [cell,
    mu, n] (``locked_t`` zeroed by the caller), the others [cell, n]. Every lane gives the
    bits :func:`_roll` gives for that cell alone.
    """
    b = BATCH
    n_slots = 2 * half_slots + 1
    n_pad = h.shape[0]
    n_rows = n_pad // CLASSES
    n_mu = mu.shape[0]
    per_cell = n_mu * n_steps  # stride between cells of crr_t and locked_t
    road, rubber_below, slope = _road_arrays(z, void, dx, n_pad)
    voids = rubber_below[z.shape[0]] < z.shape[0]
    sample_rows = -(-(z.shape[0] + n_pad) // CLASSES)
    w = _aligned_zeros((CLASSES * sample_rows if rolling else n_pad) * b)
    with_moment = False
    for i in range(n_slots):
        with_moment |= h_slope[i] != 0.0
    a = _aligned_zeros(n_pad * b)
    part = _aligned_zeros(max(6, n_mu) * CLASSES * b)  # partial sums, [sum, class, cell]
    sums = _aligned_zeros(n_mu * b)
    phi = np.empty((n_mu, chunk + n_pad - 1))
    locked = np.empty((n_mu, chunk + n_pad), dtype=np.int64)
    # the factors of mu >= 1 per class and sample (_deinterleave), for the AVX2 passes only
    cols = -(-phi.shape[1] // CLASSES)
    phid = np.zeros(CLASSES * cols * (n_mu - 1) if not WIDE_VECTORS else 0)
    beta_v = _loadb(beta, 0)
    area_v = _loadb(area, 0)
    load_v = _loadb(load, 0)
    target = load_v / area_v
    d = _loadb(delta_start, 0)
    d_prev = d
    # the averaging sums as vectors over the cells: per mu (running block, the two
    # deviation sums, locked, c), then CELL_SUMS; closed blocks per [mu, block, cell]
    red = _aligned_zeros((5 * (n_mu + 1) + len(CELL_SUMS)) * b)
    blocks = np.zeros((n_mu + 1) * MAX_BLOCKS * b)
    delta_ends = np.zeros((MAX_BLOCKS + 1) * b)  # [end, cell], as in the row (_end_block)
    n0_v = _loadb(n_warm, 0)
    zero_v = _splatb(0.0)
    nan_v = _splatb(math.nan)
    ends = _aligned_zeros(b)  # the step that closes each cell's next block (inf: none)
    closed = np.zeros(b, dtype=np.int64)
    for c in range(b):
        ends[c] = n_warm[c] + block[c] - 1.0 if n_blocks[c] >= 1.0 else math.inf
    lk = _aligned_zeros(b)
    warm_last = n_warm[0]
    for c in range(b):
        warm_last = max(warm_last, n_warm[c])
    chunk_locks = True  # (set with each block of the factor table)
    for n in range(n_steps):
        first = n + 1
        last = first + n_slots
        o = n % chunk
        if o == 0:
            _friction_factors(z, dx, mu, first, phi, locked)
            _deinterleave(phi, phid)
            chunk_locks = False  # any locking sample in the table (its running counts)
            for q in range(n_mu):
                chunk_locks |= locked[q, locked.shape[1] - 1] != 0
        guess = d + (d - d_prev) if n > 1 else d  # as in _roll
        d_prev = d
        count, total = _batch_offsets(h, road, first, w, rolling, sample_rows, beta_v, guess,
                                      a, part)
        d, in_contact = _batch_newton(a, target, guess, count, total, part)
        total, acc, acc_s, damped, released, stored = _batch_update(
            a, w, rolling, sample_rows, phi[0, o:o + n_pad], slope, first, d, area_v,
            beta_v, part, voids, audit)
        if audit:
            if rolling:  # the element on sample `first` leaves the window with its state
                leaving = _loadb(w, ((first % CLASSES) * sample_rows + first // CLASSES) * b)
                released = released + leaving * leaving
            if series:
                _put(damped_t, n, n_steps, damped)
                _put(released_t, n, n_steps, released)
                _put(stored_t, n, n_steps, stored)
                _put(slope_t, n, n_steps, acc_s / load_v)
        if with_moment:
            moment = _batch_dot(a, h_slope, part)  # a holds F now
        else:
            moment = _splatb(0.0)
        contact = in_contact / _splatb(rubber_below[last] - rubber_below[first])
        if series:
            _put(delta_t, n, n_steps, d)
            _put(load_t, n, n_steps, total)
            _put(moment_t, n, n_steps, moment / load_v)
            _put(contact_t, n, n_steps, contact)
        _store(sums, 0, acc)
        _batch_tangential(a, phi, phid, cols, o, part, sums)
        n_v = _splatb(float(n))
        all_on = n > warm_last  # every lane averages, none begins now
        # Nearly every step: every lane averages, no element of the window can lock and no
        # per-step output is kept. Then a loop with nothing but the sums: the general one
        # below, with its lock count in the body, took ~5 % of a ten-mu batch (WS cone).
        plain = all_on and not series
        if plain and chunk_locks:
            for q in range(n_mu):
                if locked[q, o + n_slots] != locked[q, o]:
                    plain = False
                    break
        if plain:
            for q in range(n_mu):
                _average_lanes(red, q, _loadb(sums, q * b) / load_v, zero_v, n_v, n0_v, True,
                               False)
        for q in range(0 if plain else n_mu):
            x = _loadb(sums, q * b) / load_v
            n_locked = zero_v
            locked_here = locked[q, o + n_slots] != locked[q, o]
            if locked_here:
                for c in range(b):
                    lk[c] = 0.0
                for i in range(n_slots):
                    if locked[q, o + i + 1] != locked[q, o + i]:
                        fi = ((i % CLASSES) * n_rows + i // CLASSES) * b
                        for c in range(b):
                            if a[fi + c] > 0.0:  # F_k of slot i
                                lk[c] += 1.0
                n_locked = _loadb(lk, 0)
                x = _where_gt(n_locked, zero_v, nan_v, x)
                if series:
                    for c in range(b):
                        locked_t[q * n_steps + n + c * per_cell] = int(lk[c])
            if series:
                _put(crr_t, q * n_steps + n, per_cell, x)
            _average_lanes(red, q, x, n_locked, n_v, n0_v, all_on, locked_here)
        _average_lanes(red, n_mu, acc_s / load_v, zero_v, n_v, n0_v, all_on, False)  # S_n / W
        _average_lanes_cell(red, 5 * (n_mu + 1), n_v, n0_v, all_on, d, total,
                            moment / load_v, contact, damped, released)
        if _any_eq(_splatb(float(n + 1)), n0_v):  # the step before averaging begins
            for c in range(b):
                if n_warm[c] == n + 1:
                    delta_ends[c] = _lane(d, c)
        if _any_eq(n_v, _loadb(ends, 0)):
            for c in range(b):
                if ends[c] == n:
                    for q in range(n_mu + 1):
                        blocks[(q * MAX_BLOCKS + closed[c]) * b + c] = red[5 * q * b + c]
                        red[5 * q * b + c] = 0.0
                    closed[c] += 1
                    delta_ends[closed[c] * b + c] = _lane(d, c)
                    ends[c] = ends[c] + block[c] if closed[c] < n_blocks[c] else math.inf
    for c in range(b):
        row = acc_out[c]
        row[:] = 0.0
        for q in range(n_mu + 1):
            o = q * MU_STRIDE
            for k in range(MAX_BLOCKS):
                row[o + k] = blocks[(q * MAX_BLOCKS + k) * b + c]
            for k in range(4):  # running block (the tail), the deviation sums, locked
                row[o + MAX_BLOCKS + k] = red[(5 * q + k) * b + c]
        for k in range(len(CELL_SUMS)):
            row[(n_mu + 1) * MU_STRIDE + k] = red[(5 * (n_mu + 1) + k) * b + c]
        for k in range(MAX_BLOCKS + 1):
            row[_delta_ends_at(n_mu) + k] = delta_ends[k * b + c]


# ---------------------------------------------------------------------------------------
# Section 3: drivers
# ---------------------------------------------------------------------------------------


CHUNK = 1024  # steps per block of the Eq. 2 factor table


def padded_window(h, h_slope):
    """h and h' padded to a multiple of ``CLASSES`` slots with slots never in contact."""
    n_pad = -(-h.shape[0] // CLASSES) * CLASSES
    hp = np.full(n_pad, np.inf)
    hp[:h.shape[0]] = h
    sp = np.zeros(n_pad)
    sp[:h.shape[0]] = h_slope
    return hp, sp


AUDIT_KEYS = ("damped", "released", "stored", "slope")  # the energy audit's per-step sums


def _outputs(n_mu, n_steps, cells=None, audit=True, series=True):
    """The per-step output arrays; with ``cells``, one leading row per cell.

    Without ``audit`` the audit's arrays are empty, and without ``series`` all of them
    (the kernels leave them unwritten).
    """
    lead = () if cells is None else (cells,)
    n = n_steps if series else 0
    out = {k: np.empty(lead + ((n_mu, n) if k == "crr" else (n,)))
           for k in ("crr", "delta", "load", "moment", "contact")}
    for k in AUDIT_KEYS:
        out[k] = np.empty(lead + (n if audit else 0,))
    out["locked"] = np.zeros(lead + (n_mu, n), dtype=np.int64)
    return out


_ORDER = ("crr", "delta", "load", "moment", "contact", "locked", "damped", "released",
          "stored", "slope")


def _returned(out, audit, series, averages):
    """The dict a caller sees: ``averages``, and the per-step arrays that were computed."""
    got = {} if not series else out if audit else {
        k: v for k, v in out.items() if k not in AUDIT_KEYS}
    return dict(got, averages=averages)


def _averaging(averaging, n_steps):
    """(n_warm, block, n_blocks); None: every step, one block."""
    n_warm, block, n_blocks = (0, n_steps, 1) if averaging is None else averaging
    if not (0 <= n_warm < n_steps and block >= 1 and 0 <= n_blocks <= MAX_BLOCKS
            and n_blocks * block <= n_steps - n_warm):
        raise ValueError(f"averaging = {averaging!r}: not (n_warm, block, n_blocks) within "
                         f"{n_steps} steps and {MAX_BLOCKS} blocks.")
    return int(n_warm), int(block), int(n_blocks)


def run_kernel(z, h, h_slope, void, mu, dx, rolling, beta, area, load, delta_start, n_steps,
               chunk=CHUNK, audit=True, averaging=None, series=True):
    """Run the compiled time loop for ``n_steps`` steps.

    Returns a dict: ``averages``, the row of averaging sums over the steps n_warm..N_s-1
    of ``averaging`` = (n_warm, block, n_blocks) (see :func:`_average_mu`), and with
    ``series`` the per-step arrays ``crr`` (n_mu, N_s), ``delta``, ``load``, ``moment``,
    ``contact``, ``locked`` (n_mu, N_s): one contiguous row per mu; with ``audit`` also
    the audit sums ``damped``, ``released``, ``stored``, ``slope`` (N_s,).
    """
    z = np.ascontiguousarray(z, dtype=np.float64)
    mu = np.ascontiguousarray(mu, dtype=np.float64)
    n_warm, block, n_blocks = _averaging(averaging, n_steps)
    half_slots = (h.shape[0] - 1) // 2
    hp, sp = padded_window(np.asarray(h, dtype=np.float64), np.asarray(h_slope, dtype=np.float64))
    out = _outputs(mu.shape[0], n_steps, audit=audit, series=series)
    averages = np.empty(averages_size(mu.shape[0]))
    _roll(z, hp, sp, np.ascontiguousarray(void, dtype=np.float64), mu, float(dx),
          bool(rolling), float(beta), float(area), float(load), int(half_slots),
          float(delta_start), int(n_steps), int(chunk), bool(audit), n_warm, block, n_blocks,
          bool(series), averages, *(out[k] for k in _ORDER))
    return _returned(out, audit, series, averages)


def run_batch_kernel(z, h, h_slope, void, mu, dx, rolling, beta, area, load, delta_start,
                     n_steps, chunk=CHUNK, audit=True, averaging=None, series=True):
    """The batched time loop for up to ``BATCH`` cells; one :func:`run_kernel` dict per cell.

    ``beta``, ``area``, ``load``, ``delta_start`` and ``averaging`` (None or a tuple per
    cell) hold one value per cell; everything else is shared. Fewer than ``BATCH`` cells
    are padded with copies of the first, whose results are dropped. Each returned dict
    equals ``run_kernel`` on that cell, bit for bit.
    """
    z = np.ascontiguousarray(z, dtype=np.float64)
    mu = np.ascontiguousarray(mu, dtype=np.float64)
    per_cell = [np.atleast_1d(np.asarray(x, dtype=np.float64)) for x in (beta, area, load,
                                                                          delta_start)]
    n_cells = per_cell[0].shape[0]
    if averaging is None:
        averaging = [None] * n_cells
    if (not 1 <= n_cells <= BATCH or any(x.shape != (n_cells,) for x in per_cell)
            or len(averaging) != n_cells):
        raise ValueError(f"run_batch_kernel takes 1..{BATCH} cells, one value each of beta, "
                         f"area, load, delta_start and averaging; got shapes "
                         f"{[x.shape for x in per_cell]} and {len(averaging)} averaging.")
    ranges = np.array([_averaging(a, n_steps) for a in averaging], dtype=np.float64).T
    per_cell += list(ranges)
    lanes = [np.concatenate([x, np.full(BATCH - n_cells, x[0])]) for x in per_cell]
    half_slots = (h.shape[0] - 1) // 2
    hp, sp = padded_window(np.asarray(h, dtype=np.float64), np.asarray(h_slope, dtype=np.float64))
    n_mu = mu.shape[0]
    out = _outputs(n_mu, n_steps, BATCH, audit=audit, series=series)
    averages = np.empty((BATCH, averages_size(n_mu)))
    _roll_batch(z, hp, sp, np.ascontiguousarray(void, dtype=np.float64), mu, float(dx),
                bool(rolling), *lanes[:3], int(half_slots), lanes[3], int(n_steps), int(chunk),
                bool(audit), *lanes[4:], bool(series), averages,
                *(out[k].reshape(-1) for k in _ORDER))
    return [_returned({k: out[k][c] for k in _ORDER}, audit, series, averages[c])
            for c in range(n_cells)]


def series_averages(steps, averaging):
    """The ``averages`` row of stored per-step outputs (``steps`` as :func:`run_kernel`
    returns them with ``series``; the audit's sums 0 where absent)."""
    crr = np.ascontiguousarray(steps["crr"], dtype=np.float64)
    n_warm, block, n_blocks = _averaging(averaging, crr.shape[1])
    cell = np.zeros((1 + len(CELL_SUMS), crr.shape[1]))
    for k, name in enumerate(("slope",) + CELL_SUMS):
        series = steps.get(name)
        if series is not None and len(series):
            cell[k] = series
    averages = np.empty(averages_size(crr.shape[0]))
    _series_averages(crr, np.ascontiguousarray(steps["locked"], dtype=np.int64), cell, n_warm,
                     block, n_blocks, averages)
    return averages


def run_arms_kernel(z, h, h_slope, void, mu, dx, rolling, c_w, area, load, delta_start,
                    n_steps, alpha, gamma, k_eff, phi1, kphi2, half_inv_k, chunk=CHUNK):
    """:func:`run_kernel` for the generalised element (Maxwell arms; :func:`_roll_arms`).

    ``c_w`` = (C/dt + sum gamma) / k_eff takes beta's place, ``area`` = l dx k_eff; the
    per-arm arrays are float64[m]. The dict has the keys of :func:`run_kernel` plus
    ``arms`` and ``arms_stored`` (N_s,), per unit area [J m-2].
    """
    z = np.ascontiguousarray(z, dtype=np.float64)
    mu = np.ascontiguousarray(mu, dtype=np.float64)
    half_slots = (h.shape[0] - 1) // 2
    hp, sp = padded_window(np.asarray(h, dtype=np.float64), np.asarray(h_slope, dtype=np.float64))
    out = _outputs(mu.shape[0], n_steps)
    out["arms"] = np.empty(n_steps)
    out["arms_stored"] = np.empty(n_steps)
    per_arm = [np.ascontiguousarray(x, dtype=np.float64)
               for x in (alpha, gamma, phi1, kphi2, half_inv_k)]
    _roll_arms(z, hp, sp, np.ascontiguousarray(void, dtype=np.float64), mu, float(dx),
               bool(rolling), float(c_w), float(area), float(load), int(half_slots),
               float(delta_start), int(chunk), per_arm[0], per_arm[1], float(k_eff),
               *per_arm[2:], *(out[k] for k in _ORDER), out["arms"], out["arms_stored"])
    return out
