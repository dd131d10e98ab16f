"""The areal (3-D) model: reductions to the 1-D model, the kernel against the numpy
version, load balance and the row shares (MODEL.md "Areal (3-D) model")."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rrm_fast
from rrm_fast import ParameterError, ProfileError, RRMWarning
from rrm_fast.areal import (check_shear, compute_areal, prepare_areal, release_weights,
                            run_areal, run_areal_kernel, simulate_areal)
from rrm_fast.model import compute

from helpers import assert_only_the_audit_left_out, raises
from model_cases import sine_profile

DX = 5e-5
MU = (0.0, 1e-3)
CASES = [("patch", "deformed", {}), ("rolling", "deformed", {}), ("patch", "circle", {}),
         ("rolling", "circle", {}),
         ("patch", "deformed", dict(groove_pitch=4e-3, groove_width=1e-3)),
         ("rolling", "circle", dict(C=0.0))]
CASE_IDS = [f"{k}-{g}" + ("-" + "-".join(e) if e else "") for k, g, e in CASES]


@pytest.fixture(scope="module", autouse=True)
def compiled_areal():
    """Compile (or load) both areal loops once, outside any hypothesis deadline."""
    z = np.tile(sine_profile(800, dx=2e-4), (2, 1))
    for G in (0.0, 1e4):
        compute_areal(z, 2e-4, G=G, **rrm_fast.WS_CONE.kwargs())


def small_case(seed, n_rows, n=260, amplitude=3e-4):
    """A random areal road for the numpy comparisons: short, coarse, a small window."""
    rng = np.random.default_rng(seed)
    z = amplitude * rng.standard_normal((n_rows, n))
    # a little smoothing along x so that the contact is not all single-sample peaks
    return (z + np.roll(z, 1, axis=1) + np.roll(z, -1, axis=1)) / 3.0


def small_kwargs(kinematics, geometry, grooves, C=1e4, mu=MU):
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=mu, kinematics=kinematics, geometry=geometry, C=C,
                                 contact_length=4.2e-3)
    if grooves:
        kw.update(groove_pitch=2e-3, groove_width=4e-4)
    return kw


def rel(a, b):
    """Largest relative difference (0 where both are 0; NaN equal to NaN)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    both_nan = np.isnan(a) & np.isnan(b)
    scale = np.maximum(np.abs(b), np.finfo(float).tiny)
    d = np.where(both_nan | (a == b), 0.0, np.abs(a - b) / scale)
    return float(np.max(d)) if d.size else 0.0


# --- reductions to the 1-D model -------------------------------------------------------------

@pytest.mark.parametrize("kinematics, geometry, extra", CASES, ids=CASE_IDS)
@pytest.mark.parametrize("G", [0.0, 1e2, 1e4, 1e6])
def test_identical_rows_give_the_1d_result(kinematics, geometry, extra, G):
    """No transverse gradient: every G gives the 1-D result (MODEL.md, Properties)."""
    z = sine_profile()
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=MU, kinematics=kinematics, geometry=geometry, **extra)
    line = compute(z, DX, **kw)
    for n_rows in (1, 4):
        areal = compute_areal(np.tile(z, (n_rows, 1)), DX, G=G, **kw)
        for name in ("crr", "crr_std", "crr_moment", "contact_fraction", "delta_mean"):
            assert rel(getattr(areal, name), getattr(line, name)) <= 1e-12, (name, n_rows)
        # the energy audit too, on its own scale (it is ~0 where C = 0)
        scale = max(np.max(np.abs(line.crr_dissipation)), np.max(line.crr_std))
        assert np.max(np.abs(areal.crr_dissipation - line.crr_dissipation)) <= 1e-12 * scale
        assert (areal.n_warm, areal.n_avg, areal.half_slots) == (line.n_warm, line.n_avg,
                                                                   line.half_slots)
        np.testing.assert_allclose(areal.load_row, kw["load"] / n_rows, rtol=1e-12)


def test_one_row_is_the_1d_model_for_any_G():
    z = sine_profile()
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=MU, kinematics="rolling", geometry="circle")
    line = compute(z, DX, **kw)
    areal = compute_areal(z[None, :], DX, G=1e5, **kw)
    assert rel(areal.crr, line.crr) <= 1e-12
    assert areal.G == 1e5 and prepare_areal(z[None, :], DX, G=1e5, **kw).gamma == 0.0


# --- the kernel against the plainly written numpy version (G = 0) ------------------------------

@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n_rows=st.integers(1, 4),
       kinematics=st.sampled_from(["patch", "rolling"]),
       geometry=st.sampled_from(["deformed", "circle"]), grooves=st.booleans(),
       C=st.sampled_from([0.0, 1e3, 1e4]))
