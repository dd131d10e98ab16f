"""The shear layer's contact problem (MODEL.md "Areal", G > 0): each step's LCP against a
dense solver that enumerates the contact sets, complementarity at every step of the time
loop, and the coupled kernel against the numpy version."""

import itertools
import warnings
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rrm_fast
from rrm_fast import RRMWarning
from rrm_fast.areal import (_affine_column, _affine_rows, compute_areal, lcp_step,
                            lcp_step_reference, path_laplacian, prepare_areal, run_areal)
from rrm_fast.reference import solve_load_sorted

K_E = 3e8 + 1e4 / 1.16e-5  # K + C / dt of the WS preset at dx = 5e-5 [N m-3]


def dense_enumeration(b, wf, k_e, gamma, target):
    """The step LCP with the load balance, by trying every contact set (small cases only).

    For a contact set S the conditions are linear in (w, delta): w = delta + b on S,
    (M w)_i = k_e w_free_i off S (no pressure), and the pressures on S sum to k_e target
    (e sum p = W). The solution is the one set whose pressures are >= 0 and whose free
    elements do not penetrate. Returns (delta, w, p) shaped like b, and how many sets
    qualified.

    Every row is written in metres, the pressure rows divided by k_e (M / k_e = I +
    (gamma / k_e) L): with the rows of M as they are (k_e ~ 1e9 N m-3 beside the rows
    w - delta = b of the contact set) the system's condition number was ~2e9, and
    delta, a small difference of heights ~1e-4 m, came out wrong by up to 1e-5 relative
    (NOTES.md, "Areal LCP against the dense enumeration").
    """
    n_rows, n_cols = b.shape
    n = n_rows * n_cols
    M = np.kron(np.eye(n_cols), np.eye(n_rows) + (gamma / k_e) * path_laplacian(n_rows))
    bf, wff = b.T.ravel(), wf.T.ravel()  # column after column, as M
    found = []
    scale_w = np.abs(bf).max() + np.abs(wff).max() + target
    for size in range(1, n + 1):
        for S in itertools.combinations(range(n), size):
            contact = np.zeros(n, bool)
            contact[list(S)] = True
            A = np.zeros((n + 1, n + 1))
            rhs = np.zeros(n + 1)
            for i in range(n):
                if contact[i]:
                    A[i, i], A[i, n], rhs[i] = 1.0, -1.0, bf[i]
                else:
                    A[i, :n], rhs[i] = M[i], wff[i]
            A[n, :n] = M[contact].sum(axis=0)
            rhs[n] = target + wff[contact].sum()
            try:
                x = np.linalg.solve(A, rhs)
            except np.linalg.LinAlgError:
                continue
            w, d = x[:n], x[n]
            p = M @ w - wff  # pressure / k_e [m]
            gap = w - (d + bf)
            if (p[contact] >= -1e-10 * scale_w).all() and (gap[~contact] >= -1e-10 * scale_w).all():
                found.append((d, w, np.where(contact, k_e * p, 0.0)))
    d, w, p = found[0]
    shape = (n_cols, n_rows)
    return d, w.reshape(shape).T, p.reshape(shape).T, len(found)


problems = st.builds(
    lambda seed, n_rows, n_cols, ratio, load: (seed, n_rows, n_cols, ratio, load),
    st.integers(0, 2**31 - 1), st.integers(2, 4), st.integers(1, 3),
    st.sampled_from([1e-3, 0.1, 1.0, 30.0]), st.floats(0.05, 3.0))


def make_problem(seed, n_rows, n_cols, ratio, load):
    rng = np.random.default_rng(seed)
    b = 1e-4 * rng.standard_normal((n_rows, n_cols))
    wf = np.where(rng.random((n_rows, n_cols)) < 0.5, 0.0,
                  1e-4 * np.abs(rng.standard_normal((n_rows, n_cols))))
    gamma = ratio * K_E
    target = load * 1e-4 * n_rows * n_cols
    return b, wf, gamma, target


# --- one step ----------------------------------------------------------------------------

