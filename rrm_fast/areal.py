"""The areal (3-D) RRM: the tread as a grid of elements on a measured surface.

MODEL.md, "Areal (3-D) model (extension, not in the paper)". The tread is n_r rows of
Kelvin-Voigt elements, each row ``width / n_r`` wide and riding on its own road line
``z[r, :]``; one rigid-tire position delta per step balances the load over all elements
(Eq. 3), Eq. 2 acts per element with its row's slope, and Eq. 4 sums them. An optional
shear layer of stiffness G (a Pasternak foundation) couples the rows of each column; each
step's contact problem is then a linear complementarity problem (LCP), solved exactly.

Section 1 holds the compiled pieces (private), each testable alone: the tridiagonal
column solve and its LCP (Chandrasekaran's method), the step's LCP with the load balance
(Newton on delta), the per-row Eq. 2/Eq. 4 bookkeeping and the two time loops (uncoupled:
the water-fill of Eq. 3 over all elements; coupled: the LCP). They reuse the 1-D kernel's
compiled Eq. 2 factor table and Eq. 3 Newton. Section 2 is the plain numpy version (tests
and benchmarks only). Section 3 validates, runs step 1 (through :func:`rrm_fast.model.
prepare`), runs a kernel and reduces the steps (through :func:`rrm_fast.model._reduce`)
into the Dataset of :func:`simulate_areal`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from . import metadata
from .errors import ParameterError, ProfileError
from .kernel import AUDIT_KEYS, CHUNK, FAST, _friction_factors, _newton
from .model import Result, Setup, _reduce, prepare, to_dataset
from .reference import solve_load_sorted

__all__ = ["simulate_areal", "compute_areal", "prepare_areal", "run_areal", "areal_steps",
           "reduce_areal_steps", "ArealSetup",
           "ArealResult", "to_dataset_areal", "check_areal_heights", "check_shear",
           "lcp_step", "roll_areal_reference", "lcp_step_reference", "path_laplacian",
           "release_weights", "AREAL_VARIABLES"]

# ---------------------------------------------------------------------------------------
# Section 1: numba kernels (private)
# ---------------------------------------------------------------------------------------


@njit(nogil=True, cache=True, error_model="numpy")
def _affine_rows(b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db):
    """Every column's state and contact pressures, affine in delta, for fixed free sets.

    Arrays are (n_rows, n_cols), row-major: column c is the n_rows elements at one x.
    Unknown u = w - w_free. Off the free set the element is in contact: w = g = delta + b,
    so u = (b - w_free) + delta. On it, (M w)_r = k_e w_free_r, i.e. (M u)_r = -gam
    (L w_free)_r. So u = alpha + delta beta: the Thomas algorithm with two right-hand
    sides, the matrix (M, with identity rows for the contact elements) being strictly
    diagonally dominant (no pivoting). All columns advance together, row by row, so the
    recurrence along a column is vectorised across the columns. Solving for u rather than
    w keeps a uniform column exact (L w_free = 0, u = 0) and avoids the cancellation in
    w - w_free. The contact pressures p = k_e u + gam L w are pa + delta pb (0 when free).
    cp, da, db are (n_rows, n_cols) scratch.
    """
    n_rows, n_cols = b.shape
    for r in range(n_rows):
        # the neighbour rows; at an edge the row itself, whose difference is 0 (free edge)
        below = r - 1 if r > 0 else r
        above = r + 1 if r < n_rows - 1 else r
        g_lo = -gam if r > 0 else 0.0
        g_up = -gam if r < n_rows - 1 else 0.0
        coupled = k_e + gam * ((r > 0) + (r < n_rows - 1))
        fr, br, wr, wm, wp = free[r], b[r], wf[r], wf[below], wf[above]
        cm, dam, dbm = cp[below], da[below], db[below]
        cr, dar, dbr = cp[r], da[r], db[r]
        for c in range(n_cols):
            f = fr[c] != 0
            lap = (wr[c] - wm[c]) + (wr[c] - wp[c])
            lo = g_lo if f else 0.0  # 0 in row 0: the stale row "below" is not used
            up = g_up if f else 0.0
            diag = (coupled if f else 1.0) - lo * cm[c]
            ra = (-gam * lap if f else br[c] - wr[c]) - lo * dam[c]
            rb = (0.0 if f else 1.0) - lo * dbm[c]
            inv = 1.0 / diag
            cr[c] = up * inv
            dar[c] = ra * inv
            dbr[c] = rb * inv
    alpha[n_rows - 1, :] = da[n_rows - 1, :]
    beta[n_rows - 1, :] = db[n_rows - 1, :]
    for r in range(n_rows - 2, -1, -1):
        ar, an, br_, bn, cr, dar, dbr = alpha[r], alpha[r + 1], beta[r], beta[r + 1], cp[r], da[r], db[r]
        for c in range(n_cols):
            ar[c] = dar[c] - cr[c] * an[c]
            br_[c] = dbr[c] - cr[c] * bn[c]
    for r in range(n_rows):
        below = r - 1 if r > 0 else r
        above = r + 1 if r < n_rows - 1 else r
        fr, wr, wm, wp = free[r], wf[r], wf[below], wf[above]
        ar, am, ap, br_, bm, bp = alpha[r], alpha[below], alpha[above], beta[r], beta[below], beta[above]
        par, pbr = pa[r], pb[r]
        for c in range(n_cols):
            # (L w)_r of the constant part w_free + alpha, and of beta
            la = ((wr[c] + ar[c]) - (wm[c] + am[c])) + ((wr[c] + ar[c]) - (wp[c] + ap[c]))
            lb = (br_[c] - bm[c]) + (br_[c] - bp[c])
            f = fr[c] != 0
            par[c] = 0.0 if f else k_e * ar[c] + gam * la
            pbr[c] = 0.0 if f else k_e * br_[c] + gam * lb


@njit(nogil=True, cache=True, error_model="numpy")
def _affine_column(c, b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db):
    """:func:`_affine_rows` for column c alone (the same operations, in the same order)."""
    n_rows = b.shape[0]
    for r in range(n_rows):
        below = r - 1 if r > 0 else r
        above = r + 1 if r < n_rows - 1 else r
        g_lo = -gam if r > 0 else 0.0
        g_up = -gam if r < n_rows - 1 else 0.0
        coupled = k_e + gam * ((r > 0) + (r < n_rows - 1))
        f = free[r, c] != 0
        lap = (wf[r, c] - wf[below, c]) + (wf[r, c] - wf[above, c])
        lo = g_lo if f else 0.0
        up = g_up if f else 0.0
        diag = (coupled if f else 1.0) - lo * cp[below, c]
        ra = (-gam * lap if f else b[r, c] - wf[r, c]) - lo * da[below, c]
        rb = (0.0 if f else 1.0) - lo * db[below, c]
        inv = 1.0 / diag
        cp[r, c] = up * inv
        da[r, c] = ra * inv
        db[r, c] = rb * inv
    alpha[n_rows - 1, c] = da[n_rows - 1, c]
    beta[n_rows - 1, c] = db[n_rows - 1, c]
    for r in range(n_rows - 2, -1, -1):
        alpha[r, c] = da[r, c] - cp[r, c] * alpha[r + 1, c]
        beta[r, c] = db[r, c] - cp[r, c] * beta[r + 1, c]
    for r in range(n_rows):
        below = r - 1 if r > 0 else r
        above = r + 1 if r < n_rows - 1 else r
        la = (((wf[r, c] + alpha[r, c]) - (wf[below, c] + alpha[below, c]))
              + ((wf[r, c] + alpha[r, c]) - (wf[above, c] + alpha[above, c])))
        lb = (beta[r, c] - beta[below, c]) + (beta[r, c] - beta[above, c])
        f = free[r, c] != 0
        pa[r, c] = 0.0 if f else k_e * alpha[r, c] + gam * la
        pb[r, c] = 0.0 if f else k_e * beta[r, c] + gam * lb


@njit(nogil=True, cache=True)
def _chandrasekaran(c, d, b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db):
    """Chandrasekaran's method for column c's LCP at delta = d, from its free set.

    M is a Z-matrix (an M-matrix): from a free set inside the solution's, the gaps of the
    iterates grow monotonically and never pass the solution's, so the free set only
    grows, stays inside the solution's and the method ends, after at most n_rows solves,
    at the solution (MODEL.md "Areal", inner).
    """
    while True:
        _affine_column(c, b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db)
        moved = False
        for r in range(b.shape[0]):
            if free[r, c] == 0 and pa[r, c] + d * pb[r, c] < 0.0:
                free[r, c] = 1
                moved = True
        if not moved:
            return


@njit(nogil=True, cache=True)
def _repair_column(c, d, b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db):
    """Column c's LCP at d, from its present free set, which no longer fits at d.

    Free elements whose gap has turned negative are put in contact, then Chandrasekaran's
    method adds the contact elements pulled into tension. If the end point has no
    negative gap it satisfies every condition of the LCP and, the solution being unique,
    is the solution. Otherwise the start was not inside the solution's free set and the
    column is solved again from the empty free set, where the method is exact.
    """
    n_rows = b.shape[0]
    for r in range(n_rows):
        if free[r, c] != 0 and wf[r, c] + alpha[r, c] + d * beta[r, c] - d - b[r, c] < 0.0:
            free[r, c] = 0
    _chandrasekaran(c, d, b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db)
    for r in range(n_rows):
        if free[r, c] != 0 and wf[r, c] + alpha[r, c] + d * beta[r, c] - d - b[r, c] < 0.0:
            for s in range(n_rows):
                free[s, c] = 0
            _chandrasekaran(c, d, b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db)
            return


@njit(nogil=True, cache=True)
def _misfits(d, b, wf, free, rubber, alpha, beta, pa, pb, p_tol, g_tol, bad):
    """Flag the rubber columns whose free sets do not solve the LCP at d; their count.

    A set fits at d when every contact pressure pa + d pb >= -p_tol and every free gap
    w - g = w_free + alpha + d beta - d - b >= -g_tol (the tolerances, 1e-12 of the step's
    scales, keep rounding from flagging a borderline element again and again).
    """
    n_rows, n_cols = b.shape
    for c in range(n_cols):
        bad[c] = 0
    for r in range(n_rows):
        fr, par, pbr, wfr, ar, btr, br = free[r], pa[r], pb[r], wf[r], alpha[r], beta[r], b[r]
        for c in range(n_cols):
            p = par[c] + d * pbr[c]
            gap = wfr[c] + ar[c] + d * btr[c] - d - br[c]
            wrong = (gap < -g_tol) if fr[c] != 0 else (p < -p_tol)
            bad[c] |= wrong & (rubber[c] != 0)
    count = 0
    for c in range(n_cols):
        count += bad[c]
    return count


@njit(nogil=True, cache=True)
def _solve_coupled(b, wf, rubber, k_e, gam, target, d, free, alpha, beta, pa, pb, cp, da,
                   db, bad):
    """The step's contact problem with the shear layer (MODEL.md "Areal", outer): delta.

    Arrays are (n_rows, n_cols): ``b`` = z - h_k (so g = delta + b), ``wf`` = w_free,
    ``free`` the free sets to start from (any: the previous step's), ``rubber`` flags the
    rubber columns; a void column must come with b = w_free = 0 and free = 1 (it then
    carries alpha = beta = 0). Finds delta with e sum p = W, i.e. sum (w - w_free) =
    ``target`` = W / (e k_e), and leaves every column's free set and affine state at that
    delta: w - w_free = alpha + delta beta, contact pressure pa + delta pb.

    The sets are first made exact at the warm start ``d``; the line of fixed sets supports
    the convex total force, so the first Newton iterate lands at or right of the root and
    from there delta decreases. At each iterate only the columns whose sets no longer fit
    are solved again. Returns (delta, Newton iterations).
    """
    n_rows, n_cols = b.shape
    n_elements = 0
    scale = 0.0
    for c in range(n_cols):
        n_elements += n_rows * rubber[c]
    # the step's scales: mean u carrying the load, and the heights involved
    u_mean = target / n_elements
    for r in range(n_rows):
        for c in range(n_cols):
            scale = max(scale, abs(b[r, c]), abs(wf[r, c]))
    p_tol = 1e-12 * k_e * u_mean
    g_tol = 1e-12 * (scale + abs(d) + u_mean)
    _affine_rows(b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db)
    if _misfits(d, b, wf, free, rubber, alpha, beta, pa, pb, p_tol, g_tol, bad):
        for c in range(n_cols):
            if bad[c]:
                _repair_column(c, d, b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db)
    iterations = 0
    while True:
        sum_alpha = 0.0
        sum_beta = 0.0
        for r in range(n_rows):
            ar, btr = alpha[r], beta[r]
            for c in range(n_cols):
                sum_alpha += ar[c]
                sum_beta += btr[c]
        if sum_beta > 0.0:
            d = (target - sum_alpha) / sum_beta
        else:
            # No element in contact: the all-contact line (w = g) lies below P (w >= g),
            # so its root is right of P's.
            off = 0.0
            for r in range(n_rows):
                for c in range(n_cols):
                    off += (b[r, c] - wf[r, c]) if rubber[c] else 0.0
            d = (target - off) / n_elements
        iterations += 1
        if not _misfits(d, b, wf, free, rubber, alpha, beta, pa, pb, p_tol, g_tol, bad):
            return d, iterations
        if iterations > n_elements + 2:
            return d, iterations
        for c in range(n_cols):
            if bad[c]:
                _repair_column(c, d, b, wf, free, k_e, gam, alpha, beta, pa, pb, cp, da, db)


@njit(nogil=True, cache=True)
def _quadratic_column(w, j, omega):
    """w[:, j]' Omega w[:, j]: the released-energy weight of a column (Omega = I at G = 0)."""
    n = w.shape[0]
    total = 0.0
    for r in range(n):
        acc = 0.0
        for s in range(n):
            acc += omega[r, s] * w[s, j]
        total += w[r, j] * acc
    return total


# S_n = sum_k F_k s_k is Eq. 2's sum at mu = 0 (phi = (s + 0) / (1 - 0 s) = s exactly),
# so the loops form it as one more mu = 0 column of the Eq. 2 tables, through the same
# code as every Crr_n(mu): where mu_loc holds 0 (at any place) the two are the same
# numbers and crr_dissipation keeps its exact 0 at C = 0 (MODEL.md "Averaging", "Energy
# audit"). A running sum of F s beside per-row sums of F phi differed in the last bits.

@njit(nogil=True, cache=True)
def _with_slope_column(mu):
    """mu_loc with a trailing 0.0: the Eq. 2 factors of its last column are the slopes s."""
    out = np.empty(mu.shape[0] + 1)
    out[:mu.shape[0]] = mu
    out[mu.shape[0]] = 0.0
    return out


@njit(nogil=True, cache=True, fastmath=FAST)
def _row_eq2(force, phi, o, n_slots, row_sums):
    """``row_sums[r, q]`` = sum_k F_{r,k} phi[r, q, o + k] for every row and column.

    One loop for every column (each mu, and the slope column last), so a column of
    equal factors gives equal sums; ``force`` is row-major (r n_slots + k).
    """
    n_rows, n_cols = row_sums.shape
    for r in range(n_rows):
        fr = force[r * n_slots:(r + 1) * n_slots]
        for q in range(n_cols):
            pq = phi[r, q, o:o + n_slots]
            acc = 0.0
            for i in range(n_slots):
                acc += fr[i] * pq[i]
            row_sums[r, q] = acc


@njit(nogil=True, cache=True)
def _sum_rows(row_sums, q):
    """sum_r row_sums[r, q] in row order from +0.0: Crr_n W and S_n from their row sums."""
    total = 0.0
    for r in range(row_sums.shape[0]):
        total += row_sums[r, q]
    return total


@njit(nogil=True, cache=True, inline="always")
def _eq4_step(n, o, chunk, n_steps, first_avg, n_slots, force, row_sums, row_load, locked,
              load, crr_block, locked_block, crr_t, locked_t, crr_row, load_row):
    """Eq. 4 of step n from the per-row Eq. 2 sums, wedge locks, row accumulators.

    ``row_sums[r, q]`` holds sum_k F_{r,k} phi(mu_q) of row r (q < n_mu; the slope column
    after them is not read here). Crr_n(mu) is their sum over rows / W (NaN where an
    element in contact is wedge-locked); from ``first_avg`` on the row sums and row loads
    are accumulated into ``crr_row`` (mu, row) and ``load_row``.
    """
    n_rows = row_sums.shape[0]
    n_mu = crr_block.shape[1]
    for q in range(n_mu):
        n_locked = 0
        for r in range(n_rows):
            lk = locked[r, q]
            if lk[o + n_slots] != lk[o]:
                base = r * n_slots
                for i in range(n_slots):
                    if force[base + i] > 0.0 and lk[o + i + 1] != lk[o + i]:
                        n_locked += 1
        locked_block[o, q] = n_locked
        crr_block[o, q] = _sum_rows(row_sums, q) / load if n_locked == 0 else math.nan
    if n >= first_avg:
        for r in range(n_rows):
            load_row[r] += row_load[r]
            for q in range(n_mu):
                crr_row[q, r] += row_sums[r, q]
    if o == chunk - 1 or n == n_steps - 1:
        start = n - o
        for q in range(n_mu):
            for i in range(o + 1):
                crr_t[q, start + i] = crr_block[i, q]
                locked_t[q, start + i] = locked_block[i, q]


@njit(nogil=True, cache=True)
def _road_tables(z, void):
    """The road as the rubber meets it (-inf on voids) and the rubber counts."""
    n_rows, m = z.shape
    road = np.empty((n_rows, m))
    rubber_below = np.zeros(m + 1, dtype=np.int64)
    for j in range(m):
        rubber_below[j + 1] = rubber_below[j] + (1 if void[j] == 0.0 else 0)
    for r in range(n_rows):
        for j in range(m):
            road[r, j] = z[r, j] - void[j]
    return road, rubber_below


@njit(nogil=True, cache=True, fastmath=FAST)
def _roll_areal(z, h, h_slope, void, mu, dx, rolling, beta, area, load, half_slots,
                delta_start, chunk, first_avg, crr_t, delta_t, load_t, moment_t, contact_t,
                locked_t, damped_t, released_t, stored_t, slope_t, crr_row, load_row):
    """The uncoupled areal time loop (G = 0): Eq. 3 as one water-fill over all elements.

    Parameters are those of :func:`rrm_fast.kernel._roll` with ``z`` of shape (n_r, M)
    and ``area`` = A_e, the Step-2 A of one element [N m-1]; ``first_avg`` is n_warm.
    Outputs as ``_roll`` (per step, sums over all elements), plus ``crr_row`` (mu, row):
    sum over the averaging steps of sum_k F phi [N], and ``load_row`` (row): sum over the
    averaging steps of sum_k F [N].
    """
    n_rows = z.shape[0]
    n_slots = 2 * half_slots + 1
    n_mu = crr_t.shape[0]
    n_steps = crr_t.shape[1]
    target = load / area
    w = np.zeros((n_rows, z.shape[1] if rolling else n_slots))
    road, rubber_below = _road_tables(z, void)
    with_moment = False
    for i in range(n_slots):
        with_moment |= h_slope[i] != 0.0
    a = np.empty(n_rows * n_slots)
    force = np.empty(n_rows * n_slots)
    mu_s = _with_slope_column(mu)  # column n_mu: phi = s, the sums of S_n
    row_sums = np.empty((n_rows, n_mu + 1))
    row_load = np.empty(n_rows)
    phi = np.empty((n_rows, n_mu + 1, chunk + n_slots - 1))
    locked = np.empty((n_rows, n_mu + 1, chunk + n_slots), dtype=np.int64)
    crr_block = np.empty((chunk, n_mu))
    locked_block = np.empty((chunk, n_mu), dtype=np.int64)
    d = delta_start
    for n in range(n_steps):
        first = n + 1
        last = first + n_slots
        o = n % chunk
        if o == 0:
            for r in range(n_rows):
                _friction_factors(z[r], dx, mu_s, first, phi[r], locked[r])
        w_off = first if rolling else 0
        # Offsets a_{r,k} = h_k - z_{r,j} + beta w_prev (+inf when void) and the active set
        # at the warm start, in one pass over all elements (Eq. 3 over the whole grid).
        count = 0
        total = 0.0
        for r in range(n_rows):
            zr = road[r, first:last]
            wr = w[r, w_off:w_off + n_slots]
            base = r * n_slots
            ar = a[base:base + n_slots]  # a local view per row: the loop vectorises
            for i in range(n_slots):
                ai = h[i] - zr[i] + beta * wr[i]
                ar[i] = ai
                active = ai < d
                count += active
                total += ai if active else 0.0
        d = _newton(a, target, d, count, total)
        # F = A_e max(0, g - w_free), w = w_free + F / A_e, and the energy sums in one
        # pass, row by row; Eq. 2 after it (_row_eq2).
        in_contact = 0
        total = 0.0
        damped = 0.0
        released = 0.0
        stored = 0.0
        for r in range(n_rows):
            wr = w[r, w_off:w_off + n_slots]
            base = r * n_slots
            ar = a[base:base + n_slots]
            fr = force[base:base + n_slots]
            row_total = 0.0
            for i in range(n_slots):
                ai = ar[i]
                u = max(d - ai, 0.0)
                in_contact += u > 0.0
                f = area * u
                fr[i] = f
                row_total += f
                w_old = wr[i]
                rubber = ai < math.inf
                w_new = beta * w_old + u if rubber else 0.0
                dw = w_new - w_old
                damped += dw * dw if rubber else 0.0
                released += 0.0 if rubber else w_old * w_old
                stored += w_new * w_new
                wr[i] = w_new
            if rolling:  # the element on sample `first` leaves the window with its state
                released += wr[0] * wr[0]
            row_load[r] = row_total
            total += row_total
        moment = 0.0
        if with_moment:
            for r in range(n_rows):
                base = r * n_slots
                for i in range(n_slots):
                    moment += force[base + i] * h_slope[i]
        delta_t[n] = d
        load_t[n] = total
        damped_t[n] = damped
        released_t[n] = released
        stored_t[n] = stored
        _row_eq2(force, phi, o, n_slots, row_sums)
        slope_t[n] = _sum_rows(row_sums, n_mu) / load
        moment_t[n] = moment / load
        contact_t[n] = in_contact / (n_rows * (rubber_below[last] - rubber_below[first]))
        _eq4_step(n, o, chunk, n_steps, first_avg, n_slots, force, row_sums, row_load, locked,
                  load, crr_block, locked_block, crr_t, locked_t, crr_row, load_row)


@njit(nogil=True, cache=True)
def _roll_areal_coupled(z, h, h_slope, void, mu, dx, rolling, beta, k_e, gam, element,
                        load, half_slots, delta_start, chunk, first_avg, omega, shear_ratio,
                        check, crr_t, delta_t, load_t, moment_t, contact_t, locked_t, damped_t,
                        released_t, stored_t, slope_t, crr_row, load_row, newton_t,
                        tension_t, penetration_t, complementarity_t):
    """The areal time loop with the shear layer (G > 0): one LCP per step.

    As :func:`_roll_areal`, with ``k_e`` = K + C/dt [N m-3], ``gam`` = G / b^2 [N m-3],
    ``element`` = e = b dx [m2], ``omega`` the released-energy weights of a column
    (:func:`release_weights`) and ``shear_ratio`` = gam / K (the shear energy in units of
    the K w^2 sum). Extra outputs per step: Newton iterations and, when ``check`` (NaN
    otherwise: the pass costs about a fifth of the step), the LCP's largest violations of
    no tension (-min p / max |p|), no penetration (-min (w - g) / max |w|) and
    complementarity (max |p (w - g)| / (max |p| max |w|)), recomputed from w itself after
    the solve.
    """
    n_rows, m = z.shape
    n_slots = 2 * half_slots + 1
    n_mu = crr_t.shape[0]
    n_steps = crr_t.shape[1]
    target = load / (element * k_e)
    w = np.zeros((n_rows, m if rolling else n_slots))
    road, rubber_below = _road_tables(z, void)
    with_moment = False
    for i in range(n_slots):
        with_moment |= h_slope[i] != 0.0
    shape = (n_rows, n_slots)
    b = np.zeros(shape)
    wf = np.zeros(shape)
    free = np.zeros(shape, dtype=np.uint8)  # the free sets, kept from step to step
    alpha = np.zeros(shape)
    beta_d = np.zeros(shape)
    pa = np.zeros(shape)
    pb = np.zeros(shape)
    cp = np.zeros(shape)
    da = np.zeros(shape)
    db = np.zeros(shape)
    bad = np.zeros(n_slots, dtype=np.uint8)
    rubber = np.zeros(n_slots, dtype=np.uint8)
    force = np.empty(n_rows * n_slots)  # row-major (r n_slots + i), as the Eq. 2 tables
    mu_s = _with_slope_column(mu)  # column n_mu: phi = s, the sums of S_n
    row_sums = np.empty((n_rows, n_mu + 1))
    row_load = np.empty(n_rows)
    phi = np.empty((n_rows, n_mu + 1, chunk + n_slots - 1))
    locked = np.empty((n_rows, n_mu + 1, chunk + n_slots), dtype=np.int64)
    crr_block = np.empty((chunk, n_mu))
    locked_block = np.empty((chunk, n_mu), dtype=np.int64)
    d = delta_start
    for n in range(n_steps):
        first = n + 1
        last = first + n_slots
        o = n % chunk
        if o == 0:
            for r in range(n_rows):
                _friction_factors(z[r], dx, mu_s, first, phi[r], locked[r])
        w_off = first if rolling else 0
        # The free sets to start from: the previous step's, one column along. Contact is
        # where the road stands high, and the road moves one sample per step under the
        # window in both kinematics (`patch` keeping them by slot needed ten times the
        # column repairs on a random road).
        for r in range(n_rows):
            for i in range(n_slots - 1):
                free[r, i] = free[r, i + 1]
            free[r, n_slots - 1] = 0
        released = 0.0
        for i in range(n_slots):
            rubber[i] = void[first + i] == 0.0
            if not rubber[i]:  # a void column leaves the rubber: states reset, relax away
                nonzero = False
                for r in range(n_rows):
                    nonzero |= w[r, w_off + i] != 0.0
                if nonzero:
                    released += _quadratic_column(w, w_off + i, omega)
                    for r in range(n_rows):
                        w[r, w_off + i] = 0.0
        for r in range(n_rows):
            zr = z[r, first:last]
            wr = w[r, w_off:w_off + n_slots]
            br, wfr, fr = b[r], wf[r], free[r]
            for i in range(n_slots):
                rub = rubber[i] != 0
                br[i] = zr[i] - h[i] if rub else 0.0
                wfr[i] = beta * wr[i] if rub else 0.0
                fr[i] = fr[i] if rub else 1
        d, iterations = _solve_coupled(b, wf, rubber, k_e, gam, target, d, free, alpha,
                                       beta_d, pa, pb, cp, da, db, bad)
        # The states and contact forces at the root, and the energy sums.
        in_contact = 0
        damped = 0.0
        stored = 0.0
        for r in range(n_rows):
            wr = w[r, w_off:w_off + n_slots]
            fr = force[r * n_slots:(r + 1) * n_slots]
            wfr, ar, btr, flr, par, pbr = wf[r], alpha[r], beta_d[r], free[r], pa[r], pb[r]
            row_total = 0.0
            for i in range(n_slots):
                w_new = wfr[i] + ar[i] + d * btr[i]  # 0 on a void column
                p = 0.0 if flr[i] != 0 else max(par[i] + d * pbr[i], 0.0)
                in_contact += p > 0.0
                fr[i] = element * p
                row_total += fr[i]
                dw = w_new - wr[i]
                damped += dw * dw
                stored += w_new * w_new
                wr[i] = w_new
            row_load[r] = row_total
        shear = 0.0
        for r in range(n_rows - 1):
            wr = w[r, w_off:w_off + n_slots]
            wn = w[r + 1, w_off:w_off + n_slots]
            for i in range(n_slots):
                dw = wn[i] - wr[i]
                shear += dw * dw
        # The LCP's conditions checked on w itself (not on the solver's affine pieces).
        p_max = 0.0
        w_max = 0.0
        tension = 0.0
        penetration = 0.0
        complementarity = 0.0
        for r in range(n_rows if check else 0):
            wr = w[r, w_off:w_off + n_slots]
            wm = w[r - 1 if r > 0 else r, w_off:w_off + n_slots]
            wp = w[r + 1 if r < n_rows - 1 else r, w_off:w_off + n_slots]
            wfr, br = wf[r], b[r]
            for i in range(n_slots):
                rub = rubber[i] != 0
                wi = wr[i]
                p = k_e * (wi - wfr[i]) + gam * ((wi - wm[i]) + (wi - wp[i]))
                gap = wi - (d + br[i])
                p_max = max(p_max, abs(p) if rub else 0.0)
                w_max = max(w_max, abs(wi) if rub else 0.0)
                tension = max(tension, -p if rub else 0.0)
                penetration = max(penetration, -gap if rub else 0.0)
                complementarity = max(complementarity, abs(p * gap) if rub else 0.0)
        moment = 0.0
        if with_moment:
            for r in range(n_rows):
                for i in range(n_slots):
                    moment += force[r * n_slots + i] * h_slope[i]
        if rolling:  # the column on sample `first` leaves the window with its states
            released += _quadratic_column(w, first, omega)
        _row_eq2(force, phi, o, n_slots, row_sums)
        total = 0.0
        for r in range(n_rows):
            total += row_load[r]
        delta_t[n] = d
        load_t[n] = total
        damped_t[n] = damped
        released_t[n] = released
        stored_t[n] = stored + shear_ratio * shear
        slope_t[n] = _sum_rows(row_sums, n_mu) / load
        moment_t[n] = moment / load
        contact_t[n] = in_contact / (n_rows * (rubber_below[last] - rubber_below[first]))
        newton_t[n] = iterations
        p_scale = p_max if p_max > 0.0 else 1.0
        w_scale = w_max if w_max > 0.0 else 1.0
        tension_t[n] = tension / p_scale if check else math.nan
        penetration_t[n] = penetration / w_scale if check else math.nan
        complementarity_t[n] = complementarity / (p_scale * w_scale) if check else math.nan
        _eq4_step(n, o, chunk, n_steps, first_avg, n_slots, force, row_sums, row_load, locked,
                  load, crr_block, locked_block, crr_t, locked_t, crr_row, load_row)


def run_areal_kernel(z, h, h_slope, void, mu, dx, rolling, beta, load, delta_start, n_steps,
                     first_avg, *, area, k_e=None, gamma=0.0, element=None, omega=None,
                     shear_ratio=0.0, check=False, lcp=None, chunk=CHUNK):
    """Allocate the per-step outputs and run the areal time loop (coupled when gamma > 0).

    Returns the per-step dict of :func:`rrm_fast.kernel.run_kernel` (sums over all
    elements), plus ``crr_row_sum`` (mu, row) and ``load_row_sum`` (row), the sums over
    steps ``first_avg``.. of sum_k F phi and sum_k F [N]; with gamma > 0 also ``newton``
    (Newton iterations) and, with ``check``, the relative LCP violations ``tension``,
    ``penetration`` and ``complementarity`` per step (NaN without). ``lcp`` chooses the
    loop: None the LCP loop iff gamma > 0; True forces it (at gamma = 0 it must give the
    water-fill's numbers: a test of the reduction).
    """
    z = np.ascontiguousarray(z, dtype=np.float64)
    mu = np.ascontiguousarray(mu, dtype=np.float64)
    n_rows = z.shape[0]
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
        "crr_row_sum": np.zeros((n_mu, n_rows)),
        "load_row_sum": np.zeros(n_rows),
    }
    common = (z, np.ascontiguousarray(h, dtype=np.float64),
              np.ascontiguousarray(h_slope, dtype=np.float64),
              np.ascontiguousarray(void, dtype=np.float64), mu, float(dx), bool(rolling),
              float(beta))
    outputs = (out["crr"], out["delta"], out["load"], out["moment"], out["contact"],
               out["locked"], out["damped"], out["released"], out["stored"], out["slope"],
               out["crr_row_sum"], out["load_row_sum"])
    if not (gamma > 0.0 if lcp is None else lcp):
        _roll_areal(*common, float(area), float(load), int(half_slots), float(delta_start),
                    int(chunk), int(first_avg), *outputs)
    else:
        for key in ("newton", "tension", "penetration", "complementarity"):
            out[key] = np.empty(n_steps, dtype=np.int64 if key == "newton" else np.float64)
        _roll_areal_coupled(*common, float(k_e), float(gamma), float(element), float(load),
                            int(half_slots), float(delta_start), int(chunk), int(first_avg),
                            np.ascontiguousarray(omega, dtype=np.float64), float(shear_ratio),
                            bool(check), *outputs, out["newton"], out["tension"], out["penetration"],
                            out["complementarity"])
    return out


