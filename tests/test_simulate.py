"""The public simulate(): the Dataset's layout, units, and the presets."""

import numpy as np
import pytest

import rrm_fast
from rrm_fast.model import compute

from model_cases import DX


def test_dataset_layout(sine, ws):
    ds = rrm_fast.simulate(sine, DX, **dict(ws, mu_loc=1e-3))
    assert ds.sizes == {"mu_loc": 1}
    for name in ("crr", "crr_std", "locked_steps", "status"):
        assert ds[name].dims == ("mu_loc",)
    for name in ("crr_moment", "contact_fraction", "delta_mean"):
        assert ds[name].dims == ()
    for name in ds.variables:
        assert "long_name" in ds[name].attrs, name
    assert ds.delta_mean.attrs["units"] == "m" and ds.crr.attrs["units"] == "1"
    assert ds.status.attrs["flag_values"] == [0, 1]
    assert set(ds.attrs) >= {"half_slots", "n_warm", "n_avg", "delta0"}
    assert "step" not in ds.dims


def test_timeseries(sine, ws):
    ds = rrm_fast.simulate(sine, DX, timeseries=True, **dict(ws, mu_loc=[0.0, 1e-3]))
    n_steps = sine.size - 2 * ds.attrs["half_slots"] - 2
    assert ds.crr_t.dims == ("step", "mu_loc") and ds.sizes["step"] == n_steps
    np.testing.assert_allclose(ds.load_t, ws["load"], rtol=1e-9)
    assert ds.x.attrs["units"] == "m"
    np.testing.assert_allclose(ds.crr_t.isel(step=slice(ds.attrs["n_warm"], None)).mean("step"),
                               ds.crr, rtol=1e-12)


def test_dataset_equals_compute(sine, ws):
    ds = rrm_fast.simulate(sine, DX, **dict(ws, mu_loc=[0.0, 1e-3]))
    r = compute(sine, DX, **dict(ws, mu_loc=[0.0, 1e-3]))
    np.testing.assert_array_equal(ds.crr.values, r.crr)


def test_presets(sine):
    a = rrm_fast.WS_CONE.simulate(sine, DX, mu_loc=[0.0, 1e-3])
    assert float(a.crr[1]) == pytest.approx(9.2356714256e-03, rel=1e-9)
    car = rrm_fast.CAR.kwargs()
    assert (car["radius"], car["contact_length"]) == (0.3, 0.12)
    assert set(rrm_fast.PRESETS) == {"ws_cone", "car"}
    assert rrm_fast.WS_CONE.with_(C=0.0).C == 0.0


def test_contact_forces_balance_the_load(sine, ws):
    from rrm_fast.model import contact_forces

    c = contact_forces(sine, DX, 500, **ws)
    assert c["force"].sum() == pytest.approx(ws["load"], rel=1e-9)
    ds = rrm_fast.simulate(sine, DX, timeseries=True, **ws)
    assert c["delta"] == pytest.approx(float(ds.delta_t[500]), rel=1e-12)
    assert c["xi"].size == 271 and (c["pressure"] >= 0).all()


def test_contact_forces_default_to_the_middle_step(sine, ws):
    from rrm_fast.model import contact_forces

    c = contact_forces(sine, DX, **ws)
    assert c["step"] == (sine.size - 2 * 135 - 2) // 2
