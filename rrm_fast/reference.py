"""A slow, plainly written numpy version of step 2, for tests and benchmarks only.

It follows MODEL.md line by line with whole-window numpy operations per step, and solves
the load balance by a different exact method than the kernel (sorting the offsets and
locating the linear piece that holds the root), so that agreement between the two checks
both. Use :func:`rrm_fast.simulate`; this module is not part of the public API.
"""

from __future__ import annotations

import numpy as np


def solve_load_sorted(a, target):
    """Exact root d of sum_i max(0, d - a_i) = target by sorting (Eq. 3 divided by A)."""
    a = np.sort(np.asarray(a, dtype=float))
    m = np.arange(1, a.size + 1)
    candidates = (target + np.cumsum(a)) / m
    upper = np.append(a[1:], np.inf)
    ok = (candidates > a) & (candidates <= upper)
    return float(candidates[np.argmax(ok)])


def _phi1(x):
    """(1 - exp(-x)) / x, accurate for small x."""
    return np.where(x < 1e-8, 1.0 - x / 2, -np.expm1(-x) / np.where(x == 0, 1, x))


def _phi2(x):
    """(x - 1 + exp(-x)) / x^2, accurate for small x (series below 1e-2)."""
    series = 0.5 - x / 6 + x * x / 24 - x ** 3 / 120
    safe = np.where(x < 1e-2, 1.0, x)
    return np.where(x < 1e-2, series, (safe + np.expm1(-safe)) / safe ** 2)


def prony_step(prony, dt):
    """alpha_i = exp(-dt / tau_i) and gamma_i = K_i tau_i (1 - alpha_i) / dt of each arm."""
    k = np.array([a[0] for a in prony], dtype=float)
    tau = np.array([a[1] for a in prony], dtype=float)
    alpha = np.exp(-dt / tau)
    return k, tau, alpha, k * tau * -np.expm1(-dt / tau) / dt


def roll_reference(z, dx, *, h, h_slope, rubber, mu, rolling, K, C, width, load, speed,
                   n_steps, record_step=None, prony=()):
    """Step 2 by the equations of MODEL.md; returns the same per-step dict as the kernel.

    Parameters
    ----------
    z : array [m]  road heights
    h, h_slope : arrays over the N_w slots  tire height [m] and h'(xi) [1]
    rubber : bool array over the road samples  True where the sample meets rubber
    mu : array  local friction coefficients
    rolling : bool  state per road sample (True) or per slot (``patch``)
    K, C, width, load, speed : rubber stiffness [N m-3], viscosity [N s m-3], tire width
        [m], load [N], speed [m s-1]
    n_steps : int  N_s, from ``Window.n_steps``
    record_step : int, optional
        Also return the element forces F_k [N] of that step as ``out["forces"]``.
    prony : sequence of (K_i [N m-3], tau_i [s])
        Maxwell arms of the generalised element (MODEL.md "Generalised tread rubber"),
        already shifted to the temperature; empty: the Kelvin-Voigt element.
    """
    z = np.asarray(z, dtype=float)
    mu = np.asarray(mu, dtype=float)
    n_w = h.size
    k_a = (n_w - 1) // 2
    dt = dx / speed
    beta = C / (C + K * dt)
    area = width * dx * (K + C / dt)
    w_slot = np.zeros(n_w)
    w_road = np.zeros(z.size)
    if len(prony):
        k_i, tau_i, alpha, gamma = prony_step(prony, dt)
        k_eff = K + C / dt + gamma.sum()
        area = width * dx * k_eff
        s_slot = np.zeros((n_w, k_i.size))
        s_road = np.zeros((z.size, k_i.size))
    out = {
        "crr": np.empty((mu.size, n_steps)),
        "delta": np.empty(n_steps),
        "load": np.empty(n_steps),
        "moment": np.empty(n_steps),
        "contact": np.empty(n_steps),
        "locked": np.empty((mu.size, n_steps), dtype=np.int64),
        "damped": np.empty(n_steps),
        "released": np.empty(n_steps),
        "stored": np.empty(n_steps),
        "slope": np.empty(n_steps),
    }
    if len(prony):
        out["arms"] = np.empty(n_steps)  # arm dissipation per unit area [J m-2]
        out["arms_stored"] = np.empty(n_steps)  # arm spring energy per unit area [J m-2]
    for n in range(n_steps):
        centre = k_a + 1 + n
        j = np.arange(centre - k_a, centre + k_a + 1)
        w_prev = w_road[j] if rolling else w_slot
        rub = rubber[j]
        if len(prony):
            s_prev = s_road[j] if rolling else s_slot
            w_free = ((C / dt + gamma.sum()) * w_prev - s_prev @ alpha) / k_eff
        else:
            w_free = beta * w_prev
        a = h - z[j] + w_free
        delta = solve_load_sorted(a[rub], load / area)
        g = delta - h + z[j]
        force = np.where(rub, area * np.maximum(0.0, g - w_free), 0.0)
        w_new = np.where(rub, np.maximum(g, w_free), 0.0)
        if rolling:
            w_road[j] = w_new
        else:
            w_slot = w_new
        if len(prony):
            s_new = np.where(rub[:, None], alpha * s_prev + gamma * (w_new - w_prev)[:, None],
                             0.0)
            if rolling:
                s_road[j] = s_new
            else:
                s_slot = s_new
            # each arm's dashpot: work in minus the change of its spring's energy, for w
            # linear in time over the step (MODEL.md "Generalised tread rubber")
            v = (w_new - w_prev)[:, None] / dt
            x = dt / tau_i
            # the integral of sigma_i over the step, written so that tau_i >> dt is exact
            impulse = s_prev * dt * _phi1(x) + k_i * v * dt * dt * _phi2(x)
            arm_work = np.where(rub[:, None], v * impulse, 0.0)
            spring = (s_new ** 2 - s_prev ** 2) / (2 * k_i)
            leaving = (s_new[0] ** 2 / (2 * k_i)).sum() if rolling else 0.0
            out["arms"][n] = (np.where(rub[:, None], arm_work - spring, 0.0).sum()
                              + (np.where(rub[:, None], 0.0, s_prev ** 2) / (2 * k_i)).sum()
                              + leaving)
            out["arms_stored"][n] = (s_new ** 2 / (2 * k_i)).sum()
        s = (z[j + 1] - z[j - 1]) / (2.0 * dx)
        # MODEL.md "Energy audit": the sums over the window the dissipation is built from
        out["damped"][n] = np.sum(np.where(rub, w_new - w_prev, 0.0) ** 2)
        leaving = w_new[0] ** 2 if rolling else 0.0  # sample j = c_n - k_a leaves
        out["released"][n] = np.sum(np.where(rub, 0.0, w_prev) ** 2) + leaving
        out["stored"][n] = np.sum(w_new ** 2)
        out["slope"][n] = np.sum(force * s) / load
        den = 1.0 - mu[None, :] * s[:, None]
        tangential = force[:, None] * (s[:, None] + mu[None, :]) / den
        locked = (force[:, None] > 0.0) & (den <= 0.0)
        crr = tangential.sum(axis=0) / load
        out["crr"][:, n] = np.where(locked.any(axis=0), np.nan, crr)
        out["locked"][:, n] = locked.sum(axis=0)
        out["delta"][n] = delta
        out["load"][n] = force.sum()
        out["moment"][n] = (force * h_slope).sum() / load
        out["contact"][n] = np.count_nonzero(force > 0.0) / np.count_nonzero(rub)
        if n == record_step:
            out["forces"] = force
    return out
