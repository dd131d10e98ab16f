"""Fixtures: synthetic results built and written by the sweep's store (synthetic_results.py)."""

import numpy as np
import pytest

import rrm_fast
from rrm_fast.sweep.store import write_netcdf
from synthetic_results import DX, FIXED, MPD, PROFILES, RSK, SLOPE, layout, planted_crr, road, texture


@pytest.fixture(scope="session")
def ws_fixed():
    kw = rrm_fast.WS_CONE.kwargs()
    fixed = {k: kw[k] for k in FIXED if k in kw}  # None: left to the model, as in a sweep
    fixed.setdefault("K_static", None)
    fixed.update(kinematics="patch", geometry="deformed")
    return fixed


@pytest.fixture(scope="session")
def planted(ws_fixed):
    """A K x C x mu_loc grid over 7 profiles with Crr = planted_crr."""
    K = np.geomspace(1e8, 1e9, 6)
    C = np.geomspace(1e3, 1e5, 7)
    mu = np.array([0.0, 1e-3, 2e-3, 4e-3, 8e-3])
    KK, CC, MM = np.meshgrid(K, C, mu, indexing="ij")
    crr = planted_crr(KK, CC, MM)
    zs = [np.zeros(10) for _ in PROFILES]
    return layout(crr, {"K": K, "C": C, "mu_loc": mu}, PROFILES,
                  {"mpd": MPD, "etd": 0.2e-3 + 0.8 * MPD, "rsk": RSK, "rms_slope": SLOPE},
                  zs, DX, sets=["S1", "S1", "S2", "S2", "S3", "S3", "S3"],
                  fixed={k: v for k, v in ws_fixed.items() if k not in ("K", "C")})


@pytest.fixture(scope="session")
def simulated(ws_fixed):
    """A real 3-profile x 2 K x 2 C x 2 mu_loc grid, by looping rrm_fast.simulate."""
    names = ["smooth", "medium", "rough"]
    zs = [road(1, 0.05e-3), road(2, 0.2e-3), road(3, 0.4e-3)]
    K = np.array([2e8, 4e8])
    C = np.array([5e3, 2e4])
    mu = np.array([0.0, 1e-3])
    crr = np.empty((3, 2, 2, 2))
    sem = np.empty(crr.shape)
    dissipation = np.empty(crr.shape)
    status = np.empty(crr.shape, dtype=np.int8)
    kw = rrm_fast.WS_CONE.kwargs()
    for i, z in enumerate(zs):
        for a, k in enumerate(K):
            for b, c in enumerate(C):
                out = rrm_fast.simulate(z, DX, **{**kw, "K": k, "C": c, "mu_loc": mu})
                crr[i, a, b] = out["crr"].values
                sem[i, a, b] = out["crr_sem"].values
                dissipation[i, a, b] = out["crr_dissipation"].values
                status[i, a, b] = out["status"].values
    m = [texture(z, DX) for z in zs]
    measures = {k: [t[k] for t in m] for k in m[0]}
    return layout(crr, {"K": K, "C": C, "mu_loc": mu}, names, measures, zs, DX,
                  sets=["A", "B", "B"], fixed={k: v for k, v in ws_fixed.items()
                                                if k not in ("K", "C")}, status=status,
                  sem=sem, dissipation=dissipation)


@pytest.fixture
def result_file(simulated, tmp_path):
    return write_netcdf(simulated, tmp_path / "result.nc")