def test_uncoupled_kernel_matches_numpy(seed, n_rows, kinematics, geometry, grooves, C):
    z = small_case(seed, n_rows)
    kw = small_kwargs(kinematics, geometry, grooves, C=C, mu=(0.0, 1e-3, 0.05))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RRMWarning)  # the small window warns
        setup = prepare_areal(z, 2e-4, **kw)
        fast = run_areal(setup, keep_steps=True)
        slow = run_areal(setup, keep_steps=True, engine="numpy")
    for name in ("crr_std", "load_row", "contact_fraction", "delta_mean", "locked_steps"):
        assert rel(getattr(fast, name), getattr(slow, name)) <= 1e-9, name
    # Crr-like means can cancel to ~0 (C = 0, mu = 0): their scale is the per-step Crr
    scale = np.nanmax(slow.crr_std)
    for name in ("crr", "crr_row", "crr_moment", "crr_dissipation"):
        a, b = getattr(fast, name), getattr(slow, name)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * scale, err_msg=name)
    for key in ("crr", "delta", "load", "moment", "contact", "damped", "released", "stored",
                "slope"):
        a, b = fast.steps[key], slow.steps[key]
        assert np.nanmax(np.abs(a - b)) <= 1e-9 * max(np.nanmax(np.abs(b)), 1e-300), key


def test_wedge_lock_makes_every_row_share_nan():
    z = small_case(3, 3, amplitude=2e-3)
    kw = small_kwargs("patch", "deformed", False, mu=(0.0, 0.8))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RRMWarning)
        res = compute_areal(z, 2e-4, **kw)
    assert res.locked_steps[1] > 0 and np.isnan(res.crr[1])
    assert np.isnan(res.crr_row[:, 1]).all() and np.isfinite(res.crr_row[:, 0]).all()
    assert res.status.tolist() == [0, 1]


# --- load balance and the row shares ---------------------------------------------------------

@pytest.mark.parametrize("G", [0.0, 3e3])
@pytest.mark.parametrize("kinematics, geometry, extra", CASES[:5], ids=CASE_IDS[:5])
def test_load_balance_every_step_and_row_shares(kinematics, geometry, extra, G):
    rng = np.random.default_rng(11)
    base = sine_profile(2400)
    z = base + 1e-4 * rng.standard_normal((5, base.size))
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=(0.0, 1e-3, 0.01), kinematics=kinematics,
                                 geometry=geometry, **extra)
    res = compute_areal(z, DX, G=G, timeseries=True, **kw)
    W = kw["load"]
    np.testing.assert_allclose(res.steps["load"], W, rtol=1e-9)
    np.testing.assert_allclose(res.crr_row.sum(axis=0), res.crr, rtol=1e-12, atol=1e-15)
    assert res.load_row.sum() == pytest.approx(W, rel=1e-12)
    # rows on different roads carry different loads
    assert np.ptp(res.load_row) > 1e-3 * W


def test_rows_share_the_load_by_their_height():
    """A raised row carries more load; in full contact the shear layer adds exactly
    e gamma (L w) to each element, and delta does not move (L sums to zero)."""
    z = np.tile(sine_profile(3000), (3, 1))
    raise_by = 2e-5
    z[1] += raise_by
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=1e-3)
    res = compute_areal(z, DX, **kw)
    assert res.load_row[1] > res.load_row[0] == pytest.approx(res.load_row[2], rel=1e-12)
    G = 1e5
    coupled = compute_areal(z, DX, G=G, **kw)
    assert res.contact_fraction == coupled.contact_fraction == 1.0
    setup = prepare_areal(z, DX, G=G, **kw)
    # w = g in every element: (L w) = 2 raise_by in the raised row, -raise_by beside it
    shift = setup.element * setup.gamma * 2 * raise_by * setup.line.window.n_slots
    np.testing.assert_allclose(coupled.load_row - res.load_row,
                               [-shift / 2, shift, -shift / 2], rtol=1e-9)
    assert coupled.delta_mean == pytest.approx(res.delta_mean, rel=1e-12)


# --- G = 0 exactly, and the shear layer's continuity --------------------------------------------