def lcp_step(b, w_free, *, k_e, gamma, target, delta_start=0.0, rubber=None, free=None):
    """One step's contact problem with the shear layer, solved by the compiled method.

    For tests: the piece of the coupled time loop that solves MODEL.md's step LCP.

    Parameters
    ----------
    b : array (n_rows, n_cols)
        z - h_k of each element [m]: the interference is g = delta + b.
    w_free : array (n_rows, n_cols)
        Free-relaxation states beta w_prev [m].
    k_e : float
        K + C / dt [N m-3].
    gamma : float
        G / b_row^2 [N m-3].
    target : float
        W / (e k_e) [m]: the sum of w - w_free that carries the load.
    delta_start : float
        Warm start [m].
    rubber : bool array (n_cols,), optional
        Rubber columns (default all).
    free : array (n_rows, n_cols) of bool, optional
        Free sets to start from (default none: all in contact); any start is allowed.

    Returns
    -------
    delta : float  [m]
    w : array (n_rows, n_cols)  the new states [m] (0 on void columns)
    p : array (n_rows, n_cols)  contact pressures [Pa] (0 out of contact)
    iterations : int  Newton iterations
    """
    b = np.array(b, dtype=np.float64)
    wf = np.array(w_free, dtype=np.float64)
    n_rows, n_cols = b.shape
    rubber = np.ones(n_cols, dtype=bool) if rubber is None else np.asarray(rubber, bool)
    flags = np.zeros(b.shape, dtype=np.uint8) if free is None else np.asarray(free, np.uint8)
    flags = np.where(rubber[None, :], flags, 1).astype(np.uint8)
    b[:, ~rubber] = 0.0
    wf[:, ~rubber] = 0.0
    arrays = [np.zeros(b.shape) for _ in range(7)]
    d, iterations = _solve_coupled(b, wf, rubber.astype(np.uint8), float(k_e), float(gamma),
                                   float(target), float(delta_start), flags, *arrays,
                                   np.zeros(n_cols, dtype=np.uint8))
    alpha, beta_d, pa, pb = arrays[:4]
    w = wf + alpha + d * beta_d
    p = np.where(flags == 0, np.maximum(pa + d * pb, 0.0), 0.0)
    return float(d), w, np.where(rubber[None, :], p, 0.0), int(iterations)


