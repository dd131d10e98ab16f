"""Step 2 of the RRM: the numba kernels (private; MODEL.md, "Step 2: rolling").

Section 1 holds the compiled pieces, each testable alone: the Eq. 2 factor table, the
exact load-balance solve of one step (Eq. 3), and the time loop that steps every tread
element through contact and relaxation and accumulates Eq. 4. Section 2 is the thin
Python driver that allocates the output arrays. Inputs are validated by
:mod:`rrm_fast.simulate` before anything here runs; the kernels trust them.

Kinematics, geometry and grooves are run-time arguments of one compiled time loop:
- ``rolling`` keeps the state w per road sample (an array of length M indexed by j),
  ``patch`` per window slot (length N_w indexed by i = k + k_a);
- the tire shape enters only through the arrays h_k and h'(xi_k);
- a void road sample has an infinite offset a_k (it never carries load) and resets w.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# ---------------------------------------------------------------------------------------
# Section 1: numba kernels
# ---------------------------------------------------------------------------------------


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
    for q in range(mu.shape[0]):
        locked[q, 0] = 0
        count = 0
        for i in range(phi.shape[1]):
            j = start + i
            if 0 < j < m - 1:
                s = (z[j + 1] - z[j - 1]) / (2.0 * dx)
                den = 1.0 - mu[q] * s
                if den > 0.0:
                    phi[q, i] = (s + mu[q]) / den
                else:
                    phi[q, i] = 0.0
                    count += 1
            else:
                phi[q, i] = 0.0
            locked[q, i + 1] = count


# Reassociation lets LLVM vectorise the sums over slots; it changes only rounding (the
# tests hold the kernel to the plain numpy version within 1e-9). No flag assumes finite
# values: void slots carry +inf.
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
    """Newton on f(d) = sum_i max(0, d - a_i) = target, given f's active set at d.

    f is convex, piecewise linear and increasing. One Newton step from any d with at least
    one active element lands at or right of the root; from there Newton decreases
    monotonically and stops when the active set {a_i < d} no longer changes, at which
    point d = (target + sum of active a_i) / (their count) exactly.
    """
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


@njit(nogil=True, cache=True)
def _solve_load(a, target, d):
    """Exact root of  sum_i max(0, d - a_i) = target  (Eq. 3 divided by A), from d.

    Void slots carry a_i = +inf. ``d`` is the warm start (the previous step's delta).
    """
    count, total = _active(a, d)
    return _newton(a, target, d, count, total)


@njit(nogil=True, cache=True, fastmath=FAST)
def _tangential_sums(force, phi, first, sums):
    """sums[q] = sum_i F_i phi[q, first + i] for q >= 1 (Eq. 2 summed as in Eq. 4).

    ``first`` is the column of the window's first road sample in the factor table.

    Four mu values share each pass over the forces (0.08 against 0.10 ns per slot and mu
    for one at a time); sums[0] is left to the caller, which fuses it with the update.
    """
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


@njit(nogil=True, cache=True, fastmath=FAST)
def _roll(z, h, h_slope, void, mu, dx, rolling, beta, area, load, half_slots, delta_start,
          chunk, crr_t, delta_t, load_t, moment_t, contact_t, locked_t, damped_t, released_t,
          stored_t, slope_t):
    """Step all tread elements over the profile (MODEL.md "Step 2"), one row per step.

    Parameters
    ----------
    z : float64[M]  road heights [m]
    h, h_slope : float64[N_w]  tire height h_k [m] and h'(xi_k) [1] per slot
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
    n_mu = crr_t.shape[0]
    n_steps = crr_t.shape[1]
    target = load / area
    w = np.zeros(z.shape[0] if rolling else n_slots)
    # The road as the rubber meets it: -inf on void samples, so a_k = +inf there.
    road = np.empty(z.shape[0])
    rubber_below = np.zeros(z.shape[0] + 1, dtype=np.int64)
    slope = np.zeros(z.shape[0])  # s_j of Eq. 2, for the friction-free part of Eq. 4
    for j in range(z.shape[0]):
        road[j] = z[j] - void[j]
        rubber_below[j + 1] = rubber_below[j] + (1 if void[j] == 0.0 else 0)
        if 0 < j < z.shape[0] - 1:
            slope[j] = (z[j + 1] - z[j - 1]) / (2.0 * dx)
    with_moment = False
    for i in range(n_slots):
        with_moment |= h_slope[i] != 0.0
    a = np.empty(n_slots)
    force = np.empty(n_slots)
    sums = np.empty(n_mu)
    # Eq. 2 factors of the road samples the next `chunk` steps meet, from sample `start`
    phi = np.empty((n_mu, chunk + n_slots - 1))
    locked = np.empty((n_mu, chunk + n_slots), dtype=np.int64)
    # Crr_n and lock counts of the block, step-major, copied to the (mu, step) outputs
    # when the block ends: one write stream instead of two per mu value
    crr_block = np.empty((chunk, n_mu))
    locked_block = np.empty((chunk, n_mu), dtype=np.int64)
    d = delta_start
    for n in range(n_steps):
        first = n + 1  # road sample under slot k = -k_a: c_n - k_a, with c_n = k_a + 1 + n
        last = first + n_slots
        o = n % chunk  # the window's first sample in the factor table
        if o == 0:
            _friction_factors(z, dx, mu, first, phi, locked)
        w_off = first if rolling else 0
        zn = road[first:last]
        wn = w[w_off:w_off + n_slots]
        # Relaxation and offsets a_k = h_k - z_j + beta w_prev (+inf when void), and the
        # active set of the load function at the warm start, in one pass.
        count = 0
        total = 0.0
        for i in range(n_slots):
            ai = h[i] - zn[i] + beta * wn[i]
            a[i] = ai
            active = ai < d
            count += active
            total += ai if active else 0.0
        d = _newton(a, target, d, count, total)  # Eq. 3
        # F_k = A max(0, g_k - w_free), w = max(g_k, w_free) = w_free + F_k / A; Eq. 4 for
        # the first mu and the moment in the same pass.
        phi0 = phi[0, o:o + n_slots]
        sn = slope[first:last]
        total = 0.0
        acc = 0.0
        acc_s = 0.0
        damped = 0.0
        released = 0.0
        stored = 0.0
        in_contact = 0
        for i in range(n_slots):
            ai = a[i]
            u = max(d - ai, 0.0)
            in_contact += u > 0.0
            f = area * u
            force[i] = f
            total += f
            acc += f * phi0[i]
            acc_s += f * sn[i]
            # a void element (a = +inf) has its state reset: it leaves the rubber
            w_old = wn[i]
            rubber = ai < math.inf
            w_new = beta * w_old + u if rubber else 0.0
            dw = w_new - w_old
            damped += dw * dw if rubber else 0.0
            released += 0.0 if rubber else w_old * w_old
            stored += w_new * w_new
            wn[i] = w_new
        if rolling:  # the element on sample `first` leaves the window with its state
            released += wn[0] * wn[0]
        moment = 0.0
        if with_moment:
            for i in range(n_slots):
                moment += force[i] * h_slope[i]
        delta_t[n] = d
        load_t[n] = total
        damped_t[n] = damped
        released_t[n] = released
        stored_t[n] = stored
        slope_t[n] = acc_s / load
        moment_t[n] = moment / load
        contact_t[n] = in_contact / (rubber_below[last] - rubber_below[first])
        # Eq. 2 and 4 for the other mu values: the forces do not depend on mu.
        sums[0] = acc
        _tangential_sums(force, phi, o, sums)
        for q in range(n_mu):
            acc = sums[q]
            n_locked = 0
            if locked[q, o + n_slots] != locked[q, o]:
                for i in range(n_slots):
                    if force[i] > 0.0 and locked[q, o + i + 1] != locked[q, o + i]:
                        n_locked += 1
            locked_block[o, q] = n_locked
            crr_block[o, q] = acc / load if n_locked == 0 else math.nan
        if o == chunk - 1 or n == n_steps - 1:
            start = n - o
            for q in range(n_mu):
                for i in range(o + 1):
                    crr_t[q, start + i] = crr_block[i, q]
                    locked_t[q, start + i] = locked_block[i, q]


# ---------------------------------------------------------------------------------------
# Section 2: driver
# ---------------------------------------------------------------------------------------


CHUNK = 1024  # steps per block of the Eq. 2 factor table


def run_kernel(z, h, h_slope, void, mu, dx, rolling, beta, area, load, delta_start, n_steps,
               chunk=CHUNK):
    """Allocate the per-step outputs for ``n_steps`` steps and run the compiled time loop.

    Returns a dict of per-step arrays: ``crr`` (n_mu, N_s), ``delta``, ``load``,
    ``moment``, ``contact``, the audit sums ``damped``, ``released``, ``stored``,
    ``slope`` (N_s,), ``locked`` (n_mu, N_s): one contiguous row per mu.
    """
    z = np.ascontiguousarray(z, dtype=np.float64)
    mu = np.ascontiguousarray(mu, dtype=np.float64)
    half_slots = (h.shape[0] - 1) // 2
    n_mu = mu.shape[0]
    out = {
        "crr": np.empty((n_mu, n_steps)),
        "delta": np.empty(n_steps),
        "load": np.empty(n_steps),
        "moment": np.empty(n_steps),
        "contact": np.empty(n_steps),
        "locked": np.empty((n_mu, n_steps), dtype=np.int64),
        "damped": np.empty(n_steps),
        "released": np.empty(n_steps),
        "stored": np.empty(n_steps),
        "slope": np.empty(n_steps),
    }
    _roll(z, np.ascontiguousarray(h), np.ascontiguousarray(h_slope),
          np.ascontiguousarray(void), mu, float(dx), bool(rolling), float(beta), float(area),
          float(load), int(half_slots), float(delta_start), int(chunk),
          out["crr"], out["delta"], out["load"], out["moment"], out["contact"], out["locked"],
          out["damped"], out["released"], out["stored"], out["slope"])
    return out
