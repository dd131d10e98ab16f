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