@pytest.mark.parametrize("kinematics, geometry, extra", CASES, ids=CASE_IDS)
def test_lcp_loop_at_G0_is_the_water_fill(kinematics, geometry, extra):
    """The coupled time loop with gamma = 0 reproduces the uncoupled loop (MODEL.md)."""
    z = sine_profile(2400) + 1e-4 * np.random.default_rng(2).standard_normal((3, 2400))
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=MU, kinematics=kinematics, geometry=geometry, **extra)
    s = prepare_areal(z, DX, **kw)
    line, w = s.line, s.line.window
    args = (s.z, w.h, w.h_slope, line.void, line.mu, line.dx, line.rolling, line.beta,
            line.load, w.delta0, s.n_steps, line.n_warm)
    opts = dict(area=s.area, k_e=s.k_e, gamma=0.0, element=s.element,
                omega=np.eye(s.n_rows), shear_ratio=0.0)
    fill = run_areal_kernel(*args, **opts)
    lcp = run_areal_kernel(*args, lcp=True, check=True, **opts)
    for key in ("crr", "delta", "load", "moment", "contact", "damped", "released", "stored",
                "slope", "crr_row_sum", "load_row_sum"):
        scale = max(np.nanmax(np.abs(fill[key])), 1e-300)
        assert np.nanmax(np.abs(lcp[key] - fill[key])) <= 1e-12 * scale, key
    assert max(lcp["tension"].max(), lcp["penetration"].max(),
               lcp["complementarity"].max()) <= 1e-9


def test_crr_moves_continuously_from_the_uncoupled_value():
    rng = np.random.default_rng(5)
    z = 2e-4 * rng.standard_normal((6, 3000))
    z = (z + np.roll(z, 1, axis=1) + np.roll(z, -1, axis=1)) / 3.0
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=1e-3)
    crr0 = compute_areal(z, DX, **kw).crr[0]
    gaps = [abs(compute_areal(z, DX, G=G, **kw).crr[0] - crr0) for G in (1e-3, 1e-1, 10.0, 1e3)]
    assert gaps[0] <= 1e-6 * abs(crr0)
    assert gaps[0] < gaps[1] < gaps[2] < gaps[3]
    # about linear in G near 0
    assert gaps[1] / gaps[0] == pytest.approx(100.0, rel=0.2)


def test_release_weights_are_the_discrete_free_relaxation():
    """Omega reproduces the damper work of a column relaxing freely step after step."""
    n, K, C, dt, gam = 5, 3e8, 1e4, 1.2e-5, 4e8
    w0 = np.array([3e-4, 1e-4, 0.0, 2e-4, 5e-4])
    from rrm_fast.areal import path_laplacian
    k_e = K + C / dt
    M = k_e * np.eye(n) + gam * path_laplacian(n)
    w, damped = w0.copy(), 0.0
    for _ in range(4000):
        w_new = np.linalg.solve(M, C / dt * w)
        damped += C / dt * np.sum((w_new - w) ** 2)
        w = w_new
    omega = release_weights(n, K, C, dt, gam)
    assert K * C / (2 * C + K * dt) * (w0 @ omega @ w0) == pytest.approx(damped, rel=1e-10)
    np.testing.assert_allclose(release_weights(n, K, C, dt, 0.0), np.eye(n), atol=1e-15)


# --- validation ------------------------------------------------------------------------------

@pytest.mark.parametrize("G, match", [(-1.0, "must be >= 0"), (math.nan, "must be >= 0"),
                                      ("1e4", "not a number"), (True, "not a number")])
def test_bad_G_is_refused(G, match):
    with raises(ParameterError, match=f"G = .* {match}"):
        check_shear(G)
    with raises(ParameterError, match="N m-1"):
        simulate_areal(np.zeros((2, 4000)), DX, G=G, **rrm_fast.WS_CONE.kwargs())


@pytest.mark.parametrize("z, match", [
    (np.zeros(4000), "2-D array \\(n_rows, M\\)"),
    (np.zeros((2, 2)), "at least one row and far more than 3"),
    (np.where(np.arange(8000).reshape(2, 4000) == 4100, np.nan, 0.0), "row 1, index 100"),
])
def test_bad_heights_are_refused(z, match):
    with raises(ProfileError, match=match):
        simulate_areal(z, DX, **rrm_fast.WS_CONE.kwargs())


def test_parameters_are_checked_by_the_1d_rules():
    with raises(ParameterError, match="K = -1"):
        simulate_areal(np.zeros((2, 4000)), DX, **rrm_fast.WS_CONE.kwargs(K=-1))
    with raises(ProfileError, match="needs at least"):
        simulate_areal(np.zeros((2, 300)), DX, **rrm_fast.WS_CONE.kwargs())


# --- the Dataset -----------------------------------------------------------------------------

