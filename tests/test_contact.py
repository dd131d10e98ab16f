"""Step 1: the static apparent contact, and the window built from it or from L_c."""

import math

import numpy as np
import pytest

from rrm_fast.contact import contact_window, static_indentation, undeformed_height


@pytest.mark.parametrize("radius,load,dx", [(0.029, 392 / 3, 5e-5), (0.3, 4000.0, 1e-4),
                                            (0.05, 10.0, 2e-4)])
def test_static_indentation_solves_the_load_balance(radius, load, dx):
    width, K = 0.06, 3e8
    delta0, k_a = static_indentation(radius, width, load, K, dx)
    k = np.arange(-math.ceil(radius / dx), math.ceil(radius / dx) + 1)
    k = k[np.abs(k * dx) < radius]
    h0 = undeformed_height(k * dx, radius)
    assert width * dx * K * np.maximum(0.0, delta0 - h0).sum() == pytest.approx(load, rel=1e-12)
    # k_a is the largest k with h0(k dx) < delta0
    assert undeformed_height(k_a * dx, radius) < delta0 <= undeformed_height((k_a + 1) * dx, radius)


def test_worked_example_step1():
    delta0, k_a = static_indentation(0.029, 0.06, 392 / 3, 3e8, 5e-5)
    assert delta0 == pytest.approx(8.017345908662e-04, rel=1e-12)
    assert k_a == 135


def test_contact_length_rounds_half_up():
    # L_c / (2 dx) = 2.5 -> 3 (floor(x + 0.5)), 2.4 -> 2
    assert contact_window(10.0, 0.06, 100, 3e8, 1.0, contact_length=5.0).half_slots == 3
    assert contact_window(10.0, 0.06, 100, 3e8, 1.0, contact_length=4.8).half_slots == 2
    w = contact_window(0.3, 0.06, 100, 3e8, 1e-3, contact_length=0.012)
    assert w.half_slots == 6 and math.isnan(w.delta0)


def test_geometries():
    deformed = contact_window(0.029, 0.06, 392 / 3, 3e8, 5e-5, geometry="deformed")
    circle = contact_window(0.029, 0.06, 392 / 3, 3e8, 5e-5, geometry="circle")
    assert deformed.n_slots == circle.n_slots == 271
    assert not deformed.h.any() and not deformed.h_slope.any()
    xi = np.arange(-135, 136) * 5e-5
    np.testing.assert_allclose(circle.h, 0.029 - np.sqrt(0.029**2 - xi**2))
    np.testing.assert_allclose(circle.h_slope, xi / np.sqrt(0.029**2 - xi**2))
    assert circle.h[135] == 0.0 and circle.h_slope[-1] > 0  # k > 0 is ahead


def _window_or_error(dx, params):
    from rrm_fast import RRMError
    from rrm_fast.model import window_for

    try:
        w = window_for(dx, **params)
    except RRMError as exc:
        return str(exc)
    return (w.half_slots, repr(w.delta0), w.h.tobytes(), w.h_slope.tobytes())


WINDOW_CELL = {"radius": 0.029, "width": 0.06, "load": 130.67, "K": 3e8, "K_static": None,
               "geometry": "circle", "contact_length": None}


@pytest.mark.parametrize("given", [{}, {"K_static": 2e8}, {"contact_length": 4e-3},
                                   {"K_static": 2e8, "contact_length": 4e-3},
                                   {"geometry": "deformed", "contact_length": 4e-3}])
def test_the_window_key_holds_what_step_1_reads_and_nothing_else(given):
    """A parameter window_inputs names changes the window or its error (and the key) when
    it is doubled (the radius cut to 1/20: under a given contact_length and the deformed
    geometry it enters only the check that the contact stays within the tire); one it
    does not name leaves both as they were. K_static = K is the same window as K_static
    not given, and has the same key."""
    from rrm_fast.model import window_inputs, window_key

    dx = 1e-4
    base = dict(WINDOW_CELL, **given)
    reads = window_inputs(base["K_static"], base["contact_length"])
    for name in ("radius", "width", "load", "K", "K_static", "contact_length"):
        if base[name] is None:
            continue
        other = dict(base, **{name: (0.05 if name == "radius" else 2.0) * base[name]})
        same_key = window_key(dx, other) == window_key(dx, base)
        assert same_key == (name not in reads), name
        assert (_window_or_error(dx, other) == _window_or_error(dx, base)) == same_key, name
    if base["K_static"] is None and base["contact_length"] is None:
        named = dict(base, K_static=base["K"])
        assert window_key(dx, named) == window_key(dx, base)
        assert _window_or_error(dx, named) == _window_or_error(dx, base)
