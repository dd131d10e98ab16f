"""Step 1 of the RRM: the static apparent contact on a smooth road (MODEL.md, "Step 1").

The undeformed tire section is h0(xi) = R - sqrt(R^2 - xi^2). The static indentation delta0
solves  l dx K_s sum_k max(0, delta0 - h0(k dx)) = W  over the integers k with |k dx| < R;
the left side is piecewise linear in delta0, so the root is found exactly. The half window
k_a is the largest k with h0(k dx) < delta0.

Step 1 only evaluates h0 on the slots it needs (a prefix grown by doubling until the
contact closes), so its memory and time follow the window, not R / dx; a window of more
than :data:`MAX_HALF_SLOTS` slots each side is refused with the fix named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError

# Largest half window k_a: 2 k_a + 1 = 2,097,153 slots. A cell costs at least N_w^2
# element-steps (its profile must be longer than two windows), so a window this wide is
# already hours of compute per cell and ~100 MB per work array.
MAX_HALF_SLOTS = 1 << 20
_FIRST_PREFIX = 4096  # slots of h0 evaluated before growing the prefix


@dataclass(frozen=True)
class Window:
    """The contact window of step 2.

    Attributes
    ----------
    half_slots : int
        k_a; the window holds the slots k = -k_a..k_a.
    delta0 : float
        Static indentation of step 1 [m]; NaN when the contact length was given.
    h : numpy.ndarray
        Tire surface height above its lowest point at each slot, h_k [m].
    h_slope : numpy.ndarray
        h'(xi_k) = xi_k / sqrt(R^2 - xi_k^2) for ``circle``, zeros for ``deformed`` [1].
    """

    half_slots: int
    delta0: float
    h: np.ndarray
    h_slope: np.ndarray

    @property
    def n_slots(self) -> int:
        """N_w = 2 k_a + 1."""
        return 2 * self.half_slots + 1

    def n_steps(self, n_samples: int) -> int:
        """N_s = M - 2 k_a - 2, the time steps on a profile of M samples (MODEL.md "Step 2")."""
        return n_samples - 2 * self.half_slots - 2


def undeformed_height(xi, radius):
    """h0(xi) = R - sqrt(R^2 - xi^2) [m], the undeformed tire above its lowest point."""
    xi = np.asarray(xi, dtype=float)
    return radius - np.sqrt(radius * radius - xi * xi)


def static_indentation(radius, width, load, K_static, dx):
    """Solve step 1 exactly: return (delta0 [m], k_a).

    Parameters
    ----------
    radius, width : float
        Tire radius R and width l [m].
    load : float
        Normal load W [N].
    K_static : float
        Stiffness K_s used for the static contact [N m-3].
    dx : float
        Profile spacing [m].

    Raises
    ------
    rrm_fast.errors.ParameterError
        The load flattens the whole tire section, or the contact needs more than
        :data:`MAX_HALF_SLOTS` slots each side.
    """
    k_max = _last_slot(radius, dx)  # largest k with k dx < R (None: beyond any window)
    target = load / (width * dx * K_static)
    # Active set {|k| <= i}: m_i = 2 i + 1 slots, S_i = sum of their h0, f = m_i d - S_i.
    # h0 is non-decreasing in k and the sums are running sums, so every value on a prefix
    # of the slots equals its value on the whole section: growing the prefix until the
    # contact closes gives the same delta0 and k_a as evaluating all R / dx slots.
    n = _FIRST_PREFIX if k_max is None else min(k_max + 1, _FIRST_PREFIX)
    while True:
        with np.errstate(invalid="ignore", over="ignore"):  # R^2 overflows: no root
            h = undeformed_height(np.arange(n) * dx, radius)
            m = 2.0 * np.arange(n) + 1.0
            s = 2.0 * np.cumsum(h) - h[0]
            f_next = m[:-1] * h[1:] - s[:-1]  # f at the next breakpoint, current set
            reach = np.nonzero(f_next >= target)[0]
        whole = k_max is not None and n == k_max + 1
        if reach.size:
            i = int(reach[0])
            delta0 = (target + s[i]) / m[i]
            if whole or h[-1] >= delta0:  # the prefix holds every slot with h0 < delta0
                break
        elif whole:
            raise ParameterError(
                f"load = {load!r} N flattens the whole tire section (radius = {radius!r} m, "
                f"width = {width!r} m, K_static = {K_static!r} N m-3): the static contact "
                "would reach beyond the tire. Lower the load or raise K_static."
            )
        if n > MAX_HALF_SLOTS:
            raise _too_wide(radius, width, load, K_static, dx, "")
        n = 2 * n if k_max is None else min(2 * n, k_max + 1)
    half_slots = int(np.count_nonzero(h < delta0)) - 1
    if half_slots > MAX_HALF_SLOTS:
        raise _too_wide(radius, width, load, K_static, dx, f"{2 * half_slots + 1} slots, ")
    return float(delta0), half_slots


def _too_wide(radius, width, load, K_static, dx, size):
    return ParameterError(
        f"the static contact (step 1) of radius = {radius!r} m, width = {width!r} m, "
        f"load = {load!r} N, K_static = {K_static!r} N m-3 at dx = {dx!r} m needs a window "
        f"of {size}more than the limit of {2 * MAX_HALF_SLOTS + 1} slots: use a coarser "
        "profile spacing dx, a smaller load or a stiffer K_static, or give contact_length."
    )


def _last_slot(radius, dx):
    """The largest k with k dx < R, or None when it is beyond any allowed window."""
    ratio = radius / dx
    if not ratio <= 4.0 * MAX_HALF_SLOTS:  # also NaN; the float product is exact below
        return None
    k_max = math.ceil(ratio) - 1
    while k_max >= 0 and k_max * dx >= radius:
        k_max -= 1
    return k_max


def contact_window(radius, width, load, K_static, dx, geometry="deformed", contact_length=None):
    """Build the step-2 window: from step 1, or from a given contact length L_c.

    With ``contact_length`` given, k_a = round(L_c / (2 dx)) and delta0 is NaN.
    """
    if contact_length is None:
        delta0, half_slots = static_indentation(radius, width, load, K_static, dx)
    else:
        delta0 = math.nan
        half = contact_length / (2.0 * dx) + 0.5
        if not half < MAX_HALF_SLOTS + 1:
            raise ParameterError(
                f"contact_length = {contact_length!r} m at dx = {dx!r} m gives a window of "
                f"more than {2 * MAX_HALF_SLOTS + 1} slots: use a coarser profile spacing dx "
                "or a shorter contact_length."
            )
        half_slots = int(math.floor(half))
        if half_slots * dx >= radius:  # (before h: beyond the tire its height is NaN)
            raise ParameterError(
                f"contact_length = {contact_length!r} m gives a half window k_a dx = "
                f"{half_slots * dx!r} m >= radius = {radius!r} m: the contact cannot reach "
                "beyond the tire. Give a contact_length below the tire diameter."
            )
    xi = np.arange(-half_slots, half_slots + 1) * dx
    if geometry == "circle":
        h = undeformed_height(xi, radius)
        h_slope = xi / np.sqrt(radius * radius - xi * xi)
    else:
        h = np.zeros_like(xi)
        h_slope = np.zeros_like(xi)
    return Window(half_slots, delta0, h, h_slope)
