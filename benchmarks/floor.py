"""The floor loop: the least any RRM step must do, compiled like the kernel.

For each step: read the state, form the interference, write the state, accumulate.
``floor_fast`` lets LLVM reassociate (``rrm_fast.kernel.FAST``, so that its sum
vectorises: the best the compiler does alone); ``floor_strict`` is plain IEEE order. The
time loops write their vectors out instead (rrm_fast/kernel.py, Section 1).
"""

from numba import njit

from rrm_fast.kernel import FAST


def _floor(z, h, w, beta, n_steps):
    total = 0.0
    for n in range(n_steps):
        s = 0.0
        for k in range(h.shape[0]):
            t = h[k] - z[n + 1 + k] + beta * w[k]
            w[k] = t
            s += max(0.0, t)
        total += s  # returned, so the compiler cannot drop the loop
    return total


floor_fast = njit(nogil=True, cache=True, fastmath=FAST)(_floor)
# Not cached: numba keys its cache by function, and this is the same function as above.
floor_strict = njit(nogil=True)(_floor)


# --- the machine's peak fused multiply-add rate, at the kernels' two vector widths ------

from rrm_fast.kernel import _fma, _hsum, _splat4, _splatb  # noqa: E402 (the SIMD layer)


def _chains(splat):
    """A loop of twelve independent FMA chains on ``splat``'s vectors, no memory access."""

    @njit(nogil=True)
    def run(n, x):
        a, b, z = splat(x), splat(1.0000001), splat(0.0)
        s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = s8 = s9 = s10 = s11 = z
        for _ in range(n):
            s0, s1, s2, s3 = _fma(a, s0, b), _fma(a, s1, b), _fma(a, s2, b), _fma(a, s3, b)
            s4, s5, s6, s7 = _fma(a, s4, b), _fma(a, s5, b), _fma(a, s6, b), _fma(a, s7, b)
            s8, s9 = _fma(a, s8, b), _fma(a, s9, b)
            s10, s11 = _fma(a, s10, b), _fma(a, s11, b)
        return _hsum(((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))
                     + ((s8 + s9) + (s10 + s11)))

    return run


FMA_CHAINS = {8: _chains(_splatb), 4: _chains(_splat4)}


def fma_seconds(lanes, n=20_000_000, repeats=5):
    """Seconds per vector FMA instruction of ``lanes`` doubles at full throughput."""
    import time

    run = FMA_CHAINS[lanes]
    run(10, 0.5)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(n, 0.5)
        best = min(best, time.perf_counter() - t0)
    return best / (12 * n)