# ---------------------------------------------------------------------------------------
# Section 2: the plain numpy version (tests and benchmarks only)
# ---------------------------------------------------------------------------------------


def path_laplacian(n_rows: int) -> np.ndarray:
    """L of MODEL.md "Areal": 2 w_r - w_{r-1} - w_{r+1}, free edges (a path graph)."""
    lap = np.zeros((n_rows, n_rows))
    for r in range(n_rows - 1):
        lap[r, r] += 1.0
        lap[r + 1, r + 1] += 1.0
        lap[r, r + 1] -= 1.0
        lap[r + 1, r] -= 1.0
    return lap


def release_weights(n_rows: int, K: float, C: float, dt: float, gamma: float) -> np.ndarray:
    """Omega with w' Omega w the released-state weight of a column (MODEL.md "Areal").

    A released column relaxes freely through the modes of L (lambda_m = 4 sin^2(pi m /
    (2 n_r)), v_m(r) ~ cos(pi m (r + 1/2) / n_r)); its dampers take e C K_m / (2 C + K_m dt)
    c_m^2 per mode, K_m = K + gamma lambda_m. The energy audit multiplies the 1-D sum of
    w^2 by e K C / (2 C + K dt), so mode m carries the weight ratio of the two. C = 0:
    nothing is dissipated and the weights are 1 (identity). gamma = 0: identity.
    """
    m = np.arange(n_rows)
    lam = 4.0 * np.sin(np.pi * m / (2.0 * n_rows)) ** 2
    vec = np.cos(np.pi * np.outer(np.arange(n_rows) + 0.5, m) / n_rows)
    vec /= np.sqrt((vec ** 2).sum(axis=0))
    k_m = K + gamma * lam
    if C == 0.0 or gamma == 0.0:
        weight = np.ones(n_rows)
    else:
        weight = (k_m / (2.0 * C + k_m * dt)) / (K / (2.0 * C + K * dt))
    return (vec * weight) @ vec.T


