"""A rigid cylinder rolling on a standard-linear-solid Winkler layer, by quadrature.

The independent solution the generalised element is checked against (MODEL.md
"Generalised tread rubber"): per unit area p = K w + sigma with d sigma/dt + sigma/tau =
K_1 dw/dt; a material point enters the contact at the front x = a with w = sigma = 0 and
is compressed to w = h0(a) - h0(x) as the cylinder passes (x = a - V t); it separates where
p first reaches zero. The hereditary integral is evaluated on a fine grid in s = a - x
(exact for w linear between grid points), the front a is found so that the load per unit
width is W / l, and Crr = (int p h0'(x) dx) / (W / l).
"""

import math

import numpy as np
from scipy.optimize import brentq


def _load_and_moment(a, R, K, K1, tau, V, n=20000):
    s = np.linspace(0.0, 2.0 * a, 2 * n + 1)
    x = a - s
    h0 = R - np.sqrt(R * R - x * x)
    w = (R - math.sqrt(R * R - a * a)) - h0
    ds = s[1] - s[0]
    alpha = math.exp(-ds / (V * tau))
    gamma = K1 * (V * tau / ds) * (1.0 - alpha)
    sigma = np.empty_like(s)
    sigma[0] = 0.0
    dw = np.diff(w)
    for k in range(dw.size):
        sigma[k + 1] = alpha * sigma[k] + gamma * dw[k]
    p = K * w + sigma
    rear = np.flatnonzero(p[1:] <= 0.0)
    end = rear[0] + 1 if rear.size else p.size - 1
    # the zero crossing between end - 1 and end, linearly
    f = p[end - 1] / (p[end - 1] - p[end]) if p[end] < 0 else 1.0
    pk = p[:end + 1].copy()
    xk = x[:end + 1].copy()
    xk[end] = x[end - 1] + f * (x[end] - x[end - 1])
    pk[end] = 0.0
    slope = xk / np.sqrt(R * R - xk * xk)
    load = np.trapezoid(pk, -xk)
    moment = np.trapezoid(pk * slope, -xk)
    return load, moment


def sls_cylinder_crr(R, load_per_width, K, K1, tau, V):
    """Crr of the rigid cylinder on the SLS layer, and the contact front a [m]."""
    a = brentq(lambda a: _load_and_moment(a, R, K, K1, tau, V)[0] - load_per_width,
               1e-6, 0.5 * R, xtol=1e-12)
    load, moment = _load_and_moment(a, R, K, K1, tau, V)
    return moment / load, a
