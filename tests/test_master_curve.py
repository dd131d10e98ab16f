"""Rubber.from_master_curve (pyvisco, the `visco` extra) and Rubber.complex_stiffness.

MODEL.md "From a DMA master curve": a tread of depth h maps a Prony fit of E*(omega) to the
element as K = E_inf / h, K_i = E_i / h, the same tau_i, C = 0. The fit tests need pyvisco
(in the test extra; skipped where it is not installed); the rest need nothing extra.
"""

import math
import sys

import numpy as np
import pytest

from rrm_fast import ParameterError
from rrm_fast.errors import MissingDependencyError
from rrm_fast.rubber import WLF, Rubber

from helpers import raises

# A known compound as a material: equilibrium modulus and four Maxwell terms [Pa, s]
E_INF = 3.0e6
TERMS = ((2.0e7, 1e-6), (5.0e6, 1e-4), (3.0e6, 1e-2), (1.0e6, 1.0))
H = 0.01  # tread depth [m]
FREQ = np.geomspace(1e-3, 1e8, 56)  # [Hz], two decades beyond the terms each side


def moduli(f, terms=TERMS):
    """E', E'' [Pa] of the known compound, written out (not through the code under test)."""
    w = 2.0 * np.pi * f
    stor = E_INF + sum(e * (w * t) ** 2 / (1.0 + (w * t) ** 2) for e, t in terms)
    loss = sum(e * (w * t) / (1.0 + (w * t) ** 2) for e, t in terms)
    return stor, loss


def test_complex_stiffness_is_the_element_in_harmonic_compression():
    r = Rubber("x", "test", K=3e8, C=2e3, prony=[(1e9, 1e-4), (5e8, 1e-2)],
               shift=WLF(8.86, 101.6, 273.15))
    w = np.geomspace(1e-2, 1e9, 12)
    k = r.complex_stiffness(w)
    want_re = 3e8 + sum(ki * (w * t) ** 2 / (1 + (w * t) ** 2) for ki, t in r.prony)
    want_im = 2e3 * w + sum(ki * w * t / (1 + (w * t) ** 2) for ki, t in r.prony)
    np.testing.assert_allclose(k.real, want_re, rtol=1e-13)
    np.testing.assert_allclose(k.imag, want_im, rtol=1e-13)
    assert r.complex_stiffness(1e-12).real == pytest.approx(3e8, rel=1e-12)  # long time: K
    assert r.complex_stiffness(1e14).real == pytest.approx(1.8e9, rel=1e-9)  # + every K_i
    # temperature moves the spectrum along omega: K*(omega; T) = K*(a_T omega; T_ref)
    a = r.shift_factor(300.0)
    np.testing.assert_allclose(r.complex_stiffness(w, temperature=300.0),
                               r.complex_stiffness(a * w), rtol=1e-13)


def test_a_curve_made_from_known_prony_terms_is_fitted_back():
    pytest.importorskip("pyvisco")
    stor, loss = moduli(FREQ)
    r = Rubber.from_master_curve(frequency=FREQ, storage=stor, loss=loss, T_ref=293.15,
                                 thickness=H, wlf=(8.86, 101.6), name="known")
    fit = r.complex_stiffness(2 * np.pi * FREQ) * H
    np.testing.assert_allclose(fit.real, stor, rtol=0.01)
    np.testing.assert_allclose(fit.imag, loss, rtol=0.03)
    # the layer mapping: K = E_inf / h, K_i = E_i / h (the arms' sum: E_0 - E_inf)
    assert r.K == pytest.approx(E_INF / H, rel=0.01)
    assert sum(k for k, _ in r.prony) == pytest.approx(sum(e for e, _ in TERMS) / H, rel=0.01)
    assert r.C == 0.0 and all(k > 0 and t > 0 for k, t in r.prony)
    assert r.shift == WLF(8.86, 101.6, 293.15) and r.name == "known"
    assert "pyvisco" in r.description and "misfit" in r.description
    taus = [t for _, t in r.prony]
    assert taus == sorted(taus)
    # negligible terms dropped: fewer arms, the same curve to the kept terms' accuracy
    lean = Rubber.from_master_curve(frequency=FREQ, storage=stor, loss=loss, T_ref=293.15,
                                    thickness=H, min_weight=1e-3)
    assert 4 <= len(lean.prony) < len(r.prony)
    fit = lean.complex_stiffness(2 * np.pi * FREQ) * H
    np.testing.assert_allclose(fit.real, stor, rtol=0.01)
    np.testing.assert_allclose(fit.imag, loss, rtol=0.03)
    # given as angular frequencies, the same fit
    by_omega = Rubber.from_master_curve(omega=2 * np.pi * FREQ, storage=stor, loss=loss,
                                        T_ref=293.15, thickness=H)
    np.testing.assert_allclose(by_omega.prony, r.prony, rtol=1e-9)
    assert by_omega.shift is None


def test_the_fitted_compound_rolls():
    pytest.importorskip("pyvisco")
    import rrm_fast

    f = np.geomspace(1.0, 1e8, 25)  # the three fast terms: a warm-up of ~100 steps at 80 degC
    stor, loss = moduli(f, TERMS[:3])
    r = Rubber.from_master_curve(frequency=f[::-1], storage=stor[::-1], loss=loss[::-1],
                                 T_ref=293.15, thickness=H, wlf=(8.86, 101.6))
    dx = 1e-4
    z = 0.2e-3 * np.sin(2 * np.pi * np.arange(1200) * dx / 5e-3)
    ds = rrm_fast.simulate(z, dx, radius=0.029, width=0.06, load=392 / 3, speed=4.31,
                           mu_loc=0.0, rubber=r, temperature=353.15)
    assert math.isfinite(ds.crr.item()) and ds.attrs["prony_K"] == [k for k, _ in r.prony]


def test_without_pyvisco_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyvisco", None)  # import pyvisco -> ImportError
    stor, loss = moduli(FREQ)
    with raises(MissingDependencyError, r'pip install -e "\.\[visco\]" in the rrm_fast folder'):
        Rubber.from_master_curve(frequency=FREQ, storage=stor, loss=loss, T_ref=293.15,
                                 thickness=H)
    assert issubclass(MissingDependencyError, ImportError)


def test_invalid_curves_are_refused():
    pytest.importorskip("pyvisco")
    stor, loss = moduli(FREQ)
    kw = dict(storage=stor, loss=loss, T_ref=293.15, thickness=H)
    with raises(ParameterError, "one of the two"):
        Rubber.from_master_curve(frequency=FREQ, omega=FREQ, **kw)
    with raises(ParameterError, "loss has 55 values for 56 frequencies"):
        Rubber.from_master_curve(frequency=FREQ, **dict(kw, loss=loss[1:]))
    with raises(ParameterError, r"storage\[3\] = -1.0"):
        Rubber.from_master_curve(frequency=FREQ, **dict(kw, storage=np.where(
            np.arange(56) == 3, -1.0, stor)))
    with raises(ParameterError, "thickness = 0"):
        Rubber.from_master_curve(frequency=FREQ, **dict(kw, thickness=0))
    with raises(ParameterError, "at least a decade"):
        Rubber.from_master_curve(frequency=np.linspace(1, 2, 56), **kw)
    with raises(ParameterError, "must be the same"):
        Rubber.from_master_curve(frequency=FREQ, wlf=WLF(8.86, 101.6, 273.15), **kw)