def _column_dense(b, wf, M, k_e, d):
    """One column's LCP at delta = d by Chandrasekaran's method with dense solves."""
    g = d + b
    free = np.zeros(b.size, dtype=bool)
    while True:
        w = g.copy()
        if free.any():
            s = ~free
            rhs = k_e * wf[free] - M[np.ix_(free, s)] @ g[s]
            w[free] = np.linalg.solve(M[np.ix_(free, free)], rhs)
        p = M @ w - k_e * wf
        new = ~free & (p < 0.0)
        if not new.any():
            p[free] = 0.0
            return w, p, free
        free |= new


def lcp_step_reference(b, w_free, *, k_e, gamma, target):
    """The step's LCP with the load balance by bisection on delta and dense column solves.

    A different exact method than the kernel's: delta is bracketed ([all free, the
    all-contact root]) and halved until both ends have the same contact sets; P is then
    affine between them and the root is read off that line. Returns (delta, w, p) with
    arrays shaped like ``b`` (n_rows, n_cols).
    """
    b = np.asarray(b, dtype=float)
    wf = np.asarray(w_free, dtype=float)
    n_rows, n_cols = b.shape
    M = k_e * np.eye(n_rows) + gamma * path_laplacian(n_rows)

    def solve(d):
        cols = [_column_dense(b[:, c], wf[:, c], M, k_e, d) for c in range(n_cols)]
        w = np.stack([c[0] for c in cols], axis=1)
        p = np.stack([c[1] for c in cols], axis=1)
        sets = np.stack([c[2] for c in cols], axis=1)
        return float((w - wf).sum()), sets, w, p

    # all free below lo: w is a weighted mean of w_free there, so w >= min w_free >= g
    lo = float(wf.min() - b.max())
    hi = float((target - (b - wf).sum()) / b.size)
    p_lo, s_lo, _, _ = solve(lo)
    p_hi, s_hi, _, _ = solve(hi)
    for _ in range(400):
        if np.array_equal(s_lo, s_hi) or hi - lo <= 4e-16 * max(abs(lo), abs(hi)):
            break
        mid = 0.5 * (lo + hi)
        p_mid, s_mid, _, _ = solve(mid)
        if p_mid < target:
            lo, p_lo, s_lo = mid, p_mid, s_mid
        else:
            hi, p_hi, s_hi = mid, p_mid, s_mid
    d = hi if p_hi == p_lo else lo + (target - p_lo) * (hi - lo) / (p_hi - p_lo)
    _, _, w, p = solve(d)
    return d, w, p


