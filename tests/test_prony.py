"""The generalised tread rubber (MODEL.md "Generalised tread rubber: Prony series and
temperature"): Maxwell arms in the kernel, their limits, the SLS cylinder, the shift laws,
the energy audit with arms and the Rubber presets.

Measured limits on the worked example (WS preset, dx = 0.05 mm, dt = 11.6 us), max
relative difference of the per-step crr and delta:
- one arm K_1, tau_1 = C_2 / K_1 (C_2 = 2e4) against Kelvin-Voigt with C + C_2: 7e-4 at
  K_1 = 1e10 (dt / tau_1 = 5.8; the error is alpha_1 = exp(-K_1 dt / C_2); 6e-3 in the
  first step's crr_moment), 2e-15 from K_1 = 1e11 on (alpha_1 = 6e-26);
- tau_1 -> infinity against K + K_1 (K_1 = 2e8): 1.6e-2 at tau = 1 s, 1.6e-4 at 1e2 s,
  1.6e-6 at 1e4 s, 1.6e-8 at 1e6 s (linear in dt / tau);
- tau_1 -> 0 (K_1 = 1e9) against no arm: 3.5e-3 at tau = 1e-2 dt, 3.5e-5 at 1e-4 dt,
  3.5e-7 at 1e-6 dt (linear in tau / dt).
The SLS cylinder (C = 0, k_a = 119) agrees with tests/sls_analytic.py to 3e-5 .. 2e-4.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import rrm_fast
from rrm_fast import ParameterError, RRMError
from rrm_fast.model import (arms_for, batch_groups, batch_steps, compute, prepare, run,
                            run_batch)
from rrm_fast.rubber import GENERIC_TREAD, RUBBERS, WLF, WS_KV, Arrhenius, Rubber

from helpers import raises
from model_cases import DX
from sls_analytic import sls_cylinder_crr
from test_batch import assert_same_result, assert_same_steps
from test_energy import smooth_road
from test_worked_example import CASES

ARMS = [(1e8, 1e-5), (5e8, 3e-4)]
STEP_KEYS = ("crr", "delta", "load", "moment", "contact", "damped", "released", "stored",
             "slope")


# --- prony=None and [] are today's model, bit for bit -------------------------------------

@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("empty", [None, [], ()])
def test_no_arms_is_todays_model_exactly(sine, ws, case, empty):
    kw = dict(ws, mu_loc=(0.0, 1e-3), **CASES[case][0])
    want = compute(sine, DX, timeseries=True, **kw)
    got = compute(sine, DX, timeseries=True, prony=empty, **kw)
    assert_same_result(got, want, case)
    assert prepare(sine, DX, prony=empty, **kw).arms is None
    # a shift law at its reference temperature changes nothing either
    got = compute(sine, DX, timeseries=True, prony=empty, wlf=(8.86, 101.6, 293.15),
                  temperature=293.15, **kw)
    assert_same_result(got, want, case)


def test_no_arms_batch_still_bit_identical(sine, ws):
    setups = [prepare(sine, DX, prony=[], **dict(ws, mu_loc=(0.0, 1e-3), C=ws["C"] * c))
              for c in (0.0, 0.5, 1.0, 2.0, 3.0, 4.0)]
    for got, s in zip(run_batch(setups, keep_steps=True), setups):
        assert_same_result(got, run(s, keep_steps=True))


# --- kernel against the numpy version -----------------------------------------------------

@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), kinematics=st.sampled_from(["patch", "rolling"]),
       geometry=st.sampled_from(["deformed", "circle"]), grooves=st.booleans(),
       n_arms=st.integers(1, 3), damping=st.sampled_from([0.0, 1.0]))
def test_arms_kernel_matches_the_numpy_version(seed, kinematics, geometry, grooves, n_arms,
                                               damping):
    rng = np.random.default_rng(seed)
    dx = float(rng.uniform(1e-4, 3e-4))
    K, speed = float(10 ** rng.uniform(7.5, 9)), float(rng.uniform(1, 30))
    dt = dx / speed
    half = int(rng.integers(4, 25))
    # tau from 1e-3 dt to 1e3 dt (the warm-up, 5 tau / dt steps, bounds the upper end)
    prony = [(float(K * 10 ** rng.uniform(-1, 1)), float(dt * 10 ** rng.uniform(-3, 3)))
             for _ in range(n_arms)]
    params = dict(radius=float(rng.uniform(0.05, 0.3)), width=0.1, speed=speed, K=K,
                  C=damping * K * dt * float(rng.uniform(0.5, 3)),
                  load=float(rng.uniform(10, 2000)), contact_length=2 * half * dx,
                  mu_loc=[0.0] + list(rng.uniform(0, 0.05, int(rng.integers(1, 12)))),
                  kinematics=kinematics,
                  geometry=geometry, prony=prony)
    if grooves:
        params.update(groove_pitch=dx * int(rng.integers(5, 15)), groove_width=dx)
    tau_max = max(t for _, t in prony)
    n = 3 * (2 * half + 1) + int(5 * max(params["C"] / K, tau_max) / dt) + 50
    z = smooth_road(rng, n, dx, float(10 ** rng.uniform(-5, -3.5)), corr=5 * dx)
    try:
        fast = compute(z, dx, timeseries=True, **params)
    except RRMError:
        assume(False)
    slow = compute(z, dx, timeseries=True, engine="numpy", **params)
    for key in STEP_KEYS + ("arms", "arms_stored", "dissipated", "stored_energy"):
        scale = np.nanmax(np.abs(slow.steps[key]))
        if key == "arms":  # a difference of nearly equal work and spring terms
            scale = max(scale, np.abs(slow.steps["arms_stored"]).max())
        np.testing.assert_allclose(fast.steps[key], slow.steps[key], rtol=1e-9,
                                   atol=1e-9 * scale + 1e-300, err_msg=key)
    np.testing.assert_array_equal(fast.steps["locked"], slow.steps["locked"])
    for name in ("crr", "crr_std", "crr_dissipation"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-9,
                                   atol=1e-12, err_msg=name)
    assert fast.n_warm == slow.n_warm


# --- limits ---------------------------------------------------------------------------------

def _steps(z, **kw):
    return run(prepare(z, DX, **kw), keep_steps=True).steps


def _close(got, want, rel, keys=("crr", "delta", "moment", "load")):
    for key in keys:
        scale = np.abs(want[key]).max()
        np.testing.assert_allclose(got[key], want[key], rtol=0, atol=rel * scale + 1e-300,
                                   err_msg=key)


def test_stiff_fast_arm_is_a_dashpot(sine, ws):
    """K_1 -> inf, tau_1 = C_2 / K_1: Kelvin-Voigt with C + C_2 (alpha_1 = exp(-K_1 dt / C_2))."""
    C2 = 2e4
    kw = dict(ws, mu_loc=[0.0, 1e-3], geometry="circle")
    want = _steps(sine, **dict(kw, C=ws["C"] + C2))
    _close(_steps(sine, **dict(kw, prony=[(1e10, C2 / 1e10)])), want, 1e-2)
    _close(_steps(sine, **dict(kw, prony=[(1e11, C2 / 1e11)])), want, 1e-12)


@pytest.mark.parametrize("kinematics", ["patch", "rolling"])
def test_slow_arm_is_a_spring(sine, ws, kinematics):
    """tau_1 -> inf adds K_1 to K (n_warm would outgrow the road: the arm set by hand)."""
    K1 = 2e8
    kw = dict(ws, mu_loc=[0.0, 1e-3], kinematics=kinematics, K_static=ws["K"])
    want = _steps(sine, **dict(kw, K=ws["K"] + K1))
    setup = prepare(sine, DX, **kw)
    for tau, rel in ((1e4, 1e-5), (1e8, 1e-9)):
        arms = arms_for([(K1, tau)], K=ws["K"], C=ws["C"], dx=DX, speed=ws["speed"])
        s = dataclasses.replace(setup, arms=arms, area=ws["width"] * DX * arms.k_eff)
        got = run(s, keep_steps=True).steps
        _close(got, want, rel)
        np.testing.assert_array_equal(got["contact"], want["contact"])


def test_vanishing_arm_is_removed(sine, ws):
    kw = dict(ws, mu_loc=[0.0, 1e-3], kinematics="rolling")
    want = _steps(sine, **kw)
    dt = DX / ws["speed"]
    _close(_steps(sine, **dict(kw, prony=[(1e9, 1e-6 * dt)])), want, 1e-6)
    _close(_steps(sine, **dict(kw, prony=[(1e9, 1e-9 * dt)])), want, 1e-9)


def _cylinder(K1_over_K, zeta, **extra):
    R, width, W, K, V = 0.3, 0.06, 130.67, 3e8, 4.31
    a0 = (3 * R * (W / width) / (2 * K)) ** (1 / 3)
    dx = a0 / 120
    tau = zeta * a0 / V
    kw = dict(radius=R, width=width, load=W, speed=V, K=K, C=0.0, mu_loc=[0.0, 1e-3],
              kinematics="rolling", geometry="circle", prony=[(K1_over_K * K, tau)], **extra)
    k_a = compute(np.zeros(4000), dx, **dict(kw, prony=None)).half_slots
    n = 4 * (2 * k_a + 1) + math.ceil(5 * tau * V / dx) + 10
    r = compute(np.zeros(n), dx, **kw)
    return r, sls_cylinder_crr(R, W / width, K, K1_over_K * K, tau, V)[0]


@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@pytest.mark.parametrize("K1_over_K, zeta", [(1.0, 0.3), (1.0, 1.0), (3.0, 0.3), (0.3, 3.0)])
def test_rolling_circle_matches_sls_cylinder(K1_over_K, zeta):
    r, want = _cylinder(K1_over_K, zeta)
    assert r.half_slots >= 100
    assert r.crr_moment == pytest.approx(want, rel=0.015)
    assert r.crr[0] == pytest.approx(0.0, abs=1e-15)
    # energy audit with arms: what the asymmetric pressure works, the arms dissipate
    assert r.crr_dissipation[0] == pytest.approx(r.crr_moment, rel=0.01)
    assert r.crr_dissipation[1] - r.crr_dissipation[0] == pytest.approx(1e-3, rel=1e-9)


@pytest.mark.parametrize("kinematics, geometry", [("patch", "deformed"), ("rolling", "circle")])
def test_pure_springs_dissipate_nothing(ws, kinematics, geometry):
    """C = 0, mu = 0, arms with tau -> inf: an elastic tread (set by hand, as above)."""
    z = smooth_road(np.random.default_rng(3), 3000, DX, 1e-4)
    kw = dict(ws, C=0.0, mu_loc=[0.0], kinematics=kinematics, geometry=geometry)
    setup = prepare(z, DX, **kw)
    arms = arms_for([(1e8, 1e9), (3e8, 1e10)], K=ws["K"], C=0.0, dx=DX, speed=ws["speed"])
    setup = dataclasses.replace(setup, arms=arms, area=ws["width"] * DX * arms.k_eff)
    r = run(setup, keep_steps=True)
    viscous = compute(z, DX, **dict(kw, C=ws["C"]))
    assert abs(r.crr_dissipation[0]) < 1e-6 * viscous.crr_dissipation[0]
    assert r.steps["stored_energy"].max() > 0.0


# --- temperature ----------------------------------------------------------------------------

@pytest.mark.parametrize("law", ["wlf", "arrhenius"])
def test_reference_temperature_changes_nothing(sine, ws, law):
    shift = {"wlf": (8.86, 101.6, 300.0), "arrhenius": (1.5e5, 300.0)}[law]
    kw = dict(ws, mu_loc=[0.0, 1e-3], prony=ARMS)
    want = compute(sine, DX, timeseries=True, **kw)
    assert_same_result(compute(sine, DX, timeseries=True, temperature=300.0, **{law: shift},
                               **kw), want)
    assert_same_result(compute(sine, DX, timeseries=True, **{law: shift}, **kw), want)


@pytest.mark.parametrize("law, T", [("wlf", 310.0), ("wlf", 290.0), ("arrhenius", 297.0), ("arrhenius", 310.0)])
def test_temperature_shifts_c_and_every_tau(sine, ws, law, T):
    shift = {"wlf": WLF(8.86, 101.6, 300.0), "arrhenius": Arrhenius(1.5e5, 300.0)}[law]
    a_t = 10 ** shift.log10_shift(T)
    kw = dict(ws, mu_loc=[0.0, 1e-3])
    ds = rrm_fast.simulate(sine, DX, temperature=T, prony=ARMS, **{law: shift}, **kw)
    want = rrm_fast.simulate(sine, DX, **dict(kw, C=ws["C"] * a_t,
                                              prony=[(k, t * a_t) for k, t in ARMS]))
    for name in ("crr", "crr_std", "crr_dissipation", "crr_moment", "delta_mean"):
        np.testing.assert_allclose(ds[name], want[name], rtol=1e-12, atol=1e-18)
    assert ds.attrs["shift_factor"] == pytest.approx(a_t, rel=1e-15)
    assert ds.attrs["temperature"] == T and ds.attrs["C"] == pytest.approx(ws["C"] * a_t)
    assert ds.attrs["n_warm"] == want.attrs["n_warm"]


def test_rubber_validation(sine, ws):
    kw = dict(ws, mu_loc=0.0)
    with raises(ParameterError, "temperature = 300.0 K needs a shift law"):
        prepare(sine, DX, temperature=300.0, prony=ARMS, **kw)
    with raises(ParameterError, "one shift law"):
        prepare(sine, DX, temperature=300.0, wlf=(8.86, 101.6, 300.0),
                arrhenius=(1e5, 300.0), **kw)
    with raises(ParameterError, r"wlf = \(1, 2\): give 3 finite numbers"):
        prepare(sine, DX, wlf=(1, 2), **kw)
    with raises(ParameterError, r"temperature must be > 0 and finite \[K\], e.g. 293.15 or"):
        prepare(sine, DX, temperature=-3.0, wlf=(8.86, 101.6, 300.0), **kw)
    with raises(ParameterError, r"prony\[0\]"):
        prepare(sine, DX, prony=[(1e8, 0.0)], **kw)
    with raises(ParameterError, "WLF singularity"):
        prepare(sine, DX, temperature=150.0, wlf=(8.86, 101.6, 300.0), **kw)
    with raises(ParameterError, "not a preset"):
        prepare(sine, DX, rubber="nope", **kw)
    with raises(RRMError, "slowest Maxwell arm"):
        prepare(sine, DX, prony=[(1e8, 1e6)], **kw)


def test_warm_up_follows_the_slowest_arm(sine, ws):
    dt = DX / ws["speed"]
    s = prepare(sine, DX, prony=[(1e8, 40 * dt), (1e8, 1e-3 * dt)], **dict(ws, mu_loc=0.0))
    assert s.n_warm == s.window.n_slots + 200
    assert s.area == pytest.approx(ws["width"] * DX * s.arms.k_eff, rel=1e-15)


# --- presets, batches -----------------------------------------------------------------------

def test_rubber_presets_feed_simulate(sine, ws):
    kw = {k: v for k, v in ws.items() if k not in ("K", "C")}
    ds = rrm_fast.simulate(sine, DX, rubber="ws_kv", **dict(kw, mu_loc=[0.0, 1e-3]))
    want = rrm_fast.simulate(sine, DX, **dict(ws, mu_loc=[0.0, 1e-3]))
    np.testing.assert_array_equal(ds["crr"], want["crr"])
    T = 293.15
    ds = rrm_fast.simulate(sine, DX, rubber=GENERIC_TREAD, temperature=T,
                           **dict(kw, mu_loc=[0.0, 1e-3]))
    want = rrm_fast.simulate(sine, DX, **dict(kw, mu_loc=[0.0, 1e-3],
                                              **GENERIC_TREAD.kwargs(T)))
    np.testing.assert_array_equal(ds["crr"], want["crr"])
    assert ds.attrs["wlf"] == [8.86, 101.6, 273.15] and len(ds.attrs["prony_K"]) == 9
    # explicit arguments win over the compound's
    ds = rrm_fast.simulate(sine, DX, rubber=WS_KV, C=0.0, **dict(kw, mu_loc=0.0))
    assert ds.attrs["C"] == 0.0
    assert rrm_fast.RUBBERS is RUBBERS and rrm_fast.Rubber is Rubber


def test_batches_with_arms_equal_one_cell(sine, ws):
    setups = [prepare(sine, DX, **dict(ws, mu_loc=(0.0, 1e-3), C=ws["C"] * c, prony=ARMS))
              for c in (0.0, 0.5, 1.0, 2.0, 3.0)]
    setups.append(prepare(sine, DX, **dict(ws, mu_loc=(0.0, 1e-3))))
    groups = batch_groups(setups)
    assert groups == [[0, 1, 2, 3, 4], [5]]  # arms never share a batch with Kelvin-Voigt
    for steps, s in zip(batch_steps(setups[:5]), setups[:5]):
        assert_same_steps(steps, run(s, keep_steps=True).steps)
    for got, s in zip(run_batch(setups, keep_steps=True), setups):
        assert_same_result(got, run(s, keep_steps=True))