def test_dataset_has_the_1d_variables_and_the_row_shares():
    z = np.tile(sine_profile(3000), (4, 1))
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=MU)
    ds = simulate_areal(z, DX, G=1e4, timeseries=True, **kw)
    ref = rrm_fast.simulate(z[0], DX, timeseries=True, **kw)
    assert set(ref.data_vars) <= set(ds.data_vars)
    assert ds["crr_row"].dims == ("row", "mu_loc") and ds["load_row"].dims == ("row",)
    assert ds["load_row"].attrs["units"] == "N" and ds["crr_row"].attrs["units"] == "1"
    np.testing.assert_allclose(ds["y"], [-0.0225, -0.0075, 0.0075, 0.0225])
    assert ds.attrs["n_rows"] == 4 and ds.attrs["G"] == 1e4
    assert ds.attrs["row_width"] == pytest.approx(0.015)
    for name in ("crr", "crr_std", "crr_moment", "contact_fraction", "delta_mean"):
        np.testing.assert_allclose(ds[name], ref[name], rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(ds["crr_t"], ref["crr_t"], rtol=1e-9, atol=1e-15)
    for key, value in ref.attrs.items():
        assert ds.attrs[key] == (1e4 if key == "G" else value), key


def test_simulate_dispatches_an_areal_z_and_refuses_shear_on_a_line():
    z = np.tile(sine_profile(3000), (2, 1))
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=MU)
    a = rrm_fast.simulate(z, DX, **kw)
    b = simulate_areal(z, DX, **kw)
    assert "crr_row" in a and np.array_equal(a.crr.values, b.crr.values)
    with pytest.raises(rrm_fast.ParameterError, match="couples the rows"):
        rrm_fast.simulate(z[0], DX, G=1e3, **kw)
    with pytest.raises(rrm_fast.ParameterError, match="Kelvin-Voigt"):
        rrm_fast.simulate(z, DX, prony=[(1e9, 1e-4)], **kw)


def test_a_profile_refuses_shear_on_every_path():
    """G > 0 on a 1-D profile is an error, also on the sweep's pre-checked path."""
    from rrm_fast.model import prepare

    kw = rrm_fast.WS_CONE.kwargs(mu_loc=MU)
    for checked in (False, True):
        with pytest.raises(rrm_fast.ParameterError, match="couples the rows"):
            prepare(sine_profile(3000), DX, checked=checked, G=1e3, **kw)


# --- the energy audit ----------------------------------------------------------------------

@pytest.mark.parametrize("G", [0.0, 1e3])
@pytest.mark.parametrize("kinematics", ["patch", "rolling"])
def test_simulate_without_the_audit_leaves_its_variables_out(kinematics, G):
    """audit=False on an areal z keeps the 1-D contract (MODEL.md "Energy audit")."""
    rng = np.random.default_rng(4)
    z = sine_profile(3000) + 1e-4 * rng.standard_normal((3, 3000))
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=MU, kinematics=kinematics, timeseries=True, G=G)
    assert_only_the_audit_left_out(rrm_fast.simulate(z, DX, **kw),
                                   rrm_fast.simulate(z, DX, audit=False, **kw))
    result = compute_areal(z, DX, audit=False, G=G, **rrm_fast.WS_CONE.kwargs())
    assert result.crr_dissipation is None
    with pytest.raises(ParameterError, match="audit = 'no'"):
        simulate_areal(z, DX, audit="no", **rrm_fast.WS_CONE.kwargs())


@pytest.mark.parametrize("engine", ["kernel", "numpy"])
@pytest.mark.parametrize("G", [0.0, 1e3])
@pytest.mark.parametrize("kinematics", ["patch", "rolling"])
@pytest.mark.parametrize("geometry", ["deformed", "circle"])
def test_elastic_dissipation_is_exactly_zero_at_mu_zero(kinematics, geometry, G, engine):
    """C = 0, mu = 0: crr_dissipation = 0 exactly (MODEL.md, Properties), wherever 0 stands
    in mu_loc: S_n is summed as Crr_n(0) is."""
    rng = np.random.default_rng(8)
    if engine == "numpy":
        z, dx, kw = small_case(8, 3), 2e-4, small_kwargs(kinematics, geometry, True, C=0.0)
    else:
        z, dx = sine_profile() + 1e-4 * rng.standard_normal((3, 4000)), DX
        kw = rrm_fast.WS_CONE.kwargs(kinematics=kinematics, geometry=geometry, C=0.0)
    mus = ([0.0, 1e-3], [1e-3, 0.05, 0.0], [0.1, 0.0, 0.2, 0.3, 1e-3])
    for mu in mus if engine == "kernel" else mus[:2]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RRMWarning)  # the small window warns
            res = compute_areal(z, dx, G=G, engine=engine, **dict(kw, mu_loc=mu))
        assert res.crr_dissipation[mu.index(0.0)] == 0.0, mu
    if engine == "kernel":  # the case of the report, through the Dataset
        ds = rrm_fast.WS_CONE.simulate(z, DX, C=0.0, mu_loc=[0, 1e-3], G=G,
                                       kinematics=kinematics, geometry=geometry)
        assert ds.crr_dissipation.values[0] == 0.0