def roll_areal_reference(z, dx, *, h, h_slope, rubber, mu, rolling, K, C, width, load, speed,
                         n_steps, G=0.0):
    """The areal step 2 by the equations of MODEL.md, whole-grid numpy per step.

    Returns the kernel's per-step dict (sums over all elements), with ``row_crr``
    (mu, row, step): sum_k T_{r,k} / W, and ``row_load`` (row, step): sum_k F_{r,k} [N]
    instead of the kernel's averaged sums. G = 0 solves Eq. 3 by sorting
    (:func:`rrm_fast.reference.solve_load_sorted`), G > 0 by
    :func:`lcp_step_reference`.

    Parameters
    ----------
    z : array (n_rows, M) [m]
    dx : float [m]
    h, h_slope : arrays over the N_w slots [m], [1]
    rubber : bool array over the road samples
    mu : array [1]
    rolling : bool
    K, C, width, load, speed, G : [N m-3], [N s m-3], [m], [N], [m s-1], [N m-1]
    n_steps : int
    """
    z = np.asarray(z, dtype=float)
    mu = np.asarray(mu, dtype=float)
    n_rows = z.shape[0]
    n_w = h.size
    k_a = (n_w - 1) // 2
    dt = dx / speed
    beta = C / (C + K * dt)
    k_e = K + C / dt
    row_width = width / n_rows
    element = row_width * dx
    area = element * k_e
    gamma = G / row_width ** 2
    omega = release_weights(n_rows, K, C, dt, gamma)
    w_slot = np.zeros((n_rows, n_w))
    w_road = np.zeros(z.shape)
    out = {key: np.empty(n_steps) for key in ("delta", "load", "moment", "contact", "damped",
                                              "released", "stored", "slope")}
    out["crr"] = np.empty((mu.size, n_steps))
    out["locked"] = np.empty((mu.size, n_steps), dtype=np.int64)
    out["row_crr"] = np.empty((mu.size, n_rows, n_steps))
    out["row_load"] = np.empty((n_rows, n_steps))
    for n in range(n_steps):
        centre = k_a + 1 + n
        j = np.arange(centre - k_a, centre + k_a + 1)
        w_prev = w_road[:, j] if rolling else w_slot
        rub = rubber[j]
        w_free = beta * w_prev
        zj = z[:, j]
        if gamma == 0.0 or n_rows == 1:
            a = h - zj + w_free
            delta = solve_load_sorted(a[:, rub].ravel(), load / area)
            g = delta - h + zj
            force = np.where(rub, area * np.maximum(0.0, g - w_free), 0.0)
            w_new = np.where(rub, np.maximum(g, w_free), 0.0)
        else:
            delta, w_r, p_r = lcp_step_reference((zj - h)[:, rub], w_free[:, rub], k_e=k_e,
                                                 gamma=gamma, target=load / area)
            w_new = np.zeros_like(w_prev)
            force = np.zeros_like(w_prev)
            w_new[:, rub] = w_r
            force[:, rub] = element * p_r
        if rolling:
            w_road[:, j] = w_new
        else:
            w_slot = w_new
        s = (z[:, j + 1] - z[:, j - 1]) / (2.0 * dx)
        out["damped"][n] = np.sum(np.where(rub, w_new - w_prev, 0.0) ** 2)
        void_cols = w_prev[:, ~rub]
        released = float(np.einsum("rc,rs,sc->", void_cols, omega, void_cols))
        if rolling:  # the column on sample c_n - k_a leaves the window
            released += float(w_new[:, 0] @ omega @ w_new[:, 0])
        out["released"][n] = released
        out["stored"][n] = np.sum(w_new ** 2) + gamma / K * np.sum(np.diff(w_new, axis=0) ** 2)
        # S_n / W summed as Crr_n(0) below (per row / W, then over rows): the same numbers
        out["slope"][n] = ((force * s).sum(axis=1) / load).sum()
        den = 1.0 - mu[:, None, None] * s[None]
        with np.errstate(divide="ignore", invalid="ignore"):
            tangential = np.where(den > 0.0, force[None] * (s[None] + mu[:, None, None]) / den,
                                  0.0)
        locked = (force[None] > 0.0) & (den <= 0.0)
        row_crr = tangential.sum(axis=2) / load
        any_locked = locked.any(axis=(1, 2))
        out["row_crr"][:, :, n] = row_crr
        out["row_load"][:, n] = force.sum(axis=1)
        out["crr"][:, n] = np.where(any_locked, np.nan, row_crr.sum(axis=1))
        out["locked"][:, n] = locked.sum(axis=(1, 2))
        out["delta"][n] = delta
        out["load"][n] = force.sum()
        out["moment"][n] = (force * h_slope).sum() / load
        out["contact"][n] = np.count_nonzero(force > 0.0) / (n_rows * np.count_nonzero(rub))
    return out


