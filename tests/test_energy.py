"""MODEL.md "Energy audit and error bars": crr_dissipation, the energy time series, crr_sem."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import rrm_fast
from rrm_fast.errors import RRMError
from rrm_fast.kernel import MAX_BLOCKS, series_averages
from rrm_fast.model import (averages_of, averaging_range, compute, energy_steps, prepare,
                            run)

from helpers import assert_only_the_audit_left_out, warns
from model_cases import DX
from test_properties import kelvin_voigt_cylinder

AUDIT = ("damped", "released", "stored", "slope")


def smooth_road(rng, n, dx, rms, corr=1e-3):
    """Gaussian road with a Gaussian correlation of length ``corr`` [m] (one spectrum)."""
    half = int(3 * corr / dx)
    kernel = np.exp(-0.5 * (np.arange(-half, half + 1) * dx / (corr / 2)) ** 2)
    z = np.convolve(rng.normal(size=n + 2 * half), kernel, mode="valid")
    return z * rms / math.sqrt(np.sum(kernel ** 2))


@pytest.mark.filterwarnings("ignore::rrm_fast.RRMWarning")
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), kinematics=st.sampled_from(["patch", "rolling"]),
       geometry=st.sampled_from(["deformed", "circle"]), grooves=st.booleans(),
       damping=st.sampled_from([0.0, 0.5, 3.0]))
def test_energy_terms_match_the_numpy_version(seed, kinematics, geometry, grooves, damping):
    rng = np.random.default_rng(seed)
    dx = float(rng.uniform(1e-4, 3e-4))
    K, speed = float(10 ** rng.uniform(7.5, 9)), float(rng.uniform(1, 30))
    half = int(rng.integers(4, 25))
    params = dict(radius=float(rng.uniform(0.05, 0.3)), width=0.1, speed=speed, K=K,
                  C=damping * K * dx / speed * float(rng.uniform(1, 5)),
                  load=float(rng.uniform(10, 2000)), contact_length=2 * half * dx,
                  mu_loc=[0.0, float(rng.uniform(0, 0.05))], kinematics=kinematics,
                  geometry=geometry)
    if grooves:
        params.update(groove_pitch=dx * int(rng.integers(5, 15)), groove_width=dx)
    n = 8 * (2 * half + 1) + int(5 * params["C"] * speed / (K * dx)) + 50
    z = smooth_road(rng, n, dx, float(10 ** rng.uniform(-5, -3.5)), corr=5 * dx)
    try:
        fast = compute(z, dx, timeseries=True, **params)
    except RRMError:
        assume(False)
    slow = compute(z, dx, timeseries=True, engine="numpy", **params)
    for key in AUDIT:
        scale = np.abs(slow.steps[key]).max()
        np.testing.assert_allclose(fast.steps[key], slow.steps[key], rtol=1e-9,
                                   atol=1e-9 * scale + 1e-300, err_msg=key)
    np.testing.assert_allclose(fast.crr_dissipation, slow.crr_dissipation, rtol=1e-9,
                               atol=1e-12)
    np.testing.assert_allclose(fast.crr_sem, slow.crr_sem, rtol=1e-7, atol=1e-12)


def test_energy_terms_by_hand(ws):
    """The four sums of one step, written out for a flat road after the first step."""
    setup = prepare(np.zeros(2000), DX, **dict(ws, mu_loc=0.0, kinematics="rolling"))
    steps = run(setup, keep_steps=True).steps
    k = setup.window
    w_first = steps["delta"][0] - k.h  # every slot meets its sample at step 0, w_prev = 0
    assert steps["damped"][0] == pytest.approx(np.sum(w_first ** 2), rel=1e-12)
    assert steps["stored"][0] == pytest.approx(np.sum(w_first ** 2), rel=1e-12)
    # the element leaving after step 0 is the one on sample c_0 - k_a = 1
    assert steps["released"][0] == pytest.approx(w_first[0] ** 2, rel=1e-12)
    assert steps["slope"][0] == 0.0
    dissipated, stored = energy_steps(setup, steps)
    p = setup.params
    dt = DX / p["speed"]
    e = p["width"] * DX
    want = e * p["C"] / dt * steps["damped"][0] + \
        e * p["K"] * p["C"] / (2 * p["C"] + p["K"] * dt) * steps["released"][0]
    assert dissipated[0] == pytest.approx(want, rel=1e-12)
    assert stored[0] == pytest.approx(0.5 * e * p["K"] * steps["stored"][0], rel=1e-12)


@pytest.mark.parametrize("per_a0", [102, 200])  # samples per half contact: k_a ~ 100, 200
@pytest.mark.parametrize("zeta0", [0.1, 0.3, 1.0, 3.0])
def test_flat_rolling_circle_dissipation_is_the_moment(zeta0, per_a0):
    """Energy conservation: what the asymmetric pressure works, the dampers dissipate."""
    R, width, W, K, V = 0.3, 0.06, 130.67, 3e8, 4.31
    a0 = (3 * R * (W / width) / (2 * K)) ** (1 / 3)
    dx = a0 / per_a0
    C = K * zeta0 * a0 / V
    kw = dict(radius=R, width=width, load=W, speed=V, K=K, C=C, mu_loc=[0.0, 1e-3],
              kinematics="rolling", geometry="circle")
    k_a = compute(np.zeros(4000), dx, **dict(kw, C=0.0)).half_slots
    n = 4 * (2 * k_a + 1) + math.ceil(5 * C * V / (K * dx)) + 10
    r = compute(np.zeros(n), dx, **kw)
    assert r.half_slots >= 100
    assert r.crr_dissipation[0] == pytest.approx(r.crr_moment, rel=0.01)
    want = kelvin_voigt_cylinder(R, W / width, K, C, V)
    assert r.crr_dissipation[0] == pytest.approx(want, rel=0.015)
    # friction adds mu on a flat road (all normal force, sliding dx per step)
    assert r.crr_dissipation[1] - r.crr_dissipation[0] == pytest.approx(1e-3, rel=1e-9)


@pytest.mark.parametrize("kinematics", ["patch", "rolling"])
@pytest.mark.parametrize("geometry", ["deformed", "circle"])
def test_no_damping_no_friction_dissipates_nothing(ws, kinematics, geometry):
    z = smooth_road(np.random.default_rng(3), 3000, DX, 1e-4)
    r = compute(z, DX, timeseries=True, **dict(ws, C=0.0, mu_loc=[0.0, 1e-3],
                                               kinematics=kinematics, geometry=geometry))
    assert r.crr_dissipation[0] == 0.0
    assert np.all(r.steps["dissipated"] == 0.0)
    assert r.crr_dissipation[1] > 0.0  # friction alone


def test_patch_on_a_flat_road_dissipates_mu(ws):
    r = compute(np.zeros(3000), DX, **dict(ws, mu_loc=[0.0, 1e-2]))
    np.testing.assert_allclose(r.crr_dissipation, [0.0, 1e-2], atol=1e-15)


def test_dissipation_is_independent_of_offset_and_positive_with_damping(ws):
    z = smooth_road(np.random.default_rng(5), 4000, DX, 1e-4)
    a = compute(z, DX, **dict(ws, mu_loc=[0.0]))
    b = compute(z + 0.3, DX, **dict(ws, mu_loc=[0.0]))
    assert a.crr_dissipation[0] == pytest.approx(b.crr_dissipation[0], rel=1e-6)
    assert a.crr_dissipation[0] > 0.0


def test_timeseries_carry_the_energies(ws, sine):
    ds = rrm_fast.simulate(sine, DX, timeseries=True, **dict(ws, mu_loc=[0.0]))
    assert ds.energy_t.attrs["units"] == "J" and ds.dissipation_t.attrs["units"] == "J"
    assert (ds.energy_t > 0).all() and (ds.dissipation_t >= 0).all()
    n0 = ds.attrs["n_warm"]
    mean = float(ds.dissipation_t[n0:].mean()) / (ws["load"] * DX)
    friction = float(ds.crr[0]) - float(ds.crr[0])  # mu = 0
    assert float(ds.crr_dissipation[0]) == pytest.approx(mean + friction, rel=1e-12)


def test_averages_and_batch_sem_by_hand():
    x = np.array([[0.0, 1.0, 3.0, 2.0, 2.0, 5.0, 7.0, 100.0]])  # one warm-up step
    locked = np.zeros(x.shape, dtype=np.int64)
    locked[0, 0] = 4  # in the warm-up: not counted
    locked[0, 6] = 2
    delta = np.array([1.0, 0.0, 2.0, 1.0, 1.0, 3.0, 0.0, 5.0])
    steps = {"crr": x, "locked": locked, "delta": delta}
    dx = 0.5
    # blocks of 2 from step 1: sums 4, 4, 12 (the last step dropped); delta before the
    # first (step 0) and at each block's last step (2, 4, 6): 1, 2, 1, 0, so the blocks
    # of X_n = Crr_n + (delta_n - delta_(n-1)) / dx have means (4 + 2) / 2, (4 - 2) / 2,
    # (12 - 2) / 2
    crr, std, sem, n_locked, mean = averages_of(series_averages(steps, (1, 2, 3)), 1, 7, 2, 3,
                                                dx)
    assert crr[0] == pytest.approx(120 / 7, rel=1e-15)
    assert std[0] == pytest.approx(np.std(x[0, 1:]), rel=1e-14)
    ends = math.sqrt(2) * np.std([1, 2, 1, 0], ddof=1) / (7 * dx)
    assert sem[0] == pytest.approx(math.hypot(np.std([3, 1, 5], ddof=1) / math.sqrt(3), ends),
                                   rel=1e-15)
    assert n_locked[0] == 2 and mean["delta"] == pytest.approx(12 / 7, rel=1e-15)
    assert mean["load"] == 0.0
    # one block of 4: no error bar; the mean is still over all seven steps
    crr, _, sem, _, _ = averages_of(series_averages(steps, (1, 4, 1)), 1, 7, 4, 1, dx)
    assert np.isnan(sem[0]) and crr[0] == pytest.approx(120 / 7, rel=1e-15)


def test_averaging_range_fits_the_kernels_fixed_row():
    """Every range the model can ask for fits the MAX_BLOCKS block sums of a row."""
    for n_warm in (1, 2, 7, 100, 3000):
        for n_avg in (1, 15, 16, 17, 31, 32, 47, 255, 256, 257, 4095, 10**6 + 7):
            n0, block, n_blocks = averaging_range(n_warm, n_warm + n_avg)
            assert n0 == n_warm and block >= max(n_warm, 1)
            assert 0 <= n_blocks <= MAX_BLOCKS and n_blocks * block <= n_avg
            assert n_blocks == n_avg // block  # complete blocks only
            if n_avg >= 16 * n_warm and n_avg >= 16:
                assert block == n_avg // 16 and 16 <= n_blocks <= MAX_BLOCKS


def test_too_short_for_an_error_bar_warns(ws, sine):
    with warns(rrm_fast.RRMWarning, "crr_sem is undefined"):
        r = compute(sine[:900], DX, **dict(ws, mu_loc=0.0))
    assert np.isnan(r.crr_sem[0]) and np.isfinite(r.crr[0])


@pytest.mark.parametrize("kinematics, seed", [("patch", 2026), ("rolling", 7)])
def test_crr_sem_is_calibrated(ws, kinematics, seed):
    """The spread of mean Crr over 20 roads of one spectrum is what crr_sem says.

    In ``rolling`` plain batch means of Crr_n gave 4x the spread here (0.27): the load's
    work on the tire's vertical motion telescopes (MODEL.md).
    """
    rng = np.random.default_rng(seed)
    means, sems = [], []
    for _ in range(20):
        z = smooth_road(rng, 8000, DX, 2e-4)
        r = compute(z, DX, **dict(ws, mu_loc=1e-3, kinematics=kinematics))
        means.append(r.crr[0])
        sems.append(r.crr_sem[0])
    ratio = np.std(means, ddof=1) / math.sqrt(np.mean(np.square(sems)))
    assert 1 / 1.5 < ratio < 1.5, ratio


@pytest.mark.parametrize("kinematics", ["patch", "rolling"])
def test_simulate_without_the_audit_leaves_its_variables_out(ws, sine, kinematics):
    kw = dict(ws, kinematics=kinematics, mu_loc=[0.0, 0.01], timeseries=True)
    assert_only_the_audit_left_out(rrm_fast.simulate(sine, DX, **kw),
                                   rrm_fast.simulate(sine, DX, audit=False, **kw))
