"""MODEL.md's worked example, every figure (to about 1e-10 as the spec says)."""

import numpy as np
import pytest

import rrm_fast
from rrm_fast.model import compute

CASES = {
    # case: (overrides, crr(0), crr(1e-3), crr_std(0), contact_fraction, delta_mean, crr_moment)
    "patch, deformed": (
        {}, 8.2041274190e-03, 9.2356714256e-03, 1.6643029116e-02, 1.0, 5.3566318342e-04, 0.0),
    "rolling, deformed": (
        {"kinematics": "rolling"},
        -1.8315229413e-04, 8.4838354464e-04, 1.5468869445e-02, 1.0, 5.3003935430e-04, 0.0),
    "rolling, circle": (
        {"kinematics": "rolling", "geometry": "circle"},
        -6.3347820647e-05, 9.6807946037e-04, 5.2728725599e-03, 0.9521849693,
        7.9722416599e-04, 4.6185551568e-03),
    "patch, deformed, grooves 4 mm / 1 mm": (
        {"groove_pitch": 4e-3, "groove_width": 1e-3},
        5.9664038668e-03, 6.9979463310e-03, 2.5479227287e-02, 1.0, 6.8162265010e-04, 0.0),
    "patch, deformed, C = 0": (
        {"C": 0.0},
        -1.2889251490e-04, 9.0264319766e-04, 1.6618711521e-02, 1.0, 5.3560370520e-04, 0.0),
}

@pytest.mark.parametrize("engine", ["kernel", "numpy"])
@pytest.mark.parametrize("case", list(CASES))
def test_worked_example_table(sine, ws, case, engine):
    over, crr0, crr1, std0, frac, delta, moment = CASES[case]
    kw = dict(ws, mu_loc=(0.0, 1e-3), **over)
    r = compute(sine, 5e-5, engine=engine, **kw)
    c_zero = over.get("C") == 0.0
    assert r.half_slots == 135
    assert r.n_warm == (271 if c_zero else 286)
    assert r.n_avg == (3457 if c_zero else 3442)
    assert r.delta0 == pytest.approx(8.017345908662e-04, rel=1e-12)
    for got, want in [(r.crr[0], crr0), (r.crr[1], crr1), (r.crr_std[0], std0),
                      (r.contact_fraction, frac), (r.delta_mean, delta),
                      (r.crr_moment, moment)]:
        assert got == pytest.approx(want, rel=1e-9, abs=1e-14), (case, got, want)

def test_worked_example_bump_case_is_wedge_locked(sine, ws):
    z = sine.copy()
    z[2000:2004] += 0.6e-3
    ds = rrm_fast.simulate(
        z, 5e-5, **dict(ws, mu_loc=(0.0, 1e-3, 0.3), geometry="circle", contact_length=12e-3,
                        groove_pitch=3e-3, groove_width=0.5e-3))
    assert ds.attrs["half_slots"] == 120
    assert np.isnan(ds.attrs["delta0"])
    assert (ds.attrs["n_warm"], ds.attrs["n_avg"]) == (256, 3502)
    np.testing.assert_allclose(ds.crr.values[:2], [1.3128472879e-02, 1.4250269318e-02], rtol=1e-9)
    assert float(ds.crr_std[0]) == pytest.approx(2.7998051072e-02, rel=1e-9)
    assert float(ds.contact_fraction) == pytest.approx(0.9995051868, rel=1e-9)
    assert float(ds.delta_mean) == pytest.approx(8.9274238723e-04, rel=1e-9)
    assert float(ds.crr_moment) == pytest.approx(2.7682042778e-06, rel=1e-9)
    # mu = 0.3 locks on the bump's flanks; the other mu values of the same call stay finite
    assert ds.locked_steps.values.tolist() == [0, 0, 482]
    assert np.isnan(ds.crr.values[2]) and np.isnan(ds.crr_std.values[2])
    assert ds.status.values.tolist() == [0, 0, 1]
    assert ds.status.attrs["flag_meanings"] == "ok wedge_locked"