# ---------------------------------------------------------------------------------------
# Section 3: public functions
# ---------------------------------------------------------------------------------------

#: Units and long names of the outputs the areal model adds to those of rrm_fast.simulate
#: (declared in rrm_fast.metadata.VARIABLES, which the sweep's files use too).
AREAL_VARIABLES = {k: metadata.VARIABLES[k]
                   for k in ("crr_row", "load_row", "row", "y", "G", "n_rows", "row_width")}


def check_shear(G) -> float:
    """G as a float >= 0 [N m-1], or ParameterError (until the registry holds G)."""
    if isinstance(G, bool) or not isinstance(G, numbers.Real):
        raise ParameterError(
            f"G = {G!r} is not a number: G is the transverse shear stiffness of the tread "
            "layer, a finite real >= 0 [N m-1], e.g. 1e4 (0: uncoupled rows)."
        )
    value = float(G)
    if not math.isfinite(value) or value < 0.0:
        raise ParameterError(
            f"G = {G!r} is not allowed: G must be >= 0 and finite [N m-1], e.g. 1e4 "
            "(0: uncoupled rows)."
        )
    return value


def check_areal_heights(z) -> np.ndarray:
    """``z`` as a C-contiguous float64 (n_rows, M) array of finite heights, or ProfileError."""
    try:
        z = np.asarray(z, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ProfileError(f"z cannot be read as an array of heights [m]: {exc}") from None
    if z.ndim != 2:
        raise ProfileError(
            f"z has shape {z.shape}: the areal model takes a 2-D array (n_rows, M) of "
            "heights [m], one road line per tread row along the direction of travel "
            "(for one line use rrm_fast.simulate, or z[None, :])."
        )
    if z.shape[0] < 1 or z.shape[1] < 3:
        raise ProfileError(
            f"z has shape {z.shape}: give at least one row and far more than 3 samples per "
            "row (rrm_fast.profiles.areal.strip makes the rows from a surface)."
        )
    bad = np.argwhere(~np.isfinite(z))
    if bad.size:
        r, j = bad[0]
        raise ProfileError(
            f"z has {len(bad)} non-finite heights (first at row {r}, index {j}, value "
            f"{z[r, j]!r}): clean the surface first (rrm_fast.profiles.areal cleaning "
            "interpolates dropouts)."
        )
    return np.ascontiguousarray(z)


@dataclass(frozen=True)
class ArealSetup:
    """Validated inputs of one areal simulation.

    Attributes
    ----------
    line : rrm_fast.model.Setup
        Everything the rows share, validated by :func:`rrm_fast.model.prepare` on row 0:
        the parameters, step 1 (whole width), grooves, beta, n_warm; ``line.area`` is the
        1-D A = l dx (K + C/dt).
    z : numpy.ndarray
        Heights (n_rows, M) [m].
    G : float
        Transverse shear stiffness [N m-1].
    """

    line: Setup
    z: np.ndarray
    G: float

    @property
    def n_rows(self) -> int:
        """n_r, the tread rows."""
        return int(self.z.shape[0])

    @property
    def row_width(self) -> float:
        """b = l / n_r [m]."""
        return self.line.params["width"] / self.n_rows

    @property
    def dt(self) -> float:
        """dx / V [s]."""
        return self.line.dx / self.line.params["speed"]

    @property
    def element(self) -> float:
        """e = b dx [m2], the area of one element."""
        return self.row_width * self.line.dx

    @property
    def k_e(self) -> float:
        """K + C / dt [N m-3]."""
        p = self.line.params
        return p["K"] + p["C"] / self.dt

    @property
    def area(self) -> float:
        """A_e = e (K + C/dt) [N m-1], Step 2's A of one element."""
        return self.line.area / self.n_rows

    @property
    def gamma(self) -> float:
        """G / b^2 [N m-3], the discrete shear coupling (0 with one row)."""
        return self.G / self.row_width ** 2 if self.n_rows > 1 else 0.0

    @property
    def n_steps(self) -> int:
        """N_s."""
        return self.line.n_steps


@dataclass
class ArealResult(Result):
    """A :class:`rrm_fast.model.Result` over all elements, plus the per-row shares."""

    crr_row: np.ndarray = field(default=None)  # (row, mu) [1]
    load_row: np.ndarray = field(default=None)  # (row,) [N]
    n_rows: int = 1
    row_width: float = math.nan
    G: float = 0.0


def prepare_areal(z, dx, *, G=0.0, checked=False, window=None, **params) -> ArealSetup:
    """Validate every argument and run step 1 (a :class:`ArealSetup`).

    ``params`` are those of :func:`rrm_fast.model.prepare`; every check on them (and
    step 1 with the whole width, grooves, the profile length) is prepare's, run on row 0.
    """
    if not checked:
        z = check_areal_heights(z)
        G = check_shear(G)
    else:
        z = np.ascontiguousarray(z, dtype=np.float64)
        G = float(G)
    line = prepare(z[0], dx, checked=checked, window=window, **params)
    if line.arms is not None:  # the areal kernels step the Kelvin-Voigt element only
        raise ParameterError("the areal model takes the Kelvin-Voigt rubber (K, C) only; "
                             "give a 1-D z for Prony arms.")
    return ArealSetup(line, z, G)


def run_areal(setup: ArealSetup, keep_steps=False, engine="kernel", check_lcp=False,
              audit=True) -> ArealResult:
    """Run the areal step 2 on a prepared :class:`ArealSetup` and reduce it.

    ``engine="numpy"`` runs :func:`roll_areal_reference` instead of the compiled loop.
    ``check_lcp`` (G > 0, kernel) records each step's LCP violations in the steps.
    ``audit=False`` leaves the energy audit out of the result as
    :func:`rrm_fast.model.run` does (``crr_dissipation`` None, no dissipated or stored
    energy in the steps); the areal loops still form its sums, and every other output
    keeps its bits.
    """
    line = setup.line
    w = line.window
    p = line.params
    if engine == "kernel":
        steps = areal_steps(setup, check_lcp)
    elif engine == "numpy":
        steps = roll_areal_reference(
            setup.z, line.dx, h=w.h, h_slope=w.h_slope, rubber=line.void == 0.0, mu=line.mu,
            rolling=line.rolling, K=p["K"], C=p["C"], width=p["width"], load=p["load"],
            speed=p["speed"], n_steps=setup.n_steps, G=setup.G if setup.n_rows > 1 else 0.0)
    else:
        raise ParameterError(f"engine = {engine!r} is not 'kernel' or 'numpy'.")
    return _reduce_areal(setup, steps, keep_steps, audit)


def areal_steps(setup: ArealSetup, check_lcp=False) -> dict:
    """The compiled kernel's per-step outputs for ``setup`` (what :func:`run_areal` reduces).

    With :func:`reduce_areal_steps` this is :func:`run_areal`, in two parts: a caller that
    records warnings around the reduction need not hold them around the kernel.
    """
    line = setup.line
    w = line.window
    p = line.params
    start = w.delta0 if math.isfinite(w.delta0) else 0.0
    gamma = setup.gamma
    return run_areal_kernel(
        setup.z, w.h, w.h_slope, line.void, line.mu, line.dx, line.rolling, line.beta,
        line.load, start, setup.n_steps, line.n_warm, area=setup.area, k_e=setup.k_e,
        gamma=gamma, element=setup.element,
        omega=release_weights(setup.n_rows, p["K"], p["C"], setup.dt, gamma),
        shear_ratio=gamma / p["K"], check=check_lcp)


def reduce_areal_steps(setup: ArealSetup, steps: dict, keep_steps=False) -> ArealResult:
    """MODEL.md "Averaging" of :func:`areal_steps`' outputs: the result of run_areal()."""
    return _reduce_areal(setup, steps, keep_steps)


def _reduce_areal(setup: ArealSetup, steps: dict, keep_steps: bool,
                  audit: bool = True) -> ArealResult:
    """MODEL.md "Averaging" over all elements, then the row shares crr_row and load_row.

    Without ``audit`` the audit's per-step sums are dropped first, as the 1-D kernel
    leaves them out (rrm_fast.kernel.AUDIT_KEYS); the other averages are summed apart
    from them, so they keep their bits.
    """
    n_rows = setup.n_rows
    if audit:
        # The energy audit of rrm_fast.model takes the element area l dx of the 1-D
        # model; an areal element has l dx / n_r, so its sums enter per n_r.
        for key in ("damped", "released", "stored"):
            steps[key] = steps[key] / n_rows
    else:
        steps = {k: v for k, v in steps.items() if k not in AUDIT_KEYS}
        steps["audited"] = False
    result = _reduce(setup.line, steps, keep_steps)
    n0 = setup.line.n_warm
    load = setup.line.load
    if "crr_row_sum" in steps:
        n_avg = steps["crr"].shape[1] - n0
        crr_row = steps["crr_row_sum"].T / (n_avg * load)
        load_row = steps["load_row_sum"] / n_avg
    else:
        crr_row = steps["row_crr"][:, :, n0:].mean(axis=2).T
        load_row = steps["row_load"][:, n0:].mean(axis=1)
    wedge = result.locked_steps > 0
    crr_row = np.where(wedge[None, :], np.nan, crr_row)
    return ArealResult(**vars(result), crr_row=crr_row, load_row=load_row, n_rows=n_rows,
                       row_width=setup.row_width, G=setup.G)


def compute_areal(z, dx, *, G=0.0, timeseries=False, engine="kernel", check_lcp=False,
                  audit=True, **params) -> ArealResult:
    """Validate, run and reduce one areal simulation; an :class:`ArealResult`.

    The areal counterpart of :func:`rrm_fast.model.compute` (plain numbers, for sweeps);
    ``check_lcp`` and ``audit`` as in :func:`run_areal`.
    """
    return run_areal(prepare_areal(z, dx, G=G, **params), keep_steps=timeseries,
                     engine=engine, check_lcp=check_lcp, audit=audit)


def to_dataset_areal(result: ArealResult, params: dict | None = None):
    """The Dataset of :func:`rrm_fast.model.to_dataset` plus crr_row(row, mu_loc), load_row(row)."""
    ds = to_dataset(result, params)
    n_rows = result.n_rows
    width = result.row_width * n_rows
    y = (np.arange(n_rows) + 0.5) * result.row_width - 0.5 * width
    ds = ds.assign(crr_row=(("row", "mu_loc"), result.crr_row),
                   load_row=(("row",), result.load_row))
    ds = ds.assign_coords(row=np.arange(n_rows), y=("row", y))
    ds.attrs.update(n_rows=n_rows, row_width=result.row_width, G=result.G)
    for name, (units, long_name) in AREAL_VARIABLES.items():
        if name in ds.variables:
            ds[name].attrs.update(units=units, long_name=long_name)
    return metadata.annotate(ds)


def simulate_areal(z, dx, *, radius, width, load, speed, K, C, mu_loc, kinematics="patch",
                   geometry="deformed", K_static=None, contact_length=None, groove_pitch=None,
                   groove_width=0.0, G=0.0, timeseries=False, audit=True):
    """Roll a tire over an areal road surface: the tread as a grid of elements (areal RRM).

    MODEL.md "Areal (3-D) model": n_rows rows of elements, each ``width / n_rows`` wide
    and riding on its own road line ``z[r, :]``; one tire position per step balances the
    load over all elements (Eq. 3); Eq. 2 per element with its row's slope.

    Parameters
    ----------
    z : array_like, shape (n_rows, M)
        Road heights [m], positive up: row r is the road line under the r-th strip of the
        tread (rows across the tread, samples along travel +x at spacing dx); taken as
        given (no detrending). ``rrm_fast.profiles.areal.strip`` resamples a measured
        surface to these rows.
    dx : float
        Sample spacing along travel [m]; the tire advances one sample per time step.
    radius, width : float
        Tire radius R and width l [m]; a row is l / n_rows wide.
    load : float
        Normal load W [N].
    speed : float
        Rolling speed V [m s-1].
    K : float
        Rubber stiffness per unit area and compression [N m-3].
    C : float
        Rubber viscosity, Kelvin-Voigt dashpot [N s m-3]; 0 for an elastic tread.
    mu_loc : float or sequence of float
        Local friction coefficients [1].
    kinematics : {"patch", "rolling"}
    geometry : {"deformed", "circle"}
    K_static : float, optional
        Stiffness of the static contact of step 1 [N m-3]; default K.
    contact_length : float, optional
        Apparent contact length L_c [m]; replaces step 1.
    groove_pitch, groove_width : float, optional
        Transverse tread grooves [m], the same in every row.
    G : float
        Transverse shear stiffness of the tread layer [N m-1] (Pasternak): couples the
        rows of each column; 0 (default) leaves them independent.
    timeseries : bool
        Also return the per-step series of :func:`rrm_fast.simulate`.
    audit : bool
        Report the energy audit (``crr_dissipation``, and ``dissipation_t``/``energy_t``
        with ``timeseries``), as :func:`rrm_fast.simulate`; False leaves those variables
        out and every other output bit for bit the same (the areal loops form the
        audit's sums either way, so it is not faster).

    Returns
    -------
    xarray.Dataset
        The variables of :func:`rrm_fast.simulate` (over all elements), plus
        ``crr_row`` (row, mu_loc), each row's share of crr (they sum to crr), and
        ``load_row`` (row) [N], each row's mean load (they sum to W); coordinates ``row``
        and ``y`` (row centre across the tread [m]); attributes ``n_rows``, ``row_width``,
        ``G`` and the inputs.

    Raises
    ------
    rrm_fast.RRMError
        For any invalid argument, before compiled code runs.
    """
    if not isinstance(audit, (bool, np.bool_)):  # "no" would be truthy
        raise ParameterError(f"audit = {audit!r}: give True or False.")
    setup = prepare_areal(z, dx, G=G, radius=radius, width=width, load=load, speed=speed,
                          K=K, C=C, mu_loc=mu_loc, kinematics=kinematics, geometry=geometry,
                          K_static=K_static, contact_length=contact_length,
                          groove_pitch=groove_pitch, groove_width=groove_width)
    return to_dataset_areal(run_areal(setup, keep_steps=timeseries, audit=audit),
                            dict(setup.line.params, G=setup.G))