def test_the_seed_185_draw_now_agrees_to_rounding():
    """seed 185, 4 rows x 3 columns, gamma / K_e = 1e-3: the unscaled enumeration was off
    by 7e-6 in delta (an ill-conditioned solve); the step LCP satisfied every condition."""
    b, wf, gamma, target = make_problem(185, 4, 3, 1e-3, 0.15)
    d, w, p, _ = lcp_step(b, wf, k_e=K_E, gamma=gamma, target=target)
    d_ref, w_ref, p_ref, n_found = dense_enumeration(b, wf, K_E, gamma, target)
    assert n_found == 1
    assert d == pytest.approx(d_ref, rel=1e-12)
    np.testing.assert_allclose(w, w_ref, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(p, p_ref, rtol=1e-11, atol=1e-12 * K_E * target / b.size)


@settings(max_examples=30, deadline=None)
@given(problem=problems)
def test_step_lcp_matches_the_dense_enumeration(problem):
    b, wf, gamma, target = make_problem(*problem)
    d, w, p, _ = lcp_step(b, wf, k_e=K_E, gamma=gamma, target=target)
    d_ref, w_ref, p_ref, n_found = dense_enumeration(b, wf, K_E, gamma, target)
    assert n_found >= 1
    assert d == pytest.approx(d_ref, rel=1e-9, abs=1e-9 * 1e-4)
    np.testing.assert_allclose(w, w_ref, rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(p, p_ref, rtol=1e-9, atol=1e-9 * K_E * target / b.size)
    # and the bisection version of the numpy module agrees
    d2, w2, p2 = lcp_step_reference(b, wf, k_e=K_E, gamma=gamma, target=target)
    assert d2 == pytest.approx(d_ref, rel=1e-9, abs=1e-13)
    np.testing.assert_allclose(w2, w_ref, rtol=1e-9, atol=1e-13)


@settings(max_examples=30, deadline=None)
@given(problem=problems, start_seed=st.integers(0, 1000), d_start=st.floats(-1e-3, 1e-3))
def test_any_warm_start_reaches_the_same_solution(problem, start_seed, d_start):
    """The previous step's sets are only a start: the repair and its fallback are exact."""
    b, wf, gamma, target = make_problem(*problem)
    d0, w0, p0, _ = lcp_step(b, wf, k_e=K_E, gamma=gamma, target=target)
    free = np.random.default_rng(start_seed).random(b.shape) < 0.5
    d, w, p, _ = lcp_step(b, wf, k_e=K_E, gamma=gamma, target=target, delta_start=d_start,
                          free=free)
    assert d == pytest.approx(d0, rel=1e-10, abs=1e-15)
    np.testing.assert_allclose(w, w0, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(p, p0, rtol=1e-9, atol=1e-12 * K_E * target / b.size)


def test_gamma_zero_is_the_water_fill():
    rng = np.random.default_rng(4)
    b = 1e-4 * rng.standard_normal((5, 40))
    wf = np.abs(1e-4 * rng.standard_normal((5, 40))) * (rng.random((5, 40)) < 0.6)
    target = 2e-3
    d, w, p, _ = lcp_step(b, wf, k_e=K_E, gamma=0.0, target=target)
    # MODEL.md Eq. 3 with a = w_free - b: sum max(0, delta - a) = target
    assert d == pytest.approx(solve_load_sorted((wf - b).ravel(), target), rel=1e-13)
    np.testing.assert_allclose(w, np.maximum(d + b, wf), rtol=1e-13)
    np.testing.assert_allclose(p, K_E * np.maximum(0.0, d + b - wf), rtol=1e-12,
                               atol=1e-12 * K_E * target / b.size)


def test_void_columns_take_no_part():
    rng = np.random.default_rng(8)
    b = 1e-4 * rng.standard_normal((3, 6))
    wf = np.zeros((3, 6))
    rubber = np.array([True, False, True, True, False, True])
    d, w, p, _ = lcp_step(b, wf, k_e=K_E, gamma=0.5 * K_E, target=1e-4, rubber=rubber)
    d_ref, w_ref, p_ref, _ = dense_enumeration(b[:, rubber], wf[:, rubber], K_E, 0.5 * K_E,
                                               1e-4)
    assert d == pytest.approx(d_ref, rel=1e-10)
    np.testing.assert_allclose(w[:, rubber], w_ref, rtol=1e-9, atol=1e-15)
    assert not w[:, ~rubber].any() and not p[:, ~rubber].any()


def test_batched_and_single_column_solves_are_the_same_operations():
    rng = np.random.default_rng(1)
    shape = (7, 33)
    b, wf = rng.standard_normal(shape), np.abs(rng.standard_normal(shape))
    free = (rng.random(shape) < 0.4).astype(np.uint8)
    rows = [np.zeros(shape) for _ in range(7)]
    cols = [np.zeros(shape) for _ in range(7)]
    _affine_rows(b, wf, free, 2.0, 0.7, *rows)
    for c in range(shape[1]):
        _affine_column(c, b, wf, free, 2.0, 0.7, *cols)
    for x, y in zip(rows[:4], cols[:4]):
        np.testing.assert_array_equal(x, y)


# --- every step of the time loop ---------------------------------------------------------

def random_surface(seed, n_rows, n, amplitude=2.5e-4):
    rng = np.random.default_rng(seed)
    z = amplitude * rng.standard_normal((n_rows, n))
    return (z + np.roll(z, 1, axis=1) + np.roll(z, -1, axis=1)) / 3.0


@pytest.mark.parametrize("kinematics", ["patch", "rolling"])
@pytest.mark.parametrize("geometry", ["deformed", "circle"])
@pytest.mark.parametrize("grooves", [False, True])
def test_complementarity_and_load_balance_at_every_step(kinematics, geometry, grooves):
    z = random_surface(zlib.crc32(f"{kinematics}{geometry}{grooves}".encode()), 6, 2400)
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=(0.0, 1e-3), kinematics=kinematics,
                                 geometry=geometry)
    if grooves:
        kw.update(groove_pitch=3e-3, groove_width=0.5e-3)
    for G in (1e2, 1e4, 1e6):
        res = compute_areal(z, 5e-5, G=G, timeseries=True, check_lcp=True, **kw)
        s = res.steps
        assert s["tension"].max() <= 1e-9, G
        assert s["penetration"].max() <= 1e-9, G
        assert s["complementarity"].max() <= 1e-9, G
        np.testing.assert_allclose(s["load"], kw["load"], rtol=1e-9)
        np.testing.assert_allclose(res.crr_row.sum(axis=0), res.crr, rtol=1e-12, atol=1e-15)
        assert 1.0 <= s["newton"].mean() < 4.0


@pytest.mark.parametrize("kinematics, geometry, grooves, C", [
    ("patch", "deformed", False, 1e4), ("patch", "circle", True, 1e4),
    ("rolling", "deformed", True, 1e4), ("rolling", "circle", False, 1e4),
    ("patch", "deformed", True, 0.0)])
def test_coupled_kernel_matches_numpy(kinematics, geometry, grooves, C):
    z = random_surface(7, 3, 200, amplitude=3e-4)
    kw = rrm_fast.WS_CONE.kwargs(mu_loc=(0.0, 1e-3), kinematics=kinematics,
                                 geometry=geometry, C=C, contact_length=3.4e-3)
    if grooves:
        kw.update(groove_pitch=2e-3, groove_width=4e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RRMWarning)  # the small window warns
        setup = prepare_areal(z, 2e-4, G=5e3, **kw)
        fast = run_areal(setup, keep_steps=True)
        slow = run_areal(setup, keep_steps=True, engine="numpy")
    scale = np.nanmax(slow.crr_std)
    for name in ("crr", "crr_row", "crr_moment", "crr_dissipation"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-9,
                                   atol=1e-9 * scale, err_msg=name)
    for name in ("crr_std", "load_row", "contact_fraction", "delta_mean"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-9,
                                   err_msg=name)
    for key in ("delta", "load", "moment", "contact", "damped", "released", "stored", "slope"):
        a, b = fast.steps[key], slow.steps[key]
        assert np.max(np.abs(a - b)) <= 1e-9 * max(np.max(np.abs(b)), 1e-300), key
